//! The thread CPU clock (`CLOCK_THREAD_CPUTIME_ID`): what the calling thread
//! computed, not what other jobs on a shared machine took. The benchmarks
//! time whole runs with it, and the CD solver its stages where the stage
//! timing is switched on ([`time_stages`]; a call costs about 0.5 µs here,
//! a tenth of a step of a 250-disk bed at rest, so it is off by default).

use std::sync::atomic::{AtomicBool, Ordering};

/// CPU seconds of the calling thread so far (NaN if the clock fails).
pub fn thread_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

static STAGES: AtomicBool = AtomicBool::new(false);

/// Switches the CD solver's stage timing (`CdStats::stage_cpu_s`) on or off
/// for the whole process (off: every stage time is zero).
pub fn time_stages(on: bool) {
    STAGES.store(on, Ordering::Relaxed);
}

/// [`thread_seconds`] where the stage timing is on, else 0.
pub fn stage_seconds() -> f64 {
    if STAGES.load(Ordering::Relaxed) {
        thread_seconds()
    } else {
        0.0
    }
}
