//! Whole-tree operations: `prune`, `expand`, `toMaxLikelihood`, `updateInnerOccupancy`, `clear`.

use super::store::{Arena, Block, Store, EMPTY, LEAF};
use super::Map;
use crate::key::TREE_DEPTH;

/// OctoMap's `pruneRecurs`: prunes the collapsible nodes at exactly `target` depth below the
/// node whose children are block `b` (at `depth`). Returns how many were pruned.
fn prune_at(arena: &mut Arena, b: u32, depth: u32, target: u32) -> usize {
    let mut pruned = 0;
    for i in 0..8 {
        let c = arena.blocks[b as usize].child[i];
        if c >= LEAF {
            continue;
        }
        if depth + 1 < target {
            pruned += prune_at(arena, c, depth + 1, target);
        } else if arena.blocks[c as usize].collapsible() {
            let v = arena.blocks[c as usize].value[0];
            arena.release(c);
            let blk = &mut arena.blocks[b as usize];
            blk.value[i] = v;
            blk.child[i] = LEAF;
            pruned += 1;
        }
    }
    pruned
}

/// OctoMap's `expandRecurs` below the node `(b, s)` at `depth`.
fn expand_from(arena: &mut Arena, b: u32, s: usize, depth: u32, added: &mut usize) {
    if depth >= TREE_DEPTH {
        return;
    }
    let mut c = arena.blocks[b as usize].child[s];
    if c == LEAF {
        c = arena.alloc(Block::filled(arena.blocks[b as usize].value[s]));
        arena.blocks[b as usize].child[s] = c;
        *added += 8;
    }
    for i in 0..8 {
        if arena.blocks[c as usize].child[i] != EMPTY {
            expand_from(arena, c, i, depth + 1, added);
        }
    }
}

/// OctoMap's `updateInnerOccupancyRecurs` below block `b`; returns the largest child.
fn update_inner(arena: &mut Arena, b: u32) -> f32 {
    for i in 0..8 {
        let c = arena.blocks[b as usize].child[i];
        if c < LEAF {
            let v = update_inner(arena, c);
            arena.blocks[b as usize].value[i] = v;
        }
    }
    arena.blocks[b as usize].max_child()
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
        for depth in (1..TREE_DEPTH).rev() {
            let n = prune_at(&mut self.arena, root, 0, depth);
            self.size -= 8 * n;
            if n == 0 {
                break;
            }
        }
    }

    /// OctoMap's `expand()`: expands every pruned node down to depth 16.
    pub fn expand(&mut self) {
        self.changed();
        if self.arena.root().1 == EMPTY {
            return;
        }
        let mut added = 0;
        expand_from(&mut self.arena, 0, 0, 0, &mut added);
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
        for b in &mut self.arena.blocks {
            for v in &mut b.value {
                *v = if *v >= occ { max } else { min };
            }
        }
    }

    /// OctoMap's `updateInnerOccupancy()`: sets every inner node to its largest child, bottom up
    /// (after updates with `lazy_eval`).
    pub fn update_inner_occupancy(&mut self) {
        self.changed();
        let root = self.arena.root().1;
        if root < LEAF {
            let v = update_inner(&mut self.arena, root);
            self.arena.blocks[0].value[0] = v;
        }
    }

    /// OctoMap's `clear()`: deletes every node. Parameters, the bounding box and the changed keys
    /// stay.
    pub fn clear(&mut self) {
        self.changed();
        self.arena = Arena::default();
        self.size = 0;
        self.negative_zero = self.occupancy().has_negative_zero();
    }
}
