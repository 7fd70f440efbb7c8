//! `granrec`: turns errors into one line on stderr and a non-zero exit code;
//! the work is in the library.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = match granrec::app::cli::Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                // A reader that stopped reading (`granrec --help | head`)
                // wanted no more of it.
                let _ = granrec::app::output::print_text(&e.to_string());
                return ExitCode::SUCCESS;
            }
            // clap's message spans several lines; its first paragraph says
            // what is wrong (with the missing arguments, if any, on lines
            // of their own), the rest is usage.
            let text = e.to_string();
            let first: Vec<&str> = text
                .lines()
                .take_while(|l| !l.trim().is_empty())
                .map(str::trim)
                .collect();
            let first = first.join(" ");
            let first = first.trim_start_matches("error: ");
            let first = if first.is_empty() {
                "invalid arguments"
            } else {
                first
            };
            granrec::app::output::note_text(&format!(
                "granrec: error: {first} (see granrec --help)\n"
            ));
            return ExitCode::from(2);
        }
    };
    if let Err(e) = granrec::app::interrupt::install() {
        granrec::app::output::note_text(&format!("granrec: warning: {e:#}\n"));
    }
    match granrec::app::cli::main_with(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.is::<granrec::observe::Interrupted>() => {
            granrec::app::output::note_text(
                "granrec: interrupted; the recording was closed cleanly\n",
            );
            ExitCode::from(130)
        }
        Err(e) => {
            granrec::app::output::note_text(&format!(
                "granrec: error: {}\n",
                format!("{e:#}").replace('\n', " ")
            ));
            ExitCode::FAILURE
        }
    }
}
