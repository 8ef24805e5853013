//! The file readers: `.bt`, `.ot`, `.graph`, PCD and text clouds (plain and bzip2).

use std::io::Write;

use octobatch::{ErrorKind, Map, Options, Point3};
use octobatch_tools::text::{parse_points, points_from_bytes_within, TextLimits};
use octobatch_tools::{parse_pcd, ScanGraph};

/// One thread: the readers do not batch, and a map's pool would only cost time.
fn options() -> Options {
    Options {
        threads: 1,
        ..Options::default()
    }
}

/// Every reader failure is a format error (nothing here touches files).
fn assert_format(e: &octobatch::Error, what: &str) {
    assert_eq!(e.kind(), ErrorKind::Format, "{what}: {e}");
}

/// Checks what a map read from a file must satisfy: its leaf count and its size agree with its
/// nodes, and both its files read back into the same map, written again byte for byte.
fn check_tree(map: &Map) {
    assert_eq!(map.num_leaf_nodes(), map.leaves().count(), "leaf count");
    assert_eq!(map.is_empty(), map.size() == 0);
    let ot = map.full_bytes();
    let back = Map::read(&ot, options()).unwrap_or_else(|e| panic!("own .ot unreadable: {e}"));
    assert_eq!(back.size(), map.size(), ".ot size");
    assert!(back.full_bytes() == ot, ".ot written back differently");
    let bt = map.binary_bytes();
    let mut b = Map::new(0.1, options()).expect("map");
    b.read_binary(&bt)
        .unwrap_or_else(|e| panic!("own .bt unreadable: {e}"));
    assert_eq!(b.size(), map.size(), ".bt size");
    // The header holds the resolution as `%g` prints it (6 digits), as OctoMap writes it.
    let g = octobatch::io::octree::format_g;
    assert_eq!(g(b.resolution()), g(map.resolution()), ".bt resolution");
    assert!(b.binary_bytes() == bt, ".bt written back differently");
}

/// `.bt` (OctoMap's `readBinary`), with the current and the legacy header: any bytes give a tree
/// or a format error, and a tree read satisfies the checks of its files (written and read back
/// byte for byte, in both formats). A failed read leaves the map as it was.
pub fn bt(data: &[u8]) {
    let mut map = Map::new(0.2, options()).expect("map");
    map.update_node_occupied(octobatch::OcTreeKey::new(1, 2, 3), true, false);
    let before = map.full_bytes();
    match map.read_binary(data) {
        Ok(()) => check_tree(&map),
        Err(e) => {
            assert_format(&e, ".bt");
            assert_eq!(
                map.resolution(),
                0.2,
                "a failed read changed the resolution"
            );
            assert!(map.full_bytes() == before, "a failed read changed the map");
        }
    }
}

/// `.ot` (OctoMap's `AbstractOcTree::read`): any bytes give a tree or a format error; a tree
/// read is written back byte for byte (every log-odds, NaNs and `-0.0` included) and satisfies
/// the checks of its files.
pub fn ot(data: &[u8]) {
    match Map::read(data, options()) {
        Ok(map) => {
            // With the header the library writes, the node data written back is the file's
            // node data as read (bytes after the last node are not read).
            let own = map.full_bytes();
            let start = data_start(&own).expect("own header");
            if data.len() >= start && data[..start] == own[..start] {
                assert!(
                    data[start..].starts_with(&own[start..]),
                    ".ot node data written back differently"
                );
            }
            check_tree(&map);
        }
        Err(e) => assert_format(&e, ".ot"),
    }
}

/// The byte offset after the first `\ndata\n` line.
fn data_start(data: &[u8]) -> Option<usize> {
    data.windows(6)
        .position(|w| w == b"\ndata\n")
        .map(|i| i + 6)
}

/// ScanGraph (`.graph`): any bytes give a graph or a format error; a graph read is written and
/// read back to the same bytes (its values are `f32`, so the first write may round the file's
/// `f64`s, the second may not).
pub fn graph(data: &[u8]) {
    match ScanGraph::from_bytes(data) {
        Ok(g) => {
            let bytes = g.to_bytes();
            let back = ScanGraph::from_bytes(&bytes)
                .unwrap_or_else(|e| panic!("own .graph unreadable: {e}"));
            assert_eq!(back.nodes.len(), g.nodes.len());
            assert_eq!(back.edges.len(), g.edges.len());
            assert!(back.to_bytes() == bytes, ".graph written back differently");
            for (a, b) in g.nodes.iter().zip(&back.nodes) {
                assert_eq!(a.points.len(), b.points.len());
                assert_eq!(a.id, b.id);
            }
        }
        Err(e) => assert_format(&e, ".graph"),
    }
}

/// PCD (`parse_pcd`): any bytes give a cloud or a format error; a cloud read holds WIDTH x
/// HEIGHT points and names x, y and z among its fields.
pub fn pcd(data: &[u8]) {
    match parse_pcd(data) {
        Ok(c) => {
            assert_eq!(
                c.points.len() as u64,
                c.width as u64 * c.height as u64,
                "points"
            );
            for axis in ["x", "y", "z"] {
                assert!(c.fields.iter().any(|f| f == axis), "no {axis} field");
            }
        }
        Err(e) => assert_format(&e, "PCD"),
    }
}

/// The limits the text target reads within: small enough that a bzip2 bomb stops at once.
pub const TEXT_LIMITS: TextLimits = TextLimits {
    max_bytes: 64 << 10,
    max_points: 4096,
};

/// The longest line the streaming reader parses in full.
const LINE_HELD: usize = 4096;

fn same_points(a: &[Point3], b: &[Point3]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(p, q)| (0..3).all(|i| p[i].to_bits() == q[i].to_bits()))
}

/// Text clouds (`points_from_bytes_within`, plain or bzip2): any bytes give points or a format
/// error. For text (valid UTF-8, no bzip2 magic, lines shorter than what the streaming reader
/// holds) the points equal `parse_points` of the whole text, within the point limit or an error
/// past it; and the same text compressed into two bzip2 members, cut at a byte the input
/// chooses (so that the decoder hands the reader the text in pieces), reads the same.
pub fn text(data: &[u8]) {
    let streamed = points_from_bytes_within(data, &TEXT_LIMITS);
    if let Err(e) = &streamed {
        assert_format(e, "text");
    }
    if octobatch_tools::text::is_bzip2(data) || data.len() as u64 > TEXT_LIMITS.max_bytes {
        return;
    }
    if data.split(|&c| c == b'\n').any(|l| l.len() >= LINE_HELD) {
        return;
    }
    let Ok(text) = std::str::from_utf8(data) else {
        assert!(streamed.is_err(), "invalid UTF-8 read as points");
        return;
    };
    let all = parse_points(text);
    match &streamed {
        Ok(p) => assert!(
            same_points(p, &all),
            "streamed points differ from parse_points"
        ),
        Err(e) => assert!(
            all.len() as u64 > TEXT_LIMITS.max_points,
            "text read failed with {} points: {e}",
            all.len()
        ),
    }
    // Two bzip2 members, cut inside the text. Compressing costs time (the compressor's state
    // is a megabyte): for one input in eight (by its last byte), small ones.
    if data.len() > 2048 || streamed.is_err() || data.last().is_some_and(|&b| b & 7 != 0) {
        return;
    }
    let cut = data.first().map_or(0, |&b| b as usize % (data.len() + 1));
    let mut stream = Vec::new();
    for part in [&data[..cut], &data[cut..]] {
        let mut enc = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::fast());
        enc.write_all(part).expect("compress");
        stream.extend_from_slice(&enc.finish().expect("compress"));
    }
    let unpacked = points_from_bytes_within(&stream, &TEXT_LIMITS)
        .unwrap_or_else(|e| panic!("bzip2 of a text cloud unreadable: {e}"));
    assert!(
        same_points(&unpacked, &all),
        "bzip2 members read differently from the text"
    );
}
