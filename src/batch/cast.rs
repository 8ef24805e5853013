//! What one measured point contributes to a batch: OctoMap's `computeUpdate` loop body.
//!
//! Every method casts its rays through [`Caster::cast`], so all of them share one definition of
//! the semantics: the free cells of the ray, the occupied end cell, the `maxrange` cut and the
//! bounding-box limit with its reverse walk that stops at the box border.

use super::grid::KeyBox;
use crate::key::{KeyMath, OcTreeKey, Point3};
use crate::ray::{norm, sub, walk_ray, CellVisitor};
use crate::scan::is_finite;

/// The bounding box of OctoMap's `setBBXMin`/`setBBXMax`/`useBBXLimit`, with its keys.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BoxLimit {
    pub min: Point3,
    pub max: Point3,
    pub key_min: OcTreeKey,
    pub key_max: OcTreeKey,
}

impl BoxLimit {
    /// OctoMap's `inBBX(point3d)`.
    #[inline]
    fn contains_point(&self, p: Point3) -> bool {
        (0..3).all(|i| p[i] >= self.min[i]) && (0..3).all(|i| p[i] <= self.max[i])
    }

    /// OctoMap's `inBBX(OcTreeKey)`.
    #[inline]
    fn contains_key(&self, k: OcTreeKey) -> bool {
        (0..3).all(|i| k.k[i] >= self.key_min.k[i]) && (0..3).all(|i| k.k[i] <= self.key_max.k[i])
    }
}

/// Where the keys of a cast go.
pub(crate) trait KeySink {
    /// A cell the ray crosses (it may repeat).
    fn free(&mut self, key: OcTreeKey);
    /// [`KeySink::free`] with the key's three components.
    #[inline(always)]
    fn free_xyz(&mut self, x: u16, y: u16, z: u16) {
        self.free(OcTreeKey::new(x, y, z));
    }
    /// The cell of a measured end point (it may repeat).
    fn occupied(&mut self, key: OcTreeKey);
}

/// Hands the cells of a ray to a sink as free cells.
struct Free<'a, S>(&'a mut S);

impl<S: KeySink> CellVisitor for Free<'_, S> {
    #[inline(always)]
    fn cell(&mut self, x: u16, y: u16, z: u16) {
        self.0.free_xyz(x, y, z);
    }
}

/// How one point was treated, for the statistics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Outcome {
    /// A ray to the end point was cast.
    Ray,
    /// The point lay beyond `maxrange`; a ray up to `maxrange` was cast. `out_of_range` tells
    /// whether the point itself lies outside the key range.
    Clipped { out_of_range: bool },
    /// The point has a NaN or infinite coordinate: nothing was cast.
    NonFinite,
    /// The point lies outside the key range: nothing was cast.
    OutOfRange,
    /// The point contributed nothing for another reason (outside the box, cut ray out of range).
    Nothing,
}

/// The per-scan constants of casting: key math, the world-frame origin and its key, the limits,
/// and the key box of the scan when its rays are cast in packets into a grid.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Caster {
    pub keys: KeyMath,
    pub origin: Point3,
    pub key_origin: OcTreeKey,
    pub maxrange: f64,
    pub limit: Option<BoxLimit>,
    pub key_box: Option<KeyBox>,
}

impl Caster {
    /// Casts the ray of the world-frame point `p` with OctoMap's semantics; `ray` is scratch
    /// space for the bounding-box case.
    #[inline]
    pub fn cast(&self, p: Point3, ray: &mut Vec<OcTreeKey>, sink: &mut impl KeySink) -> Outcome {
        if !is_finite(p) {
            return Outcome::NonFinite;
        }
        let key_end = self.keys.point_to_key_checked(p);
        let within_range = self.maxrange < 0.0 || norm(sub(p, self.origin)) <= self.maxrange;
        match (&self.limit, key_end) {
            (None, Some(key_end)) if within_range => {
                walk_ray(
                    &self.keys,
                    self.origin,
                    p,
                    self.key_origin,
                    key_end,
                    &mut Free(sink),
                );
                sink.occupied(key_end);
                Outcome::Ray
            }
            (None, _) if !within_range => {
                let new_end = self.clip(p);
                let Some(clipped_key) = self.keys.point_to_key_checked(new_end) else {
                    return Outcome::Nothing;
                };
                let mut free = Free(sink);
                walk_ray(
                    &self.keys,
                    self.origin,
                    new_end,
                    self.key_origin,
                    clipped_key,
                    &mut free,
                );
                Outcome::Clipped {
                    out_of_range: key_end.is_none(),
                }
            }
            (_, None) => Outcome::OutOfRange,
            (Some(limit), Some(key_end)) if within_range && limit.contains_point(p) => {
                sink.occupied(key_end);
                ray.clear();
                walk_ray(&self.keys, self.origin, p, self.key_origin, key_end, ray);
                for &k in ray.iter().rev() {
                    if !limit.contains_key(k) {
                        break;
                    }
                    sink.free(k);
                }
                Outcome::Ray
            }
            _ => Outcome::Nothing,
        }
    }

    /// An estimate of the cells the ray of `p` traverses: the key distance (L1) from the origin's
    /// cell to the end's, after the `maxrange` cut; 0 when the end is out of range.
    #[inline]
    pub fn workload(&self, p: Point3) -> u32 {
        let end = if self.maxrange < 0.0 || norm(sub(p, self.origin)) <= self.maxrange {
            p
        } else {
            self.clip(p)
        };
        self.keys.point_to_key_checked(end).map_or(0, |k| {
            (0..3)
                .map(|i| (k.k[i] as i32 - self.key_origin.k[i] as i32).unsigned_abs())
                .sum()
        })
    }

    /// `origin + (p - origin).normalized() * (float) maxrange`, in OctoMap's `f32` arithmetic.
    #[inline]
    fn clip(&self, p: Point3) -> Point3 {
        let mut d = sub(p, self.origin);
        let len = norm(d);
        if len > 0.0 {
            let len = len as f32;
            for v in &mut d {
                *v /= len;
            }
        }
        let m = self.maxrange as f32;
        [
            self.origin[0] + d[0] * m,
            self.origin[1] + d[1] * m,
            self.origin[2] + d[2] * m,
        ]
    }
}
