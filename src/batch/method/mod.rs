//! The batching methods, one module each, behind one dispatch. They share their steps: the
//! points prepared ([`crate::batch::prepare`]), rays cast into per-thread parts
//! ([`crate::batch::cast`], [`crate::batch::part`]) and the parts merged
//! ([`crate::batch::merge`]); they differ in how the rays reach the threads:
//! * [`serial`]: all of them, in order, on the calling thread (the reference);
//! * [`shared`]: OctoMap's OpenMP scheme, one block of rays per thread into shared sets behind
//!   locks (the paper's baseline);
//! * [`kd`]: the paper's k-d distribution over spherical coordinates, a cluster per thread;
//! * [`auto`]: short runs of the scan, a stretch of them per thread, and the rest of a slow
//!   thread's stretch taken by the others (the default).

mod auto;
mod kd;
mod serial;
mod shared;

use super::cast::Caster;
use super::distribute::{self, Distribution, Split};
use super::grid::KeyBox;
use super::part::Part;
use super::team::Team;
use super::Method;
use crate::key::Point3;

/// How many parts `method` casts into on `threads` threads (the shared sets are one part).
pub(super) fn parts(method: Method, threads: usize) -> usize {
    match method {
        Method::Serial | Method::Shared => 1,
        Method::KdMidpoint | Method::KdBalanced | Method::Auto => threads,
    }
}

/// The step before casting: the k-d methods distribute the rays into `distribution`; the
/// others have none.
pub(super) fn distribute(
    method: Method,
    caster: &Caster,
    points: &[Point3],
    team: &Team,
    distribution: &mut Distribution,
) {
    match method {
        Method::KdMidpoint => {
            distribute::kd_tree(caster, points, team, Split::Midpoint, distribution)
        }
        Method::KdBalanced => {
            distribute::kd_tree(caster, points, team, Split::Balanced, distribution)
        }
        Method::Serial | Method::Shared | Method::Auto => {}
    }
}

/// Casts the rays of `points` into `parts` (as many as [`parts`] says) with `method`, their
/// grids over `key_box` (the methods that cast into grids: all but `shared`).
pub(super) fn batch(
    method: Method,
    caster: &Caster,
    key_box: Option<KeyBox>,
    points: &[Point3],
    distribution: &Distribution,
    parts: &mut [Part],
    team: &Team,
) {
    match method {
        Method::Serial => serial::batch(caster, key_box, points, &mut parts[0]),
        Method::Shared => shared::batch(caster, points, &mut parts[0], team),
        Method::Auto => auto::batch(caster, key_box, points, parts, team),
        Method::KdMidpoint | Method::KdBalanced => {
            kd::batch(caster, key_box, points, distribution, parts, team)
        }
    }
}
