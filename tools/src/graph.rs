//! OctoMap's ScanGraph files (`ScanGraph::writeBinary` / `readBinary`): scans with their poses.
//!
//! Layout, little-endian: `u32 n`, `n` nodes, `u32 m`, `m` edges. A node is its point cloud
//! (`u32` count, then per point `i32 3` and three `f64`), its pose (translation as `i32 3` and
//! three `f64`, rotation as `i32 4` and four `f64` w, x, y, z) and its `u32` id. An edge is two
//! `u32` node ids, a pose and an `f64` weight. OctoMap stores the values as `f32` in memory, so
//! they are read back to `f32` and written from `f32`, as OctoMap does.

use std::path::Path;

use octobatch::io::reader::Reader;
use octobatch::Point3;
use octobatch::Pose;
use octobatch::{Error, ErrorKind, Result};

/// One scan of a graph: points in the sensor frame and the pose of that frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanNode {
    /// The node's id.
    pub id: u32,
    /// The pose of the scan's frame in the world.
    pub pose: Pose,
    /// The points, in the scan's frame.
    pub points: Vec<Point3>,
}

/// A constraint between two nodes.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanEdge {
    /// Id of the first node.
    pub first: u32,
    /// Id of the second node.
    pub second: u32,
    /// The relative pose of the second node in the first's frame.
    pub constraint: Pose,
    /// The edge's weight.
    pub weight: f64,
}

/// A sequence of scans with poses, as `octomap::ScanGraph`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ScanGraph {
    /// The scans, in file order.
    pub nodes: Vec<ScanNode>,
    /// The constraints between scans.
    pub edges: Vec<ScanEdge>,
}

/// Bytes of one point on file.
const POINT_BYTES: usize = 4 + 3 * 8;
/// Bytes of one pose on file.
const POSE_BYTES: usize = 4 + 3 * 8 + 4 + 4 * 8;

fn read_vector<const N: usize>(r: &mut Reader, what: &str) -> Result<[f32; N]> {
    let offset = r.offset();
    let n = r.i32(what)?;
    if n != N as i32 {
        return Err(Error::new(
            ErrorKind::Format,
            format!("{what}: expected {N} components, found {n} at byte offset {offset}"),
        ));
    }
    let mut v = [0f32; N];
    for c in &mut v {
        *c = r.f64(what)? as f32;
    }
    Ok(v)
}

fn read_pose(r: &mut Reader, what: &str) -> Result<Pose> {
    Ok(Pose {
        translation: read_vector::<3>(r, what)?,
        rotation: read_vector::<4>(r, what)?,
    })
}

fn write_vector(out: &mut Vec<u8>, v: &[f32]) {
    out.extend_from_slice(&(v.len() as i32).to_le_bytes());
    for &c in v {
        out.extend_from_slice(&(c as f64).to_le_bytes());
    }
}

fn write_pose(out: &mut Vec<u8>, pose: &Pose) {
    write_vector(out, &pose.translation);
    write_vector(out, &pose.rotation);
}

impl ScanGraph {
    /// Parses a graph from the bytes of a `.graph` file.
    pub fn from_bytes(data: &[u8]) -> Result<Self> {
        let mut r = Reader::new(data);
        let n = r.u32("node count")?;
        let mut nodes = r.vec_for(n as u64, 4 + POSE_BYTES + 4, "the graph's nodes")?;
        for i in 0..n {
            let count = r.u32(&format!("point count of node {i}"))?;
            let mut points = r.vec_for(count as u64, POINT_BYTES, "a node's points")?;
            // One message for all the node's points, not one formatted per point.
            let what = format!("point of node {i}");
            for _ in 0..count {
                points.push(read_vector::<3>(&mut r, &what)?);
            }
            let pose = read_pose(&mut r, &format!("pose of node {i}"))?;
            let id = r.u32(&format!("id of node {i}"))?;
            nodes.push(ScanNode { id, pose, points });
        }
        // The ids that edges may name: a hash set, so that the edges take time in proportion to
        // their count, whatever ids they name.
        let ids: std::collections::HashSet<u32> = nodes.iter().map(|n| n.id).collect();
        let m = r.u32("edge count")?;
        let mut edges = r.vec_for(m as u64, 8 + POSE_BYTES + 8, "the graph's edges")?;
        for i in 0..m {
            let what = format!("edge {i}");
            let first = r.u32(&what)?;
            let second = r.u32(&what)?;
            for id in [first, second] {
                if !ids.contains(&id) {
                    return Err(r.error(&format!("{what} names node {id}, which does not exist,")));
                }
            }
            let constraint = read_pose(&mut r, &what)?;
            let weight = r.f64(&what)?;
            edges.push(ScanEdge {
                first,
                second,
                constraint,
                weight,
            });
        }
        if r.remaining() != 0 {
            return Err(r.error(&format!(
                "{} unexpected bytes after the last edge",
                r.remaining()
            )));
        }
        Ok(Self { nodes, edges })
    }

    /// Reads a `.graph` file.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        crate::read_file(path.as_ref(), Self::from_bytes)
    }

    /// The bytes OctoMap's `ScanGraph::writeBinary` writes for this graph.
    pub fn to_bytes(&self) -> Vec<u8> {
        let points: usize = self.nodes.iter().map(|n| n.points.len()).sum();
        let mut out =
            Vec::with_capacity(8 + points * POINT_BYTES + self.nodes.len() * (8 + POSE_BYTES));
        out.extend_from_slice(&(self.nodes.len() as u32).to_le_bytes());
        for node in &self.nodes {
            out.extend_from_slice(&(node.points.len() as u32).to_le_bytes());
            for p in &node.points {
                write_vector(&mut out, p);
            }
            write_pose(&mut out, &node.pose);
            out.extend_from_slice(&node.id.to_le_bytes());
        }
        out.extend_from_slice(&(self.edges.len() as u32).to_le_bytes());
        for e in &self.edges {
            out.extend_from_slice(&e.first.to_le_bytes());
            out.extend_from_slice(&e.second.to_le_bytes());
            write_pose(&mut out, &e.constraint);
            out.extend_from_slice(&e.weight.to_le_bytes());
        }
        out
    }

    /// Writes the graph as a `.graph` file.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        std::fs::write(path, self.to_bytes())
            .map_err(|e| Error::io(format!("cannot write {}", path.display()), e))
    }
}
