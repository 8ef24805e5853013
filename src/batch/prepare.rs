//! Turning a scan into the world-frame points to cast: frame pose, strictness and `discretize`.

use super::team::Team;
use super::{BatchStats, BrickSet};
use crate::error::{Error, ErrorKind, Result};
use crate::key::{KeyMath, Point3};
use crate::scan::{is_finite, Scan};

/// Points per thread, at least, of the frame transform.
const PARALLEL_POINTS: usize = 16_384;

/// The world-frame points to cast: the scan's own points when it has no frame pose and no
/// `discretize`, else `buffer` filled with the transformed (and reduced) points.
///
/// Casting skips and counts non-finite points and out-of-range end points itself, exactly as
/// OctoMap treats them. With `discretize`, the points are reduced to one per voxel, at the voxel
/// centre, with OctoMap's unchecked `coordToKey` as `computeDiscreteUpdate` does: a non-finite or
/// out-of-range point wraps into some cell of the key range, exactly as in OctoMap (such points
/// are counted in `stats`). With `strict`, any non-finite or out-of-range point is an error.
#[allow(clippy::too_many_arguments)]
pub(super) fn points<'a>(
    keys: &KeyMath,
    scan: &Scan<'a>,
    discretize: bool,
    strict: bool,
    team: &Team,
    buffer: &'a mut Vec<Point3>,
    endpoints: &mut BrickSet,
    stats: &mut BatchStats,
) -> Result<&'a [Point3]> {
    let transformed = scan.frame.is_some();
    if let Some(pose) = &scan.frame {
        team.map_into(scan.points, PARALLEL_POINTS, buffer, |&p| pose.transform(p));
    }
    if strict {
        check_strict(keys, scan, if transformed { buffer } else { scan.points })?;
    }
    if !discretize {
        return Ok(if transformed { buffer } else { scan.points });
    }

    // Reduce to voxel centres, in place over the transformed points or into the empty buffer.
    endpoints.clear();
    let n = scan.points.len();
    if !transformed {
        buffer.clear();
        crate::memory::reserve_or_unwind(buffer, n, "the discretized points");
    }
    let mut kept = 0;
    for i in 0..n {
        let p = if transformed {
            buffer[i]
        } else {
            scan.points[i]
        };
        if !is_finite(p) {
            stats.nonfinite_points += 1;
        } else if keys.point_to_key_checked(p).is_none() {
            stats.out_of_range_points += 1;
        }
        let key = keys.point_to_key(p);
        if endpoints.insert_new(key) {
            let centre = keys.key_to_point(key);
            if transformed {
                buffer[kept] = centre;
            } else {
                buffer.push(centre);
            }
            kept += 1;
        }
    }
    buffer.truncate(kept);
    Ok(buffer)
}

/// Fails on the first non-finite or out-of-range point of `points` (world frame).
fn check_strict(keys: &KeyMath, scan: &Scan, points: &[Point3]) -> Result<()> {
    let bad = |p: Point3| !is_finite(p) || keys.point_to_key_checked(p).is_none();
    let Some(i) = points.iter().position(|&p| bad(p)) else {
        return Ok(());
    };
    let nonfinite = points.iter().filter(|&&p| !is_finite(p)).count();
    let out_of_range = points.iter().filter(|&&p| bad(p)).count() - nonfinite;
    let (kind, what) = if is_finite(points[i]) {
        (ErrorKind::OutOfRange, "is outside the key range")
    } else {
        (ErrorKind::InvalidArgument, "is not finite")
    };
    Err(Error::new(
        kind,
        format!(
            "point {i} {:?} {what} (strict mode; {nonfinite} non-finite and {out_of_range} \
             out-of-range points in the scan)",
            scan.points[i]
        ),
    ))
}
