//! Progress bars (indicatif) on stderr, hidden with `--quiet`, `--json` or without a terminal.

use indicatif::{ProgressBar, ProgressStyle};

use crate::output::Output;

/// A bar over `len` items named `unit`, with a message slot for the rate.
pub fn bar(len: u64, unit: &str, out: &Output) -> ProgressBar {
    if !out.chatty() {
        return ProgressBar::hidden();
    }
    let template = format!("{{bar:30}} {{pos}}/{{len}} {unit} {{msg}} [{{elapsed_precise}}]");
    let style =
        ProgressStyle::with_template(&template).unwrap_or_else(|_| ProgressStyle::default_bar());
    ProgressBar::new(len).with_style(style)
}
