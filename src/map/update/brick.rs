//! Applying a batch brick by brick: all keys below one node at depth 13 (a brick of 8 x 8 x 8
//! cells) in one walk.
//!
//! [`Walker::update_brick`] leaves the tree that [`Walker::update`] leaves for the brick's keys
//! one by one in Morton order, in [`Mode::Deferred`] and [`Mode::Lazy`]. It walks once from the
//! path's shared part to the brick's node, where the per-key walk goes down once per key, and
//! below that node it visits each node of the three last levels once, for all the keys below it:
//! - OctoMap's early return at a leaf whose log-odds sit at the bound is settled per node. All
//!   keys below a leaf see that leaf, before it is expanded or after (an expansion copies it), so
//!   those whose update pushes towards the bound it sits at return early there, the others expand
//!   it.
//! - A missing node is created with the children that keys fall into, as the first of those keys
//!   creates it and the others add their children.
//! - A node is finalized once, after all its children, as the deferred walk finalizes a node when
//!   it leaves its subtree.

use super::{bits, finalize, Bounds, Mode, Stop, Walker, LEAF};
use crate::key::{OcTreeKey, TREE_DEPTH};
use crate::map::store::{Payload, Store};

/// The depth of a brick's node: its subtree holds 8 x 8 x 8 cells.
pub(crate) const BRICK_DEPTH: u32 = TREE_DEPTH - 3;

/// The low nine bits of the Morton code of each cell of a brick, at `x + 8 y + 64 z` (the low
/// three bits of each key).
const CELL_MORTON: [u16; 512] = {
    let mut table = [0u16; 512];
    let mut cell = 0;
    while cell < 512 {
        table[cell] = spread(cell & 7) | spread(cell >> 3 & 7) << 1 | spread(cell >> 6) << 2;
        cell += 1;
    }
    table
};

/// The three bits of `v` at bits 0, 3 and 6.
const fn spread(v: usize) -> u16 {
    ((v & 1) | (v & 2) << 2 | (v & 4) << 4) as u16
}

/// The low nine bits of `key`'s Morton code: its cell's bit in [`BrickKeys`].
#[inline(always)]
pub(crate) fn brick_cell(key: OcTreeKey) -> usize {
    let [x, y, z] = key.k.map(|c| (c & 7) as usize);
    CELL_MORTON[x | y << 3 | z << 6] as usize
}

/// The free and occupied keys of one brick, as bit `morton & 511` of each key: word `w` holds
/// the cells below the brick node's child `w`, byte `q` of that word those below that child's
/// child `q`, and bit `i` of the byte its leaf `i`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct BrickKeys {
    /// The free keys (each a miss).
    pub free: [u64; 8],
    /// The occupied keys (each a hit).
    pub occupied: [u64; 8],
}

/// One of a brick's two updates (a miss or a hit) and where OctoMap returns early for it.
#[derive(Clone, Copy)]
struct Update {
    add: f32,
    stop: Stop,
}

impl Update {
    /// The update that adds `add`, for the clamping `bounds`.
    fn new(bounds: &Bounds, add: f32) -> Self {
        Self {
            add,
            stop: bounds.stop(add),
        }
    }
}

/// The keys below one node of a brick: its free and its occupied cells, each child's in an
/// eighth of the masks.
trait Cells: Copy {
    /// The keys below one child.
    type Child: Cells;
    /// Where a child's index goes in the Morton code (3 bits a level below the child).
    const SHIFT: u32;
    /// Whether there is no key.
    fn is_empty(&self) -> bool;
    /// The free keys where `free`, the occupied ones where `occupied`, none of the others.
    fn keep(self, free: bool, occupied: bool) -> Self;
    /// The children that keys fall into.
    fn present(&self) -> u8;
    /// The keys below child `p`.
    fn child(&self, p: usize) -> Self::Child;
    /// Applies these keys below the node in `(b, s)` with `w` ([`Walker::below`]).
    #[inline(always)]
    fn walk<S: Store>(
        self,
        w: &mut Walker<'_, S>,
        b: u32,
        s: usize,
        created: bool,
        morton: u64,
        ups: &[Update; 2],
    ) -> bool {
        w.below(b, s, created, self, morton, ups)
    }
}

/// [`Cells::is_empty`] and [`Cells::keep`] of a pair of masks, free and occupied.
macro_rules! pair_masks {
    () => {
        #[inline(always)]
        fn is_empty(&self) -> bool {
            self.0 | self.1 == 0
        }
        #[inline(always)]
        fn keep(self, free: bool, occupied: bool) -> Self {
            (
                if free { self.0 } else { 0 },
                if occupied { self.1 } else { 0 },
            )
        }
    };
}

impl Cells for BrickKeys {
    type Child = (u64, u64);
    const SHIFT: u32 = 6;
    #[inline(always)]
    fn is_empty(&self) -> bool {
        self.free.iter().chain(&self.occupied).all(|&w| w == 0)
    }
    #[inline(always)]
    fn keep(self, free: bool, occupied: bool) -> Self {
        Self {
            free: if free { self.free } else { [0; 8] },
            occupied: if occupied { self.occupied } else { [0; 8] },
        }
    }
    #[inline(always)]
    fn present(&self) -> u8 {
        (0..8).fold(0, |m, w| {
            m | (((self.free[w] | self.occupied[w]) != 0) as u8) << w
        })
    }
    #[inline(always)]
    fn child(&self, p: usize) -> (u64, u64) {
        (self.free[p], self.occupied[p])
    }
}

impl Cells for (u64, u64) {
    type Child = (u8, u8);
    const SHIFT: u32 = 3;
    pair_masks!();
    #[inline(always)]
    fn present(&self) -> u8 {
        let m = self.0 | self.1;
        (0..8).fold(0, |p, q| p | (((m >> (8 * q)) & 0xFF != 0) as u8) << q)
    }
    #[inline(always)]
    fn child(&self, p: usize) -> (u8, u8) {
        ((self.0 >> (8 * p)) as u8, (self.1 >> (8 * p)) as u8)
    }
}

impl Cells for (u8, u8) {
    type Child = (u8, u8);
    const SHIFT: u32 = 0;
    pair_masks!();
    #[inline(always)]
    fn present(&self) -> u8 {
        self.0 | self.1
    }
    fn child(&self, _: usize) -> (u8, u8) {
        unreachable!("a node above leaves has no keys below its children")
    }
    #[inline(always)]
    fn walk<S: Store>(
        self,
        w: &mut Walker<'_, S>,
        b: u32,
        s: usize,
        created: bool,
        morton: u64,
        ups: &[Update; 2],
    ) -> bool {
        w.leaves(b, s, created, self, morton, ups)
    }
}

impl<S: Store> Walker<'_, S> {
    /// [`Walker::update`] with `miss` for each free key of `keys` and with `hit` for each
    /// occupied one, in Morton order, for the brick whose first key has the Morton code `first`.
    /// The path ends at the brick's node. The walker's root must lie at [`BRICK_DEPTH`] or above,
    /// its mode must not be [`Mode::Eager`], and its node data must not prune at once.
    pub fn update_brick(&mut self, first: u64, keys: &BrickKeys, miss: f32, hit: f32) {
        debug_assert!(self.base <= BRICK_DEPTH && self.mode != Mode::Eager);
        debug_assert!(!S::P::PRUNE_AT_ONCE);
        let ups = [
            Update::new(&self.bounds, miss),
            Update::new(&self.bounds, hit),
        ];
        let top = (BRICK_DEPTH - self.base) as usize;
        self.start(first);
        self.prev = first;
        let (lvl, mut node, _) = self.search(first, top);
        let mut created = self.fresh && lvl == 0;
        let mut keys = *keys;
        if lvl < top {
            // A leaf or a missing node above the brick's node: the keys go through it.
            let (b, s) = (node.block, node.slot as usize);
            match self.past(b, s, created, keys, &ups) {
                Some(k) => keys = k,
                None => return,
            }
            self.mark_dirty(lvl);
            (node, created) = self.descend(lvl, node, created, first, top);
        }
        let (b, s) = (node.block, node.slot as usize);
        if self.below(b, s, created, keys, first, &ups) {
            self.walked = true;
            self.fresh = false;
            self.mark_dirty(top);
        }
    }

    /// The keys that go on below the node in `(b, s)` (`created`: just created), or `None`.
    /// At a leaf, OctoMap returns early for those whose update pushes towards the bound its
    /// log-odds sit at.
    #[inline(always)]
    fn past<C: Cells>(
        &self,
        b: u32,
        s: usize,
        created: bool,
        keys: C,
        ups: &[Update; 2],
    ) -> Option<C> {
        let blk = self.store.block(b);
        let keys = match created || blk.child[s] != LEAF {
            true => keys,
            false => {
                let v = blk.value[s];
                keys.keep(!ups[0].stop.at(v), !ups[1].stop.at(v))
            }
        };
        (!keys.is_empty()).then_some(keys)
    }

    /// Applies `keys` below the node in `(b, s)` (`created`: just created), whose own key has
    /// the Morton code `morton` (the lower bits zero), finalizing every node below it but not
    /// the node itself. Returns whether a leaf changed.
    #[inline]
    fn below<C: Cells>(
        &mut self,
        b: u32,
        s: usize,
        created: bool,
        keys: C,
        morton: u64,
        ups: &[Update; 2],
    ) -> bool {
        let Some(keys) = self.past(b, s, created, keys, ups) else {
            return false;
        };
        let present = keys.present();
        let (kids, new) = self.kids(b, s, created, present);
        // The children's own blocks, read next: fetch them all at once.
        for p in bits(present & !new) {
            let c = self.store.block(kids).child[p];
            if c < LEAF {
                self.store.prefetch(c);
            }
        }
        let mut walked = false;
        for p in bits(present) {
            let m = morton | (p as u64) << C::SHIFT;
            if keys.child(p).walk(self, kids, p, new >> p & 1 != 0, m, ups) {
                walked = true;
                if self.mode != Mode::Lazy {
                    self.size_delta += finalize(&mut self.store, kids, p, self.now);
                }
            }
        }
        walked
    }

    /// [`Walker::below`] for a node at depth 15, whose children are the leaves: free `keys.0`
    /// and occupied `keys.1`, bit `i` for leaf `i`.
    #[inline(always)]
    fn leaves(
        &mut self,
        b: u32,
        s: usize,
        created: bool,
        keys: (u8, u8),
        morton: u64,
        ups: &[Update; 2],
    ) -> bool {
        let Some((free, hits)) = self.past(b, s, created, keys, ups) else {
            return false;
        };
        let present = free | hits;
        let (kids, new) = self.kids(b, s, created, present);
        let blk = self.store.block_mut(kids);
        let before = blk.value;
        let mut changed = 0u8;
        for p in bits(present) {
            let up = &ups[(hits >> p & 1) as usize];
            let v = before[p];
            if new >> p & 1 == 0 && up.stop.at(v) {
                continue;
            }
            blk.value[p] = self.bounds.add(v, up.add);
            changed |= 1 << p;
        }
        if changed != 0 && (S::P::TIMED || self.detect.is_some()) {
            self.leaves_changed(kids, changed, new, &before, morton);
        }
        changed != 0
    }

    /// [`Walker::leaf_changed`] for the leaves in `changed` of block `kids` (`new`: just
    /// created), whose log-odds were `before`, below the node of Morton code `morton`.
    #[cold]
    fn leaves_changed(&mut self, kids: u32, changed: u8, new: u8, before: &[f32; 8], morton: u64) {
        for p in bits(changed) {
            let created = new >> p & 1 != 0;
            self.leaf_changed(kids, p, created, morton | p as u64, before[p], true);
        }
    }
}
