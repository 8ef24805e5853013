//! The readers of the `octobatch` command-line tool: OctoMap's ScanGraph (`.graph`), plain-text
//! point clouds (optionally bzip2-compressed) and PCL's PCD point clouds. The octree files
//! (`.bt`, `.ot`) are the library's own ([`octobatch::io::octree`]).
//!
//! Readers never trust a count read from a file for an allocation: memory grows only with the
//! bytes actually present, and every failure names what was being read and where.

#![warn(missing_docs)]

pub mod cloud;
pub mod graph;
pub mod pcd;
pub mod text;

pub use cloud::{read_cloud, read_cloud_within, Cloud, CloudFormat};
pub use graph::{ScanEdge, ScanGraph, ScanNode};
pub use pcd::{parse_pcd, read_pcd, PcdCloud, PcdData};

use std::path::Path;

use octobatch::{Error, ErrorKind, Result};

/// Reads the file `path` whole and parses its bytes with `parse`; every failure, reading or
/// parsing, names the file.
fn read_file<T>(path: &Path, parse: impl FnOnce(&[u8]) -> Result<T>) -> Result<T> {
    let data =
        std::fs::read(path).map_err(|e| Error::io(format!("cannot read {}", path.display()), e))?;
    parse(&data).map_err(|e| e.context(path.display()))
}

/// Makes room for `additional` more items in `v`, or fails with [`ErrorKind::OutOfMemory`]
/// naming `what`.
fn reserve<T>(v: &mut Vec<T>, additional: usize, what: &str) -> Result<()> {
    v.try_reserve(additional).map_err(|e| {
        let bytes = additional.saturating_mul(std::mem::size_of::<T>());
        Error::new(
            ErrorKind::OutOfMemory,
            format!("out of memory: {bytes} more bytes for {what} ({e})"),
        )
    })
}
