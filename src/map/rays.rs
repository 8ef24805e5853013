//! OctoMap's ray-by-ray inserts, `insertRay` and 1.9's `insertPointCloudRays`: each ray's free
//! cells, then its end cell, through `updateNode` one key at a time, with the result of OctoMap's
//! order of updates (the tree and change detection bit for bit).
//!
//! `insertPointCloudRays` does not walk the tree in ray order. An update's effect depends only on
//! the state of its own cell, which pruning and expansion preserve (see `update.rs`), so any order
//! that keeps each cell's own updates in ray order gives the same cells; and a walker that
//! finalizes a node (prunes it, or sets it to its largest child) when it leaves it for good gives
//! the same inner nodes. So the updates of a chunk of rays are stable-sorted by Morton code (a
//! radix sort: each cell's updates stay in ray order) and applied in one walk in the map's batch
//! mode, each cell and each inner node visited once per chunk instead of once per ray through it.
//! Where the map may hold a `-0.0` (whose sign in the inner nodes only OctoMap's own order of
//! operations reproduces), the updates go key by key in ray order.

use super::data::WalkOp;
use super::store::Store;
use super::update::{Mode, Walker};
use super::Map;
use crate::key::{OcTreeKey, Point3};
use crate::ray::{compute_ray_keys, norm, normalized, sub};

impl Map {
    /// OctoMap's `insertRay(origin, end, maxrange, lazy_eval)`: the cells from `origin` to `end`
    /// updated as free, then `end`'s cell as occupied. With `maxrange > 0` a longer ray is cut
    /// there, in OctoMap's `f32` arithmetic, and only its free cells are updated. False (nothing
    /// changed) when an end of the ray is outside the key range or not finite.
    pub fn insert_ray(
        &mut self,
        origin: Point3,
        end: Point3,
        maxrange: f64,
        lazy_eval: bool,
    ) -> bool {
        let mut ray = Vec::new();
        self.insert_one_ray(origin, end, maxrange, lazy_eval, &mut ray)
    }

    /// OctoMap 1.9's `insertPointCloudRays(scan, sensor_origin, maxrange, lazy_eval)`: for each
    /// point in turn, the ray's free cells, then the point's cell, each through `updateNode`
    /// (so every point counts, duplicates too). `maxrange` is ignored, as OctoMap 1.9 ignores it.
    pub fn insert_point_cloud_rays(
        &mut self,
        points: &[Point3],
        sensor_origin: Point3,
        lazy_eval: bool,
    ) {
        let (miss, hit) = (self.occ.prob_miss_log, self.occ.prob_hit_log);
        let mut mode = self.batch_mode(lazy_eval);
        if mode == Mode::Deferred && self.kind().prunes_at_once() {
            // A colour map's result depends on the order of distinct cells: ray after ray.
            mode = Mode::Eager;
        }
        let keys = self.keys;
        // A team casts and sorts where the apply may run on it too.
        if self.threads() > 1 && mode != Mode::Eager {
            self.make_updater().ok();
        }
        // On a busy machine, alone (cast, sort and apply), as the updater's governor decides.
        let on_team = match &mut self.updater {
            Some(u) if mode != Mode::Eager => u.governed_start(),
            _ => false,
        };
        let threads = match &self.updater {
            Some(u) if on_team => u.team().threads(),
            _ => 1,
        };
        self.solo_now = !on_team;
        // Each ray's updates, `morton << 1 | hit`, a chunk of rays at a time: on a team, each
        // member casts a part of the chunk's rays (parts in ray order).
        let mut parts: Vec<(Vec<u64>, Vec<OcTreeKey>, &[Point3])> = (0..2 * threads)
            .map(|_| (Vec::new(), Vec::new(), &points[..0]))
            .collect();
        let (mut updates, mut scratch) = (Vec::new(), Vec::new());
        let mut rest = points;
        // Updates per point so far, to size the chunks of a team (one thread fills them); the
        // first chunk, of a few points, measures it.
        let mut per_point = CHUNK_UPDATES;
        while !rest.is_empty() {
            if threads == 1 {
                updates.clear();
                let ray = &mut parts[0].1;
                let used = cast_rays(&keys, sensor_origin, rest, CHUNK_UPDATES, &mut updates, ray);
                rest = &rest[used..];
                if mode != Mode::Eager {
                    super::cell_sort::sort_by_cell(&mut updates, &mut scratch);
                }
            } else {
                let n = (CHUNK_UPDATES / per_point).clamp(PROBE_POINTS.min(rest.len()), rest.len());
                let (chunk, tail) = rest.split_at(n);
                rest = tail;
                let each = chunk.len().div_ceil(parts.len());
                for (i, part) in parts.iter_mut().enumerate() {
                    part.2 = &chunk[(i * each).min(n)..((i + 1) * each).min(n)];
                }
                let team = self.updater.as_ref().expect("made above").team();
                team.for_each_mut(&mut parts, |_, (buf, ray, pts)| {
                    buf.clear();
                    cast_rays(&keys, sensor_origin, pts, usize::MAX, buf, ray);
                });
                let bufs: Vec<Vec<u64>> =
                    parts.iter_mut().map(|p| std::mem::take(&mut p.0)).collect();
                super::cell_sort::sort_parts_by_cell(team, &bufs, &mut updates);
                for (part, buf) in parts.iter_mut().zip(bufs) {
                    part.0 = buf;
                }
                per_point = (updates.len() / n).max(1);
            }
            if mode == Mode::Eager {
                self.walk(mode, Updates(&updates, miss, hit));
            } else {
                // Sorted, the cells' update sequences go to the subtrees' tasks, in parallel
                // where the map has threads (each cell's sequence stays in ray order).
                let keys = super::parallel::Keys::Updates(&updates);
                self.clear_on_unwind(|map| map.apply_unguarded(keys, mode));
            }
        }
        self.solo_now = false;
        if let (Some(u), true) = (&mut self.updater, mode != Mode::Eager) {
            u.governed_end(on_team);
        }
    }

    /// [`Map::insert_ray`] with `ray` as scratch space.
    fn insert_one_ray(
        &mut self,
        origin: Point3,
        end: Point3,
        maxrange: f64,
        lazy_eval: bool,
        ray: &mut Vec<OcTreeKey>,
    ) -> bool {
        let d = sub(end, origin);
        let cut = maxrange > 0.0 && norm(d) > maxrange;
        let last = if cut {
            let step = normalized(d).map(|c| c * maxrange as f32);
            [
                origin[0] + step[0],
                origin[1] + step[1],
                origin[2] + step[2],
            ]
        } else {
            end
        };
        if compute_ray_keys(&self.keys, origin, last, ray).is_err() {
            return false;
        }
        let (miss, hit) = (self.occ.prob_miss_log, self.occ.prob_hit_log);
        for &key in ray.iter() {
            self.update_node(key, miss, lazy_eval);
        }
        if !cut {
            self.update_node_point(end, hit, lazy_eval);
        }
        true
    }
}

/// Applies updates `morton << 1 | hit` in their order, with the log-odds `miss` or `hit`.
struct Updates<'u>(&'u [u64], f32, f32);

impl WalkOp for Updates<'_> {
    type Out = ();
    fn run<S: Store>(self, w: &mut Walker<'_, S>) {
        let Updates(updates, miss, hit) = self;
        for &u in updates {
            w.update(u >> 1, if u & 1 == 1 { hit } else { miss });
        }
    }
}

/// Appends the updates `morton << 1 | hit` of the rays from `origin` to the first of `points`
/// (each ray's free cells, then its end cell; a point outside the key range is skipped, as
/// OctoMap skips it) to `out` until it holds at least `budget` updates. Returns how many points
/// it took.
fn cast_rays(
    keys: &crate::key::KeyMath,
    origin: Point3,
    points: &[Point3],
    budget: usize,
    out: &mut Vec<u64>,
    ray: &mut Vec<OcTreeKey>,
) -> usize {
    for (i, &p) in points.iter().enumerate() {
        if out.len() >= budget {
            return i;
        }
        if compute_ray_keys(keys, origin, p, ray).is_err() {
            continue; // an end outside the key range: OctoMap skips the point
        }
        out.extend(ray.iter().map(|k| k.morton() << 1));
        // In range: the ray's keys were computed.
        out.push(keys.point_to_key(p).morton() << 1 | 1);
    }
    points.len()
}

/// The points of a team's first chunk of rays, which measures their length.
const PROBE_POINTS: usize = 256;

/// The most updates sorted and applied at once (8 MiB of them, and as much scratch space; the
/// unit tests take small chunks, to cover many).
const CHUNK_UPDATES: usize = if cfg!(test) { 1 << 9 } else { 1 << 20 };
