//! The threads of an [`super::Updater`]: a team, as OpenMP runs a parallel region. The calling
//! thread is member 0 and works beside `threads - 1` workers of its own, which spin for a short
//! while after each job before they sleep.
//!
//! A batch runs several short parallel steps (prepare, cast, merge), a few milliseconds in all.
//! Handing each of them to a pool and waiting to be woken cost tens of microseconds per scan
//! where waking a thread is slow (as in virtual machines): the caller slept while the workers
//! worked, and each step woke sleeping threads. In a team the caller starts its share at once,
//! a worker that is still spinning starts its share within a fraction of a microsecond, and the
//! caller waits for the last one by spinning, on a core that has no other work.
//!
//! Spinning pays only on cores that are free. Where other processes compete for the cores (a
//! robot's other nodes), a spinning thread burns the time slice that the competitor or its own
//! teammate needed, and a preempted member holds up the whole step. So the team watches for
//! that: a member that was preempted (an involuntary context switch, from `getrusage`) during
//! its share or its spin marks the machine busy, and for [`BUSY_HOLD`] afterwards no member
//! spins: idle workers sleep at once, and the caller sleeps until the last share is done, woken
//! by the member that finishes it. `OCTOBATCH_WAIT_POLICY` overrides this, as OpenMP's
//! `OMP_WAIT_POLICY` does: `active` always spins (where threads <= cores), `passive` never does,
//! `auto` (the default) adapts.

use std::any::Any;
use std::mem::MaybeUninit;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::error::{Error, Result};

/// How long an idle worker spins before it sleeps, and the caller spins before it yields: the
/// gaps between the steps of a batch, and between scans handed in one after another, are far
/// shorter.
const SPIN: Duration = Duration::from_micros(200);

/// How long after a member was preempted no member spins (in the `auto` wait policy).
const BUSY_HOLD: Duration = Duration::from_millis(250);

/// The low bits of [`TeamState::taken`] that count the shares taken (more than [`crate::batch::MAX_THREADS`]).
const SLOT_BITS: u32 = 16;
/// The shares taken, in [`TeamState::taken`].
const SLOT_MASK: u64 = (1 << SLOT_BITS) - 1;

/// Whether waiting members spin: OpenMP's `OMP_WAIT_POLICY`, from `OCTOBATCH_WAIT_POLICY`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum WaitPolicy {
    /// Spin, unless a member was preempted lately.
    Auto,
    /// Spin (where there are no more members than cores).
    Active,
    /// Never spin: sleep at once.
    Passive,
}

impl WaitPolicy {
    /// The policy that `OCTOBATCH_WAIT_POLICY` names (`auto`, `active` or `passive`, in any case;
    /// anything else, or nothing, is `auto`). Read once per process.
    fn from_env() -> WaitPolicy {
        static POLICY: std::sync::OnceLock<WaitPolicy> = std::sync::OnceLock::new();
        *POLICY.get_or_init(|| {
            let value = std::env::var("OCTOBATCH_WAIT_POLICY").unwrap_or_default();
            match value.to_ascii_lowercase().as_str() {
                "active" => WaitPolicy::Active,
                "passive" => WaitPolicy::Passive,
                _ => WaitPolicy::Auto,
            }
        })
    }
}

/// The involuntary context switches of the calling thread so far (0 where the system does not
/// count them per thread).
fn preemptions() -> u64 {
    // Not under Miri, which cannot call getrusage (scripts/sanitizers.sh).
    #[cfg(all(target_os = "linux", not(miri)))]
    {
        let mut usage = std::mem::MaybeUninit::<libc::rusage>::zeroed();
        // SAFETY: `usage` is valid for writes of a `rusage`; RUSAGE_THREAD asks for this thread.
        if unsafe { libc::getrusage(libc::RUSAGE_THREAD, usage.as_mut_ptr()) } == 0 {
            // SAFETY: getrusage filled it in.
            return unsafe { usage.assume_init() }.ru_nivcsw as u64;
        }
    }
    0
}

/// The CPU time of the calling thread so far, in nanoseconds (`None` where it cannot be read).
fn thread_cpu_ns() -> Option<u64> {
    // Not under Miri, which cannot call clock_gettime for thread clocks.
    #[cfg(all(unix, not(miri)))]
    {
        let mut t = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `t` is valid for writes of a `timespec`.
        if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) } == 0 {
            return Some(t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64);
        }
    }
    None
}

/// A job for every member: called once with each member's index.
type Job<'a> = &'a (dyn Fn(usize) + Sync);

/// The rayon alternative of the comparison benchmark (feature `rayon-team`).
#[cfg(feature = "rayon-team")]
mod rayon_team {
    use super::Job;
    use crate::error::{Error, Result};

    /// A rayon pool and how a step runs on it.
    pub(super) enum Pool {
        /// `OCTOBATCH_TEAM=rayon-scope`: `threads - 1` pool threads; the caller runs share 0
        /// inside `in_place_scope`, which spawns the other shares.
        Scope(rayon::ThreadPool),
        /// `OCTOBATCH_TEAM=rayon-broadcast`: `threads` pool threads, each running the share of
        /// its index (`broadcast`) while the caller waits.
        Broadcast(rayon::ThreadPool),
    }

    impl Pool {
        /// The pool that `OCTOBATCH_TEAM` asks for, or `None` for the library's own team.
        pub(super) fn from_env(threads: usize) -> Result<Option<Pool>> {
            let mode = std::env::var("OCTOBATCH_TEAM").unwrap_or_default();
            let pool = |n: usize| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n.max(1))
                    .build()
                    .map_err(|e| Error::invalid(format!("cannot start a rayon pool: {e}")))
            };
            Ok(match mode.as_str() {
                "rayon-scope" if threads > 1 => Some(Pool::Scope(pool(threads - 1)?)),
                "rayon-broadcast" if threads > 1 => Some(Pool::Broadcast(pool(threads)?)),
                _ => None,
            })
        }

        /// Runs `job(share)` for every share `0..threads`.
        pub(super) fn run(&self, threads: usize, job: Job) {
            match self {
                Pool::Scope(pool) => pool.in_place_scope(|scope| {
                    for share in 1..threads {
                        scope.spawn(move |_| job(share));
                    }
                    job(0);
                }),
                Pool::Broadcast(pool) => {
                    pool.broadcast(|context| job(context.index()));
                }
            }
        }
    }
}

/// A job whose lifetime [`Team::run`] vouches for.
#[derive(Clone, Copy)]
struct JobRef(*const (dyn Fn(usize) + Sync + 'static));

// SAFETY: the job is `Sync`, and `Team::run` keeps it alive until every worker is done with it.
unsafe impl Send for JobRef {}

/// What the members share.
struct TeamState {
    /// The current job; workers read it after they see a new generation in `taken`.
    job: Mutex<Option<JobRef>>,
    /// The shares of the current job that were taken: its generation in the high 48 bits and,
    /// in the low [`SLOT_BITS`], the number of shares taken so far (from 1: share 0 is the
    /// caller's). A worker takes the next share by incrementing it, if it is still the
    /// current job's and some share is left; the caller closes it after its own share by
    /// taking all the rest, which it then runs itself.
    taken: AtomicU64,
    /// Workers that have finished the share they took of the current job.
    left: AtomicUsize,
    /// Workers asleep on `wake` (so that the caller signals only when someone sleeps).
    sleeping: AtomicUsize,
    /// Set when the team is dropped.
    stop: AtomicBool,
    /// Set by [`Team::rest`] until the next job: idle workers sleep without spinning.
    rest: AtomicBool,
    /// The lock `wake` sleeps on.
    lock: Mutex<()>,
    wake: Condvar,
    /// The first panic of a worker during the current job.
    panic: Mutex<Option<Box<dyn Any + Send>>>,
    /// Whether waiting members may spin (not when there are more members than cores, nor
    /// under the passive policy).
    spin: bool,
    /// Whether preemptions stop the spinning for a while (the auto policy).
    adapt: bool,
    /// When the team was made, the time base of `busy_until`.
    epoch: Instant,
    /// Until when (nanoseconds after `epoch`) no member spins, since one was preempted.
    busy_until: AtomicU64,
    /// The wall time of the members' shares so far, and the CPU time the members got in them
    /// (nanoseconds, under the auto policy): on a busy machine they get less than they ran.
    share_wall: AtomicU64,
    share_cpu: AtomicU64,
    /// Set while the caller sleeps on `finished` for the workers' shares.
    caller_asleep: AtomicBool,
    /// What a worker that finishes its share signals, when the caller sleeps.
    finished: Condvar,
    /// Set while [`Team::run`] runs (a nested call is refused).
    running: AtomicBool,
}

/// Clears [`TeamState::running`] when a run ends, returning or unwinding.
struct Running<'a>(&'a AtomicBool);

impl Drop for Running<'_> {
    fn drop(&mut self) {
        self.0.store(false, Ordering::Release);
    }
}

/// A team of `threads` members: the thread that calls [`Team::run`] and `threads - 1` workers.
///
/// In a process `fork()`ed from the one that made it, the workers do not exist (a child has only
/// the thread that forked): there the calling thread runs every member's share itself, one after
/// another, which gives the same result, and dropping the team leaves the workers' handles alone.
pub(crate) struct Team {
    shared: Arc<TeamState>,
    workers: Vec<JoinHandle<()>>,
    /// The members, the caller included.
    members: usize,
    /// With the feature `rayon-team` and `OCTOBATCH_TEAM` set: the rayon pool that runs the
    /// steps instead of the workers (which then do not exist), for the comparison benchmark.
    #[cfg(feature = "rayon-team")]
    rayon: Option<rayon_team::Pool>,
    /// The process that made the team.
    pid: u32,
    /// The caller's preemptions at the end of its last share.
    preempted: AtomicU64,
}

impl std::fmt::Debug for Team {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Team")
            .field("threads", &self.threads())
            .finish_non_exhaustive()
    }
}

/// Locks `mutex`, also where a panic poisoned it (the team catches panics and goes on).
fn lock<T>(mutex: &Mutex<T>) -> MutexGuard<'_, T> {
    mutex
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl Team {
    /// A team of `threads` members (at least one; one has no workers).
    pub fn new(threads: usize) -> Result<Team> {
        let threads = threads.max(1);
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let policy = WaitPolicy::from_env();
        let shared = Arc::new(TeamState {
            job: Mutex::new(None),
            taken: AtomicU64::new(0),
            left: AtomicUsize::new(0),
            sleeping: AtomicUsize::new(0),
            stop: AtomicBool::new(false),
            rest: AtomicBool::new(false),
            lock: Mutex::new(()),
            wake: Condvar::new(),
            panic: Mutex::new(None),
            spin: threads <= cores && policy != WaitPolicy::Passive,
            adapt: policy == WaitPolicy::Auto,
            epoch: Instant::now(),
            busy_until: AtomicU64::new(0),
            share_wall: AtomicU64::new(0),
            share_cpu: AtomicU64::new(0),
            caller_asleep: AtomicBool::new(false),
            finished: Condvar::new(),
            running: AtomicBool::new(false),
        });
        let mut team = Team {
            shared,
            workers: Vec::with_capacity(threads - 1),
            members: threads,
            #[cfg(feature = "rayon-team")]
            rayon: rayon_team::Pool::from_env(threads)?,
            pid: std::process::id(),
            preempted: AtomicU64::new(preemptions()),
        };
        #[cfg(feature = "rayon-team")]
        if team.rayon.is_some() {
            return Ok(team);
        }
        for member in 1..threads {
            let shared = Arc::clone(&team.shared);
            let worker = std::thread::Builder::new()
                .name(format!("octobatch-{member}"))
                .spawn(move || work(&shared, threads))
                .map_err(|e| Error::invalid(format!("cannot start {threads} threads: {e}")))?;
            team.workers.push(worker);
        }
        Ok(team)
    }

    /// The number of members.
    pub fn threads(&self) -> usize {
        self.members
    }

    /// The wall time of the members' shares so far and the CPU time they got in them, in
    /// nanoseconds (under the `auto` wait policy; always zero under the others). Where the
    /// members get their cores the two grow alike; on a busy machine the CPU time lags.
    pub fn share_times(&self) -> (u64, u64) {
        let s = &self.shared;
        (
            s.share_wall.load(Ordering::Relaxed),
            s.share_cpu.load(Ordering::Relaxed),
        )
    }

    /// Whether this process is a `fork()`ed child of the one that made the team.
    fn forked(&self) -> bool {
        std::process::id() != self.pid
    }

    /// Calls `job(share)` once for every share `0..threads`, `job(0)` on this thread, and returns
    /// when all calls have returned. A panic of any call is resumed here, after all of them
    /// returned.
    ///
    /// Each worker that is awake takes the next share; when the caller has done its own, it takes
    /// every share that no worker has taken yet and runs it itself. So a worker that a busy
    /// machine keeps from its core holds up the job only when it took a share before: the
    /// caller never waits for a worker just to learn that it has nothing to do. The shares run
    /// once each, but not each on a thread of its own.
    ///
    /// A job must not call `run` again: a nested run would hand the workers a new job while they
    /// still run this one. It panics instead (before touching the team).
    pub fn run(&self, job: Job) {
        #[cfg(feature = "rayon-team")]
        if let Some(pool) = &self.rayon {
            return pool.run(self.members, job);
        }
        if self.workers.is_empty() {
            return job(0);
        }
        if self.forked() {
            return (0..self.threads()).for_each(job);
        }
        if self.shared.running.swap(true, Ordering::Acquire) {
            panic!("Team::run called from one of its own jobs");
        }
        let _running = Running(&self.shared.running);
        let shared = &*self.shared;
        // SAFETY: only the lifetime is erased; this function does not return (nor unwind)
        // before every worker that took a share has finished calling the job (`left` has
        // reached the shares the workers took), and no worker takes one after the caller
        // closed the job.
        let erased = unsafe { std::mem::transmute::<Job, Job<'static>>(job) };
        *lock(&shared.job) = Some(JobRef(erased));
        shared.rest.store(false, Ordering::Relaxed);
        shared.left.store(0, Ordering::SeqCst);
        let generation = shared.generation() + 1;
        shared
            .taken
            .store(generation << SLOT_BITS | 1, Ordering::SeqCst);
        if shared.sleeping.load(Ordering::SeqCst) > 0 {
            let _guard = lock(&shared.lock);
            shared.wake.notify_all();
        }
        let mut mine = shared.timed(|| catch_unwind(AssertUnwindSafe(|| job(0))));
        let now = preemptions();
        if now != self.preempted.swap(now, Ordering::Relaxed) {
            shared.note_busy();
        }
        // Close the job: the shares no worker has taken are the caller's.
        let threads = self.threads() as u64;
        let first_untaken = shared
            .taken
            .swap(generation << SLOT_BITS | threads, Ordering::SeqCst)
            & SLOT_MASK;
        for share in first_untaken..threads {
            let result = shared.timed(|| catch_unwind(AssertUnwindSafe(|| job(share as usize))));
            if mine.is_ok() {
                mine = result;
            }
        }
        let workers = first_untaken as usize - 1;
        let started = Instant::now();
        let spin = shared.may_spin();
        while shared.left.load(Ordering::Acquire) < workers {
            if spin && started.elapsed() < SPIN {
                std::hint::spin_loop();
                continue;
            }
            // Sleep until the worker that finishes the last share wakes this thread.
            let mut guard = lock(&shared.lock);
            shared.caller_asleep.store(true, Ordering::SeqCst);
            while shared.left.load(Ordering::SeqCst) < workers {
                guard = shared
                    .finished
                    .wait(guard)
                    .unwrap_or_else(|poisoned| poisoned.into_inner());
            }
            shared.caller_asleep.store(false, Ordering::SeqCst);
        }
        *lock(&shared.job) = None;
        let theirs = lock(&shared.panic).take();
        if let Err(payload) = mine {
            resume_unwind(payload);
        }
        if let Some(payload) = theirs {
            resume_unwind(payload);
        }
    }

    /// Lets the idle workers sleep at once instead of spinning, until the next job: for a caller
    /// that goes on to other parallel work.
    pub fn rest(&self) {
        self.shared.rest.store(true, Ordering::Relaxed);
    }

    /// Calls `task(i, &mut items[i])` for every item, the members taking items in turn.
    pub fn for_each_mut<T: Send>(&self, items: &mut [T], task: impl Fn(usize, &mut T) + Sync) {
        if self.members == 1 || items.len() <= 1 {
            return items.iter_mut().enumerate().for_each(|(i, t)| task(i, t));
        }
        let next = AtomicUsize::new(0);
        let items = Items(items.as_mut_ptr(), items.len());
        self.run(&|_| loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            // SAFETY: every index comes from the counter once.
            match unsafe { items.claim(i) } {
                Some(item) => task(i, item),
                None => break,
            }
        });
    }

    /// Sets `out` to `f` of each of `input`, in chunks of at least `min` items. Unwinds with
    /// [`crate::memory::OutOfMemory`] when `out` cannot hold `input.len()` items.
    pub fn map_into<A: Sync, B: Send>(
        &self,
        input: &[A],
        min: usize,
        out: &mut Vec<B>,
        f: impl Fn(&A) -> B + Sync,
    ) {
        out.clear();
        crate::memory::reserve_or_unwind(out, input.len(), "a per-point array");
        let size = input.len().div_ceil(4 * self.threads()).max(min).max(1);
        // Written straight into the room beyond `out`'s (none of it filled first).
        let room = &mut out.spare_capacity_mut()[..input.len()];
        let mut chunks: Vec<&mut [MaybeUninit<B>]> = room.chunks_mut(size).collect();
        self.for_each_mut(&mut chunks, |c, chunk| {
            let from = &input[c * size..];
            chunk.iter_mut().zip(from).for_each(|(b, a)| {
                b.write(f(a));
            });
        });
        // SAFETY: the chunks cover the first `input.len()` elements of the room, and every
        // element of every chunk was written above (a panic there would not get here).
        unsafe { out.set_len(input.len()) };
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        if self.forked() {
            // The workers live in the parent only: there is nothing to stop or join here.
            std::mem::forget(std::mem::take(&mut self.workers));
            return;
        }
        self.shared.stop.store(true, Ordering::SeqCst);
        {
            let _guard = lock(&self.shared.lock);
            self.shared.wake.notify_all();
        }
        for worker in self.workers.drain(..) {
            // A worker catches the panics of jobs, so it cannot end in one.
            let _ = worker.join();
        }
    }
}

impl TeamState {
    /// Whether a waiting member spins now: where the team may spin at all, and (under the auto
    /// policy) no member was preempted within [`BUSY_HOLD`].
    fn may_spin(&self) -> bool {
        self.spin && !self.busy()
    }

    /// Whether (under the auto policy) a member was preempted within [`BUSY_HOLD`].
    fn busy(&self) -> bool {
        self.adapt
            && (self.epoch.elapsed().as_nanos() as u64) < self.busy_until.load(Ordering::Relaxed)
    }

    /// Runs a member's share `f`, adding its wall and CPU time to the totals (under the auto
    /// policy).
    fn timed<R>(&self, f: impl FnOnce() -> R) -> R {
        let before = match self.adapt {
            true => thread_cpu_ns().map(|cpu| (Instant::now(), cpu)),
            false => None,
        };
        let r = f();
        if let Some((start, cpu)) = before {
            let wall = start.elapsed().as_nanos() as u64;
            let cpu = thread_cpu_ns().map_or(wall, |now| now.saturating_sub(cpu));
            self.share_wall.fetch_add(wall, Ordering::Relaxed);
            self.share_cpu.fetch_add(cpu.min(wall), Ordering::Relaxed);
        }
        r
    }

    /// Records that a member was preempted: the cores are taken by other work.
    fn note_busy(&self) {
        if self.adapt {
            let until = (self.epoch.elapsed() + BUSY_HOLD).as_nanos() as u64;
            self.busy_until.fetch_max(until, Ordering::Relaxed);
        }
    }

    /// The generation of the current job, bumped for every job (the high bits of `taken`).
    fn generation(&self) -> u64 {
        self.taken.load(Ordering::SeqCst) >> SLOT_BITS
    }

    /// Takes the next share of the job of `generation`, if that is still the current job and
    /// a share is left.
    fn take_share(&self, generation: u64, threads: u64) -> Option<usize> {
        let mut taken = self.taken.load(Ordering::SeqCst);
        loop {
            let share = taken & SLOT_MASK;
            if taken >> SLOT_BITS != generation || share >= threads {
                return None;
            }
            match self.taken.compare_exchange_weak(
                taken,
                taken + 1,
                Ordering::SeqCst,
                Ordering::SeqCst,
            ) {
                Ok(_) => return Some(share as usize),
                Err(now) => taken = now,
            }
        }
    }

    /// Counts one worker's share done, and wakes the caller if it sleeps.
    fn share_done(&self) {
        self.left.fetch_add(1, Ordering::SeqCst);
        if self.caller_asleep.load(Ordering::SeqCst) {
            let _guard = lock(&self.lock);
            self.finished.notify_one();
        }
    }
}

/// The items of [`Team::for_each_mut`], each handed out once.
struct Items<T>(*mut T, usize);

// SAFETY: the items are `Send`, and each is handed to one member only (see `claim`).
unsafe impl<T: Send> Sync for Items<T> {}

impl<T> Items<T> {
    /// Item `i`, or `None` past the end.
    ///
    /// # Safety
    /// Each `i` may be claimed once, while the slice is borrowed.
    #[allow(clippy::mut_from_ref)]
    unsafe fn claim(&self, i: usize) -> Option<&mut T> {
        // SAFETY: `i < len` is within the slice, and the caller claims every index once, so no
        // two references to one item exist.
        (i < self.1).then(|| unsafe { &mut *self.0.add(i) })
    }
}

/// The loop of a worker of a team of `threads`: wait for a job, take a share of it if one is
/// left, run it, report it done.
fn work(shared: &TeamState, threads: usize) {
    let mut seen = 0;
    let mut preempted = preemptions();
    while let Some(generation) = next_job(shared, seen) {
        seen = generation;
        let Some(share) = shared.take_share(generation, threads as u64) else {
            continue;
        };
        let job = lock(&shared.job).expect("a job comes with its generation");
        // SAFETY: `Team::run` keeps the job alive until every share taken is done.
        let job = unsafe { &*job.0 };
        if let Err(payload) = shared.timed(|| catch_unwind(AssertUnwindSafe(|| job(share)))) {
            lock(&shared.panic).get_or_insert(payload);
        }
        // Preempted during its share or its spin before it: the cores are busy.
        let now = preemptions();
        if now != std::mem::replace(&mut preempted, now) {
            shared.note_busy();
        }
        shared.share_done();
    }
}

/// Waits until the generation is no longer `seen`: spinning first, then asleep. `None` when the
/// team stops.
fn next_job(shared: &TeamState, seen: u64) -> Option<u64> {
    let started = Instant::now();
    loop {
        if shared.stop.load(Ordering::SeqCst) {
            return None;
        }
        let generation = shared.generation();
        if generation != seen {
            return Some(generation);
        }
        if !shared.rest.load(Ordering::Relaxed) && started.elapsed() < SPIN && shared.may_spin() {
            std::hint::spin_loop();
            continue;
        }
        let mut guard = lock(&shared.lock);
        shared.sleeping.fetch_add(1, Ordering::SeqCst);
        while shared.generation() == seen && !shared.stop.load(Ordering::SeqCst) {
            guard = shared
                .wake
                .wait(guard)
                .unwrap_or_else(|poisoned| poisoned.into_inner());
        }
        shared.sleeping.fetch_sub(1, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_member_runs_the_job_once() {
        for threads in [1, 2, 3, 7] {
            let team = Team::new(threads).unwrap();
            assert_eq!(team.threads(), threads);
            for _ in 0..50 {
                let calls: Vec<AtomicUsize> = (0..threads).map(|_| AtomicUsize::new(0)).collect();
                team.run(&|m| {
                    calls[m].fetch_add(1, Ordering::Relaxed);
                });
                assert!(calls.iter().all(|c| c.load(Ordering::Relaxed) == 1));
            }
        }
    }

    #[test]
    fn the_caller_runs_the_shares_no_worker_took() {
        // Far more members than cores: most workers are not running when the caller finishes
        // its share, and it runs theirs. Every share runs once all the same.
        let (threads, jobs) = if cfg!(miri) { (6, 10) } else { (64, 200) };
        let team = Team::new(threads).unwrap();
        let caller = std::thread::current().id();
        let mut by_caller = 0;
        for _ in 0..jobs {
            let calls: Vec<AtomicUsize> = (0..threads).map(|_| AtomicUsize::new(0)).collect();
            let mine = AtomicUsize::new(0);
            team.run(&|share| {
                calls[share].fetch_add(1, Ordering::Relaxed);
                if share > 0 && std::thread::current().id() == caller {
                    mine.fetch_add(1, Ordering::Relaxed);
                }
            });
            assert!(calls.iter().all(|c| c.load(Ordering::Relaxed) == 1));
            by_caller += mine.load(Ordering::Relaxed);
        }
        if !cfg!(miri) {
            assert!(by_caller > 0, "the caller ran no worker's share");
        }
        // A closed job hands out no share, not even to a worker that saw it late.
        let generation = team.shared.generation();
        assert_eq!(team.shared.take_share(generation, threads as u64), None);
        assert_eq!(team.shared.take_share(generation - 1, threads as u64), None);
    }

    #[test]
    fn items_and_maps_are_handed_out_once() {
        for threads in [1, 2, 5] {
            let team = Team::new(threads).unwrap();
            let mut items = vec![0u32; 1000];
            team.for_each_mut(&mut items, |i, item| *item += i as u32 + 1);
            assert!(items.iter().enumerate().all(|(i, &v)| v == i as u32 + 1));
            let mut out = Vec::new();
            for (n, min) in [(0, 1), (1, 1), (999, 7), (10_000, 4096)] {
                let input: Vec<u64> = (0..n).collect();
                team.map_into(&input, min, &mut out, |&x| x * 3);
                assert_eq!(out, input.iter().map(|x| x * 3).collect::<Vec<_>>());
            }
            // A map that unwinds leaves `out` empty, not half written.
            let input: Vec<u64> = (0..5000).collect();
            let unwound = catch_unwind(AssertUnwindSafe(|| {
                team.map_into(&input, 100, &mut out, |&x| {
                    assert_ne!(x, 4321, "a failing item");
                    x
                })
            }));
            assert!(unwound.is_err() && out.is_empty());
        }
    }

    #[test]
    fn workers_sleep_and_wake() {
        let team = Team::new(3).unwrap();
        let total = AtomicUsize::new(0);
        for round in 0..4 {
            std::thread::sleep(SPIN * 5);
            team.run(&|m| {
                total.fetch_add(m + 1, Ordering::Relaxed);
            });
            if round % 2 == 0 {
                team.rest();
            }
        }
        assert_eq!(total.load(Ordering::Relaxed), 4 * 6);
    }

    #[test]
    fn a_panic_is_resumed_after_every_member_returned() {
        let team = Team::new(3).unwrap();
        for panicking in [0, 2] {
            let done = AtomicUsize::new(0);
            let result = catch_unwind(AssertUnwindSafe(|| {
                team.run(&|m| {
                    if m == panicking {
                        panic!("member {m}");
                    }
                    std::thread::sleep(Duration::from_millis(2));
                    done.fetch_add(1, Ordering::Relaxed);
                })
            }));
            let payload = result.expect_err("the panic comes back");
            let message = payload.downcast_ref::<String>().unwrap();
            assert_eq!(message, &format!("member {panicking}"));
            assert_eq!(done.load(Ordering::Relaxed), 2);
        }
        // The team works on after panics.
        let calls = AtomicUsize::new(0);
        team.run(&|_| {
            calls.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(calls.load(Ordering::Relaxed), 3);
    }

    #[test]
    fn a_preemption_stops_the_spinning_and_the_caller_sleeps_for_a_slow_share() {
        let team = Team::new(3).unwrap();
        let spins = team.shared.may_spin();
        team.shared.note_busy();
        if team.shared.adapt {
            assert!(
                !team.shared.may_spin(),
                "no spinning right after a preemption"
            );
        } else {
            assert_eq!(
                team.shared.may_spin(),
                spins,
                "the fixed policies do not adapt"
            );
        }
        for _ in 0..3 {
            let done = AtomicUsize::new(0);
            team.run(&|m| {
                if m == 2 {
                    // Far longer than SPIN: the caller goes to sleep and is woken.
                    std::thread::sleep(SPIN * 10);
                }
                done.fetch_add(1, Ordering::Relaxed);
            });
            assert_eq!(done.load(Ordering::Relaxed), 3);
        }
    }

    #[test]
    fn a_nested_run_is_refused() {
        let team = Team::new(3).unwrap();
        for nesting in [0, 2] {
            let result = catch_unwind(AssertUnwindSafe(|| {
                team.run(&|m| {
                    if m == nesting {
                        team.run(&|_| {});
                    }
                })
            }));
            let payload = result.expect_err("the nested run panics");
            let message = payload.downcast_ref::<&str>().copied().unwrap_or_default();
            assert_eq!(message, "Team::run called from one of its own jobs");
        }
        let calls = AtomicUsize::new(0);
        team.run(&|_| {
            calls.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(calls.load(Ordering::Relaxed), 3);
    }
}
