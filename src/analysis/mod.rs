//! What is measured on a packing: its structure ([`metrics`]), whether it
//! admits static contact forces ([`statics`]), and the statistics shared by
//! everything that summarises runs ([`stats`]).

pub mod displacement;
pub mod metrics;
pub mod statics;
pub mod stats;
