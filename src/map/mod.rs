//! [`Map`]: a Rust-owned occupancy octree with the semantics of `octomap::OcTree`, bit for bit.
//!
//! The map holds float log-odds in a depth-16 octree over OctoMap's key space and reproduces
//! OctoMap 1.9's `OcTree`: `updateNode` with its early return at the clamping bounds, node
//! creation, expansion of pruned nodes, clamping, automatic pruning and inner nodes holding the
//! maximum of their children; `insertPointCloud` (the [`Updater`]'s batch applied as OctoMap
//! applies it); `prune`, `expand`, `toMaxLikelihood`, `updateInnerOccupancy`; the queries
//! `search`, `castRay`, the sizes and extents; the bounding-box limit; change detection; leaf
//! iteration; and `.bt`/`.ot` files byte for byte (see [`crate::io::octree`]).
//!
//! Differences from OctoMap are in speed and memory only:
//! * nodes live in an arena of 64-byte blocks of eight children addressed by `u32` (no heap
//!   allocation per node, no pointers);
//! * a batch is applied in Morton order, merging its free and occupied keys, with each inner node
//!   finalized once (`src/map/update.rs`); the tree is the one OctoMap builds key by key;
//! * with several threads, a batch is applied in parallel over disjoint subtrees
//!   (`src/map/parallel.rs`), with the same result for every thread count.
//!
//! One deliberate difference in behaviour: OctoMap's `leaf_bbx_iterator` over a box with a corner
//! outside the key range still yields the root once; [`Map::leaves_in_box`] yields nothing.
//!
//! Leaves come in OctoMap's order: depth first, children 0..7 (child index = x bit + 2 y bit +
//! 4 z bit), as [`Leaves`] describes.
//!
//! A `Map` is used by one thread at a time; it batches and applies on one team of threads, its
//! [`Updater`]'s.

mod cell_sort;
pub(crate) mod data;
mod edit;
mod iter;
mod nodes;
mod ops;
mod pages;
pub(crate) mod parallel;
mod query;
mod rays;
pub(crate) mod store;
mod update;

pub use data::{Clock, ColorOp, MapKind};
pub use iter::{Leaf, Leaves, TreeNode, TreeNodes};
pub use nodes::NodeHandle;
pub use query::{NodeInfo, RayHit};
pub use store::{Rgb, Stamp};

use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::time::Instant;

use crate::batch::{Batch, BoundingBox, Options, UpdateParams, Updater};
use crate::error::{Error, Result};
use crate::key::{KeyMath, OcTreeKey, Point3};
use crate::scan::{Pose, Scan};
use data::{with_data, Data, WalkOp};
use store::{Arena, Nodes};
use update::{Bounds, Changes, FreeCells, Mode};

/// OctoMap's `logodds(p)`: `float(log(p / (1 - p)))`.
pub fn logodds(probability: f64) -> f32 {
    (probability / (1.0 - probability)).ln() as f32
}

/// OctoMap's `probability(l)`: `1 - 1 / (1 + exp(l))`.
pub fn probability(logodds: f64) -> f64 {
    1.0 - (1.0 / (1.0 + logodds.exp()))
}

/// OctoMap's occupancy parameters as the tree uses them: float log-odds (the C ABI's
/// `ob_occupancy`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Occupancy {
    /// Added to a cell for a hit (`logodds(prob_hit)`).
    pub prob_hit_log: f32,
    /// Added to a cell for a miss (`logodds(prob_miss)`).
    pub prob_miss_log: f32,
    /// A node is occupied when its log-odds is at least this.
    pub occupancy_thres_log: f32,
    /// Lower clamping bound.
    pub clamping_thres_min_log: f32,
    /// Upper clamping bound.
    pub clamping_thres_max_log: f32,
}

/// The occupancy parameters as probabilities, as they were last set (OctoMap keeps only the
/// log-odds; these let a copy into an `octomap::OcTree` reproduce them exactly). The C ABI's
/// `ob_probabilities`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Probabilities {
    /// Probability of a hit being occupied (default 0.7).
    pub hit: f64,
    /// Probability of a miss being occupied (default 0.4).
    pub miss: f64,
    /// Occupancy threshold (default 0.5).
    pub occupancy: f64,
    /// Lower clamping threshold (default 0.1192).
    pub clamping_min: f64,
    /// Upper clamping threshold (default 0.971).
    pub clamping_max: f64,
}

impl Default for Probabilities {
    fn default() -> Self {
        Self {
            hit: 0.7,
            miss: 0.4,
            occupancy: 0.5,
            clamping_min: 0.1192,
            clamping_max: 0.971,
        }
    }
}

impl Occupancy {
    /// The five values, in field order.
    fn values(&self) -> [f32; 5] {
        [
            self.prob_hit_log,
            self.prob_miss_log,
            self.occupancy_thres_log,
            self.clamping_thres_min_log,
            self.clamping_thres_max_log,
        ]
    }

    /// True when a value is `-0.0`, which clamping and updates can put into the tree.
    pub(crate) fn has_negative_zero(&self) -> bool {
        self.values()
            .iter()
            .any(|v| v.to_bits() == (-0.0f32).to_bits())
    }
}

impl Probabilities {
    fn to_logodds(self) -> Occupancy {
        Occupancy {
            prob_hit_log: logodds(self.hit),
            prob_miss_log: logodds(self.miss),
            occupancy_thres_log: logodds(self.occupancy),
            clamping_thres_min_log: logodds(self.clamping_min),
            clamping_thres_max_log: logodds(self.clamping_max),
        }
    }
}

/// Timing of the last batch applied to a map.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ApplyStats {
    /// Seconds spent applying the keys to the tree.
    pub seconds: f64,
    /// Subtrees the keys were split into (1: serial).
    pub tasks: usize,
}

/// A bounding box as OctoMap's `OccupancyOcTreeBase` keeps it: corners and their keys.
#[derive(Clone, Copy, Debug, Default)]
struct Bbx {
    min: Point3,
    max: Point3,
    min_key: OcTreeKey,
    max_key: OcTreeKey,
    enabled: bool,
}

/// The key math of a map of `resolution`: as [`KeyMath::new`], and also failing where
/// `1 / resolution` overflows (OctoMap's `resolution_factor`).
fn key_math(resolution: f64) -> Result<KeyMath> {
    let keys = KeyMath::new(resolution)?;
    if !(1.0 / resolution).is_finite() {
        let message = format!("resolution {resolution} is too small");
        return Err(Error::invalid(message));
    }
    Ok(keys)
}

/// An occupancy octree with the semantics and files of `octomap::OcTree`.
///
/// One `Map` is used by one thread at a time; different maps may be used from many threads.
///
/// ```
/// use octobatch::{Map, Options};
///
/// let mut map = Map::new(0.1, Options::default()).unwrap();
/// let points = [[1.0f32, 0.0, 0.0], [0.0, 2.0, 0.5]];
/// // OcTree::insertPointCloud(scan, origin, maxrange = -1, lazy_eval = false, discretize = false)
/// map.insert_point_cloud(&points, [0.0; 3], -1.0, false, false).unwrap();
/// let end = map.search_point([1.0, 0.0, 0.0], 0).unwrap();
/// assert!(end.occupancy() > 0.5);
/// let on_the_way = map.search_point([0.5, 0.0, 0.0], 0).unwrap();
/// assert!(on_the_way.occupancy() < 0.5);
/// // The .bt bytes of OcTree::writeBinaryConst.
/// let mut bt = Vec::new();
/// map.write_binary_const(&mut bt).unwrap();
/// let mut copy = Map::new(0.1, Options::default()).unwrap();
/// copy.read_binary(&bt).unwrap();
/// assert_eq!(copy.size(), map.size());
/// ```
pub struct Map {
    keys: KeyMath,
    options: Options,
    threads: usize,
    occ: Occupancy,
    probs: Probabilities,
    pub(crate) arena: Arena,
    /// The nodes' data beside their log-odds (colours, time stamps), by the map's kind.
    pub(crate) data: Data,
    /// Where a stamped map's time comes from (`None`: the system clock, as OctoMap's).
    clock: Option<Clock>,
    pub(crate) size: usize,
    /// The tree may hold a `-0.0` log-odds (read from a file): batches are applied eagerly.
    pub(crate) negative_zero: bool,
    bbx: Bbx,
    change_detection: bool,
    changes: Changes,
    updater: Option<Updater>,
    batch: Batch,
    last_apply: ApplyStats,
    /// Fewest keys per parallel task (tests lower it to exercise the parallel apply).
    pub(crate) min_task_keys: usize,
    /// Whether the insert under way was batched alone (its apply then runs serially too).
    solo_now: bool,
    /// The map's identity, for [`NodeHandle`]s (unique in the process; a copy gets its own).
    pub(crate) id: u64,
    /// Counts the changes of the tree; a [`NodeHandle`] of an older generation is stale.
    pub(crate) generation: u64,
}

impl std::fmt::Debug for Map {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Map")
            .field("resolution", &self.resolution())
            .field("size", &self.size)
            .field("occupancy", &self.occ)
            .finish_non_exhaustive()
    }
}

impl Map {
    /// An empty map with cells of `resolution` metres and OctoMap's default parameters.
    /// `options` set the threads (0: all cores) and the batching method of `insert_point_cloud`.
    ///
    /// Fails when the resolution is not finite and positive or `threads` exceeds
    /// [`MAX_THREADS`](crate::batch::MAX_THREADS).
    pub fn new(resolution: f64, options: Options) -> Result<Self> {
        Self::with_kind(resolution, options, MapKind::OcTree)
    }

    /// An empty map of the tree type `kind` (OctoMap's `OcTree`, `ColorOcTree` or
    /// `OcTreeStamped`): its nodes' data, their rules, and its files' tree type. Fails as
    /// [`Map::new`].
    pub fn with_kind(resolution: f64, options: Options, kind: MapKind) -> Result<Self> {
        let keys = key_math(resolution)?;
        let threads = options.resolved_threads()?;
        let probs = Probabilities::default();
        Ok(Self {
            keys,
            options,
            threads,
            occ: probs.to_logodds(),
            probs,
            arena: Arena::default(),
            data: Data::new(kind),
            clock: None,
            size: 0,
            negative_zero: false,
            bbx: Bbx::default(),
            change_detection: false,
            changes: Changes::new(),
            updater: None,
            batch: Batch::new(),
            last_apply: ApplyStats::default(),
            min_task_keys: parallel::MIN_TASK_KEYS,
            solo_now: false,
            id: nodes::new_map_id(),
            generation: 0,
        })
    }

    /// The edge length of a leaf cell in metres.
    pub fn resolution(&self) -> f64 {
        self.keys.resolution()
    }

    /// The key math of the map's resolution.
    pub fn keys(&self) -> &KeyMath {
        &self.keys
    }

    /// The options the map was made with.
    pub fn options(&self) -> &Options {
        &self.options
    }

    /// The number of threads it batches and applies with (`threads = 0` resolved).
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// OctoMap's `setResolution(r)`: the nodes stay, at the new cell size (their keys are kept,
    /// so their coordinates scale, and so does the bounding box's). Fails, the map unchanged,
    /// unless `resolution` is finite, positive and not too small, as for [`Map::new`].
    pub fn set_resolution(&mut self, resolution: f64) -> Result<()> {
        if resolution != self.resolution() {
            self.keys = key_math(resolution)?;
            self.changed();
            self.updater = None; // made for the old resolution
        }
        Ok(())
    }

    // --- parameters ------------------------------------------------------------------------

    /// The occupancy parameters in log-odds, as the tree uses them.
    pub fn occupancy(&self) -> Occupancy {
        self.occ
    }

    /// The parameters as probabilities, as last set (see [`Probabilities`]).
    pub fn probabilities(&self) -> Probabilities {
        self.probs
    }

    /// Sets the log-odds parameters directly (as copied from an `octomap::OcTree`); the
    /// probabilities become `probability(log-odds)`. Fails on NaN.
    pub fn set_occupancy(&mut self, occ: Occupancy) -> Result<()> {
        if occ.values().iter().any(|v| v.is_nan()) {
            return Err(Error::invalid(format!(
                "occupancy parameters {occ:?} contain NaN"
            )));
        }
        self.occ = occ;
        self.negative_zero |= occ.has_negative_zero();
        let p = |l: f32| probability(l as f64);
        self.probs = Probabilities {
            hit: p(occ.prob_hit_log),
            miss: p(occ.prob_miss_log),
            occupancy: p(occ.occupancy_thres_log),
            clamping_min: p(occ.clamping_thres_min_log),
            clamping_max: p(occ.clamping_thres_max_log),
        };
        Ok(())
    }

    fn check_probability(what: &str, p: f64) -> Result<()> {
        if p > 0.0 && p < 1.0 {
            Ok(())
        } else {
            Err(Error::invalid(format!(
                "{what} must be a probability in (0, 1), got {p}"
            )))
        }
    }

    /// OctoMap's `setProbHit`: the probability in (0, 1) that a hit is occupied; at least 0.5
    /// (OctoMap asserts a non-negative log-odds).
    pub fn set_prob_hit(&mut self, p: f64) -> Result<()> {
        Self::check_probability("prob_hit", p)?;
        let l = logodds(p);
        if l < 0.0 {
            return Err(Error::invalid(format!("prob_hit must be >= 0.5, got {p}")));
        }
        self.probs.hit = p;
        self.occ.prob_hit_log = l;
        Ok(())
    }

    /// OctoMap's `setProbMiss`: in (0, 1) and at most 0.5.
    pub fn set_prob_miss(&mut self, p: f64) -> Result<()> {
        Self::check_probability("prob_miss", p)?;
        let l = logodds(p);
        if l > 0.0 {
            return Err(Error::invalid(format!("prob_miss must be <= 0.5, got {p}")));
        }
        self.probs.miss = p;
        self.occ.prob_miss_log = l;
        Ok(())
    }

    /// OctoMap's `setOccupancyThres`: in (0, 1).
    pub fn set_occupancy_thres(&mut self, p: f64) -> Result<()> {
        Self::check_probability("occupancy threshold", p)?;
        self.probs.occupancy = p;
        self.occ.occupancy_thres_log = logodds(p);
        Ok(())
    }

    /// OctoMap's `setClampingThresMin`: in (0, 1).
    pub fn set_clamping_thres_min(&mut self, p: f64) -> Result<()> {
        Self::check_probability("clamping_thres_min", p)?;
        self.probs.clamping_min = p;
        self.occ.clamping_thres_min_log = logodds(p);
        Ok(())
    }

    /// OctoMap's `setClampingThresMax`: in (0, 1).
    pub fn set_clamping_thres_max(&mut self, p: f64) -> Result<()> {
        Self::check_probability("clamping_thres_max", p)?;
        self.probs.clamping_max = p;
        self.occ.clamping_thres_max_log = logodds(p);
        Ok(())
    }

    /// OctoMap's `getProbHit`: `probability(prob_hit_log)`.
    pub fn prob_hit(&self) -> f64 {
        probability(self.occ.prob_hit_log as f64)
    }

    /// OctoMap's `getProbMiss`.
    pub fn prob_miss(&self) -> f64 {
        probability(self.occ.prob_miss_log as f64)
    }

    /// OctoMap's `getOccupancyThres`.
    pub fn occupancy_thres(&self) -> f64 {
        probability(self.occ.occupancy_thres_log as f64)
    }

    /// OctoMap's `getClampingThresMin`.
    pub fn clamping_thres_min(&self) -> f64 {
        probability(self.occ.clamping_thres_min_log as f64)
    }

    /// OctoMap's `getClampingThresMax`.
    pub fn clamping_thres_max(&self) -> f64 {
        probability(self.occ.clamping_thres_max_log as f64)
    }

    /// OctoMap's `isNodeOccupied`: `log_odds >= occupancy_thres_log`.
    pub fn is_occupied(&self, log_odds: f32) -> bool {
        log_odds >= self.occ.occupancy_thres_log
    }

    /// OctoMap's `isNodeAtThreshold`: at or beyond either clamping bound.
    pub fn is_at_threshold(&self, log_odds: f32) -> bool {
        log_odds >= self.occ.clamping_thres_max_log || log_odds <= self.occ.clamping_thres_min_log
    }

    pub(crate) fn bounds(&self) -> Bounds {
        Bounds {
            min: self.occ.clamping_thres_min_log,
            max: self.occ.clamping_thres_max_log,
            occupied: self.occ.occupancy_thres_log,
        }
    }

    // --- updates ---------------------------------------------------------------------------

    /// OctoMap's `updateNode(key, log_odds_update, lazy_eval)`: adds `log_odds_update` to the
    /// cell `key`, clamped, unless the cell already sits at the bound the update pushes towards.
    /// Returns the cell's log-odds afterwards.
    ///
    /// # Panics
    /// When memory for new nodes runs out, it unwinds with a payload that the C ABI reports as
    /// `OB_OUT_OF_MEMORY`, after clearing the map.
    pub fn update_node(&mut self, key: OcTreeKey, log_odds_update: f32, lazy_eval: bool) -> f32 {
        self.walk(
            Self::key_mode(lazy_eval),
            data::Update(key.morton(), log_odds_update),
        )
    }

    /// OctoMap's `setNodeValue(key, log_odds_value, lazy_eval)`: the cell (created, or expanded
    /// out of a pruned node, where needed) gets `log_odds_value` clamped to the clamping bounds,
    /// whatever it held; the nodes above are pruned or set to their largest child unless
    /// `lazy_eval`; change detection as `update_node`. Returns the cell's log-odds afterwards.
    ///
    /// # Panics
    /// As [`Map::update_node`].
    pub fn set_node_value(&mut self, key: OcTreeKey, log_odds_value: f32, lazy_eval: bool) -> f32 {
        // OctoMap's std::min(std::max(v, min), max), NaN passing through as there.
        let (min, max) = (
            self.occ.clamping_thres_min_log,
            self.occ.clamping_thres_max_log,
        );
        let v = if log_odds_value < min {
            min
        } else {
            log_odds_value
        };
        let v = if max < v { max } else { v };
        self.walk(Self::key_mode(lazy_eval), data::Set(key.morton(), v))
    }

    /// OctoMap's `setNodeValue(point, log_odds_value, lazy_eval)`: `None` (and no change) when
    /// the point is outside the key range.
    pub fn set_node_value_point(
        &mut self,
        p: Point3,
        log_odds_value: f32,
        lazy_eval: bool,
    ) -> Option<f32> {
        let key = self.keys.point_to_key_checked(p)?;
        Some(self.set_node_value(key, log_odds_value, lazy_eval))
    }

    /// Runs `op` on a walker from the root in `mode` (OctoMap's own order of operations for
    /// one key: [`Map::key_mode`]), then books its node count and change-detection records.
    pub(crate) fn walk<O: WalkOp>(&mut self, mode: Mode, op: O) -> O::Out {
        let now = self.now();
        self.clear_on_unwind(|map| {
            let bounds = map.bounds();
            let detect = map.change_detection.then_some(&map.changes);
            let (r, delta, records) = with_data!(map.data, |data| {
                let nodes = Nodes::new(&mut map.arena, data);
                let mut w = update::Walker::new(nodes, (0, 0), 0, false, bounds, mode, detect);
                w.now = now;
                let r = op.run(&mut w);
                w.finish();
                (r, w.size_delta, std::mem::take(&mut w.records))
            });
            map.size = (map.size as i64 + delta) as usize;
            for (k, created) in records {
                update::record_change(&mut map.changes, k, created);
            }
            r
        })
    }

    /// The mode of a single `updateNode`: lazy, or finalized up to the root at once.
    fn key_mode(lazy_eval: bool) -> Mode {
        if lazy_eval {
            Mode::Lazy
        } else {
            Mode::Eager
        }
    }

    /// Runs the update `f` on the map. When it unwinds part-way (out of memory for new nodes,
    /// see [`crate::memory`], or a bug), the nodes may be half-updated: the map is cleared, so
    /// that it is consistent and usable, before the unwinding goes on.
    fn clear_on_unwind<R>(&mut self, f: impl FnOnce(&mut Self) -> R) -> R {
        self.changed();
        match catch_unwind(AssertUnwindSafe(|| f(self))) {
            Ok(r) => r,
            Err(payload) => {
                self.clear();
                resume_unwind(payload)
            }
        }
    }

    /// OctoMap's `updateNode(key, occupied, lazy_eval)`: a hit or a miss.
    pub fn update_node_occupied(&mut self, key: OcTreeKey, occupied: bool, lazy_eval: bool) -> f32 {
        let u = if occupied {
            self.occ.prob_hit_log
        } else {
            self.occ.prob_miss_log
        };
        self.update_node(key, u, lazy_eval)
    }

    /// OctoMap's `updateNode(point, log_odds_update, lazy_eval)`: `None` (and no change) when
    /// the point is outside the key range.
    pub fn update_node_point(
        &mut self,
        p: Point3,
        log_odds_update: f32,
        lazy_eval: bool,
    ) -> Option<f32> {
        let key = self.keys.point_to_key_checked(p)?;
        Some(self.update_node(key, log_odds_update, lazy_eval))
    }

    /// OctoMap's `insertPointCloud(scan, sensor_origin, maxrange, lazy_eval, discretize)`:
    /// batches the scan (with the map's bounding-box limit when set) and applies the batch.
    pub fn insert_point_cloud(
        &mut self,
        points: &[Point3],
        sensor_origin: Point3,
        maxrange: f64,
        lazy_eval: bool,
        discretize: bool,
    ) -> Result<()> {
        self.insert_scan(
            &Scan::new(points, sensor_origin),
            maxrange,
            lazy_eval,
            discretize,
        )
    }

    /// OctoMap's `insertPointCloud(scan, sensor_origin, frame_origin, ...)`: points and sensor
    /// origin are in the frame `frame_origin`.
    pub fn insert_point_cloud_in_frame(
        &mut self,
        points: &[Point3],
        sensor_origin: Point3,
        frame_origin: Pose,
        maxrange: f64,
        lazy_eval: bool,
        discretize: bool,
    ) -> Result<()> {
        let scan = Scan::new(points, sensor_origin).with_frame(frame_origin);
        self.insert_scan(&scan, maxrange, lazy_eval, discretize)
    }

    /// Batches `scan` with the map's [`Updater`] and applies the batch. On failure (a
    /// non-finite origin, ...) the map is unchanged, except when memory for its nodes runs out
    /// ([`crate::ErrorKind::OutOfMemory`]): then it is cleared.
    pub fn insert_scan(
        &mut self,
        scan: &Scan,
        maxrange: f64,
        lazy_eval: bool,
        discretize: bool,
    ) -> Result<()> {
        let params = UpdateParams {
            maxrange,
            discretize,
            bbx: self.bbx.enabled.then_some(BoundingBox {
                min: self.bbx.min,
                max: self.bbx.max,
            }),
        };
        self.make_updater()?;
        let updater = self.updater.as_mut().expect("made above");
        let mut batch = std::mem::take(&mut self.batch);
        let r = updater.compute_update_into(scan, &params, &mut batch);
        // (A batch that the updater's governor ran alone is applied serially too.)
        self.solo_now = updater.ran_alone();
        let r = r.and_then(|()| self.apply_batch(&batch, lazy_eval));
        self.solo_now = false;
        self.batch = batch;
        r
    }

    /// Makes the map's updater on first use: fails where its threads cannot be started.
    fn make_updater(&mut self) -> Result<()> {
        if self.updater.is_none() {
            self.updater = Some(Updater::for_map(self.resolution(), self.options)?);
        }
        Ok(())
    }

    /// The batch of the last `insert_*` call.
    pub fn last_batch(&self) -> &Batch {
        &self.batch
    }

    /// How the last batch was applied.
    pub fn last_apply(&self) -> ApplyStats {
        self.last_apply
    }

    /// Applies a batch as OctoMap's `insertPointCloud` does: `updateNode(key, false)` for every
    /// free key, then `updateNode(key, true)` for every occupied key. Fails, the map unchanged,
    /// when the batch was made at another resolution than the map's; fails with
    /// [`crate::ErrorKind::OutOfMemory`], the map cleared, when memory for its nodes runs out.
    pub fn apply_batch(&mut self, batch: &Batch, lazy_eval: bool) -> Result<()> {
        let r = batch.resolution();
        if r != 0.0 && r != self.resolution() {
            return Err(Error::invalid(format!(
                "the batch was made at resolution {r}, the map's is {}",
                self.resolution()
            )));
        }
        let mode = self.batch_mode(lazy_eval);
        crate::memory::catch(|| {
            let free = FreeCells::Bricks(batch.free_bricks());
            self.apply_keys(free, batch.occupied(), mode);
            Ok(())
        })
    }

    /// OctoMap's loop of `insertPointCloud` on any key lists: `updateNode(key, false)` for every
    /// free key in order, then `updateNode(key, true)` for every occupied key. Lists without
    /// repeated keys, and without keys in both, are applied as a batch (sorted into Morton order,
    /// in parallel): the order of distinct cells does not change the tree. Others go key by key.
    ///
    /// # Panics
    /// As [`Map::update_node`], when memory for new nodes runs out (the map cleared).
    pub fn update_keys(&mut self, free: &[OcTreeKey], occupied: &[OcTreeKey], lazy_eval: bool) {
        let sorted = |keys: &[OcTreeKey]| {
            let mut v = keys.to_vec();
            v.sort_unstable_by_key(|k| k.morton());
            v
        };
        let (f, o) = (sorted(free), sorted(occupied));
        let unique = |v: &[OcTreeKey]| v.windows(2).all(|w| w[0] != w[1]);
        let disjoint = {
            let (mut i, mut j) = (0, 0);
            let mut ok = true;
            while ok && i < f.len() && j < o.len() {
                let (a, b) = (f[i].morton(), o[j].morton());
                ok = a != b;
                if a < b {
                    i += 1;
                } else {
                    j += 1;
                }
            }
            ok
        };
        // (A colour map's result depends on the order of distinct cells too: see `Payload`.)
        let any_order = lazy_eval || !self.kind().prunes_at_once();
        if unique(&f) && unique(&o) && disjoint && any_order {
            let mode = self.batch_mode(lazy_eval);
            self.apply_keys(FreeCells::Keys(&f), &o, mode);
        } else {
            for &k in free {
                self.update_node_occupied(k, false, lazy_eval);
            }
            for &k in occupied {
                self.update_node_occupied(k, true, lazy_eval);
            }
        }
    }

    /// How a batch is applied: lazily with `lazy_eval` (inner nodes are not touched, so no order
    /// of operations shows); else key by key as OctoMap when the tree may hold a `-0.0` (whose
    /// sign in the inner nodes only OctoMap's order of operations reproduces), otherwise deferred.
    pub(crate) fn batch_mode(&self, lazy_eval: bool) -> Mode {
        if lazy_eval {
            Mode::Lazy
        } else if self.negative_zero {
            Mode::Eager
        } else {
            Mode::Deferred
        }
    }

    /// Applies free and occupied keys (each ascending in Morton order, disjoint) in `mode`.
    pub(crate) fn apply_keys(&mut self, free: FreeCells<'_>, occupied: &[OcTreeKey], mode: Mode) {
        let keys = parallel::Keys::Batch { free, occupied };
        self.clear_on_unwind(|map| map.apply_unguarded(keys, mode))
    }

    /// Applies `keys` in `mode` (in parallel where the map's threads and the mode allow), as
    /// [`Map::apply_keys`] does, without clearing the map on an unwinding.
    pub(crate) fn apply_unguarded(&mut self, keys: parallel::Keys<'_>, mode: Mode) {
        let start = Instant::now();
        // The team of the updater (made here for a map that has batched nothing yet); where its
        // threads cannot be started, the apply runs serially.
        if self.threads > 1 {
            self.make_updater().ok();
        }
        let params = parallel::ApplyParams {
            keys,
            miss: self.occ.prob_miss_log,
            hit: self.occ.prob_hit_log,
            bounds: self.bounds(),
            mode,
            now: self.now(),
        };
        let team = (self.updater.as_ref())
            .filter(|_| !self.solo_now)
            .map(Updater::team);
        let tasks = with_data!(self.data, |data| {
            let target = parallel::Target {
                arena: &mut self.arena,
                data,
                size: &mut self.size,
                changes: self.change_detection.then_some(&mut self.changes),
            };
            parallel::apply(target, params, team, self.min_task_keys)
        });
        self.last_apply = ApplyStats {
            seconds: start.elapsed().as_secs_f64(),
            tasks,
        };
    }

    // --- bounding box ----------------------------------------------------------------------

    fn bbx_key(&self, p: Point3, which: &str) -> Result<OcTreeKey> {
        self.keys.point_to_key_checked(p).ok_or_else(|| {
            Error::out_of_range(format!(
                "bounding box {which} {p:?} is outside the key range"
            ))
        })
    }

    /// OctoMap's `setBBXMin`; fails (changing nothing) when the point is outside the key range.
    pub fn set_bbx_min(&mut self, min: Point3) -> Result<()> {
        self.bbx.min_key = self.bbx_key(min, "minimum")?;
        self.bbx.min = min;
        Ok(())
    }

    /// OctoMap's `setBBXMax`; fails (changing nothing) when the point is outside the key range.
    pub fn set_bbx_max(&mut self, max: Point3) -> Result<()> {
        self.bbx.max_key = self.bbx_key(max, "maximum")?;
        self.bbx.max = max;
        Ok(())
    }

    /// OctoMap's `useBBXLimit`: limits `insert_point_cloud` to the box.
    pub fn use_bbx_limit(&mut self, enable: bool) {
        self.bbx.enabled = enable;
    }

    /// OctoMap's `bbxSet`: whether the limit is on.
    pub fn bbx_set(&self) -> bool {
        self.bbx.enabled
    }

    /// The box's minimum corner.
    pub fn bbx_min(&self) -> Point3 {
        self.bbx.min
    }

    /// The box's maximum corner.
    pub fn bbx_max(&self) -> Point3 {
        self.bbx.max
    }

    /// OctoMap's `inBBX(point)`: inside the box, borders included.
    pub fn in_bbx(&self, p: Point3) -> bool {
        (0..3).all(|i| p[i] >= self.bbx.min[i] && p[i] <= self.bbx.max[i])
    }

    /// OctoMap's `inBBX(key)`.
    pub fn in_bbx_key(&self, k: OcTreeKey) -> bool {
        (0..3).all(|i| k.k[i] >= self.bbx.min_key.k[i] && k.k[i] <= self.bbx.max_key.k[i])
    }

    // --- change detection ------------------------------------------------------------------

    /// OctoMap's `enableChangeDetection`.
    pub fn enable_change_detection(&mut self, enable: bool) {
        self.change_detection = enable;
    }

    /// OctoMap's `isChangeDetectionEnabled`.
    pub fn change_detection_enabled(&self) -> bool {
        self.change_detection
    }

    /// OctoMap's `resetChangeDetection`: forgets the changed keys.
    pub fn reset_change_detection(&mut self) {
        self.changes.clear();
    }

    /// OctoMap's `numChangesDetected`.
    pub fn num_changes_detected(&self) -> usize {
        self.changes.len()
    }

    /// The changed keys with their flag (true: the node is new), in Morton order. OctoMap
    /// records a leaf when it is created, or when its occupancy flips (and forgets it when it
    /// flips back).
    pub fn changed_keys(&self) -> Vec<(OcTreeKey, bool)> {
        let mut v: Vec<(OcTreeKey, bool)> = self.changes.iter().map(|(&k, &n)| (k, n)).collect();
        v.sort_unstable_by_key(|(k, _)| k.morton());
        v
    }
}

#[cfg(test)]
mod tests;
