//! Files: OctoMap's ScanGraph (`.graph`) and plain-text point clouds.
//!
//! Readers never trust a count read from a file for an allocation: memory grows only with the
//! bytes actually present, and every failure names what was being read and at which byte offset.

pub mod graph;
pub mod reader;
pub mod text;

pub use graph::{ScanEdge, ScanGraph, ScanNode};
