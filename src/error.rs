//! The crate's error type: a kind that maps one-to-one onto the C ABI's status codes, and a message.

use std::fmt;

/// What went wrong, in the categories that the C ABI reports as `ob_status`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    /// A required pointer or handle was NULL.
    NullArgument,
    /// An argument was not acceptable (NaN, a non-positive resolution, an unknown method, ...).
    InvalidArgument,
    /// A coordinate or key lies outside the tree's key range.
    OutOfRange,
    /// Reading or writing a file failed.
    Io,
    /// A file or buffer is not in the expected format.
    Format,
    /// A panic was caught at the C ABI boundary.
    Panic,
    /// Memory for a size that the input asked for could not be allocated.
    OutOfMemory,
}

/// An error with its kind and a human-readable message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Error {
    kind: ErrorKind,
    message: String,
}

impl Error {
    /// Creates an error of `kind` with `message`.
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        Self {
            kind,
            message: message.into(),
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

    /// The category of the error.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    /// The detailed message.
    pub fn message(&self) -> &str {
        &self.message
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}: {}", self.kind, self.message)
    }
}

impl std::error::Error for Error {}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;
