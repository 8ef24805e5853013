//! Whether an [`super::Updater`]'s next `auto` batch runs on its team of threads or on the
//! calling thread alone.
//!
//! Threads pay only where they get cores. On a busy machine they may not: under the scheduler's
//! autogroups each session gets its share of the cores however many threads it runs, so two
//! threads share the time one would have had, every step of the parallel path waits for its
//! slowest (preempted) member, and the work that only the parallel path does (the threads'
//! parts and their merge; in a [`crate::Map`], the apply's top walks) is pure cost. So the
//! governor watches how much CPU time the team's members got in their shares of a team batch,
//! against the wall time the shares took ([`crate::batch::Team::share_times`]). Where they got
//! less than [`BUSY_SHARE`] of it in [`STRIKES`] team batches in a row (one alone may be a
//! hiccup: a page-fault storm, a kernel thread), the updater runs its batches alone (the serial
//! method: the same batch; a map then applies it serially too), and tries the team again after
//! [`PROBE`] batches, then after ever longer runs while the machine stays busy; a team batch
//! whose members got their cores ends the busy spell. The verdict is the machine's, so the spell
//! and the batches run alone in it are counted for the whole process ([`Verdicts`]): a new
//! updater goes on with them, and updaters that live for a batch or two (one per scan) probe as
//! one long-lived updater would, instead of each running alone from the verdict it found. On a
//! quiet machine every batch runs on the team.

use std::sync::atomic::{AtomicU32, Ordering};

/// The fraction of their shares' wall time below which the members' CPU time marks the machine
/// busy (on a quiet machine they get nearly all of it; with a competitor per core, about half
/// to two thirds).
const BUSY_SHARE: f64 = 0.8;

/// Team batches in a row whose members got less than [`BUSY_SHARE`] of their time that start a
/// busy spell.
const STRIKES: u32 = 2;

/// While busy, a batch runs on the team after `PROBE` batches alone, to learn whether the spell
/// is over; after every probe that finds the machine still busy the wait doubles, up to
/// [`MAX_PROBE`].
const PROBE: u32 = 8;

/// The longest wait between probes, in batches.
const MAX_PROBE: u32 = 64;

/// The verdicts of the updaters of a process (for the real ones, [`VERDICTS`]), relaxed atomics,
/// as updaters on several threads may share them.
#[derive(Debug)]
pub(crate) struct Verdicts {
    /// Batches to run alone between team batches: 0 while the members get their cores.
    wait: AtomicU32,
    /// Batches run alone since the last team batch.
    alone: AtomicU32,
    /// Team batches in a row, up to the last, whose members got too little of their time.
    strikes: AtomicU32,
}

impl Verdicts {
    /// A quiet machine.
    const fn new() -> Self {
        Verdicts {
            wait: AtomicU32::new(0),
            alone: AtomicU32::new(0),
            strikes: AtomicU32::new(0),
        }
    }
}

/// The verdicts of this process's updaters.
static VERDICTS: Verdicts = Verdicts::new();

/// How a batch runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Way {
    /// On the updater's team of threads.
    Team,
    /// On the calling thread alone (the serial method).
    Solo,
}

/// The governor of one updater: the team's share times when the batch under way began, and
/// where the verdicts go.
#[derive(Clone, Debug)]
pub(crate) struct Governor {
    /// The team's share times (wall, CPU) when the batch under way began.
    mark: (u64, u64),
    /// The process's verdicts ([`VERDICTS`]).
    verdicts: &'static Verdicts,
}

impl Default for Governor {
    /// A governor that goes on with the verdicts of this process.
    fn default() -> Self {
        Governor::with(&VERDICTS)
    }
}

impl Governor {
    /// A governor that goes on with the verdicts of `verdicts`.
    fn with(verdicts: &'static Verdicts) -> Self {
        Governor {
            mark: (0, 0),
            verdicts,
        }
    }

    /// The way the next batch runs, given the team's [`crate::batch::Team::share_times`] now.
    pub fn choose(&mut self, share_times: (u64, u64)) -> Way {
        self.mark = share_times;
        let v = self.verdicts;
        if v.alone.load(Ordering::Relaxed) >= v.wait.load(Ordering::Relaxed) {
            v.alone.store(0, Ordering::Relaxed);
            Way::Team
        } else {
            v.alone.fetch_add(1, Ordering::Relaxed);
            Way::Solo
        }
    }

    /// Takes the machine for busy from now on, as team batches whose members got too little of
    /// their time would: the next [`PROBE`] batches run alone (for tests). The governor then
    /// goes on with verdicts of the tests that assume a busy machine, so that the other tests'
    /// updaters go on as before.
    #[cfg(test)]
    pub fn assume_busy(&mut self) {
        static BUSY: Verdicts = Verdicts::new();
        BUSY.wait.store(PROBE, Ordering::Relaxed);
        BUSY.alone.store(0, Ordering::Relaxed);
        self.verdicts = &BUSY;
    }

    /// Records that a batch ran `way`; `share_times` are the team's after it.
    pub fn record(&mut self, way: Way, share_times: (u64, u64)) {
        let wall = share_times.0.wrapping_sub(self.mark.0);
        let cpu = share_times.1.wrapping_sub(self.mark.1);
        if way == Way::Solo || wall == 0 {
            return;
        }
        let v = self.verdicts;
        let busy = (cpu as f64) < BUSY_SHARE * wall as f64;
        let strikes = match busy {
            false => 0,
            true => v.strikes.load(Ordering::Relaxed).saturating_add(1),
        };
        v.strikes.store(strikes, Ordering::Relaxed);
        let wait = v.wait.load(Ordering::Relaxed);
        // In a spell, a busy probe doubles the wait; out of one, it takes STRIKES to start one.
        let wait = match busy {
            false => 0,
            true if wait > 0 || strikes >= STRIKES => (wait * 2).clamp(PROBE, MAX_PROBE),
            true => 0,
        };
        v.wait.store(wait, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs `batches` batches on `g`, the team's members getting `share` of their wall time;
    /// the ways they ran.
    fn run(g: &mut Governor, clock: &mut (u64, u64), batches: usize, share: f64) -> Vec<Way> {
        (0..batches)
            .map(|_| {
                let way = g.choose(*clock);
                if way == Way::Team {
                    clock.0 += 1_000_000;
                    clock.1 += (1_000_000.0 * share) as u64;
                }
                g.record(way, *clock);
                way
            })
            .collect()
    }

    /// The batches among `ways` that ran on the team.
    fn team(ways: &[Way]) -> Vec<usize> {
        (ways.iter().enumerate())
            .filter_map(|(i, &w)| (w == Way::Team).then_some(i))
            .collect()
    }

    #[test]
    fn busy_spells_run_alone_and_probe_ever_more_rarely() {
        static VERDICTS: Verdicts = Verdicts::new();
        let mut g = Governor::with(&VERDICTS);
        let mut clock = (0, 0);
        // Quiet: every batch on the team.
        assert!(run(&mut g, &mut clock, 20, 0.98)
            .iter()
            .all(|&w| w == Way::Team));
        // One busy batch is a hiccup: the next runs on the team, and so on.
        let ways = run(&mut g, &mut clock, 1, 0.5);
        assert_eq!(run(&mut g, &mut clock, 5, 0.98), [Way::Team; 5], "{ways:?}");
        // Busy: the second batch in a row finds it out, then probes after 8, 16, 32, 64, 64
        // batches.
        let ways = run(&mut g, &mut clock, 2 + 9 + 17 + 33 + 65 + 65, 0.5);
        assert_eq!(team(&ways), [0, 1, 10, 27, 60, 125, 190]);
        // A new governor goes on with the spell: alone, and its batches count towards the
        // process's next probe, 64 batches after the last.
        let mut new = Governor::with(&VERDICTS);
        let ways = run(&mut new, &mut clock, 65, 0.5);
        assert_eq!(team(&ways), [64]);
        // Updaters that live for one batch each probe as one long-lived updater.
        let ways: Vec<Way> = (0..65)
            .flat_map(|_| run(&mut Governor::with(&VERDICTS), &mut clock, 1, 0.5))
            .collect();
        assert_eq!(team(&ways), [64]);
        // Quiet again: the next probe ends the spell.
        let ways = run(&mut g, &mut clock, 70, 0.98);
        let first = ways.iter().position(|&w| w == Way::Team).unwrap();
        assert!(ways[first..].iter().all(|&w| w == Way::Team), "{ways:?}");
        // A team without share times (not the auto policy) always stays on the team.
        static QUIET: Verdicts = Verdicts::new();
        let mut g = Governor::with(&QUIET);
        for _ in 0..10 {
            assert_eq!(g.choose((0, 0)), Way::Team);
            g.record(Way::Team, (0, 0));
        }
    }
}
