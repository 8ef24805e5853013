//! `octobatch info`: what a map, scan graph or point cloud holds.

use std::path::Path;
use std::process::ExitCode;

use serde_json::json;

use crate::args::InfoArgs;
use crate::fail::Result;
use crate::maps::read_map;
use crate::output::Output;
use crate::treestats::octomap_memory;
use octobatch::{Point3, Pose};
use octobatch_tools::text::TextLimits;
use octobatch_tools::{read_cloud_within, CloudFormat, ScanGraph};

/// Minimum, mean and maximum of a set of values, and how many there were.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Summary {
    /// Number of values.
    pub count: u64,
    /// Smallest value (0 without values).
    pub min: f64,
    /// Mean value (0 without values).
    pub mean: f64,
    /// Largest value (0 without values).
    pub max: f64,
}

impl Summary {
    /// The summary of `values`.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let (mut count, mut sum, mut min, mut max) = (0u64, 0.0, f64::INFINITY, f64::NEG_INFINITY);
        for v in values {
            count += 1;
            sum += v;
            min = min.min(v);
            max = max.max(v);
        }
        if count == 0 {
            return Self::default();
        }
        Self {
            count,
            min,
            mean: sum / count as f64,
            max,
        }
    }

    fn json(&self) -> serde_json::Value {
        json!({"count": self.count, "min": self.min, "mean": self.mean, "max": self.max})
    }

    fn text(&self, unit: &str) -> String {
        format!(
            "min {:.3}{unit}, mean {:.3}{unit}, max {:.3}{unit}",
            self.min, self.mean, self.max
        )
    }
}

fn is_finite(p: &Point3) -> bool {
    p.iter().all(|c| c.is_finite())
}

/// Distances of the finite points from the frame's origin (where the sensor sits).
fn ranges(points: &[Point3]) -> Summary {
    Summary::of(points.iter().filter(|p| is_finite(p)).map(|p| {
        let [x, y, z] = p.map(|c| c as f64);
        (x * x + y * y + z * z).sqrt()
    }))
}

/// Roll, pitch and yaw in radians of a quaternion `[w, x, y, z]` (OctoMap's `toEuler`).
pub fn euler(q: [f32; 4]) -> [f64; 3] {
    let [u, x, y, z] = q.map(|v| v as f64);
    let n = (u * u + x * x + y * y + z * z).sqrt();
    let s = if n > 0.0 { 2.0 / (n * n) } else { 0.0 };
    let (xs, ys, zs) = (x * s, y * s, z * s);
    let (ux, uy, uz) = (u * xs, u * ys, u * zs);
    let (xx, xy, xz) = (x * xs, x * ys, x * zs);
    let (yy, yz, zz) = (y * ys, y * zs, z * zs);
    let (m00, m10, m20, m21, m22) = (1.0 - (yy + zz), xy + uz, xz - uy, yz + ux, 1.0 - (xx + yy));
    [
        m21.atan2(m22),
        (-m20).atan2((m21 * m21 + m22 * m22).sqrt()),
        m10.atan2(m00),
    ]
}

/// The axis-aligned bounds of the finite points, transformed by `pose` when given.
fn bounds(points: &[Point3], pose: Option<&Pose>) -> Option<([f32; 3], [f32; 3])> {
    let mut it = points
        .iter()
        .filter(|p| is_finite(p))
        .map(|&p| pose.map_or(p, |t| t.transform(p)));
    let first = it.next()?;
    Some(it.fold((first, first), |(lo, hi), p| {
        (
            [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
            [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
        )
    }))
}

fn xyz(p: [f32; 3]) -> String {
    format!("({:.3}, {:.3}, {:.3})", p[0], p[1], p[2])
}

fn graph_info(path: &Path, out: &Output) -> Result<ExitCode> {
    let graph = ScanGraph::read(path)?;
    let total: usize = graph.nodes.iter().map(|n| n.points.len()).sum();
    let nonfinite: usize = graph
        .nodes
        .iter()
        .map(|n| n.points.iter().filter(|p| !is_finite(p)).count())
        .sum();
    let per_scan = Summary::of(graph.nodes.iter().map(|n| n.points.len() as f64));
    let all_ranges = Summary::of(graph.nodes.iter().flat_map(|n| {
        n.points.iter().filter(|p| is_finite(p)).map(|p| {
            let [x, y, z] = p.map(|c| c as f64);
            (x * x + y * y + z * z).sqrt()
        })
    }));
    let world = graph
        .nodes
        .iter()
        .filter_map(|n| bounds(&n.points, Some(&n.pose)))
        .reduce(|(a, b), (c, d)| {
            (
                [a[0].min(c[0]), a[1].min(c[1]), a[2].min(c[2])],
                [b[0].max(d[0]), b[1].max(d[1]), b[2].max(d[2])],
            )
        });
    let scans: Vec<_> = graph
        .nodes
        .iter()
        .map(|n| (n, ranges(&n.points), euler(n.pose.rotation)))
        .collect();
    out.result(
        || {
            let mut s = format!(
                "{}: scan graph, {} scans, {} edges, {total} points ({nonfinite} not finite)\n",
                path.display(),
                graph.nodes.len(),
                graph.edges.len()
            );
            s += &format!(
                "points per scan: min {}, mean {:.1}, max {}\n",
                per_scan.min, per_scan.mean, per_scan.max
            );
            s += &format!("range from the sensor: {}\n", all_ranges.text(" m"));
            if let Some((lo, hi)) = world {
                s += &format!("world bounds of the points: {} to {}\n", xyz(lo), xyz(hi));
            }
            s += &format!(
                "{:>6} {:>6} {:>8}  {:<30} {:<24} {}\n",
                "scan",
                "id",
                "points",
                "position x, y, z (m)",
                "roll, pitch, yaw (deg)",
                "range min / mean / max (m)"
            );
            for (i, (n, r, e)) in scans.iter().enumerate() {
                let deg = e.map(f64::to_degrees);
                s += &format!(
                    "{i:>6} {:>6} {:>8}  {:<30} {:<24} {:.3} / {:.3} / {:.3}\n",
                    n.id,
                    n.points.len(),
                    xyz(n.pose.translation),
                    format!("({:.1}, {:.1}, {:.1})", deg[0], deg[1], deg[2]),
                    r.min,
                    r.mean,
                    r.max
                );
            }
            s
        },
        || {
            json!({
                "file": path.display().to_string(),
                "format": "graph",
                "scans": graph.nodes.len(),
                "edges": graph.edges.len(),
                "points": total,
                "nonfinite_points": nonfinite,
                "points_per_scan": per_scan.json(),
                "ranges": all_ranges.json(),
                "bounds": world.map(|(lo, hi)| json!({"min": lo, "max": hi})),
                "nodes": scans.iter().map(|(n, r, e)| json!({
                    "id": n.id,
                    "points": n.points.len(),
                    "translation": n.pose.translation,
                    "rotation_wxyz": n.pose.rotation,
                    "roll_pitch_yaw": e,
                    "ranges": r.json(),
                })).collect::<Vec<_>>(),
            })
        },
    );
    Ok(ExitCode::SUCCESS)
}

fn cloud_info(path: &Path, limits: &TextLimits, out: &Output) -> Result<ExitCode> {
    let cloud = read_cloud_within(path, limits)?;
    let format = match cloud.format {
        CloudFormat::Pcd => "pcd",
        CloudFormat::Text => "text",
    };
    let nonfinite = cloud.points.iter().filter(|p| !is_finite(p)).count();
    let r = ranges(&cloud.points);
    let b = bounds(&cloud.points, None);
    out.result(
        || {
            let mut s = format!(
                "{}: {format} point cloud, {} points ({nonfinite} not finite)\n",
                path.display(),
                cloud.points.len()
            );
            if let Some(f) = &cloud.frame {
                let e = euler(f.rotation).map(f64::to_degrees);
                s += &format!(
                    "sensor pose (VIEWPOINT): position {}, roll, pitch, yaw ({:.1}, {:.1}, {:.1}) deg\n",
                    xyz(f.translation),
                    e[0],
                    e[1],
                    e[2]
                );
            }
            s += &format!("range from the sensor: {}\n", r.text(" m"));
            if let Some((lo, hi)) = b {
                s += &format!("bounds: {} to {}\n", xyz(lo), xyz(hi));
            }
            s
        },
        || {
            json!({
                "file": path.display().to_string(),
                "format": format,
                "points": cloud.points.len(),
                "nonfinite_points": nonfinite,
                "sensor_pose": cloud.frame.map(|f| json!({"translation": f.translation, "rotation_wxyz": f.rotation})),
                "ranges": r.json(),
                "bounds": b.map(|(lo, hi)| json!({"min": lo, "max": hi})),
            })
        },
    );
    Ok(ExitCode::SUCCESS)
}

fn map_info(path: &Path, out: &Output) -> Result<ExitCode> {
    let map = read_map(path)?;
    let (mut occupied, mut free, mut occ_volume, mut free_volume) = (0u64, 0u64, 0.0, 0.0);
    for leaf in map.leaves() {
        let v = leaf.size * leaf.size * leaf.size;
        if map.is_occupied(leaf.log_odds) {
            occupied += 1;
            occ_volume += v;
        } else {
            free += 1;
            free_volume += v;
        }
    }
    let bytes = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    let (lo, hi) = (map.metric_min(), map.metric_max());
    let leaves = map.num_leaf_nodes();
    out.result(
        || {
            format!(
                "{}: OctoMap tree, {bytes} bytes\n\
                 resolution: {} m\n\
                 nodes: {} ({leaves} leaves, {} inner)\n\
                 occupied leaves: {occupied} ({occ_volume:.3} m^3)\n\
                 free leaves: {free} ({free_volume:.3} m^3)\n\
                 bounds: ({:.3}, {:.3}, {:.3}) to ({:.3}, {:.3}, {:.3}) m, size {:.3} x {:.3} x {:.3} m\n\
                 memory: {} bytes as an octomap::OcTree, {} bytes as an octobatch::Map\n",
                path.display(),
                map.resolution(),
                map.size(),
                map.size() - leaves,
                lo[0],
                lo[1],
                lo[2],
                hi[0],
                hi[1],
                hi[2],
                hi[0] - lo[0],
                hi[1] - lo[1],
                hi[2] - lo[2],
                octomap_memory(&map),
                map.memory_usage()
            )
        },
        || {
            json!({
                "file": path.display().to_string(),
                "format": "octree",
                "bytes": bytes,
                "resolution": map.resolution(),
                "nodes": map.size(),
                "leaves": leaves,
                "occupied_leaves": occupied,
                "free_leaves": free,
                "occupied_volume": occ_volume,
                "free_volume": free_volume,
                "metric_min": lo,
                "metric_max": hi,
                "octomap_memory_bytes": octomap_memory(&map),
                "map_memory_bytes": map.memory_usage(),
            })
        },
    )
    ;
    Ok(ExitCode::SUCCESS)
}

/// Runs `octobatch info`.
pub fn run(args: &InfoArgs, out: &Output) -> Result<ExitCode> {
    let ext = args
        .file
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or_default()
        .to_ascii_lowercase();
    match ext.as_str() {
        "graph" => graph_info(&args.file, out),
        "bt" | "ot" => map_info(&args.file, out),
        _ => cloud_info(&args.file, &args.limits.limits(), out),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summaries_and_euler_angles() {
        let s = Summary::of([1.0, 2.0, 6.0]);
        assert_eq!((s.count, s.min, s.mean, s.max), (3, 1.0, 3.0, 6.0));
        assert_eq!(Summary::of([]), Summary::default());
        let yaw = Pose::from_xyz_rpy(0.0, 0.0, 0.0, 0.1, -0.2, 0.3);
        let e = euler(yaw.rotation);
        assert!(
            (e[0] - 0.1).abs() < 1e-6 && (e[1] + 0.2).abs() < 1e-6 && (e[2] - 0.3).abs() < 1e-6
        );
    }
}
