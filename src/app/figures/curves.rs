//! The curves against θc as Rerun time series (`granrec figures --save`).

#![cfg(feature = "rerun")]

use super::*;

/// Logs the curves against θc as Rerun time series: one entity per
/// (quantity, method), on a `theta_c` timeline in hundredths of a degree,
/// with the standard error as its own series.
pub fn log_curves(groups: &[Group], rec: &rerun::RecordingStream) -> Result<()> {
    type Quantity = (&'static str, fn(&Group) -> Stat);
    let qs: [Quantity; 4] = [
        ("rho", |g| g.rho),
        ("z", |g| g.z),
        ("anisotropy", |g| g.a),
        ("theta1_deg", |g| g.theta1),
    ];
    for g in groups {
        rec.set_time_sequence("theta_c", (g.theta_c * 100.0).round() as i64);
        for (name, f) in qs {
            let st = f(g);
            if st.mean.is_finite() {
                rec.log(
                    format!("curves/{name}/{}", g.name().replace(' ', "_")),
                    &rerun::Scalars::new([st.mean]),
                )?;
                rec.log(
                    format!("curves/{name}/{}_sem", g.name().replace(' ', "_")),
                    &rerun::Scalars::new([st.sem]),
                )?;
            }
        }
    }
    Ok(())
}
