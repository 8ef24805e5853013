//! A bounds-checked little-endian reader over a byte buffer that reports byte offsets.

use crate::error::{Error, ErrorKind, Result};

/// Reads values from `data` front to back; every failure is an [`ErrorKind::Format`] error naming
/// the value and its byte offset.
#[derive(Debug)]
pub struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    /// A reader at the start of `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Self { data, pos: 0 }
    }

    /// The byte offset of the next value.
    pub fn offset(&self) -> usize {
        self.pos
    }

    /// The bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    /// A format error about `what` at the current offset.
    pub fn error(&self, what: &str) -> Error {
        Error::new(
            ErrorKind::Format,
            format!("{what} at byte offset {}", self.pos),
        )
    }

    /// The next `n` bytes.
    pub fn bytes(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        if self.remaining() < n {
            return Err(Error::new(
                ErrorKind::Format,
                format!(
                    "truncated: {what} needs {n} bytes at byte offset {}, {} left",
                    self.pos,
                    self.remaining()
                ),
            ));
        }
        let b = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(b)
    }

    /// The next `N` bytes as an array.
    pub fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N]> {
        Ok(self.bytes(N, what)?.try_into().expect("length checked"))
    }

    /// A little-endian `u32`.
    pub fn u32(&mut self, what: &str) -> Result<u32> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    /// A little-endian `i32`.
    pub fn i32(&mut self, what: &str) -> Result<i32> {
        Ok(i32::from_le_bytes(self.array(what)?))
    }

    /// A little-endian `f32`.
    pub fn f32(&mut self, what: &str) -> Result<f32> {
        Ok(f32::from_le_bytes(self.array(what)?))
    }

    /// A little-endian `f64`.
    pub fn f64(&mut self, what: &str) -> Result<f64> {
        Ok(f64::from_le_bytes(self.array(what)?))
    }

    /// An empty vector with room for `count` items read from the file, but never for more than
    /// the remaining bytes could hold at `item_bytes` each; fails with
    /// [`ErrorKind::OutOfMemory`] (naming `what`) when even that much memory is not there.
    pub fn vec_for<T>(&self, count: u64, item_bytes: usize, what: &str) -> Result<Vec<T>> {
        let n = (count.min(usize::MAX as u64) as usize).min(self.remaining() / item_bytes.max(1));
        let mut v = Vec::new();
        crate::memory::reserve(&mut v, n, what)?;
        Ok(v)
    }
}
