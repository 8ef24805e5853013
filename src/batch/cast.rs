//! What one measured point contributes to a batch: OctoMap's `computeUpdate` loop body.
//!
//! Every method casts its rays through [`Caster::cast`], so all of them share one definition of
//! the semantics: the free cells of the ray, the occupied end cell, the `maxrange` cut and the
//! bounding-box limit with its reverse walk that stops at the box border.

use crate::key::{KeyMath, OcTreeKey, Point3};
use crate::ray::{norm, sub, walk_ray, CellVisitor};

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
    /// The cell of a measured end point (it may repeat).
    fn occupied(&mut self, key: OcTreeKey);
}

/// Hands the cells of a ray to a sink as free cells.
struct Free<'a, S>(&'a mut S);

impl<S: KeySink> CellVisitor for Free<'_, S> {
    #[inline(always)]
    fn cell(&mut self, key: OcTreeKey) {
        self.0.free(key);
    }
}

/// How one point was treated, for the statistics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Outcome {
    /// A ray to the end point was cast.
    Ray,
    /// The point lay beyond `maxrange`; a ray up to `maxrange` was cast.
    Clipped,
    /// The point contributed nothing (outside the box, or a key out of range).
    Nothing,
}

/// The per-scan constants of casting: key math, the world-frame origin and its key, the limits.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Caster {
    pub keys: KeyMath,
    pub origin: Point3,
    pub key_origin: OcTreeKey,
    pub maxrange: f64,
    pub limit: Option<BoxLimit>,
}

impl Caster {
    /// Casts the ray of the world-frame point `p` with OctoMap's semantics; `ray` is scratch
    /// space for the bounding-box case.
    #[inline]
    pub fn cast(&self, p: Point3, ray: &mut Vec<OcTreeKey>, sink: &mut impl KeySink) -> Outcome {
        let within_range = self.maxrange < 0.0 || norm(sub(p, self.origin)) <= self.maxrange;
        match &self.limit {
            None if within_range => {
                let key_end = self.keys.point_to_key_checked(p);
                if let Some(key_end) = key_end {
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
                } else {
                    Outcome::Nothing
                }
            }
            None => {
                let new_end = self.clip(p);
                match self.keys.point_to_key_checked(new_end) {
                    Some(key_end) => {
                        let mut free = Free(sink);
                        walk_ray(
                            &self.keys,
                            self.origin,
                            new_end,
                            self.key_origin,
                            key_end,
                            &mut free,
                        );
                        Outcome::Clipped
                    }
                    None => Outcome::Nothing,
                }
            }
            Some(limit) if within_range && limit.contains_point(p) => {
                let Some(key_end) = self.keys.point_to_key_checked(p) else {
                    return Outcome::Nothing;
                };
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
            Some(_) => Outcome::Nothing,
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
