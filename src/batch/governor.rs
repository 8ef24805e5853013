//! Whether an [`super::Updater`]'s next `auto` batch runs on its team of threads or on the
//! calling thread alone.
//!
//! Threads pay only where they get cores. On a busy machine they may not: under the scheduler's
//! autogroups each session gets its share of the cores however many threads it runs, so two
//! threads share the time one would have had, every step of the parallel path waits for its
//! slowest (preempted) member, and the work that only the parallel path does (the threads'
//! parts and their merge; in a [`crate::Map`], the apply's task copies) is pure cost. So the
//! governor watches how much CPU time the team's members got in their shares of a team batch,
//! against the wall time the shares took ([`crate::batch::Team::share_times`]). Where they got
//! less than [`BUSY_SHARE`] of it, the updater runs its batches alone (the serial method: the
//! same batch; a map then applies it serially too), and tries the team again after [`PROBE`]
//! batches, then after ever longer runs while the machine stays busy; a team batch whose members
//! got their cores ends the busy spell. The verdict is the machine's, so a new updater starts
//! from the last one of any in the process. On a quiet machine every batch runs on the team.

use std::sync::atomic::{AtomicU32, Ordering};

/// The fraction of their shares' wall time below which the members' CPU time marks the machine
/// busy (on a quiet machine they get nearly all of it; with a competitor per core, about half
/// to two thirds).
const BUSY_SHARE: f64 = 0.8;

/// While busy, a batch runs on the team after `PROBE` batches alone, to learn whether the spell
/// is over; after every probe that finds the machine still busy the wait doubles, up to
/// [`MAX_PROBE`].
const PROBE: u32 = 8;

/// The longest wait between probes, in batches.
const MAX_PROBE: u32 = 64;

/// The wait of the last verdict of any updater in this process (0: quiet), where new ones start.
static LAST_WAIT: AtomicU32 = AtomicU32::new(0);

/// How a batch runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Way {
    /// On the updater's team of threads.
    Team,
    /// On the calling thread alone (the serial method).
    Solo,
}

/// The governor of one updater: the batches to run alone before the next team batch (0 on a
/// quiet machine), those run alone since the last one, and the team's share times when the
/// batch under way began.
#[derive(Clone, Debug)]
pub(crate) struct Governor {
    /// Batches to run alone between team batches: 0 when the last team batch found the members
    /// on their cores.
    wait: u32,
    /// Batches run alone since the last team batch.
    alone: u32,
    /// The team's share times (wall, CPU) when the batch under way began.
    mark: (u64, u64),
    /// Where the verdicts go for new updaters to start from ([`LAST_WAIT`]).
    verdicts: &'static AtomicU32,
}

impl Default for Governor {
    /// A governor that starts from the last verdict in this process.
    fn default() -> Self {
        Governor::starting_from(&LAST_WAIT)
    }
}

impl Governor {
    /// A governor that starts from the last verdict in `verdicts`, and leaves its own there.
    fn starting_from(verdicts: &'static AtomicU32) -> Self {
        Governor {
            wait: verdicts.load(Ordering::Relaxed),
            alone: 0,
            mark: (0, 0),
            verdicts,
        }
    }

    /// The way the next batch runs, given the team's [`crate::batch::Team::share_times`] now.
    pub fn choose(&mut self, share_times: (u64, u64)) -> Way {
        self.mark = share_times;
        if self.alone >= self.wait {
            self.alone = 0;
            Way::Team
        } else {
            self.alone += 1;
            Way::Solo
        }
    }

    /// Takes the machine for busy from now on, as a team batch whose members got too little of
    /// their time would: the next [`PROBE`] batches run alone (for tests).
    #[cfg(test)]
    pub fn assume_busy(&mut self) {
        self.wait = PROBE;
        self.alone = 0;
    }

    /// Records that a batch ran `way`; `share_times` are the team's after it.
    pub fn record(&mut self, way: Way, share_times: (u64, u64)) {
        let wall = share_times.0.wrapping_sub(self.mark.0);
        let cpu = share_times.1.wrapping_sub(self.mark.1);
        if way == Way::Solo || wall == 0 {
            return;
        }
        let busy = (cpu as f64) < BUSY_SHARE * wall as f64;
        self.wait = match busy {
            false => 0,
            true => (self.wait * 2).clamp(PROBE, MAX_PROBE),
        };
        self.verdicts.store(self.wait, Ordering::Relaxed);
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

    #[test]
    fn busy_spells_run_alone_and_probe_ever_more_rarely() {
        static VERDICTS: AtomicU32 = AtomicU32::new(0);
        let mut g = Governor::starting_from(&VERDICTS);
        let mut clock = (0, 0);
        // Quiet: every batch on the team.
        assert!(run(&mut g, &mut clock, 20, 0.98)
            .iter()
            .all(|&w| w == Way::Team));
        // Busy: the first batch finds it out, then probes after 8, 16, 32, 64, 64 batches.
        let ways = run(&mut g, &mut clock, 1 + 9 + 17 + 33 + 65 + 65, 0.5);
        let team: Vec<usize> = (ways.iter().enumerate())
            .filter_map(|(i, &w)| (w == Way::Team).then_some(i))
            .collect();
        assert_eq!(team, [0, 9, 26, 59, 124, 189]);
        // A new governor starts from the last verdict: busy.
        assert_eq!(Governor::starting_from(&VERDICTS).choose(clock), Way::Solo);
        // Quiet again: the next probe ends the spell.
        let ways = run(&mut g, &mut clock, 70, 0.98);
        let first = ways.iter().position(|&w| w == Way::Team).unwrap();
        assert!(ways[first..].iter().all(|&w| w == Way::Team), "{ways:?}");
        // A team without share times (not the auto policy) always stays on the team.
        static QUIET: AtomicU32 = AtomicU32::new(0);
        let mut g = Governor::starting_from(&QUIET);
        for _ in 0..10 {
            assert_eq!(g.choose((0, 0)), Way::Team);
            g.record(Way::Team, (0, 0));
        }
    }
}
