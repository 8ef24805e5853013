//! The reference method: every ray on one thread, keys into two sets.

use super::cast::{Caster, KeySink, Outcome};
use super::{BatchStats, BrickSet, Scratch};
use crate::key::OcTreeKey;

/// Collects keys into the free and occupied sets and counts traversed cells.
struct SetSink<'a> {
    free: &'a mut BrickSet,
    occupied: &'a mut BrickSet,
    traversed: u64,
}

impl KeySink for SetSink<'_> {
    #[inline(always)]
    fn free(&mut self, key: OcTreeKey) {
        self.traversed += 1;
        self.free.insert(key);
    }

    #[inline(always)]
    fn occupied(&mut self, key: OcTreeKey) {
        self.occupied.insert(key);
    }
}

/// Casts every point of `scratch.points` in order into `scratch.free` and `scratch.occupied`.
pub(super) fn batch(caster: &Caster, scratch: &mut Scratch, stats: &mut BatchStats) {
    scratch.free.clear();
    scratch.occupied.clear();
    let mut sink = SetSink {
        free: &mut scratch.free,
        occupied: &mut scratch.occupied,
        traversed: 0,
    };
    for &p in &scratch.points {
        match caster.cast(p, &mut scratch.ray, &mut sink) {
            Outcome::Ray => stats.rays += 1,
            Outcome::Clipped => {
                stats.rays += 1;
                stats.clipped_rays += 1;
            }
            Outcome::Nothing => {}
        }
    }
    stats.traversed_cells = sink.traversed;
}
