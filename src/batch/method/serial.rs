//! `serial`, the reference: every ray cast in scan order on the calling thread into one part.

use crate::batch::cast::Caster;
use crate::batch::part::Part;
use crate::key::Point3;

/// Casts `points`, in order, into `part`.
pub(super) fn batch(caster: &Caster, points: &[Point3], part: &mut Part) {
    part.batch(caster, points.iter().copied());
}
