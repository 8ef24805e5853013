//! OctoMap's ray-by-ray inserts, `insertRay` and 1.9's `insertPointCloudRays`: each ray's free
//! cells, then its end cell, through `updateNode` one key at a time, in the order OctoMap updates
//! them (so the result, change detection included, is OctoMap's bit for bit).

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
        let mut ray = Vec::new();
        for &p in points {
            self.insert_one_ray(sensor_origin, p, -1.0, lazy_eval, &mut ray);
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
