//! CA deposition speed: the paper's 1000-disk run at three angles, and a
//! 10⁶-disk bed 1000 d wide. `cargo bench --bench ca`
use criterion::{Criterion, criterion_group, criterion_main};
use granrec::deposition::deposit_ca;
use granrec::scene::Scene;
use std::hint::black_box;
use std::time::Duration;

fn scene(tc: f64, n: i64, w: f64) -> Scene {
    let mut s = Scene::default();
    s.theta_c_deg = tc;
    s.disks.count = n;
    s.box_.width_d = w;
    s
}

fn ca_1000(c: &mut Criterion) {
    let mut g = c.benchmark_group("ca_1000_disks");
    for tc in [0.0, 40.0, 90.0] {
        let s = scene(tc, 1000, 32.0);
        g.bench_function(format!("theta_c_{tc}"), |b| {
            b.iter(|| deposit_ca(black_box(&s), &mut ()).unwrap())
        });
    }
    g.finish();
}

fn ca_million(c: &mut Criterion) {
    let mut g = c.benchmark_group("ca_large");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    for n in [100_000i64, 1_000_000] {
        let s = scene(40.0, n, 1000.0);
        g.bench_function(format!("n_{n}_width_1000"), |b| {
            b.iter(|| deposit_ca(black_box(&s), &mut ()).unwrap())
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    // Criterion's own plots need a system font; the tables are what we report.
    config = Criterion::default().without_plots();
    targets = ca_1000, ca_million
}
criterion_main!(benches);
