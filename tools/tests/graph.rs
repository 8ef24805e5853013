//! ScanGraph files: Debian's spherical_scan.graph and the corridor set, both written by OctoMap,
//! read back and written again byte for byte; corrupt files fail with a format error.

#[path = "../../tests/common/mod.rs"]
mod common;

use octobatch::ErrorKind;
use octobatch_tools::ScanGraph;

/// Reads an OctoMap-written graph and checks it, and that it is written back byte for byte.
fn reads_and_writes_back_identically(path: &std::path::Path) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let path = path.display();
    let graph = ScanGraph::from_bytes(&bytes).unwrap_or_else(|e| panic!("{path}: {e}"));
    assert!(!graph.nodes.is_empty(), "{path} has nodes");
    for node in &graph.nodes {
        let q = node.pose.rotation;
        let norm = q.iter().map(|v| v * v).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-3, "{path}: unit quaternion");
        assert!(node.points.iter().all(|p| p.iter().all(|c| c.is_finite())));
    }
    assert!(
        graph.to_bytes() == bytes,
        "{path}: written back byte for byte"
    );
}

#[test]
fn spherical_scan_graph_reads_and_writes_back_identically() {
    if let Some(path) = common::debian_data("spherical_scan.graph") {
        reads_and_writes_back_identically(&path);
    }
}

/// The corridor set as OctoMap's ScanGraph::writeBinary wrote it (66 scans). Ignored by a plain
/// `cargo test`, since ctest makes the set: scripts/test.sh runs it after ctest with
/// `OCTOBATCH_CORRIDOR_GRAPH` set (`-- --ignored`).
#[test]
#[ignore = "needs OCTOBATCH_CORRIDOR_GRAPH (the corridor.graph that ctest writes)"]
fn corridor_graph_reads_and_writes_back_identically() {
    if let Some(path) = common::corridor_graph() {
        reads_and_writes_back_identically(&path);
    }
}

#[test]
fn corrupt_graphs_fail_with_offsets() {
    let Some(path) = common::debian_data("spherical_scan.graph") else {
        return;
    };
    let bytes = std::fs::read(path).unwrap();
    let bytes = &bytes[..bytes.len().min(4000)];
    for len in [0, 3, 4, 7, 40, 1000, bytes.len() - 1] {
        let e = ScanGraph::from_bytes(&bytes[..len]).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Format);
        assert!(e.message().contains("offset"), "{}", e.message());
    }
    let mut huge = bytes.to_vec();
    huge[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
    assert_eq!(
        ScanGraph::from_bytes(&huge).unwrap_err().kind(),
        ErrorKind::Format
    );
    let mut bad_dim = bytes.to_vec();
    bad_dim[8] = 7;
    assert!(ScanGraph::from_bytes(&bad_dim)
        .unwrap_err()
        .message()
        .contains("expected 3 components"));
}

/// A hostile graph: many nodes and as many edges, every edge naming the last node. Checking the
/// edges' node ids takes time in proportion to the edges (a hash set of ids), where a search of
/// the nodes per edge would take 40,000 x 40,000 steps.
#[test]
fn edges_naming_one_node_are_read_in_linear_time() {
    use octobatch::Pose;
    use octobatch_tools::{ScanEdge, ScanNode};
    let n = 40_000u32;
    let pose = Pose {
        translation: [0.0; 3],
        rotation: [1.0, 0.0, 0.0, 0.0],
    };
    let graph = ScanGraph {
        nodes: (0..n)
            .map(|id| ScanNode {
                id,
                pose,
                points: Vec::new(),
            })
            .collect(),
        edges: (0..n)
            .map(|i| ScanEdge {
                first: n - 1,
                second: i,
                constraint: pose,
                weight: 1.0,
            })
            .collect(),
    };
    let read = ScanGraph::from_bytes(&graph.to_bytes()).expect("the graph reads back");
    assert_eq!(read, graph);
}
