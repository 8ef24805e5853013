//! `auto`, octobatch's own method: the scan's short contiguous runs (neighbouring rays, which
//! cross neighbouring cells) cut into one section per thread; each thread casts the runs of its
//! own section into its own part, front to back, and then takes runs from the back of whichever
//! section has the most left, so that a busy or slow thread simply casts fewer runs. No
//! distribution step.

use std::ops::Range;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::batch::cast::Caster;
use crate::batch::grid::KeyBox;
use crate::batch::part::Part;
use crate::batch::team::Team;
use crate::key::Point3;

/// Points per run that `auto` hands to a thread at a time.
const RUN: usize = 256;

/// The runs of one section not yet claimed, `front..back`, packed into one word (front in the
/// low half) so that its owner's claims from the front and the others' from the back never
/// take the same run.
struct Section(AtomicU64);

/// The word of a section's runs left, `runs`, numbered from the scan's first (fewer than 2^32:
/// a scan holds fewer than 2^40 points, 12 TiB of them).
fn pack(runs: Range<u64>) -> u64 {
    runs.start | runs.end << 32
}

/// The first and the end of a section's runs left, from its word.
fn unpack(state: u64) -> (u64, u64) {
    (state & u32::MAX as u64, state >> 32)
}

impl Section {
    /// A section of the runs `runs`, none claimed.
    fn new(runs: Range<u64>) -> Self {
        Self(AtomicU64::new(pack(runs)))
    }

    /// The runs left.
    fn left(&self) -> u64 {
        let (front, back) = unpack(self.0.load(Ordering::Relaxed));
        back - front
    }

    /// Claims the first run left (`from_back`: the last), or `None` when none is.
    fn claim(&self, from_back: bool) -> Option<usize> {
        let mut state = self.0.load(Ordering::Relaxed);
        loop {
            let (front, back) = unpack(state);
            if front == back {
                return None;
            }
            let (next, run) = match from_back {
                true => (pack(front..back - 1), back - 1),
                false => (pack(front + 1..back), front),
            };
            match (self.0).compare_exchange_weak(state, next, Ordering::Relaxed, Ordering::Relaxed)
            {
                Ok(_) => return Some(run as usize),
                Err(now) => state = now,
            }
        }
    }
}

/// The next run for the part that owns `sections[own]`: the first left in its own section, else
/// the last left in the section with the most left; `None` when no section has any.
fn claim(sections: &[Section], own: usize) -> Option<usize> {
    sections[own].claim(false).or_else(|| loop {
        let most = sections.iter().max_by_key(|s| s.left())?;
        if most.left() == 0 {
            return None;
        }
        if let Some(run) = most.claim(true) {
            return Some(run);
        }
    })
}

/// Casts `points` into `parts` on `team`: runs of [`RUN`] points, cut into one section a part;
/// each part takes the runs of its own section from the front, then those of the section with
/// the most left from the back, and casts them with its grid over `key_box`. Each part's rays
/// thus stay mostly in one stretch of the scan, whose cells lie together: a thread's walk
/// writes into about its share of its grid's memory, not all of it, and the threads compete
/// less for the shared cache. (Runs claimed in turn from one counter, until December 2026, cast
/// the corridor scans at 0.05 m in 6 to 17 % more time on two threads, AMD Zen 5.)
pub(super) fn batch(
    caster: &Caster,
    key_box: Option<KeyBox>,
    points: &[Point3],
    parts: &mut [Part],
    team: &Team,
) {
    let runs = points.len().div_ceil(RUN) as u64;
    let n = parts.len().max(1) as u64;
    let sections: Vec<Section> = (0..n)
        .map(|i| Section::new(runs * i / n..runs * (i + 1) / n))
        .collect();
    let sections = &sections;
    let claimed = |own: usize| {
        std::iter::from_fn(move || {
            let run = claim(sections, own)?;
            Some(&points[run * RUN..((run + 1) * RUN).min(points.len())])
        })
    };
    team.for_each_mut(parts, |i, part| part.batch(caster, key_box, claimed(i)));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_run_is_claimed_once_and_a_part_keeps_to_its_section_first() {
        let runs = if cfg!(miri) { 60 } else { 6000 };
        for parts in [1u64, 2, 3, 5] {
            let sections: Vec<Section> = (0..parts)
                .map(|i| Section::new(runs * i / parts..runs * (i + 1) / parts))
                .collect();
            let claimed: Vec<Vec<usize>> = std::thread::scope(|scope| {
                let handles: Vec<_> = (0..parts as usize)
                    .map(|own| {
                        let sections = &sections;
                        scope.spawn(move || std::iter::from_fn(|| claim(sections, own)).collect())
                    })
                    .collect();
                handles.into_iter().map(|h| h.join().unwrap()).collect()
            });
            let mut all: Vec<usize> = claimed.iter().flatten().copied().collect();
            all.sort_unstable();
            assert_eq!(all, (0..runs as usize).collect::<Vec<_>>(), "{parts} parts");
            for (own, runs_of) in claimed.iter().enumerate() {
                // A part's own runs come first, in order, from the front of its section.
                let start = (runs * own as u64 / parts) as usize;
                let own_runs = runs_of
                    .iter()
                    .take_while(|&&r| sections_of(runs, parts, r) == own);
                assert!(own_runs.enumerate().all(|(i, &r)| r == start + i));
            }
        }
        // One part alone takes the runs in scan order.
        let one = [Section::new(0..7)];
        let order: Vec<usize> = std::iter::from_fn(|| claim(&one, 0)).collect();
        assert_eq!(order, (0..7).collect::<Vec<_>>());
    }

    /// The section of `parts` over `runs` runs that holds run `r`.
    fn sections_of(runs: u64, parts: u64, r: usize) -> usize {
        (0..parts)
            .position(|i| (runs * i / parts..runs * (i + 1) / parts).contains(&(r as u64)))
            .unwrap()
    }
}
