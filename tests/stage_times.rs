//! The CD solver's stage times (`CdStats::stage_cpu_s`): zero unless
//! `clock::time_stages` switches them on (a clock call costs about a tenth
//! of a small bed's step), and then they account for the run's steps.
//! One test in its own binary: the switch is process-wide.

use granrec::cd::{SolverKind, StageTimes};
use granrec::scene::{Method, Scene};

#[test]
fn stage_times_are_off_by_default_and_add_up_when_on() {
    let mut s = Scene::default();
    s.method = Method::Cd;
    s.disks.count = 30;
    s.box_.width_d = 8.0;
    s.theta_c_deg = 40.0;
    for solver in [SolverKind::Nlgs, SolverKind::Newton] {
        s.cd.solver = solver;
        granrec::observe::clock::time_stages(false);
        let off = granrec::deposition::run(&s, &mut ()).unwrap();
        assert_eq!(
            off.cd.as_ref().unwrap().stage_cpu_s,
            StageTimes::default(),
            "{solver:?}"
        );
        granrec::observe::clock::time_stages(true);
        let (on, cpu) =
            granrec::app::bench::timed(|| granrec::deposition::run(&s, &mut ()).unwrap());
        granrec::observe::clock::time_stages(false);
        let st = on.cd.as_ref().unwrap().stage_cpu_s;
        // Every stage time is a difference of one thread's clock: none is
        // negative beyond rounding, and together they are at most the run's.
        for (name, t) in st.named() {
            assert!(t >= -1e-6, "{solver:?}: {name} {t}");
        }
        assert!(
            st.total() > 0.0 && st.total() <= cpu + 1e-6,
            "{solver:?}: {st:?} of {cpu} s"
        );
        let solve = match solver {
            SolverKind::Nlgs => st.gauss_seidel,
            SolverKind::Newton => st.split_moving + st.split_bed + st.split_other + st.whole_step,
        };
        assert!(solve > 0.0, "{solver:?}: {st:?}");
        // The physics does not depend on the clock.
        assert_eq!(on.metrics.rho, off.metrics.rho, "{solver:?}");
    }
}
