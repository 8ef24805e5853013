//! The node store: an arena of 8-child blocks addressed by `u32` indices.
//!
//! A node is a slot of its parent's [`Block`]: its log-odds in `value[i]` and, in `child[i]`,
//! [`EMPTY`] (the child does not exist), [`LEAF`] (it exists and has no children) or the index of
//! the block that holds its own eight children. A block is one 64-byte cache line. Block 0 is the
//! root's container: slot 0 is the root, the other slots stay [`EMPTY`].
//!
//! The walker that applies updates is generic over [`Store`], so that the same code runs on the
//! map's own [`Arena`] and, during a parallel apply, on a [`TaskStore`]: one subtree's view of the
//! arena plus blocks of its own, merged back afterwards.

/// Marks a slot whose child does not exist.
pub(crate) const EMPTY: u32 = u32::MAX;
/// Marks a slot whose child exists and has no children of its own.
pub(crate) const LEAF: u32 = u32::MAX - 1;
/// Tags the index of a block that a [`TaskStore`] allocated itself (until the merge).
pub(crate) const LOCAL: u32 = 1 << 31;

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
        let v = self.value[0];
        self.child.iter().all(|&c| c == LEAF) && self.value.iter().all(|&x| x == v)
    }

    /// The largest log-odds of the existing children, `-f32::MAX` for none, NaN never winning
    /// (OctoMap's `getMaxChildLogOdds`).
    #[inline]
    pub fn max_child(&self) -> f32 {
        let mut max = -f32::MAX;
        for i in 0..8 {
            if self.child[i] != EMPTY && self.value[i] > max {
                max = self.value[i];
            }
        }
        max
    }

    /// True when child `i` exists and has children.
    #[inline]
    pub fn has_children(&self, i: usize) -> bool {
        self.child[i] < LEAF
    }
}

/// Block access and allocation for the update walker.
pub(crate) trait Store {
    /// Block `b`.
    fn block(&self, b: u32) -> &Block;
    /// Block `b`, mutably.
    fn block_mut(&mut self, b: u32) -> &mut Block;
    /// Stores `block` and returns its index.
    fn alloc(&mut self, block: Block) -> u32;
    /// Gives block `b` back for reuse.
    fn release(&mut self, b: u32);
    /// Sets `child[slot]` of block `b` (every child index is written through here).
    #[inline]
    fn link(&mut self, b: u32, slot: usize, child: u32) {
        self.block_mut(b).child[slot] = child;
    }
}

/// The map's node store: blocks, with block 0 the root's container, and a free list.
#[derive(Clone, Debug)]
pub(crate) struct Arena {
    pub blocks: Vec<Block>,
    pub free: Vec<u32>,
}

impl Default for Arena {
    fn default() -> Self {
        Self {
            blocks: vec![Block::NONE],
            free: Vec::new(),
        }
    }
}

/// Fails loudly when the `u32` block indices run out (2^31 blocks, 128 GiB).
#[inline]
fn check_index(n: usize) -> u32 {
    assert!(
        n < LOCAL as usize,
        "octobatch map: more than 2^31 node blocks"
    );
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

impl Store for Arena {
    #[inline(always)]
    fn block(&self, b: u32) -> &Block {
        &self.blocks[b as usize]
    }
    #[inline(always)]
    fn block_mut(&mut self, b: u32) -> &mut Block {
        &mut self.blocks[b as usize]
    }
    #[inline]
    fn alloc(&mut self, block: Block) -> u32 {
        match self.free.pop() {
            Some(b) => {
                self.blocks[b as usize] = block;
                b
            }
            None => {
                let b = check_index(self.blocks.len());
                if self.blocks.len() == self.blocks.capacity() {
                    // Grow by a quarter: memoryUsage stays close to what the tree needs.
                    let more = (self.blocks.len() / 4).max(1024);
                    crate::memory::reserve_or_unwind(&mut self.blocks, more, "the map's nodes");
                }
                self.blocks.push(block);
                b
            }
        }
    }
    #[inline]
    fn release(&mut self, b: u32) {
        self.free.push(b);
    }
}

/// The arena's blocks as a raw pointer, shared by the tasks of a parallel apply, each of which
/// touches only the blocks of its own subtree.
#[derive(Clone, Copy)]
pub(crate) struct SharedBlocks {
    ptr: *mut Block,
    len: usize,
}

// SAFETY: tasks access disjoint blocks only (see `TaskStore`).
unsafe impl Send for SharedBlocks {}
// SAFETY: as above.
unsafe impl Sync for SharedBlocks {}

impl SharedBlocks {
    /// Shares `blocks` for the duration of a parallel apply.
    pub fn new(blocks: &mut [Block]) -> Self {
        Self {
            ptr: blocks.as_mut_ptr(),
            len: blocks.len(),
        }
    }
}

/// One subtree's store during a parallel apply: the arena's blocks (shared, of which it touches
/// only those of its subtree) and blocks of its own, tagged with [`LOCAL`] until the merge.
/// Local block 0 holds the subtree's root in slot 0.
pub(crate) struct TaskStore {
    shared: SharedBlocks,
    /// Own blocks; `local[0]` is the subtree root's container.
    pub local: Vec<Block>,
    /// Free arena blocks this task owns: given to it or released by it (reused first, then
    /// given back to the arena).
    pub freed_shared: Vec<u32>,
    /// Own blocks this task released (tagged).
    pub freed_local: Vec<u32>,
    /// Arena slots `(block, slot)` that were set to a tagged index, to rewrite at the merge.
    pub fixups: Vec<(u32, u8)>,
}

impl TaskStore {
    /// A store over `shared` whose subtree root is `(value, child)`, allocating from the free
    /// arena blocks `spare` first, with room for `expected` blocks of its own.
    pub fn new(
        shared: SharedBlocks,
        value: f32,
        child: u32,
        spare: Vec<u32>,
        expected: usize,
    ) -> Self {
        let mut root = Block::NONE;
        root.value[0] = value;
        root.child[0] = child;
        let mut local = Vec::new();
        crate::memory::reserve_or_unwind(&mut local, expected + 1, "the map's nodes");
        local.push(root);
        Self {
            shared,
            local,
            freed_shared: spare,
            freed_local: Vec::new(),
            fixups: Vec::new(),
        }
    }
}

impl Store for TaskStore {
    #[inline(always)]
    fn block(&self, b: u32) -> &Block {
        if b & LOCAL != 0 {
            &self.local[(b & !LOCAL) as usize]
        } else {
            assert!((b as usize) < self.shared.len);
            // SAFETY: in bounds; only this task accesses the blocks of its subtree, and the
            // arena is not resized while tasks run.
            unsafe { &*self.shared.ptr.add(b as usize) }
        }
    }
    #[inline(always)]
    fn block_mut(&mut self, b: u32) -> &mut Block {
        if b & LOCAL != 0 {
            &mut self.local[(b & !LOCAL) as usize]
        } else {
            assert!((b as usize) < self.shared.len);
            // SAFETY: as in `block`; `&mut self` keeps this the only reference of this task.
            unsafe { &mut *self.shared.ptr.add(b as usize) }
        }
    }
    #[inline]
    fn alloc(&mut self, block: Block) -> u32 {
        if let Some(b) = self.freed_shared.pop().or_else(|| self.freed_local.pop()) {
            *self.block_mut(b) = block;
            return b;
        }
        let b = check_index(self.local.len()) | LOCAL;
        if self.local.len() == self.local.capacity() {
            let more = self.local.len().max(64);
            crate::memory::reserve_or_unwind(&mut self.local, more, "the map's nodes");
        }
        self.local.push(block);
        b
    }
    #[inline]
    fn release(&mut self, b: u32) {
        if b & LOCAL != 0 {
            self.freed_local.push(b);
        } else {
            self.freed_shared.push(b);
        }
    }
    #[inline]
    fn link(&mut self, b: u32, slot: usize, child: u32) {
        if b & LOCAL == 0 && child & LOCAL != 0 && child < LEAF {
            self.fixups.push((b, slot as u8));
        }
        self.block_mut(b).child[slot] = child;
    }
}

/// Rewrites a tagged index to its place after the merge: local block `i` goes to `base + i - 1`
/// (local block 0, the root container, is not copied). Untagged entries stay as they are.
#[inline]
pub(crate) fn relocate(c: u32, base: u32) -> u32 {
    if c & LOCAL != 0 && c < LEAF {
        base + (c & !LOCAL) - 1
    } else {
        c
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
    fn relocation_touches_only_tagged_blocks() {
        assert_eq!(relocate(LOCAL | 3, 100), 102);
        assert_eq!(relocate(7, 100), 7);
        assert_eq!(relocate(LEAF, 100), LEAF);
        assert_eq!(relocate(EMPTY, 100), EMPTY);
    }
}
