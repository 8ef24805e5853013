//! A dense bit grid over the key box of one scan, for the free cells of the rays cast in packets.
//!
//! All cells of a ray lie in the key box spanned by its two end cells, give or take one cell of
//! overshoot per axis where the end point sits on a cell border (see [`crate::ray::step_budget`]),
//! so the box of a scan's origin and end points, with a margin, holds every free cell of the
//! scan (the packets check each end point against the box, so that the box could be any box).
//! Where that box is small enough, a cell is one bit at `x + nx (y + ny z)`: a ray steps by
//! a fixed stride per axis, and marking a cell is one bit-or, with no lookup at all. After
//! casting, the grid is folded into the part's [`BrickSet`], brick by brick.

use rayon::prelude::*;

use super::bricks::{brick_of, BrickSet, Mask};
use crate::key::{KeyMath, OcTreeKey, Point3, TREE_MAX_VAL};

/// Cells of margin around the end points' key box (one would do).
pub(super) const MARGIN: i32 = 2;

/// The most bits one grid may have (16 MiB).
const MAX_BITS: u64 = 1 << 27;

/// Bits a grid may have per point of the scan, so that clearing and folding it stay small next
/// to casting.
const BITS_PER_POINT: u64 = 2048;

/// A box of keys, aligned to bricks: its first key and its size, multiples of 8 (of 64 along x,
/// so that rows along x are whole words). Its keys may extend a margin beyond `0..65536`; they
/// wrap as `u16` keys do.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct KeyBox {
    pub min: [i32; 3],
    pub size: [u32; 3],
}

impl KeyBox {
    /// The box for the rays from `origin` to the finite `points` (within `maxrange`, when it is
    /// not negative), or `None` when its grid would be larger than `parts` grids may be. With
    /// several parts, the points are scanned in parallel on the current rayon pool.
    pub fn of_scan(
        keys: &KeyMath,
        origin: Point3,
        maxrange: f64,
        points: &[Point3],
        parts: usize,
    ) -> Option<KeyBox> {
        // Points beyond the key range cast no packet rays; leave them out.
        let reach = ((TREE_MAX_VAL + 1) as f64 * keys.resolution()) as f32;
        let [lo, hi] = if parts > 1 {
            points
                .par_chunks(1 << 14)
                .map(|chunk| bounds(origin, chunk, reach))
                .reduce(
                    || [origin; 2],
                    |[l0, h0], [l1, h1]| {
                        let pick = |a: Point3, b: Point3, f: fn(f32, f32) -> f32| {
                            [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2])]
                        };
                        [pick(l0, l1, f32::min), pick(h0, h1, f32::max)]
                    },
                )
        } else {
            bounds(origin, points, reach)
        };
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
        (bits <= limit).then_some(KeyBox { min, size })
    }

    /// The bit of each axis' unit step: `[1, nx, nx ny]`.
    pub fn strides(&self) -> [i64; 3] {
        let [nx, ny, _] = self.size.map(|s| s as i64);
        [1, nx, nx * ny]
    }

    /// The bit of `key`, which must lie in the box.
    pub fn index(&self, key: OcTreeKey) -> u64 {
        let s = self.strides();
        (0..3)
            .map(|i| (key.k[i] as i64 - self.min[i] as i64) * s[i])
            .sum::<i64>() as u64
    }

    fn bits(&self) -> usize {
        self.size.iter().map(|&s| s as usize).product()
    }
}

/// The smallest and largest coordinates of `origin` and `points` of magnitude below `reach` (so
/// neither NaN nor infinite), per axis. A coordinate counts even where another of its point
/// does not; that only widens the box.
fn bounds(origin: Point3, points: &[Point3], reach: f32) -> [Point3; 2] {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: this CPU has AVX2.
        return unsafe { super::packet::bounds(origin, points, reach) };
    }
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

/// The bit grid of one [`KeyBox`].
#[derive(Clone, Debug, Default)]
pub(super) struct DenseGrid {
    key_box: KeyBox,
    words: Vec<u64>,
}

impl DenseGrid {
    /// Empties the grid and makes it cover `key_box`, keeping the memory.
    pub fn reset(&mut self, key_box: KeyBox) {
        self.key_box = key_box;
        self.words.clear();
        self.words.resize(key_box.bits() / 64, 0);
    }

    /// The box the grid covers.
    pub fn key_box(&self) -> &KeyBox {
        &self.key_box
    }

    /// Marks the cell at bit `index` (see [`KeyBox::index`]); an index beyond the grid, which no
    /// ray of the box reaches, is ignored.
    #[inline(always)]
    pub fn set(&mut self, index: u64) {
        if let Some(word) = self.words.get_mut((index >> 6) as usize) {
            *word |= 1 << (index & 63);
        }
    }

    /// Adds the marked cells to `set`, brick by brick.
    pub fn fold_into(&self, set: &mut BrickSet) {
        for slab in 0..self.key_box.size[2] as usize / 8 {
            self.for_each_brick(slab, |brick, mask| set.or_mask(brick, mask));
        }
    }

    /// The non-empty bricks of the grid (packed as [`BrickSet`] packs them) with their cells,
    /// appended to `out`; slabs of bricks in parallel on the current rayon pool when `parallel`.
    pub fn bricks_into(&self, parallel: bool, out: &mut Vec<(u64, Mask)>) {
        let slabs = self.key_box.size[2] as usize / 8;
        if parallel {
            let found: Vec<Vec<(u64, Mask)>> = (0..slabs)
                .into_par_iter()
                .map(|slab| {
                    let mut bricks = Vec::new();
                    self.for_each_brick(slab, |brick, mask| bricks.push((brick, *mask)));
                    bricks
                })
                .collect();
            found.into_iter().for_each(|bricks| out.extend(bricks));
        } else {
            for slab in 0..slabs {
                self.for_each_brick(slab, |brick, mask| out.push((brick, *mask)));
            }
        }
    }

    /// Adds the cells of `others` (grids of the same box) to this grid, word ranges in parallel
    /// when `parallel`; returns the cells marked in more than one grid.
    pub fn absorb(&mut self, others: &[&DenseGrid], parallel: bool) -> u64 {
        const RANGE: usize = 1 << 12;
        let union = |(r, words): (usize, &mut [u64])| {
            let mut twice = 0;
            for (w, word) in words.iter_mut().enumerate() {
                let (mut seen, mut again) = (*word, 0);
                for other in others {
                    let o = other.words[r * RANGE + w];
                    again |= seen & o;
                    seen |= o;
                }
                *word = seen;
                twice += again.count_ones() as u64;
            }
            twice
        };
        if parallel {
            self.words
                .par_chunks_mut(RANGE)
                .enumerate()
                .map(union)
                .sum()
        } else {
            self.words.chunks_mut(RANGE).enumerate().map(union).sum()
        }
    }

    /// Hands each non-empty brick of the slab of bricks `slab` (bricks `8 slab .. 8 slab + 8`
    /// along z) to `visit`, packed as [`BrickSet`] packs bricks, with its cells.
    fn for_each_brick(&self, slab: usize, mut visit: impl FnMut(u64, &Mask)) {
        let [nx, ny, _] = self.key_box.size.map(|s| s as usize);
        // Row `(y, z)` is the `nx / 64` words from `(z ny + y) nx / 64`; byte `b` of its word `w`
        // holds the cells of brick `8 w + b` in that row, which are word `z % 8`, byte `y % 8`
        // of the brick's mask.
        let row_words = nx / 64;
        let mut masks: Vec<Mask> = vec![[0; 8]; nx / 8];
        for by in 0..ny / 8 {
            for z in 0..8 {
                for y in 0..8 {
                    let row = ((8 * slab + z) * ny + 8 * by + y) * row_words;
                    for (w, &word) in self.words[row..row + row_words].iter().enumerate() {
                        if word == 0 {
                            continue;
                        }
                        for (b, mask) in masks[8 * w..8 * w + 8].iter_mut().enumerate() {
                            mask[z] |= ((word >> (8 * b)) & 0xFF) << (8 * y);
                        }
                    }
                }
            }
            for (bx, mask) in masks.iter_mut().enumerate() {
                if *mask != [0; 8] {
                    let brick = [bx, by, slab].map(|b| b as i32);
                    let first = |i: usize| (self.key_box.min[i] + 8 * brick[i]) as u16;
                    visit(brick_of(OcTreeKey::new(first(0), first(1), first(2))), mask);
                    *mask = [0; 8];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `points`, padded with copies of `origin` to a scan large enough for a grid.
    fn scan(points: &[Point3], origin: Point3) -> Vec<Point3> {
        let mut all = points.to_vec();
        all.resize(4000, origin);
        all
    }

    #[test]
    fn folds_cells_to_their_keys() {
        let km = KeyMath::new(0.1).unwrap();
        let points = [
            [1.0, -2.0, 0.5],
            [-0.3, 0.2, -0.1],
            [f32::NAN, 1e30, f32::INFINITY],
        ];
        let b = KeyBox::of_scan(&km, [0.0; 3], -1.0, &scan(&points, [0.0; 3]), 1).unwrap();
        assert!(b.size.iter().all(|&s| s <= 64), "{b:?}");
        assert!(b.min.iter().all(|m| m % 8 == 0) && b.size.iter().all(|s| s % 8 == 0));
        assert_eq!(b.size[0] % 64, 0);
        let mut grid = DenseGrid::default();
        grid.reset(b);
        let mut expected = BrickSet::new();
        for p in &points[..2] {
            let k = km.point_to_key(*p);
            grid.set(b.index(k));
            expected.insert(k);
        }
        let mut set = BrickSet::new();
        grid.fold_into(&mut set);
        let (mut order, mut a, mut e) = (Vec::new(), Vec::new(), Vec::new());
        set.sorted_keys_into(None, &mut order, &mut a);
        expected.sorted_keys_into(None, &mut order, &mut e);
        assert_eq!(a, e);
    }

    #[test]
    fn boxes_at_the_key_range_edge_wrap() {
        let km = KeyMath::new(1.0).unwrap();
        let origin = [-32768.0, 32767.5, 0.0];
        let points = scan(&[[-32760.0, 32760.0, 0.0]], origin);
        let b = KeyBox::of_scan(&km, origin, -1.0, &points, 1).unwrap();
        let mut grid = DenseGrid::default();
        grid.reset(b);
        let mut set = BrickSet::new();
        // One step below key 0 and one above 65535 wrap, as the scalar walk's keys do.
        let s = b.strides();
        let below = (b.index(OcTreeKey::new(0, 65535, 32768)) as i64 - s[0]) as u64;
        grid.set(below);
        grid.fold_into(&mut set);
        assert!(set.contains(OcTreeKey::new(65535, 65535, 32768)));
    }

    #[test]
    fn large_boxes_are_refused() {
        let km = KeyMath::new(0.01).unwrap();
        assert!(KeyBox::of_scan(&km, [0.0; 3], -1.0, &scan(&[[100.0; 3]], [0.0; 3]), 1).is_none());
        let many = vec![[100.0, 100.0, 100.0]; 10_000];
        assert!(KeyBox::of_scan(&km, [0.0; 3], 1.0, &many, 1).is_some());
        assert!(KeyBox::of_scan(&km, [0.0; 3], 1.0, &many, 256).is_none());
    }
}
