//! Makes the seed corpora of the fuzz targets from Debian's OctoMap data (`liboctomap-dev`'s
//! examples: geb079.bt, scan.dat.bz2, spherical_scan.graph): small slices of the real files,
//! files the library writes from them, and a few inputs built by hand, into
//! `<out>/<target>/<name>` (default `fuzz/corpus`). Run by `scripts/fuzz-corpus.sh`.
//!
//! Every seed is a few kilobytes at most, so that libFuzzer's default input size (the largest
//! seed) keeps executions short. The output is the same on every run: no randomness but a fixed
//! generator.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use octobatch::{Map, OcTreeKey, Options, Point3, Pose};
use octobatch_fuzz::{c_abi_calls, Case, MAX_CALLS, OPS};
use octobatch_tools::{ScanEdge, ScanGraph};

const DATA: &str = "/usr/share/doc/liboctomap-dev/examples/data";

/// The largest seed written.
const MAX_SEED: usize = 24 * 1024;

struct Corpus {
    root: PathBuf,
    count: usize,
    bytes: usize,
}

impl Corpus {
    fn add(&mut self, target: &str, name: &str, data: &[u8]) {
        assert!(
            data.len() <= MAX_SEED,
            "seed {target}/{name} has {} bytes",
            data.len()
        );
        let dir = self.root.join(target);
        std::fs::create_dir_all(&dir).expect("corpus directory");
        std::fs::write(dir.join(name), data).expect("seed");
        self.count += 1;
        self.bytes += data.len();
    }
}

fn options() -> Options {
    Options {
        threads: 1,
        ..Options::default()
    }
}

/// A fixed xorshift generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    fn bytes(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| self.next() as u8).collect()
    }
}

fn scan_text(data: &Path) -> String {
    let compressed = std::fs::read(data.join("scan.dat.bz2")).expect("scan.dat.bz2");
    let mut text = String::new();
    bzip2::read::MultiBzDecoder::new(&compressed[..])
        .read_to_string(&mut text)
        .expect("scan.dat.bz2 decompresses");
    text
}

fn bzip2(data: &[u8]) -> Vec<u8> {
    let mut enc = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::fast());
    enc.write_all(data).expect("compress");
    enc.finish().expect("compress")
}

/// A map of the leaves of `tree` in the box of `side` cells from `lo` (pruned leaves filled
/// cell by cell), each at the clamping bound of its occupancy.
fn cut(tree: &Map, lo: OcTreeKey, side: u16) -> Map {
    let hi = OcTreeKey::new(lo.k[0] + side - 1, lo.k[1] + side - 1, lo.k[2] + side - 1);
    let mut out = Map::new(tree.resolution(), options()).expect("map");
    for leaf in tree.leaves_bounded(16, Some((lo, hi))) {
        let cells = 1u32 << (16 - leaf.depth);
        let start = |i: usize| (leaf.key.k[i] as u32).saturating_sub(cells / 2);
        let update = if tree.is_occupied(leaf.log_odds) {
            10.0
        } else {
            -10.0
        };
        for z in start(2)..start(2) + cells {
            for y in start(1)..start(1) + cells {
                for x in start(0)..start(0) + cells {
                    let inside = |v: u32, i: usize| v >= lo.k[i] as u32 && v <= hi.k[i] as u32;
                    if inside(x, 0) && inside(y, 1) && inside(z, 2) {
                        let k = OcTreeKey::new(x as u16, y as u16, z as u16);
                        out.update_node(k, update, false);
                    }
                }
            }
        }
    }
    out
}

/// The legacy `.bt` header (`int32 3`, `f64` resolution, `u32` size) before `.bt` node data.
fn legacy(bt: &[u8], map: &Map) -> Vec<u8> {
    let start = bt
        .windows(6)
        .position(|w| w == b"\ndata\n")
        .expect("data line")
        + 6;
    let mut out = 3i32.to_le_bytes().to_vec();
    out.extend_from_slice(&map.resolution().to_le_bytes());
    out.extend_from_slice(&(map.size() as u32).to_le_bytes());
    out.extend_from_slice(&bt[start..]);
    out
}

fn trees(c: &mut Corpus, data: &Path, scan: &[Point3]) {
    let geb = std::fs::read(data.join("geb079.bt")).expect("geb079.bt");
    let mut tree = Map::new(0.1, options()).expect("map");
    tree.read_binary(&geb).expect("geb079.bt reads");
    // Prefixes of the real file: its header, then truncated node data.
    for n in [120, 400, 1024, 4096] {
        c.add("bt", &format!("geb079-prefix-{n}"), &geb[..n]);
    }
    // Boxes of geb079, written as .bt and .ot: real structure, a few kilobytes.
    let leaves: Vec<_> = tree.leaves().filter(|l| l.depth == 16).collect();
    for (i, side) in [(1, 8u16), (2, 12), (3, 16)] {
        let centre = leaves[leaves.len() * i / 4].key;
        let lo = OcTreeKey::new(
            centre.k[0] - side / 2,
            centre.k[1] - side / 2,
            centre.k[2] - side / 2,
        );
        let mut part = cut(&tree, lo, side);
        let ot = part.full_bytes();
        if ot.len() <= MAX_SEED {
            c.add("ot", &format!("geb079-box-{side}"), &ot);
        }
        let mut bt = Vec::new();
        part.write_binary(&mut bt).expect("write .bt");
        if bt.len() <= MAX_SEED {
            c.add("bt", &format!("geb079-box-{side}"), &bt);
            if side == 8 {
                c.add("bt", "geb079-box-8-legacy-header", &legacy(&bt, &part));
            }
        }
    }
    // A scan cut from scan.dat inserted at 1 m: free space, pruned nodes and occupied ends.
    let mut map = Map::new(1.0, options()).expect("map");
    let points: Vec<Point3> = scan.iter().step_by(800).copied().collect();
    map.insert_point_cloud(&points, [0.0; 3], -1.0, false, false)
        .expect("insert");
    c.add("ot", "scan-1m", &map.full_bytes());
    c.add("bt", "scan-1m-const", &map.binary_bytes());
    // The same with lazy evaluation: inner nodes not updated.
    let mut lazy = Map::new(1.0, options()).expect("map");
    lazy.insert_point_cloud(&points, [0.0; 3], -1.0, true, false)
        .expect("insert");
    c.add("ot", "scan-1m-lazy", &lazy.full_bytes());
    // An empty tree and a single leaf.
    let empty = Map::new(0.05, options()).expect("map");
    c.add("bt", "empty", &empty.binary_bytes());
    c.add("ot", "empty", &empty.full_bytes());
    let mut one = Map::new(0.05, options()).expect("map");
    one.update_node_occupied(OcTreeKey::new(32768, 32768, 32768), true, false);
    c.add("bt", "one-leaf", &one.binary_bytes());
    c.add("ot", "one-leaf", &one.full_bytes());
    // A -0.0 log-odds, as only a file can hold it.
    let mut ot = one.full_bytes();
    let start = ot.windows(6).position(|w| w == b"\ndata\n").expect("data") + 6;
    ot[start..start + 4].copy_from_slice(&(-0.0f32).to_le_bytes());
    c.add("ot", "negative-zero-root", &ot);
}

fn graphs(c: &mut Corpus, data: &Path) {
    let bytes = std::fs::read(data.join("spherical_scan.graph")).expect("spherical_scan.graph");
    let graph = ScanGraph::from_bytes(&bytes).expect("spherical_scan.graph reads");
    c.add("graph", "spherical-prefix-2048", &bytes[..2048]);
    // The first scan with a few of its points, as a graph of 1 to 3 nodes (Debian's file has
    // one node: the others are copies with their own ids and poses), chained by edges.
    let first = &graph.nodes[0];
    for (nodes, points) in [(1u32, 16), (2, 40), (3, 8)] {
        let mut g = ScanGraph::default();
        for id in 0..nodes {
            let mut node = first.clone();
            node.id = id * 7 + 1;
            node.pose.translation[0] += id as f32 * 0.75;
            node.points = first
                .points
                .iter()
                .step_by(97)
                .take(points)
                .copied()
                .collect();
            g.nodes.push(node);
        }
        for id in 1..nodes {
            g.edges.push(ScanEdge {
                first: (id - 1) * 7 + 1,
                second: id * 7 + 1,
                constraint: Pose {
                    translation: [0.75, 0.0, 0.0],
                    rotation: [1.0, 0.0, 0.0, 0.0],
                },
                weight: 1.0,
            });
        }
        c.add("graph", &format!("spherical-{nodes}-nodes"), &g.to_bytes());
    }
    c.add("graph", "empty", &ScanGraph::default().to_bytes());
}

fn pcd_header(fields: &str, size: &str, kind: &str, n: usize, data: &str) -> String {
    let count = vec!["1"; fields.split(' ').count()].join(" ");
    format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {fields}\nSIZE {size}\n\
         TYPE {kind}\nCOUNT {count}\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\n\
         DATA {data}\n"
    )
}

fn pcds(c: &mut Corpus, scan: &[Point3]) {
    let points: Vec<Point3> = scan.iter().step_by(3001).take(24).copied().collect();
    let n = points.len();
    let mut ascii = pcd_header("x y z rgb", "4 4 4 4", "F F F F", n, "ascii");
    for p in &points {
        ascii += &format!("{} {} {} 4.2108e+06\n", p[0], p[1], p[2]);
    }
    c.add("pcd", "scan-ascii", ascii.as_bytes());
    let mut binary = pcd_header("x y z intensity", "4 4 4 2", "F F F U", n, "binary").into_bytes();
    for (i, p) in points.iter().enumerate() {
        for v in p {
            binary.extend_from_slice(&v.to_le_bytes());
        }
        binary.extend_from_slice(&(i as u16).to_le_bytes());
    }
    c.add("pcd", "scan-binary", &binary);
    // Mixed types and x y z out of order, as doubles and integers.
    let mut mixed = pcd_header("z label x y", "8 1 4 2", "F I F I", 4, "binary").into_bytes();
    for i in 0..4i16 {
        mixed.extend_from_slice(&(i as f64 * 0.5).to_le_bytes());
        mixed.push(i as u8);
        mixed.extend_from_slice(&(-(i as f32)).to_le_bytes());
        mixed.extend_from_slice(&(i * 100).to_le_bytes());
    }
    c.add("pcd", "mixed-binary", &mixed);
    // Organized, with NaN points and a viewpoint, as PCL writes depth images.
    let organized = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n\
                     WIDTH 2\nHEIGHT 2\nVIEWPOINT 1 2 3 0.6 0 0 0.8\nPOINTS 4\nDATA ascii\n\
                     1 2 3\nnan nan nan\n4 5 6\n-7 -8 -9\n";
    c.add("pcd", "organized-nan", organized.as_bytes());
    let compressed = pcd_header("x y z", "4 4 4", "F F F", 2, "binary_compressed");
    c.add("pcd", "binary-compressed", compressed.as_bytes());
    c.add(
        "pcd",
        "old-header",
        b"VERSION .5\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n",
    );
}

fn texts(c: &mut Corpus, data: &Path, text: &str) {
    let lines: Vec<&str> = text.lines().collect();
    let head = lines[..40].join("\n") + "\n";
    c.add("text", "scan-head", head.as_bytes());
    // Ending in a byte that selects the two-member bzip2 check (see text()).
    c.add("text", "scan-head-space", (head.clone() + " ").as_bytes());
    let middle = lines[40_000..40_060].join("\r\n");
    c.add("text", "scan-middle-crlf", middle.as_bytes());
    c.add("text", "scan-head-bz2", &bzip2(head.as_bytes()));
    let two = [
        bzip2(&head.as_bytes()[..100]),
        bzip2(&head.as_bytes()[100..]),
    ]
    .concat();
    c.add("text", "scan-head-two-members", &two);
    let bz = std::fs::read(data.join("scan.dat.bz2")).expect("scan.dat.bz2");
    c.add("text", "scan-bz2-prefix-4096", &bz[..4096]);
    let odd =
        "# a header line\nNODE 0 0 0\n1 2 3 extra values\n4 5\nnan inf -inf\n1e40 -1e-50 0x10\n\
               -0 +1.5 .5\n\n   7 8 9   \n";
    c.add("text", "odd-lines", odd.as_bytes());
}

fn scans(c: &mut Corpus, data: &Path, scan: &[Point3]) {
    // Rays from scan.dat at coarse resolutions (the decoder keeps points within 48 cells).
    let points: Vec<Point3> = scan.iter().step_by(1400).copied().collect();
    for (res, maxrange) in [
        (3, None),
        (4, None),
        (4, Some(40)),
        (2, Some(80)),
        (7, None),
    ] {
        let name = format!(
            "scan-res{res}{}",
            maxrange.map_or(String::new(), |m| format!("-maxrange{m}"))
        );
        c.add(
            "compute_update",
            &name,
            &Case::encode(res, maxrange, &points),
        );
    }
    // spherical_scan.graph's first scan, in its sensor frame.
    let graph = ScanGraph::read(data.join("spherical_scan.graph")).expect("graph");
    let first: Vec<Point3> = graph.nodes[0].points.iter().step_by(200).copied().collect();
    c.add(
        "compute_update",
        "spherical-res4",
        &Case::encode(4, None, &first),
    );
    // With every flag: discretize, strict, a box, a frame and maxrange.
    let mut all = Case::encode(3, Some(60), &points[..40]);
    all[0] |= 0xf8;
    c.add("compute_update", "all-flags", &all);
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for i in 0..4 {
        c.add("compute_update", &format!("random-{i}"), &rng.bytes(300));
    }
}

fn sequences(c: &mut Corpus, scan: &[Point3]) {
    // Map operation sequences: op bytes as map_ops decodes them (see src/map_ops.rs).
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let mut insert = vec![0u8];
    for chunk in scan.chunks(3000).take(3) {
        // insert_point_cloud around the centre (res 0.1): origin, 24 points, no maxrange.
        insert.extend_from_slice(&[10, 128, 128, 128, 24]);
        for p in chunk.iter().take(24) {
            for v in p {
                insert.push((128.0 + v * 160.0).clamp(0.0, 255.0) as u8);
            }
        }
        insert.extend_from_slice(&[0, 0]);
    }
    // prune, .ot and .bt round trips, expand, update_inner_occupancy
    insert.extend_from_slice(&[14, 22, 23, 15, 17]);
    c.add("map_ops", "scan-inserts", &insert);
    // Boxes (parallel apply with two threads), lazily and not, then whole-tree operations.
    let boxes = [
        3u8, 7, 0, 0, 17, 17, 17, 0x11, 0x11, 3, 3, 3, 14, 0x87, 4, 4, 17, 17, 17, 0, 0,
    ];
    let mut b = boxes.to_vec();
    b.extend_from_slice(&[8, 9, 9, 10, 10, 10, 12, 14, 16, 23, 22, 15, 18]);
    c.add("map_ops", "boxes", &b);
    for i in 0..6 {
        c.add("map_ops", &format!("random-{i}"), &rng.bytes(200));
    }
    // C ABI call sequences (see src/c_abi.rs): each call is its op byte, a byte of valid
    // pointers, then its arguments. A map, an updater, a batch, a scan, an apply, buffers,
    // files, changed keys and leaves.
    let mut abi = vec![
        25, 0xff, 0, 0, 4, 0, // ob_map_new(0.1, 1 thread, auto)
        66, 0xff, 1, // ob_map_enable_change_detection
        1, 0xff, 0, 0, 4, 0, // ob_updater_new(0.1, 1 thread, auto)
        15, 0xff, // ob_batch_new
    ];
    abi.extend_from_slice(&abi_update(scan)); // ob_updater_compute_update of 16 points
    abi.extend_from_slice(&[47, 0x03, 0, 0]); // ob_map_apply_batch
    abi.extend_from_slice(&[59, 0xff]); // counts
    abi.extend_from_slice(&[67, 0xff, 68, 0x07]); // ob_map_changed_keys, its view
    abi.extend_from_slice(&[77, 0xff, 2]); // ob_map_write_buffer
    abi.extend_from_slice(&[80, 0x34, 0, 0, 4, 0]); // ob_map_read_buffer of it
    abi.extend_from_slice(&[72, 0xff, 0]); // ob_map_write_binary to the scratch file
    abi.extend_from_slice(&[75, 0xff, 0]); // ob_map_read_binary of it
    abi.extend_from_slice(&[74, 0xff, 0]); // ob_map_write (.ot) to the scratch file
    abi.extend_from_slice(&[76, 0xff, 0, 4, 0, 0]); // ob_map_read of it
    abi.extend_from_slice(&[69, 0xff, 1, 1, 0, 0, 1, 255, 255, 70, 0xff]); // ob_map_leaves
    abi.extend_from_slice(&[68, 0xff]); // the changed keys' view, their end
    let mut seeds = vec![("map-updater-batch".to_string(), abi)];
    // The tree as a whole and node deletion: a scan inserted, copied and compared, node
    // snapshots at two depths, deletes of a key, of points (one not finite) and of the eight
    // octants of the copy, until only its root is left.
    let mut tree = vec![25, 0xff, 0, 0, 4, 0]; // ob_map_new(0.1, 1 thread, auto)
    tree.extend_from_slice(&abi_insert(&scan[2500..])); // ob_map_insert_point_cloud
    tree.extend_from_slice(&[84, 0x07]); // ob_map_clone into slot 1
    tree.extend_from_slice(&[85, 0x0f]); // ob_map_equal of the two: true
    tree.extend_from_slice(&[86, 0xff, 0]); // ob_map_tree_nodes, every depth
    tree.extend_from_slice(&[90, 0x03, 5, 1, 0x88, 0x88]); // delete_node: depth 8, the origin
    tree.extend_from_slice(&[89, 0xff]); // calc_num_nodes (below the size now), memory_full_grid
    tree.extend_from_slice(&[85, 0x0f]); // ob_map_equal: false
    tree.extend_from_slice(&[86, 0xff, 4, 87, 0x07]); // ob_map_tree_nodes to depth 12, its view
    tree.extend_from_slice(&[91, 0x07, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0]); // the origin's cell
    tree.extend_from_slice(&[91 | 0x80, 0x07, 0, 192, 0, 0, 0, 0, 0, 0]); // a NaN point: nothing
    tree.extend_from_slice(&[90, 0x01, 2, 0, 0, 0, 0, 0, 0, 0]); // an octant, out NULL
    tree.extend_from_slice(&[90 | 0x80, 0x03, 6, 1, 0, 0]); // depth 17: OB_INVALID_ARGUMENT
    tree.extend_from_slice(&[86 | 0x80, 0xff, 7]); // depth u32::MAX: OB_INVALID_ARGUMENT
    for octant in 0..8u8 {
        // ob_map_delete_node of the copy's octants (depth 1): the last one gives true.
        let k = |axis: u8| if octant & (1 << axis) != 0 { 0x80 } else { 0 };
        tree.extend_from_slice(&[90 | 0x80, 0x03, 2, 0, 0, k(0), 0, k(1), 0, k(2)]);
    }
    tree.extend_from_slice(&[90 | 0x80, 0x03, 0, 1, 0, 0]); // the root alone: nothing
    tree.extend_from_slice(&[86 | 0x80, 0xff, 0, 89 | 0x80, 0xff]); // the root, its counts
    tree.extend_from_slice(&[84 | 0x80, 0x03, 85, 0x0f, 59 | 0x80, 0xff]); // copied, compared
    tree.extend_from_slice(&[88, 0xff, 87, 0x07]); // a snapshot freed, the view of none
    seeds.push(("tree-delete".to_string(), tree));
    // Node handles (op 92: an alteration byte, the child index, a float, the call): the root, its
    // children, edits through the handle, a stale handle after ob_map_prune, an altered one, a
    // NULL map, and another map's handle.
    let mut nodes = vec![25, 0xff, 0, 0, 4, 0]; // ob_map_new(0.1, 1 thread, auto)
    nodes.extend_from_slice(&abi_insert(&scan[2500..])); // ob_map_insert_point_cloud
    let node = |child: u8, float: u8, call: u8| [92, 0xff, 1, child, float, call];
    nodes.extend_from_slice(&node(0, 0, 0)); // ob_map_root
    nodes.extend_from_slice(&node(0, 0, 1)); // ob_map_node
    for child in 0..8 {
        nodes.extend_from_slice(&node(child, 0, 4)); // ob_map_node_child, down where it exists
    }
    nodes.extend_from_slice(&node(8, 0, 3)); // child index 8: OB_INVALID_ARGUMENT
    nodes.extend_from_slice(&node(2, 0, 6)); // ob_map_create_node_child (or it exists already)
    nodes.extend_from_slice(&node(0, 0, 8)); // ob_map_expand_node
    nodes.extend_from_slice(&node(0, 0, 5)); // ob_map_is_node_collapsible
    nodes.extend_from_slice(&node(0, 4, 10)); // ob_map_set_node_log_odds(2.0)
    nodes.extend_from_slice(&node(0, 1, 11)); // ob_map_update_node_log_odds(-0.4)
    nodes.extend_from_slice(&[92, 0xff, 1, 0, 0, 12, 1]); // ob_map_integrate_node (a hit)
    nodes.extend_from_slice(&node(0, 0, 13)); // ob_map_node_to_max_likelihood
    nodes.extend_from_slice(&node(0, 0, 14)); // ob_map_update_occupancy_children
    nodes.extend_from_slice(&node(0, 0, 9)); // ob_map_prune_node
    nodes.extend_from_slice(&node(3, 0, 7)); // ob_map_delete_node_child
    nodes.extend_from_slice(&[51, 0xff]); // ob_map_prune: the handle goes stale
    nodes.extend_from_slice(&node(0, 0, 2)); // a stale handle: OB_INVALID_ARGUMENT
    nodes.extend_from_slice(&node(0, 0, 0)); // the root again
    nodes.extend_from_slice(&[92, 0xff, 0, 1, 7, 0, 0, 0, 3, 0, 0, 1]); // its generation altered
    nodes.extend_from_slice(&[92, 0x00, 1, 0, 0, 8]); // a NULL map: OB_NULL_ARGUMENT
    nodes.extend_from_slice(&[25 | 0x80, 0xff, 0, 0, 4, 0]); // a second map
    nodes.extend_from_slice(&[92 | 0x80, 0xff, 1, 0, 0, 8]); // the first map's child on it
    seeds.push(("node-handles".to_string(), nodes));
    // Map kinds: a colour map and a stamped map (ob_map_new_kind), a scan inserted into each,
    // then every call of op 93 on a key near the scan (colours, data, stamps, the clock).
    let mut kinds = Vec::new();
    for kind in [1u8, 2] {
        kinds.extend_from_slice(&[26, 0xff, 0, 0, 4, 0, kind]); // ob_map_new_kind(0.1, ...)
        kinds.extend_from_slice(&abi_insert(&scan[2500..]));
        for call in 0..8 {
            kinds.extend_from_slice(&[93, 0xff, 1, 0x88, 0x08, call, 0, 0, 0, 0]);
        }
    }
    seeds.push(("map-kinds".to_string(), kinds));
    // Every operation with valid pointers, on handles that hold something: two threads and the
    // k-d method (a distribution), a scan batched, applied and inserted with change detection
    // on, then the rest in order (each with the arguments that zeros decode to), the frees
    // last; in two halves (ob_map_new and ob_map_new_kind, and the two codes of ob_updater_new,
    // one in each), for the calls an execution makes at most.
    let frees = [3u8, 16, 23, 27, 71, 83, 88];
    let setup = [1u8, 2, 15, 22, 25, 26, 66, 5, 47, 43];
    let rest: Vec<u8> = (0..OPS)
        .filter(|op| !frees.contains(op) && !setup.contains(op))
        .collect();
    let (first, second) = rest.split_at(rest.len() / 2);
    for (i, part) in [first, second].into_iter().enumerate() {
        let i = i as u8;
        let mut seed = vec![
            25 + i,
            0xff,
            0,
            2,
            3,
            0, // ob_map_new(0.1, 2 threads, kd balanced); the second: ob_map_new_kind, a stamped map
        ];
        if i == 1 {
            seed.push(2);
        }
        seed.extend_from_slice(&[
            66,
            0xff,
            1, // ob_map_enable_change_detection
            1 + i,
            0xff,
            0,
            2,
            3,
            0, // ob_updater_new(0.1, 2 threads, kd balanced)
            15,
            0xff, // ob_batch_new
            22,
            0xff, // ob_key_ray_new
        ]);
        seed.extend_from_slice(&abi_update(scan)); // ob_updater_compute_update
        seed.extend_from_slice(&[47, 0xff, 0, 0]); // ob_map_apply_batch
        seed.extend_from_slice(&abi_insert(&scan[2500..])); // ob_map_insert_point_cloud
        for &op in part.iter().chain(&frees) {
            seed = with_call(seed, op);
        }
        seeds.push((format!("every-op-{}", i + 1), seed));
    }
    // Every operation must be reached by a seed.
    let mut reached = [false; OPS as usize];
    for (name, seed) in &seeds {
        let calls = c_abi_calls(seed);
        assert!(
            calls.len() <= MAX_CALLS,
            "c_abi/{name}: {} calls",
            calls.len()
        );
        for (op, _) in calls {
            reached[op as usize] = true;
        }
        c.add("c_abi", name, seed);
    }
    let missed: Vec<usize> = (0..reached.len()).filter(|&op| !reached[op]).collect();
    assert!(
        missed.is_empty(),
        "no c_abi seed reaches the operations {missed:?}"
    );
    for i in 0..6 {
        c.add("c_abi", &format!("random-{i}"), &rng.bytes(256));
    }
}

/// The bytes of a `c_abi` call `op` with the `valid` pointer byte on 16 points of `scan` (every
/// 5000th), from the origin, with an identity frame, then `tail`.
fn abi_points(op: u8, valid: u8, scan: &[Point3], tail: &[u8]) -> Vec<u8> {
    let mut abi = vec![op, valid, 16];
    for p in scan.iter().step_by(5000).take(16) {
        for v in p {
            abi.push(0);
            let scaled = (v / 4.8 * 32768.0).clamp(-32768.0, 32767.0) as i16;
            abi.extend_from_slice(&scaled.to_le_bytes());
        }
    }
    abi.extend_from_slice(&[0; 18]); // origin, frame translation
    abi.extend_from_slice(&[100, 0, 0, 0]); // frame rotation
    abi.extend_from_slice(tail);
    abi
}

/// `ob_updater_compute_update` of 16 points of `scan` into the batch of slot 0, with the default
/// parameters; the points with their count.
fn abi_update(scan: &[Point3]) -> Vec<u8> {
    let mut tail = [0; 22];
    tail[21] = 3;
    abi_points(5, 0x0f, scan, &tail)
}

/// `ob_map_insert_point_cloud` of 16 points of `scan` into the map of slot 0: no maxrange, not
/// lazy, no discretize, the points with their count; its statistics read back.
fn abi_insert(scan: &[Point3]) -> Vec<u8> {
    abi_points(43, 0xff, scan, &[0, 0, 0, 1])
}

/// `seed` with a call of `op` on slot 0 appended, every pointer valid and every argument byte
/// zero: as many zeros as the call reads.
fn with_call(mut seed: Vec<u8>, op: u8) -> Vec<u8> {
    let before = c_abi_calls(&seed).len();
    assert!(before < MAX_CALLS, "no call left for op {op}");
    let start = seed.len();
    seed.extend_from_slice(&[op, 0xff]);
    seed.resize(start + 2 + 256, 0);
    let (called, end) = c_abi_calls(&seed)[before];
    assert_eq!(called, op, "the call appended");
    seed.truncate(end.max(start + 2));
    seed
}

fn main() {
    let root = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus"));
    let data = Path::new(DATA);
    if !data.join("geb079.bt").exists() {
        eprintln!("make_corpus: Debian's OctoMap data is missing from {DATA} (apt-get install liboctomap-dev)");
        std::process::exit(1);
    }
    let mut c = Corpus {
        root,
        count: 0,
        bytes: 0,
    };
    let text = scan_text(data);
    let scan = octobatch_tools::text::parse_points(&text);
    trees(&mut c, data, &scan);
    graphs(&mut c, data);
    pcds(&mut c, &scan);
    texts(&mut c, data, &text);
    scans(&mut c, data, &scan);
    sequences(&mut c, &scan);
    println!(
        "make_corpus: {} seeds, {} bytes, in {}",
        c.count,
        c.bytes,
        c.root.display()
    );
}
