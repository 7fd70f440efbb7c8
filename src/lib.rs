//! granrec: two-dimensional packings of disks built by random deposition from
//! a source line, by the geometric critical-angle (CA) model or by contact
//! dynamics (CD) with rolling friction, and their structure.
//!
//! Reproduces and extends Bratberg, Radjai & Hansen, *Dynamic rearrangements
//! and packing regimes in randomly deposited two-dimensional granular beds*,
//! Phys. Rev. E 66, 031303 (2002).
//!
//! The data flow, and the layers it crosses (each folder imports only from
//! the ones above it in this list; `tests/layers.rs` checks it):
//!
//! ```text
//! scene        the data model: a Scene and every enum it holds
//! world        geometry, the periodic grid, the bed, the release sequence, a vertical fall
//! observe      the Observer trait and the views it is shown; stage clocks
//! ca           the critical-angle rules and motion of one disk
//! cd           the contact-dynamics step (Moreau–Jean) and its solvers
//! analysis     metrics, statics, the shared statistics
//! deposition   one loop per method: scene → bed → solver → observer → RunOutput
//! record       the Rerun recorder (an Observer), behind the `rerun` feature
//! app          the command line, reports, files, sweeps, figures, benches
//! ```
//!
//! A run: [`scene::Scene`] → [`deposition::run`] (releases disks one by one
//! into [`ca`] or [`cd`], generic over an [`observe::Observer`]: the Rerun
//! recorder, or `()` headless, which compiles every call away) →
//! [`analysis::metrics`] → [`app::report`], [`app::sweep`], [`app::figures`].

pub mod analysis;
pub mod app;
pub mod ca;
pub mod cd;
pub mod deposition;
pub mod observe;
#[cfg(feature = "rerun")]
pub mod record;
pub mod scene;
pub mod world;
