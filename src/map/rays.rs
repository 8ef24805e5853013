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
        let mut ray = Vec::new();
        // Each ray's updates, `morton << 1 | hit`, a chunk of rays at a time.
        let (mut updates, mut scratch) = (Vec::new(), Vec::new());
        let mut rest = points;
        while !rest.is_empty() {
            updates.clear();
            while let Some((&p, tail)) = rest.split_first() {
                if updates.len() >= CHUNK_UPDATES {
                    break;
                }
                rest = tail;
                if compute_ray_keys(&keys, sensor_origin, p, &mut ray).is_err() {
                    continue; // an end outside the key range: OctoMap skips the point
                }
                updates.extend(ray.iter().map(|k| k.morton() << 1));
                // In range: the ray's keys were computed.
                updates.push(keys.point_to_key(p).morton() << 1 | 1);
            }
            if mode != Mode::Eager {
                sort_by_cell(&mut updates, &mut scratch);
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

/// The most updates sorted and applied at once (8 MiB of them, and as much scratch space; the
/// unit tests take small chunks, to cover many).
const CHUNK_UPDATES: usize = if cfg!(test) { 1 << 9 } else { 1 << 20 };

/// Sorts updates `morton << 1 | hit` by Morton code, stably (so each cell's updates keep their
/// order): an LSD radix sort, three passes of 16 bits over the 48-bit codes, through `scratch`.
fn sort_by_cell(updates: &mut Vec<u64>, scratch: &mut Vec<u64>) {
    const BITS: u32 = 16;
    const MASK: u64 = (1 << BITS) - 1;
    let mut counts = vec![[0u32; 1 << BITS]; (48 / BITS) as usize];
    for &u in updates.iter() {
        for (pass, c) in counts.iter_mut().enumerate() {
            c[((u >> (1 + BITS * pass as u32)) & MASK) as usize] += 1;
        }
    }
    scratch.clear();
    scratch.resize(updates.len(), 0);
    for (pass, c) in counts.iter_mut().enumerate() {
        if c.iter().any(|&n| n as usize == updates.len()) {
            continue; // one digit for all: the pass would change nothing
        }
        let mut start = 0u32;
        for n in c.iter_mut() {
            (*n, start) = (start, start + *n);
        }
        let shift = 1 + BITS * pass as u32;
        for &u in updates.iter() {
            let d = &mut c[((u >> shift) & MASK) as usize];
            scratch[*d as usize] = u;
            *d += 1;
        }
        std::mem::swap(updates, scratch);
    }
}
