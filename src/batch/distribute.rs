//! Distributing rays over threads.
//!
//! The paper's spherical k-d distribution: every ray becomes a point (azimuth, polar angle) of
//! its direction from the sensor origin; the bounding box of those points is split across its
//! longer edge, either at the middle ([`Split::Midpoint`]) or where the workload (cells to
//! traverse) divides in proportion to the threads on each side ([`Split::Balanced`]), and the
//! halves are split again until there is one box per thread. Any thread count works: a box for
//! `t` threads gives `t / 2` to its lower half and the rest to its upper half.

use std::ops::Range;

use super::cast::Caster;
use super::team::Team;
use crate::key::Point3;

/// How the k-d distribution splits a box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Split {
    /// At the middle of the longer edge (the paper without workload balancing).
    Midpoint,
    /// Where the workload divides in proportion to the threads (the paper's balancing).
    Balanced,
}

/// A box in spherical coordinates: `[min, max]` of azimuth and polar angle, in radians.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SphericalBox {
    /// Azimuth `atan2(y, x)`, from -pi to pi.
    pub azimuth: [f32; 2],
    /// Polar angle `acos(z / r)`, from 0 to pi.
    pub polar: [f32; 2],
}

/// How the rays of the last scan were distributed over threads.
#[derive(Clone, Debug, Default)]
pub struct Distribution {
    /// Spherical coordinates `[azimuth, polar]` of every ray.
    pub coords: Vec<[f32; 2]>,
    /// Estimated workload of every ray: the key distance (L1) from the origin's cell to its end.
    pub workloads: Vec<u32>,
    /// Ray indices grouped by thread: thread `t` casts `order[ranges[t]]`.
    pub order: Vec<u32>,
    /// Each thread's range of `order`.
    pub ranges: Vec<Range<usize>>,
    /// Each thread's box.
    pub boxes: Vec<SphericalBox>,
}

impl Distribution {
    /// The number of threads the rays were distributed over.
    pub fn threads(&self) -> usize {
        self.ranges.len()
    }

    /// The rays (indices into the scan's cast points) of thread `t`.
    pub fn rays_of(&self, t: usize) -> &[u32] {
        &self.order[self.ranges[t].clone()]
    }

    /// The estimated workload of thread `t`.
    pub fn workload_of(&self, t: usize) -> u64 {
        self.rays_of(t)
            .iter()
            .map(|&i| self.workloads[i as usize] as u64)
            .sum()
    }

    /// The largest thread workload over the mean (1 is perfect balance; 0 without rays).
    pub fn imbalance(&self) -> f64 {
        let loads: Vec<u64> = (0..self.threads()).map(|t| self.workload_of(t)).collect();
        let total: u64 = loads.iter().sum();
        if total == 0 {
            return 0.0;
        }
        *loads.iter().max().unwrap_or(&0) as f64 * loads.len() as f64 / total as f64
    }

    /// Fills `workloads` (in parallel on `team`) and resets the rest.
    fn reset(&mut self, caster: &Caster, points: &[Point3], team: &Team) {
        team.map_into(points, PARALLEL_POINTS, &mut self.workloads, |&p| {
            caster.workload(p)
        });
        self.order.clear();
        crate::memory::reserve_or_unwind(&mut self.order, points.len(), "the rays' order");
        self.order.extend(0..points.len() as u32);
        self.ranges.clear();
        self.boxes.clear();
        self.coords.clear();
    }
}

/// The spherical coordinates of the direction `d`: `[atan2(y, x), acos(z / r)]`.
#[inline]
fn spherical(d: Point3) -> [f32; 2] {
    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let polar = if r > 0.0 {
        (d[2] / r).clamp(-1.0, 1.0).acos()
    } else {
        0.0
    };
    [d[1].atan2(d[0]), polar]
}

/// Points per thread, at least, where the spherical coordinates and workloads are computed.
const PARALLEL_POINTS: usize = 4096;

/// The paper's k-d distribution of `points` over one box per member of `team`.
pub(super) fn kd_tree(
    caster: &Caster,
    points: &[Point3],
    team: &Team,
    split: Split,
    out: &mut Distribution,
) {
    out.reset(caster, points, team);
    let o = caster.origin;
    team.map_into(points, PARALLEL_POINTS, &mut out.coords, |p| {
        spherical([p[0] - o[0], p[1] - o[1], p[2] - o[2]])
    });
    let threads = team.threads();
    let Distribution {
        coords,
        workloads,
        order,
        ranges,
        boxes,
    } = out;
    let node = Node {
        coords,
        workloads,
        split,
    };
    node.divide(order, 0, threads.max(1), ranges, boxes);
}

/// The shared inputs of the k-d recursion.
struct Node<'a> {
    coords: &'a [[f32; 2]],
    workloads: &'a [u32],
    split: Split,
}

/// Bins of the workload histogram that places a balanced split.
const BINS: usize = 1024;

impl Node<'_> {
    /// Splits the rays `order` (starting at `offset` of the whole order) over `threads` boxes,
    /// appending each box's range and bounds.
    fn divide(
        &self,
        order: &mut [u32],
        offset: usize,
        threads: usize,
        ranges: &mut Vec<Range<usize>>,
        boxes: &mut Vec<SphericalBox>,
    ) {
        let bounds = self.bounds(order);
        if threads == 1 {
            ranges.push(offset..offset + order.len());
            boxes.push(bounds);
            return;
        }
        let lower_threads = threads / 2;
        let (axis, [lo, hi]) =
            if bounds.azimuth[1] - bounds.azimuth[0] >= bounds.polar[1] - bounds.polar[0] {
                (0, bounds.azimuth)
            } else {
                (1, bounds.polar)
            };
        let mid = if hi > lo {
            match self.split {
                Split::Midpoint => Some(lo + (hi - lo) / 2.0),
                Split::Balanced => {
                    Some(self.balanced_value(order, axis, lo, hi, lower_threads, threads))
                }
            }
        } else {
            None
        };
        let cut = match mid {
            Some(mid) => partition(order, |&i| self.coords[i as usize][axis] < mid),
            // A box of zero extent: cut the rays by workload in their present order.
            None => self.workload_cut(order, lower_threads, threads),
        };
        let (lower, upper) = order.split_at_mut(cut);
        self.divide(lower, offset, lower_threads, ranges, boxes);
        self.divide(upper, offset + cut, threads - lower_threads, ranges, boxes);
    }

    /// The bounding box of the rays `order` (all zero when empty).
    fn bounds(&self, order: &[u32]) -> SphericalBox {
        if order.is_empty() {
            return SphericalBox::default();
        }
        let mut b = SphericalBox {
            azimuth: [f32::MAX, f32::MIN],
            polar: [f32::MAX, f32::MIN],
        };
        for &i in order {
            let [a, p] = self.coords[i as usize];
            b.azimuth = [b.azimuth[0].min(a), b.azimuth[1].max(a)];
            b.polar = [b.polar[0].min(p), b.polar[1].max(p)];
        }
        b
    }

    /// The coordinate along `axis` below which the workload is `lower / threads` of the box's.
    fn balanced_value(
        &self,
        order: &[u32],
        axis: usize,
        lo: f32,
        hi: f32,
        lower: usize,
        threads: usize,
    ) -> f32 {
        let mut hist = [0u64; BINS];
        let scale = BINS as f32 / (hi - lo);
        let bin = |c: f32| (((c - lo) * scale) as usize).min(BINS - 1);
        let mut total = 0u64;
        for &i in order {
            let w = self.workloads[i as usize] as u64 + 1;
            hist[bin(self.coords[i as usize][axis])] += w;
            total += w;
        }
        let target = total * lower as u64 / threads as u64;
        let mut acc = 0u64;
        for (b, &h) in hist.iter().enumerate() {
            acc += h;
            if acc >= target {
                return lo + (b + 1) as f32 / scale;
            }
        }
        hi
    }

    /// The index in `order` where the running workload reaches `lower / threads` of the total.
    fn workload_cut(&self, order: &[u32], lower: usize, threads: usize) -> usize {
        let total: u64 = order
            .iter()
            .map(|&i| self.workloads[i as usize] as u64 + 1)
            .sum();
        let target = total * lower as u64 / threads as u64;
        let mut acc = 0u64;
        order
            .iter()
            .position(|&i| {
                acc += self.workloads[i as usize] as u64 + 1;
                acc > target
            })
            .unwrap_or(order.len())
    }
}

/// Moves the elements for which `lower` holds to the front; returns how many there are.
fn partition<T>(items: &mut [T], mut lower: impl FnMut(&T) -> bool) -> usize {
    let mut cut = 0;
    for i in 0..items.len() {
        if lower(&items[i]) {
            items.swap(cut, i);
            cut += 1;
        }
    }
    cut
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::key::KeyMath;
    use std::f32::consts::{FRAC_PI_2, PI};

    /// A caster from `origin` at 0.1 m, without limits.
    fn caster(origin: Point3) -> Caster {
        let keys = KeyMath::new(0.1).unwrap();
        Caster {
            keys,
            origin,
            key_origin: keys.point_to_key_checked(origin).unwrap(),
            maxrange: -1.0,
            limit: None,
        }
    }

    /// `n` points around `origin` in random directions, up to 5 m away.
    fn points(origin: Point3, n: usize) -> Vec<Point3> {
        let mut rng = crate::testing::Rng(0xD1B5_4A32_D192_ED03);
        let mut next = move || rng.signed();
        (0..n)
            .map(|_| [0, 1, 2].map(|a| origin[a] + 5.0 * next()))
            .collect()
    }

    /// The k-d distribution of `points` from `origin` over `threads` threads.
    fn distribute(origin: Point3, points: &[Point3], threads: usize, split: Split) -> Distribution {
        let mut out = Distribution::default();
        kd_tree(
            &caster(origin),
            points,
            &Team::new(threads).unwrap(),
            split,
            &mut out,
        );
        out
    }

    /// Checks that every ray of `points` went to exactly one of `threads` threads, in
    /// consecutive ranges, inside its thread's box, with its workload.
    fn check_partition(d: &Distribution, origin: Point3, points: &[Point3], threads: usize) {
        assert_eq!((d.threads(), d.boxes.len()), (threads, threads));
        let mut seen = vec![0; points.len()];
        let mut end = 0;
        for t in 0..threads {
            assert_eq!(d.ranges[t].start, end, "consecutive ranges");
            end = d.ranges[t].end;
            let b = d.boxes[t];
            for &i in d.rays_of(t) {
                seen[i as usize] += 1;
                let [a, p] = d.coords[i as usize];
                assert!(
                    b.azimuth[0] <= a && a <= b.azimuth[1] && b.polar[0] <= p && p <= b.polar[1]
                );
            }
        }
        assert_eq!(end, points.len());
        assert!(seen.iter().all(|&s| s == 1), "every ray once");
        let c = caster(origin);
        let workloads: Vec<u32> = points.iter().map(|&p| c.workload(p)).collect();
        assert_eq!(d.workloads, workloads);
        let total: u64 = (0..threads).map(|t| d.workload_of(t)).sum();
        assert_eq!(total, workloads.iter().map(|&w| w as u64).sum::<u64>());
    }

    #[test]
    fn spherical_coordinates_of_the_axes() {
        assert_eq!(spherical([1.0, 0.0, 0.0]), [0.0, FRAC_PI_2]);
        assert_eq!(spherical([0.0, 2.0, 0.0]), [FRAC_PI_2, FRAC_PI_2]);
        assert_eq!(spherical([-1.0, 0.0, 0.0])[0], PI);
        assert_eq!(spherical([0.0, 0.0, 3.0]), [0.0, 0.0]);
        assert_eq!(spherical([0.0, 0.0, -0.5]), [0.0, PI]);
        assert_eq!(spherical([0.0; 3]), [0.0, 0.0], "a zero direction");
    }

    #[test]
    fn every_ray_goes_to_exactly_one_thread() {
        let origin = [0.3, -0.2, 0.1];
        let points = points(origin, 500);
        for split in [Split::Midpoint, Split::Balanced] {
            for threads in [1, 2, 3, 4, 7] {
                let d = distribute(origin, &points, threads, split);
                check_partition(&d, origin, &points, threads);
                assert!(d.imbalance() >= 1.0);
            }
        }
        let one = distribute(origin, &points, 1, Split::Midpoint);
        assert_eq!(one.rays_of(0).len(), points.len());
        assert_eq!(one.imbalance(), 1.0);
    }

    #[test]
    fn more_threads_than_rays() {
        let origin = [0.0; 3];
        for n in [0, 1, 3] {
            let points = points(origin, n);
            for split in [Split::Midpoint, Split::Balanced] {
                let d = distribute(origin, &points, 8, split);
                check_partition(&d, origin, &points, 8);
            }
        }
        // Rays of one direction (a box of zero extent) are cut by workload in order: the running
        // workload passes half of the total at the third ray.
        let same = vec![[1.0, 1.0, 1.0]; 5];
        let d = distribute(origin, &same, 2, Split::Balanced);
        check_partition(&d, origin, &same, 2);
        assert_eq!((d.rays_of(0), d.rays_of(1)), (&[0, 1][..], &[2, 3, 4][..]));
    }

    #[test]
    fn midpoint_splits_the_box_in_half() {
        // Azimuths from -pi/2 to pi/2 in the plane z = 0: the longer edge is the azimuth's.
        let origin = [0.0; 3];
        let points: Vec<Point3> = (0..101)
            .map(|i| {
                let a = -FRAC_PI_2 + PI * i as f32 / 100.0;
                [3.0 * a.cos(), 3.0 * a.sin(), 0.0]
            })
            .collect();
        let d = distribute(origin, &points, 2, Split::Midpoint);
        check_partition(&d, origin, &points, 2);
        let (lo, hi) = (d.boxes[0].azimuth[0], d.boxes[1].azimuth[1]);
        let mid = lo + (hi - lo) / 2.0;
        assert!(d.rays_of(0).iter().all(|&i| d.coords[i as usize][0] < mid));
        assert!(d.rays_of(1).iter().all(|&i| d.coords[i as usize][0] >= mid));
        assert!(
            (d.rays_of(0).len() as i32 - 50).abs() <= 1,
            "{}",
            d.rays_of(0).len()
        );
    }

    #[test]
    fn balanced_splits_balance_a_skewed_scan() {
        // Rays spread evenly over the azimuth, those with negative azimuth ten times longer.
        let origin = [0.05; 3];
        let points: Vec<Point3> = (0..400)
            .map(|i| {
                let a = -PI * 0.9 + 1.8 * PI * i as f32 / 400.0;
                let r = if a < 0.0 { 8.0 } else { 0.8 };
                [
                    origin[0] + r * a.cos(),
                    origin[1] + r * a.sin(),
                    origin[2] + 0.1,
                ]
            })
            .collect();
        for threads in [2, 4] {
            let midpoint = distribute(origin, &points, threads, Split::Midpoint);
            let balanced = distribute(origin, &points, threads, Split::Balanced);
            check_partition(&balanced, origin, &points, threads);
            assert!(
                midpoint.imbalance() > 1.5,
                "midpoint {}",
                midpoint.imbalance()
            );
            assert!(
                balanced.imbalance() < 1.1,
                "balanced {}",
                balanced.imbalance()
            );
        }
    }

    #[test]
    fn partition_moves_the_lower_items_first() {
        let mut items = [5, 1, 8, 2, 9, 3, 0];
        let cut = partition(&mut items, |&v| v < 4);
        assert_eq!(cut, 4);
        let (mut lower, mut upper) = (items[..cut].to_vec(), items[cut..].to_vec());
        lower.sort_unstable();
        upper.sort_unstable();
        assert_eq!((lower, upper), (vec![0, 1, 2, 3], vec![5, 8, 9]));
        assert_eq!(partition(&mut [] as &mut [i32], |_| true), 0);
    }
}
