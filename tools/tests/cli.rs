//! The `octobatch` command line, run as a user runs it: help, one-line errors, and the jobs of
//! OctoMap's tools checked against Debian's own: `graph2tree` writes byte-identical files on
//! spherical_scan.graph and on the corridor set, `corridor` the C++ generator's set (see
//! cpp_tests/bench), `info` prints the statistics that Debian's `graph2tree` prints about the
//! maps it wrote, `compare` the leaf count and KL divergence of Debian's `compare_octrees`, and
//! the pictures are PNGs. Tests that need Debian's data or tools skip with a message naming the
//! package (tests/common), and fail under CI=true.

#[path = "../../tests/common/mod.rs"]
mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use octobatch::Pose;
use octobatch_tools::{ScanGraph, ScanNode};

use common::debian_data as data;

/// Debian's graph2tree (octomap-tools), where tests call it after `graph2tree_installed`.
const GRAPH2TREE: &str = "/usr/bin/graph2tree";

fn graph2tree_installed() -> bool {
    common::debian_tool("graph2tree").is_some()
}

/// A fresh scratch directory for one test, removed when the test passed (kept for a look when
/// it failed).
struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn scratch(test: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("octobatch-cli-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Scratch(dir)
}

fn octobatch(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_octobatch"))
        .args(args)
        .output()
        .expect("runs octobatch")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs octobatch and expects success.
fn ok(args: &[&str]) -> Output {
    let o = octobatch(args);
    assert!(
        o.status.success(),
        "octobatch {args:?} failed: {}",
        stderr(&o)
    );
    o
}

/// Runs octobatch with `--json` and parses the summary.
fn json(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["--json"];
    all.extend_from_slice(args);
    let o = ok(&all);
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{args:?}: bad JSON ({e}): {}", stdout(&o)))
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The three files graph2tree writes for `bt`.
fn map_files(bt: &Path) -> [PathBuf; 3] {
    let with = |suffix: &str| PathBuf::from(format!("{}{suffix}", bt.display()));
    [bt.to_path_buf(), with(".ot"), with("_ml.ot")]
}

/// What Debian's graph2tree prints about a tree it built ("Tree size: N nodes (L leafs).",
/// "Memory: M byte", "Size: X x Y x Z m^3").
#[derive(Clone, Copy, Debug)]
struct Graph2treeStats {
    nodes: u64,
    leaves: u64,
    memory: u64,
    size: [f64; 3],
}

/// The statistics in graph2tree's output of its pruned tree (written to `.ot`) and of its pruned
/// max-likelihood tree (written to `.bt` and `_ml.ot`).
fn graph2tree_stats(out: &str) -> [Graph2treeStats; 2] {
    let section = |title: &str| -> Graph2treeStats {
        let at = out
            .find(title)
            .unwrap_or_else(|| panic!("graph2tree printed no '{title}': {out}"));
        let mut lines = out[at..].lines();
        let mut field = |prefix: &str| -> String {
            let line = lines
                .find(|l| l.starts_with(prefix))
                .unwrap_or_else(|| panic!("no '{prefix}' after '{title}': {out}"));
            line[prefix.len()..].to_string()
        };
        let tree = field("Tree size: ");
        let words: Vec<&str> = tree.split_whitespace().collect();
        let memory = field("Memory: ");
        let size = field("Size: ");
        let size: Vec<f64> = size
            .trim_end_matches("m^3")
            .split(" x ")
            .map(|v| v.trim().parse().unwrap())
            .collect();
        Graph2treeStats {
            nodes: words[0].parse().unwrap(),
            leaves: words[2].trim_start_matches('(').parse().unwrap(),
            memory: memory.split_whitespace().next().unwrap().parse().unwrap(),
            size: [size[0], size[1], size[2]],
        }
    };
    [
        section("Pruned tree (lossless compression)"),
        section("Pruned max-likelihood tree (lossy compression)"),
    ]
}

/// Whether `ours` equals `theirs`, a number C++ printed with its default 6 significant digits.
fn same_as_printed(ours: f64, theirs: f64) -> bool {
    (ours - theirs).abs() <= 6e-6 * theirs.abs().max(ours.abs()) + 1e-12
}

/// Checks that `octobatch info` on each file graph2tree wrote for `bt` prints the statistics
/// graph2tree printed of that tree: nodes, leaves, OctoMap's memoryUsage() and the metric size.
fn assert_info_agrees_with_graph2tree(bt: &Path, stats: &[Graph2treeStats; 2]) {
    let [bt, ot, ml] = map_files(bt);
    for (file, st) in [(bt, stats[1]), (ot, stats[0]), (ml, stats[1])] {
        let v = json(&["info", s(&file)]);
        let what = format!("octobatch info {}: {v}\ngraph2tree: {st:?}", file.display());
        assert_eq!(v["nodes"].as_u64(), Some(st.nodes), "{what}");
        assert_eq!(v["leaves"].as_u64(), Some(st.leaves), "{what}");
        assert_eq!(
            v["octomap_memory_bytes"].as_u64(),
            Some(st.memory),
            "{what}"
        );
        for i in 0..3 {
            let size = v["metric_max"][i].as_f64().unwrap() - v["metric_min"][i].as_f64().unwrap();
            assert!(same_as_printed(size, st.size[i]), "size {i}: {what}");
        }
    }
}

/// Runs Debian's graph2tree and ours with the same flags; asserts the files are identical and
/// that `octobatch info` on Debian's files prints what Debian's graph2tree printed about them.
fn assert_graph2tree_identical(dir: &Path, input: &Path, flags: &[&str], ours_extra: &[&str]) {
    let (theirs, ours) = (dir.join("debian.bt"), dir.join("ours.bt"));
    let mut args = vec!["-i", s(input), "-o", s(&theirs)];
    args.extend_from_slice(flags);
    let o = Command::new(GRAPH2TREE).args(&args).output().unwrap();
    assert!(o.status.success(), "graph2tree {args:?}: {}", stderr(&o));
    let mut args = vec!["--quiet", "graph2tree", "-i", s(input), "-o", s(&ours)];
    args.extend_from_slice(flags);
    args.extend_from_slice(ours_extra);
    ok(&args);
    for (a, b) in map_files(&theirs).iter().zip(map_files(&ours)) {
        let (x, y) = (std::fs::read(a).unwrap(), std::fs::read(&b).unwrap());
        assert!(
            x == y,
            "{flags:?} {ours_extra:?}: {} differs from graph2tree's",
            b.display()
        );
    }
    if flags.contains(&"-log") {
        let logs = [theirs.clone(), ours]
            .map(|p| std::fs::read_to_string(format!("{}.log", p.display())).unwrap());
        let input_line = |l: &str| l.replace(s(input), "INPUT");
        assert_eq!(
            input_line(&logs[0]),
            input_line(&logs[1]),
            "{flags:?}: the -log files differ"
        );
    }
    assert_info_agrees_with_graph2tree(&theirs, &graph2tree_stats(&stdout(&o)));
}

/// What Debian's compare_octrees reports on two `.ot` files: the leaf counts of the trees
/// expanded to full depth (one count when they agree, both from its error when they do not) and
/// the KL divergence (only when the counts agree).
#[derive(Debug, PartialEq)]
struct CompareOctrees {
    leaves: [u64; 2],
    kld: Option<f64>,
}

fn compare_octrees(tool: &Path, a: &Path, b: &Path) -> CompareOctrees {
    let o = Command::new(tool).args([a, b]).output().unwrap();
    let (out, err) = (stdout(&o), stderr(&o));
    let after = |text: &str, prefix: &str| {
        text.lines()
            .find_map(|l| l.split_once(prefix).map(|(_, v)| v.trim().to_string()))
    };
    if let Some(sizes) = after(&err, "Octrees have different size: ") {
        let (x, y) = sizes.split_once("!=").unwrap();
        assert_ne!(o.status.code(), Some(0), "{err}");
        return CompareOctrees {
            leaves: [x.trim().parse().unwrap(), y.trim().parse().unwrap()],
            kld: None,
        };
    }
    assert!(
        o.status.success(),
        "compare_octrees {a:?} {b:?}: {out}{err}"
    );
    let n: u64 = after(&out, "Expanded num. leafs: ")
        .unwrap_or_else(|| panic!("{out}"))
        .parse()
        .unwrap();
    let kld = after(&out, "KLD: ").map(|v| v.parse().unwrap());
    assert!(kld.is_some(), "compare_octrees printed no KLD: {out}{err}");
    CompareOctrees {
        leaves: [n, n],
        kld,
    }
}

/// Checks `octobatch compare a b` against Debian's compare_octrees: the same cells known to each
/// map at full depth and, where compare_octrees gets that far, the same KL divergence. Returns
/// octobatch's report.
fn assert_compare_agrees(tool: &Path, a: &Path, b: &Path) -> serde_json::Value {
    let theirs = compare_octrees(tool, a, b);
    let o = octobatch(&["--json", "compare", s(a), s(b)]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("compare {a:?} {b:?}: {e}: {}", stderr(&o)));
    let what = format!("compare {a:?} {b:?}: {v}\ncompare_octrees: {theirs:?}");
    let cells = [v["cells"][0].as_u64(), v["cells"][1].as_u64()];
    assert_eq!(cells, theirs.leaves.map(Some), "{what}");
    if let Some(kld) = theirs.kld {
        assert!(same_as_printed(v["kld"].as_f64().unwrap(), kld), "{what}");
    }
    assert_eq!(o.status.success(), v["equal"] == true, "{what}");
    v
}

#[test]
fn help_explains_every_subcommand_and_option() {
    let top = stdout(&ok(&["--help"]));
    let subcommands = [
        "graph2tree",
        "info",
        "compare",
        "corridor",
        "render",
        "distribution",
        "bench",
    ];
    for sub in subcommands {
        assert!(top.contains(sub), "top-level help names {sub}");
        let help = stdout(&ok(&[sub, "--help"]));
        assert!(
            help.contains("Usage: octobatch"),
            "{sub} --help has a usage line"
        );
        let mut lines = help.lines().peekable();
        while let Some(line) = lines.next() {
            let t = line.trim_start();
            if line.starts_with("  ") && t.starts_with('-') {
                let described = t.split("  ").filter(|w| !w.trim().is_empty()).count() > 1
                    || lines.peek().is_some_and(|n| n.starts_with("          "));
                assert!(
                    described,
                    "{sub} --help: option without a description: {line}"
                );
            }
        }
    }
    assert!(stdout(&ok(&["--version"])).contains(env!("CARGO_PKG_VERSION")));
}

/// Expects a failure with one line on stderr, `octobatch: ...`, and no panic.
fn assert_one_line_error(args: &[&str], expect: &str) {
    let o = octobatch(args);
    let err = stderr(&o);
    assert!(!o.status.success(), "{args:?} should fail");
    assert_eq!(err.lines().count(), 1, "{args:?}: one line, got {err:?}");
    assert!(err.starts_with("octobatch: "), "{args:?}: {err}");
    assert!(
        err.contains(expect),
        "{args:?}: expected '{expect}' in {err}"
    );
    assert!(
        !err.contains("panicked") && !err.contains("internal error"),
        "{args:?}: {err}"
    );
}

#[test]
fn bad_input_gives_a_one_line_error() {
    let dir = scratch("errors");
    let corrupt = dir.join("corrupt.graph");
    std::fs::write(&corrupt, [7u8; 37]).unwrap();
    let bad_bt = dir.join("bad.bt");
    std::fs::write(
        &bad_bt,
        b"# Octomap OcTree binary file\nid OcTree\nsize 9\nres 0.1\ndata\n\x03",
    )
    .unwrap();
    let empty = dir.join("empty.txt");
    std::fs::write(&empty, "no points here\n").unwrap();
    let (c, b, e) = (s(&corrupt), s(&bad_bt), s(&empty));
    let out = s(&dir);
    let out_bt = format!("{out}/x.bt");
    let o = out_bt.as_str();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["bogus"], "unrecognized subcommand"),
        (vec!["graph2tree", "-o", o], "required"),
        (
            vec!["graph2tree", "-i", c, "-o", o, "--frobnicate"],
            "unexpected argument",
        ),
        (
            vec!["graph2tree", "-i", c, "-o", o, "-res", "0"],
            "resolution must be positive",
        ),
        (
            vec!["graph2tree", "-i", c, "-o", o, "-res", "-0.1"],
            "resolution must be positive",
        ),
        (
            vec!["graph2tree", "-i", c, "-o", o, "-res", "abc"],
            "invalid value",
        ),
        (
            vec!["graph2tree", "-i", c, "-o", o, "-clamping", "0.9", "0.1"],
            "clamping",
        ),
        (
            vec!["graph2tree", "-i", c, "-o", o, "-clamping", "0.1", "1.5"],
            "clamping",
        ),
        (
            vec!["graph2tree", "-i", c, "-o", o, "-clamping", "0.1"],
            "2 values",
        ),
        (
            vec!["graph2tree", "-i", c, "-o", o, "-sensor", "0.7", "0.4"],
            "sensor model",
        ),
        (
            vec!["graph2tree", "-i", c, "-o", o, "-sensor", "0.2", "0.3"],
            "sensor model",
        ),
        (
            vec!["graph2tree", "-i", c, "-o", o, "-sensor", "-0.1", "0.7"],
            "sensor model",
        ),
        (
            vec!["graph2tree", "-i", c, "-o", o, "--threads", "5000"],
            "threads",
        ),
        (
            vec!["graph2tree", "-i", "/nonexistent.graph", "-o", o],
            "cannot read",
        ),
        (vec!["graph2tree", "-i", c, "-o", o], "corrupt.graph"),
        (
            vec!["graph2tree", "-i", e, "-o", o, "--compare"],
            "--compare needs a .graph",
        ),
        (vec!["info", "/nonexistent.bt"], "cannot read"),
        (vec!["info", b], "bad.bt"),
        (vec!["info", c], "corrupt.graph"),
        (vec!["compare", b, b], "bad.bt"),
        (vec!["render", b, "-o", o], "PNG"),
        (
            vec!["render", b, "-o", "/nonexistent/dir/x.png"],
            "does not exist",
        ),
        (vec!["distribution", e, "-o", "/tmp/x.png"], "no rays"),
        (vec!["distribution", e, "--threads", "0"], "invalid value"),
        (vec!["distribution", e, "--method", "auto"], "invalid value"),
        (
            vec!["bench", "--bench-bin", "/nonexistent/bench"],
            "not found",
        ),
        (vec!["bench", "--no-run", "--csv", e], "no column"),
    ];
    for (args, expect) in cases {
        assert_one_line_error(&args, expect);
    }
}

#[test]
fn graph2tree_on_spherical_scan_is_byte_identical_to_debian() {
    let (Some(graph), true) = (data("spherical_scan.graph"), graph2tree_installed()) else {
        return;
    };
    let dir = scratch("spherical");
    let cases: [(&[&str], &[&str]); 9] = [
        (&[], &[]),
        (&["-res", "0.05"], &["--threads", "1"]),
        (
            &["-res", "0.05"],
            &["--threads", "2", "--method", "kd_balanced"],
        ),
        (&["-simple"], &[]),
        (&["-discretize", "-m", "3"], &["--method", "shared"]),
        (&["-compressML", "-log"], &["--method", "kd_midpoint"]),
        (&["-clamping", "0.2", "0.9", "-sensor", "0.45", "0.8"], &[]),
        (&["-g", "-m", "4.0"], &["--method", "serial"]),
        (&["-n", "1", "-clamping", "0", "1", "-compress"], &[]),
    ];
    for (flags, ours) in cases {
        assert_graph2tree_identical(&dir, &graph, flags, ours);
    }
}

#[test]
fn graph2tree_compare_reports_identical_files_and_speed() {
    let (Some(graph), true) = (data("spherical_scan.graph"), graph2tree_installed()) else {
        return;
    };
    let dir = scratch("compare-flag");
    let bt = dir.join("map.bt");
    let v = json(&[
        "graph2tree",
        "-i",
        s(&graph),
        "-o",
        s(&bt),
        "--compare",
        "-log",
    ]);
    assert_eq!(v["compare"]["identical"], true, "{v}");
    assert_eq!(v["compare"]["files"].as_array().unwrap().len(), 4);
    assert!(v["compare"]["graph2tree_insert_seconds"].as_f64().unwrap() > 0.0);
    assert_eq!(v["scans"], 1);
    assert_eq!(v["pruned"]["nodes"], v["max_likelihood"]["nodes"]);
    let text = stdout(&ok(&[
        "graph2tree",
        "-i",
        s(&graph),
        "-o",
        s(&bt),
        "--compare",
    ]));
    assert!(
        text.contains("faster") && text.contains("identical"),
        "{text}"
    );
}

/// Scans of the corridor set to use: all 66 in optimised builds, two in unoptimised ones
/// (where casting them takes about 5 s a scan).
const CORRIDOR_SCANS: &str = if cfg!(octobatch_unoptimized) {
    "2"
} else {
    "66"
};

#[test]
fn corridor_set_graph2tree_is_byte_identical_to_debian() {
    let (Some(map), Some(pattern), true) = (
        data("geb079.bt"),
        data("scan.dat.bz2"),
        graph2tree_installed(),
    ) else {
        return;
    };
    let dir = scratch("corridor");
    let graph = dir.join("corridor.graph");
    let v = json(&[
        "corridor",
        "-o",
        s(&graph),
        "--map",
        s(&map),
        "--pattern",
        s(&pattern),
        "--scans",
        CORRIDOR_SCANS,
    ]);
    assert_eq!(v["scans"].to_string(), CORRIDOR_SCANS);
    let read = ScanGraph::read(&graph).unwrap();
    assert!(
        read.nodes.iter().all(|n| n.points.len() > 70_000),
        "most rays hit the corridor"
    );
    assert_eq!(read.nodes[1].pose.translation, [-3.55, 0.0, 1.0]);
    assert_graph2tree_identical(&dir, &graph, &["-res", "0.1"], &[]);
    assert_graph2tree_identical(
        &dir,
        &graph,
        &["-res", "0.05", "-n", "3"],
        &["--threads", "2"],
    );
}

/// The Rust generator's first scans equal those of the C++ generator's corridor set (ctest's
/// corridor_cli compares all 66 byte for byte). Ignored by a plain `cargo test`, since ctest
/// makes the set: scripts/test.sh runs it after ctest with `OCTOBATCH_CORRIDOR_GRAPH` set.
#[test]
#[ignore = "needs OCTOBATCH_CORRIDOR_GRAPH (the corridor.graph that ctest writes)"]
fn corridor_set_equals_the_cpp_generators() {
    let Some(reference) = common::corridor_graph() else {
        return;
    };
    let (Some(map), Some(pattern)) = (data("geb079.bt"), data("scan.dat.bz2")) else {
        return;
    };
    let dir = scratch("corridor-reference");
    let graph = dir.join("corridor.graph");
    ok(&[
        "--quiet",
        "corridor",
        "-o",
        s(&graph),
        "--map",
        s(&map),
        "--pattern",
        s(&pattern),
        "--scans",
        "6",
    ]);
    let read = ScanGraph::read(&graph).unwrap();
    let reference = ScanGraph::read(&reference).unwrap();
    assert_eq!(read.nodes.len(), 6);
    assert_eq!(
        read.nodes[..],
        reference.nodes[..6],
        "equal to the C++ generator's"
    );
}

#[test]
fn a_point_cloud_file_is_a_graph_of_one_scan() {
    if !graph2tree_installed() {
        return;
    }
    let dir = scratch("cloud-input");
    let points: Vec<[f32; 3]> = (0..400)
        .map(|i| {
            let a = i as f32 * 0.05;
            [3.0 * a.cos(), 3.0 * a.sin(), 0.5 + (i % 7) as f32 * 0.1]
        })
        .collect();
    let mut pcd = format!(
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {}\nHEIGHT 1\n\
         VIEWPOINT 1 2 0.5 1 0 0 0\nPOINTS {}\nDATA binary\n",
        points.len(),
        points.len()
    )
    .into_bytes();
    for p in &points {
        for c in p {
            pcd.extend_from_slice(&c.to_le_bytes());
        }
    }
    let cloud = dir.join("ring.pcd");
    std::fs::write(&cloud, pcd).unwrap();
    let graph = dir.join("ring.graph");
    ScanGraph {
        nodes: vec![ScanNode {
            id: 0,
            pose: Pose {
                translation: [1.0, 2.0, 0.5],
                rotation: [1.0, 0.0, 0.0, 0.0],
            },
            points,
        }],
        edges: vec![],
    }
    .write(&graph)
    .unwrap();
    let (from_graph, from_cloud) = (dir.join("g.bt"), dir.join("c.bt"));
    ok(&[
        "--quiet",
        "graph2tree",
        "-i",
        s(&graph),
        "-o",
        s(&from_graph),
    ]);
    ok(&[
        "--quiet",
        "graph2tree",
        "-i",
        s(&cloud),
        "-o",
        s(&from_cloud),
    ]);
    assert_eq!(
        std::fs::read(&from_graph).unwrap(),
        std::fs::read(&from_cloud).unwrap()
    );
    assert_graph2tree_identical(&dir, &graph, &[], &[]);
}

/// Runs Debian's graph2tree; returns what it printed about its trees.
fn debian_graph2tree(input: &Path, bt: &Path, flags: &[&str]) -> [Graph2treeStats; 2] {
    let mut args = vec!["-i", s(input), "-o", s(bt)];
    args.extend_from_slice(flags);
    let o = Command::new(GRAPH2TREE).args(&args).output().unwrap();
    assert!(o.status.success(), "graph2tree {args:?}: {}", stderr(&o));
    graph2tree_stats(&stdout(&o))
}

#[test]
fn info_prints_the_statistics_of_debians_graph2tree() {
    let (Some(graph), true) = (data("spherical_scan.graph"), graph2tree_installed()) else {
        return;
    };
    let dir = scratch("info");
    let g = json(&["info", s(&graph)]);
    assert_eq!(
        (
            g["format"].as_str(),
            g["scans"].as_u64(),
            g["points"].as_u64()
        ),
        (Some("graph"), Some(1), Some(10201)),
        "graph2tree read 10201 data points in 1 node"
    );
    let r = g["ranges"]["mean"].as_f64().unwrap();
    assert!(
        (r - 4.01).abs() < 0.01,
        "spherical scan: 4 m ranges, got {r}"
    );
    let flags: [&[&str]; 4] = [
        &[],
        &["-res", "0.05", "-m", "2"],
        &[
            "-res",
            "0.2",
            "-clamping",
            "0.3",
            "0.8",
            "-sensor",
            "0.4",
            "0.9",
        ],
        &["-discretize", "-compressML"],
    ];
    for (i, flags) in flags.into_iter().enumerate() {
        let bt = dir.join(format!("map{i}.bt"));
        let stats = debian_graph2tree(&graph, &bt, flags);
        assert_info_agrees_with_graph2tree(&bt, &stats);
    }
    let bt = dir.join("map0.bt");
    let b = json(&["info", s(&bt)]);
    assert!(b["occupied_leaves"].as_u64().unwrap() > 0 && b["free_leaves"].as_u64().unwrap() > 0);
    assert!(stdout(&ok(&["info", s(&bt)])).contains("resolution: 0.1 m"));
    let quiet = ok(&["--quiet", "info", s(&graph)]);
    assert!(quiet.stdout.is_empty() && quiet.stderr.is_empty());
}

#[test]
fn compare_agrees_with_debians_compare_octrees() {
    let (Some(graph), Some(geb), true, Some(tool)) = (
        data("spherical_scan.graph"),
        data("geb079.bt"),
        graph2tree_installed(),
        common::debian_tool("compare_octrees"),
    ) else {
        return;
    };
    let dir = scratch("compare");
    // Maps from Debian's graph2tree (compare_octrees reads .ot files only).
    let build = |name: &str, flags: &[&str]| {
        let bt = dir.join(name);
        debian_graph2tree(&graph, &bt, flags);
        map_files(&bt)
    };
    let [bt, ot, ml] = build("map.bt", &[]);
    let [_, sensor, _] = build("sensor.bt", &["-sensor", "0.45", "0.8"]);
    let [_, coarse, _] = build("coarse.bt", &["-m", "2"]);

    // The max-likelihood tree keeps occupancy, not log-odds: the same cells, a positive KLD,
    // which compare_octrees sums in the first map's direction.
    let v = assert_compare_agrees(&tool, &ot, &ml);
    assert_eq!(v["equal"], false);
    assert_eq!(v["occupancy_differs"]["leaves"], 0, "{v}");
    assert!(v["log_odds_differ"]["leaves"].as_u64().unwrap() > 0);
    assert!(v["largest_difference"]["log_odds"].as_f64().unwrap() > 0.0);
    let back = assert_compare_agrees(&tool, &ml, &ot);
    assert_ne!(back["kld"], v["kld"]);
    // Another sensor model: the same cells, other log-odds.
    let v = assert_compare_agrees(&tool, &ot, &sensor);
    assert!(v["kld"].as_f64().unwrap() > 0.0, "{v}");
    assert_compare_agrees(&tool, &sensor, &ml);
    // Equal maps: KLD 0.
    let v = assert_compare_agrees(&tool, &ml, &ml);
    assert_eq!(
        (v["equal"].as_bool(), v["kld"].as_f64()),
        (Some(true), Some(0.0))
    );
    // A map of fewer points knows fewer cells: compare_octrees stops at the different sizes.
    let v = assert_compare_agrees(&tool, &ot, &coarse);
    assert!(v["cells_only_first"].as_u64().unwrap() > 0, "{v}");
    assert!(stdout(&octobatch(&["compare", s(&ot), s(&coarse)])).contains("different"));
    // The .bt and the max-likelihood .ot hold the same map.
    let v = json(&["compare", s(&bt), s(&ml)]);
    assert_eq!(
        (v["equal"].as_bool(), v["kld"].as_f64()),
        (Some(true), Some(0.0))
    );

    // geb079.bt as a .ot (Debian's convert_octree), 1.1 million cells at full depth.
    let Some(convert) = common::debian_tool("convert_octree") else {
        return;
    };
    let geb_ot = dir.join("geb079.ot");
    let o = Command::new(convert)
        .arg(&geb)
        .arg(&geb_ot)
        .output()
        .unwrap();
    assert!(o.status.success(), "convert_octree: {}", stderr(&o));
    let v = assert_compare_agrees(&tool, &geb_ot, &geb_ot);
    assert!(v["cells"][0].as_u64().unwrap() > 1_000_000, "{v}");
}

/// Width and height of a PNG file (its IHDR chunk), after checking the signature.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{} is a PNG", path.display());
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

#[test]
fn pictures_are_pngs() {
    let dir = scratch("pictures");
    let cloud = dir.join("cloud.txt");
    let text: String = (0..2000)
        .map(|i| {
            let (a, e) = (i as f32 * 0.0314, (i % 40) as f32 * 0.02 - 0.4);
            format!("{} {} {}\n", 5.0 * a.cos(), 5.0 * a.sin(), 5.0 * e)
        })
        .collect();
    std::fs::write(&cloud, text).unwrap();
    let rays = dir.join("rays.png");
    let v = json(&[
        "distribution",
        s(&cloud),
        "--threads",
        "6",
        "-o",
        s(&rays),
        "--width",
        "900",
        "--height",
        "500",
    ]);
    assert_eq!(
        (v["threads"].as_u64(), v["rays"].as_u64()),
        (Some(6), Some(2000))
    );
    assert!(v["imbalance"].as_f64().unwrap() >= 1.0);
    assert_eq!(png_size(&rays), (900, 500));
    ok(&[
        "--quiet",
        "distribution",
        s(&cloud),
        "--threads",
        "3",
        "--method",
        "kd_midpoint",
        "-o",
        s(&rays),
    ]);

    let csv = dir.join("bench.csv");
    let mut rows = String::from(
        "dataset,resolution,kind,method,threads,scans,total_s,distribute_s,batch_s,update_s,fps\n",
    );
    for (res, base) in [(0.1, 20.0), (0.05, 8.0)] {
        rows += &format!("corridor,{res},insert,octomap,1,66,1,0,0.5,0.5,{base}\n");
        for m in ["shared", "kd_balanced", "auto"] {
            for t in [1, 2, 4, 8] {
                rows += &format!(
                    "corridor,{res},insert,{m},{t},66,1,0,0.5,0.5,{}\n",
                    base * (1.0 + t as f64 * 0.4)
                );
            }
        }
    }
    std::fs::write(&csv, rows).unwrap();
    let plot = dir.join("scaling.png");
    let v = json(&["bench", "--no-run", "--csv", s(&csv), "--plot", s(&plot)]);
    assert_eq!(v["rows"].as_array().unwrap().len(), 26);
    assert_eq!(png_size(&plot), (1280, 440), "two panels side by side");
    assert_one_line_error(
        &[
            "bench",
            "--no-run",
            "--csv",
            s(&csv),
            "--plot",
            s(&plot),
            "--kind",
            "batch",
        ],
        "no 'batch' rows",
    );

    let Some(geb) = data("geb079.bt") else {
        return;
    };
    let map = dir.join("map.png");
    let v = json(&["render", s(&geb), "-o", s(&map), "--size", "600"]);
    assert_eq!(v["pixels"][0], 600);
    let (w, h) = png_size(&map);
    assert!(w > 600 && h > 200, "{w} x {h}");
    let v = json(&["render", s(&geb), "-o", s(&map), "--slice", "1.0"]);
    assert!(v["occupied_leaves"].as_u64().unwrap() > 0);
    let v2 = json(&["render", s(&geb), "-o", s(&map), "--max-z", "2.0"]);
    assert!(v2["height_range"][1].as_f64().unwrap() <= 2.1);
}
