//! Batching: turning a scan into the free and occupied key sets of OctoMap's `computeUpdate`.
//!
//! An [`Updater`] holds the resolution, the [`Options`] (method, threads, strictness) and scratch
//! buffers that repeated calls reuse. [`Updater::compute_update`] validates the scan, applies the
//! frame pose and `discretize`, casts every ray with OctoMap's semantics and returns a [`Batch`]:
//! disjoint free and occupied keys, each sorted in Morton order, with statistics.

mod bricks;
mod cast;
mod distribute;
mod governor;
mod grid;
mod merge;
mod method;
#[cfg(target_arch = "x86_64")]
mod packet;
mod part;
mod prepare;
mod team;

pub use bricks::BrickSet;
pub use distribute::{Distribution, SphericalBox};

use std::sync::OnceLock;
use std::time::Instant;

use crate::error::{Error, Result};
use crate::key::{KeyMath, OcTreeKey, Point3};
use crate::scan::Scan;
use cast::{BoxLimit, Caster};
use governor::Way;
use grid::KeyBox;
pub(crate) use team::Team;

/// How the rays of a scan are distributed over threads and batched.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Method {
    /// The reference: one thread, OctoMap's `computeUpdate` semantics.
    Serial,
    /// OctoMap's own OpenMP scheme: parallel rays, one locked set (the paper's baseline).
    Shared,
    /// The paper's spherical k-d ray distribution with midpoint splits.
    KdMidpoint,
    /// The paper's spherical k-d ray distribution with workload-balanced splits.
    KdBalanced,
    /// The project's own fastest exact method: serial on one thread; otherwise the scan is cut
    /// into short contiguous runs (neighbouring directions, as scanners emit them) that each
    /// thread claims from a shared counter whenever it is free, casting them into its own grid
    /// and brick sets, then the parallel merge. It needs no trigonometry and no workload
    /// estimate, and balances itself. On a busy machine, where its threads do not get their
    /// cores, it runs serially on the calling thread until they do (the same batch; under the
    /// default `OCTOBATCH_WAIT_POLICY`, see the README's "Busy machines").
    #[default]
    Auto,
}

impl Method {
    /// Every method, in the order of the C ABI's `OB_METHOD_*` codes.
    pub const ALL: [Method; 5] = [
        Method::Serial,
        Method::Shared,
        Method::KdMidpoint,
        Method::KdBalanced,
        Method::Auto,
    ];

    /// The method's name as the benchmark and the command line spell it.
    pub fn name(self) -> &'static str {
        match self {
            Method::Serial => "serial",
            Method::Shared => "shared",
            Method::KdMidpoint => "kd_midpoint",
            Method::KdBalanced => "kd_balanced",
            Method::Auto => "auto",
        }
    }

    /// The method called `name` (as [`Method::name`] spells it).
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The method that runs on `threads` threads: this one, except that `auto` on one thread is
    /// serial.
    fn on(self, threads: usize) -> Method {
        match self {
            Method::Auto if threads == 1 => Method::Serial,
            m => m,
        }
    }
}

/// Settings of an [`Updater`] that hold for every scan it batches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Options {
    /// Worker threads; 0 means one per core.
    pub threads: usize,
    /// The batching method.
    pub method: Method,
    /// Reject scans with non-finite or out-of-range points instead of skipping those points.
    pub strict: bool,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            threads: 0,
            method: Method::Auto,
            strict: false,
        }
    }
}

/// The most threads an updater or a map accepts.
pub const MAX_THREADS: usize = 1024;

impl Options {
    /// The threads to run with: `threads`, or one per core for 0. The check that `Updater::new`
    /// and `Map::new` share: fails when `threads` exceeds [`MAX_THREADS`].
    pub(crate) fn resolved_threads(&self) -> Result<usize> {
        match self.threads {
            0 => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
            n if n > MAX_THREADS => Err(Error::invalid(format!(
                "threads must be at most {MAX_THREADS}, got {n}"
            ))),
            n => Ok(n),
        }
    }
}

/// An axis-aligned box in world coordinates (OctoMap's `setBBXMin`/`setBBXMax`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundingBox {
    /// The minimum corner.
    pub min: Point3,
    /// The maximum corner.
    pub max: Point3,
}

/// Per-scan settings: OctoMap's `maxrange`, `discretize` and bounding-box limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateParams {
    /// Rays longer than this are cut there and add no occupied cell; negative means no limit.
    pub maxrange: f64,
    /// Reduce the end points to one per voxel, at the voxel centre (`computeDiscreteUpdate`).
    pub discretize: bool,
    /// Limit the update to this box, as `OcTree::useBBXLimit(true)`.
    pub bbx: Option<BoundingBox>,
}

impl Default for UpdateParams {
    fn default() -> Self {
        Self {
            maxrange: -1.0,
            discretize: false,
            bbx: None,
        }
    }
}

/// Counts and timings of one batch (the C ABI's `ob_batch_stats`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BatchStats {
    /// Points handed in.
    pub points: u64,
    /// Rays cast (after `discretize`, one per distinct end voxel).
    pub rays: u64,
    /// Points OctoMap skips: non-finite, or with an end point outside the key range (the sum of
    /// the next two). With `discretize`, OctoMap's unchecked `coordToKey` wraps such points into
    /// cells instead of skipping them, and octobatch does the same, so they are cast.
    pub skipped_points: u64,
    /// Of the skipped points, those with a NaN or infinite coordinate.
    pub nonfinite_points: u64,
    /// Of the skipped points, those whose end point lies outside the key range. Such a point adds
    /// no occupied cell; beyond `maxrange` its cut ray still adds free cells, as in OctoMap.
    /// (Finite coordinates beyond the `i32` range count here too.)
    pub out_of_range_points: u64,
    /// Rays cut at `maxrange`.
    pub clipped_rays: u64,
    /// Free cells traversed, counted with duplicates.
    pub traversed_cells: u64,
    /// Distinct free keys in the batch.
    pub free_keys: u64,
    /// Distinct occupied keys in the batch.
    pub occupied_keys: u64,
    /// Keys found by more than one thread: free keys traversed by several threads plus occupied
    /// keys that ended rays of several threads (0 for one thread).
    pub cross_thread_duplicates: u64,
    /// Threads that worked on the batch.
    pub threads: u32,
    /// Seconds spent preparing and distributing the rays.
    pub distribute_seconds: f64,
    /// Seconds spent casting rays and batching keys.
    pub batch_seconds: f64,
    /// Seconds spent merging and sorting the keys.
    pub merge_seconds: f64,
}

/// What one thread did for a batch (the C ABI's `ob_thread_stats`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ThreadStats {
    /// Rays the thread cast.
    pub rays: u64,
    /// Its estimated workload: the key distances of its rays (see `Distribution::workloads`).
    pub workload: u64,
    /// Free cells it traversed, with duplicates.
    pub traversed_cells: u64,
    /// Seconds it spent casting and batching.
    pub seconds: f64,
}

/// The free keys of one brick of a batch (8 x 8 x 8 cells, the subtree of a node at depth 13):
/// the Morton code of its first cell, and its cells as bit `morton & 511` of each key (word
/// `w` the cells below the brick node's child `w`, byte `q` of it those below that child's child
/// `q`, bit `i` of the byte its leaf `i`).
pub(crate) type FreeBrick = (u64, [u64; 8]);

/// The result of batching one scan: disjoint free and occupied keys, each in Morton order.
#[derive(Clone, Debug, Default)]
pub struct Batch {
    /// The free keys, listed by the merge or, for a map's batch, on first use.
    free: OnceLock<Vec<OcTreeKey>>,
    /// The free keys brick by brick, in the same order: each brick that holds some.
    free_bricks: Vec<FreeBrick>,
    occupied: Vec<OcTreeKey>,
    resolution: f64,
    stats: BatchStats,
    threads: Vec<ThreadStats>,
}

impl Batch {
    /// An empty batch.
    pub fn new() -> Self {
        Self::default()
    }

    /// The free keys, in ascending Morton order, none of them occupied. (A [`crate::Map`]'s
    /// batch lists them on the first call: the map applies them brick by brick.)
    ///
    /// # Panics
    /// With [`crate::ErrorKind::OutOfMemory`] as the payload, where memory for that list runs
    /// out.
    pub fn free(&self) -> &[OcTreeKey] {
        self.free.get_or_init(|| bricks::keys_of(&self.free_bricks))
    }

    /// The free keys brick by brick (the same keys as [`Batch::free`], in the same order), for
    /// applying them a brick at a time.
    pub(crate) fn free_bricks(&self) -> &[FreeBrick] {
        &self.free_bricks
    }

    /// The occupied keys, in ascending Morton order.
    pub fn occupied(&self) -> &[OcTreeKey] {
        &self.occupied
    }

    /// The resolution of the updater that filled the batch last, in metres (0 while it was never
    /// filled): its keys are cells of that size.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Counts and timings.
    pub fn stats(&self) -> &BatchStats {
        &self.stats
    }

    /// What each thread did (one entry for the serial and shared methods).
    pub fn thread_stats(&self) -> &[ThreadStats] {
        &self.threads
    }

    /// Completes the batch's statistics from `stats` (the counts of preparing, the timings and
    /// the duplicates) and the counts of `parts`, and its threads' statistics. A thread's workload
    /// is its estimated one where `distribution` distributed the rays up front, else the cells it
    /// traversed.
    fn finish(
        &mut self,
        parts: &[part::Part],
        distribution: Option<&Distribution>,
        mut stats: BatchStats,
        free_keys: usize,
    ) {
        self.threads.clear();
        for (t, part) in parts.iter().enumerate() {
            let c = &part.counts;
            stats.rays += c.rays;
            stats.clipped_rays += c.clipped;
            stats.traversed_cells += c.traversed;
            stats.nonfinite_points += c.nonfinite;
            stats.out_of_range_points += c.out_of_range;
            self.threads.push(ThreadStats {
                rays: c.rays,
                workload: distribution.map_or(c.traversed, |d| d.workload_of(t)),
                traversed_cells: c.traversed,
                seconds: part.seconds,
            });
        }
        stats.skipped_points = stats.nonfinite_points + stats.out_of_range_points;
        stats.free_keys = free_keys as u64;
        stats.occupied_keys = self.occupied.len() as u64;
        self.stats = stats;
    }
}

/// The key box of the grids that the rays of `points` are cast into with `method` on `parts`
/// parts, or `None` where they are cast into brick sets only: with the `shared` method, with a
/// bounding-box limit, without AVX2, or where the box is too large (see [`KeyBox::of_scan`]).
fn grid_box(
    method: Method,
    caster: &Caster,
    points: &[Point3],
    parts: usize,
    team: &Team,
) -> Option<KeyBox> {
    if method == Method::Shared || caster.limit.is_some() || !avx2() {
        return None;
    }
    KeyBox::of_scan(
        &caster.keys,
        caster.origin,
        caster.maxrange,
        points,
        parts,
        team,
    )
}

/// Scratch space that stays with an [`Updater`] between calls.
#[derive(Debug, Default)]
struct Scratch {
    points: Vec<Point3>,
    endpoints: BrickSet,
    parts: Vec<part::Part>,
    merge: merge::MergeScratch,
    distribution: Distribution,
    /// Whether `distribution` describes the last batch.
    distributed: bool,
}

/// Whether the AVX2 code runs (rays cast in packets, the key box's bounds, the merge's row
/// unions): on x86-64 CPUs with AVX2, BMI2 and POPCNT, unless the environment variable
/// `OCTOBATCH_SCALAR` is set (to anything but `0`), which makes every path the scalar one that
/// other CPUs (ARM boards) run, for testing it on x86. Decided once per process.
pub(crate) fn avx2() -> bool {
    static AVX2: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *AVX2.get_or_init(|| {
        let forced_scalar = std::env::var_os("OCTOBATCH_SCALAR").is_some_and(|v| v != "0");
        #[cfg(target_arch = "x86_64")]
        let cpu = std::is_x86_feature_detected!("avx2")
            && std::is_x86_feature_detected!("bmi2")
            && std::is_x86_feature_detected!("popcnt");
        #[cfg(not(target_arch = "x86_64"))]
        let cpu = false;
        cpu && !forced_scalar
    })
}

/// Computes OctoMap-exact key batches for one resolution.
///
/// One `Updater` is used by one thread at a time. It works with a team of its
/// [`Options::threads`]: the calling thread and workers of its own, which spin for a fraction of
/// a millisecond after each step before they sleep, as OpenMP's threads do. It keeps its buffers
/// between calls.
pub struct Updater {
    keys: KeyMath,
    options: Options,
    threads: usize,
    team: Team,
    /// A team of the calling thread alone, for the batches that the governor runs alone.
    alone: Team,
    /// Whether the next `auto` batch runs on the team or alone (see `governor.rs`).
    governor: governor::Governor,
    /// Whether the last batch ran alone.
    ran_alone: bool,
    /// Whether the merge lists the free keys (else [`Batch::free`] does, from the bricks, when
    /// asked).
    list_free_keys: bool,
    scratch: Scratch,
}

impl std::fmt::Debug for Updater {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Updater")
            .field("resolution", &self.keys.resolution())
            .field("options", &self.options)
            .field("threads", &self.threads)
            .finish_non_exhaustive()
    }
}

impl Updater {
    /// An updater for cells of `resolution` metres.
    ///
    /// Fails when the resolution is not finite and positive, when `threads` exceeds
    /// [`MAX_THREADS`], or when its threads cannot be started.
    pub fn new(resolution: f64, options: Options) -> Result<Self> {
        Self::with_team(resolution, options, false)
    }

    /// An updater for a [`crate::Map`], which applies its batches brick by brick on the same
    /// team: the team has all of its threads also where its method casts on one (the serial
    /// method), and a batch lists its free keys only when they are asked for.
    pub(crate) fn for_map(resolution: f64, options: Options) -> Result<Self> {
        Self::with_team(resolution, options, true)
    }

    /// [`Updater::new`], or [`Updater::for_map`] with `for_map`.
    fn with_team(resolution: f64, options: Options, for_map: bool) -> Result<Self> {
        let keys = KeyMath::new(resolution)?;
        let threads = options.resolved_threads()?;
        // The serial path (serial, or auto on one thread) needs no workers.
        let serial = options.method.on(threads) == Method::Serial;
        let team = Team::new(if serial && !for_map { 1 } else { threads })?;
        Ok(Self {
            keys,
            options,
            threads,
            team,
            alone: Team::new(1)?,
            governor: governor::Governor::default(),
            ran_alone: false,
            list_free_keys: !for_map,
            scratch: Scratch::default(),
        })
    }

    /// The key math of this updater's resolution.
    pub fn keys(&self) -> &KeyMath {
        &self.keys
    }

    /// The cell size in metres.
    pub fn resolution(&self) -> f64 {
        self.keys.resolution()
    }

    /// The options this updater was made with.
    pub fn options(&self) -> &Options {
        &self.options
    }

    /// The number of threads it works with (`threads = 0` resolved to the cores).
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// How the rays of the last batch were distributed over threads, for the methods that
    /// distribute them up front (`kd_midpoint`, `kd_balanced`).
    pub fn distribution(&self) -> Option<&Distribution> {
        self.scratch
            .distributed
            .then_some(&self.scratch.distribution)
    }

    /// Its team of threads (one member where it needs no workers).
    pub(crate) fn team(&self) -> &Team {
        &self.team
    }

    /// Whether the last batch ran on the calling thread alone: the `auto` method on a busy
    /// machine (see [`Method::Auto`]).
    pub fn ran_alone(&self) -> bool {
        self.ran_alone
    }

    /// Whether the governor watches this updater's batches: the `auto` method on several
    /// threads.
    fn governed(&self) -> bool {
        self.options.method == Method::Auto && self.threads > 1
    }

    /// For parallel work of a caller on this updater's team (a map's `insertPointCloudRays`):
    /// whether it runs on the team now or alone, as the busy-machine governor decides for the
    /// `auto` method's batches (always on the team for the other methods). Report its end with
    /// [`Updater::governed_end`].
    pub(crate) fn governed_start(&mut self) -> bool {
        !self.governed() || self.governor.choose(self.team.share_times()) == Way::Team
    }

    /// Takes the machine for busy, as the governor does when a batch's threads do not get their
    /// cores (for tests).
    #[cfg(test)]
    pub(crate) fn assume_busy(&mut self) {
        self.governor.assume_busy();
    }

    /// Ends the work begun with [`Updater::governed_start`], which ran on the team where `team`:
    /// the governor learns from the team's share times whether its members got their cores.
    pub(crate) fn governed_end(&mut self, team: bool) {
        if self.governed() {
            let way = if team { Way::Team } else { Way::Solo };
            self.governor.record(way, self.team.share_times());
        }
    }

    /// Lets the updater's idle threads sleep at once instead of spinning for the next scan: for
    /// a caller that goes on to parallel work of its own, such as applying the batch to a map.
    pub fn rest(&self) {
        self.team.rest();
    }

    /// Batches `scan` into a new [`Batch`].
    pub fn compute_update(&mut self, scan: &Scan, params: &UpdateParams) -> Result<Batch> {
        let mut batch = Batch::new();
        self.compute_update_into(scan, params, &mut batch)?;
        Ok(batch)
    }

    /// Batches `scan` into `batch`, reusing its buffers. On failure `batch` is left unchanged,
    /// except when memory runs out ([`crate::ErrorKind::OutOfMemory`]): then it is emptied.
    pub fn compute_update_into(
        &mut self,
        scan: &Scan,
        params: &UpdateParams,
        batch: &mut Batch,
    ) -> Result<()> {
        let r = crate::memory::catch(|| self.compute_update_unguarded(scan, params, batch));
        if r.as_ref()
            .is_err_and(|e| e.kind() == crate::ErrorKind::OutOfMemory)
        {
            *batch = Batch::new();
        }
        r
    }

    /// [`Updater::compute_update_into`], unwinding when memory runs out.
    fn compute_update_unguarded(
        &mut self,
        scan: &Scan,
        params: &UpdateParams,
        batch: &mut Batch,
    ) -> Result<()> {
        let start = Instant::now();
        let caster = self.caster(scan, params)?;
        // `auto` on several threads runs alone while they do not get their cores.
        let governed = self.governed();
        let way = match governed {
            true => self.governor.choose(self.team.share_times()),
            false => Way::Team,
        };
        self.ran_alone = way == Way::Solo;
        let (method, threads) = match way {
            Way::Team => (self.options.method.on(self.threads), self.threads),
            Way::Solo => (Method::Serial, 1),
        };
        let mut stats = BatchStats {
            points: scan.points.len() as u64,
            threads: match method {
                Method::Serial => 1,
                _ => threads as u32,
            },
            ..BatchStats::default()
        };
        let Scratch {
            points: buffer,
            endpoints,
            parts: all_parts,
            merge: merge_scratch,
            distribution,
            distributed,
        } = &mut self.scratch;
        let keys = &self.keys;
        let team = match way {
            Way::Team => &self.team,
            Way::Solo => &self.alone,
        };
        let parts = method::parts(method, threads);
        if all_parts.len() < parts {
            all_parts.resize_with(parts, Default::default);
        }
        let parts = &mut all_parts[..parts];
        *distributed = matches!(method, Method::KdMidpoint | Method::KdBalanced);
        let points = prepare::points(
            keys,
            scan,
            params.discretize,
            self.options.strict,
            team,
            buffer,
            endpoints,
            &mut stats,
        )?;
        let key_box = grid_box(method, &caster, points, parts.len(), team);
        method::distribute(method, &caster, points, team, distribution);
        stats.distribute_seconds = start.elapsed().as_secs_f64();

        let batched = Instant::now();
        method::batch(method, &caster, key_box, points, distribution, parts, team);
        stats.batch_seconds = batched.elapsed().as_secs_f64();

        let merged = Instant::now();
        // The list of the last batch's free keys, for its memory.
        let mut free = batch.free.take().unwrap_or_default();
        let (duplicates, free_keys) = merge::merge(
            parts,
            team,
            merge_scratch,
            self.list_free_keys.then_some(&mut free),
            &mut batch.free_bricks,
            &mut batch.occupied,
        );
        if self.list_free_keys {
            batch.free = OnceLock::from(free);
        }
        stats.cross_thread_duplicates = duplicates;
        stats.merge_seconds = merged.elapsed().as_secs_f64();
        batch.finish(
            parts,
            distributed.then_some(&*distribution),
            stats,
            free_keys,
        );
        batch.resolution = keys.resolution();
        if governed {
            self.governor.record(way, self.team.share_times());
        }
        Ok(())
    }

    /// Checks the scan's origin and the parameters and sets up casting.
    fn caster(&self, scan: &Scan, params: &UpdateParams) -> Result<Caster> {
        if let Some(pose) = &scan.frame {
            pose.validate()?;
        }
        if params.maxrange.is_nan() {
            return Err(Error::invalid("maxrange is NaN"));
        }
        let origin = scan.world_origin();
        if !crate::scan::is_finite(origin) {
            return Err(Error::invalid(format!(
                "sensor origin {origin:?} is not finite"
            )));
        }
        let key_origin = self.keys.point_to_key_checked(origin).ok_or_else(|| {
            Error::out_of_range(format!(
                "sensor origin {origin:?} is outside the key range at resolution {}",
                self.resolution()
            ))
        })?;
        let limit = match &params.bbx {
            None => None,
            Some(b) => Some(BoxLimit {
                min: b.min,
                max: b.max,
                key_min: self.box_key(b.min, "minimum")?,
                key_max: self.box_key(b.max, "maximum")?,
            }),
        };
        Ok(Caster {
            keys: self.keys,
            origin,
            key_origin,
            maxrange: params.maxrange,
            limit,
        })
    }

    fn box_key(&self, corner: Point3, which: &str) -> Result<OcTreeKey> {
        if !crate::scan::is_finite(corner) {
            return Err(Error::invalid(format!(
                "bounding box {which} {corner:?} is not finite"
            )));
        }
        self.keys.point_to_key_checked(corner).ok_or_else(|| {
            Error::out_of_range(format!(
                "bounding box {which} {corner:?} is outside the key range"
            ))
        })
    }
}
