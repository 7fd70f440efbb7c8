//! `comparison.md`: the paper's claims, one by one, against the results
//! the figures are drawn from. Every granrec value in it is computed here
//! from the groups, none is copied by hand; a claim whose runs are not in
//! the results says so ("no data") rather than guessing.
//!
//! The rule: a value agrees when `|granrec − paper| ≤ tol + 2 sem`, where
//! `tol` is the precision of the paper's value (a number read off a figure
//! or rounded in its text, stated beside it) and `sem` the standard error
//! over seeds. A value at a θc (or ρ) between two angle groups is
//! interpolated linearly between the two adjacent groups that bracket it.
//! A claim over a range of θc (an extremum, a sign "everywhere") needs the
//! method's runs to cover that range.

use super::*;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Verdict {
    Agrees,
    Differs,
    /// A sign claim whose differences mostly lie within two standard errors.
    Unresolved,
    NoData,
}

impl Verdict {
    fn of(ok: bool) -> Verdict {
        if ok {
            Verdict::Agrees
        } else {
            Verdict::Differs
        }
    }
    fn text(self) -> &'static str {
        match self {
            Verdict::Agrees => "agrees",
            Verdict::Differs => "**differs**",
            Verdict::Unresolved => "not resolved (within 2 sem)",
            Verdict::NoData => "no data yet",
        }
    }
}

struct Row {
    source: &'static str,
    claim: String,
    paper: String,
    granrec: String,
    verdict: Verdict,
    /// Where a difference is understood, the reason in a few words (the
    /// argument is in docs/physics.md); shown only when the row differs.
    why: &'static str,
}

fn row(source: &'static str, claim: &str, paper: &str, granrec: String, v: Verdict) -> Row {
    Row {
        source,
        claim: claim.to_string(),
        paper: paper.to_string(),
        granrec,
        verdict: v,
        why: "",
    }
}

impl Row {
    fn why(mut self, why: &'static str) -> Row {
        self.why = why;
        self
    }
}

const SHADOWING: &str = "in a bed neighbours hide the grazing contacts; the paper's value is \
                         for isolated targets, which granrec reproduces";
const THETA1_OPEN: &str = "open: not the metric's definition";

type Field = fn(&Group) -> Stat;
const RHO: Field = |g| g.rho;
const Z: Field = |g| g.z;
const A: Field = |g| g.a;
const THETA1: Field = |g| g.theta1;

/// One series' groups in θc order.
fn series<'a>(gs: &'a [Group], name: &str) -> Vec<&'a Group> {
    let mut s: Vec<&Group> = gs.iter().filter(|g| g.name() == name).collect();
    s.sort_by(|a, b| a.theta_c.total_cmp(&b.theta_c));
    s
}

/// The θc range a series covers, as text.
fn coverage(s: &[&Group]) -> String {
    match (s.first(), s.last()) {
        (Some(a), Some(_)) if s.len() == 1 => format!(
            "{} runs at θc = {}°",
            s.iter().map(|g| g.z.n).sum::<usize>(),
            a.theta_c
        ),
        (Some(a), Some(b)) => format!(
            "{} runs at {} angles, θc = {}–{}°",
            s.iter().map(|g| g.z.n).sum::<usize>(),
            s.len(),
            a.theta_c,
            b.theta_c
        ),
        _ => "no runs".into(),
    }
}

fn diff(a: Stat, b: Stat) -> Stat {
    Stat {
        mean: a.mean - b.mean,
        sem: a.sem.hypot(b.sem),
        n: a.n.min(b.n),
    }
}

/// A series' `f` at `theta` (an exact group, or between the two adjacent
/// groups bracketing it); `None` outside its range.
fn at_theta(s: &[&Group], theta: f64, f: Field) -> Option<Stat> {
    if let Some(g) = s.iter().find(|g| (g.theta_c - theta).abs() < 1e-9) {
        return Some(f(g));
    }
    let w = s.windows(2).find(|w| {
        w[0].theta_c < theta && theta < w[1].theta_c && w[1].theta_c - w[0].theta_c <= GRID
    })?;
    let t = (theta - w[0].theta_c) / (w[1].theta_c - w[0].theta_c);
    Some(lerp(f(w[0]), f(w[1]), t))
}

/// A series' `f` at solid fraction `rho`, between the first two groups
/// adjacent in θc whose mean ρ bracket it (as Fig. 15's panels).
fn at_rho(s: &[&Group], rho: f64, f: Field) -> Option<Stat> {
    let w = s.windows(2).find(|w| {
        let (r0, r1) = (w[0].rho.mean, w[1].rho.mean);
        r0.is_finite()
            && r1.is_finite()
            && (r0 - rho) * (r1 - rho) <= 0.0
            && r0 != r1
            && w[1].theta_c - w[0].theta_c <= GRID
    })?;
    let t = (rho - w[0].rho.mean) / (w[1].rho.mean - w[0].rho.mean);
    Some(lerp(f(w[0]), f(w[1]), t))
}

/// A duration in seconds as the largest sensible unit.
fn duration(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.1} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.2} h", s / 3600.0)
    }
}

fn pm(s: Stat, digits: usize) -> String {
    format!("{:.*} ± {:.*}", digits, s.mean, digits, s.sem)
}

fn near(s: Stat, target: f64, tol: f64) -> bool {
    (s.mean - target).abs() <= tol + 2.0 * s.sem
}

/// The claim "`sign · (f(CD) − f(CA)) > 0` at every θc in (a, b)", over
/// CD's angles (CA interpolated there): differs when some angle has the
/// other sign beyond two standard errors; otherwise waits until both cover
/// the range, and agrees when at least half the angles have the claimed
/// sign beyond two standard errors (else: not resolved).
fn everywhere(
    cd: &[&Group],
    ca: &[&Group],
    sign: f64,
    (a, b): (f64, f64),
    f: Field,
    digits: usize,
) -> (String, Verdict) {
    let d: Vec<(f64, Stat)> = cd
        .iter()
        .filter(|g| g.theta_c > a && g.theta_c < b)
        .filter_map(|g| {
            let x = diff(f(g), at_theta(ca, g.theta_c, f)?);
            Some((
                g.theta_c,
                Stat {
                    mean: sign * x.mean,
                    ..x
                },
            ))
        })
        .collect();
    if d.is_empty() {
        return ("no angle of both in range".into(), Verdict::NoData);
    }
    let wrong: Vec<String> = d
        .iter()
        .filter(|(_, s)| s.mean + 2.0 * s.sem < 0.0)
        .map(|(t, s)| format!("{t}° ({})", pm(*s, digits)))
        .collect();
    let right = d.iter().filter(|(_, s)| s.mean - 2.0 * s.sem > 0.0).count();
    let (min, max) = d
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |m, (_, s)| {
            (m.0.min(s.mean), m.1.max(s.mean))
        });
    let text = format!(
        "from {:.*} to {:.*} over {} CD angles, {} of them beyond 2 sem{}",
        digits,
        min,
        digits,
        max,
        d.len(),
        right,
        if wrong.is_empty() {
            String::new()
        } else {
            format!("; the other sign at {}", wrong.join(", "))
        }
    );
    let v = if !wrong.is_empty() {
        Verdict::Differs
    } else if !(covers(cd, a, b, GRID) && covers(ca, a, b, GRID)) {
        Verdict::NoData
    } else if 2 * right >= d.len() {
        Verdict::Agrees
    } else {
        Verdict::Unresolved
    };
    (text, v)
}

/// The group where `f` is largest (`sign` 1) or smallest (−1).
fn extremum<'a>(s: &[&'a Group], f: Field, sign: f64) -> Option<&'a Group> {
    s.iter()
        .filter(|g| f(g).mean.is_finite())
        .max_by(|a, b| (sign * f(a).mean).total_cmp(&(sign * f(b).mean)))
        .copied()
}

fn largest_q(p: &[Stat; 7]) -> usize {
    (0..7)
        .max_by(|&a, &b| p[a].mean.total_cmp(&p[b].mean))
        .unwrap_or(0)
}

/// Every claim, in the paper's order, from the groups of at least
/// [`MIN_RUNS`] runs.
fn rows(gs: &[Group]) -> Vec<Row> {
    let gs: Vec<Group> = gs.iter().filter(|g| g.z.n >= MIN_RUNS).cloned().collect();
    let gs = gs.as_slice();
    let ca = series(gs, "ca");
    let cd = series(gs, "cd");
    let floor = series(gs, "ca floor");
    let mut out = Vec::new();
    let no = |what: &str| (format!("no {what} in these results"), Verdict::NoData);

    // §II A: the two limits of steepest descent.
    let lattice = std::f64::consts::PI / (2.0 * 3f64.sqrt());
    let (g, v) = match at_theta(&ca, 0.0, RHO) {
        Some(s) => (pm(s, 4), Verdict::of(near(s, lattice, 0.002))),
        None => no("CA run at θc = 0"),
    };
    out.push(row(
        "§II A",
        "CA at θc = 0 on the contiguous row: the triangular lattice",
        "ρ = π/(2√3) = 0.9069 (exact; ±0.002 for the lattice's defects at the band's edges)",
        g,
        v,
    ));
    let (g, v) = match at_theta(&floor, 0.0, RHO) {
        Some(s) => (pm(s, 4), Verdict::of(s.mean <= 0.82 + 0.01 + 2.0 * s.sem)),
        None => no("CA run at θc = 0 on the floor substrate"),
    };
    out.push(row(
        "§II A",
        "steepest descent (CA, θc = 0) without an ordered bottom (floor substrate)",
        "ρ \"will not exceed\" ≈ 0.82, random close packing (+0.01)",
        g,
        v,
    ));
    // Fig. 2: CA's ρ(θc) decreases monotonically.
    let (g, v) = if ca.len() < 2 {
        no("two CA angles")
    } else {
        // Every pair of angles, not only neighbours: a slow rise over
        // several angles is a rise too.
        let mut rises: Vec<String> = Vec::new();
        for (i, a) in ca.iter().enumerate() {
            for b in &ca[i + 1..] {
                let d = diff(b.rho, a.rho);
                if d.mean - 2.0 * d.sem > 0.0 {
                    rises.push(format!("{}°→{}°", a.theta_c, b.theta_c));
                }
            }
        }
        (
            if rises.is_empty() {
                format!(
                    "no rise beyond 2 sem between any two of {} angles, ρ from {:.4} to {:.4}",
                    ca.len(),
                    ca[0].rho.mean,
                    ca[ca.len() - 1].rho.mean
                )
            } else {
                format!("rises at {}", rises.join(", "))
            },
            if rises.is_empty() && !covers(&ca, 0.0, 90.0, GRID) {
                Verdict::NoData
            } else {
                Verdict::of(rises.is_empty())
            },
        )
    };
    out.push(row(
        "Fig. 2",
        "CA's ρ(θc) from 0° to 90°",
        "decreases monotonically",
        g,
        v,
    ));
    // §III A, Fig. 6: ρ at 50°, the gap CD − CA.
    for (name, s, paper, tol) in [("CA", &ca, 0.45, 0.02), ("CD", &cd, 0.60, 0.02)] {
        let (g, v) = match at_theta(s, 50.0, RHO) {
            Some(x) => (pm(x, 3), Verdict::of(near(x, paper, tol))),
            None => no(&format!("{name} runs at or around θc = 50°")),
        };
        out.push(
            row(
                "§III A",
                &format!("{name}'s ρ at θc = 50°"),
                &format!("{paper:.2} (±{tol})"),
                g,
                v,
            )
            .why(
                "within what the band allows: the paper does not state it, and a band kept \
                 away from the surface raises CA's and CD's ρ towards its values",
            ),
        );
    }
    let gap: Vec<(f64, Stat)> = cd
        .iter()
        .filter_map(|g| Some((g.theta_c, diff(g.rho, at_theta(&ca, g.theta_c, RHO)?))))
        .collect();
    let (g, v) = match gap.iter().max_by(|a, b| a.1.mean.total_cmp(&b.1.mean)) {
        Some((t, s)) if covers(&cd, 0.0, 90.0, GRID) => (
            format!("Δρ = {} at θc = {t}°", pm(*s, 3)),
            Verdict::of(near(*s, 0.15, 0.03) && (t - 50.0).abs() <= 5.0),
        ),
        Some((t, s)) => (
            format!(
                "largest so far Δρ = {} at θc = {t}° ({})",
                pm(*s, 3),
                coverage(&cd)
            ),
            Verdict::NoData,
        ),
        None => no("CD runs"),
    };
    out.push(row(
        "§III A",
        "the largest gap Δρ = ρ_CD − ρ_CA, and where",
        "at θc = 50° (±5°): from 0.45 to 0.6, Δρ ≈ 0.15 (±0.03)",
        g,
        v,
    ));
    let (g, v) = everywhere(&cd, &ca, 1.0, (0.0, 90.0), RHO, 3);
    out.push(row(
        "Fig. 6",
        "ρ_CD − ρ_CA for 0 < θc < 90°",
        "> 0 everywhere (CD denser)",
        g,
        v,
    ));
    let (g, v) = match (at_theta(&cd, 0.0, RHO), at_theta(&ca, 0.0, RHO)) {
        (Some(c), Some(a)) => {
            let d = diff(c, a);
            let v = if d.mean + 2.0 * d.sem < 0.0 {
                Verdict::Agrees
            } else if d.mean - 2.0 * d.sem > 0.0 {
                Verdict::Differs
            } else {
                Verdict::Unresolved
            };
            (pm(d, 4), v)
        }
        _ => no("CD run at θc = 0"),
    };
    out.push(row(
        "Fig. 6",
        "ρ_CD − ρ_CA at θc = 0",
        "< 0 (a dynamic method misses the perfect lattice)",
        g,
        v,
    ));
    for (lo, hi, what) in [(0.0, 20.0, "0 < θc < 20°"), (80.0, 90.0, "80° < θc ≤ 90°")] {
        let inside: Vec<&(f64, Stat)> = gap
            .iter()
            .filter(|(t, _)| *t > lo && (*t < hi || (hi == 90.0 && *t <= hi)))
            .collect();
        let (g, v) = match inside
            .iter()
            .max_by(|a, b| a.1.mean.abs().total_cmp(&b.1.mean.abs()))
        {
            Some((t, s)) => {
                let full = covers(&cd, lo, hi, GRID);
                let ok = inside
                    .iter()
                    .all(|(_, s)| s.mean.abs() <= 0.01 + 2.0 * s.sem);
                (
                    format!(
                        "largest |Δρ|: {} at θc = {t}° ({} angles{})",
                        pm(*s, 3),
                        inside.len(),
                        if full { "" } else { ", range not yet covered" }
                    ),
                    if ok && !full {
                        Verdict::NoData
                    } else {
                        Verdict::of(ok)
                    },
                )
            }
            None => no(&format!("CD runs at {what}")),
        };
        out.push(
            row(
                "§III A",
                &format!("Δρ for {what}"),
                "negligibly small (|Δρ| ≤ 0.01)",
                g,
                v,
            )
            .why(if lo == 80.0 {
                "the CA packings at 80°–88° must rearrange under the CD laws (the statics LP)"
            } else {
                ""
            }),
        );
    }
    // Fig. 7, 11: coordination.
    let (g, v) = everywhere(&cd, &ca, 1.0, (0.0, 90.0), Z, 3);
    out.push(row(
        "Fig. 7",
        "z_CD − z_CA at equal θc, 0 < θc < 90°",
        "> 0 everywhere",
        g,
        v,
    ));
    for (name, s) in [("CA", &ca), ("CD", &cd)] {
        let (g, v) = match at_theta(s, 90.0, Z) {
            Some(x) => (pm(x, 3), Verdict::of(near(x, 2.0, 0.1))),
            None => no(&format!("{name} run at θc = 90°")),
        };
        out.push(row(
            "§III B",
            &format!("{name}'s z in the loosest bed (θc = 90°)"),
            "close to 2, chains (±0.1)",
            g,
            v,
        ));
    }
    let below: Vec<(f64, Stat)> = cd
        .iter()
        .filter(|g| g.rho.mean < 0.6)
        .filter_map(|g| Some((g.rho.mean, diff(g.z, at_rho(&ca, g.rho.mean, Z)?))))
        .collect();
    let (g, v) = match below
        .iter()
        .max_by(|a, b| a.1.mean.abs().total_cmp(&b.1.mean.abs()))
    {
        Some((r, s)) => (
            format!(
                "largest |z_CD − z_CA|: {} at ρ = {r:.3} ({} CD groups)",
                pm(*s, 3),
                below.len()
            ),
            if covers(&cd, 0.0, 90.0, GRID) || cd.iter().any(|g| g.rho.mean >= 0.6) {
                Verdict::of(below.iter().all(|(_, s)| near(*s, 0.0, 0.1)))
            } else {
                Verdict::NoData
            },
        ),
        None => no("CD group below ρ = 0.6"),
    };
    out.push(row(
        "Fig. 11",
        "z(ρ) of CD and CA for ρ < 0.6",
        "the two curves almost collapse (|Δz| ≤ 0.1)",
        g,
        v,
    ));
    for (name, s) in [("CA", &ca), ("CD", &cd)] {
        let (g, v) = match at_rho(s, 0.8, Z) {
            Some(x) => (pm(x, 3), Verdict::of(near(x, 4.0, 0.15))),
            None => no(&format!("{name} groups bracketing ρ = 0.8")),
        };
        out.push(row(
            "Fig. 11",
            &format!("{name}'s z at ρ = 0.8"),
            "z = 4 in both methods (±0.15)",
            g,
            v,
        ));
    }
    let (g, v) = match (extremum(&cd, Z, 1.0), extremum(&ca, Z, 1.0)) {
        (Some(m), Some(a)) => (
            format!(
                "largest CA z: {} at θc = {}°; largest CD z: {} at θc = {}° ({})",
                pm(a.z, 3),
                a.theta_c,
                pm(m.z, 3),
                m.theta_c,
                coverage(&cd)
            ),
            if covers(&cd, 0.0, 90.0, GRID) {
                Verdict::of(m.z.mean <= 4.1 + 2.0 * m.z.sem && a.z.mean - 2.0 * a.z.sem > 4.1)
            } else {
                Verdict::NoData
            },
        ),
        _ => no("CA and CD runs"),
    };
    out.push(row(
        "§III B",
        "z beyond 4 (long-range order)",
        "only in CA packings: CA's z goes above 4, CD's stays ≤ 4 (±0.1)",
        g,
        v,
    ));
    // Fig. 8: anisotropy.
    let (g, v) = match at_theta(&ca, 0.0, A) {
        Some(x) => (pm(x, 3), Verdict::of(x.mean < 0.05)),
        None => no("CA run at θc = 0"),
    };
    out.push(row(
        "Fig. 8",
        "CA's a at θc = 0",
        "close to 0 (< 0.05)",
        g,
        v,
    ));
    let (g, v) = match extremum(&ca, A, 1.0) {
        Some(m) if covers(&ca, 0.0, 90.0, GRID) => (
            format!("largest a = {} at θc = {}°", pm(m.a, 3), m.theta_c),
            Verdict::of((m.theta_c - 50.0).abs() <= 5.0),
        ),
        _ => no("CA runs over 0–90°"),
    };
    out.push(row(
        "Fig. 8",
        "where CA's a is largest",
        "a maximum at θc = 50° (±5°)",
        g,
        v,
    ));
    let (g, v) = match extremum(&cd, A, 1.0) {
        Some(m) if covers(&cd, 0.0, 90.0, GRID) => (
            format!("largest a = {} at θc = {}°", pm(m.a, 3), m.theta_c),
            Verdict::of(m.theta_c >= 87.75),
        ),
        _ => no("CD runs over 0–90°"),
    };
    out.push(row(
        "Fig. 8",
        "where CD's a is largest",
        "at θc = 90° (its last angle)",
        g,
        v,
    ));
    let (g, v) = everywhere(&cd, &ca, -1.0, (0.0, 90.0), A, 3);
    out.push(row(
        "Fig. 8",
        "a_CA − a_CD at equal θc, 0 < θc < 90°",
        "> 0: CD's anisotropy systematically below CA's",
        g,
        v,
    ));
    for (name, s) in [("CA", &ca), ("CD", &cd)] {
        let (g, v) = match at_theta(s, 90.0, A) {
            Some(x) => (pm(x, 3), Verdict::of(near(x, 2.0 / 3.0, 0.03))),
            None => no(&format!("{name} run at θc = 90°")),
        };
        out.push(
            row(
                "§III B",
                &format!("{name}'s a at θc = 90° (sticking)"),
                "2/3 from p(θ) = ½ cos θ, \"consistent with\" both methods (±0.03)",
                g,
                v,
            )
            .why(SHADOWING),
        );
    }
    // Fig. 10: θ1.
    let (g, v) = match at_theta(&ca, 0.0, THETA1) {
        Some(x) => (pm(x, 2), Verdict::of(near(x, 45.0, 1.0))),
        None => no("CA run at θc = 0"),
    };
    out.push(row("Fig. 10", "CA's θ1 at θc = 0", "45° (±1°)", g, v));
    for (name, s) in [("CA", &ca), ("CD", &cd)] {
        let (g, v) = match at_theta(s, 90.0, THETA1) {
            Some(x) => (pm(x, 2), Verdict::of(near(x, 31.7, 1.0))),
            None => no(&format!("{name} run at θc = 90°")),
        };
        out.push(
            row(
                "§III B",
                &format!("{name}'s θ1 at θc = 90°"),
                "32° (½ atan 2 = 31.7° from p(θ) = cos θ on [0, 90°]; ±1°)",
                g,
                v,
            )
            .why(SHADOWING),
        );
    }
    let (g, v) = match extremum(&ca, THETA1, -1.0) {
        Some(m) if covers(&ca, 0.0, 90.0, GRID) => (
            format!("smallest θ1 = {}° at θc = {}°", pm(m.theta1, 2), m.theta_c),
            Verdict::of(near(m.theta1, 28.0, 2.0) && (m.theta_c - 30.0).abs() <= 5.0),
        ),
        _ => no("CA runs over 0–90°"),
    };
    out.push(
        row(
            "§III B",
            "CA's θ1 minimum",
            "≈ 28° (±2°) at θc = 30° (±5°)",
            g,
            v,
        )
        .why(THETA1_OPEN),
    );
    let (g, v) = everywhere(&cd, &ca, 1.0, (0.0, 90.0), THETA1, 2);
    out.push(row(
        "Fig. 10",
        "θ1_CD − θ1_CA at equal θc, 0 < θc < 90°",
        "> 0: CD's contacts lean further from the vertical (\"more biased to the horizontal\")",
        g,
        v,
    ));
    // Fig. 9: p(θ) of CD at θc = 0.
    let (g, v) = match cd
        .iter()
        .find(|g| g.theta_c == 0.0)
        .and_then(|g| g.p_theta.as_ref())
    {
        Some(h) if h.len() == 36 => {
            // Bins centred on −85°, …, 90° (bin 35 is ±90°, the neighbour
            // of bin 0): θ = 0 is bin 17. A maximum must stand above both
            // neighbours by 5 % of the largest bin (the histogram is a
            // mean over seeds without error bars; this keeps noise out).
            let top = h.iter().cloned().fold(0.0, f64::max);
            let at = |i: usize| h[i % 36];
            let peak =
                |i: usize| at(i) >= at(i + 35) + 0.05 * top && at(i) >= at(i + 1) + 0.05 * top;
            let at0 = peak(17);
            let right = (18..35).any(peak);
            let left = (0..17).any(peak);
            (
                format!(
                    "maximum at 0: {}; inside (0°, 90°): {}; inside (−90°, 0°): {}",
                    if at0 { "yes" } else { "no" },
                    if right { "yes" } else { "no" },
                    if left { "yes" } else { "no" }
                ),
                Verdict::of(at0 && right && left),
            )
        }
        _ => no("CD p(θ) at θc = 0"),
    };
    out.push(row(
        "Fig. 9",
        "CD's p(θ) at θc = 0",
        "a local maximum at θ = 0 and local maxima inside each half",
        g,
        v,
    ));
    // Fig. 13: θ1 against ρ.
    let (g, v) = match extremum(&ca, THETA1, -1.0) {
        Some(m) if covers(&ca, 0.0, 90.0, GRID) => (
            format!("smallest θ1 at ρ = {}", pm(m.rho, 3)),
            Verdict::of(near(m.rho, 0.6, 0.05)),
        ),
        _ => no("CA runs over 0–90°"),
    };
    out.push(
        row(
            "Fig. 13",
            "where CA's θ1(ρ) is smallest",
            "a minimum at ρ = 0.6 (±0.05)",
            g,
            v,
        )
        .why(THETA1_OPEN),
    );
    // Fig. 14: P3's maximum.
    for (name, s) in [("CA", &ca), ("CD", &cd)] {
        let (g, v) = match extremum(s, |g| g.p_q[3], 1.0) {
            Some(m) if covers(s, 0.0, 90.0, GRID) => (
                format!("largest P3 = {} at ρ = {:.3}", pm(m.p_q[3], 3), m.rho.mean),
                Verdict::of(near(m.rho, 0.7, 0.05)),
            ),
            _ => no(&format!("{name} runs over 0–90°")),
        };
        out.push(row(
            "Fig. 14",
            &format!("where {name}'s P3 peaks"),
            "at ρ ≈ 0.7 (±0.05)",
            g,
            v,
        ));
    }
    // §IV, Fig. 15: the largest P_q and the regimes.
    let targets = [(0.5, 2), (0.65, 3), (0.75, 4), (0.8, 4)];
    for name in ["ca", "cd"] {
        let found: Vec<(f64, usize, Option<usize>)> = targets
            .iter()
            .map(|&(r, q)| {
                (
                    r,
                    q,
                    connectivity_at(gs, name, r)
                        .filter(|c| c.theta_c[1] - c.theta_c[0] <= GRID)
                        .map(|c| largest_q(&c.p_q)),
                )
            })
            .collect();
        let text = found
            .iter()
            .map(|(r, _, q)| match q {
                Some(q) => format!("P{q} at ρ = {r}"),
                None => format!("ρ = {r} not reached"),
            })
            .collect::<Vec<_>>()
            .join("; ");
        let all = found.iter().all(|f| f.2.is_some());
        let s = series(gs, name);
        let v = if !all && !covers(&s, 0.0, 90.0, GRID) {
            Verdict::NoData
        } else {
            Verdict::of(found.iter().all(|(_, q, got)| *got == Some(*q)))
        };
        out.push(row(
            "§IV B",
            &format!("{}'s largest P_q", super::label(name)),
            "P2 at ρ = 0.5, P3 at 0.65, P4 at 0.75 and 0.8",
            text,
            v,
        ));
    }
    for name in ["ca", "cd"] {
        let s = series(gs, name);
        let own: Vec<Group> = s.iter().map(|g| (*g).clone()).collect();
        let r = crossings(&own);
        for (what, at, paper) in [
            (
                "largest P_q passes from P2 to P3",
                r.chaining_to_branching,
                0.6,
            ),
            (
                "largest P_q passes from P3 to P4",
                r.branching_to_piling,
                0.7,
            ),
            ("z reaches 4", r.z_reaches_4, 0.8),
        ] {
            let (g, v) = match at {
                Some(c) if c.located => (
                    format!("ρ = {:.3}", c.rho()),
                    Verdict::of((c.rho() - paper).abs() <= 0.05),
                ),
                // A hole in the sweep between the two groups: the crossing
                // lies between their ρ, not necessarily at the midpoint.
                Some(c) => (
                    format!(
                        "between ρ = {:.3} ({}°) and {:.3} ({}°), not located: no runs between",
                        c.below.1, c.below.0, c.above.1, c.above.0
                    ),
                    Verdict::NoData,
                ),
                None if covers(&s, 0.0, 90.0, GRID) => ("not crossed".into(), Verdict::Differs),
                None => no("crossing"),
            };
            out.push(row(
                "§IV",
                &format!("{}: {what}", super::label(name)),
                &format!("at ρ = {paper} (\"approximate\": ±0.05)"),
                g,
                v,
            ));
        }
    }
    // Fig. 15: CD against CA at equal ρ.
    let signs = [1.0, -1.0, -1.0, 1.0, 1.0, -1.0];
    for rho in [0.5, 0.7, 0.8] {
        let (g, v) = match (
            connectivity_at(gs, "cd", rho),
            connectivity_at(gs, "ca", rho),
        ) {
            (Some(c), Some(a)) => {
                if c.theta_c[1] - c.theta_c[0] > GRID || a.theta_c[1] - a.theta_c[0] > GRID {
                    no(&format!(
                        "CD and CA groups within {GRID}° bracketing ρ = {rho}"
                    ))
                } else {
                    let (mut wrong, mut right) = (0, 0);
                    let parts: Vec<String> = (1..=6)
                        .map(|q| {
                            let d = diff(c.p_q[q], a.p_q[q]);
                            let against = signs[q - 1] * d.mean < -2.0 * d.sem;
                            let with = signs[q - 1] * d.mean > 2.0 * d.sem;
                            wrong += against as usize;
                            right += with as usize;
                            format!(
                                "P{q} {:+.3}±{:.3}{}",
                                d.mean,
                                d.sem,
                                if against { " ✗" } else { "" }
                            )
                        })
                        .collect();
                    let v = if wrong > 0 {
                        Verdict::Differs
                    } else if right >= 3 {
                        Verdict::Agrees
                    } else {
                        Verdict::Unresolved
                    };
                    (parts.join(", "), v)
                }
            }
            _ => no(&format!("CD and CA groups bracketing ρ = {rho}")),
        };
        out.push(row(
            "Fig. 15",
            &format!("P_q of CD − CA at ρ = {rho}"),
            "P1 +, P2 −, P3 −, P4 +, P5 +, P6 − (\"slightly\")",
            g,
            v,
        ));
    }
    // §III A: how many CA packings must rearrange, angle by angle: an
    // angle counts as unstable when most of its checked runs are
    // inadmissible.
    let checked: Vec<&Group> = ca.iter().filter(|g| g.statics.0 > 0).copied().collect();
    let inner: Vec<&Group> = checked
        .iter()
        .filter(|g| g.theta_c > 0.0 && g.theta_c < 90.0)
        .copied()
        .collect();
    let (g, v) = if inner.is_empty() {
        no("run with the statics verdict at 0 < θc < 90° (granrec sweep --statics)")
    } else {
        let unstable = inner
            .iter()
            .filter(|g| 2 * g.statics.1 > g.statics.0)
            .count();
        (
            format!(
                "{unstable} of {} angles unstable (inadmissible runs / runs checked: {})",
                inner.len(),
                checked
                    .iter()
                    .map(|g| format!("{}°: {}/{}", g.theta_c, g.statics.1, g.statics.0))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            if covers(&checked, 0.0, 90.0, 10.0) {
                Verdict::of(unstable * 10 >= inner.len() * 9)
            } else {
                Verdict::NoData
            },
        )
    };
    out.push(row(
        "§III A",
        "CA packings that cannot stay at rest under the CD laws",
        "unstable \"for nearly all values of the critical angle\" (≥ 90 % of the angles 0 < θc < 90° checked, with no gap over 10°)",
        g,
        v,
    )
    .why(
        "at small θc nearly every CA disk rests in a two-sided pocket; the paper itself finds the \
         rearrangements weak in the dense limit",
    ));
    out
}

/// The Markdown of `comparison.md` for the groups, read from `inputs`
/// (named by file name only, so the text does not depend on where the
/// files are).
pub(super) fn markdown(gs: &[Group], inputs: &[String]) -> String {
    let mut names: Vec<String> = gs.iter().map(|g| g.name()).collect();
    names.sort();
    names.dedup();
    let mut s = String::new();
    s.push_str("# granrec against the paper, claim by claim\n\n");
    s.push_str(&format!(
        "Generated by `granrec figures` from {}: regenerate it rather than edit it. ",
        inputs
            .iter()
            .map(|i| format!("`{i}`"))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    s.push_str(
        "The paper is Bratberg, Radjai & Hansen, Phys. Rev. E 66, 031303 (2002); the source \
         column names its section or figure.\n\n",
    );
    s.push_str(
        "The runs, and their solver time (the sum of the runs' `wall_s`: each run's \
         wall-clock time in the solver, on the machine and under the load it ran with):\n\n",
    );
    for n in &names {
        let g = series(gs, n);
        let wall: f64 = g.iter().map(|g| g.wall_s).sum();
        s.push_str(&format!(
            "- {}: {}; {}\n",
            super::label(n),
            coverage(&g),
            duration(wall)
        ));
    }
    s.push_str(&format!(
        "\nEach granrec value is the mean over seeds ± its standard error. A value at a θc or ρ \
         between two angle groups is interpolated linearly between the two adjacent groups that \
         bracket it. A value **agrees** when |granrec − paper| ≤ tol + 2 standard errors, where \
         tol, given in the paper column, is the precision of the paper's value. A sign claim \
         differs when a difference has the other sign beyond two standard errors, and agrees \
         when none does and at least half have the claimed sign beyond two (otherwise: not \
         resolved). Standard errors of two groups are combined as independent, which is \
         conservative where they share seeds. No value is interpolated across a step between \
         angle groups wider than {GRID}°, nor does such a step count as covering a range. A claim \
         over a range of θc waits (\"no data yet\") until the method's runs cover that range. An \
         angle group of a single run has no standard error and enters no claim until it has a \
         second. A regime boundary is the midpoint in ρ of the two groups, adjacent along ρ, \
         on either side of it, and is placed only where the method has every angle between \
         them. Why granrec differs where it does: docs/physics.md, \"granrec against the \
         paper\".\n\n"
    ));
    let rows = rows(gs);
    let count = |v: Verdict| rows.iter().filter(|r| r.verdict == v).count();
    s.push_str(&format!(
        "{} claims: {} agree, {} differ, {} not resolved, {} wait for data.\n\n",
        rows.len(),
        count(Verdict::Agrees),
        count(Verdict::Differs),
        count(Verdict::Unresolved),
        count(Verdict::NoData)
    ));
    s.push_str("| source | claim | the paper | granrec | verdict |\n|---|---|---|---|---|\n");
    // A cell's own `|` (as in |Δρ|) would end it.
    let cell = |t: &str| t.replace('|', "\\|");
    for r in &rows {
        let verdict = if r.verdict == Verdict::Differs && !r.why.is_empty() {
            format!("{} ({})", r.verdict.text(), r.why)
        } else {
            r.verdict.text().to_string()
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} |\n",
            r.source,
            cell(&r.claim),
            cell(&r.paper),
            cell(&r.granrec),
            verdict
        ));
    }
    s
}
