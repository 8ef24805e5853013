//! OctoMap's ray-by-ray inserts, `insertRay` and 1.9's `insertPointCloudRays`: each ray's free
//! cells, then its end cell, through `updateNode` one key at a time, in the order OctoMap updates
//! them (so the result, change detection included, is OctoMap's bit for bit).
//!
//! `insertPointCloudRays` walks all its keys with one [`Walker`](super::update::Walker) in the
//! map's batch mode: consecutive keys of a ray share almost their whole path from the root, and
//! a node is finalized (pruned, or set to its largest child) when the walk leaves it, instead of
//! all 16 ancestors after every key. The tree is the same: an update's effect depends only on
//! the state of its own cell, which pruning and expansion preserve (see `update.rs`); the walk
//! that comes back to a finalized node finds the cell as the per-key order would have left it.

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
        let mode = self.batch_mode(lazy_eval);
        let keys = self.keys;
        let mut ray = Vec::new();
        self.walk(mode, |w| {
            for &p in points {
                if compute_ray_keys(&keys, sensor_origin, p, &mut ray).is_err() {
                    continue; // an end outside the key range: OctoMap skips the point
                }
                for &key in ray.iter() {
                    w.update(key, key.morton(), miss);
                }
                let end = keys.point_to_key(p); // in range: the ray's keys were computed
                w.update(end, end.morton(), hit);
            }
        })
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
