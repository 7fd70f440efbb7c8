//! Progress bars on the terminal (indicatif): disks deposited of N with
//! rate and ETA for one run, then the CD relaxation's steps; items done of
//! a longer job (the bench's tables, the figures). Hidden with `-q` or when
//! stderr is not a terminal, so logs and pipes get no control characters.

use crate::observe::{CdStepView, Observer};
use crate::scene::Scene;
use crate::world::bed::Bed;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// Whether a bar may be drawn: not quiet, and stderr is a terminal.
pub fn wanted(quiet: bool) -> bool {
    !quiet && std::io::stderr().is_terminal()
}

/// A bar of `len` items named `what`, or a hidden one.
pub fn bar(len: u64, what: &str, visible: bool) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if visible {
        bar.set_style(
            ProgressStyle::with_template(&format!(
                "{{bar:40}} {{pos}}/{{len}} {what}  {{rate}}  ETA {{eta}}  {{msg}}"
            ))
            .expect("a valid template")
            .with_key(
                "rate",
                |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                    let _ = write!(w, "{:.1}/s", s.per_sec());
                },
            ),
        );
    } else {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar
}

/// A counter of items named `what` whose total is not known in advance
/// (a spinner and the count), or a hidden one.
pub fn counter(what: &str, visible: bool) -> ProgressBar {
    let bar = ProgressBar::new_spinner();
    if visible {
        bar.set_style(
            ProgressStyle::with_template(&format!("{{spinner}} {{pos}} {what}  {{msg}}"))
                .expect("a valid template"),
        );
    } else {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar
}

/// The observer that draws a run's progress: disks deposited of the
/// scene's count, then (CD relaxation, the final settling) a spinner with
/// the step count.
pub struct RunProgress {
    bar: ProgressBar,
    visible: bool,
    /// In a phase without disks (the relaxation): steps are shown.
    spinning: bool,
    /// CD settles the bed after its last disk.
    settles: bool,
}

impl RunProgress {
    pub fn new(visible: bool) -> RunProgress {
        RunProgress {
            bar: bar(0, "disks", visible),
            visible,
            spinning: false,
            settles: false,
        }
    }
}

impl Observer for RunProgress {
    fn run_started(&mut self, scene: &Scene, _bed: &Bed) {
        self.bar.set_length(scene.count() as u64);
        self.bar.set_message(scene.method.name());
        self.settles = scene.method == crate::scene::Method::Cd;
    }
    fn disk_deposited(&mut self, particle: usize, _bed: &Bed) {
        self.bar.set_position(particle as u64 + 1);
        if self.settles && self.bar.length() == Some(particle as u64 + 1) {
            self.bar.set_message("the last disk deposited; settling");
        }
    }
    fn phase(&mut self, name: &str, _bed: &Bed) {
        if self.visible {
            self.bar.set_style(
                ProgressStyle::with_template("{spinner} {msg}  {elapsed}")
                    .expect("a valid template"),
            );
        }
        self.spinning = true;
        self.bar.set_message(name.to_string());
    }
    fn cd_step(&mut self, view: &CdStepView) {
        if self.visible && self.spinning && view.step.is_multiple_of(100) {
            self.bar
                .set_message(format!("cd relaxation: step {}", view.step));
            self.bar.tick();
        }
    }
    fn run_finished(&mut self, _bed: &Bed) {
        self.bar.finish_and_clear();
    }
}

impl Drop for RunProgress {
    /// A run that ends early (an error, Ctrl-C) leaves no bar behind.
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}
