//! Cost of the exact local contact solve for each composition of effects:
//! what simulating only the effects a scene calls for saves per contact.
//! `cargo bench --bench cd_law`
use criterion::{Criterion, criterion_group, criterion_main};
use granrec::cd::law::{Delassus, Law, solve};
use std::hint::black_box;

fn problems() -> Vec<([f64; 3], f64)> {
    // A spread of approaching, sliding and spinning contacts (deterministic).
    let mut v = Vec::new();
    let mut x = 0.123_f64;
    for _ in 0..1024 {
        let mut next = || {
            x = (x * 9301.0 + 49297.0) % 233280.0;
            x / 233280.0 * 2.0 - 1.0
        };
        v.push(([next() - 0.5, next(), next()], 0.0));
    }
    v
}

fn laws(c: &mut Criterion) {
    let w = Delassus::new(1.0, 2.0, 1.0, 1.0, 2.0, 1.0);
    let ps = problems();
    let mut g = c.benchmark_group("local_solve_1024_contacts");
    let cases = [
        (
            "no_rolling_no_sliding (theta_c=0)",
            Law {
                mu_s: f64::INFINITY,
                mu_r: 0.0,
                restitution: 0.0,
            },
        ),
        (
            "rolling_no_sliding (paper)",
            Law {
                mu_s: f64::INFINITY,
                mu_r: 0.84,
                restitution: 0.0,
            },
        ),
        (
            "rolling_and_coulomb",
            Law {
                mu_s: 0.5,
                mu_r: 0.84,
                restitution: 0.0,
            },
        ),
        (
            "rigid_rolling (theta_c=90)",
            Law {
                mu_s: f64::INFINITY,
                mu_r: f64::INFINITY,
                restitution: 0.0,
            },
        ),
    ];
    for (name, law) in cases {
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for (uf, un_min) in &ps {
                    let s = solve(black_box(&law), &w, *uf, *un_min, 1.0);
                    acc += s.rn + s.rt + s.m;
                }
                acc
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    // Criterion's own plots need a system font; the tables are what we report.
    config = Criterion::default().without_plots();
    targets = laws
}
criterion_main!(benches);
