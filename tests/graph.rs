//! ScanGraph files: Debian's spherical_scan.graph and the corridor set, both written by OctoMap,
//! read back and written again byte for byte; corrupt files fail with a format error.

use octobatch::io::ScanGraph;
use octobatch::ErrorKind;

const SPHERICAL: &str = "/usr/share/doc/liboctomap-dev/examples/data/spherical_scan.graph";

fn octomap_written() -> Vec<(String, Vec<u8>)> {
    let mut files = Vec::new();
    for path in [
        SPHERICAL.to_string(),
        std::env::var("OCTOBATCH_CORRIDOR_GRAPH").unwrap_or_default(),
    ] {
        if let Ok(bytes) = std::fs::read(&path) {
            files.push((path, bytes));
        }
    }
    if files.is_empty() {
        eprintln!("skipped: {SPHERICAL} not found (install liboctomap-dev)");
    }
    files
}

#[test]
fn octomap_graphs_read_and_write_back_identically() {
    for (path, bytes) in octomap_written() {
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
}

#[test]
fn corrupt_graphs_fail_with_offsets() {
    let Some((_, bytes)) = octomap_written().into_iter().next() else {
        return;
    };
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
    use octobatch::io::{ScanEdge, ScanNode};
    use octobatch::Pose;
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
