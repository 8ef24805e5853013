//! Whole-map comparison and copying (OctoMap's `operator==` and copy constructor) and node
//! deletion (`deleteNode`).

use super::data::with_data;
use super::ops::expand_leaf;
use super::store::{Arena, Nodes, Payload, Store, EMPTY, LEAF};
use super::Map;
use crate::batch::Batch;
use crate::error::{Error, Result};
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
    /// parameters, bounding box and change detection stay with each. Fails, both unchanged, for
    /// maps of different kinds (OctoMap swaps trees of one type only).
    pub fn swap_content(&mut self, other: &mut Map) -> Result<()> {
        if self.kind() != other.kind() {
            return Err(Error::invalid(format!(
                "cannot swap the nodes of an {} and an {}",
                self.kind().tree_type(),
                other.kind().tree_type()
            )));
        }
        self.changed();
        other.changed();
        std::mem::swap(&mut self.arena, &mut other.arena);
        std::mem::swap(&mut self.data, &mut other.data);
        std::mem::swap(&mut self.size, &mut other.size);
        std::mem::swap(&mut self.negative_zero, &mut other.negative_zero);
        Ok(())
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
        let now = self.now();
        let emptied = self.delete_below(0, 0, 0, depth, key, now);
        let root = self.arena.blocks[0].child[0];
        if emptied && root < LEAF {
            // The root keeps its log-odds and becomes a leaf, as OctoMap's childless root.
            self.arena.release(root);
            self.arena.blocks[0].child[0] = LEAF;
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
        now: u32,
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
            // A pruned node: expanded into eight children of its log-odds and data.
            c = with_data!(self.data, |data| expand_leaf(
                &mut Nodes::new(&mut self.arena, data),
                b,
                s
            ));
            self.size += 8;
        } else if self.arena.blocks[c as usize].child[pos] == EMPTY {
            return false;
        }
        if !self.delete_below(c, pos, depth + 1, max_depth, key, now) {
            return false;
        }
        let gone = self.arena.blocks[c as usize].child[pos];
        if gone < LEAF {
            release_subtree(&mut self.arena, gone);
        }
        self.arena.blocks[c as usize].child[pos] = EMPTY;
        self.size -= 1;
        let blk = self.arena.blocks[c as usize];
        if blk.child.iter().all(|&x| x == EMPTY) {
            return true;
        }
        self.arena.blocks[b as usize].value[s] = blk.max_child();
        self.inner_updated(b, s, now);
        false
    }

    /// `updateOccupancyChildren`'s change of the data of the node `(b, s)` (a stamped map's
    /// time), at time `now`.
    pub(crate) fn inner_updated(&mut self, b: u32, s: usize, now: u32) {
        with_data!(self.data, |data| {
            Nodes::new(&mut self.arena, data).map_data(b, s, |d| d.inner(now));
        })
    }
}

impl PartialEq for Map {
    /// OctoMap's `operator==`: the same kind and resolution, the same node count (`size()`) and
    /// the same nodes in iteration order (depth, key, log-odds, and a colour map's colours or a
    /// stamped map's stamps); the parameters are not compared.
    /// Log-odds are compared as floats, as OctoMap does, so a map holding a NaN (which
    /// `update_node` lets through, as OctoMap) is not equal even to itself.
    fn eq(&self, other: &Map) -> bool {
        self.kind() == other.kind()
            && self.resolution() == other.resolution()
            && self.size == other.size
            && self
                .tree_nodes(0)
                .map(|n| (n.depth, n.key, n.log_odds))
                .eq(other.tree_nodes(0).map(|n| (n.depth, n.key, n.log_odds)))
            && self.data_words() == other.data_words()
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
            data: self.data.clone(),
            clock: self.clock.clone(),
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
