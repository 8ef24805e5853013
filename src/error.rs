//! The crate's error type: a kind, a message and, for I/O failures, the `std::io::Error` behind
//! it. The C ABI maps each kind onto an `ob_status` (its own failures, a NULL argument or a
//! panic caught at the boundary, are the C ABI's: see [`crate::ffi`]).

use std::fmt;
use std::sync::Arc;

/// What went wrong. More kinds may be added; match with a wildcard arm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// An argument was not acceptable (NaN, a non-positive resolution, an unknown method, ...).
    InvalidArgument,
    /// A coordinate or key lies outside the tree's key range.
    OutOfRange,
    /// Reading or writing a file failed ([`std::error::Error::source`] is the `io::Error`).
    Io,
    /// A file or buffer is not in the expected format.
    Format,
    /// Memory for a size that the input asked for could not be allocated.
    OutOfMemory,
}

/// An error with its kind, a human-readable message and, for [`ErrorKind::Io`], its source.
#[derive(Clone, Debug)]
pub struct Error {
    kind: ErrorKind,
    message: String,
    source: Option<Arc<std::io::Error>>,
}

impl Error {
    /// Creates an error of `kind` with `message`.
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        Self {
            kind,
            message: message.into(),
            source: None,
        }
    }

    /// An [`ErrorKind::Io`] error: `message` says what was being done, and `source` why it
    /// failed (the message ends with it).
    pub fn io(message: impl Into<String>, source: std::io::Error) -> Self {
        Self {
            kind: ErrorKind::Io,
            message: format!("{}: {source}", message.into()),
            source: Some(Arc::new(source)),
        }
    }

    /// Shorthand for an [`ErrorKind::InvalidArgument`] error.
    pub fn invalid(message: impl Into<String>) -> Self {
        Self::new(ErrorKind::InvalidArgument, message)
    }

    /// Shorthand for an [`ErrorKind::OutOfRange`] error.
    pub fn out_of_range(message: impl Into<String>) -> Self {
        Self::new(ErrorKind::OutOfRange, message)
    }

    /// The same error with `context` before its message (the kind and source kept).
    pub fn context(mut self, context: impl fmt::Display) -> Self {
        self.message = format!("{context}: {}", self.message);
        self
    }

    /// The category of the error.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    /// The detailed message.
    pub fn message(&self) -> &str {
        &self.message
    }
}

/// Errors are equal when their kinds and messages are (the sources are not compared).
impl PartialEq for Error {
    fn eq(&self, other: &Self) -> bool {
        self.kind == other.kind && self.message == other.message
    }
}

impl Eq for Error {}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}: {}", self.kind, self.message)
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source
            .as_deref()
            .map(|e| e as &(dyn std::error::Error + 'static))
    }
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn io_errors_keep_their_source() {
        let e = Error::io(
            "cannot read x.bt",
            std::io::Error::from(std::io::ErrorKind::NotFound),
        );
        assert_eq!(e.kind(), ErrorKind::Io);
        assert!(e.message().starts_with("cannot read x.bt: "));
        let source = std::error::Error::source(&e).expect("a source");
        let io = source
            .downcast_ref::<std::io::Error>()
            .expect("an io::Error");
        assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
        let named = e.clone().context("map");
        assert!(named.message().starts_with("map: cannot read x.bt"));
        assert!(std::error::Error::source(&named).is_some());
        assert_eq!(e, e.clone());
    }
}
