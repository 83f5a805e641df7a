//! Live progress on standard error for long commands: one status line rewritten in
//! place, shown only when standard error is a terminal and the command is not writing
//! JSON (piped or `--json`: nothing from here). The engine tells of its steps through
//! closures of `SteadyProgress` and `StaticProgress`; what is shown is decided here.

use flutter_engine::aero::tsd::SteadyProgress;
use flutter_engine::aeroelastic::tsd::StaticProgress;
use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// Shortest interval between two redraws of the status line.
const REDRAW: Duration = Duration::from_millis(100);

/// A status line on standard error (see the module documentation).
#[derive(Debug)]
pub struct Progress {
    enabled: bool,
    shown: bool,
    last: Option<Instant>,
}

impl Progress {
    /// Progress for a command; `json`: the command writes JSON (then it stays quiet).
    pub fn new(json: bool) -> Progress {
        Progress {
            enabled: !json && std::io::stderr().is_terminal(),
            shown: false,
            last: None,
        }
    }

    /// Whether anything is shown.
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Rewrites the status line, at most every 100 ms unless `force`.
    pub fn status(&mut self, text: &str, force: bool) {
        self.status_with(force, || text.to_string());
    }

    /// As [`Progress::status`], making the text only when the line is redrawn (for
    /// callers told of every step of a solver).
    pub fn status_with(&mut self, force: bool, text: impl FnOnce() -> String) {
        if !self.enabled {
            return;
        }
        let now = Instant::now();
        if !force && self.last.is_some_and(|t| now.duration_since(t) < REDRAW) {
            return;
        }
        self.last = Some(now);
        let text = text();
        let mut e = std::io::stderr().lock();
        let _ = write!(e, "\r\x1b[2K{text}");
        let _ = e.flush();
        self.shown = true;
    }

    /// The status line of a steady TSD solution (`flutter steady`, `flutter static`):
    /// `what`, the steps and the residual relative to its peak against the tolerance
    /// (drawn at once on the first step, then at most every 100 ms).
    pub fn steady(&mut self, what: &str, p: &SteadyProgress) {
        self.status_with(p.steps == 1, || steady_text(what, p));
    }

    /// The status line of the static aeroelastic iteration (`flutter static`; drawn at
    /// once on the first iteration, then at most every 100 ms).
    pub fn static_iteration(&mut self, p: &StaticProgress) {
        self.status_with(p.iteration == 1, || {
            format!(
                "static aeroelastic (Eq. 32): iteration {} of at most {}, largest change of q {:.2e} (converged below {:.2e})",
                p.iteration, p.max_iterations, p.change, p.target
            )
        });
    }

    /// Removes the status line (before a normal line is written to standard error).
    pub fn clear(&mut self) {
        if self.shown {
            let mut e = std::io::stderr().lock();
            let _ = write!(e, "\r\x1b[2K");
            let _ = e.flush();
            self.shown = false;
        }
    }
}

/// The text of [`Progress::steady`].
fn steady_text(what: &str, p: &SteadyProgress) -> String {
    let relative = if p.peak > 0.0 {
        p.tested_residual / p.peak
    } else {
        0.0
    };
    format!(
        "{what}: step {} of at most {}, residual {relative:.2e} of its peak (converged below {:.0e})",
        p.steps, p.max_steps, p.tolerance
    )
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.clear();
    }
}
