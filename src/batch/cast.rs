//! What one measured point contributes to a batch: OctoMap's `computeUpdate` loop body.
//!
//! Every method casts its rays through [`Caster::cast`], so all of them share one definition of
//! the semantics: the free cells of the ray, the occupied end cell, the `maxrange` cut and the
//! bounding-box limit with its reverse walk that stops at the box border.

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

/// The per-scan constants of casting: key math, the world-frame origin and its key, and the
/// limits.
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ray::{compute_ray_keys, normalized};

    /// Records the keys of a cast in the order the caster hands them out.
    #[derive(Default)]
    struct Record {
        free: Vec<OcTreeKey>,
        occupied: Vec<OcTreeKey>,
    }

    impl KeySink for Record {
        fn free(&mut self, key: OcTreeKey) {
            self.free.push(key);
        }

        fn occupied(&mut self, key: OcTreeKey) {
            self.occupied.push(key);
        }
    }

    /// A caster from `origin` at `resolution`, with `maxrange` and the box `limit`.
    fn caster(
        resolution: f64,
        origin: Point3,
        maxrange: f64,
        limit: Option<[Point3; 2]>,
    ) -> Caster {
        let keys = KeyMath::new(resolution).unwrap();
        Caster {
            keys,
            origin,
            key_origin: keys.point_to_key_checked(origin).unwrap(),
            maxrange,
            limit: limit.map(|[min, max]| BoxLimit {
                min,
                max,
                key_min: keys.point_to_key_checked(min).unwrap(),
                key_max: keys.point_to_key_checked(max).unwrap(),
            }),
        }
    }

    /// What `caster` casts for `p`: the outcome, the free keys in order and the occupied keys.
    fn cast(caster: &Caster, p: Point3) -> (Outcome, Vec<OcTreeKey>, Vec<OcTreeKey>) {
        let mut record = Record::default();
        let outcome = caster.cast(p, &mut Vec::new(), &mut record);
        (outcome, record.free, record.occupied)
    }

    /// The keys of `compute_ray_keys` from the caster's origin to `end`.
    fn ray(caster: &Caster, end: Point3) -> Vec<OcTreeKey> {
        let mut keys = Vec::new();
        compute_ray_keys(&caster.keys, caster.origin, end, &mut keys).unwrap();
        keys
    }

    /// Test points around `origin` within `scale`: random ones, some snapped to cell borders, and
    /// rays along each axis both ways, of several lengths.
    fn points(origin: Point3, scale: f32, resolution: f64, n: usize) -> Vec<Point3> {
        let mut rng = crate::testing::Rng(0x9E37_79B9_7F4A_7C15);
        let mut next = move || rng.signed();
        let res = resolution as f32;
        let mut out: Vec<Point3> = (0..n)
            .map(|i| {
                let p = [0, 1, 2].map(|a| origin[a] + next() * scale);
                match i % 3 {
                    0 => p.map(|c| (c / res).round() * res),
                    _ => p,
                }
            })
            .collect();
        for axis in 0..3 {
            for length in [0.3 * scale, -0.6 * scale, scale] {
                let mut p = origin;
                p[axis] += length;
                out.push(p);
            }
        }
        out
    }

    #[test]
    fn plain_rays_cast_the_keys_of_compute_ray_keys() {
        for (resolution, origin) in [(0.1, [0.05, -0.3, 1.0]), (0.25, [0.0; 3]), (1.0, [-3.5; 3])] {
            let c = caster(resolution, origin, -1.0, None);
            for p in points(origin, 4.0, resolution, 60) {
                let end = c.keys.point_to_key_checked(p).unwrap();
                assert_eq!(cast(&c, p), (Outcome::Ray, ray(&c, p), vec![end]), "{p:?}");
            }
            // A zero-length ray and one inside the origin's cell occupy that cell, nothing free.
            let inside = [origin[0] + 0.1 * resolution as f32, origin[1], origin[2]];
            for p in [origin, inside] {
                assert_eq!(cast(&c, p), (Outcome::Ray, vec![], vec![c.key_origin]));
            }
        }
    }

    #[test]
    fn maxrange_cuts_rays_and_drops_their_end() {
        let (resolution, origin, maxrange) = (0.1, [0.2, 0.1, -0.4], 1.5);
        let c = caster(resolution, origin, maxrange, None);
        let mut clipped = 0;
        for p in points(origin, 3.0, resolution, 90) {
            let d = sub(p, origin);
            if norm(d) <= maxrange {
                let end = c.keys.point_to_key(p);
                assert_eq!(cast(&c, p), (Outcome::Ray, ray(&c, p), vec![end]));
                continue;
            }
            // OctoMap: origin + (p - origin).normalized() * (float) maxrange.
            let cut = normalized(d).map(|v| v * maxrange as f32);
            let end = [0, 1, 2].map(|a| origin[a] + cut[a]);
            let expected = (
                Outcome::Clipped {
                    out_of_range: false,
                },
                ray(&c, end),
                vec![],
            );
            assert_eq!(cast(&c, p), expected, "{p:?}");
            clipped += 1;
        }
        assert!(clipped > 20, "{clipped} clipped rays");
        // A point beyond the key range still frees the cells up to maxrange.
        let (outcome, free, occupied) = cast(&c, [1e6, 0.1, -0.4]);
        assert_eq!(outcome, Outcome::Clipped { out_of_range: true });
        assert!(!free.is_empty() && occupied.is_empty());
    }

    #[test]
    fn points_that_cast_nothing() {
        let c = caster(0.1, [0.0; 3], -1.0, None);
        for p in [
            [f32::NAN, 0.0, 0.0],
            [0.0, f32::INFINITY, 0.0],
            [0.0, 0.0, -f32::INFINITY],
        ] {
            assert_eq!(cast(&c, p), (Outcome::NonFinite, vec![], vec![]));
        }
        assert_eq!(
            cast(&c, [0.0, 1e5, 0.0]),
            (Outcome::OutOfRange, vec![], vec![])
        );
        let c = caster(0.1, [0.0; 3], 2.0, None);
        assert_eq!(cast(&c, [f32::NAN; 3]).0, Outcome::NonFinite);
        // Beyond maxrange and cut outside the key range: nothing.
        let c = caster(1.0, [32767.0, 0.0, 0.0], 10.0, None);
        assert_eq!(
            cast(&c, [1e7, 0.0, 0.0]),
            (Outcome::Nothing, vec![], vec![])
        );
    }

    #[test]
    fn bounding_box_keeps_the_end_of_rays_inside_it() {
        let (resolution, origin) = (0.1, [-2.0, 0.3, 0.0]);
        let limit = [[-1.0, -1.0, -1.0], [1.0, 1.5, 1.0]];
        for maxrange in [-1.0, 2.5] {
            let c = caster(resolution, origin, maxrange, Some(limit));
            let b = c.limit.unwrap();
            let (mut rays, mut nothing) = (0, 0);
            for p in points([0.0; 3], 1.6, resolution, 120) {
                let within = maxrange < 0.0 || norm(sub(p, origin)) <= maxrange;
                if !(within && b.contains_point(p)) {
                    assert_eq!(cast(&c, p), (Outcome::Nothing, vec![], vec![]), "{p:?}");
                    nothing += 1;
                    continue;
                }
                // The cells from the end backwards, as far as they stay in the box.
                let mut inside: Vec<_> = ray(&c, p);
                inside.reverse();
                let inside: Vec<_> = inside
                    .into_iter()
                    .take_while(|&k| b.contains_key(k))
                    .collect();
                let end = c.keys.point_to_key(p);
                assert_eq!(cast(&c, p), (Outcome::Ray, inside, vec![end]), "{p:?}");
                rays += 1;
            }
            assert!(rays > 10 && nothing > 10, "{rays} rays, {nothing} left out");
        }
    }

    #[test]
    fn workload_is_the_key_distance_after_the_cut() {
        let c = caster(0.5, [0.25; 3], -1.0, None);
        assert_eq!(c.workload([0.25; 3]), 0);
        assert_eq!(c.workload([2.25, -0.75, 0.25]), 4 + 2);
        assert_eq!(c.workload([1e9, 0.0, 0.0]), 0, "out of range");
        let c = caster(0.5, [0.25; 3], 1.0, None);
        assert_eq!(c.workload([10.25, 0.25, 0.25]), 2, "cut at maxrange");
    }
}
