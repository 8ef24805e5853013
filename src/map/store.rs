//! The node store: an arena of 8-child blocks addressed by `u32` indices.
//!
//! A node is a slot of its parent's [`Block`]: its log-odds in `value[i]` and, in `child[i]`,
//! [`EMPTY`] (the child does not exist), [`LEAF`] (it exists and has no children) or the index of
//! the block that holds its own eight children. A block is one 64-byte cache line. Block 0 is the
//! root's container: slot 0 is the root, the other slots stay [`EMPTY`].
//!
//! Beside each block, a map of a kind with node data (a colour map, a stamped map) keeps the
//! [`Payload`] of its eight nodes, in a vector of its own indexed as the blocks.
//!
//! The walker that applies updates is generic over [`Store`], so that the same code runs on the
//! map's own nodes ([`Nodes`]: the arena and its data) and, during a parallel apply, on a
//! [`TaskStore`]: one subtree's view of the arena, where it also writes the blocks it creates.

use super::pages::{grow, Pages};

/// Marks a slot whose child does not exist.
pub(crate) const EMPTY: u32 = u32::MAX;
/// Marks a slot whose child exists and has no children of its own.
pub(crate) const LEAF: u32 = u32::MAX - 1;
/// The most blocks an arena holds (2^31, 128 GiB): indices are `u32`, and [`EMPTY`] and
/// [`LEAF`] lie beyond.
pub(crate) const MAX_BLOCKS: usize = 1 << 31;

/// The eight children of one node: their log-odds and their own children.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Block {
    /// Log-odds of each child (meaningless where `child` is [`EMPTY`]).
    pub value: [f32; 8],
    /// [`EMPTY`], [`LEAF`] or the index of the child's own block.
    pub child: [u32; 8],
}

impl Block {
    /// A block without children.
    pub const NONE: Block = Block {
        value: [0.0; 8],
        child: [EMPTY; 8],
    };

    /// A block with one child, a new leaf of log-odds 0 at `pos` (OctoMap's `createNodeChild`).
    #[inline]
    pub fn with_new_child(pos: usize) -> Block {
        let mut b = Block::NONE;
        b.child[pos] = LEAF;
        b
    }

    /// Eight leaves of log-odds `value` (OctoMap's `expandNode`).
    #[inline]
    pub fn filled(value: f32) -> Block {
        Block {
            value: [value; 8],
            child: [LEAF; 8],
        }
    }

    /// True when all eight children exist, have no children and equal log-odds, compared as
    /// floats (OctoMap's `isNodeCollapsible`).
    #[inline]
    pub fn collapsible(&self) -> bool {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: SSE2 is part of x86-64, and the loads read the block's own arrays.
        unsafe {
            use std::arch::x86_64::*;
            let (value, child) = (self.value.as_ptr(), self.child.as_ptr().cast::<__m128i>());
            let leaf = _mm_set1_epi32(LEAF as i32);
            let leaves = _mm_and_si128(
                _mm_cmpeq_epi32(_mm_loadu_si128(child), leaf),
                _mm_cmpeq_epi32(_mm_loadu_si128(child.add(1)), leaf),
            );
            let first = _mm_set1_ps(self.value[0]);
            let equal = _mm_and_ps(
                _mm_cmpeq_ps(_mm_loadu_ps(value), first),
                _mm_cmpeq_ps(_mm_loadu_ps(value.add(4)), first),
            );
            _mm_movemask_ps(_mm_and_ps(equal, _mm_castsi128_ps(leaves))) == 0xF
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.collapsible_scalar()
    }

    /// [`Block::collapsible`] one child at a time: the reference.
    #[cfg(any(test, not(target_arch = "x86_64")))]
    #[inline]
    fn collapsible_scalar(&self) -> bool {
        let v = self.value[0];
        (0..8).fold(true, |ok, i| {
            ok & (self.child[i] == LEAF) & (self.value[i] == v)
        })
    }

    /// The largest log-odds of the existing children, `-f32::MAX` for none, NaN never winning
    /// (OctoMap's `getMaxChildLogOdds`).
    ///
    /// Where the largest is not zero, the children that equal it hold the same bits, and the
    /// largest is all there is to know: four lanes find it. Where it is zero, which of `+0.0`
    /// and `-0.0` comes first decides, as in [`Block::max_child_scalar`].
    #[inline]
    pub fn max_child(&self) -> f32 {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: SSE2 is part of x86-64, and the loads read the block's own arrays.
            let max = unsafe {
                use std::arch::x86_64::*;
                let (value, child) = (self.value.as_ptr(), self.child.as_ptr().cast::<__m128i>());
                let (empty, low) = (_mm_set1_epi32(EMPTY as i32), _mm_set1_ps(-f32::MAX));
                // Children that do not exist, and NaN, never win: -f32::MAX in their place.
                let half = |h: usize| {
                    let v = _mm_loadu_ps(value.add(4 * h));
                    let missing = _mm_cmpeq_epi32(_mm_loadu_si128(child.add(h)), empty);
                    let keep = _mm_andnot_ps(_mm_castsi128_ps(missing), _mm_cmpord_ps(v, v));
                    _mm_or_ps(_mm_and_ps(keep, v), _mm_andnot_ps(keep, low))
                };
                let m = _mm_max_ps(half(0), half(1));
                let m = _mm_max_ps(m, _mm_movehl_ps(m, m));
                _mm_cvtss_f32(_mm_max_ss(m, _mm_shuffle_ps::<1>(m, m)))
            };
            if max != 0.0 {
                return max;
            }
        }
        self.max_child_scalar()
    }

    /// [`Block::max_child`] one child at a time: the reference.
    #[inline]
    fn max_child_scalar(&self) -> f32 {
        let mut max = -f32::MAX;
        for i in 0..8 {
            let v = if self.child[i] == EMPTY {
                -f32::MAX
            } else {
                self.value[i]
            };
            // (`maxss`: the first of equal values stays, NaN never wins.)
            max = if v > max { v } else { max };
        }
        max
    }

    /// The children that do not exist ([`EMPTY`]), bit `i` for child `i`.
    #[inline]
    pub fn missing(&self) -> u8 {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: SSE2 is part of x86-64, and the loads read the block's own array.
        unsafe {
            use std::arch::x86_64::*;
            let child = self.child.as_ptr().cast::<__m128i>();
            let empty = _mm_set1_epi32(EMPTY as i32);
            let half = |h: usize| {
                let missing = _mm_cmpeq_epi32(_mm_loadu_si128(child.add(h)), empty);
                _mm_movemask_ps(_mm_castsi128_ps(missing)) as u8
            };
            half(0) | half(1) << 4
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.missing_scalar()
    }

    /// [`Block::missing`] one child at a time: the reference.
    #[cfg(any(test, not(target_arch = "x86_64")))]
    #[inline]
    fn missing_scalar(&self) -> u8 {
        (0..8).fold(0, |m, i| m | ((self.child[i] == EMPTY) as u8) << i)
    }

    /// True when child `i` exists and has children.
    #[inline]
    pub fn has_children(&self, i: usize) -> bool {
        self.child[i] < LEAF
    }
}

/// What a node holds beside its log-odds, with the rules of OctoMap's node type for it: nothing
/// (`OcTreeNode`), a colour (`ColorOcTreeNode`) or a time stamp (`OcTreeNodeStamped`).
pub(crate) trait Payload:
    Copy + PartialEq + std::fmt::Debug + Send + Sync + 'static
{
    /// A new node's data (the node type's constructor).
    const NEW: Self;
    /// Whether updates change the data ([`Payload::updated`] and [`Payload::inner`] are not
    /// the identity): only then are they called.
    const TIMED: bool;
    /// Whether a node is pruned right after each update below it, as OctoMap's `updateNode`
    /// does, instead of once when a batch leaves it: where expanding a pruned node does not give
    /// back its children's own data (a colour map's averaged colours), the order shows.
    const PRUNE_AT_ONCE: bool;
    /// The data after `updateNodeLogOdds` changed the node, at time `now`.
    fn updated(self, now: u32) -> Self;
    /// The data of an inner node after `updateOccupancyChildren`, at time `now`.
    fn inner(self, now: u32) -> Self;
    /// Whether children of equal log-odds may be pruned (the node type's `isNodeCollapsible`
    /// beyond the log-odds).
    fn collapsible(kids: &[Self; 8]) -> bool;
    /// A pruned node's data, from its eight children (`pruneNode`).
    fn pruned(kids: &[Self; 8]) -> Self;
    /// An inner node's data in `updateInnerOccupancy`, from its children where `exists`.
    fn inner_update(self, kids: &[Self; 8], exists: [bool; 8], now: u32) -> Self;
}

/// `OcTreeNode`: no data.
impl Payload for () {
    const NEW: Self = ();
    const TIMED: bool = false;
    const PRUNE_AT_ONCE: bool = false;
    #[inline(always)]
    fn updated(self, _: u32) -> Self {}
    #[inline(always)]
    fn inner(self, _: u32) -> Self {}
    #[inline(always)]
    fn collapsible(_: &[Self; 8]) -> bool {
        true
    }
    #[inline(always)]
    fn pruned(_: &[Self; 8]) -> Self {}
    #[inline(always)]
    fn inner_update(self, _: &[Self; 8], _: [bool; 8], _: u32) -> Self {}
}

/// `ColorOcTreeNode::Color`: red, green, blue.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Rgb(pub [u8; 3]);

impl Rgb {
    /// White, a new node's colour, which OctoMap takes for "no colour set".
    pub const WHITE: Rgb = Rgb([255; 3]);

    /// OctoMap's `isColorSet`: not white.
    pub fn is_set(self) -> bool {
        self != Self::WHITE
    }

    /// OctoMap's `getAverageChildColor` over the colours that are set (white for none).
    fn average(kids: &[Rgb; 8], exists: [bool; 8]) -> Rgb {
        let (mut sum, mut n) = ([0u32; 3], 0u32);
        for (c, _) in kids.iter().zip(exists).filter(|&(c, e)| e && c.is_set()) {
            for (s, &v) in sum.iter_mut().zip(&c.0) {
                *s += u32::from(v);
            }
            n += 1;
        }
        if n == 0 {
            return Self::WHITE;
        }
        Rgb(sum.map(|s| (s / n) as u8))
    }
}

/// `ColorOcTreeNode`: updates leave the colour; pruning looks at log-odds only, and the pruned
/// node takes its first child's colour, then (where that is set) the average of the set ones.
impl Payload for Rgb {
    const NEW: Self = Rgb::WHITE;
    const TIMED: bool = false;
    const PRUNE_AT_ONCE: bool = true;
    #[inline]
    fn updated(self, _: u32) -> Self {
        self
    }
    #[inline]
    fn inner(self, _: u32) -> Self {
        self
    }
    #[inline]
    fn collapsible(_: &[Self; 8]) -> bool {
        true
    }
    #[inline]
    fn pruned(kids: &[Self; 8]) -> Self {
        if kids[0].is_set() {
            Rgb::average(kids, [true; 8])
        } else {
            kids[0]
        }
    }
    fn inner_update(self, kids: &[Self; 8], exists: [bool; 8], _: u32) -> Self {
        Rgb::average(kids, exists)
    }
}

/// `OcTreeNodeStamped`'s time stamp: an update and `updateOccupancyChildren` set it to the
/// time; only children of equal stamps are pruned (its `operator==`), and the pruned node takes
/// theirs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stamp(pub u32);

impl Payload for Stamp {
    const NEW: Self = Stamp(0);
    const TIMED: bool = true;
    const PRUNE_AT_ONCE: bool = false;
    #[inline]
    fn updated(self, now: u32) -> Self {
        Stamp(now)
    }
    #[inline]
    fn inner(self, now: u32) -> Self {
        Stamp(now)
    }
    #[inline]
    fn collapsible(kids: &[Self; 8]) -> bool {
        kids.iter().all(|&k| k == kids[0])
    }
    #[inline]
    fn pruned(kids: &[Self; 8]) -> Self {
        kids[0]
    }
    fn inner_update(self, _: &[Self; 8], _: [bool; 8], now: u32) -> Self {
        Stamp(now)
    }
}

/// Block access and allocation for the update walker: the blocks and, beside each, its eight
/// nodes' [`Payload`].
pub(crate) trait Store {
    /// The data of a node beside its log-odds.
    type P: Payload;
    /// Block `b`.
    fn block(&self, b: u32) -> &Block;
    /// Block `b`, mutably.
    fn block_mut(&mut self, b: u32) -> &mut Block;
    /// Asks the CPU to bring block `b` into its cache, for a walk that reads it soon.
    #[inline(always)]
    fn prefetch(&self, b: u32) {
        #[cfg(target_arch = "x86_64")]
        {
            let p: *const Block = self.block(b);
            // SAFETY: a prefetch reads nothing and never faults (`_mm_prefetch` is an unsafe
            // function on the older compilers this crate supports).
            #[allow(unused_unsafe)]
            unsafe {
                std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(p.cast());
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = b;
    }
    /// Stores `block` with `data` and returns its index.
    fn alloc(&mut self, block: Block, data: [Self::P; 8]) -> u32;
    /// Gives block `b` back for reuse.
    fn release(&mut self, b: u32);
    /// Sets `child[slot]` of block `b` (every child index is written through here).
    #[inline]
    fn link(&mut self, b: u32, slot: usize, child: u32) {
        self.block_mut(b).child[slot] = child;
    }
    /// The data of block `b`'s nodes.
    fn data(&self, b: u32) -> [Self::P; 8];
    /// Sets the data of the node in `slot` of block `b`.
    fn set_data(&mut self, b: u32, slot: usize, p: Self::P);
    /// Changes the data of the node in `slot` of block `b` by `f`.
    #[inline(always)]
    fn map_data(&mut self, b: u32, slot: usize, f: impl FnOnce(Self::P) -> Self::P) {
        let d = f(self.data(b)[slot]);
        self.set_data(b, slot, d);
    }
}

/// A store borrowed: the walker takes its store by value, so that the map's own [`Nodes`] (a
/// pair of references) are reached without one more pointer, and a [`TaskStore`] by reference.
impl<S: Store + ?Sized> Store for &mut S {
    type P = S::P;
    #[inline(always)]
    fn block(&self, b: u32) -> &Block {
        (**self).block(b)
    }
    #[inline(always)]
    fn block_mut(&mut self, b: u32) -> &mut Block {
        (**self).block_mut(b)
    }
    #[inline(always)]
    fn alloc(&mut self, block: Block, data: [Self::P; 8]) -> u32 {
        (**self).alloc(block, data)
    }
    #[inline(always)]
    fn release(&mut self, b: u32) {
        (**self).release(b)
    }
    #[inline(always)]
    fn link(&mut self, b: u32, slot: usize, child: u32) {
        (**self).link(b, slot, child)
    }
    #[inline(always)]
    fn data(&self, b: u32) -> [Self::P; 8] {
        (**self).data(b)
    }
    #[inline(always)]
    fn set_data(&mut self, b: u32, slot: usize, p: Self::P) {
        (**self).set_data(b, slot, p)
    }
}

/// Whether a payload takes no room (`()`): then no data are stored or copied.
#[inline(always)]
pub(crate) const fn no_data<P>() -> bool {
    std::mem::size_of::<P>() == 0
}

/// The map's node store: blocks, with block 0 the root's container, and a free list.
#[derive(Clone, Debug)]
pub(crate) struct Arena {
    pub blocks: Pages<Block>,
    pub free: Vec<u32>,
}

impl Default for Arena {
    fn default() -> Self {
        let mut blocks = Pages::default();
        blocks.resize(1, Block::NONE);
        Self {
            blocks,
            free: Vec::new(),
        }
    }
}

/// Fails loudly when the `u32` block indices run out (2^31 blocks, 128 GiB).
#[inline]
fn check_index(n: usize) -> u32 {
    assert!(n < MAX_BLOCKS, "octobatch map: more than 2^31 node blocks");
    n as u32
}

impl Arena {
    /// The root's log-odds and child entry ([`EMPTY`] when the tree is empty).
    #[inline]
    pub fn root(&self) -> (f32, u32) {
        (self.blocks[0].value[0], self.blocks[0].child[0])
    }

    /// Bytes held by the blocks and the free list.
    pub fn bytes(&self) -> usize {
        self.blocks.capacity() * std::mem::size_of::<Block>()
            + self.free.capacity() * std::mem::size_of::<u32>()
    }
}

impl Arena {
    /// Stores `block` and returns its index.
    #[inline]
    pub fn alloc(&mut self, block: Block) -> u32 {
        match self.free.pop() {
            Some(b) => {
                self.blocks[b as usize] = block;
                b
            }
            None => {
                let b = check_index(self.blocks.len());
                grow(&mut self.blocks, 1, "the map's nodes");
                self.blocks.push(block);
                b
            }
        }
    }

    /// Gives block `b` back for reuse.
    #[inline]
    pub fn release(&mut self, b: u32) {
        self.free.push(b);
    }
}

/// The map's nodes as a [`Store`]: its arena and the data beside each block (`data[b]` for
/// block `b`; none for `()`).
pub(crate) struct Nodes<'a, P> {
    pub arena: &'a mut Arena,
    pub data: &'a mut Vec<[P; 8]>,
}

impl<'a, P: Payload> Nodes<'a, P> {
    /// The store of `arena` and its `data`.
    pub fn new(arena: &'a mut Arena, data: &'a mut Vec<[P; 8]>) -> Self {
        Self { arena, data }
    }
}

/// Stores `d` as the data of block `b` in `data`, which holds one entry per block below `b`.
#[inline]
pub(crate) fn put_data<P: Payload>(data: &mut Vec<[P; 8]>, b: u32, d: [P; 8]) {
    if no_data::<P>() {
        return;
    }
    let i = b as usize;
    if i < data.len() {
        data[i] = d;
    } else {
        if data.len() == data.capacity() {
            let more = (data.len() / 8).max(64);
            crate::memory::reserve_or_unwind(data, more, "the map's node data");
        }
        data.push(d);
    }
}

impl<P: Payload> Store for Nodes<'_, P> {
    type P = P;
    #[inline(always)]
    fn block(&self, b: u32) -> &Block {
        &self.arena.blocks[b as usize]
    }
    #[inline(always)]
    fn block_mut(&mut self, b: u32) -> &mut Block {
        &mut self.arena.blocks[b as usize]
    }
    #[inline]
    fn alloc(&mut self, block: Block, data: [P; 8]) -> u32 {
        let b = self.arena.alloc(block);
        put_data(self.data, b, data);
        b
    }
    #[inline]
    fn release(&mut self, b: u32) {
        self.arena.release(b);
    }
    #[inline(always)]
    fn data(&self, b: u32) -> [P; 8] {
        if no_data::<P>() {
            return [P::NEW; 8];
        }
        self.data[b as usize]
    }
    #[inline(always)]
    fn set_data(&mut self, b: u32, slot: usize, p: P) {
        if !no_data::<P>() {
            self.data[b as usize][slot] = p;
        }
    }
}

/// The arena's blocks and their data as raw pointers, shared by the tasks of a parallel apply,
/// each of which touches only the blocks of its own subtree.
pub(crate) struct SharedBlocks<P> {
    ptr: *mut Block,
    data: *mut [P; 8],
    /// The arena's blocks and its room: the bound of the indices.
    len: usize,
    pool: *const FreePool,
    room: *const Room,
}

/// Free blocks a task takes from the [`FreePool`] at a time: a shared counter taken once a
/// block would hold up the threads.
const POOL_RUN: usize = 32;

/// Blocks of the [`Room`] a task claims at a time: a shared counter taken once per 16 new
/// blocks, and at most 15 blocks per task left over (given back to the arena's free list).
pub(crate) const ROOM_RUN: usize = 16;

/// The arena's free blocks during a parallel apply, which its tasks take as they need them (a
/// share fixed up front would leave blocks with tasks that never allocate, and others to append
/// new ones).
#[derive(Debug, Default)]
pub(crate) struct FreePool {
    blocks: Vec<u32>,
    next: std::sync::atomic::AtomicUsize,
}

impl FreePool {
    /// A pool of the free `blocks`.
    pub fn new(blocks: Vec<u32>) -> Self {
        Self {
            blocks,
            next: Default::default(),
        }
    }

    /// Free blocks not yet taken, up to [`POOL_RUN`] of them (none where none is left).
    #[inline]
    fn take(&self) -> &[u32] {
        let i = self
            .next
            .fetch_add(POOL_RUN, std::sync::atomic::Ordering::Relaxed);
        let n = self.blocks.len();
        &self.blocks[i.min(n)..(i + POOL_RUN).min(n)]
    }

    /// The blocks that nobody took.
    pub fn into_rest(self) -> Vec<u32> {
        let mut blocks = self.blocks;
        let taken = self.next.into_inner().min(blocks.len());
        blocks.drain(..taken);
        blocks
    }
}

/// The blocks beyond the arena's, in its reserved capacity, where the tasks of a parallel apply
/// write the blocks they create, [`ROOM_RUN`] claimed at a time: so that a new block gets its
/// place in the arena at once, and no merge copies it there and rewrites the indices that point
/// to it (see `parallel.rs`).
#[derive(Debug)]
pub(crate) struct Room {
    next: std::sync::atomic::AtomicUsize,
    end: usize,
}

impl Room {
    /// The room of the indices `start..end`; it must hold every claim of the apply's tasks
    /// (for each task, the blocks it can create plus [`ROOM_RUN`]).
    pub fn new(start: usize, end: usize) -> Self {
        Self {
            next: start.into(),
            end,
        }
    }

    /// The next [`ROOM_RUN`] indices, for one task alone.
    #[inline]
    fn claim(&self) -> std::ops::Range<u32> {
        let i = self
            .next
            .fetch_add(ROOM_RUN, std::sync::atomic::Ordering::Relaxed);
        assert!(
            i + ROOM_RUN <= self.end,
            "octobatch map: a parallel apply outgrew its room"
        );
        i as u32..(i + ROOM_RUN) as u32
    }

    /// The end of the indices claimed.
    pub fn into_end(self) -> usize {
        self.next.into_inner()
    }
}

impl<P> Clone for SharedBlocks<P> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<P> Copy for SharedBlocks<P> {}

// SAFETY: tasks access disjoint blocks only (see `TaskStore`).
unsafe impl<P: Send> Send for SharedBlocks<P> {}
// SAFETY: as above.
unsafe impl<P: Send> Sync for SharedBlocks<P> {}

impl<P: Payload> SharedBlocks<P> {
    /// Shares the arena's `blocks`, their `data` (one entry per block, or none for `()`), the
    /// `pool` of the free ones and the `room` beyond them (which both must have the capacity
    /// for) for the duration of a parallel apply.
    pub fn new(
        blocks: &mut Pages<Block>,
        data: &mut Vec<[P; 8]>,
        pool: &FreePool,
        room: &Room,
    ) -> Self {
        assert!(no_data::<P>() || data.len() == blocks.len());
        assert!(room.next.load(std::sync::atomic::Ordering::Relaxed) == blocks.len());
        assert!(blocks.capacity() >= room.end);
        assert!(no_data::<P>() || data.capacity() >= room.end);
        Self {
            ptr: blocks.as_mut_ptr(),
            data: data.as_mut_ptr(),
            len: room.end,
            pool,
            room,
        }
    }

    /// Free arena blocks of the pool, for one task alone.
    #[inline]
    fn take_free(&self) -> &[u32] {
        // SAFETY: the pool outlives the parallel apply that shares it, and hands out its
        // blocks atomically.
        unsafe { &*self.pool }.take()
    }

    /// Indices of the room, for one task alone.
    #[inline]
    fn claim(&self) -> std::ops::Range<u32> {
        // SAFETY: as in `take_free`, for the room.
        unsafe { &*self.room }.claim()
    }

    /// Block `b`'s address, checked to lie in the arena or its room.
    #[inline(always)]
    fn at(&self, b: u32) -> *mut Block {
        assert!((b as usize) < self.len);
        // SAFETY: in bounds of the arena's capacity (`new`).
        unsafe { self.ptr.add(b as usize) }
    }

    /// The address of block `b`'s data, checked as [`SharedBlocks::at`].
    #[inline(always)]
    fn data_at(&self, b: u32) -> *mut [P; 8] {
        assert!((b as usize) < self.len);
        // SAFETY: in bounds of the data's capacity (`new`).
        unsafe { self.data.add(b as usize) }
    }
}

/// One subtree's store during a parallel apply: the arena's blocks (shared, of which it touches
/// only those of its subtree and those it takes), in place. New blocks come from the blocks it
/// released, then from the arena's free ones ([`FreePool`]), then from its claims of the
/// [`Room`]. Its container block holds the subtree's root in slot 0.
pub(crate) struct TaskStore<P> {
    shared: SharedBlocks<P>,
    /// The block whose slot 0 is the subtree's root during the task (the merge writes it back
    /// into the root's own slot, which shares its block with other tasks' roots).
    pub container: u32,
    /// Free blocks this task owns: taken from the pool or released by it (reused first, then
    /// given back to the arena).
    pub freed: Vec<u32>,
    /// The indices of its last claim of the room not used yet.
    pub unused: std::ops::Range<u32>,
    /// Whether the pool had no block left for it.
    pool_empty: bool,
}

impl<P: Payload> TaskStore<P> {
    /// A store over `shared` whose subtree root is `(value, child)` with data `data`.
    pub fn new(shared: SharedBlocks<P>, (value, child, data): (f32, u32, P)) -> Self {
        let mut store = Self {
            shared,
            container: 0,
            freed: Vec::new(),
            unused: 0..0,
            pool_empty: false,
        };
        let mut root = Block::NONE;
        root.value[0] = value;
        root.child[0] = child;
        store.container = store.alloc(root, [data; 8]);
        store
    }
}

impl<P: Payload> Store for TaskStore<P> {
    type P = P;
    #[inline(always)]
    fn block(&self, b: u32) -> &Block {
        // SAFETY: in bounds (`at`) and written (an arena block, or one this task wrote when it
        // took it); only this task accesses the blocks of its subtree and those it took, and the
        // arena is not resized while tasks run.
        unsafe { &*self.shared.at(b) }
    }
    #[inline(always)]
    fn block_mut(&mut self, b: u32) -> &mut Block {
        // SAFETY: as in `block`; `&mut self` keeps this the only reference of this task.
        unsafe { &mut *self.shared.at(b) }
    }
    #[inline]
    fn alloc(&mut self, block: Block, data: [P; 8]) -> u32 {
        if self.freed.is_empty() && !self.pool_empty {
            let free = self.shared.take_free();
            self.pool_empty = free.is_empty();
            self.freed.extend_from_slice(free);
        }
        let b = match self.freed.pop() {
            Some(b) => b,
            None => {
                if self.unused.is_empty() {
                    self.unused = self.shared.claim();
                }
                let b = self.unused.start;
                self.unused.start += 1;
                b
            }
        };
        // SAFETY: in bounds (`at`); the block is this task's alone (released by it, taken from
        // the pool, or claimed), and may not have been written yet (the room).
        unsafe { self.shared.at(b).write(block) };
        if !no_data::<P>() {
            // SAFETY: as above, for its data.
            unsafe { self.shared.data_at(b).write(data) };
        }
        b
    }
    #[inline]
    fn release(&mut self, b: u32) {
        self.freed.push(b);
    }
    #[inline(always)]
    fn data(&self, b: u32) -> [P; 8] {
        if no_data::<P>() {
            return [P::NEW; 8];
        }
        // SAFETY: as in `block`, for the data.
        unsafe { *self.shared.data_at(b) }
    }
    #[inline(always)]
    fn set_data(&mut self, b: u32, slot: usize, p: P) {
        if !no_data::<P>() {
            // SAFETY: as in `block_mut`, for the data.
            unsafe { (*self.shared.data_at(b))[slot] = p };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_are_one_cache_line() {
        assert_eq!(std::mem::size_of::<Block>(), 64);
        assert_eq!(std::mem::align_of::<Block>(), 64);
    }

    #[test]
    fn collapsible_and_max_follow_octomap() {
        let mut b = Block::filled(1.0);
        assert!(b.collapsible());
        b.value[3] = -0.0;
        b.value[0] = 0.0;
        for v in &mut b.value {
            *v = if *v == 1.0 { 0.0 } else { *v };
        }
        assert!(b.collapsible(), "+0 == -0 as floats");
        b.value[5] = f32::NAN;
        assert!(!b.collapsible());
        assert_eq!(b.max_child(), 0.0);
        let mut one = Block::with_new_child(2);
        assert_eq!(one.max_child(), 0.0);
        one.child[2] = EMPTY;
        assert_eq!(one.max_child(), -f32::MAX);
        assert!(!Block::with_new_child(0).collapsible());
    }

    #[test]
    fn collapsible_max_and_missing_equal_their_references() {
        let mut rng = crate::testing::Rng(0x9E37_79B9_7F4A_7C15);
        let values = [
            0.0,
            -0.0,
            1.5,
            -1.5,
            3.25,
            f32::NAN,
            -f32::MAX,
            f32::MAX,
            0.4,
        ];
        let children = [EMPTY, LEAF, 7];
        for _ in 0..if cfg!(miri) { 2_000 } else { 200_000 } {
            // Few distinct values, so that ties (of +0 and -0 too) are common, and often only
            // leaves, or one value, so that blocks are often collapsible.
            let (base, spread) = (rng.below(9) as usize, 1 + rng.below(3) * rng.below(3));
            let block = Block {
                value: [0; 8].map(|_| values[(base + rng.below(spread) as usize) % 9]),
                child: match rng.below(2) {
                    0 => [LEAF; 8],
                    _ => [0; 8].map(|_| children[rng.below(3) as usize]),
                },
            };
            assert_eq!(block.collapsible(), block.collapsible_scalar(), "{block:?}");
            assert_eq!(block.missing(), block.missing_scalar(), "{block:?}");
            let (max, reference) = (block.max_child(), block.max_child_scalar());
            assert_eq!(max.to_bits(), reference.to_bits(), "{block:?}");
        }
    }
}
