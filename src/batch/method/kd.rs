//! `kd_midpoint` and `kd_balanced`, the paper's methods: the rays distributed over the threads by
//! a k-d tree over their spherical coordinates ([`crate::batch::distribute`]), split at the middle
//! or where the workload divides, then each thread casts its own cluster into its own part.

use crate::batch::cast::Caster;
use crate::batch::distribute::Distribution;
use crate::batch::grid::KeyBox;
use crate::batch::part::Part;
use crate::batch::team::Team;
use crate::key::Point3;

/// Casts each thread's rays of `distribution` into its own part, with its grid over `key_box`,
/// on `team`.
pub(super) fn batch(
    caster: &Caster,
    key_box: Option<KeyBox>,
    points: &[Point3],
    distribution: &Distribution,
    parts: &mut [Part],
    team: &Team,
) {
    team.for_each_mut(parts, |t, part| {
        let rays = distribution.rays_of(t).iter();
        part.batch(
            caster,
            key_box,
            rays.map(|&i| std::slice::from_ref(&points[i as usize])),
        )
    });
}
