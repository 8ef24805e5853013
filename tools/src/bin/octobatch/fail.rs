//! Failures: one line on stderr, `octobatch: <message>`, and a non-zero exit code.

use std::io::Write;
use std::process::ExitCode;

/// A subcommand's failure: its message and exit code.
#[derive(Debug)]
pub struct Fail {
    message: String,
    code: u8,
}

impl Fail {
    /// A failure with exit code 1.
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            code: 1,
        }
    }

    /// Prints `octobatch: <message>` on stderr and returns the exit code.
    pub fn report(&self) -> ExitCode {
        let line = self.message.lines().collect::<Vec<_>>().join(" ");
        let _ = writeln!(std::io::stderr(), "octobatch: {line}");
        ExitCode::from(self.code)
    }
}

impl From<octobatch::Error> for Fail {
    fn from(e: octobatch::Error) -> Self {
        Fail::new(e.message())
    }
}

/// Shorthand for a `Result` with a [`Fail`].
pub type Result<T> = std::result::Result<T, Fail>;

/// Reports a command-line parsing error as one line (exit code 2), or prints the help or the
/// version it stands for (exit code 0).
pub fn clap_error(e: &clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            }
        }
        _ => {
            // clap's message is its first paragraph; usage and hints follow a blank line.
            let text = e.render().to_string();
            let paragraph: Vec<&str> = text
                .lines()
                .take_while(|l| !l.trim().is_empty())
                .map(str::trim)
                .collect();
            let first = paragraph.join(" ");
            let first = first.strip_prefix("error: ").unwrap_or(&first);
            Fail {
                message: format!("{first} (see --help)"),
                code: 2,
            }
            .report()
        }
    }
}

/// Makes a panic (a bug, never expected on any input) print one line instead of a trace.
pub fn install_panic_hook() {
    std::panic::set_hook(Box::new(|info| {
        let what = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        let _ = writeln!(
            std::io::stderr(),
            "octobatch: internal error: {what}{at} (please report this)"
        );
    }));
}
