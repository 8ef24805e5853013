//! `serial`, the reference: every ray cast in scan order on the calling thread into one part.

use crate::batch::cast::Caster;
use crate::batch::grid::KeyBox;
use crate::batch::part::Part;
use crate::key::Point3;

/// Casts `points`, in order, into `part`, with its grid over `key_box`.
pub(super) fn batch(caster: &Caster, key_box: Option<KeyBox>, points: &[Point3], part: &mut Part) {
    part.batch(caster, key_box, std::iter::once(points));
}
