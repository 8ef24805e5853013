//! Node and leaf iteration in OctoMap's order: depth first, children 0..7 (x bit + 2 y bit + 4 z
//! bit).
//!
//! [`TreeNodes`] follows `tree_iterator`: every node, inner ones included, down to a maximum
//! depth, where nodes count as leaves.
//!
//! [`Leaves`] follows `leaf_iterator` and `leaf_bbx_iterator`: a node is a leaf when it has no
//! children or lies at the maximum depth; with a key box, a child is entered when its key range,
//! as OctoMap's iterator computes it (`key - off ..= key + off`), overlaps the box, so a pruned
//! leaf touching the box from above may come out too, exactly as in OctoMap.

use super::store::{EMPTY, LEAF};
use super::Map;
use crate::key::{OcTreeKey, TREE_DEPTH, TREE_MAX_VAL};

/// One leaf: its key (OctoMap's iterator key: the centre key at its depth), depth, edge length,
/// centre and log-odds. The layout of the C ABI's `ob_leaf`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leaf {
    /// The key of the node (for depth 16 the cell's key; above, the key of its centre).
    pub key: OcTreeKey,
    /// Depth of the node, 0 (root) to 16.
    pub depth: u32,
    /// Its log-odds.
    pub log_odds: f32,
    /// Its edge length in metres (OctoMap's `getSize`).
    pub size: f64,
    /// Its centre (OctoMap's `getX`, `getY`, `getZ`).
    pub center: [f64; 3],
}

/// The edge length of a node at `depth` (OctoMap's `sizeLookupTable`).
#[inline]
pub(crate) fn node_size(resolution: f64, depth: u32) -> f64 {
    resolution * (1u32 << (TREE_DEPTH - depth)) as f64
}

/// OctoMap's `keyToCoord(key, depth)`.
#[inline]
pub(crate) fn coord_at_depth(key: u16, depth: u32, resolution: f64) -> f64 {
    let offset = key as i32 - TREE_MAX_VAL;
    if depth == 0 {
        0.0
    } else if depth == TREE_DEPTH {
        (offset as f64 + 0.5) * resolution
    } else {
        ((offset as f64 / (1u32 << (TREE_DEPTH - depth)) as f64).floor() + 0.5)
            * node_size(resolution, depth)
    }
}

/// The iterator key of child `i` of the node of iterator key `key` (OctoMap's `computeChildKey`
/// with the centre offset `off` of the child's depth).
#[inline]
pub(crate) fn child_key(mut key: [u16; 3], i: usize, off: u16) -> [u16; 3] {
    for (axis, k) in key.iter_mut().enumerate() {
        *k = if i & (1 << axis) != 0 {
            *k + off
        } else {
            *k - off - u16::from(off == 0)
        };
    }
    key
}

/// One node of the tree, inner or leaf, as OctoMap's `tree_iterator` shows it. The layout of the
/// C ABI's `ob_tree_node`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TreeNode {
    /// The key of the node (for depth 16 the cell's key; above, the key of its centre).
    pub key: OcTreeKey,
    /// Depth of the node, 0 (root) to 16.
    pub depth: u32,
    /// Its log-odds.
    pub log_odds: f32,
    /// OctoMap's `isLeaf()`: the node has no children, or lies at the iteration's maximum depth.
    pub is_leaf: bool,
    /// Its edge length in metres (OctoMap's `getSize`).
    pub size: f64,
    /// Its centre (OctoMap's `getCoordinate`).
    pub center: [f64; 3],
}

impl TreeNode {
    /// The node of `key` at `depth` in a map of `resolution`.
    pub(crate) fn new(
        key: OcTreeKey,
        depth: u32,
        log_odds: f32,
        is_leaf: bool,
        resolution: f64,
    ) -> Self {
        TreeNode {
            key,
            depth,
            log_odds,
            is_leaf,
            size: node_size(resolution, depth),
            center: key.k.map(|k| coord_at_depth(k, depth, resolution)),
        }
    }
}

#[derive(Clone, Copy)]
struct Entry {
    value: f32,
    child: u32,
    depth: u32,
    key: [u16; 3],
}

/// An iterator over the leaves of a [`Map`], in OctoMap's order (see the module docs).
pub struct Leaves<'a> {
    map: &'a Map,
    max_depth: u32,
    bbx: Option<(OcTreeKey, OcTreeKey)>,
    stack: Vec<Entry>,
}

impl<'a> Leaves<'a> {
    fn new(map: &'a Map, max_depth: u32, bbx: Option<(OcTreeKey, OcTreeKey)>) -> Self {
        let (value, child) = map.arena.root();
        let mut stack = Vec::with_capacity(8 * TREE_DEPTH as usize + 1);
        if child != EMPTY {
            stack.push(Entry {
                value,
                child,
                depth: 0,
                key: [TREE_MAX_VAL as u16; 3],
            });
        }
        let max_depth = match max_depth {
            0 => TREE_DEPTH,
            d => d.min(TREE_DEPTH),
        };
        Self {
            map,
            max_depth,
            bbx,
            stack,
        }
    }

    fn leaf(&self, e: Entry) -> Leaf {
        let r = self.map.resolution();
        Leaf {
            key: OcTreeKey { k: e.key },
            depth: e.depth,
            log_odds: e.value,
            size: node_size(r, e.depth),
            center: e.key.map(|k| coord_at_depth(k, e.depth, r)),
        }
    }
}

impl Iterator for Leaves<'_> {
    type Item = Leaf;

    fn next(&mut self) -> Option<Leaf> {
        while let Some(e) = self.stack.pop() {
            if e.child == LEAF || e.depth >= self.max_depth {
                return Some(self.leaf(e));
            }
            let blk = &self.map.arena.blocks[e.child as usize];
            let depth = e.depth + 1;
            let off = (TREE_MAX_VAL >> depth) as u16;
            for i in (0..8).rev() {
                if blk.child[i] == EMPTY {
                    continue;
                }
                let key = child_key(e.key, i, off);
                if let Some((min, max)) = &self.bbx {
                    let o = off as i32;
                    let overlaps = (0..3).all(|a| {
                        min.k[a] as i32 <= key[a] as i32 + o && max.k[a] as i32 >= key[a] as i32 - o
                    });
                    if !overlaps {
                        continue;
                    }
                }
                self.stack.push(Entry {
                    value: blk.value[i],
                    child: blk.child[i],
                    depth,
                    key,
                });
            }
        }
        None
    }
}

/// An iterator over every node of a [`Map`], in OctoMap's order (`tree_iterator`).
pub struct TreeNodes<'a> {
    map: &'a Map,
    max_depth: u32,
    stack: Vec<Entry>,
}

impl Iterator for TreeNodes<'_> {
    type Item = TreeNode;

    fn next(&mut self) -> Option<TreeNode> {
        let e = self.stack.pop()?;
        let is_leaf = e.child == LEAF || e.depth >= self.max_depth;
        if !is_leaf {
            let blk = &self.map.arena.blocks[e.child as usize];
            let off = (TREE_MAX_VAL >> (e.depth + 1)) as u16;
            for i in (0..8).rev().filter(|&i| blk.child[i] != EMPTY) {
                self.stack.push(Entry {
                    value: blk.value[i],
                    child: blk.child[i],
                    depth: e.depth + 1,
                    key: child_key(e.key, i, off),
                });
            }
        }
        let key = OcTreeKey { k: e.key };
        Some(TreeNode::new(
            key,
            e.depth,
            e.value,
            is_leaf,
            self.map.resolution(),
        ))
    }
}

impl Map {
    /// Every node down to `max_depth` (0: 16), inner nodes included, in OctoMap's order
    /// (`begin_tree(maxDepth)`); nodes at `max_depth` count as leaves.
    pub fn tree_nodes(&self, max_depth: u32) -> TreeNodes<'_> {
        let (value, child) = self.arena.root();
        let mut stack = Vec::with_capacity(8 * TREE_DEPTH as usize + 1);
        if child != EMPTY {
            let key = [TREE_MAX_VAL as u16; 3];
            stack.push(Entry {
                value,
                child,
                depth: 0,
                key,
            });
        }
        let max_depth = match max_depth {
            0 => TREE_DEPTH,
            d => d.min(TREE_DEPTH),
        };
        TreeNodes {
            map: self,
            max_depth,
            stack,
        }
    }

    /// All leaves, in OctoMap's order (`begin_leafs()`).
    pub fn leaves(&self) -> Leaves<'_> {
        Leaves::new(self, 0, None)
    }

    /// The leaves down to `max_depth` (0: 16; deeper nodes are reported as their ancestor at
    /// `max_depth`), limited to the key box `bbx` (min and max included) when given
    /// (`begin_leafs(depth)`, `begin_leafs_bbx(min_key, max_key, depth)`).
    pub fn leaves_bounded(
        &self,
        max_depth: u32,
        bbx: Option<(OcTreeKey, OcTreeKey)>,
    ) -> Leaves<'_> {
        Leaves::new(self, max_depth, bbx)
    }

    /// The leaves in the box between two points (`begin_leafs_bbx(min, max, depth)`): none when
    /// a corner is outside the key range, as OctoMap.
    pub fn leaves_in_box(&self, min: [f32; 3], max: [f32; 3], max_depth: u32) -> Leaves<'_> {
        match (
            self.keys.point_to_key_checked(min),
            self.keys.point_to_key_checked(max),
        ) {
            (Some(a), Some(b)) => Leaves::new(self, max_depth, Some((a, b))),
            _ => Leaves {
                map: self,
                max_depth: TREE_DEPTH,
                bbx: None,
                stack: Vec::new(),
            },
        }
    }
}
