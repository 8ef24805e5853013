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

/// The leaves of one block that a brick's keys update: those with keys (`present`), those of
/// them with a hit (`hits`) and those just created (`new`), bit `i` for leaf `i`.
#[derive(Clone, Copy, Debug)]
struct Leaves {
    present: u8,
    hits: u8,
    new: u8,
}

impl Leaves {
    /// The block's log-odds after the updates of `ups` (a miss, a hit) of the leaves, from
    /// `value`, and the leaves that changed: OctoMap's `updateNode` of each leaf with a key,
    /// which returns early where an existing leaf sits at the bound its update pushes towards,
    /// and else adds the update and clamps it to `bounds`.
    ///
    /// On x86-64, four leaves at a time in SSE2 lanes, with the very comparisons and `f32`
    /// additions of `Leaves::update_scalar`, blended where that one branches (and mispredicts,
    /// at leaves near a bound): a fifth less time for the apply on the corridor scans at 0.05
    /// and 0.1 m.
    #[inline(always)]
    fn update(self, value: &[f32; 8], ups: &[Update; 2], bounds: &Bounds) -> ([f32; 8], u8) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: SSE2 is part of x86-64; the loads and stores are of the arrays here.
        unsafe {
            use std::arch::x86_64::*;
            let lane_bits = _mm_set_epi32(8, 4, 2, 1);
            // The lanes of the bits of `mask` from leaf `4 h` on, all ones where set.
            let lanes = |mask: u8, h: usize| {
                let m = _mm_set1_epi32((mask >> (4 * h)) as i32);
                _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_and_si128(m, lane_bits), lane_bits))
            };
            // `hit` where the mask is set, `miss` elsewhere.
            let pick = |mask: __m128, miss: f32, hit: f32| {
                _mm_or_ps(
                    _mm_and_ps(mask, _mm_set1_ps(hit)),
                    _mm_andnot_ps(mask, _mm_set1_ps(miss)),
                )
            };
            let blend = |mask: __m128, no: __m128, yes: __m128| {
                _mm_or_ps(_mm_and_ps(mask, yes), _mm_andnot_ps(mask, no))
            };
            let (min, max) = (_mm_set1_ps(bounds.min), _mm_set1_ps(bounds.max));
            let [miss, hit] = ups;
            let mut out = [0.0f32; 8];
            let mut changed = 0;
            for h in 0..2 {
                let v = _mm_loadu_ps(value.as_ptr().add(4 * h));
                let is_hit = lanes(self.hits, h);
                let low = pick(is_hit, miss.stop.low, hit.stop.low);
                let high = pick(is_hit, miss.stop.high, hit.stop.high);
                // `Stop::at`: NaN bounds compare false.
                let at = _mm_or_ps(_mm_cmple_ps(v, low), _mm_cmpge_ps(v, high));
                let stays = _mm_andnot_ps(lanes(self.new, h), at);
                let writes = _mm_andnot_ps(stays, lanes(self.present, h));
                // `Bounds::add`: the sum, or a bound where it lies beyond (NaN passes).
                let sum = _mm_add_ps(v, pick(is_hit, miss.add, hit.add));
                let above = blend(_mm_cmpgt_ps(sum, max), sum, max);
                let clamped = blend(_mm_cmplt_ps(sum, min), above, min);
                _mm_storeu_ps(out.as_mut_ptr().add(4 * h), blend(writes, v, clamped));
                changed |= (_mm_movemask_ps(writes) as u8) << (4 * h);
            }
            (out, changed)
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.update_scalar(value, ups, bounds)
    }

    /// [`Leaves::update`] one leaf at a time: the reference.
    #[cfg(any(test, not(target_arch = "x86_64")))]
    fn update_scalar(self, value: &[f32; 8], ups: &[Update; 2], bounds: &Bounds) -> ([f32; 8], u8) {
        let mut out = *value;
        let mut changed = 0u8;
        for p in bits(self.present) {
            let up = &ups[(self.hits >> p & 1) as usize];
            let v = value[p];
            if self.new >> p & 1 == 0 && up.stop.at(v) {
                continue;
            }
            out[p] = bounds.add(v, up.add);
            changed |= 1 << p;
        }
        (out, changed)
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
        let leaves = Leaves { present, hits, new };
        let changed;
        (blk.value, changed) = leaves.update(&before, ups, &self.bounds);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The lanes' leaf update equals the scalar one, bit for bit (on the CPU, both add in its
    /// SSE unit with the same operand order), on random blocks with values
    /// at, near and beyond the bounds, zeros of both signs, NaN and infinities, for every kind
    /// of update (a miss and a hit of either sign, zero and NaN) and random masks.
    #[test]
    fn leaves_update_as_the_scalar_reference() {
        let mut rng = crate::testing::Rng(0x9E37_79B9_7F4A_7C15);
        let bounds = Bounds {
            min: -2.0,
            max: 3.5,
            occupied: 0.0,
        };
        let specials = [
            -2.0,
            3.5,
            -2.0 - f32::EPSILON * 2.0,
            3.5 + f32::EPSILON * 4.0,
            0.0,
            -0.0,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -0.4,
            0.85,
        ];
        let updates = [-0.4, 0.85, 0.0, -0.0, f32::NAN, 6.0, -6.0];
        let rounds = if cfg!(miri) { 500 } else { 100_000 };
        for _ in 0..rounds {
            let mut draw = || rng.next();
            let value: [f32; 8] = std::array::from_fn(|_| {
                let r = draw();
                match r % 3 {
                    0 => specials[(r >> 8) as usize % specials.len()],
                    _ => ((r >> 16) as u32 as f32 / u32::MAX as f32) * 8.0 - 4.0,
                }
            });
            let ups = [0, 1].map(|_| {
                let add = updates[draw() as usize % updates.len()];
                Update::new(&bounds, add)
            });
            let leaves = Leaves {
                present: draw() as u8,
                hits: draw() as u8,
                new: draw() as u8 & draw() as u8,
            };
            let (lanes, changed) = leaves.update(&value, &ups, &bounds);
            let (scalar, expected) = leaves.update_scalar(&value, &ups, &bounds);
            assert_eq!(changed, expected, "{value:?} {leaves:?}");
            // Bit for bit; under Miri, whose NaN results have any sign and payload, NaN for NaN.
            let bits = |v: [f32; 8]| {
                v.map(|x| {
                    if cfg!(miri) && x.is_nan() {
                        1
                    } else {
                        x.to_bits()
                    }
                })
            };
            assert_eq!(bits(lanes), bits(scalar), "{value:?} {leaves:?}");
        }
    }
}
