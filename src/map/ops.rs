//! Whole-tree operations: `prune`, `expand`, `toMaxLikelihood`, `updateInnerOccupancy`, `clear`.

use super::data::with_data;
use super::store::{Block, Nodes, Payload, Store, EMPTY, LEAF};
use super::update::prune;
use super::Map;
use crate::key::TREE_DEPTH;

/// OctoMap's `pruneRecurs`: prunes the collapsible nodes at exactly `target` depth below the
/// node whose children are block `b` (at `depth`). Returns how many were pruned.
fn prune_at<S: Store>(nodes: &mut S, b: u32, depth: u32, target: u32) -> usize {
    let mut pruned = 0;
    for i in 0..8 {
        let c = nodes.block(b).child[i];
        if c >= LEAF {
            continue;
        }
        if depth + 1 < target {
            pruned += prune_at(nodes, c, depth + 1, target);
        } else if prune(nodes, b, i) {
            pruned += 1;
        }
    }
    pruned
}

/// OctoMap's `expandNode` of the leaf `(b, s)`: eight children with its log-odds and data.
/// Returns their block.
pub(crate) fn expand_leaf<S: Store>(nodes: &mut S, b: u32, s: usize) -> u32 {
    let d = nodes.data(b)[s];
    let c = nodes.alloc(Block::filled(nodes.block(b).value[s]), [d; 8]);
    nodes.link(b, s, c);
    c
}

/// OctoMap's `expandRecurs` below the node `(b, s)` at `depth`.
fn expand_from<S: Store>(nodes: &mut S, b: u32, s: usize, depth: u32, added: &mut usize) {
    if depth >= TREE_DEPTH {
        return;
    }
    let mut c = nodes.block(b).child[s];
    if c == LEAF {
        c = expand_leaf(nodes, b, s);
        *added += 8;
    }
    for i in 0..8 {
        if nodes.block(c).child[i] != EMPTY {
            expand_from(nodes, c, i, depth + 1, added);
        }
    }
}

/// OctoMap's `updateInnerOccupancyRecurs` below the node `(b, s)`, whose children are block
/// `c`, at time `now` (a colour map's inner colours become their children's average).
fn update_inner<S: Store>(nodes: &mut S, b: u32, s: usize, c: u32, now: u32) {
    for i in 0..8 {
        let k = nodes.block(c).child[i];
        if k < LEAF {
            update_inner(nodes, c, i, k, now);
        }
    }
    let kids = *nodes.block(c);
    nodes.block_mut(b).value[s] = kids.max_child();
    let exists = kids.child.map(|k| k != EMPTY);
    let d = nodes.data(b)[s].inner_update(&nodes.data(c), exists, now);
    nodes.set_data(b, s, d);
}

impl Map {
    /// OctoMap's `prune()`: from depth 15 up to depth 1, one level at a time, replaces every node
    /// whose eight children are equal leaves by a leaf; stops at the first level where nothing
    /// was pruned (as OctoMap does). The root itself is not pruned.
    pub fn prune(&mut self) {
        self.changed();
        let root = self.arena.root().1;
        if root >= LEAF {
            return;
        }
        with_data!(self.data, |data| {
            let nodes = &mut Nodes::new(&mut self.arena, data);
            for depth in (1..TREE_DEPTH).rev() {
                let n = prune_at(nodes, root, 0, depth);
                self.size -= 8 * n;
                if n == 0 {
                    break;
                }
            }
        });
    }

    /// OctoMap's `expand()`: expands every pruned node down to depth 16.
    pub fn expand(&mut self) {
        self.changed();
        if self.arena.root().1 == EMPTY {
            return;
        }
        let mut added = 0;
        with_data!(self.data, |data| expand_from(
            &mut Nodes::new(&mut self.arena, data),
            0,
            0,
            0,
            &mut added
        ));
        self.size += added;
    }

    /// OctoMap's `toMaxLikelihood()`: every node's log-odds becomes the upper clamping bound when
    /// it is occupied, else the lower one.
    pub fn to_max_likelihood(&mut self) {
        self.changed();
        if self.arena.root().1 == EMPTY {
            return;
        }
        let (occ, min, max) = (
            self.occupancy().occupancy_thres_log,
            self.occupancy().clamping_thres_min_log,
            self.occupancy().clamping_thres_max_log,
        );
        // Free blocks and empty slots hold no nodes; converting their values is harmless.
        for b in self.arena.blocks.iter_mut() {
            for v in &mut b.value {
                *v = if *v >= occ { max } else { min };
            }
        }
    }

    /// OctoMap's `updateInnerOccupancy()`: sets every inner node to its largest child, bottom up
    /// (after updates with `lazy_eval`); a colour map's inner nodes take the average of their
    /// children's set colours, a stamped map's the time.
    pub fn update_inner_occupancy(&mut self) {
        self.changed();
        let now = self.now();
        let root = self.arena.root().1;
        if root < LEAF {
            with_data!(self.data, |data| update_inner(
                &mut Nodes::new(&mut self.arena, data),
                0,
                0,
                root,
                now
            ));
        }
    }

    /// OctoMap's `clear()`: deletes every node. Parameters, the bounding box and the changed keys
    /// stay.
    pub fn clear(&mut self) {
        self.changed();
        self.arena = Default::default();
        self.data = super::data::Data::new(self.kind());
        self.size = 0;
        self.negative_zero = self.occupancy().has_negative_zero();
    }
}
