//! Where results go: a text summary on stdout, or with `--json` one JSON object; nothing but
//! errors with `--quiet`. Writing to a closed pipe (`octobatch info x | head`) is not an error.

use std::io::Write;

/// The output settings of one run.
#[derive(Clone, Copy, Debug)]
pub struct Output {
    quiet: bool,
    json: bool,
}

impl Output {
    /// Output as `--quiet` and `--json` ask.
    pub fn new(quiet: bool, json: bool) -> Self {
        Self { quiet, json }
    }

    /// True when progress bars and informational messages are to be shown.
    pub fn chatty(&self) -> bool {
        !self.quiet && !self.json
    }

    /// Prints the result: `json` with `--json` (even with `--quiet`), else `text` unless
    /// `--quiet`.
    pub fn result(&self, text: impl FnOnce() -> String, json: impl FnOnce() -> serde_json::Value) {
        if self.json {
            write_stdout(&format!("{:#}\n", json()));
        } else if !self.quiet {
            write_stdout(&text());
        }
    }

    /// A note on stderr (`octobatch: <message>`), unless `--quiet` or `--json`.
    pub fn note(&self, message: &str) {
        if self.chatty() {
            let _ = writeln!(std::io::stderr(), "octobatch: {message}");
        }
    }
}

/// Writes `s` to stdout, ignoring a closed pipe.
pub fn write_stdout(s: &str) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(s.as_bytes()).and_then(|_| out.flush());
}
