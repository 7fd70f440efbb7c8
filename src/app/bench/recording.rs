//! What recording costs at each level against a headless run.

#![cfg(feature = "rerun")]

use super::*;

pub(super) fn recording_levels(
    size: &Size,
    base: &Scene,
    md: &mut String,
    csv: &mut Csv,
) -> Result<()> {
    use crate::record::{Level, Recorder};
    let _ = writeln!(
        md,
        "\nRecording levels: the same CD run headless and recorded to an .rrd file, alternating, \
         median CPU of {} repeats each (the recorder's encoder threads are not in the CPU \
         time; the wall ratio is given too):\n\n| level | headless CPU (s) | recorded CPU (s) | CPU \
         ratio | wall ratio | file (MB) |\n|---|---|---|---|---|---|",
        size.repeats
    );
    let dir = tempfile::tempdir()?;
    for level in [Level::Particles, Level::Steps, Level::Iterations] {
        progress(&format!("recording level {level:?}"));
        let path = dir.path().join(format!("{level:?}.rrd"));
        let (mut th, mut tr, mut wh, mut wr) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for _ in 0..size.repeats {
            let w = Instant::now();
            let (r, cpu) = timed(|| deposition::run(base, &mut ()));
            r?;
            th.push(cpu);
            wh.push(w.elapsed().as_secs_f64());
            let w = Instant::now();
            let (r, cpu) = timed(|| -> Result<()> {
                let stream = rerun::RecordingStreamBuilder::new("granrec").save(&path)?;
                stream.set_log_time_enabled(false);
                let mut rec = Recorder::new(stream, level, base);
                deposition::run(base, &mut rec)?;
                rec.finish()?;
                Ok(())
            });
            r?;
            tr.push(cpu);
            wr.push(w.elapsed().as_secs_f64());
        }
        let (h, r) = (median(&th), median(&tr));
        let wratio = median(&wr) / median(&wh);
        let mb = std::fs::metadata(&path)?.len() as f64 / 1e6;
        let _ = writeln!(
            md,
            "| {level:?} | {h:.3} | {r:.3} | {:.2} | {wratio:.2} | {mb:.2} |",
            r / h
        );
        csv.row([
            "recording".to_string(),
            format!("{level:?}"),
            r.to_string(),
            String::new(),
            String::new(),
        ])?;
    }
    Ok(())
}
