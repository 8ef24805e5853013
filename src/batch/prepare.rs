//! Turning a scan into the world-frame points to cast: frame pose, validation and `discretize`.

use super::{BatchStats, BrickSet};
use crate::error::{Error, ErrorKind, Result};
use crate::key::{KeyMath, Point3};
use crate::scan::{is_finite, Scan};

/// Fills `points` with the points to cast and counts the skipped ones in `stats`.
///
/// Non-finite points are skipped (OctoMap casts nothing for them). With `discretize`, end points
/// outside the key range are skipped too, and the others are reduced to one per voxel, at the
/// voxel centre (`computeDiscreteUpdate`). Without it, out-of-range points stay: OctoMap still
/// casts their ray when `maxrange` cuts it. With `strict`, any skipped or out-of-range point is an
/// error instead.
pub(super) fn prepare_points(
    keys: &KeyMath,
    scan: &Scan,
    discretize: bool,
    strict: bool,
    points: &mut Vec<Point3>,
    endpoints: &mut BrickSet,
    stats: &mut BatchStats,
) -> Result<()> {
    points.clear();
    points.reserve(scan.points.len());
    match &scan.frame {
        Some(pose) => points.extend(scan.points.iter().map(|&p| pose.transform(p))),
        None => points.extend_from_slice(scan.points),
    }

    endpoints.clear();
    let mut failure = None;
    let mut kept = 0;
    for i in 0..points.len() {
        let p = points[i];
        let key = keys.point_to_key_checked(p);
        if !is_finite(p) {
            stats.nonfinite_points += 1;
            failure.get_or_insert((i, ErrorKind::InvalidArgument, "is not finite"));
            continue;
        }
        if key.is_none() {
            stats.out_of_range_points += 1;
            failure.get_or_insert((i, ErrorKind::OutOfRange, "is outside the key range"));
            if discretize {
                continue;
            }
        }
        if discretize {
            let key = key.expect("checked above");
            if !endpoints.insert_new(key) {
                continue;
            }
            points[kept] = keys.key_to_point(key);
        } else {
            points[kept] = p;
        }
        kept += 1;
    }
    points.truncate(kept);
    stats.skipped_points = stats.nonfinite_points + stats.out_of_range_points;

    match failure {
        Some((i, kind, what)) if strict => Err(Error::new(
            kind,
            format!(
                "point {i} {:?} {what} (strict mode; {} non-finite and {} out-of-range points in the scan)",
                scan.points[i], stats.nonfinite_points, stats.out_of_range_points
            ),
        )),
        _ => Ok(()),
    }
}
