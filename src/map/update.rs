//! `updateNode`: the walk from a (sub)tree root to a leaf, with OctoMap's semantics.
//!
//! For one key, [`Walker::update`] repeats `OccupancyOcTreeBase::updateNode`: the early return
//! when the cell's leaf already sits at the clamping bound in the update's direction, creation of
//! missing nodes, expansion of pruned ones, the clamped log-odds update, and change detection.
//! What OctoMap does on the way back up (prune the node when its eight children are equal leaves,
//! else set it to the largest child) is *finalization*.
//!
//! In [`Mode::Eager`] every key is finalized up to the root at once, exactly as OctoMap does. In
//! [`Mode::Deferred`] keys arrive in Morton order and a node is finalized once, when the walk
//! leaves its subtree. The result is the same tree: an update's effect depends only on the state
//! of its own cell, which pruning and expansion preserve, and inner values are never read while
//! updating. (The one difference: a leaf of log-odds `-0.0` among `+0.0` siblings may come out
//! with the other sign, as OctoMap's intermediate prune-then-expand copies one sibling's bits;
//! maps that can hold `-0.0` use [`Mode::Eager`].) Consecutive keys also share their path from
//! the root, which saves most of the walk. A batch goes further: [`apply_keys`] hands the walker
//! the keys of one brick of 8 x 8 x 8 cells at a time ([`Walker::update_brick`], in `brick.rs`),
//! which visits each node below the brick's once for all of them.

mod brick;

use std::collections::HashMap;

use brick::{brick_cell, BrickKeys, BRICK_DEPTH};

use super::store::{Block, Payload, Store, EMPTY, LEAF};
use crate::batch::FreeBrick;
use crate::key::{shared_depth, OcTreeKey, TREE_DEPTH};

/// The occupancy thresholds that an update needs.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Bounds {
    /// Lower clamping bound (log-odds).
    pub min: f32,
    /// Upper clamping bound (log-odds).
    pub max: f32,
    /// Occupancy threshold (log-odds), for change detection.
    pub occupied: f32,
}

/// Where OctoMap's early abort stops one update: at a leaf of log-odds at or below `low`, or at
/// or above `high` (NaN: never).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Stop {
    low: f32,
    high: f32,
}

impl Stop {
    /// Whether the update returns early at a leaf of log-odds `value`.
    #[inline(always)]
    pub fn at(&self, value: f32) -> bool {
        value <= self.low || value >= self.high
    }
}

impl Bounds {
    /// Where `update` returns early: at the upper bound when it is not negative, at the lower
    /// bound when it is not positive (a NaN update never).
    #[inline]
    pub fn stop(&self, update: f32) -> Stop {
        Stop {
            low: if update <= 0.0 { self.min } else { f32::NAN },
            high: if update >= 0.0 { self.max } else { f32::NAN },
        }
    }

    /// OctoMap's early abort: the leaf already sits at the bound that `update` pushes towards.
    #[inline]
    pub fn at_bound(&self, update: f32, value: f32) -> bool {
        self.stop(update).at(value)
    }

    /// OctoMap's `updateNodeLogOdds`: `value + update`, clamped to the bounds (NaN passes).
    #[inline]
    pub fn add(&self, value: f32, update: f32) -> f32 {
        let v = value + update;
        if v < self.min {
            self.min
        } else if v > self.max {
            self.max
        } else {
            v
        }
    }
}

/// When inner nodes are pruned and updated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Mode {
    /// After every key, up to the root (OctoMap's order of operations).
    Eager,
    /// When the walk leaves a node's subtree; keys must come in ascending Morton order.
    Deferred,
    /// Never (`lazy_eval`): inner nodes keep their values until `updateInnerOccupancy`.
    Lazy,
}

/// The changed keys of change detection: key -> whether the node is new.
pub(crate) type Changes = HashMap<OcTreeKey, bool>;

/// Records an update's effect on change detection into `changes`, as OctoMap does.
pub(crate) fn record_change(changes: &mut Changes, key: OcTreeKey, created: bool) {
    if created {
        changes.entry(key).or_insert(true);
    } else {
        match changes.get(&key) {
            None => {
                changes.insert(key, false);
            }
            Some(false) => {
                changes.remove(&key);
            }
            Some(true) => {}
        }
    }
}

/// The indices of the set bits of `mask`, ascending.
#[inline(always)]
pub(crate) fn bits(mut mask: u8) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (mask != 0).then(|| {
            let p = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            p
        })
    })
}

/// The child index of `morton`'s path at `depth` (OctoMap's `computeChildIdx`).
#[inline(always)]
pub(crate) fn child_index(morton: u64, depth: u32) -> usize {
    ((morton >> (3 * (TREE_DEPTH - 1 - depth))) & 7) as usize
}

/// Finalizes the node in `(block, slot)` at time `now`: prunes it when its eight children are
/// equal leaves, otherwise sets it to the largest child (OctoMap's `updateOccupancyChildren`).
/// Returns the change in node count.
#[inline]
pub(crate) fn finalize<S: Store>(store: &mut S, block: u32, slot: usize, now: u32) -> i64 {
    let c = store.block(block).child[slot];
    if c >= LEAF {
        return 0;
    }
    let kids: Block = *store.block(c);
    if collapse(store, (block, slot), c, &kids) {
        return -8;
    }
    store.block_mut(block).value[slot] = kids.max_child();
    if S::P::TIMED {
        store.map_data(block, slot, |d| d.inner(now));
    }
    0
}

/// OctoMap's `pruneNode` for the node in `(block, slot)`: where its eight children are equal
/// leaves (for the node type), it takes their log-odds and data and loses them. Returns whether
/// it did.
#[inline]
pub(crate) fn prune<S: Store>(store: &mut S, block: u32, slot: usize) -> bool {
    let c = store.block(block).child[slot];
    if c >= LEAF {
        return false;
    }
    let kids: Block = *store.block(c);
    collapse(store, (block, slot), c, &kids)
}

/// [`prune`] of the node `at`, whose children are block `c` holding `kids`.
#[inline]
fn collapse<S: Store>(store: &mut S, (block, slot): (u32, usize), c: u32, kids: &Block) -> bool {
    if !kids.collapsible() {
        return false;
    }
    let data = store.data(c);
    if !S::P::collapsible(&data) {
        return false;
    }
    store.block_mut(block).value[slot] = kids.value[0];
    store.set_data(block, slot, S::P::pruned(&data));
    store.release(c);
    store.link(block, slot, LEAF);
    true
}
/// What a walk does to its leaf.
#[derive(Clone, Copy)]
enum Change {
    /// `updateNode`: adds the log-odds, clamped; returns early when the leaf is at the bound.
    Add(f32),
    /// `setNodeValue`: sets the (clamped) log-odds.
    Set(f32),
}

#[derive(Clone, Copy, Default)]
struct Level {
    block: u32,
    slot: u8,
    dirty: bool,
}

/// Applies updates below one root node, keeping the path of the last key.
pub(crate) struct Walker<'a, S: Store> {
    store: S,
    bounds: Bounds,
    mode: Mode,
    /// Change detection: the map's changed keys (read) and this walk's records (written).
    detect: Option<&'a Changes>,
    /// `(key, created)` for every leaf whose change detection must be recorded.
    pub records: Vec<(OcTreeKey, bool)>,
    /// Nodes created minus nodes deleted.
    pub size_delta: i64,
    /// Whether any key walked (did not return early).
    pub walked: bool,
    /// The time of the updates, for node data that keep it (a stamped map's).
    pub now: u32,
    root: (u32, u8),
    base: u32,
    /// The root was just created and has not received a key yet.
    fresh: bool,
    path: [Level; 17],
    len: usize,
    prev: u64,
}

impl<'a, S: Store> Walker<'a, S> {
    /// A walker below the node in slot `root.1` of block `root.0`, at depth `base`. `fresh` says
    /// that the node was just created (by the caller) for the first key. When `base` is 0 and
    /// the root slot is [`EMPTY`], the first key creates the root.
    pub fn new(
        store: S,
        root: (u32, u8),
        base: u32,
        fresh: bool,
        bounds: Bounds,
        mode: Mode,
        detect: Option<&'a Changes>,
    ) -> Self {
        Self {
            store,
            bounds,
            mode,
            detect,
            records: Vec::new(),
            size_delta: 0,
            walked: false,
            now: 0,
            root,
            base,
            fresh,
            path: [Level::default(); 17],
            len: 0,
            prev: 0,
        }
    }

    /// `updateNode(key, update)` for the key of Morton code `morton` ([`OcTreeKey::morton`]).
    /// Returns the log-odds of the leaf that holds the key afterwards.
    pub fn update(&mut self, morton: u64, update: f32) -> f32 {
        self.change(morton, Change::Add(update))
    }

    /// `setNodeValue(key, value)` for the key of Morton code `morton`, with `value` clamped
    /// already.
    pub fn set(&mut self, morton: u64, value: f32) -> f32 {
        self.change(morton, Change::Set(value))
    }

    #[inline(always)]
    fn change(&mut self, morton: u64, change: Change) -> f32 {
        self.start(morton);
        let v = self.walk(morton, change);
        if self.mode == Mode::Eager {
            self.finish();
        }
        self.prev = morton;
        v
    }

    /// Finalizes every node still on the path; call once after the last key.
    pub fn finish(&mut self) {
        self.pop_to(0);
    }

    /// Keeps the part of the path shared with `morton` (all of it for a new walk, after creating
    /// the root if there is none).
    #[inline]
    fn start(&mut self, morton: u64) {
        if self.len == 0 {
            let (b, s) = self.root;
            if self.store.block(b).child[s as usize] == EMPTY {
                let blk = self.store.block_mut(b);
                blk.value[s as usize] = 0.0;
                self.store.link(b, s as usize, LEAF);
                self.store.set_data(b, s as usize, S::P::NEW);
                self.size_delta += 1;
                self.fresh = true;
            }
            self.path[0] = Level {
                block: b,
                slot: s,
                dirty: false,
            };
            self.len = 1;
            return;
        }
        let shared = shared_depth(morton, self.prev);
        let keep = self.len.min((shared + 1 - self.base) as usize);
        self.pop_to(keep);
    }

    /// Finalizes and drops the path levels from `keep` on (deepest first).
    #[inline]
    fn pop_to(&mut self, keep: usize) {
        while self.len > keep {
            self.len -= 1;
            let l = self.path[self.len];
            if l.dirty {
                self.size_delta += finalize(&mut self.store, l.block, l.slot as usize, self.now);
            }
        }
    }

    #[inline(always)]
    fn walk(&mut self, morton: u64, change: Change) -> f32 {
        let leaf = (TREE_DEPTH - self.base) as usize;
        let (lvl, node, found) = self.search(morton, leaf);
        let created = self.fresh && lvl == 0;
        if let (Change::Add(update), true, false) = (change, found, created) {
            let v = self.store.block(node.block).value[node.slot as usize];
            if self.bounds.at_bound(update, v) {
                return v;
            }
        }
        // Walk: create or expand down to the last level.
        self.walked = true;
        self.fresh = false;
        self.mark_dirty(lvl);
        let (node, created) = self.descend(lvl, node, created, morton, leaf);
        let v = self.update_leaf(node.block, node.slot as usize, created, morton, change);
        if S::P::PRUNE_AT_ONCE && self.mode == Mode::Deferred {
            self.prune_up();
        }
        v
    }

    /// Follows existing nodes towards `morton` from the deepest kept level, down to level
    /// `limit` at most; the path ends at the last node reached. Returns its level, the node, and
    /// whether it was found: false where the next node on the way does not exist.
    #[inline(always)]
    fn search(&mut self, morton: u64, limit: usize) -> (usize, Level, bool) {
        let mut lvl = self.len - 1;
        let mut node = self.path[lvl];
        let mut found = true;
        while lvl < limit {
            let c = self.store.block(node.block).child[node.slot as usize];
            if c == LEAF {
                break;
            }
            let pos = child_index(morton, self.base + lvl as u32);
            if self.store.block(c).child[pos] == EMPTY {
                found = false;
                break;
            }
            lvl += 1;
            node = Level {
                block: c,
                slot: pos as u8,
                dirty: false,
            };
            self.path[lvl] = node;
        }
        self.len = lvl + 1;
        (lvl, node, found)
    }

    /// Marks the path's levels up to `lvl` dirty, to be finalized when the walk leaves them
    /// (none in [`Mode::Lazy`]).
    #[inline(always)]
    fn mark_dirty(&mut self, lvl: usize) {
        if self.mode == Mode::Lazy {
            return;
        }
        // A dirty level's ancestors are dirty already.
        for l in self.path[..=lvl].iter_mut().rev() {
            if l.dirty {
                break;
            }
            l.dirty = true;
        }
    }

    /// Creates or expands the nodes on `morton`'s way from level `lvl` (the path's end, `node`;
    /// `created`: just created) down to level `limit`, as OctoMap's `updateNodeRecurs`. Returns
    /// the node at `limit` and whether it was created.
    #[inline(always)]
    fn descend(
        &mut self,
        mut lvl: usize,
        mut node: Level,
        mut created: bool,
        morton: u64,
        limit: usize,
    ) -> (Level, bool) {
        let dirty = self.mode != Mode::Lazy;
        while lvl < limit {
            let pos = child_index(morton, self.base + lvl as u32);
            let (kids, new) = self.kids(node.block, node.slot as usize, created, 1 << pos);
            created = new != 0;
            lvl += 1;
            node = Level {
                block: kids,
                slot: pos as u8,
                dirty,
            };
            self.path[lvl] = node;
        }
        self.len = lvl + 1;
        (node, created)
    }

    /// The block of the children of the node in `(b, s)` (`created`: just created), for
    /// updates below its children in `present`: a new block of just those (a node just created,
    /// OctoMap's `createNodeChild`), the node's expansion (a pruned leaf: eight copies of it,
    /// `expandNode`), or its own block with those that are missing created. Returns the block
    /// and the children created.
    #[inline(always)]
    fn kids(&mut self, b: u32, s: usize, created: bool, present: u8) -> (u32, u8) {
        let c = self.store.block(b).child[s];
        if c == LEAF {
            let (blk, data, new) = if created {
                let mut blk = Block::NONE;
                for p in bits(present) {
                    blk.child[p] = LEAF;
                }
                self.size_delta += present.count_ones() as i64;
                (blk, [S::P::NEW; 8], present)
            } else {
                self.size_delta += 8;
                let d = self.store.data(b)[s];
                (Block::filled(self.store.block(b).value[s]), [d; 8], 0)
            };
            let k = self.store.alloc(blk, data);
            self.store.link(b, s, k);
            return (k, new);
        }
        // (One mask for the eight, where a test per child mispredicts.)
        let new = self.store.block(c).missing() & present;
        for p in bits(new) {
            self.store.block_mut(c).value[p] = 0.0;
            self.store.link(c, p, LEAF);
            self.store.set_data(c, p, S::P::NEW);
        }
        self.size_delta += new.count_ones() as i64;
        (c, new)
    }

    /// The leaf in `(b, s)` (`created`: just created), of the key of Morton code `morton`:
    /// OctoMap's `updateNodeLogOdds` (or `setLogOdds`), then change detection. Returns the new
    /// log-odds.
    #[inline(always)]
    fn update_leaf(&mut self, b: u32, s: usize, created: bool, morton: u64, change: Change) -> f32 {
        let blk = self.store.block_mut(b);
        let before = blk.value[s];
        let v = match change {
            Change::Add(update) => self.bounds.add(before, update),
            Change::Set(value) => value,
        };
        blk.value[s] = v;
        self.leaf_changed(
            b,
            s,
            created,
            morton,
            before,
            matches!(change, Change::Add(_)),
        );
        v
    }

    /// What follows a change of the leaf in `(b, s)` (`created`: just created) of the key of
    /// Morton code `morton` from log-odds `before`: where `added` (`updateNodeLogOdds`), the node
    /// data's update; then change detection's record.
    #[inline(always)]
    fn leaf_changed(
        &mut self,
        b: u32,
        s: usize,
        created: bool,
        morton: u64,
        before: f32,
        added: bool,
    ) {
        if added && S::P::TIMED {
            let now = self.now;
            self.store.map_data(b, s, |d| d.updated(now));
        }
        let (v, occupied) = (self.store.block(b).value[s], self.bounds.occupied);
        if self.detect.is_some() && (created || (before >= occupied) != (v >= occupied)) {
            self.records.push((OcTreeKey::from_morton(morton), created));
        }
    }

    /// OctoMap's pruning after an update: the leaf's parent, then each node above, while they
    /// collapse. The path ends at the last node pruned.
    fn prune_up(&mut self) {
        while self.len >= 2 {
            let parent = self.path[self.len - 2];
            if !prune(&mut self.store, parent.block, parent.slot as usize) {
                break;
            }
            self.size_delta -= 8;
            self.len -= 1;
        }
    }
}

/// The Morton code of `keys[i]`, `u64::MAX` past the end (above every key's).
#[inline(always)]
fn morton_at(keys: &[OcTreeKey], i: usize) -> u64 {
    keys.get(i).map_or(u64::MAX, |k| k.morton())
}

/// The keys of `keys` from `*i` on that lie in the brick of coordinates `brick` (the keys
/// shifted right by 3), as the words of [`BrickKeys`]; moves `*i` past them.
#[inline(always)]
fn brick_words(keys: &[OcTreeKey], i: &mut usize, brick: [u16; 3]) -> [u64; 8] {
    let mut words = [0u64; 8];
    while let Some(k) = keys.get(*i) {
        if k.k.map(|c| c >> 3) != brick {
            break;
        }
        let m = brick_cell(*k);
        words[m >> 6] |= 1 << (m & 63);
        *i += 1;
    }
    words
}

/// The free keys of an apply: a list, or brick by brick (as a [`crate::Batch`] holds them);
/// ascending in Morton order either way.
#[derive(Clone, Copy, Debug)]
pub(crate) enum FreeCells<'k> {
    Keys(&'k [OcTreeKey]),
    Bricks(&'k [FreeBrick]),
}

impl<'k> FreeCells<'k> {
    /// The keys, or the bricks, `range` of them.
    pub fn slice(self, range: std::ops::Range<usize>) -> Self {
        match self {
            FreeCells::Keys(k) => FreeCells::Keys(&k[range]),
            FreeCells::Bricks(b) => FreeCells::Bricks(&b[range]),
        }
    }

    /// The number of keys, or of bricks.
    pub fn len(&self) -> usize {
        match self {
            FreeCells::Keys(k) => k.len(),
            FreeCells::Bricks(b) => b.len(),
        }
    }

    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The Morton code of key `i`, or of brick `i`'s first cell.
    pub fn morton(&self, i: usize) -> u64 {
        match self {
            FreeCells::Keys(k) => k[i].morton(),
            FreeCells::Bricks(b) => b[i].0,
        }
    }

    /// The Morton codes of the keys, in order.
    fn mortons(self) -> impl Iterator<Item = u64> + 'k {
        let (keys, bricks) = match self {
            FreeCells::Keys(k) => (k, &[][..]),
            FreeCells::Bricks(b) => (&[][..], b),
        };
        let in_bricks = bricks.iter().flat_map(|&(first, words)| {
            (0..8u64).flat_map(move |w| {
                let mut bits = words[w as usize];
                std::iter::from_fn(move || {
                    (bits != 0).then(|| {
                        let bit = bits.trailing_zeros() as u64;
                        bits &= bits - 1;
                        first | w << 6 | bit
                    })
                })
            })
        });
        keys.iter().map(|k| k.morton()).chain(in_bricks)
    }

    /// The Morton code of the next brick's first cell (above every brick's at the end).
    fn next_brick(&self) -> u64 {
        match self {
            FreeCells::Bricks(b) => b.first().map_or(u64::MAX, |b| b.0),
            FreeCells::Keys(k) => morton_at(k, 0) & !511,
        }
    }

    /// Takes out the cells of the brick whose first cell has the Morton code `first` and whose
    /// coordinates are `brick` ([`brick_words`]), as [`BrickKeys`]' words: none where the next
    /// brick is another.
    fn take(&mut self, first: u64, brick: [u16; 3]) -> [u64; 8] {
        match self {
            FreeCells::Bricks(b) => match b.split_first() {
                Some((head, rest)) if head.0 == first => {
                    *b = rest;
                    head.1
                }
                _ => [0; 8],
            },
            FreeCells::Keys(k) => {
                let mut i = 0;
                let words = brick_words(k, &mut i, brick);
                *k = &k[i..];
                words
            }
        }
    }
}

/// Applies free keys (with `miss`) and occupied keys (with `hit`) below the walker's root: in
/// [`Mode::Eager`] all free keys, then all occupied keys, as OctoMap's `insertPointCloud`; in the
/// other modes both ascending Morton sequences merged into one, brick by brick
/// ([`Walker::update_brick`]) where the walker's root and node data allow, else key by key.
/// Finishes the walk.
pub(crate) fn apply_keys<S: Store>(
    w: &mut Walker<'_, S>,
    free: FreeCells<'_>,
    occupied: &[OcTreeKey],
    miss: f32,
    hit: f32,
) {
    if w.mode == Mode::Eager {
        for m in free.mortons() {
            w.update(m, miss);
        }
        for &k in occupied {
            w.update(k.morton(), hit);
        }
    } else if S::P::PRUNE_AT_ONCE || w.base > BRICK_DEPTH {
        let mut free = free.mortons().peekable();
        let mut j = 0;
        loop {
            let mf = free.peek().copied().unwrap_or(u64::MAX);
            let mo = morton_at(occupied, j);
            if mf == u64::MAX && j == occupied.len() {
                break;
            }
            if mf < mo {
                w.update(mf, miss);
                free.next();
            } else {
                w.update(mo, hit);
                j += 1;
            }
        }
    } else {
        let mut free = free;
        let mut j = 0;
        while !free.is_empty() || j < occupied.len() {
            let first = free.next_brick().min(morton_at(occupied, j) & !511);
            let brick = OcTreeKey::from_morton(first).k.map(|c| c >> 3);
            let keys = BrickKeys {
                free: free.take(first, brick),
                occupied: brick_words(occupied, &mut j, brick),
            };
            w.update_brick(first, &keys, miss, hit);
        }
    }
    w.finish();
}
