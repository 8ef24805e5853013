//! One thread's share of a batch: its own free and occupied sets, filled without locks.

use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;

use super::bricks::{BrickSet, BrickWriter};
use super::cast::{Caster, KeySink, Outcome};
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
    pub counts: Counts,
    pub seconds: f64,
}

/// Inserts the keys of a cast into a part's own sets.
struct PartSink<'a> {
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
        self.free.insert(x, y, z);
    }

    #[inline(always)]
    fn occupied(&mut self, key: OcTreeKey) {
        self.occupied.insert(key.k[0], key.k[1], key.k[2]);
    }
}

impl Part {
    /// Empties the sets and counts.
    pub fn clear(&mut self) {
        self.free.clear();
        self.occupied.clear();
        self.counts = Counts::default();
        self.seconds = 0.0;
    }

    /// Clears the part, then casts `points` into its sets.
    pub fn batch(&mut self, caster: &Caster, points: impl Iterator<Item = Point3>) {
        self.clear();
        self.add(caster, points);
    }

    /// Casts `points` into the part's sets, adding to what they hold.
    pub fn add(&mut self, caster: &Caster, points: impl Iterator<Item = Point3>) {
        let start = Instant::now();
        let mut sink = PartSink {
            free: BrickWriter::new(&mut self.free),
            occupied: BrickWriter::new(&mut self.occupied),
            traversed: 0,
        };
        let mut counts = Counts::default();
        for p in points {
            counts.record(caster.cast(p, &mut self.ray, &mut sink));
        }
        counts.traversed = sink.traversed;
        self.counts.add(&counts);
        self.seconds += start.elapsed().as_secs_f64();
    }
}

/// Points per run that `auto` hands to a thread at a time.
const RUN: usize = 1024;

/// Casts `points` into `parts` on the current rayon pool: short contiguous runs of the scan, each
/// taken by whichever thread is free (work stealing) and cast into that thread's own part.
pub(super) fn batch_stealing(caster: &Caster, points: &[Point3], parts: &mut [Part]) {
    parts.iter_mut().for_each(Part::clear);
    // Each worker only ever locks its own part, so the locks are never contended.
    let parts: Vec<Mutex<&mut Part>> = parts.iter_mut().map(Mutex::new).collect();
    points.par_chunks(RUN).for_each(|run| {
        let t = rayon::current_thread_index().unwrap_or(0) % parts.len();
        let mut part = parts[t].lock().expect("part lock");
        part.add(caster, run.iter().copied());
    });
}
