//! Scans from files, placed in the world as OctoMap's `graph2tree` places them.

use std::path::Path;

use octobatch::{Point3, Pose, Scan};
use octobatch_tools::text::TextLimits;
use octobatch_tools::{read_cloud_within, ScanGraph};

use crate::fail::{Fail, Result};

/// Where the sensor sits in a graph node's frame, as `graph2tree` computes it:
/// `pose.inv().transform(pose.trans())`, in OctoMap's `f32` arithmetic (about the origin).
pub fn sensor_in_frame(pose: &Pose) -> Point3 {
    pose.inverse().transform(pose.translation)
}

/// One scan's points and where they were taken: in the frame `frame` (None: the world) with
/// the sensor at `origin` of that frame.
#[derive(Clone, Debug)]
pub struct OwnedScan {
    /// The points.
    pub points: Vec<Point3>,
    /// The sensor origin, in the points' frame.
    pub origin: Point3,
    /// The frame's pose in the world.
    pub frame: Option<Pose>,
}

impl OwnedScan {
    /// The scan as the batching API takes it.
    pub fn scan(&self) -> Scan<'_> {
        let s = Scan::new(&self.points, self.origin);
        match self.frame {
            Some(f) => s.with_frame(f),
            None => s,
        }
    }
}

/// True when the file is a scan graph by its name.
pub fn is_graph(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("graph"))
}

/// Scan `node` of a graph file, or the one scan of a point cloud file.
pub fn read_scan(path: &Path, node: usize, limits: &TextLimits) -> Result<OwnedScan> {
    if is_graph(path) {
        let mut graph = ScanGraph::read(path)?;
        let n = graph.nodes.len();
        if node >= n {
            return Err(Fail::new(format!(
                "{}: no scan {node} (the graph has {n} scans, 0 to {})",
                path.display(),
                n.saturating_sub(1)
            )));
        }
        let node = graph.nodes.swap_remove(node);
        Ok(OwnedScan {
            origin: sensor_in_frame(&node.pose),
            frame: Some(node.pose),
            points: node.points,
        })
    } else {
        let cloud = read_cloud_within(path, limits)?;
        Ok(OwnedScan {
            points: cloud.points,
            origin: [0.0; 3],
            frame: cloud.frame,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sensor_sits_at_the_frame_origin() {
        let pose = Pose::from_xyz_rpy(1.5, -2.0, 0.7, 0.3, 0.2, -1.1);
        let s = sensor_in_frame(&pose);
        assert!(s.iter().all(|c| c.abs() < 1e-5), "{s:?}");
        let t = Pose {
            translation: [-4.0, 0.0, 1.0],
            rotation: [1.0, 0.0, 0.0, 0.0],
        };
        assert_eq!(t.transform(sensor_in_frame(&t)), t.translation);
    }
}
