//! Files: OctoMap's `.bt` and `.ot` octree files, and the bounds-checked byte reader that readers
//! of binary files share.
//!
//! Readers never trust a count read from a file for an allocation: memory grows only with the
//! bytes actually present, and every failure names what was being read and where. (The readers
//! of scans, ScanGraph, text and PCD clouds, are the command-line tool's: the crate
//! `octobatch-tools` in `tools/`.)

pub mod octree;
pub mod reader;
