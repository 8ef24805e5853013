//! Queries: `search`, `castRay`, sizes, memory and the metric extent, as OctoMap computes them.

use super::iter::{coord_at_depth, node_size};
use super::store::{Block, EMPTY, LEAF};
use super::Map;
use crate::key::{OcTreeKey, Point3, TREE_DEPTH};
use crate::ray::norm;

/// A node found by a search (`Map::search`, `ob_map_search`): its log-odds and its depth
/// (smaller than the requested depth when a pruned leaf covers the key). The layout of the C
/// ABI's `ob_node`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NodeInfo {
    /// The node's log-odds.
    pub log_odds: f32,
    /// The node's depth (1..=16; 0 for the root).
    pub depth: u32,
}

impl NodeInfo {
    /// The occupancy probability (OctoMap's `getOccupancy`).
    pub fn occupancy(&self) -> f64 {
        super::probability(self.log_odds as f64)
    }
}

/// The result of [`Map::cast_ray`]: OctoMap's return value and its `end` output, which OctoMap
/// leaves untouched (`None`) when the origin is outside the key range or the direction is zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// True when the ray hit an occupied cell.
    pub hit: bool,
    /// The centre of the last cell visited, when OctoMap sets it.
    pub end: Option<Point3>,
}

/// The child of `key` at `depth` (OctoMap's `computeChildIdx(key, 15 - depth)`).
#[inline(always)]
fn child_of(key: OcTreeKey, depth: u32) -> usize {
    let s = TREE_DEPTH - 1 - depth;
    (((key.k[0] >> s) & 1) | (((key.k[1] >> s) & 1) << 1) | (((key.k[2] >> s) & 1) << 2)) as usize
}

fn count_leaves(blocks: &[Block], b: u32) -> usize {
    let blk = &blocks[b as usize];
    (0..8)
        .map(|i| match blk.child[i] {
            EMPTY => 0,
            LEAF => 1,
            c => count_leaves(blocks, c),
        })
        .sum()
}

impl Map {
    /// OctoMap's `search(key, depth)`: the node holding `key` at `depth` (0 or 16: a leaf cell),
    /// or the pruned leaf above it; `None` in unknown space. Depths above 16 count as 16.
    #[inline]
    pub fn search(&self, key: OcTreeKey, depth: u32) -> Option<NodeInfo> {
        let depth = if depth == 0 || depth > TREE_DEPTH {
            TREE_DEPTH
        } else {
            depth
        };
        let (mut v, mut c) = self.arena.root();
        if c == EMPTY {
            return None;
        }
        for d in 0..depth {
            if c == LEAF {
                return Some(NodeInfo {
                    log_odds: v,
                    depth: d,
                });
            }
            let blk = &self.arena.blocks[c as usize];
            let pos = child_of(key, d);
            if blk.child[pos] == EMPTY {
                return None;
            }
            v = blk.value[pos];
            c = blk.child[pos];
        }
        Some(NodeInfo { log_odds: v, depth })
    }

    /// OctoMap's `search(point, depth)`: `None` also when the point is outside the key range.
    #[inline]
    pub fn search_point(&self, p: Point3, depth: u32) -> Option<NodeInfo> {
        self.search(self.keys.point_to_key_checked(p)?, depth)
    }

    /// OctoMap's `castRay(origin, direction, end, ignoreUnknownCells, maxRange)`, step for step:
    /// from the origin's cell along the normalised direction until an occupied cell (hit), an
    /// unknown cell (unless `ignore_unknown`), `max_range` (when positive) or the key range.
    pub fn cast_ray(
        &self,
        origin: Point3,
        direction: Point3,
        ignore_unknown: bool,
        max_range: f64,
    ) -> RayHit {
        let miss = RayHit {
            hit: false,
            end: None,
        };
        let Some(start) = self.keys.point_to_key_checked(origin) else {
            return miss;
        };
        let at = |k: OcTreeKey| Some(self.keys.key_to_point(k));
        match self.search(start, 0) {
            Some(n) if self.is_occupied(n.log_odds) => {
                return RayHit {
                    hit: true,
                    end: at(start),
                }
            }
            None if !ignore_unknown => {
                return RayHit {
                    hit: false,
                    end: at(start),
                }
            }
            _ => {}
        }

        let len = norm(direction);
        let mut dir = direction;
        if len > 0.0 {
            for d in &mut dir {
                *d /= len as f32;
            }
        }
        let res = self.resolution();
        let mut step = [0i32; 3];
        let mut t_max = [f64::MAX; 3];
        let mut t_delta = [f64::MAX; 3];
        for i in 0..3 {
            if dir[i] > 0.0 {
                step[i] = 1;
            } else if dir[i] < 0.0 {
                step[i] = -1;
            }
            if step[i] != 0 {
                let border = self.keys.key_to_coord(start.k[i]) + step[i] as f64 * res * 0.5;
                t_max[i] = (border - origin[i] as f64) / dir[i] as f64;
                t_delta[i] = res / dir[i].abs() as f64;
            }
        }
        if step == [0; 3] {
            return miss;
        }
        let max_range_set = max_range > 0.0;
        let max_range_sq = max_range * max_range;
        let mut key = start;
        loop {
            let dim = if t_max[0] < t_max[1] {
                if t_max[0] < t_max[2] {
                    0
                } else {
                    2
                }
            } else if t_max[1] < t_max[2] {
                1
            } else {
                2
            };
            if (step[dim] < 0 && key.k[dim] == 0) || (step[dim] > 0 && key.k[dim] == u16::MAX) {
                return RayHit {
                    hit: false,
                    end: at(key),
                };
            }
            key.k[dim] = key.k[dim].wrapping_add(step[dim] as u16);
            t_max[dim] += t_delta[dim];
            let end = self.keys.key_to_point(key);
            if max_range_set {
                let mut dist_sq = 0.0f64;
                for j in 0..3 {
                    let d = end[j] - origin[j];
                    dist_sq += (d * d) as f64;
                }
                if dist_sq > max_range_sq {
                    return RayHit {
                        hit: false,
                        end: Some(end),
                    };
                }
            }
            match self.search(key, 0) {
                Some(n) if self.is_occupied(n.log_odds) => {
                    return RayHit {
                        hit: true,
                        end: Some(end),
                    }
                }
                None if !ignore_unknown => {
                    return RayHit {
                        hit: false,
                        end: Some(end),
                    }
                }
                _ => {}
            }
        }
    }

    /// OctoMap's `size()`: the number of nodes, inner nodes included.
    pub fn size(&self) -> usize {
        self.size
    }

    /// True when the map has no nodes.
    pub fn is_empty(&self) -> bool {
        self.size == 0
    }

    /// OctoMap's `getNumLeafNodes()`.
    pub fn num_leaf_nodes(&self) -> usize {
        match self.arena.root().1 {
            EMPTY => 0,
            LEAF => 1,
            c => count_leaves(&self.arena.blocks, c),
        }
    }

    /// Bytes the map holds: the node store (blocks, their colours or stamps, and the free list, by
    /// capacity) and the `Map` itself; not the scratch buffers of `insert_point_cloud` or the
    /// change-detection set.
    pub fn memory_usage(&self) -> usize {
        std::mem::size_of::<Map>() + self.arena.bytes() + self.data.bytes()
    }

    /// OctoMap's `getMetricMin` (the non-const version): the minimum corner over all leaves,
    /// `[0; 3]` for an empty map.
    pub fn metric_min(&self) -> [f64; 3] {
        self.metric_bounds().0
    }

    /// OctoMap's `getMetricMax`: the maximum corner over all leaves, `[0; 3]` when empty.
    pub fn metric_max(&self) -> [f64; 3] {
        self.metric_bounds().1
    }

    /// OctoMap's `getMetricSize`: `max - min` per axis.
    pub fn metric_size(&self) -> [f64; 3] {
        let (min, max) = self.metric_bounds();
        [max[0] - min[0], max[1] - min[1], max[2] - min[2]]
    }

    /// OctoMap's `volume()`: the product of the metric size.
    pub fn volume(&self) -> f64 {
        let s = self.metric_size();
        s[0] * s[1] * s[2]
    }

    /// OctoMap's `calcMinMax`: over the leaves, `c - s/2` for the minimum and `(c - s/2) + s`
    /// for the maximum, with `c` the leaf's centre and `s` its size.
    fn metric_bounds(&self) -> ([f64; 3], [f64; 3]) {
        if self.arena.root().1 == EMPTY {
            return ([0.0; 3], [0.0; 3]);
        }
        let mut min = [f64::MAX; 3];
        let mut max = [-f64::MAX; 3];
        for leaf in self.leaves() {
            let size = leaf.size;
            let half = size / 2.0;
            for i in 0..3 {
                let lo = leaf.center[i] - half;
                if lo < min[i] {
                    min[i] = lo;
                }
                let hi = lo + size;
                if hi > max[i] {
                    max[i] = hi;
                }
            }
        }
        (min, max)
    }

    /// The centre of the node of key `key` at `depth` (OctoMap's `keyToCoord(key, depth)`).
    pub fn key_to_coord(&self, key: OcTreeKey, depth: u32) -> [f64; 3] {
        let r = self.resolution();
        key.k.map(|k| coord_at_depth(k, depth.min(TREE_DEPTH), r))
    }

    /// The edge length of a node at `depth` (OctoMap's `getNodeSize`).
    pub fn node_size(&self, depth: u32) -> f64 {
        node_size(self.resolution(), depth.min(TREE_DEPTH))
    }
}
