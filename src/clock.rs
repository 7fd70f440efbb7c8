//! The thread CPU clock (`CLOCK_THREAD_CPUTIME_ID`): what the calling thread
//! computed, not what other jobs on a shared machine took. The benchmarks
//! time whole runs with it and the CD solver its stages.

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
