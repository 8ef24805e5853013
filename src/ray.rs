//! OctoMap-exact ray casting: the 3D-DDA of `OcTreeBaseImpl::computeRayKeys`.
//!
//! The walk repeats OctoMap's mixed arithmetic step for step: the direction is an `f32` vector
//! normalised by an `f32` length, the voxel borders and `tMax`/`tDelta` are `f64`, the half-cell
//! offset is rounded through `f32`, and ties between axes go the way OctoMap's comparisons send
//! them. The result is the origin's cell first, then every cell up to but excluding the end cell;
//! it is empty when both ends lie in one cell. Unlike OctoMap there is no cap on the ray length.

use crate::error::{Error, Result};
use crate::key::{KeyMath, OcTreeKey, Point3};

/// `(a - b)` componentwise in `f32`, as `octomath::Vector3::operator-`.
#[inline]
pub(crate) fn sub(a: Point3, b: Point3) -> Point3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The length of `v` as `octomath::Vector3::norm`: an `f32` sum of squares, then an `f64` root.
#[inline]
pub(crate) fn norm(v: Point3) -> f64 {
    ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) as f64).sqrt()
}

/// `v` divided by its length, as `octomath::Vector3::normalized`: the length an `f32` sum of
/// squares with an `f64` root, cast to `f32`; a zero vector stays as it is.
pub fn normalized(v: Point3) -> Point3 {
    let len = norm(v);
    if len > 0.0 {
        v.map(|c| c / len as f32)
    } else {
        v
    }
}

/// Receives the cells of a ray, one at a time, in order, as their three keys (kept apart so
/// that the hot loop never packs them into an `OcTreeKey`).
pub(crate) trait CellVisitor {
    /// One cell the ray crosses.
    fn cell(&mut self, x: u16, y: u16, z: u16);
}

impl CellVisitor for Vec<OcTreeKey> {
    #[inline(always)]
    fn cell(&mut self, x: u16, y: u16, z: u16) {
        self.push(OcTreeKey::new(x, y, z));
    }
}

/// Steps a ray may take beyond the key distance (L1) between its end cells.
///
/// Every step moves one axis one cell towards the end, so a ray takes at most that distance in
/// steps, plus at most one overshoot per axis where rounding puts the end point on a cell border.
/// A degenerate ray, whose `f32` length rounds to 0 or overflows (ends `1e-30` apart across a
/// cell border, say), has NaN or infinite direction components and never reaches its end:
/// OctoMap's loop then runs until it overruns its `KeyRay`. Such a ray stops after this budget.
const STEP_SLACK: u32 = 8;

/// The most steps the walk from `a` to `b` takes: their L1 key distance plus [`STEP_SLACK`].
#[inline]
pub(crate) fn step_budget(a: OcTreeKey, b: OcTreeKey) -> u32 {
    (0..3)
        .map(|i| (a.k[i] as i32 - b.k[i] as i32).unsigned_abs())
        .sum::<u32>()
        + STEP_SLACK
}

/// Walks the cells between `origin` (key `key_origin`) and `end` (key `key_end`) and hands each
/// to `visit`, in OctoMap's order. The keys must be the checked keys of the two points. A
/// degenerate ray stops after [`step_budget`] steps.
#[inline(always)]
pub(crate) fn walk_ray(
    keys: &KeyMath,
    origin: Point3,
    end: Point3,
    key_origin: OcTreeKey,
    key_end: OcTreeKey,
    visit: &mut impl CellVisitor,
) {
    if key_origin == key_end {
        return;
    }
    let [x, y, z] = key_origin.k;
    visit.cell(x, y, z);

    let mut direction = sub(end, origin);
    let length = norm(direction) as f32;
    for d in &mut direction {
        *d /= length;
    }

    let resolution = keys.resolution();
    let mut step = [0i32; 3];
    let mut t_max = [f64::MAX; 3];
    let mut t_delta = [f64::MAX; 3];
    for i in 0..3 {
        if direction[i] > 0.0 {
            step[i] = 1;
        } else if direction[i] < 0.0 {
            step[i] = -1;
        }
        if step[i] != 0 {
            let mut voxel_border = keys.key_to_coord(key_origin.k[i]);
            voxel_border += (step[i] as f64 * resolution * 0.5) as f32 as f64;
            t_max[i] = (voxel_border - origin[i] as f64) / direction[i] as f64;
            t_delta[i] = resolution / direction[i].abs() as f64;
        }
    }

    // The loop keeps OctoMap's order of operations: advance along the axis of the smallest
    // tMax (ties as OctoMap's comparisons break them), stop on the end key, then stop once the
    // smallest tMax exceeds the length. That smallest tMax is also the next step's axis, so it
    // is computed once per step.
    let length = length as f64;
    let [mut t0, mut t1, mut t2] = t_max;
    let [d0, d1, d2] = t_delta;
    let [s0, s1, s2] = step.map(|s| s as u16);
    let [mut k0, mut k1, mut k2] = key_origin.k;
    let [e0, e1, e2] = key_end.k;
    let mut dim = argmin(t0, t1, t2);
    for _ in 0..step_budget(key_origin, key_end) {
        match dim {
            0 => {
                k0 = k0.wrapping_add(s0);
                t0 += d0;
            }
            1 => {
                k1 = k1.wrapping_add(s1);
                t1 += d1;
            }
            _ => {
                k2 = k2.wrapping_add(s2);
                t2 += d2;
            }
        }
        if k0 == e0 && k1 == e1 && k2 == e2 {
            return;
        }
        dim = argmin(t0, t1, t2);
        let dist_from_origin = match dim {
            0 => t0,
            1 => t1,
            _ => t2,
        };
        if dist_from_origin > length {
            return;
        }
        visit.cell(k0, k1, k2);
    }
}

/// The axis OctoMap's `computeRayKeys` advances along: the smallest `tMax`, ties to the later axis
/// as its nested comparisons decide.
#[inline(always)]
fn argmin(t0: f64, t1: f64, t2: f64) -> usize {
    if t0 < t1 {
        if t0 < t2 {
            0
        } else {
            2
        }
    } else if t1 < t2 {
        1
    } else {
        2
    }
}

/// The keys of the cells a ray from `origin` to `end` traverses, as OctoMap's `computeRayKeys`:
/// the origin's cell first, up to and excluding the end's cell. `ray` is cleared first.
///
/// Fails with [`crate::ErrorKind::OutOfRange`] when either end is outside the key range (or not
/// finite); `ray` is then left empty.
pub fn compute_ray_keys(
    keys: &KeyMath,
    origin: Point3,
    end: Point3,
    ray: &mut Vec<OcTreeKey>,
) -> Result<()> {
    ray.clear();
    let key_origin = keys.point_to_key_checked(origin).ok_or_else(|| {
        Error::out_of_range(format!("ray origin {origin:?} is out of the key range"))
    })?;
    let key_end = keys
        .point_to_key_checked(end)
        .ok_or_else(|| Error::out_of_range(format!("ray end {end:?} is out of the key range")))?;
    walk_ray(keys, origin, end, key_origin, key_end, ray);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(res: f64, a: Point3, b: Point3) -> Vec<OcTreeKey> {
        let km = KeyMath::new(res).unwrap();
        let mut out = Vec::new();
        compute_ray_keys(&km, a, b, &mut out).unwrap();
        out
    }

    #[test]
    fn axis_ray_starts_at_origin_cell_and_excludes_end() {
        let r = ray(1.0, [0.5, 0.5, 0.5], [3.5, 0.5, 0.5]);
        let xs: Vec<u16> = r.iter().map(|k| k.k[0]).collect();
        assert_eq!(xs, vec![32768, 32769, 32770]);
    }

    #[test]
    fn same_cell_gives_empty_ray() {
        assert!(ray(1.0, [0.1, 0.1, 0.1], [0.9, 0.9, 0.9]).is_empty());
    }

    #[test]
    fn out_of_range_end_fails() {
        let km = KeyMath::new(0.1).unwrap();
        let mut out = vec![OcTreeKey::default()];
        assert!(compute_ray_keys(&km, [0.0; 3], [1e6, 0.0, 0.0], &mut out).is_err());
        assert!(out.is_empty());
        assert!(compute_ray_keys(&km, [f32::NAN, 0.0, 0.0], [1.0, 0.0, 0.0], &mut out).is_err());
    }

    #[test]
    fn degenerate_rays_end() {
        // An f32 length that rounds to 0 (NaN and infinite direction) or overflows (infinite).
        let km = KeyMath::new(0.1).unwrap();
        let tiny = ray(0.1, [0.0; 3], [-1e-30, -1e-30, 0.0]);
        let budget = step_budget(
            km.point_to_key([0.0; 3]),
            km.point_to_key([-1e-30, -1e-30, 0.0]),
        );
        assert!(!tiny.is_empty() && tiny.len() as u32 <= 1 + budget);
        let km = KeyMath::new(1e34).unwrap();
        let huge = ray(1e34, [0.0; 3], [-3e38, 3e38, 1.0]);
        let budget = step_budget(
            km.point_to_key([0.0; 3]),
            km.point_to_key([-3e38, 3e38, 1.0]),
        );
        assert!(huge.len() as u32 <= 1 + budget);
    }

    #[test]
    fn rays_stay_within_their_key_distance() {
        // Random rays, many of them ending on or next to cell borders.
        let mut x: u64 = 99;
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 33) as f64 / (1u64 << 31) as f64) as f32
        };
        for res in [0.05, 0.1, 0.3, 1.0] {
            let km = KeyMath::new(res).unwrap();
            let mut out = Vec::new();
            for _ in 0..100_000 {
                let snap = |v: f32, r: f32| {
                    if r < 0.5 {
                        (v / res as f32).round() * res as f32
                    } else {
                        v
                    }
                };
                let a = [next() * 4.0 - 2.0, next() * 4.0 - 2.0, next() - 0.5];
                let b = [
                    snap(next() * 40.0 - 20.0, next()),
                    snap(next() * 40.0 - 20.0, next()),
                    snap(next() * 10.0 - 5.0, next()),
                ];
                compute_ray_keys(&km, a, b, &mut out).unwrap();
                let (ka, kb) = (km.point_to_key(a), km.point_to_key(b));
                // The origin's cell, then at most one step per unit of key distance and one
                // overshoot per axis.
                let distance = step_budget(ka, kb) - STEP_SLACK;
                assert!(out.len() as u32 <= 1 + distance + 3, "{a:?} {b:?}");
            }
        }
    }
}
