//! One thread's share of a batch: its own free and occupied sets, filled without locks.

use std::time::Instant;

use super::bricks::{BrickSet, BrickWriter, Mask};
use super::cast::{Caster, KeySink, Outcome};
use super::grid::{DenseGrid, KeyBox};
#[cfg(target_arch = "x86_64")]
use super::packet::{Packets, BATCH, LANES};
use crate::key::{OcTreeKey, Point3};

/// Counts of one thread's casting.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Counts {
    pub rays: u64,
    pub clipped: u64,
    pub traversed: u64,
    pub nonfinite: u64,
    pub out_of_range: u64,
}

impl Counts {
    /// Records how one point was treated.
    #[inline]
    pub fn record(&mut self, outcome: Outcome) {
        match outcome {
            Outcome::Ray => self.rays += 1,
            Outcome::Clipped { out_of_range } => {
                self.rays += 1;
                self.clipped += 1;
                self.out_of_range += out_of_range as u64;
            }
            Outcome::NonFinite => self.nonfinite += 1,
            Outcome::OutOfRange => self.out_of_range += 1,
            Outcome::Nothing => {}
        }
    }

    /// Adds `other` to these counts.
    pub fn add(&mut self, other: &Counts) {
        self.rays += other.rays;
        self.clipped += other.clipped;
        self.traversed += other.traversed;
        self.nonfinite += other.nonfinite;
        self.out_of_range += other.out_of_range;
    }
}

/// The sets and scratch space of one thread, kept between scans.
#[derive(Debug, Default)]
pub(super) struct Part {
    pub free: BrickSet,
    pub occupied: BrickSet,
    pub ray: Vec<OcTreeKey>,
    /// The free cells inside the scan's key box, when it has a grid; the merge takes them from
    /// there. `free` then holds only the cells outside the box.
    pub grid: DenseGrid,
    /// The end cells of the rays cast in packets into a compact box (see
    /// [`KeyBox::compact`]), a grid of the same box, added to `occupied` after the cast.
    ends: DenseGrid,
    /// Scratch space for moving `ends` into `occupied`: one row of bricks, and the bricks.
    brick_row: Vec<Mask>,
    end_bricks: Vec<(u64, Mask)>,
    pub counts: Counts,
    pub seconds: f64,
}

/// Inserts the keys of a cast into a part's own sets: free cells inside the scan's grid (where
/// it has one) into the grid, the others into the free brick set.
struct PartSink<'a> {
    grid: Option<&'a mut DenseGrid>,
    free: BrickWriter<'a>,
    occupied: BrickWriter<'a>,
    traversed: u64,
}

impl KeySink for PartSink<'_> {
    #[inline(always)]
    fn free(&mut self, key: OcTreeKey) {
        let [x, y, z] = key.k;
        self.free_xyz(x, y, z);
    }

    #[inline(always)]
    fn free_xyz(&mut self, x: u16, y: u16, z: u16) {
        self.traversed += 1;
        if let Some(grid) = &mut self.grid {
            if grid.mark(x, y, z) {
                return;
            }
        }
        self.free.insert(x, y, z);
    }

    #[inline(always)]
    fn occupied(&mut self, key: OcTreeKey) {
        self.occupied.insert(key.k[0], key.k[1], key.k[2]);
    }
}

impl Part {
    /// Empties the sets and counts, and makes the grid cover the scan's `key_box` (no box where
    /// the scan casts no ray into grids).
    pub fn start(&mut self, key_box: Option<KeyBox>) {
        self.free.clear();
        self.occupied.clear();
        self.counts = Counts::default();
        self.seconds = 0.0;
        self.grid.reset(key_box);
        self.ends.reset(key_box.filter(|b| b.compact));
    }

    /// Casts the points of `runs` into the part's sets, emptied and with the grid over `key_box`
    /// first.
    pub fn batch<'a>(
        &mut self,
        caster: &Caster,
        key_box: Option<KeyBox>,
        runs: impl Iterator<Item = &'a [Point3]>,
    ) {
        self.start(key_box);
        self.add(caster, runs);
    }

    /// Casts the points of `runs` (runs of a scan, in any order) into the part's sets, adding to
    /// what they hold: plain rays in packets where the CPU has them, every other point one at a
    /// time; free cells inside the grid's box (where it covers one) into the grid. Runs come as
    /// slices, so that the packets take whole batches of a long run where it lies, and copy
    /// only the points of short runs (the auto method's thread claimed points one by one through
    /// an iterator until December 2026: 6 % more instructions in the cast of the corridor scans at
    /// 0.2 m on two threads, callgrind).
    pub fn add<'a>(&mut self, caster: &Caster, mut runs: impl Iterator<Item = &'a [Point3]>) {
        let start = Instant::now();
        let mut sink = PartSink {
            grid: self.grid.key_box().is_some().then_some(&mut self.grid),
            free: BrickWriter::new(&mut self.free),
            occupied: BrickWriter::new(&mut self.occupied),
            traversed: 0,
        };
        let mut counts = Counts::default();
        let ray = &mut self.ray;
        let mut scalar = |p: Point3, sink: &mut PartSink, counts: &mut Counts| {
            counts.record(caster.cast(p, ray, sink));
        };
        #[cfg(target_arch = "x86_64")]
        if let Some(packets) = sink
            .grid
            .as_deref()
            .and_then(|grid| Packets::new(caster, grid))
        {
            let mut ends = self.ends.key_box().is_some().then_some(&mut self.ends);
            let mut batch = [[0.0; 3]; BATCH * LANES];
            let mut cast_batch = |batch: &[Point3], sink: &mut PartSink, counts: &mut Counts| {
                let grid = sink
                    .grid
                    .as_deref_mut()
                    .expect("packets cast into the grid");
                let cast = match ends.as_deref_mut() {
                    Some(ends) => packets.cast(batch, grid, ends),
                    None => packets.cast(batch, grid, &mut sink.occupied),
                };
                sink.traversed += cast.cells;
                counts.rays += cast.rays as u64;
                let mut left = cast.left;
                while left != 0 {
                    scalar(batch[left.trailing_zeros() as usize], sink, counts);
                    left &= left - 1;
                }
            };
            let mut filled = 0;
            for mut run in runs.by_ref() {
                while !run.is_empty() {
                    if filled == 0 && run.len() >= batch.len() {
                        // Whole batches straight from the run.
                        let (whole, rest) = run.split_at(run.len() / batch.len() * batch.len());
                        for points in whole.chunks_exact(batch.len()) {
                            cast_batch(points, &mut sink, &mut counts);
                        }
                        run = rest;
                        continue;
                    }
                    let n = (batch.len() - filled).min(run.len());
                    batch[filled..filled + n].copy_from_slice(&run[..n]);
                    (filled, run) = (filled + n, &run[n..]);
                    if filled == batch.len() {
                        filled = 0;
                        cast_batch(&batch, &mut sink, &mut counts);
                    }
                }
            }
            let (packed, rest) = batch[..filled].split_at(filled / LANES * LANES);
            cast_batch(packed, &mut sink, &mut counts);
            rest.iter().for_each(|&p| scalar(p, &mut sink, &mut counts));
        }
        // Every point without packets (none is left after them).
        runs.flatten()
            .for_each(|&p| scalar(p, &mut sink, &mut counts));
        counts.traversed = sink.traversed;
        drop(sink);
        self.grid.fold_bytes();
        if self.ends.key_box().is_some() {
            let (rows, bricks) = (&mut self.brick_row, &mut self.end_bricks);
            bricks.clear();
            DenseGrid::union_rows(&[&self.ends], 0..self.ends.brick_rows(), rows, bricks);
            for (brick, mask) in bricks.iter() {
                self.occupied.or_mask(*brick, mask);
            }
        }
        self.counts.add(&counts);
        self.seconds += start.elapsed().as_secs_f64();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::team::Team;
    use crate::key::KeyMath;

    /// The sorted free and occupied keys and the counts of `points` cast into one part, with
    /// its grid over `key_box`.
    fn cast(
        caster: &Caster,
        key_box: Option<KeyBox>,
        points: &[Point3],
    ) -> (Vec<OcTreeKey>, Vec<OcTreeKey>, Counts) {
        let mut part = Part::default();
        part.batch(caster, key_box, std::iter::once(points));
        let mut free = part.free.clone();
        part.grid.or_into(&mut free);
        (free.sorted_keys(), part.occupied.sorted_keys(), part.counts)
    }

    #[test]
    fn packets_cast_what_the_scalar_walk_casts() {
        let mut x: u64 = 7;
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut grids = 0;
        for (res, origin) in [
            (0.05, [0.3, -0.2, 1.0]),
            (0.1, [0.0, 0.0, 0.0]),
            (0.37, [-2.22, 1.11, 0.37]),
            (1.0, [-32767.5, 32767.0, 3.0]),
        ] {
            let keys = KeyMath::new(res).unwrap();
            let scale = (res * 60.0) as f32;
            let mut points = Vec::new();
            // Enough points for the key box to come from a sample, which misses the far points.
            for i in 0..5000 {
                let mut p = [0, 1, 2].map(|a| origin[a] + (next() * 2.0 - 1.0) * scale);
                match i % 16 {
                    // On cell borders, in the origin's cell, a hair from the origin, not finite,
                    // out of range.
                    0..=3 => p = p.map(|c| (c / res as f32).round() * res as f32),
                    4 => p = [origin[0] + 1e-3 * next(), origin[1], origin[2]],
                    5 => p = [origin[0] - 1e-30, origin[1] - 1e-30, origin[2]],
                    6 => p[1] = [f32::NAN, f32::INFINITY, 1e9][(next() * 3.0) as usize % 3],
                    _ => {}
                }
                if i % 1000 == 700 {
                    p = [0, 1, 2].map(|a| origin[a] + (next() * 2.0 - 1.0) * 3.0 * scale);
                    p[i / 1000 % 3] = origin[i / 1000 % 3] + 2.5 * scale;
                }
                points.push(p);
            }
            for maxrange in [-1.0, scale as f64 * 0.7] {
                let caster = Caster {
                    keys,
                    origin,
                    key_origin: keys.point_to_key_checked(origin).unwrap(),
                    maxrange,
                    limit: None,
                };
                let scalar = cast(&caster, None, &points);
                let team = Team::new(1 + grids as usize % 3).unwrap();
                let key_box = KeyBox::of_scan(&keys, origin, maxrange, &points, 1, &team);
                let solo =
                    KeyBox::of_scan(&keys, origin, maxrange, &points, 1, &Team::new(1).unwrap());
                assert_eq!(key_box, solo, "the same box on any team");
                grids += key_box.is_some() as u32;
                if let (Some(key_box), true) = (key_box, maxrange < 0.0) {
                    let far = points.iter().skip(700).step_by(1000);
                    let outside = far.filter(|&&p| {
                        let [x, y, z] = keys.point_to_key(p).k;
                        key_box.wrapped_index(x, y, z).is_none()
                    });
                    assert_eq!(outside.count(), 5, "res {res}: far points outside the box");
                }
                assert_eq!(
                    cast(&caster, key_box, &points),
                    scalar,
                    "res {res} maxrange {maxrange}"
                );
            }
        }
        assert_eq!(grids, 8);
    }
}
