//! `octobatch graph2tree`: the job of OctoMap's `graph2tree`, with the same flags and the same
//! three files, byte for byte, batched in parallel.
//!
//! As graph2tree: every scan is moved into the world by its node's pose (unless `-g`), with the
//! sensor at the pose's origin; each is inserted with `insertPointCloud(scan, origin, maxrange,
//! lazy_eval = false, discretize)` (or ray by ray with `-simple`); with `-compressML` the tree
//! is converted to maximum likelihood and pruned after every scan. Then the tree is written as
//! `OUTPUT.ot`, converted to maximum likelihood, pruned, and written as `OUTPUT_ml.ot` and
//! `OUTPUT` (`.bt`).

use std::io::Write;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use serde_json::json;

use crate::args::Graph2treeArgs;
use crate::debian::{compare, output_files, with_suffix, Comparison};
use crate::fail::{Fail, Result};
use crate::output::Output;
use crate::progress;
use crate::scans::{is_graph, sensor_in_frame};
use crate::treestats::{full_grid_memory, octomap_memory, TreeStats};
use octobatch::map::{logodds, Occupancy};
use octobatch::{compute_ray_keys, Map, Options, Pose, Scan};
use octobatch_tools::text::TextLimits;
use octobatch_tools::{read_cloud_within, ScanGraph, ScanNode};

/// Checks the values graph2tree checks, in its order (NaN is rejected too).
fn validate(args: &Graph2treeArgs) -> Result<()> {
    if args.res.is_nan() || args.res <= 0.0 || args.res.is_infinite() {
        return Err(Fail::new(format!(
            "resolution must be positive, got {}",
            args.res
        )));
    }
    if let Some(c) = &args.clamping {
        let (min, max) = (c[0], c[1]);
        if !(min < max && min >= 0.0 && max <= 1.0) {
            return Err(Fail::new(format!(
                "clamping probabilities must satisfy 0 <= MIN < MAX <= 1, got {min} {max}"
            )));
        }
    }
    if let Some(s) = &args.sensor {
        let (miss, hit) = (s[0], s[1]);
        if !(miss < hit && miss >= 0.0 && hit <= 1.0) {
            return Err(Fail::new(format!(
                "sensor model probabilities must satisfy 0 <= MISS < HIT <= 1, got {miss} {hit}"
            )));
        }
        // OctoMap asserts these (Debian's graph2tree aborts).
        if logodds(hit) < 0.0 || logodds(miss) > 0.0 {
            return Err(Fail::new(format!(
                "sensor model probabilities must satisfy MISS <= 0.5 <= HIT, got {miss} {hit}"
            )));
        }
    }
    if args.maxrange.is_nan() {
        return Err(Fail::new("maxrange is not a number"));
    }
    Ok(())
}

/// The scans: a graph, or one point cloud as a graph of one node.
fn load(path: &Path, limits: &TextLimits) -> Result<ScanGraph> {
    if is_graph(path) {
        return Ok(ScanGraph::read(path)?);
    }
    let cloud = read_cloud_within(path, limits)?;
    Ok(ScanGraph {
        nodes: vec![ScanNode {
            id: 0,
            pose: cloud.frame.unwrap_or(Pose::IDENTITY),
            points: cloud.points,
        }],
        edges: Vec::new(),
    })
}

/// OctoMap's `ScanGraph::getNumPoints(max_id)`: points of the nodes up to the one with id
/// `max_id` (all when 0), as graph2tree reports them for `-n`.
fn num_points(graph: &ScanGraph, max_id: u32) -> usize {
    let mut n = 0;
    for node in &graph.nodes {
        n += node.points.len();
        if max_id > 0 && node.id == max_id {
            break;
        }
    }
    n
}

/// Sets the sensor model as graph2tree does: its defaults are the tree's own getters, and
/// every value goes through `setClampingThresMin/Max` and `setProbHit/Miss` (log-odds of the
/// probability; OctoMap accepts 0 and 1, which give infinite log-odds, and asserts that a hit
/// raises and a miss lowers the occupancy).
fn set_sensor_model(map: &mut Map, args: &Graph2treeArgs) -> Result<()> {
    let (min, max) = match &args.clamping {
        Some(c) => (c[0], c[1]),
        None => (map.clamping_thres_min(), map.clamping_thres_max()),
    };
    let (miss, hit) = match &args.sensor {
        Some(s) => (s[0], s[1]),
        None => (map.prob_miss(), map.prob_hit()),
    };
    let occ = Occupancy {
        prob_hit_log: logodds(hit),
        prob_miss_log: logodds(miss),
        occupancy_thres_log: map.occupancy().occupancy_thres_log,
        clamping_thres_min_log: logodds(min),
        clamping_thres_max_log: logodds(max),
    };
    Ok(map.set_occupancy(occ)?)
}

/// OctoMap's `insertPointCloudRays(scan, origin)`: ray by ray, every free cell and then the end
/// point updated at once (rays with an end outside the key range are skipped).
fn insert_rays(map: &mut Map, points: &[octobatch::Point3], origin: octobatch::Point3) {
    let keys = *map.keys();
    let hit = map.occupancy().prob_hit_log;
    let mut ray = Vec::new();
    for &p in points {
        if compute_ray_keys(&keys, origin, p, &mut ray).is_ok() {
            for &k in &ray {
                map.update_node_occupied(k, false, false);
            }
            map.update_node_point(p, hit, false);
        }
    }
}

/// Inserts one graph node as graph2tree does.
fn insert_node(map: &mut Map, node: &ScanNode, args: &Graph2treeArgs) -> octobatch::Result<()> {
    let pose = node.pose;
    if args.simple {
        if args.global {
            insert_rays(map, &node.points, pose.translation);
        } else {
            let world: Vec<_> = node.points.iter().map(|&p| pose.transform(p)).collect();
            insert_rays(map, &world, pose.transform(sensor_in_frame(&pose)));
        }
        return Ok(());
    }
    let scan = if args.global {
        Scan::new(&node.points, pose.translation)
    } else {
        Scan::new(&node.points, sensor_in_frame(&pose)).with_frame(pose)
    };
    map.insert_scan(&scan, args.maxrange, false, args.discretize)
}

/// The `-log` file: graph2tree's header, then one line per scan.
struct Log {
    file: std::io::BufWriter<std::fs::File>,
    path: String,
}

impl Log {
    fn create(args: &Graph2treeArgs, points: usize) -> Result<Self> {
        let path = &with_suffix(&args.output, ".log");
        let file = std::fs::File::create(path)
            .map_err(|e| Fail::new(format!("cannot write {}: {e}", path.display())))?;
        let mut log = Log {
            file: std::io::BufWriter::new(file),
            path: path.display().to_string(),
        };
        let compression = if args.compress_ml { 2 } else { 1 };
        log.write(&format!(
            "# Memory of processing {} over time\n# Resolution: {}; compression: {compression}; \
             scan endpoints: {points}\n# [scan number] [bytes octree] [bytes full 3D grid]\n",
            args.input.display(),
            octobatch::io::octree::format_g(args.res)
        ))?;
        Ok(log)
    }

    fn write(&mut self, s: &str) -> Result<()> {
        self.file
            .write_all(s.as_bytes())
            .map_err(|e| Fail::new(format!("cannot write {}: {e}", self.path)))
    }

    fn finish(mut self) -> Result<()> {
        self.file
            .flush()
            .map_err(|e| Fail::new(format!("cannot write {}: {e}", self.path)))
    }
}

/// What the insertion did.
struct Inserted {
    scans: usize,
    points: usize,
    seconds: f64,
}

fn insert_all(
    map: &mut Map,
    graph: &ScanGraph,
    args: &Graph2treeArgs,
    out: &Output,
) -> Result<Inserted> {
    let limit = if args.max_scans > 0 {
        graph.nodes.len().min(args.max_scans as usize)
    } else {
        graph.nodes.len()
    };
    let mut log = if args.log {
        let max_id = if args.max_scans > 0 {
            (args.max_scans - 1) as u32
        } else {
            0
        };
        Some(Log::create(args, num_points(graph, max_id))?)
    } else {
        None
    };
    let bar = progress::bar(limit as u64, "scans", out);
    let start = Instant::now();
    let mut points = 0;
    for (i, node) in graph.nodes.iter().take(limit).enumerate() {
        insert_node(map, node, args)
            .map_err(|e| Fail::new(format!("scan {i}: {}", e.message())))?;
        if args.compress_ml {
            map.to_max_likelihood();
            map.prune();
        }
        if let Some(log) = &mut log {
            log.write(&format!(
                "{} {} {}\n",
                i + 1,
                octomap_memory(map),
                full_grid_memory(map)
            ))?;
        }
        points += node.points.len();
        bar.inc(1);
        let rate = points as f64 / start.elapsed().as_secs_f64().max(1e-9);
        bar.set_message(format!("{:.2} M points/s", rate / 1e6));
    }
    let seconds = start.elapsed().as_secs_f64();
    bar.finish_and_clear();
    if let Some(log) = log {
        log.finish()?;
    }
    Ok(Inserted {
        scans: limit,
        points,
        seconds,
    })
}

/// Writes the three files; returns the statistics of the pruned and the max-likelihood tree.
fn write_files(map: &mut Map, bt: &Path) -> Result<(TreeStats, TreeStats)> {
    let [_, ot, ml] = output_files(bt);
    let write = |path: &Path, bytes: &[u8]| {
        std::fs::write(path, bytes)
            .map_err(|e| Fail::new(format!("cannot write {}: {e}", path.display())))
    };
    let full = map.full_bytes();
    let pruned = TreeStats::of(map, &full);
    write(&ot, &full)?;
    map.to_max_likelihood();
    map.prune();
    let full = map.full_bytes();
    let ml_stats = TreeStats::of(map, &full);
    write(&ml, &full)?;
    write(bt, &map.binary_bytes())?;
    Ok((pruned, ml_stats))
}

fn summary_text(
    args: &Graph2treeArgs,
    map: &Map,
    ins: &Inserted,
    total: f64,
    trees: &(TreeStats, TreeStats),
    cmp: Option<&Comparison>,
) -> String {
    let secs = ins.seconds.max(1e-9);
    let method = if args.simple {
        "ray by ray"
    } else {
        map.options().method.name()
    };
    let mut s = format!(
        "inserted {} scans, {} points in {:.3} s ({:.1} scans/s, {:.2} M points/s; {} threads, {method}); whole run {total:.3} s\n",
        ins.scans,
        ins.points,
        ins.seconds,
        ins.scans as f64 / secs,
        ins.points as f64 / secs / 1e6,
        map.threads()
    );
    s += "Pruned tree (lossless compression):\n";
    s += &trees.0.text();
    s += "Pruned max-likelihood tree (lossy compression):\n";
    s += &trees.1.text();
    let files = output_files(&args.output);
    s += &format!(
        "wrote {}, {} and {}\n",
        files[1].display(),
        files[2].display(),
        files[0].display()
    );
    if let Some(c) = cmp {
        s += &c.text(ins.seconds, total);
    }
    s
}

/// Runs `octobatch graph2tree`.
pub fn run(args: &Graph2treeArgs, out: &Output) -> Result<ExitCode> {
    let start = Instant::now();
    validate(args)?;
    if args.compare && !is_graph(&args.input) {
        return Err(Fail::new(
            "--compare needs a .graph input (Debian's graph2tree reads only scan graphs)",
        ));
    }
    if args.compress {
        out.note(
            "-compress no longer has an effect, incremental pruning is done during each insertion",
        );
    }
    let options = Options {
        threads: args.threads,
        method: args.method.into(),
        strict: false,
    };
    let mut map = Map::new(args.res, options)?;
    set_sensor_model(&mut map, args)?;
    let graph = load(&args.input, &args.limits.limits())?;
    let inserted = insert_all(&mut map, &graph, args, out)?;
    drop(graph);
    let trees = write_files(&mut map, &args.output)?;
    let total = start.elapsed().as_secs_f64();
    let cmp = if args.compare {
        Some(compare(args, &args.output)?)
    } else {
        None
    };
    out.result(
        || summary_text(args, &map, &inserted, total, &trees, cmp.as_ref()),
        || {
            let files = output_files(&args.output);
            json!({
                "input": args.input.display().to_string(),
                "files": files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
                "resolution": args.res,
                "threads": map.threads(),
                "method": if args.simple { "simple" } else { map.options().method.name() },
                "scans": inserted.scans,
                "points": inserted.points,
                "insert_seconds": inserted.seconds,
                "total_seconds": total,
                "scans_per_second": inserted.scans as f64 / inserted.seconds.max(1e-9),
                "points_per_second": inserted.points as f64 / inserted.seconds.max(1e-9),
                "pruned": trees.0.json(),
                "max_likelihood": trees.1.json(),
                "compare": cmp.as_ref().map(|c| c.json(inserted.seconds, total)),
            })
        },
    );
    Ok(match &cmp {
        Some(c) if !c.all_identical() => ExitCode::from(3),
        _ => ExitCode::SUCCESS,
    })
}
