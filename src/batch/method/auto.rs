//! `auto`, octobatch's own method: short contiguous runs of the scan (neighbouring rays, which
//! cross neighbouring cells), each claimed by whichever thread is free, and cast into that
//! thread's own part; no distribution step, and a busy or slow thread simply claims fewer runs.

use std::sync::atomic::{AtomicUsize, Ordering};

use crate::batch::cast::Caster;
use crate::batch::grid::KeyBox;
use crate::batch::part::Part;
use crate::batch::team::Team;
use crate::key::Point3;

/// Points per run that `auto` hands to a thread at a time.
const RUN: usize = 256;

/// Casts `points` into `parts` on `team`: short contiguous runs of the scan, each claimed by
/// whichever member is free (a shared counter), and cast into that member's own part, with its
/// grid over `key_box`.
pub(super) fn batch(
    caster: &Caster,
    key_box: Option<KeyBox>,
    points: &[Point3],
    parts: &mut [Part],
    team: &Team,
) {
    let next = AtomicUsize::new(0);
    let runs = points.chunks(RUN);
    let claimed = || std::iter::from_fn(|| runs.clone().nth(next.fetch_add(1, Ordering::Relaxed)));
    team.for_each_mut(parts, |_, part| part.batch(caster, key_box, claimed()));
}
