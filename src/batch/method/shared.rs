//! `shared`, OctoMap's own OpenMP scheme and the paper's baseline: rays cast in parallel, every
//! ray's keys inserted into one shared free set and one shared occupied set, each behind its lock
//! (the two critical sections of `computeUpdate` under `_OPENMP`).

use std::sync::Mutex;
use std::time::Instant;

use crate::batch::cast::{Caster, KeySink};
use crate::batch::part::{Counts, Part};
use crate::batch::team::Team;
use crate::key::{OcTreeKey, Point3};

/// Collects one ray's keys (OctoMap's per-thread `KeyRay`).
#[derive(Default)]
struct RayKeys {
    free: Vec<OcTreeKey>,
    occupied: Option<OcTreeKey>,
}

impl KeySink for RayKeys {
    #[inline]
    fn free(&mut self, key: OcTreeKey) {
        self.free.push(key);
    }

    #[inline]
    fn occupied(&mut self, key: OcTreeKey) {
        self.occupied = Some(key);
    }
}

/// Casts `points` on `team` into `part`'s sets, shared behind two locks. Each member takes one
/// contiguous block of the points, as OpenMP's `parallel for` does by default. The shared sets
/// have no grid.
pub(super) fn batch(caster: &Caster, points: &[Point3], part: &mut Part, team: &Team) {
    let start = Instant::now();
    part.start(None);
    let free = Mutex::new(std::mem::take(&mut part.free));
    let occupied = Mutex::new(std::mem::take(&mut part.occupied));
    let total = Mutex::new(Counts::default());
    let members = team.threads();
    team.run(&|m| {
        let (mut keys, mut scratch, mut counts) =
            (RayKeys::default(), Vec::new(), Counts::default());
        let block = points.len() * m / members..points.len() * (m + 1) / members;
        for &p in &points[block] {
            keys.free.clear();
            keys.occupied = None;
            counts.record(caster.cast(p, &mut scratch, &mut keys));
            counts.traversed += keys.free.len() as u64;
            if !keys.free.is_empty() {
                let mut set = free.lock().expect("free set lock");
                for &k in &keys.free {
                    set.insert(k);
                }
            }
            if let Some(k) = keys.occupied {
                occupied.lock().expect("occupied set lock").insert(k);
            }
        }
        total.lock().expect("counts lock").add(&counts);
    });
    part.free = free.into_inner().expect("free set lock");
    part.occupied = occupied.into_inner().expect("occupied set lock");
    part.counts = total.into_inner().expect("counts lock");
    part.seconds = start.elapsed().as_secs_f64();
}
