//! granrec: two-dimensional packings of disks built by random deposition from
//! a source line, by the geometric critical-angle (CA) model or by contact
//! dynamics (CD) with rolling friction, and their structure.
//!
//! Reproduces and extends Bratberg, Radjai & Hansen, *Dynamic rearrangements
//! and packing regimes in randomly deposited two-dimensional granular beds*,
//! Phys. Rev. E 66, 031303 (2002).
//!
//! Data flow: [`scene::Scene`] → [`deposition`] loop → the method's solver
//! ([`ca`]) → [`observer::Observer`] (a recorder, or `()` headless) →
//! [`metrics`].

pub mod bed;
pub mod bench;
pub mod ca;
pub mod cd;
pub mod cli;
pub mod clock;
#[cfg(feature = "rerun")]
pub mod compare;
pub mod deposition;
pub mod figures;
pub mod geometry;
pub mod grid;
pub mod metrics;
pub mod observer;
pub mod output;
pub mod packing;
pub mod progress;
#[cfg(feature = "rerun")]
pub mod record;
pub mod release;
pub mod report;
pub mod scene;
pub mod statics;
pub mod sweep;
