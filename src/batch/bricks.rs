//! A set of keys stored as a hash of 8 x 8 x 8 bricks, each a 512-bit mask.
//!
//! Rays visit neighbouring cells one after the other, so consecutive keys nearly always fall in
//! the brick of the previous key: an insert is then a few integer operations and one bit-or, with
//! no hashing and no cache miss. Within a brick, cell `(x, y, z)` (the low three bits of each key)
//! is bit `x + 8 y + 64 z`: word `z`, bit `x + 8 y`. The brick's Morton code is the key's Morton
//! code without its low nine bits, so walking the bricks in Morton order, and the cells of each
//! in Morton order, yields the keys sorted in Morton order.

use crate::key::OcTreeKey;

/// Marks an empty slot of the index (no packed brick coordinate reaches it: they use 39 bits).
const EMPTY: u64 = u64::MAX;

/// The smallest index, in slots.
const MIN_SLOTS: usize = 1 << 8;

/// Marks "no brick" in a [`BrickWriter`]: no 16-bit key lies within 8 of it.
const NO_KEY: [u32; 3] = [1 << 20; 3];

/// The offsets `[x, y, z]` inside a brick of each of its 512 Morton indices (see [`to_morton`]).
const INNER: [[u16; 3]; 512] = {
    let mut table = [[0u16; 3]; 512];
    let mut bit = 0;
    while bit < 512 {
        let mut axis = 0;
        while axis < 3 {
            let b = bit >> axis;
            table[bit][axis] = ((b & 1) | ((b >> 2) & 2) | ((b >> 4) & 4)) as u16;
            axis += 1;
        }
        bit += 1;
    }
    table
};

/// Packs the brick coordinates of `key` (its keys shifted right by 3) into one `u64`.
#[inline]
pub(super) fn brick_of(key: OcTreeKey) -> u64 {
    ((key.k[0] as u64 >> 3) << 26) | ((key.k[1] as u64 >> 3) << 13) | (key.k[2] as u64 >> 3)
}

/// The index `x + 8 y + 64 z` of `key`'s cell within its brick.
#[inline(always)]
fn cell_of(key: OcTreeKey) -> usize {
    (key.k[0] & 7) as usize | ((key.k[1] & 7) as usize) << 3 | ((key.k[2] & 7) as usize) << 6
}

/// The first key of the brick packed as `brick`.
#[inline]
pub(super) fn brick_origin(brick: u64) -> OcTreeKey {
    OcTreeKey::new(
        ((brick >> 26) as u16) << 3,
        (((brick >> 13) & 0x1FFF) as u16) << 3,
        ((brick & 0x1FFF) as u16) << 3,
    )
}

/// One brick's cells.
pub type Mask = [u64; 8];

/// A set of keys as bricks of 512 cells, with an open-addressing index from brick to mask.
#[derive(Clone, Debug)]
pub struct BrickSet {
    /// Packed brick coordinates per index slot, or `EMPTY`.
    slots: Vec<u64>,
    /// Position in `bricks`/`masks` per index slot.
    positions: Vec<u32>,
    shift: u32,
    /// Packed brick coordinates, in insertion order.
    bricks: Vec<u64>,
    /// The cells of each brick of `bricks`.
    masks: Vec<Mask>,
}

impl Default for BrickSet {
    fn default() -> Self {
        Self::new()
    }
}

impl BrickSet {
    /// An empty set.
    pub fn new() -> Self {
        Self {
            slots: vec![EMPTY; MIN_SLOTS],
            positions: vec![0; MIN_SLOTS],
            shift: 64 - MIN_SLOTS.trailing_zeros(),
            bricks: Vec::new(),
            masks: Vec::new(),
        }
    }

    /// Removes every key and keeps the memory.
    pub fn clear(&mut self) {
        if !self.bricks.is_empty() {
            self.slots.fill(EMPTY);
            self.bricks.clear();
            self.masks.clear();
        }
    }

    /// The number of keys.
    pub fn len(&self) -> usize {
        self.masks
            .iter()
            .flatten()
            .map(|w| w.count_ones() as usize)
            .sum()
    }

    /// True when the set is empty.
    pub fn is_empty(&self) -> bool {
        self.masks.iter().flatten().all(|&w| w == 0)
    }

    #[inline]
    fn home(&self, brick: u64) -> usize {
        (brick.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> self.shift) as usize
    }

    /// The position of `brick` in `bricks`, if present.
    #[inline]
    fn find(&self, brick: u64) -> Option<usize> {
        let mask = self.slots.len() - 1;
        let mut i = self.home(brick);
        loop {
            match self.slots[i] {
                s if s == brick => return Some(self.positions[i] as usize),
                EMPTY => return None,
                _ => i = (i + 1) & mask,
            }
        }
    }

    /// The position of `brick`, adding an empty brick when it is new.
    #[inline(never)]
    fn find_or_add_brick(&mut self, brick: u64) -> usize {
        if 2 * (self.bricks.len() + 1) > self.slots.len() {
            self.grow();
        }
        let mask = self.slots.len() - 1;
        let mut i = self.home(brick);
        loop {
            match self.slots[i] {
                s if s == brick => break self.positions[i] as usize,
                EMPTY => {
                    let pos = self.bricks.len();
                    self.slots[i] = brick;
                    self.positions[i] = pos as u32;
                    self.bricks.push(brick);
                    self.masks.push([0; 8]);
                    break pos;
                }
                _ => i = (i + 1) & mask,
            }
        }
    }

    /// Doubles the index, and makes room for as many bricks as it may index before it grows
    /// again (half its slots), so that adding a brick never reallocates. Unwinds with
    /// [`crate::memory::OutOfMemory`], the set unchanged, when memory runs out.
    fn grow(&mut self) {
        let slots = 2 * self.slots.len();
        let (more_slots, more_bricks) = (slots / 2, slots / 2 - self.bricks.len());
        let what = "a key set";
        crate::memory::reserve_or_unwind(&mut self.slots, more_slots, what);
        crate::memory::reserve_or_unwind(&mut self.positions, more_slots, what);
        crate::memory::reserve_or_unwind(&mut self.bricks, more_bricks, what);
        crate::memory::reserve_or_unwind(&mut self.masks, more_bricks, what);
        self.slots.clear();
        self.slots.resize(slots, EMPTY);
        self.positions.resize(slots, 0);
        self.shift -= 1;
        let mask = slots - 1;
        for (pos, &brick) in self.bricks.iter().enumerate() {
            let mut i = self.home(brick);
            while self.slots[i] != EMPTY {
                i = (i + 1) & mask;
            }
            self.slots[i] = brick;
            self.positions[i] = pos as u32;
        }
    }

    /// Adds `key`. For many keys in a row, the crate's brick writer is faster.
    #[inline]
    pub fn insert(&mut self, key: OcTreeKey) {
        let pos = self.find_or_add_brick(brick_of(key));
        let cell = cell_of(key);
        self.masks[pos][cell >> 6] |= 1u64 << (cell & 63);
    }

    /// Adds `key`; returns true when it was not in the set before.
    #[inline]
    pub fn insert_new(&mut self, key: OcTreeKey) -> bool {
        let pos = self.find_or_add_brick(brick_of(key));
        let cell = cell_of(key);
        let word = &mut self.masks[pos][cell >> 6];
        let flag = 1u64 << (cell & 63);
        let new = *word & flag == 0;
        *word |= flag;
        new
    }

    /// True when `key` is in the set.
    #[inline]
    pub fn contains(&self, key: OcTreeKey) -> bool {
        let cell = cell_of(key);
        self.find(brick_of(key))
            .is_some_and(|pos| self.masks[pos][cell >> 6] & (1u64 << (cell & 63)) != 0)
    }

    /// The cells of the brick with packed coordinates `brick`, or all zero.
    #[inline]
    pub fn mask_of(&self, brick: u64) -> Mask {
        self.find(brick).map_or([0; 8], |pos| self.masks[pos])
    }

    /// Adds the cells `mask` to the brick with packed coordinates `brick`.
    pub fn or_mask(&mut self, brick: u64, mask: &Mask) {
        let pos = self.find_or_add_brick(brick);
        for (w, m) in self.masks[pos].iter_mut().zip(mask) {
            *w |= m;
        }
    }

    /// The packed coordinates of every brick, in insertion order.
    pub fn bricks(&self) -> &[u64] {
        &self.bricks
    }

    /// The cells of every brick, in the order of [`BrickSet::bricks`].
    pub fn masks(&self) -> &[Mask] {
        &self.masks
    }

    /// Writes the keys of the set that are not in `minus` to `out`, in ascending Morton order.
    /// `order` is scratch space.
    pub fn sorted_keys_into(
        &self,
        minus: Option<&BrickSet>,
        order: &mut Vec<(u64, u32)>,
        out: &mut Vec<OcTreeKey>,
    ) {
        order.clear();
        crate::memory::reserve_or_unwind(order, self.bricks.len(), "the bricks' order");
        order.extend(
            self.bricks
                .iter()
                .enumerate()
                .map(|(pos, &b)| (brick_origin(b).morton(), pos as u32)),
        );
        order.sort_unstable_by_key(|&(code, _)| code);
        out.clear();
        crate::memory::reserve_or_unwind(out, self.len(), "a batch's keys");
        for &(_, pos) in order.iter() {
            let brick = self.bricks[pos as usize];
            let mut mask = self.masks[pos as usize];
            if let Some(minus) = minus {
                subtract(&mut mask, &minus.mask_of(brick));
            }
            for_each_key(brick, &mask, |k| out.push(k));
        }
    }
}

/// Adds runs of neighbouring keys to a [`BrickSet`]: it keeps the current brick's cells in a
/// local mask and touches the set only when a key leaves that brick (and when dropped).
#[derive(Debug)]
pub struct BrickWriter<'a> {
    set: &'a mut BrickSet,
    /// The last key (or `NO_KEY`), the position of its brick and the cells added to it.
    key: [u32; 3],
    pos: usize,
    mask: Mask,
}

impl<'a> BrickWriter<'a> {
    /// A writer into `set`.
    pub fn new(set: &'a mut BrickSet) -> Self {
        Self {
            set,
            key: NO_KEY,
            pos: 0,
            mask: [0; 8],
        }
    }

    /// Adds the key `(x, y, z)`.
    #[inline(always)]
    pub fn insert(&mut self, x: u16, y: u16, z: u16) {
        let (x, y, z) = (x as u32, y as u32, z as u32);
        let [lx, ly, lz] = self.key;
        if (x ^ lx) | (y ^ ly) | (z ^ lz) >= 8 {
            self.switch(x, y, z);
        }
        self.mask[(z & 7) as usize] |= 1u64 << ((x & 7) | (y & 7) << 3);
    }

    /// Stores the current brick's cells and makes the brick of `(x, y, z)` current.
    #[inline(never)]
    fn switch(&mut self, x: u32, y: u32, z: u32) {
        self.flush();
        self.pos = self
            .set
            .find_or_add_brick(((x as u64 >> 3) << 26) | ((y as u64 >> 3) << 13) | (z as u64 >> 3));
        self.key = [x, y, z];
    }

    /// Stores the current brick's cells in the set (a no-op before the first key: then `pos`
    /// may not name a brick, but the mask is empty).
    fn flush(&mut self) {
        if let Some(stored) = self.set.masks.get_mut(self.pos) {
            for (w, m) in stored.iter_mut().zip(&mut self.mask) {
                *w |= std::mem::take(m);
            }
        }
    }
}

impl Drop for BrickWriter<'_> {
    fn drop(&mut self) {
        self.flush();
    }
}

/// Removes the cells of `other` from `mask`.
#[inline]
pub(super) fn subtract(mask: &mut Mask, other: &Mask) {
    for (w, o) in mask.iter_mut().zip(other) {
        *w &= !o;
    }
}

/// The number of cells in `mask`.
#[inline]
pub(super) fn count(mask: &Mask) -> usize {
    mask.iter().map(|w| w.count_ones() as usize).sum()
}

/// The cells of `mask` rearranged from bit `x + 8 y + 64 z` to the bit of their Morton index
/// (x bit `i` to bit `3i`, y to `3i + 1`, z to `3i + 2`).
///
/// That moves bits of the cell index: x bit 1 (index bit 1) trades places with y bit 0 (index
/// bit 3), x bit 2 (index bit 2) with z bit 0 (index bit 6, the lowest bit of the word) and
/// y bit 2 (index bit 5) with z bit 1 (index bit 7). Each trade is one delta swap: within words,
/// or between pairs of words.
#[inline]
pub(super) fn to_morton(mask: &Mask) -> Mask {
    let mut m = *mask;
    for word in &mut m {
        // Index bits 1 and 3: the bits with bit 1 set and bit 3 clear move up by 6.
        let t = (*word ^ (*word >> 6)) & 0x00CC_00CC_00CC_00CC;
        *word ^= t | (t << 6);
    }
    // Index bits 2 and 6: bits with bit 2 set in even words trade with bits with bit 2 clear
    // in the odd word after; index bits 5 and 7: upper halves of words 0, 1, 4, 5 with lower
    // halves of words 2, 3, 6, 7.
    for (low, high, shift, keep) in [
        (0, 1, 4, 0x0F0F_0F0F_0F0F_0F0F),
        (2, 3, 4, 0x0F0F_0F0F_0F0F_0F0F),
        (4, 5, 4, 0x0F0F_0F0F_0F0F_0F0F),
        (6, 7, 4, 0x0F0F_0F0F_0F0F_0F0F),
        (0, 2, 32, 0xFFFF_FFFF),
        (1, 3, 32, 0xFFFF_FFFF),
        (4, 6, 32, 0xFFFF_FFFF),
        (5, 7, 32, 0xFFFF_FFFF),
    ] {
        let t = ((m[low] >> shift) ^ m[high]) & keep;
        m[high] ^= t;
        m[low] ^= t << shift;
    }
    m
}

/// Hands the keys of the cells `mask` of the brick `brick` to `emit`, in Morton order.
#[inline]
pub(super) fn for_each_key(brick: u64, mask: &Mask, emit: impl FnMut(OcTreeKey)) {
    for_each_morton_key(brick, &to_morton(mask), emit);
}

/// Hands the keys of the cells `morton` (bit `morton & 511` of each, as [`to_morton`] arranges
/// them) of the brick `brick` to `emit`, in Morton order.
#[inline]
pub(super) fn for_each_morton_key(brick: u64, morton: &Mask, mut emit: impl FnMut(OcTreeKey)) {
    let base = brick_origin(brick);
    for (w, &word) in morton.iter().enumerate() {
        let mut bits = word;
        while bits != 0 {
            let [x, y, z] = INNER[(w << 6) | bits.trailing_zeros() as usize];
            emit(OcTreeKey::new(base.k[0] | x, base.k[1] | y, base.k[2] | z));
            bits &= bits - 1;
        }
    }
}

/// The keys of `bricks`, in order.
pub(super) fn keys_of(bricks: &[super::FreeBrick]) -> Vec<OcTreeKey> {
    let mut keys = Vec::new();
    let n = bricks
        .iter()
        .flat_map(|b| b.1)
        .map(|w| w.count_ones() as usize);
    crate::memory::reserve_or_unwind(&mut keys, n.sum(), "the batch's free keys");
    for &(first, cells) in bricks {
        for_each_morton_key(brick_of(OcTreeKey::from_morton(first)), &cells, |k| {
            keys.push(k)
        });
    }
    keys
}

#[cfg(test)]
impl BrickSet {
    /// The keys of the set, in Morton order (for the tests).
    pub fn sorted_keys(&self) -> Vec<OcTreeKey> {
        let (mut order, mut keys) = (Vec::new(), Vec::new());
        self.sorted_keys_into(None, &mut order, &mut keys);
        keys
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inner_bits_are_the_low_morton_bits() {
        for x in 0..8u16 {
            for y in 0..8u16 {
                for z in 0..8u16 {
                    let k = OcTreeKey::new(800 + x, 16 + y, 65528 + z);
                    let cell = cell_of(k);
                    let mut mask: Mask = [0; 8];
                    mask[cell >> 6] = 1 << (cell & 63);
                    let morton = to_morton(&mask);
                    let m = (k.morton() & 511) as usize;
                    assert_eq!(count(&morton), 1);
                    assert_eq!(morton[m >> 6], 1 << (m & 63), "cell {x} {y} {z}");
                    assert_eq!(INNER[m], [x, y, z]);
                    assert_eq!(brick_origin(brick_of(k)).morton(), k.morton() & !511);
                }
            }
        }
    }

    #[test]
    fn keys_come_out_sorted_and_deduplicated() {
        let mut s = BrickSet::new();
        let mut via_writer = BrickSet::new();
        let mut expected = Vec::new();
        let mut x: u64 = 12345;
        for _ in 0..20_000 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let k = OcTreeKey::new(
                (x >> 16) as u16 % 300,
                (x >> 32) as u16 % 300,
                (x >> 48) as u16,
            );
            let new = !expected.contains(&k.morton());
            if new {
                expected.push(k.morton());
            }
            assert_eq!(s.insert_new(k), new);
            assert!(s.contains(k));
            let mut w = BrickWriter::new(&mut via_writer);
            w.insert(k.k[0], k.k[1], k.k[2]);
            w.insert(k.k[0] ^ 1, k.k[1], k.k[2]);
            drop(w);
            via_writer.insert(OcTreeKey::new(k.k[0] ^ 1, k.k[1], k.k[2]));
        }
        expected.sort_unstable();
        let (mut order, mut out) = (Vec::new(), Vec::new());
        s.sorted_keys_into(None, &mut order, &mut out);
        assert_eq!(out.iter().map(|k| k.morton()).collect::<Vec<_>>(), expected);
        assert_eq!(s.len(), expected.len());
        let mut with_neighbours = BrickSet::new();
        for &k in &out {
            with_neighbours.insert(k);
            with_neighbours.insert(OcTreeKey::new(k.k[0] ^ 1, k.k[1], k.k[2]));
        }
        let (mut a, mut b) = (Vec::new(), Vec::new());
        via_writer.sorted_keys_into(None, &mut order, &mut a);
        with_neighbours.sorted_keys_into(None, &mut order, &mut b);
        assert_eq!(a, b);

        let mut minus = BrickSet::new();
        minus.insert(out[0]);
        minus.insert(out[5]);
        let mut rest = Vec::new();
        s.sorted_keys_into(Some(&minus), &mut order, &mut rest);
        assert_eq!(rest.len(), out.len() - 2);
        assert!(!rest.contains(&out[0]) && !rest.contains(&out[5]));
        s.clear();
        assert!(s.is_empty() && !s.contains(out[1]));
    }
}
