//! What recording costs: the same scene run headless (observer `()`) and
//! recorded to an .rrd at each detail level, alternating, with medians of
//! `REPEATS` runs each, the ratio, and the file sizes.
//!   cargo run --release --example record_cost -- [CA_DISKS] [CD_DISKS] [REPEATS]
use granrec::analysis::stats::median;
use granrec::deposition::run;
use granrec::record::{Level, Recorder};
use granrec::scene::{Method, Scene};
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let a: Vec<usize> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let (ca_n, cd_n, reps) = (
        a.first().copied().unwrap_or(1000),
        a.get(1).copied().unwrap_or(100),
        a.get(2).copied().unwrap_or(5),
    );
    let dir = std::env::temp_dir().join("granrec-record-cost");
    std::fs::create_dir_all(&dir)?;
    println!(
        "| method | disks | level | headless median (s) | recorded median (s) | ratio | file (MB) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (method, n) in [(Method::Ca, ca_n), (Method::Cd, cd_n)] {
        let mut s = Scene::default();
        s.method = method;
        s.disks.count = n as i64;
        s.theta_c_deg = 40.0;
        for level in [Level::Particles, Level::Steps, Level::Iterations] {
            let (mut th, mut tr) = (Vec::new(), Vec::new());
            let path = dir.join(format!("{}-{:?}.rrd", method.name(), level));
            for _ in 0..reps {
                let t = Instant::now();
                run(&s, &mut ())?;
                th.push(t.elapsed().as_secs_f64());
                let t = Instant::now();
                let stream = rerun::RecordingStreamBuilder::new("granrec").save(&path)?;
                stream.set_log_time_enabled(false);
                let mut rec = Recorder::new(stream, level, &s);
                run(&s, &mut rec)?;
                rec.finish()?;
                tr.push(t.elapsed().as_secs_f64());
            }
            let (h, r) = (median(&th), median(&tr));
            let mb = std::fs::metadata(&path)?.len() as f64 / 1e6;
            println!(
                "| {} | {n} | {:?} | {h:.4} | {r:.4} | {:.2} | {mb:.2} |",
                method.name(),
                level,
                r / h
            );
        }
    }
    Ok(())
}
