//! Cost and memory of one CA run of N disks: prints N, width, wall time,
//! time per disk and the peak resident memory of this process. Run once per
//! N (a fresh process each, so the peak belongs to that N):
//!   for n in 1000 10000 100000 1000000; do
//!     cargo run --release --example ca_scaling -- $n 1000 40; done
use granrec::deposition::deposit_ca;
use granrec::scene::Scene;

fn peak_rss_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let n: i64 = a.first().map_or(Ok(1000), |s| s.parse())?;
    let w: f64 = a.get(1).map_or(Ok(32.0), |s| s.parse())?;
    let tc: f64 = a.get(2).map_or(Ok(40.0), |s| s.parse())?;
    let mut s = Scene::default();
    s.disks.count = n;
    s.box_.width_d = w;
    s.theta_c_deg = tc;
    s.validate()?;
    let rss0 = peak_rss_kb();
    let t = std::time::Instant::now();
    let (bed, stats) = deposit_ca(&s, &mut ())?;
    let dt = t.elapsed().as_secs_f64();
    println!(
        "N={n} width={w}d theta_c={tc} wall={dt:.4}s per_disk={:.1}ns steps_per_disk={:.2} peak_rss={}KB (start {}KB) bytes_per_disk={:.0}",
        dt / n as f64 * 1e9,
        stats.steps as f64 / n as f64,
        peak_rss_kb(),
        rss0,
        (peak_rss_kb() - rss0) as f64 * 1024.0 / n as f64,
    );
    assert_eq!(bed.n_deposited(), n as usize);
    Ok(())
}
