//! `octobatch corridor`: the corridor benchmark set, generated in Rust exactly as the C++
//! generator (cpp_tests/bench/corridor.hpp) does: 66 scans simulated in Debian's geb079.bt with
//! the ray directions of the real scan.dat.
//!
//! Recipe: sensor at x = -4 + 0.45 i (i = 0..65, in `f32`), y = 0, z = 1, no rotation; one ray
//! along each scan.dat point, normalised as OctoMap's `Vector3::normalized`; `castRay(origin,
//! direction, ignoreUnknownCells = true, maxRange = 30)` in geb079.bt; every hit's end kept, in
//! the sensor frame (`end - origin`). Stored as a ScanGraph with the sensor poses.

use std::process::ExitCode;
use std::time::Instant;

use rayon::prelude::*;
use serde_json::json;

use crate::args::CorridorArgs;
use crate::fail::{Fail, Result};
use crate::output::Output;
use crate::progress;
use octobatch::ray::normalized;
use octobatch::{Map, Options, Point3, Pose};
use octobatch_tools::{text::read_points, ScanGraph, ScanNode};

/// The sensor origin of scan `i`: `point3d(-4.0f + 0.45f * i, 0, 1)`.
pub fn sensor_origin(i: u32) -> Point3 {
    [-4.0f32 + 0.45f32 * i as f32, 0.0, 1.0]
}

/// The points of one simulated scan, in the sensor frame.
fn simulate(map: &Map, origin: Point3, directions: &[Point3]) -> Vec<Point3> {
    directions
        .par_iter()
        .with_min_len(1024)
        .filter_map(|&d| {
            let hit = map.cast_ray(origin, d, true, 30.0);
            match (hit.hit, hit.end) {
                (true, Some(e)) => Some([e[0] - origin[0], e[1] - origin[1], e[2] - origin[2]]),
                _ => None,
            }
        })
        .collect()
}

/// Runs `octobatch corridor`.
pub fn run(args: &CorridorArgs, out: &Output) -> Result<ExitCode> {
    let start = Instant::now();
    let mut map = Map::new(0.1, Options::default())?;
    map.read_binary_file(&args.map)
        .map_err(|e| Fail::new(format!("{}: {}", args.map, e.message())))?;
    let directions: Vec<Point3> = read_points(&args.pattern)?
        .into_iter()
        .map(normalized)
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .map_err(|e| Fail::new(format!("cannot start {} threads: {e}", args.threads)))?;
    let bar = progress::bar(args.scans as u64, "scans", out);
    let mut graph = ScanGraph::default();
    for i in 0..args.scans {
        let origin = sensor_origin(i);
        let points = pool.install(|| simulate(&map, origin, &directions));
        graph.nodes.push(ScanNode {
            id: i,
            pose: Pose {
                translation: origin,
                rotation: [1.0, 0.0, 0.0, 0.0],
            },
            points,
        });
        bar.inc(1);
    }
    bar.finish_and_clear();
    graph.write(&args.output)?;
    let points: usize = graph.nodes.iter().map(|n| n.points.len()).sum();
    let seconds = start.elapsed().as_secs_f64();
    out.result(
        || {
            format!(
                "wrote {}: {} scans, {} points per scan on average ({seconds:.2} s)\n",
                args.output.display(),
                graph.nodes.len(),
                points / graph.nodes.len().max(1)
            )
        },
        || {
            json!({
                "output": args.output.display().to_string(),
                "scans": graph.nodes.len(),
                "points": points,
                "seconds": seconds,
            })
        },
    );
    Ok(ExitCode::SUCCESS)
}
