//! A dense bit grid over the key box of one scan, for the free cells inside it (of the rays cast
//! in packets, and of the others).
//!
//! All cells of a ray lie in the key box spanned by its two end cells, give or take one cell of
//! overshoot per axis where the end point sits on a cell border (see [`crate::ray::step_budget`]),
//! so the box of a scan's origin and end points, with a margin, holds every free cell of the
//! scan. The packets check each end point against the box, so that the box could be any box:
//! it is taken from a sample of the end points, and the rare ray that ends outside is cast one
//! cell at a time, its cells inside the box into the grid and the others into a brick set.
//! Where that box is small enough, a cell is one bit at `x + nx (y + ny z)`: a ray steps by
//! a fixed stride per axis, and marking a cell is one bit-or, with no lookup at all. After
//! casting, the merge takes the union of the threads' grids out brick by brick.

use std::ops::Range;

use super::bricks::{brick_of, Mask};
use super::team::Team;
use crate::key::{KeyMath, OcTreeKey, Point3, TREE_MAX_VAL};

/// Cells of margin around the end points' key box (one would do).
pub(super) const MARGIN: i32 = 2;

/// The most bits one grid may have (16 MiB).
const MAX_BITS: u64 = 1 << 27;

/// Scans of this many points or more are boxed from a sample (see [`KeyBox::of_scan`]).
const SAMPLE_FROM: usize = 4096;

/// Consecutive points in one run of the sample: whole cache lines, fewer pages.
const SAMPLE_BLOCK: usize = 16;

/// Every how many runs the sample takes one: a prime, so that the sample does not keep to some
/// rows or rings of an organised cloud whose rows are a power of two or ten long.
const SAMPLE_STRIDE: usize = 31;

/// Bits a grid may have per point of the scan, so that clearing and uniting it stay small next
/// to casting.
const BITS_PER_POINT: u64 = 2048;

/// A box of keys, aligned to bricks: its first key and its size, multiples of 8 (of 64 along x,
/// so that rows along x are whole words). Its keys may extend a margin beyond `0..65536`; they
/// wrap as `u16` keys do.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct KeyBox {
    pub min: [i32; 3],
    pub size: [u32; 3],
    /// Whether the box is small next to its scan: at most [`BYTE_CELLS`] cells, at most
    /// [`ALL_BYTE_CELLS`] for all parts together, and at most [`COMPACT_PER_CELL_CAST`] times
    /// the cells that each part's rays cross (as the sample estimates them). Work over the whole
    /// box then costs little next to casting, so that the packets mark their cells as bytes of
    /// its grid ([`DenseGrid::byte_marks`]), folded into the bits after the cast, and their end
    /// cells in a grid of their own.
    pub compact: bool,
}

/// Cells a compact box has at most per cell that a part's rays cross (see
/// [`KeyBox::compact`]). Folding a byte grid took 0.04 ns a cell of the box, and a cell walked
/// into bytes 0.7 ns less than into bits (the corridor scans at 0.05 m, AMD Zen 5), so bytes pay
/// up to about 19 cells of the box per cell cast; 4 leaves room for slower memory. (With a
/// limit of 256 cells a point of a part, until December 2026, two of the 16 corridor boxes at
/// 0.05 m, 3.4 cells a cell cast, took bits on two threads, where a cell cost 1.7x.)
const COMPACT_PER_CELL_CAST: f64 = 4.0;

impl KeyBox {
    /// The box for the rays from `origin` to the finite `points` (within `maxrange`, when it is
    /// not negative), or `None` when its grid would be larger than `parts` grids may be.
    ///
    /// A scan of [`SAMPLE_FROM`] points or more is boxed from a sample of them, one run of
    /// [`SAMPLE_BLOCK`] points in [`SAMPLE_STRIDE`]: reading every point here, where they are
    /// not yet in the cache, cost a thirtieth of the cast, which reads them anyway. The few rays
    /// that end outside the box (about 0.04 % on the corridor scans) are cast one at a time,
    /// with the same keys. The members of `team` read the sample's runs in turn.
    pub fn of_scan(
        keys: &KeyMath,
        origin: Point3,
        maxrange: f64,
        points: &[Point3],
        parts: usize,
        team: &Team,
    ) -> Option<KeyBox> {
        // Points beyond the key range cast no packet rays; leave them out.
        let reach = ((TREE_MAX_VAL + 1) as f64 * keys.resolution()) as f32;
        let (block, stride) = if points.len() >= SAMPLE_FROM {
            (SAMPLE_BLOCK, SAMPLE_STRIDE)
        } else {
            (points.len().max(1), 1)
        };
        let unite = |[l0, h0]: [Point3; 2], [l1, h1]: [Point3; 2]| {
            let pick = |a: Point3, b: Point3, f: fn(f32, f32) -> f32| {
                [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2])]
            };
            [pick(l0, l1, f32::min), pick(h0, h1, f32::max)]
        };
        let members = if stride > 1 { team.threads() } else { 1 };
        let sample = || points.chunks(block).step_by(stride);
        let mut shares = vec![[origin; 2]; members];
        team.for_each_mut(&mut shares, |m, share| {
            for run in sample().skip(m).step_by(members) {
                *share = unite(*share, bounds(origin, run, reach));
            }
        });
        let [lo, hi] = shares.into_iter().fold([origin; 2], unite);
        let limit = (MAX_BITS / parts.max(1) as u64).min(BITS_PER_POINT * points.len() as u64);
        let mut min = [0; 3];
        let mut size = [0; 3];
        let mut bits = 1u64;
        for i in 0..3 {
            let (mut l, mut h) = (lo[i] as f64, hi[i] as f64);
            if maxrange >= 0.0 {
                l = l.max(origin[i] as f64 - maxrange);
                h = h.min(origin[i] as f64 + maxrange);
            }
            let key = |c: f64| {
                let s = (c * keys.resolution_factor()).floor();
                s.clamp(-TREE_MAX_VAL as f64, (TREE_MAX_VAL - 1) as f64) as i32 + TREE_MAX_VAL
            };
            min[i] = (key(l) - MARGIN).div_euclid(8) * 8;
            // Rows along x are whole words.
            let align = if i == 0 { 64 } else { 8 };
            let end = min[i] + (key(h) + MARGIN + 1 - min[i] + align - 1) / align * align;
            size[i] = (end - min[i]) as u32;
            bits *= size[i] as u64;
        }
        // A box of more than 65536 keys along an axis would hold some keys twice.
        let unique = size.iter().all(|&s| s <= 1 << 16);
        // Bytes where the box has at most COMPACT_PER_CELL_CAST cells per cell that a part's
        // rays cross: at least one a point; else as many as the sample says, where that decides.
        let bytes = (BYTE_CELLS as u64).min(ALL_BYTE_CELLS / parts.max(1) as u64);
        let fits =
            |crossed: f64| bits as f64 <= COMPACT_PER_CELL_CAST * crossed / parts.max(1) as f64;
        let crossed = || {
            let (cells, sampled) = sample().fold((0.0, 0), |(cells, sampled), run| {
                let run_cells = cells_to_cross(keys, origin, maxrange, run, reach);
                (cells + run_cells, sampled + run.len())
            });
            cells / sampled.max(1) as f64 * points.len() as f64
        };
        let compact = bits <= bytes && (fits(points.len() as f64) || fits(crossed()));
        (bits <= limit && unique).then_some(KeyBox { min, size, compact })
    }

    /// The bit of each axis' unit step: `[1, nx, nx ny]`.
    pub fn strides(&self) -> [i64; 3] {
        let [nx, ny, _] = self.size.map(|s| s as i64);
        [1, nx, nx * ny]
    }

    /// The bit of the key `(x, y, z)`, or `None` outside the box. Keys wrap as `u16` keys do,
    /// so that a box reaching below key 0 or above 65535 holds the keys there.
    #[inline(always)]
    pub fn wrapped_index(&self, x: u16, y: u16, z: u16) -> Option<u64> {
        let offset = |i: usize, k: u16| k.wrapping_sub(self.min[i] as u16) as u32;
        let [dx, dy, dz] = [offset(0, x), offset(1, y), offset(2, z)];
        let [nx, ny, nz] = self.size;
        (dx < nx && dy < ny && dz < nz)
            .then(|| dx as u64 + nx as u64 * (dy as u64 + ny as u64 * dz as u64))
    }

    fn bits(&self) -> usize {
        self.size.iter().map(|&s| s as usize).product()
    }
}

/// About the cells that the rays from `origin` to `points` cross, each cut at `maxrange` where it
/// is not negative: a ray steps once per key along each axis, so its key distance (the sum over
/// the axes), plus its end cell. Points with a coordinate not below `reach` in magnitude (NaN
/// and infinities too) count one cell.
fn cells_to_cross(
    keys: &KeyMath,
    origin: Point3,
    maxrange: f64,
    points: &[Point3],
    reach: f32,
) -> f64 {
    let sum: f64 = (points.iter())
        .filter(|p| p.iter().all(|c| c.abs() < reach))
        .map(|p| {
            let d = [0, 1, 2].map(|i| (p[i] as f64 - origin[i] as f64).abs());
            let keys = (d[0] + d[1] + d[2]) * keys.resolution_factor();
            let length = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            match maxrange >= 0.0 && length > maxrange {
                true => keys * maxrange / length,
                false => keys,
            }
        })
        .sum();
    sum + points.len() as f64
}

/// The smallest and largest coordinates of `origin` and `points` of magnitude below `reach` (so
/// neither NaN nor infinite), per axis. A coordinate counts even where another of its point
/// does not; that only widens the box.
fn bounds(origin: Point3, points: &[Point3], reach: f32) -> [Point3; 2] {
    #[cfg(target_arch = "x86_64")]
    if super::avx2() {
        // SAFETY: this CPU has AVX2 (`avx2` checks it).
        return unsafe { bounds_avx2(origin, points, reach) };
    }
    bounds_scalar(origin, points, reach)
}

/// [`bounds`] one coordinate at a time.
fn bounds_scalar(origin: Point3, points: &[Point3], reach: f32) -> [Point3; 2] {
    let (mut lo, mut hi) = (origin, origin);
    for p in points {
        for i in 0..3 {
            if p[i].abs() < reach {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
    }
    [lo, hi]
}

/// [`bounds`] compiled for AVX2, four points (three vectors of four coordinates) at a time.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn bounds_avx2(origin: Point3, points: &[Point3], reach: f32) -> [Point3; 2] {
    use std::arch::x86_64::*;
    let flat = points.as_flattened();
    let infinity = _mm_set1_ps(f32::INFINITY);
    let limit = _mm_set1_ps(reach);
    let sign = _mm_set1_ps(-0.0);
    let mut lo = [infinity; 3];
    let mut hi = [_mm_set1_ps(f32::NEG_INFINITY); 3];
    let mut chunks = flat.chunks_exact(12);
    for chunk in chunks.by_ref() {
        for (j, (lo, hi)) in lo.iter_mut().zip(&mut hi).enumerate() {
            let v = _mm_loadu_ps(chunk[4 * j..].as_ptr());
            // NaN, infinities and far coordinates fail the test and leave the bounds alone.
            let near = _mm_cmp_ps::<_CMP_LT_OQ>(_mm_andnot_ps(sign, v), limit);
            *lo = _mm_min_ps(*lo, _mm_blendv_ps(*lo, v, near));
            *hi = _mm_max_ps(*hi, _mm_blendv_ps(*hi, v, near));
        }
    }
    let (mut low, mut high) = (origin, origin);
    let lanes = |v: [__m128; 3], f: fn(f32, f32) -> f32, out: &mut Point3| {
        let mut c = [0.0f32; 12];
        for (j, v) in v.iter().enumerate() {
            _mm_storeu_ps(c[4 * j..].as_mut_ptr(), *v);
        }
        // Vector j holds coordinates 4 j .. 4 j + 4 of the chunk: axis (4 j + l) % 3.
        for (k, &value) in c.iter().enumerate() {
            out[k % 3] = f(out[k % 3], value);
        }
    };
    lanes(lo, f32::min, &mut low);
    lanes(hi, f32::max, &mut high);
    for (k, &value) in chunks.remainder().iter().enumerate() {
        if value.abs() < reach {
            low[k % 3] = low[k % 3].min(value);
            high[k % 3] = high[k % 3].max(value);
        }
    }
    [low, high]
}

/// Transposes the 8 x 8 bytes of `rows`: byte `b` of word `y` goes to byte `y` of word `b`.
#[inline(always)]
fn transpose_bytes(rows: &mut [u64; 8]) {
    // Swap the off-diagonal blocks of 4 x 4, then of 2 x 2 within them, then single bytes.
    for (half, mask) in [
        (4, 0xFFFF_FFFFu64),
        (2, 0x0000_FFFF_0000_FFFF),
        (1, 0x00FF_00FF_00FF_00FF),
    ] {
        for y in (0..8).filter(|y| y & half == 0) {
            let shift = 8 * half as u32;
            let t = ((rows[y] >> shift) ^ rows[y + half]) & mask;
            rows[y + half] ^= t;
            rows[y] ^= t << shift;
        }
    }
}

/// Cells of the largest box whose grid keeps a byte per cell for the packets (see
/// [`KeyBox::compact`]): 16 MiB of bytes at most, per part. With 2 MiB and 64 cells a point
/// (until December 2026), the corridor scans at 0.05 m (5 to 8 million cells a box, 60 to 90 a
/// point) marked bits; as bytes, their cast took 36 % less time on one thread and 19 % less on
/// two (AMD Zen 5, AVX-512 build, with [`super::packet::Packets::walk_two_pairs`]), 11 % less
/// in the AVX2 build, and `scan.dat` at 0.1 m (10 million cells) 15 % less.
const BYTE_CELLS: usize = 1 << 24;

/// Cells of the byte grids of all parts together, at most (see [`KeyBox::compact`]): 32 MiB, so
/// that many threads keep no more bytes than two (16 threads 2 MiB each).
const ALL_BYTE_CELLS: u64 = 1 << 25;

/// The bit grid of one [`KeyBox`], or of none (the empty box, holding no cell) for a scan whose
/// rays are not cast into grids.
#[derive(Clone, Debug)]
pub(super) struct DenseGrid {
    key_box: KeyBox,
    /// The box's words first; their number is a power of two, so that [`DenseGrid::set`] keeps
    /// any index inside with one `and` (the words beyond the box's are never read).
    words: Vec<u64>,
    /// A byte per cell, 1 for a marked one, for a compact box where the packets run; made on
    /// first use and kept. Their number is a power of two, as that of the words. All 0 outside
    /// a cast: [`DenseGrid::fold_bytes`] moves their marks into the words.
    bytes: Vec<u8>,
    /// Whether `bytes` may hold marks (they were handed out since the last fold).
    bytes_marked: bool,
    /// One bit per [`UNIT_WORDS`] words: set where one of them may hold a mark, so that
    /// [`DenseGrid::union_rows`] passes over the rows of bricks without any (on the corridor
    /// scans at 0.05 m, three in four units of the free cells' grids, nine in ten of the end
    /// cells'). Their number is a power of two, as that of the words.
    units: Vec<u64>,
    /// Whether `units` note every mark ([`DenseGrid::set_words`] stops that until the next
    /// reset); then every word outside the noted units is 0.
    units_noted: bool,
}

/// Words of a [`DenseGrid`] per bit of its `units`: 2048 cells.
const UNIT_WORDS: usize = 32;

impl Default for DenseGrid {
    fn default() -> Self {
        Self {
            key_box: KeyBox::default(),
            words: vec![0],
            bytes: Vec::new(),
            bytes_marked: false,
            units: vec![0],
            units_noted: true,
        }
    }
}

impl DenseGrid {
    /// Empties the grid and makes it cover `key_box`, or no box for `None`, keeping the memory.
    pub fn reset(&mut self, key_box: Option<KeyBox>) {
        self.key_box = key_box.unwrap_or_default();
        let bits = self.key_box.bits();
        let words = bits / 64;
        let len = words.next_power_of_two();
        if self.words.len() < len {
            self.words.clear();
            crate::memory::reserve_or_unwind(&mut self.words, len, "the key box's bit grid");
            self.words.resize(len, 0);
        } else if self.units_noted {
            // Only the noted units may hold marks (on the corridor scans at 0.05 m, a quarter
            // of the free cells' grid and a tenth of the end cells'; the rest stays 0).
            for (at, &bits) in self.units.iter().enumerate() {
                let mut bits = bits;
                while bits != 0 {
                    let unit = 64 * at + bits.trailing_zeros() as usize;
                    let end = (UNIT_WORDS * (unit + 1)).min(self.words.len());
                    self.words[UNIT_WORDS * unit..end].fill(0);
                    bits &= bits - 1;
                }
            }
        } else {
            self.words.fill(0);
        }
        let units = (self.words.len() / UNIT_WORDS).div_ceil(64).max(1);
        self.units.clear();
        self.units.resize(units, 0);
        self.units_noted = true;
        if std::mem::take(&mut self.bytes_marked) {
            // (A cast that unwound left its marks.)
            self.bytes.fill(0);
        }
    }

    /// The grid's bytes, for a walk that marks a cell at bit `index` by setting byte
    /// `index & mask` (see [`ByteMarks`]), where the box is compact; until
    /// [`DenseGrid::fold_bytes`], such marks are not yet cells of the grid.
    #[cfg(target_arch = "x86_64")]
    pub fn byte_marks(&mut self) -> Option<ByteMarks<'_>> {
        let bits = self.key_box.bits();
        if !(self.key_box.compact && super::avx2() && bits > 0 && bits <= BYTE_CELLS) {
            return None;
        }
        let len = bits.next_power_of_two();
        if self.bytes.len() < len {
            debug_assert!(!self.bytes_marked, "bytes marked before the box took bytes");
            // Zeroed by the system, in huge pages where it has them. Written with `resize`, the
            // grids of 8 and 16 MiB for the 16 corridor scans at 0.05 m faulted in 4 KiB at a
            // time, 9 to 10 ms in all, a tenth of their cast, and the marks scattered over them
            // missed the TLB. In huge pages the scans took 6 % less time (the cast 11 % less)
            // on one thread, with a fifth fewer page faults; zeroed 4 KiB pages alone gained
            // nothing to measure (AMD Zen 5, a new map each time).
            self.bytes = Vec::new();
            self.bytes = crate::memory::zeroed_bytes_or_unwind(len, "the key box's byte grid");
        }
        self.bytes_marked = true;
        let mask = self.bytes.len() as u64 - 1;
        Some(ByteMarks {
            bytes: &mut self.bytes,
            mask,
        })
    }

    /// Moves the marks of [`DenseGrid::byte_marks`] into the words, leaving the bytes 0.
    pub fn fold_bytes(&mut self) {
        if !std::mem::take(&mut self.bytes_marked) {
            return;
        }
        // (Only the packets mark bytes, where the CPU has AVX2.)
        #[cfg(target_arch = "x86_64")]
        {
            assert!(super::avx2(), "bytes marked without AVX2");
            let words = self.key_box.bits() / 64;
            let (bytes, words) = (&mut self.bytes[..64 * words], &mut self.words[..words]);
            // SAFETY: this CPU has AVX2 (`avx2` checks it).
            unsafe { fold_bytes_avx2(bytes, words, &mut self.units) };
        }
    }

    /// The box the grid covers, or `None` where it covers none (the scan casts no ray into it).
    pub fn key_box(&self) -> Option<&KeyBox> {
        (self.key_box.bits() > 0).then_some(&self.key_box)
    }

    /// Marks the cell of the key `(x, y, z)` where it lies in the box; tells whether it does.
    #[inline(always)]
    pub fn mark(&mut self, x: u16, y: u16, z: u16) -> bool {
        match self.key_box.wrapped_index(x, y, z) {
            Some(index) => {
                self.set(index);
                true
            }
            None => false,
        }
    }

    /// Marks the cell at bit `index` (see [`KeyBox::wrapped_index`]). No ray of the box reaches
    /// beyond the grid: such an index is a bug (a debug build stops on it; a release build
    /// marks some bit of the grid's memory rather than write out of bounds).
    #[inline(always)]
    pub fn set(&mut self, index: u64) {
        let word = self.set_words(index);
        let unit = word / UNIT_WORDS;
        // The mask keeps the unit inside: `units` holds a power of two of them, enough for the
        // words (`reset`).
        let at = (unit / 64) & (self.units.len() - 1);
        // SAFETY: `at` is below the number of units' words.
        unsafe { *self.units.get_unchecked_mut(at) |= 1 << (unit % 64) };
    }

    /// [`DenseGrid::set`] without noting the unit, for a walk that marks many cells, after
    /// [`DenseGrid::forget_units`]; returns the word it set.
    #[inline(always)]
    pub fn set_words(&mut self, index: u64) -> usize {
        debug_assert!(
            index < self.key_box.bits() as u64,
            "bit {index} is beyond the grid of {} bits",
            self.key_box.bits()
        );
        // The mask keeps the word inside: `words` holds a power of two of them (`default`,
        // `reset`).
        let word = ((index >> 6) & (self.words.len() as u64 - 1)) as usize;
        // SAFETY: `word` is below the number of words.
        unsafe { *self.words.get_unchecked_mut(word) |= 1 << (index & 63) };
        word
    }

    /// Makes the union read every row of bricks until the next reset, for walks that mark
    /// with [`DenseGrid::set_words`].
    pub fn forget_units(&mut self) {
        self.units_noted = false;
    }

    /// Whether some word of `words` may hold a mark.
    #[inline(always)]
    fn may_hold(&self, words: Range<usize>) -> bool {
        (words.start / UNIT_WORDS..=(words.end - 1) / UNIT_WORDS)
            .any(|unit| self.units[unit / 64] >> (unit % 64) & 1 != 0)
    }

    /// The rows of bricks of the box (bricks of equal y and z), numbered by z, then y, for
    /// [`DenseGrid::union_rows`].
    pub fn brick_rows(&self) -> usize {
        (self.key_box.size[1] as usize / 8) * (self.key_box.size[2] as usize / 8)
    }

    /// Appends each non-empty brick of the rows of bricks `rows` (see [`DenseGrid::brick_rows`])
    /// of the union of `grids`, grids of one box, to `out`: packed as
    /// [`super::bricks::BrickSet`] packs bricks, with its cells. `scratch` holds the masks of
    /// one row of bricks at a time.
    /// Returns the cells marked in more than one grid.
    pub fn union_rows(
        grids: &[&DenseGrid],
        rows: Range<usize>,
        scratch: &mut Vec<Mask>,
        out: &mut Vec<(u64, Mask)>,
    ) -> u64 {
        #[cfg(target_arch = "x86_64")]
        if super::avx2() {
            // SAFETY: this CPU has AVX2 and POPCNT (`avx2` checks them).
            return unsafe { Self::union_rows_avx2(grids, rows, scratch, out) };
        }
        Self::union_rows_with(grids, rows, scratch, out)
    }

    /// [`DenseGrid::union_rows`] compiled for AVX2 and POPCNT.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt")]
    unsafe fn union_rows_avx2(
        grids: &[&DenseGrid],
        rows: Range<usize>,
        scratch: &mut Vec<Mask>,
        out: &mut Vec<(u64, Mask)>,
    ) -> u64 {
        Self::union_rows_with(grids, rows, scratch, out)
    }

    /// The body of [`DenseGrid::union_rows`], for the instruction sets it is compiled for.
    #[inline(always)]
    fn union_rows_with(
        grids: &[&DenseGrid],
        rows: Range<usize>,
        scratch: &mut Vec<Mask>,
        out: &mut Vec<(u64, Mask)>,
    ) -> u64 {
        let key_box = grids[0].key_box;
        let [nx, ny, _] = key_box.size.map(|s| s as usize);
        let (bricks_x, bricks_y, row_words) = (nx / 8, ny / 8, nx / 64);
        /// Words of a row taken at a time: a register of AVX2.
        const BLOCK: usize = 4;
        let mut twice = 0;
        // The grids that may hold marks in the rows at hand: those whose units say so (the
        // parts of `auto` and of the k-d methods cast rays of their own stretch of the scan,
        // which mark cells of their own stretch of the box), and those whose units do not note
        // every mark.
        let mut live: Vec<&DenseGrid> = Vec::with_capacity(grids.len());
        for row in rows {
            let (slab, by) = (row / bricks_y, row % bricks_y);
            scratch.clear();
            scratch.resize(bricks_x, [0; 8]);
            for z in 0..8 {
                // Row `(y, z)` of cells is the `nx / 64` words from `(z ny + y) nx / 64`; byte
                // `b` of its word `w` holds the cells of brick `8 w + b` in that row, which are
                // byte `y % 8` of word `z % 8` of the brick's mask: the words `w` of the eight
                // rows of the brick row, transposed as 8 x 8 bytes, are word `z` of the masks of
                // bricks `8 w .. 8 w + 8`.
                let first = ((8 * slab + z) * ny + 8 * by) * row_words;
                // (The eight rows lie one after the other.)
                let span = first..first + 8 * row_words;
                live.clear();
                let live_here =
                    |grid: &&DenseGrid| !grid.units_noted || grid.may_hold(span.clone());
                live.extend(grids.iter().copied().filter(live_here));
                if live.is_empty() {
                    continue;
                }
                for w0 in (0..row_words).step_by(BLOCK) {
                    // The words `w0 .. w0 + n` of the eight rows, united over the grids, and
                    // the cells found again; a block at a time, so that the compiler unites
                    // whole registers of words.
                    let n = BLOCK.min(row_words - w0);
                    let (mut rows, mut again) = ([[0u64; BLOCK]; 8], [[0u64; BLOCK]; 8]);
                    for grid in &live {
                        for (y, (r, a)) in rows.iter_mut().zip(&mut again).enumerate() {
                            let at = first + y * row_words + w0;
                            let mut words = [0u64; BLOCK];
                            match n == BLOCK {
                                true => words.copy_from_slice(&grid.words[at..at + BLOCK]),
                                false => words[..n].copy_from_slice(&grid.words[at..at + n]),
                            }
                            for l in 0..BLOCK {
                                a[l] |= r[l] & words[l];
                                r[l] |= words[l];
                            }
                        }
                    }
                    let mut any = [0u64; BLOCK];
                    for r in &rows {
                        for l in 0..BLOCK {
                            any[l] |= r[l];
                        }
                    }
                    if any == [0; BLOCK] {
                        continue;
                    }
                    for l in (0..n).filter(|&l| any[l] != 0) {
                        let mut cells: [u64; 8] = std::array::from_fn(|y| rows[y][l]);
                        twice += again.iter().map(|a| a[l].count_ones() as u64).sum::<u64>();
                        transpose_bytes(&mut cells);
                        let w = w0 + l;
                        for (mask, word) in scratch[8 * w..8 * w + 8].iter_mut().zip(cells) {
                            mask[z] = word;
                        }
                    }
                }
            }
            for (bx, mask) in scratch.iter().enumerate() {
                if *mask != [0; 8] {
                    let first = |axis: usize, b: usize| (key_box.min[axis] + 8 * b as i32) as u16;
                    let key = OcTreeKey::new(first(0, bx), first(1, by), first(2, slab));
                    out.push((brick_of(key), *mask));
                }
            }
        }
        twice
    }
}

/// The bytes of a [`DenseGrid`], handed to a packet walk, which marks a cell with one byte
/// store: no read of the word before, no wait for the store of a lane that marked the same
/// word. That took a tenth off the cast of the corridor scans at 0.1 m and a seventh at 0.2 m
/// (AMD Zen 3), where the box's bytes stay in the cache, and, on AMD Zen 5, a third at 0.05 m,
/// where they do not (see [`BYTE_CELLS`]).
#[cfg(target_arch = "x86_64")]
pub(super) struct ByteMarks<'a> {
    bytes: &'a mut [u8],
    mask: u64,
}

#[cfg(target_arch = "x86_64")]
impl ByteMarks<'_> {
    /// Marks the cell at bit `index` (see [`KeyBox::wrapped_index`]); as [`DenseGrid::set`], an
    /// index beyond the box marks some byte of the grid's rather than write out of bounds.
    #[inline(always)]
    pub fn set(&mut self, index: u64) {
        // SAFETY: the number of bytes is a power of two, and `mask` is it less one.
        unsafe { *self.bytes.get_unchecked_mut((index & self.mask) as usize) = 1 };
    }
}

/// Ors each 64 bytes of `bytes` into the bits of their word of `words` (byte `i` to bit `i`,
/// set where the byte is not 0), notes the word's unit in `units` where it does, and sets them
/// to 0.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn fold_bytes_avx2(bytes: &mut [u8], words: &mut [u64], units: &mut [u64]) {
    use std::arch::x86_64::*;
    let zero = _mm256_setzero_si256();
    let unit_chunks = bytes
        .chunks_mut(64 * UNIT_WORDS)
        .zip(words.chunks_mut(UNIT_WORDS));
    for (unit, (bytes, words)) in unit_chunks.enumerate() {
        let mut any = 0;
        for (chunk, word) in bytes.chunks_exact_mut(64).zip(words) {
            let [low, high] = [0, 32].map(|at| {
                // SAFETY: the chunk holds 64 bytes.
                let half = unsafe { _mm256_loadu_si256(chunk.as_ptr().add(at).cast()) };
                !(_mm256_movemask_epi8(_mm256_cmpeq_epi8(half, zero)) as u32)
            });
            if low | high != 0 {
                *word |= low as u64 | (high as u64) << 32;
                chunk.fill(0);
                any |= 1;
            }
        }
        units[unit / 64] |= any << (unit % 64);
    }
}

#[cfg(test)]
impl DenseGrid {
    /// Adds the cells of the grid to `set` (for the tests).
    pub fn or_into(&self, set: &mut super::bricks::BrickSet) {
        let (mut scratch, mut bricks) = (Vec::new(), Vec::new());
        DenseGrid::union_rows(&[self], 0..self.brick_rows(), &mut scratch, &mut bricks);
        bricks
            .iter()
            .for_each(|(brick, mask)| set.or_mask(*brick, mask));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::bricks::BrickSet;

    /// The cells of `grid`, as a brick set.
    fn fold(grid: &DenseGrid) -> BrickSet {
        let mut set = BrickSet::new();
        grid.or_into(&mut set);
        set
    }

    /// `points`, padded with copies of `origin` to a scan large enough for a grid.
    fn scan(points: &[Point3], origin: Point3) -> Vec<Point3> {
        let mut all = points.to_vec();
        all.resize(4000, origin);
        all
    }

    #[test]
    fn folds_cells_to_their_keys() {
        let solo = Team::new(1).unwrap();
        let km = KeyMath::new(0.1).unwrap();
        let points = [
            [1.0, -2.0, 0.5],
            [-0.3, 0.2, -0.1],
            [f32::NAN, 1e30, f32::INFINITY],
        ];
        let b = KeyBox::of_scan(&km, [0.0; 3], -1.0, &scan(&points, [0.0; 3]), 1, &solo).unwrap();
        assert!(b.size.iter().all(|&s| s <= 64), "{b:?}");
        assert!(b.min.iter().all(|m| m % 8 == 0) && b.size.iter().all(|s| s % 8 == 0));
        assert_eq!(b.size[0] % 64, 0);
        let mut grid = DenseGrid::default();
        grid.reset(Some(b));
        let mut expected = BrickSet::new();
        for p in &points[..2] {
            let k = km.point_to_key(*p);
            assert!(grid.mark(k.k[0], k.k[1], k.k[2]));
            expected.insert(k);
        }
        assert_eq!(fold(&grid).sorted_keys(), expected.sorted_keys());
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn byte_marks_fold_into_the_bits_and_leave_no_trace() {
        let key_box = KeyBox {
            min: [32704, 32704, 32704],
            size: [128, 64, 40],
            compact: true,
        };
        let mut grid = DenseGrid::default();
        grid.reset(Some(key_box));
        if !crate::batch::avx2() {
            assert!(grid.byte_marks().is_none(), "bytes without the packets");
            return;
        }
        // Cells marked as bytes only, as bits only, as both; at the box's first and last cells
        // and either side of a word's border.
        let bits = key_box.bits() as u64;
        let (as_bytes, as_bits) = ([0, 63, 64, 700, 701, bits - 1], [1, 64, 701, 5000]);
        let mut bytes = grid.byte_marks().expect("a small box has bytes");
        as_bytes.iter().for_each(|&i| bytes.set(i));
        as_bits.iter().for_each(|&i| grid.set(i));
        let mut expected = DenseGrid::default();
        expected.reset(Some(key_box));
        as_bytes
            .iter()
            .chain(&as_bits)
            .for_each(|&i| expected.set(i));
        grid.fold_bytes();
        assert_eq!(fold(&grid).sorted_keys(), fold(&expected).sorted_keys());
        assert!(grid.bytes.iter().all(|&b| b == 0));
        // Marks that a cast left unfolded (it unwound) are gone after the next reset.
        grid.byte_marks().expect("bytes").set(9);
        grid.reset(Some(key_box));
        grid.fold_bytes();
        assert!(fold(&grid).sorted_keys().is_empty());
        // A box that is not compact has none.
        grid.reset(Some(KeyBox {
            compact: false,
            ..key_box
        }));
        assert!(grid.byte_marks().is_none());
    }

    #[test]
    fn the_union_passes_over_units_without_marks_only() {
        // A box of many units (its rows of bricks span 256 words), few of them marked.
        let key_box = KeyBox {
            min: [32000, 32000, 32000],
            size: [512, 64, 64],
            compact: true,
        };
        let bits = key_box.bits() as u64;
        let marked = [0, 1, 4095, 4096, 70_000, 1 << 20, bits / 2 + 77, bits - 1];
        let mut expected = Vec::new();
        for &i in &marked {
            let mut one = DenseGrid::default();
            one.reset(Some(key_box));
            one.set(i);
            expected.extend(fold(&one).sorted_keys());
        }
        expected.sort_by_key(|k| k.morton());
        expected.dedup();
        assert_eq!(expected.len(), marked.len());
        // Noted marks, alone and beside a grid without any.
        let mut grid = DenseGrid::default();
        grid.reset(Some(key_box));
        marked.iter().for_each(|&i| grid.set(i));
        let mut empty = DenseGrid::default();
        empty.reset(Some(key_box));
        let unite = |grids: &[&DenseGrid]| {
            let (mut scratch, mut bricks) = (Vec::new(), Vec::new());
            let rows = 0..grids[0].brick_rows();
            DenseGrid::union_rows(grids, rows, &mut scratch, &mut bricks);
            let mut set = BrickSet::new();
            bricks.iter().for_each(|(b, m)| set.or_mask(*b, m));
            set.sorted_keys()
        };
        assert_eq!(unite(&[&grid]), expected);
        assert_eq!(unite(&[&empty, &grid]), expected);
        // Marks split over two grids, each read only where its own units note some; the cells
        // marked in both are counted.
        let mut halves = [DenseGrid::default(), DenseGrid::default()];
        halves.iter_mut().for_each(|h| h.reset(Some(key_box)));
        for (n, &i) in marked.iter().enumerate() {
            halves[n % 2].set(i);
        }
        halves[0].set(marked[1]);
        assert_eq!(unite(&[&halves[0], &halves[1]]), expected);
        let (mut scratch, mut bricks) = (Vec::new(), Vec::new());
        let rows = 0..grid.brick_rows();
        let twice =
            DenseGrid::union_rows(&[&halves[0], &halves[1]], rows, &mut scratch, &mut bricks);
        assert_eq!(twice, 1);
        // Marks in the words alone: the union reads every row after `forget_units`, and passes
        // over them all without it (the units are what it reads first).
        let mut words = DenseGrid::default();
        words.reset(Some(key_box));
        marked.iter().for_each(|&i| {
            words.set_words(i);
        });
        assert!(unite(&[&words]).is_empty());
        words.forget_units();
        assert_eq!(unite(&[&words]), expected);
        assert_eq!(unite(&[&empty, &words]), expected);
        // Folded bytes note their units.
        if crate::batch::avx2() {
            let mut folded = DenseGrid::default();
            folded.reset(Some(key_box));
            let mut bytes = folded.byte_marks().expect("a compact box has bytes");
            marked.iter().for_each(|&i| bytes.set(i));
            folded.fold_bytes();
            assert_eq!(unite(&[&folded]), expected);
        }
        // A reset forgets the marks, noted or not, whatever box comes next (it clears only the
        // noted units where the units note every mark).
        let small = KeyBox {
            size: [64, 8, 8],
            ..key_box
        };
        for grid in [&mut grid, &mut words] {
            grid.reset(Some(small));
            assert!(unite(&[grid]).is_empty());
            grid.reset(Some(key_box));
            assert!(unite(&[grid]).is_empty());
            assert!(grid.words.iter().all(|&w| w == 0));
        }
    }

    #[test]
    fn boxes_at_the_key_range_edge_wrap() {
        let solo = Team::new(1).unwrap();
        let km = KeyMath::new(1.0).unwrap();
        let origin = [-32768.0, 32767.5, 0.0];
        let points = scan(&[[-32760.0, 32760.0, 0.0]], origin);
        let b = KeyBox::of_scan(&km, origin, -1.0, &points, 1, &solo).unwrap();
        let mut grid = DenseGrid::default();
        grid.reset(Some(b));
        // One step below key 0 and one above 65535 wrap, as the scalar walk's keys do.
        let s = b.strides();
        let below = b.wrapped_index(0, 65535, 32768).unwrap() - s[0] as u64;
        grid.set(below);
        assert!(fold(&grid).contains(OcTreeKey::new(65535, 65535, 32768)));
    }

    #[test]
    fn grids_unite_in_any_split_of_rows() {
        let solo = Team::new(1).unwrap();
        let km = KeyMath::new(0.1).unwrap();
        let points = scan(&[[3.0, -2.0, 1.5], [-2.5, 2.0, -1.0]], [0.0; 3]);
        let b = KeyBox::of_scan(&km, [0.0; 3], -1.0, &points, 3, &solo).unwrap();
        let mut grids: [DenseGrid; 3] = Default::default();
        grids.iter_mut().for_each(|g| g.reset(Some(b)));
        let mut x: u64 = 99;
        // How many grids hold each key.
        let mut holders = std::collections::HashMap::new();
        // Fewer keys under Miri (scripts/sanitizers.sh).
        let n = if cfg!(miri) { 300 } else { 6000 };
        for i in 0..n {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let k = [0, 1, 2]
                .map(|a| (b.min[a] + ((x >> (16 * a + 8)) as u32 % b.size[a]) as i32) as u16);
            let key = OcTreeKey::new(k[0], k[1], k[2]);
            let mut held = 0;
            // Key i goes to grids 0, 1, 2, {0, 1}, {1, 2} and {0, 2} in turn, a fifth to all.
            for (g, grid) in grids.iter_mut().enumerate() {
                if [1, 2, 4, 3, 6, 5][i % 6] & (1 << g) != 0 || x % 5 == 0 {
                    assert!(grid.mark(k[0], k[1], k[2]));
                    held |= 1 << g;
                }
            }
            *holders.entry(key).or_insert(0) |= held;
        }
        let both = holders
            .values()
            .filter(|h: &&u32| h.count_ones() > 1)
            .count();
        let mut all = BrickSet::new();
        holders.keys().for_each(|&k| {
            all.insert(k);
        });
        let [one, two, three] = &grids;
        let rows = one.brick_rows();
        let mut scratch = Vec::new();
        // Under Miri one split of the rows.
        let splits = if cfg!(miri) {
            vec![5]
        } else {
            vec![1, 2, 5, rows]
        };
        for pieces in splits {
            let (mut bricks, mut twice) = (Vec::new(), 0);
            for p in 0..pieces {
                let range = rows * p / pieces..rows * (p + 1) / pieces;
                twice +=
                    DenseGrid::union_rows(&[one, two, three], range, &mut scratch, &mut bricks);
            }
            assert_eq!(twice, both as u64, "{pieces} pieces");
            let mut set = BrickSet::new();
            bricks
                .iter()
                .for_each(|(brick, mask)| set.or_mask(*brick, mask));
            assert_eq!(set.len(), all.len());
            assert_eq!(set.bricks().len(), bricks.len(), "each brick once");
            assert_eq!(set.sorted_keys(), all.sorted_keys());
        }
    }

    #[test]
    fn bounds_skip_non_finite_and_far_coordinates_on_every_path() {
        let reach = 1000.0;
        let values = [
            0.5,
            -3.25,
            f32::NAN,
            f32::INFINITY,
            -2000.0,
            999.0,
            -0.0,
            7.75,
        ];
        for n in 0..14 {
            let points: Vec<Point3> = (0..n)
                .map(|i| std::array::from_fn(|a| values[(3 * i + a * 5 + n) % values.len()]))
                .collect();
            let origin = [1.0, -1.0, 0.25];
            let expected = bounds_scalar(origin, &points, reach);
            for p in &points {
                for a in 0..3 {
                    if p[a].abs() < reach {
                        assert!(expected[0][a] <= p[a] && p[a] <= expected[1][a]);
                    }
                }
            }
            assert_eq!(bounds(origin, &points, reach), expected, "{n} points");
        }
    }

    #[test]
    fn bytes_transpose() {
        let mut x: u64 = 5;
        for _ in 0..100 {
            let rows: [u64; 8] = std::array::from_fn(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                x
            });
            let mut t = rows;
            transpose_bytes(&mut t);
            for (y, row) in rows.iter().enumerate() {
                for (b, column) in t.iter().enumerate() {
                    assert_eq!((row >> (8 * b)) & 0xFF, (column >> (8 * y)) & 0xFF);
                }
            }
        }
    }

    #[test]
    fn boxes_are_compact_where_their_rays_cross_many_cells() {
        let solo = Team::new(1).unwrap();
        let km = KeyMath::new(0.1).unwrap();
        let of = |points: &[Point3], parts| {
            KeyBox::of_scan(&km, [0.0; 3], -1.0, points, parts, &solo).expect("a box")
        };
        // 4000 rays to points `far` apart (each end in turn).
        let rays = |far: f32| {
            (0..4000)
                .map(|i| {
                    let s = if i % 2 == 0 { far } else { -far };
                    [s, -s, s]
                })
                .collect::<Vec<Point3>>()
        };
        // About 37 thousand cells; 4000 rays of 30 cells, of one part or two; of 100 parts, 40
        // rays each.
        let near = rays(1.0);
        assert!(of(&near, 1).compact && of(&near, 2).compact);
        assert!(!of(&near, 100).compact);
        // (The rest takes minutes under Miri, which the unsafe code above does not need.)
        let far = rays(6.0);
        if !cfg!(miri) {
            // About 2.1 million cells: 4000 rays of 181 cells cross enough of them for one
            // part, not for two; 2 such rays among 3998 points at the origin not even for one.
            assert!(of(&far, 1).compact && !of(&far, 2).compact);
            let mut short = vec![[0.0f32; 3]; 4000];
            (short[0], short[1]) = (far[0], far[1]);
            assert!(!of(&short, 1).compact);
            // About 4.4 million cells for 300 thousand rays of 211 cells: bytes for 4 parts,
            // not for 16, whose byte grids would hold more than [`ALL_BYTE_CELLS`] together.
            let wide: Vec<Point3> = (0..300_000)
                .map(|i| {
                    if i % 2 == 0 {
                        [7.0, -7.0, 7.0]
                    } else {
                        [-7.0, 7.0, -7.0]
                    }
                })
                .collect();
            assert!(of(&wide, 4).compact && !of(&wide, 16).compact);
        }
        // Each ray crosses its key distance and its end cell; a maxrange cuts it, and points
        // beyond the key range count their cell alone.
        let reach = 3276.8;
        let cells =
            |maxrange, points: &[Point3]| cells_to_cross(&km, [0.0; 3], maxrange, points, reach);
        assert!((cells(-1.0, &far[..2]) - 2.0 * 181.0).abs() < 1e-3);
        let cut = 180.0 * 6.0 / (108.0f64).sqrt() + 1.0;
        assert!((cells(6.0, &far[..2]) - 2.0 * cut).abs() < 1e-3);
        assert_eq!(cells(-1.0, &[[f32::NAN, 0.0, 0.0], [1e6, 0.0, 0.0]]), 2.0);
    }

    #[test]
    fn large_boxes_are_refused() {
        let solo = Team::new(1).unwrap();
        let km = KeyMath::new(0.01).unwrap();
        assert!(KeyBox::of_scan(
            &km,
            [0.0; 3],
            -1.0,
            &scan(&[[100.0; 3]], [0.0; 3]),
            1,
            &solo
        )
        .is_none());
        let many = vec![[100.0, 100.0, 100.0]; 10_000];
        assert!(KeyBox::of_scan(&km, [0.0; 3], 1.0, &many, 1, &solo).is_some());
        assert!(KeyBox::of_scan(&km, [0.0; 3], 1.0, &many, 256, &solo).is_none());
    }
}
