//! Whole-map comparison and copying (OctoMap's `operator==` and copy constructor) and node
//! deletion (`deleteNode`).

use super::store::{Arena, Block, Store, EMPTY, LEAF};
use super::Map;
use crate::batch::Batch;
use crate::key::{OcTreeKey, Point3, TREE_DEPTH};

/// Gives block `b` and every block below it back to the arena.
pub(crate) fn release_subtree(arena: &mut Arena, b: u32) {
    for i in 0..8 {
        let c = arena.blocks[b as usize].child[i];
        if c < LEAF {
            release_subtree(arena, c);
        }
    }
    arena.release(b);
}

/// Child index of `key` below a node at `depth` (OctoMap's `computeChildIdx(key, 15 - depth)`).
#[inline]
pub(crate) fn child_index(key: OcTreeKey, depth: u32) -> usize {
    let bit = TREE_DEPTH - 1 - depth;
    (0..3)
        .map(|a| usize::from((key.k[a] >> bit) & 1) << a)
        .sum()
}

impl Map {
    /// OctoMap's `swapContent(other)`: the maps swap their nodes and node counts; resolution,
    /// parameters, bounding box and change detection stay with each.
    pub fn swap_content(&mut self, other: &mut Map) {
        self.changed();
        other.changed();
        std::mem::swap(&mut self.arena, &mut other.arena);
        std::mem::swap(&mut self.size, &mut other.size);
        std::mem::swap(&mut self.negative_zero, &mut other.negative_zero);
    }

    /// OctoMap's `calcNumNodes()`: the nodes counted by walking the tree (`size()` is the count
    /// that OctoMap keeps, which `delete_node` can make differ, as in OctoMap).
    pub fn calc_num_nodes(&self) -> usize {
        self.tree_nodes(0).count()
    }

    /// OctoMap's `memoryFullGrid()`: the bytes of a dense grid of `float`s over the map's metric
    /// size (0 for an empty map).
    pub fn memory_full_grid(&self) -> u64 {
        if self.arena.root().1 == EMPTY {
            return 0;
        }
        let [x, y, z] = self.metric_size();
        let r = self.resolution();
        ((x / r) * (y / r) * (z / r) * std::mem::size_of::<f32>() as f64) as u64
    }

    /// OctoMap's `deleteNode(key, depth)` (`depth` 0 = 16): deletes the node holding `key` at
    /// `depth` with everything below it, expanding pruned nodes on the way down; a parent that
    /// loses its last child goes too, and the parent that keeps children takes their largest
    /// log-odds. Returns OctoMap's value: true when the tree was empty or the root lost its last
    /// child, false otherwise (also when there was no such node). As in OctoMap, `size()` drops
    /// by one per deleted node, not counting the nodes below a deleted inner node.
    pub fn delete_node(&mut self, key: OcTreeKey, depth: u32) -> bool {
        self.changed();
        if self.arena.root().1 == EMPTY {
            return true;
        }
        let depth = match depth {
            0 => TREE_DEPTH,
            d => d.min(TREE_DEPTH),
        };
        let emptied = self.delete_below(0, 0, 0, depth, key);
        let root = self.arena.blocks[0].child[0];
        if emptied && root < LEAF {
            // The root keeps its log-odds and becomes a leaf, as OctoMap's childless root.
            self.arena.release(root);
            self.arena.link(0, 0, LEAF);
        }
        emptied
    }

    /// OctoMap's `deleteNode(point, depth)`: false, and nothing deleted, for a point outside the
    /// key range.
    pub fn delete_node_point(&mut self, p: Point3, depth: u32) -> bool {
        match self.keys().point_to_key_checked(p) {
            Some(key) => self.delete_node(key, depth),
            None => false,
        }
    }

    /// OctoMap's `deleteNodeRecurs(node, depth, max_depth, key)` for the node in slot `s` of
    /// block `b`, at `depth`: true when the caller is to delete that node.
    fn delete_below(
        &mut self,
        b: u32,
        s: usize,
        depth: u32,
        max_depth: u32,
        key: OcTreeKey,
    ) -> bool {
        if depth >= max_depth {
            return true;
        }
        let pos = child_index(key, depth);
        let mut c = self.arena.blocks[b as usize].child[s];
        if c == LEAF {
            if b == 0 {
                return false; // the root without children: nothing below it
            }
            // A pruned node: expanded into eight children of its log-odds.
            c = self
                .arena
                .alloc(Block::filled(self.arena.blocks[b as usize].value[s]));
            self.arena.link(b, s, c);
            self.size += 8;
        } else if self.arena.blocks[c as usize].child[pos] == EMPTY {
            return false;
        }
        if !self.delete_below(c, pos, depth + 1, max_depth, key) {
            return false;
        }
        let gone = self.arena.blocks[c as usize].child[pos];
        if gone < LEAF {
            release_subtree(&mut self.arena, gone);
        }
        self.arena.link(c, pos, EMPTY);
        self.size -= 1;
        let blk = self.arena.blocks[c as usize];
        if blk.child.iter().all(|&x| x == EMPTY) {
            return true;
        }
        self.arena.blocks[b as usize].value[s] = blk.max_child();
        false
    }
}

impl PartialEq for Map {
    /// OctoMap's `operator==`: the same resolution, the same node count (`size()`) and the same
    /// nodes in iteration order (depth, key and log-odds); the parameters are not compared.
    /// Log-odds are compared as floats, as OctoMap does, so a map holding a NaN (which
    /// `update_node` lets through, as OctoMap) is not equal even to itself.
    fn eq(&self, other: &Map) -> bool {
        self.resolution() == other.resolution()
            && self.size == other.size
            && self
                .tree_nodes(0)
                .map(|n| (n.depth, n.key, n.log_odds))
                .eq(other.tree_nodes(0).map(|n| (n.depth, n.key, n.log_odds)))
    }
}

impl Clone for Map {
    /// OctoMap's copy constructor: the tree, the parameters, the bounding box and change
    /// detection with its keys. The copy makes its own threads when it first needs them, and
    /// has no last insert yet.
    fn clone(&self) -> Map {
        Map {
            keys: self.keys,
            options: self.options,
            threads: self.threads,
            occ: self.occ,
            probs: self.probs,
            arena: self.arena.clone(),
            size: self.size,
            negative_zero: self.negative_zero,
            bbx: self.bbx,
            change_detection: self.change_detection,
            changes: self.changes.clone(),
            updater: None,
            batch: Batch::new(),
            last_apply: Default::default(),
            min_task_keys: self.min_task_keys,
            solo_now: false,
            id: super::nodes::new_map_id(),
            generation: 0,
        }
    }
}
