//! Safe node handles: OctoMap's navigation and editing of single nodes (`getRoot`,
//! `getNodeChild`, `createNodeChild`, `deleteNodeChild`, `expandNode`, `pruneNode`,
//! `updateNodeLogOdds`, ...) without pointers into the map.
//!
//! A [`NodeHandle`] names a node by its map's identity, the map's generation when the handle was
//! made, and the node's key and depth. Every change of the map's tree (an update, an insert, a
//! prune, a read, a change through a handle, ...) bumps its generation, so a handle made before
//! it is stale: using it is an [`ErrorKind::InvalidArgument`](crate::ErrorKind) error, never a
//! read of a node that moved or went. A change made through a handle refreshes that handle (and
//! returns fresh handles for new children), so code in OctoMap's style (create a child, then
//! expand it) goes on with the handle it changed; other handles are fetched again from
//! [`Map::root`]. A handle is found again by walking from the root along its key (at most 16
//! steps), so even a handle that slipped past these checks could only reach a node that exists.

use std::sync::atomic::{AtomicU64, Ordering};

use super::data::with_data;
use super::edit::{child_index, release_subtree};
use super::iter::{child_key, TreeNode};
use super::ops::expand_leaf;
use super::store::{Block, Nodes, Payload, Store, EMPTY, LEAF};
use super::update::prune;
use super::Map;
use crate::error::{Error, Result};
use crate::key::{OcTreeKey, TREE_DEPTH, TREE_MAX_VAL};

/// The next map identity (0 is never given, so a zeroed handle is always foreign).
static NEXT_MAP_ID: AtomicU64 = AtomicU64::new(1);

/// A new map identity, unique in the process.
pub(crate) fn new_map_id() -> u64 {
    NEXT_MAP_ID.fetch_add(1, Ordering::Relaxed)
}

/// A node of a map, OctoMap's `NODE*` made safe: valid until the map's next change, except that
/// a change made through a handle refreshes that handle; a stale handle, or one of another map,
/// is an error, never a crash. Its fields are for the map only. The default (all-zero) handle
/// names no node of any map.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NodeHandle {
    /// The map's identity.
    map: u64,
    /// The map's generation when the handle was made.
    generation: u64,
    /// The node's key, as OctoMap's `tree_iterator` gives it (the key of its centre).
    key: OcTreeKey,
    /// The node's depth, 0 (the root) to 16.
    depth: u32,
}

impl NodeHandle {
    /// The node's key, as OctoMap's `tree_iterator::getKey()` (for a depth-16 node the cell's
    /// key, above it the key of the node's centre).
    pub fn key(&self) -> OcTreeKey {
        self.key
    }

    /// The node's depth, 0 (the root) to 16.
    pub fn depth(&self) -> u32 {
        self.depth
    }
}

/// Where a node lives: slot `slot` of block `block`.
#[derive(Clone, Copy)]
struct Slot {
    block: u32,
    slot: usize,
}

/// Fails for a child index above 7.
fn check_child_index(i: u32) -> Result<usize> {
    if i < 8 {
        Ok(i as usize)
    } else {
        Err(Error::invalid(format!(
            "child index {i} is out of range (0 to 7)"
        )))
    }
}

impl Map {
    /// Marks a change of the tree: every [`NodeHandle`] made before it is stale.
    pub(crate) fn changed(&mut self) {
        self.generation = self.generation.wrapping_add(1);
    }

    /// A handle for the node of `key` at `depth` in the current generation.
    fn handle(&self, key: OcTreeKey, depth: u32) -> NodeHandle {
        NodeHandle {
            map: self.id,
            generation: self.generation,
            key,
            depth,
        }
    }

    /// Finds the node of `h`: fails for another map's handle, a stale one, or (defensively) a
    /// node that is not there.
    fn locate(&self, h: &NodeHandle) -> Result<Slot> {
        if h.map != self.id {
            return Err(Error::invalid("the node handle belongs to another map"));
        }
        if h.generation != self.generation {
            return Err(Error::invalid(
                "stale node handle: the map changed since the handle was made",
            ));
        }
        let missing = || Error::invalid("the node handle names no node of the map");
        if h.depth > TREE_DEPTH || self.arena.root().1 == EMPTY {
            return Err(missing());
        }
        let mut at = Slot { block: 0, slot: 0 };
        for d in 0..h.depth {
            let c = self.arena.blocks[at.block as usize].child[at.slot];
            let pos = child_index(h.key, d);
            if c >= LEAF || self.arena.blocks[c as usize].child[pos] == EMPTY {
                return Err(missing());
            }
            at = Slot {
                block: c,
                slot: pos,
            };
        }
        Ok(at)
    }

    /// The entry of the node's slot: [`LEAF`] or the index of its children's block.
    fn children_of(&self, at: Slot) -> u32 {
        self.arena.blocks[at.block as usize].child[at.slot]
    }

    /// The node's log-odds, mutably.
    fn value_mut(&mut self, at: Slot) -> &mut f32 {
        &mut self.arena.blocks[at.block as usize].value[at.slot]
    }

    /// Bumps the generation for a change through `h` and refreshes `h`.
    fn changed_through(&mut self, h: &mut NodeHandle) {
        self.changed();
        h.generation = self.generation;
    }

    /// OctoMap's `getRoot()`: the root's handle, `None` for an empty map.
    pub fn root(&self) -> Option<NodeHandle> {
        (self.arena.root().1 != EMPTY).then(|| {
            self.handle(
                OcTreeKey {
                    k: [TREE_MAX_VAL as u16; 3],
                },
                0,
            )
        })
    }

    /// The node of `h` as [`Map::tree_nodes`] shows it (key, depth, log-odds, size, centre;
    /// `is_leaf` when it has no children). Fails for a stale or foreign handle.
    pub fn node(&self, h: &NodeHandle) -> Result<TreeNode> {
        let at = self.locate(h)?;
        let value = self.arena.blocks[at.block as usize].value[at.slot];
        let leaf = self.children_of(at) == LEAF;
        Ok(TreeNode::new(
            h.key,
            h.depth,
            value,
            leaf,
            self.resolution(),
        ))
    }

    /// OctoMap's `nodeHasChildren(node)`.
    pub fn node_has_children(&self, h: &NodeHandle) -> Result<bool> {
        Ok(self.children_of(self.locate(h)?) < LEAF)
    }

    /// OctoMap's `nodeChildExists(node, i)`; fails for `i` above 7.
    pub fn node_child_exists(&self, h: &NodeHandle, i: u32) -> Result<bool> {
        let i = check_child_index(i)?;
        let c = self.children_of(self.locate(h)?);
        Ok(c < LEAF && self.arena.blocks[c as usize].child[i] != EMPTY)
    }

    /// OctoMap's `getNodeChild(node, i)`: the handle of child `i`. Fails where it does not exist
    /// (where OctoMap's assertion fails).
    pub fn node_child(&self, h: &NodeHandle, i: u32) -> Result<NodeHandle> {
        if !self.node_child_exists(h, i)? {
            return Err(Error::invalid(format!("the node has no child {i}")));
        }
        Ok(self.child_handle(h, i as usize))
    }

    /// The handle of child `i` of the node of `h`, in the current generation.
    fn child_handle(&self, h: &NodeHandle, i: usize) -> NodeHandle {
        let off = (TREE_MAX_VAL >> (h.depth + 1)) as u16;
        self.handle(
            OcTreeKey {
                k: child_key(h.key.k, i, off),
            },
            h.depth + 1,
        )
    }

    /// OctoMap's `isNodeCollapsible(node)`: all eight children exist, have no children and equal
    /// log-odds.
    pub fn is_node_collapsible(&self, h: &NodeHandle) -> Result<bool> {
        let c = self.children_of(self.locate(h)?);
        if c >= LEAF || !self.arena.blocks[c as usize].collapsible() {
            return Ok(false);
        }
        // The node type's rule beyond log-odds (a stamped map's nodes compare their stamps).
        let c = c as usize;
        Ok(match &self.data {
            super::data::Data::Plain => true,
            super::data::Data::Color(d) => Payload::collapsible(&d[c]),
            super::data::Data::Stamp(d) => Payload::collapsible(&d[c]),
        })
    }

    /// OctoMap's `createNodeChild(node, i)`: a new child `i` of log-odds 0, without children;
    /// `size()` grows by one. Returns its handle and refreshes `h`. Fails where the child exists
    /// (OctoMap's assertion) or the node is at depth 16.
    pub fn create_node_child(&mut self, h: &mut NodeHandle, i: u32) -> Result<NodeHandle> {
        let i = check_child_index(i)?;
        let at = self.locate(h)?;
        if h.depth == TREE_DEPTH {
            return Err(Error::invalid("a node at depth 16 has no children"));
        }
        let c = self.children_of(at);
        if c != LEAF && self.arena.blocks[c as usize].child[i] != EMPTY {
            return Err(Error::invalid(format!(
                "child {i} of the node exists already"
            )));
        }
        crate::memory::catch(|| {
            with_data!(self.data, |data| {
                let n = &mut Nodes::new(&mut self.arena, data);
                if c == LEAF {
                    let b = n.alloc(Block::with_new_child(i), [Payload::NEW; 8]);
                    n.link(at.block, at.slot, b);
                } else {
                    let blk = n.block_mut(c);
                    blk.child[i] = LEAF;
                    blk.value[i] = 0.0;
                    n.set_data(c, i, Payload::NEW);
                }
            });
            Ok(())
        })?;
        self.size += 1;
        self.changed_through(h);
        Ok(self.child_handle(h, i))
    }

    /// OctoMap's `deleteNodeChild(node, i)`: deletes child `i` with everything below it;
    /// `size()` drops by one, as in OctoMap (which does not count the nodes below; Debian's
    /// build aborts on a child that has children). Refreshes `h`. Fails where the child does not
    /// exist.
    pub fn delete_node_child(&mut self, h: &mut NodeHandle, i: u32) -> Result<()> {
        let i = check_child_index(i)?;
        let at = self.locate(h)?;
        let c = self.children_of(at);
        if c >= LEAF || self.arena.blocks[c as usize].child[i] == EMPTY {
            return Err(Error::invalid(format!("the node has no child {i}")));
        }
        let gone = self.arena.blocks[c as usize].child[i];
        if gone < LEAF {
            release_subtree(&mut self.arena, gone);
        }
        self.arena.blocks[c as usize].child[i] = EMPTY;
        if self.arena.blocks[c as usize]
            .child
            .iter()
            .all(|&x| x == EMPTY)
        {
            // No child left: the node is a leaf again (OctoMap keeps an empty children array,
            // which every call treats as none).
            self.arena.release(c);
            self.arena.blocks[at.block as usize].child[at.slot] = LEAF;
        }
        self.size -= 1;
        self.changed_through(h);
        Ok(())
    }

    /// OctoMap's `expandNode(node)`: eight new children with the node's log-odds; `size()` grows
    /// by eight. Refreshes `h`. Fails where the node has children (OctoMap's assertion) or is at
    /// depth 16.
    pub fn expand_node(&mut self, h: &mut NodeHandle) -> Result<()> {
        let at = self.locate(h)?;
        if h.depth == TREE_DEPTH {
            return Err(Error::invalid("a node at depth 16 cannot be expanded"));
        }
        let c = self.children_of(at);
        if c < LEAF {
            return Err(Error::invalid("the node has children already"));
        }
        crate::memory::catch(|| {
            with_data!(self.data, |data| expand_leaf(
                &mut Nodes::new(&mut self.arena, data),
                at.block,
                at.slot
            ));
            Ok(())
        })?;
        self.size += 8;
        self.changed_through(h);
        Ok(())
    }

    /// OctoMap's `pruneNode(node)`: where the node is collapsible, it takes its children's
    /// log-odds and loses them (`size()` drops by eight); returns whether it was pruned.
    /// Refreshes `h`.
    pub fn prune_node(&mut self, h: &mut NodeHandle) -> Result<bool> {
        let at = self.locate(h)?;
        let pruned = with_data!(self.data, |data| prune(
            &mut Nodes::new(&mut self.arena, data),
            at.block,
            at.slot
        ));
        if !pruned {
            return Ok(false);
        }
        self.size -= 8;
        self.changed_through(h);
        Ok(true)
    }

    /// OcTreeNode's `setLogOdds(value)`: the node's log-odds becomes `value`, unclamped, and
    /// nothing else changes (the nodes above keep theirs). Refreshes `h`.
    pub fn set_node_log_odds(&mut self, h: &mut NodeHandle, value: f32) -> Result<()> {
        let at = self.locate(h)?;
        *self.value_mut(at) = value;
        if value == 0.0 && value.is_sign_negative() {
            self.negative_zero = true;
        }
        self.changed_through(h);
        Ok(())
    }

    /// OctoMap's `updateNodeLogOdds(node, update)`: adds `update` to the node's log-odds and
    /// clamps the sum to the clamping bounds (a stamped map's node takes the time); the nodes
    /// above keep theirs. Refreshes `h`.
    pub fn update_node_log_odds(&mut self, h: &mut NodeHandle, update: f32) -> Result<()> {
        let at = self.locate(h)?;
        let v = self.bounds().add(*self.value_mut(at), update);
        let now = self.now();
        self.set_node_log_odds(h, v)?;
        with_data!(self.data, |data| {
            Nodes::new(&mut self.arena, data).map_data(at.block, at.slot, |d| d.updated(now));
        });
        Ok(())
    }

    /// The data word of the node of `h`: a colour map's `r | g << 8 | b << 16`, a stamped map's
    /// time stamp, 0 for an `OcTree`.
    pub fn node_data_word(&self, h: &NodeHandle) -> Result<u32> {
        let at = self.locate(h)?;
        Ok(self.word_at(at.block, at.slot))
    }

    /// Sets the data word of the node of `h` (ColorOcTreeNode's `setColor`, OcTreeNodeStamped's
    /// `setTimestamp`); fails for an `OcTree`. Refreshes `h`.
    pub fn set_node_data_word(&mut self, h: &mut NodeHandle, word: u32) -> Result<()> {
        let at = self.locate(h)?;
        if self.kind() == super::MapKind::OcTree {
            return Err(Error::invalid("an OcTree's nodes hold no data"));
        }
        self.set_word_at(at.block, at.slot, word);
        self.changed_through(h);
        Ok(())
    }

    /// OctoMap's `integrateHit(node)`: `update_node_log_odds` with the hit log-odds.
    pub fn integrate_hit(&mut self, h: &mut NodeHandle) -> Result<()> {
        self.update_node_log_odds(h, self.occupancy().prob_hit_log)
    }

    /// OctoMap's `integrateMiss(node)`: `update_node_log_odds` with the miss log-odds.
    pub fn integrate_miss(&mut self, h: &mut NodeHandle) -> Result<()> {
        self.update_node_log_odds(h, self.occupancy().prob_miss_log)
    }

    /// OctoMap's `nodeToMaxLikelihood(node)`: the upper clamping bound when the node is
    /// occupied, else the lower one. Refreshes `h`.
    pub fn node_to_max_likelihood(&mut self, h: &mut NodeHandle) -> Result<()> {
        let occ = self.occupancy();
        let v = self.node(h)?.log_odds;
        let ml = if self.is_occupied(v) {
            occ.clamping_thres_max_log
        } else {
            occ.clamping_thres_min_log
        };
        self.set_node_log_odds(h, ml)
    }

    /// OcTreeNode's `updateOccupancyChildren()`: the node takes its children's largest
    /// log-odds (`-f32::MAX` when it has none, as OctoMap's `getMaxChildLogOdds`; a stamped
    /// map's node takes the time). Refreshes `h`.
    pub fn update_occupancy_children(&mut self, h: &mut NodeHandle) -> Result<()> {
        let at = self.locate(h)?;
        let c = self.children_of(at);
        let max = if c < LEAF {
            self.arena.blocks[c as usize].max_child()
        } else {
            -f32::MAX
        };
        let now = self.now();
        self.set_node_log_odds(h, max)?;
        self.inner_updated(at.block, at.slot, now);
        Ok(())
    }
}
