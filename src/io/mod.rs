//! Files: OctoMap's ScanGraph (`.graph`), plain-text point clouds (optionally bzip2) and PCL's
//! PCD point clouds.
//!
//! Readers never trust a count read from a file for an allocation: memory grows only with the
//! bytes actually present, and every failure names what was being read and where.

pub mod cloud;
pub mod graph;
pub mod octree;
pub mod pcd;
pub mod reader;
pub mod text;

pub use cloud::{read_cloud, read_cloud_within, Cloud, CloudFormat};
pub use graph::{ScanEdge, ScanGraph, ScanNode};
pub use pcd::{parse_pcd, read_pcd, PcdCloud, PcdData};
