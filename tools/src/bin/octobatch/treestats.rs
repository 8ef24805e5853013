//! The statistics `graph2tree` prints about a tree, with OctoMap's own measures of memory.

use serde_json::json;

use octobatch::Map;

/// `sizeof(OcTreeBaseImpl<OcTreeNode, AbstractOccupancyOcTree>)` in Debian's liboctomap 1.9 on
/// 64-bit Linux: the constant term of OctoMap's `memoryUsage()`.
const OCTOMAP_TREE_BYTES: usize = 320;
/// `sizeof(OcTreeNode)`: a children pointer and a float.
const OCTOMAP_NODE_BYTES: usize = 16;
/// `sizeof(OcTreeNode*[8])`: the children array of an inner node.
const OCTOMAP_CHILDREN_BYTES: usize = 64;

/// OctoMap's `memoryUsage()` for a tree of this shape: what `octomap::OcTree` would take.
pub fn octomap_memory(map: &Map) -> usize {
    let inner = map.size() - map.num_leaf_nodes();
    OCTOMAP_TREE_BYTES + OCTOMAP_NODE_BYTES * map.size() + OCTOMAP_CHILDREN_BYTES * inner
}

/// OctoMap's `getMetricSize` on a const tree, as graph2tree calls it: over the leaves, the
/// largest `c + s/2` less the smallest `c - s/2` (`c` a leaf's centre, `s` its size); 0 for an
/// empty tree. (The non-const version, `Map::metric_size`, rounds the maximum differently.)
pub fn metric_size(map: &Map) -> [f64; 3] {
    if map.is_empty() {
        return [0.0; 3];
    }
    let mut min = [f64::MAX; 3];
    let mut max = [f64::MIN; 3];
    for leaf in map.leaves() {
        let half = leaf.size / 2.0;
        for i in 0..3 {
            min[i] = min[i].min(leaf.center[i] - half);
            max[i] = max[i].max(leaf.center[i] + half);
        }
    }
    [max[0] - min[0], max[1] - min[1], max[2] - min[2]]
}

/// OctoMap's `memoryFullGrid()`: a dense grid of floats over the metric extent.
pub fn full_grid_memory(map: &Map) -> u64 {
    if map.is_empty() {
        return 0;
    }
    let [x, y, z] = metric_size(map);
    let r = map.resolution();
    ((x / r) * (y / r) * (z / r) * std::mem::size_of::<f32>() as f64) as u64
}

/// The log-odds of every node of a tree from its `.ot` bytes (each node there is its `f32`
/// log-odds and a child mask byte, after the text header ending in `data`).
fn node_values(ot: &[u8]) -> impl Iterator<Item = f32> + '_ {
    let start = ot
        .windows(6)
        .position(|w| w == b"\ndata\n")
        .map_or(ot.len(), |i| i + 6);
    ot[start..]
        .chunks_exact(5)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
}

/// What `graph2tree` reports about a tree.
#[derive(Clone, Copy, Debug)]
pub struct TreeStats {
    /// Nodes, inner ones included.
    pub nodes: usize,
    /// Leaves.
    pub leaves: usize,
    /// Nodes at a clamping bound.
    pub thresholded: usize,
    /// The other nodes.
    pub other: usize,
    /// OctoMap's `memoryUsage()` for this tree.
    pub octomap_bytes: usize,
    /// The bytes this map takes.
    pub map_bytes: usize,
    /// OctoMap's `memoryFullGrid()`.
    pub full_grid_bytes: u64,
    /// The metric extent in metres.
    pub size: [f64; 3],
}

impl TreeStats {
    /// The statistics of `map`, whose `.ot` bytes are `ot`.
    pub fn of(map: &Map, ot: &[u8]) -> Self {
        let thresholded = node_values(ot).filter(|&v| map.is_at_threshold(v)).count();
        Self {
            nodes: map.size(),
            leaves: map.num_leaf_nodes(),
            thresholded,
            other: map.size() - thresholded,
            octomap_bytes: octomap_memory(map),
            map_bytes: map.memory_usage(),
            full_grid_bytes: full_grid_memory(map),
            size: metric_size(map),
        }
    }

    /// The statistics as graph2tree prints them.
    pub fn text(&self) -> String {
        let mb = |b: f64| b / (1024.0 * 1024.0);
        format!(
            "  Tree size: {} nodes ({} leafs). {} nodes thresholded, {} other\n  \
             Memory: {} byte ({:.3} MB) as an octomap::OcTree; {} byte ({:.3} MB) here\n  \
             Full grid: {} byte ({:.3} MB)\n  Size: {:.3} x {:.3} x {:.3} m^3\n",
            self.nodes,
            self.leaves,
            self.thresholded,
            self.other,
            self.octomap_bytes,
            mb(self.octomap_bytes as f64),
            self.map_bytes,
            mb(self.map_bytes as f64),
            self.full_grid_bytes,
            mb(self.full_grid_bytes as f64),
            self.size[0],
            self.size[1],
            self.size[2]
        )
    }

    /// The statistics as JSON.
    pub fn json(&self) -> serde_json::Value {
        json!({
            "nodes": self.nodes,
            "leaves": self.leaves,
            "thresholded": self.thresholded,
            "other": self.other,
            "octomap_memory_bytes": self.octomap_bytes,
            "map_memory_bytes": self.map_bytes,
            "full_grid_bytes": self.full_grid_bytes,
            "metric_size": self.size,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use octobatch::{OcTreeKey, Options};

    #[test]
    fn octomap_measures_of_a_one_cell_tree() {
        let mut map = Map::new(0.1, Options::default()).unwrap();
        assert_eq!(full_grid_memory(&map), 0);
        map.update_node_occupied(OcTreeKey::new(32778, 32778, 32778), true, false);
        // As liboctomap reports for one updated cell: 17 nodes, 1 leaf.
        assert_eq!(octomap_memory(&map), 1616);
        assert_eq!(full_grid_memory(&map), 4);
        let stats = TreeStats::of(&map, &map.full_bytes());
        assert_eq!((stats.nodes, stats.leaves, stats.thresholded), (17, 1, 0));
    }
}
