//! The applications on top of the library: the command line and what it
//! writes (reports, packing files, the atomic output sink), the side-by-side
//! comparison, sweeps over θc, the paper's figures and the benches. The only
//! layer that knows the command-line library.

pub mod bench;
pub mod cli;
#[cfg(feature = "rerun")]
pub mod compare;
pub mod figures;
pub mod interrupt;
pub mod output;
pub mod packing;
pub mod picture;
pub mod progress;
#[cfg(feature = "rerun")]
pub mod record_args;
pub mod report;
pub mod sweep;
