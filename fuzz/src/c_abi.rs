//! `c_abi`: the exported `ob_*` functions, called through their C signatures with fuzz-chosen
//! handles, NULL or valid pointers, counts and values.

use std::ffi::{c_char, c_int, CStr, CString};
use std::hint::black_box;
use std::path::PathBuf;
use std::ptr::{null, null_mut, NonNull};

use octobatch::batch::{BatchStats, ThreadStats, MAX_THREADS};
use octobatch::ffi::*;
use octobatch::map::{Leaf, NodeHandle, NodeInfo, Occupancy, Probabilities, TreeNode};
use octobatch::OcTreeKey;

use crate::input::Input;

/// The most calls of one execution.
pub const MAX_CALLS: usize = 64;

/// The number of operations: an op byte picks operation `(byte & 127) % OPS` on slot
/// `byte >> 7`.
pub const OPS: u8 = 94;

/// Resolutions handed to `ob_updater_new` and `ob_map_new` (valid and invalid ones).
const RESOLUTIONS: [f64; 12] = [
    0.1,
    0.05,
    0.2,
    1.0,
    0.1,
    0.0,
    -1.0,
    f64::NAN,
    f64::INFINITY,
    1e-300,
    1e300,
    -0.0,
];

/// Thread counts of `ob_options` (1025 is above `OB_MAX_THREADS`).
const THREADS: [u32; 6] = [1, 1, 2, 0, 3, 1025];

/// Floats for log-odds and thresholds.
const FLOATS: [f32; 10] = [
    0.85,
    -0.4,
    0.0,
    -0.0,
    2.0,
    -2.0,
    f32::NAN,
    f32::INFINITY,
    1e30,
    -1e-30,
];

/// Doubles for probabilities and ranges.
const DOUBLES: [f64; 12] = [
    0.7,
    0.4,
    0.5,
    0.12,
    0.97,
    0.0,
    1.0,
    -1.0,
    f64::NAN,
    f64::INFINITY,
    2.5,
    1e-300,
];

/// Depths (17 and more are invalid).
const DEPTHS: [u32; 8] = [0, 16, 1, 15, 12, 8, 17, u32::MAX];
/// Map kinds handed to `ob_map_new_kind` (the three and two that are none).
const KINDS: [ob_map_kind; 5] = [
    OB_MAP_OCTREE,
    OB_MAP_COLOR_OCTREE,
    OB_MAP_OCTREE_STAMPED,
    3,
    u32::MAX,
];

/// The expanded size above which `ob_map_expand` is not called on a map.
const MAX_EXPANDED_LEAVES: f64 = 50_000.0;

/// Output values that no call writes: a call that fails must leave them so.
const SENTINEL_F64: f64 = -12345.5;
const SENTINEL_USIZE: usize = 0xdead_beef;
/// A `u32` that no call is expected to write.
const SENTINEL_U32: u32 = 0xdead_beef;

/// The view pointer that no call writes (dangling, never read): a failed view call must leave
/// it so.
fn sentinel_ptr<T>() -> *const T {
    NonNull::dangling().as_ptr()
}

/// The handles of one execution, freed at its end.
struct Handles {
    updaters: [*mut ob_updater; 2],
    batches: [*mut ob_batch; 2],
    rays: [*mut ob_key_ray; 2],
    maps: [*mut ob_map; 2],
    leaves: [*mut ob_leaves; 2],
    changed: [*mut ob_changed_keys; 2],
    bytes: [*mut ob_bytes; 2],
    tree_nodes: [*mut ob_tree_nodes; 2],
    /// A node handle per slot (of any map, fresh or stale; not owned).
    nodes: [NodeHandle; 2],
}

impl Drop for Handles {
    fn drop(&mut self) {
        // SAFETY: every handle is NULL or live and owned here.
        unsafe {
            self.updaters.iter().for_each(|&h| ob_updater_free(h));
            self.batches.iter().for_each(|&h| ob_batch_free(h));
            self.rays.iter().for_each(|&h| ob_key_ray_free(h));
            self.maps.iter().for_each(|&h| ob_map_free(h));
            self.leaves.iter().for_each(|&h| ob_leaves_free(h));
            self.changed.iter().for_each(|&h| ob_changed_keys_free(h));
            self.bytes.iter().for_each(|&h| ob_bytes_free(h));
            self.tree_nodes.iter().for_each(|&h| ob_tree_nodes_free(h));
        }
    }
}

/// A C string from the library: not NULL, NUL-terminated.
///
/// # Safety
/// `s` must be NULL or a NUL-terminated string.
unsafe fn c_str<'a>(s: *const c_char, what: &str) -> &'a str {
    assert!(!s.is_null(), "{what} returned NULL");
    CStr::from_ptr(s).to_str().expect("UTF-8")
}

/// Checks a returned status: never `OB_PANIC`; a failure names itself in the last message.
fn check(status: ob_status, what: &str) -> bool {
    // SAFETY: the library returns static or thread-local strings.
    let message = unsafe { c_str(ob_last_error_message(), "ob_last_error_message") };
    assert!(status != ob_status::OB_PANIC, "{what} panicked: {message}");
    // SAFETY: as above.
    let name = unsafe { c_str(ob_status_str(status as c_int), "ob_status_str") };
    assert!(
        name.starts_with("OB_") && name != "OB_UNKNOWN_STATUS",
        "{what}: {name}"
    );
    if status != ob_status::OB_OK {
        assert!(
            !message.is_empty(),
            "{what} failed with {name} and no message"
        );
    }
    status == ob_status::OB_OK
}

/// Checks a call that fails only on a NULL argument (a getter or a view): `OB_NULL_ARGUMENT`
/// when `null` (one of its pointers or handles is NULL), `OB_OK` otherwise.
fn getter(status: ob_status, null: bool, what: &str) -> bool {
    let ok = check(status, what);
    let expected = if null {
        ob_status::OB_NULL_ARGUMENT
    } else {
        ob_status::OB_OK
    };
    assert_eq!(status, expected, "{what} (a NULL argument: {null})");
    ok
}

/// Asserts that a failed call left an output alone.
fn unchanged<T: PartialEq + std::fmt::Debug>(ok: bool, value: T, sentinel: T, what: &str) {
    if !ok {
        assert_eq!(value, sentinel, "{what} wrote an output and failed");
    }
}

/// A pointer to `v` or NULL.
fn opt<T>(valid: bool, v: &mut T) -> *mut T {
    if valid {
        v
    } else {
        null_mut()
    }
}

/// A const pointer to `v` or NULL.
fn opt_const<T>(valid: bool, v: &T) -> *const T {
    if valid {
        v
    } else {
        null()
    }
}

/// Points for the C calls: bounded coordinates (far ones become out of the key range), NaN and
/// the other special values, at most 16.
fn points(input: &mut Input) -> Vec<f32> {
    let n = input.below(17);
    let mut v = Vec::with_capacity(3 * n);
    for _ in 0..3 * n {
        let c = input.coordinate(0.1, 48.0, true);
        v.push(if c.is_finite() && c.abs() > 64.0 {
            1e9f32.copysign(c)
        } else {
            c
        });
    }
    v
}

/// With `discretize`, OctoMap's unchecked `coordToKey` wraps an end point outside the key range
/// into it, and its ray may cross the whole range (65536 cells): such points become NaN, and
/// discretize is dropped at resolutions below 1 cm (where every point but 0 is outside), so that
/// an execution stays short. Returns whether to discretize.
fn bound_discretize(discretize: bool, resolution: f64, xyz: &mut [f32]) -> bool {
    if !discretize || resolution.is_nan() || resolution < 0.01 {
        return false;
    }
    for c in xyz {
        if c.is_nan() || c.abs() >= 1e8 {
            *c = f32::NAN;
        }
    }
    true
}

fn point(input: &mut Input) -> [f32; 3] {
    let mut p = [0f32; 3];
    for c in &mut p {
        let v = input.coordinate(0.1, 48.0, true);
        *c = if v.is_finite() && v.abs() > 64.0 {
            1e9f32.copysign(v)
        } else {
            v
        };
    }
    p
}

fn key(input: &mut Input) -> OcTreeKey {
    if input.bool() {
        let b = input.u16();
        let c = |s: u16| 32760 + ((b >> s) & 15);
        OcTreeKey::new(c(0), c(4), c(8))
    } else {
        OcTreeKey::new(input.u16(), input.u16(), input.u16())
    }
}

fn options(input: &mut Input) -> ob_options {
    ob_options {
        threads: input.pick(&THREADS),
        method: match input.u8() {
            250 => 5,
            251 => u32::MAX,
            m => (m % 5) as u32,
        },
        strict: input.u8() == 7,
    }
}

fn pose(input: &mut Input) -> ob_pose {
    let q = |input: &mut Input| match input.u8() {
        255 => f32::NAN,
        b => (b as i8) as f32 / 100.0,
    };
    ob_pose {
        translation: point(input),
        rotation: [q(input), q(input), q(input), q(input)],
    }
}

fn params(input: &mut Input) -> ob_update_params {
    ob_update_params {
        maxrange: match input.u8() {
            0..=127 => -1.0,
            128 => f64::NAN,
            m => (m - 128) as f64 / 10.0,
        },
        discretize: input.bool(),
        use_bbx_limit: input.bool(),
        bbx_min: point(input),
        bbx_max: point(input),
    }
}

/// The leaves `ob_map_expand` would leave in `map` (through a snapshot of its leaves).
unsafe fn expanded_leaves(map: *const ob_map) -> f64 {
    let mut leaves = null_mut();
    assert!(check(
        ob_map_leaves(map, 0, null(), null(), &mut leaves),
        "ob_map_leaves"
    ));
    let (mut data, mut n) = (null(), 0usize);
    let ok = check(ob_leaves_view(leaves, &mut data, &mut n), "ob_leaves_view");
    let expanded = view_of(data, n, "ob_leaves_view")
        .iter()
        .map(|l| {
            assert!(l.depth <= 16, "leaf depth {}", l.depth);
            8f64.powi(16 - l.depth as i32)
        })
        .sum();
    ob_leaves_free(leaves);
    assert!(ok);
    expanded
}

/// The scratch directory of this process (files are written there).
fn scratch() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("octobatch-fuzz-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    dir
}

fn c_path(p: PathBuf) -> CString {
    CString::new(p.into_os_string().into_encoded_bytes()).expect("path without NUL")
}

/// `c_abi`: up to [`MAX_CALLS`] calls of the exported functions, each picked by a byte, with
/// handles from two slots per type (or NULL), outputs NULL or valid, counts that match their
/// buffers (or huge ones with NULL), NaN and infinite floats, invalid resolutions, methods,
/// thread counts and depths, fuzz bytes as `.bt`/`.ot` buffers, and files in a scratch directory
/// (or in one that does not exist). Every call must return a status other than `OB_PANIC`, name
/// its failure in `ob_last_error_message`, and leave its outputs alone when it fails (no call
/// may panic, so no handle is ever poisoned); getters and views fail exactly when an argument
/// is NULL, with `OB_NULL_ARGUMENT`; views are NULL exactly when empty and readable for their
/// length, and agree with the counts that other calls give (batch statistics, thread statistics
/// and distributions, changed keys, leaves, nodes). Copies are equal to their maps and every
/// map to itself (unless it holds a NaN log-odds, as in OctoMap), node snapshots follow
/// OctoMap's depth-first order and agree with the node and leaf counts and the leaf snapshots,
/// and deletes keep the walked node count at most the kept one, with OctoMap's return value.
/// Every handle, snapshots included, is freed at the end.
pub fn c_abi(data: &[u8]) {
    run(data, &mut |_, _| {});
}

/// The calls that [`c_abi`] makes on `data`, in order: each one's operation (below [`OPS`]) and
/// the input position after it (past the end where it read zeros there). For building seeds
/// (`examples/make_corpus.rs` checks that its seeds reach every operation).
pub fn c_abi_calls(data: &[u8]) -> Vec<(u8, usize)> {
    let mut calls = Vec::new();
    run(data, &mut |op, end| calls.push((op, end)));
    calls
}

/// [`c_abi`], reporting each call's operation and end to `trace`.
fn run(data: &[u8], trace: &mut dyn FnMut(u8, usize)) {
    let mut input = Input::new(data);
    let mut h = Handles {
        updaters: [null_mut(); 2],
        batches: [null_mut(); 2],
        rays: [null_mut(); 2],
        maps: [null_mut(); 2],
        leaves: [null_mut(); 2],
        changed: [null_mut(); 2],
        bytes: [null_mut(); 2],
        tree_nodes: [null_mut(); 2],
        nodes: [NodeHandle::default(); 2],
    };
    let dir = scratch();
    let file = dir.join("tree");
    let _ = std::fs::remove_file(&file);
    let paths = [
        c_path(file),
        c_path(dir.join("missing").join("tree")),
        CString::default(),
    ];
    for _ in 0..MAX_CALLS {
        if input.is_empty() {
            break;
        }
        let op = input.u8();
        let slot = (op >> 7) as usize;
        // SAFETY: every pointer handed over is NULL, a live handle of its type, or points to a
        // local value of the type and size the function reads or writes.
        unsafe { call((op & 127) % OPS, slot, &mut input, &mut h, &paths) };
        trace((op & 127) % OPS, input.position());
    }
}

/// A view call: a handle, then the view's pointer and count.
type ViewFn<H, T> = unsafe extern "C" fn(*const H, *mut *const T, *mut usize) -> ob_status;

/// Replaces the handle in `slot` by `new` (freeing the old one) when a creating call succeeded.
fn keep<T>(ok: bool, slot: &mut *mut T, new: *mut T, free: unsafe extern "C" fn(*mut T)) {
    if ok {
        assert!(!new.is_null(), "a created handle is NULL");
        // SAFETY: `slot` holds NULL or a live handle owned here.
        unsafe { free(*slot) };
        *slot = new;
    } else {
        assert!(new.is_null(), "a failed call created a handle");
    }
}

/// The items of a view that a call returned: `data` NULL exactly when `n` is 0, every item
/// read (so that AddressSanitizer sees a view shorter than its count).
///
/// # Safety
/// `data` must be NULL or valid for reads of `n` items for `'a`.
unsafe fn view_of<'a, T: Copy>(data: *const T, n: usize, what: &str) -> &'a [T] {
    if n == 0 {
        assert!(data.is_null(), "{what}: an empty view is not NULL");
        return &[];
    }
    assert!(!data.is_null(), "{what}: a view of {n} items is NULL");
    let items = std::slice::from_raw_parts(data, n);
    items.iter().for_each(|&item| {
        black_box(item);
    });
    items
}

/// Reads a key view (see [`view_of`]); with `sorted`, its keys must be distinct and in
/// ascending Morton order (a set of cells).
///
/// # Safety
/// As [`view_of`].
unsafe fn read_keys(keys: *const OcTreeKey, n: usize, sorted: bool, what: &str) {
    let keys = view_of(keys, n, what);
    if sorted {
        assert!(
            keys.windows(2).all(|w| w[0].morton() < w[1].morton()),
            "{what}: keys not in ascending Morton order"
        );
    }
}

/// The statistics of a live batch.
///
/// # Safety
/// `batch` must be a live batch.
unsafe fn batch_stats(batch: *const ob_batch) -> BatchStats {
    let mut stats = BatchStats::default();
    assert!(check(
        ob_batch_get_stats(batch, &mut stats),
        "ob_batch_get_stats"
    ));
    stats
}

/// Checks a batch's thread statistics against its statistics: their rays and traversed cells
/// add up to the batch's.
fn check_threads(threads: &[ThreadStats], stats: &BatchStats) {
    let rays: u64 = threads.iter().map(|t| t.rays).sum();
    let cells: u64 = threads.iter().map(|t| t.traversed_cells).sum();
    assert_eq!(rays, stats.rays, "the threads' rays");
    assert_eq!(cells, stats.traversed_cells, "the threads' traversed cells");
}

/// A `bool` output through which a failed call must write nothing: `raw`, set to 7 (which no
/// `bool` is), as a `*mut bool`, or NULL. Read it back with [`written_bool`].
fn bool_out(valid: bool, raw: &mut u8) -> *mut bool {
    *raw = 7;
    opt(valid, raw).cast()
}

/// The `bool` that a call wrote through [`bool_out`], `None` when it wrote nothing.
fn written_bool(raw: u8, what: &str) -> Option<bool> {
    match raw {
        7 => None,
        0 | 1 => Some(raw == 1),
        b => panic!("{what} wrote {b} as a bool"),
    }
}

/// A map count (`ob_map_size`, `ob_map_calc_num_nodes`, ...).
type CountFn = unsafe extern "C" fn(*const ob_map, *mut usize) -> ob_status;

/// A count of a live map.
///
/// # Safety
/// `map` must be a live map.
unsafe fn count(map: *const ob_map, f: CountFn, what: &str) -> usize {
    let mut n = SENTINEL_USIZE;
    assert!(check(f(map, &mut n), what));
    n
}

/// The resolution of a live map.
///
/// # Safety
/// `map` must be a live map.
unsafe fn resolution(map: *const ob_map) -> f64 {
    let mut r = SENTINEL_F64;
    assert!(check(ob_map_resolution(map, &mut r), "ob_map_resolution"));
    r
}

/// What `ob_map_equal` compares of a live map, and what follows from it: the resolution's bits,
/// the kept and the walked node counts, the leaves and the dense grid's bytes.
///
/// # Safety
/// `map` must be a live map.
unsafe fn tree_summary(map: *const ob_map) -> (u64, usize, usize, usize, u64) {
    let mut grid = 0u64;
    assert!(check(
        ob_map_memory_full_grid(map, &mut grid),
        "ob_map_memory_full_grid"
    ));
    (
        resolution(map).to_bits(),
        count(map, ob_map_size, "ob_map_size"),
        count(map, ob_map_calc_num_nodes, "ob_map_calc_num_nodes"),
        count(map, ob_map_num_leaf_nodes, "ob_map_num_leaf_nodes"),
        grid,
    )
}

/// What a copy of a live map takes besides the tree: the parameters, the threads, the bounding
/// box and change detection, as text (NaN compares equal there).
///
/// # Safety
/// `map` must be a live map.
unsafe fn params_summary(map: *const ob_map) -> String {
    let mut o = Occupancy {
        prob_hit_log: 0.0,
        prob_miss_log: 0.0,
        occupancy_thres_log: 0.0,
        clamping_thres_min_log: 0.0,
        clamping_thres_max_log: 0.0,
    };
    let mut p = Probabilities::default();
    let mut bbx = ob_bbx::default();
    let (mut threads, mut changes, mut detect) = (0usize, 0usize, false);
    assert!(check(ob_map_get_occupancy(map, &mut o), "get_occupancy"));
    assert!(check(
        ob_map_get_probabilities(map, &mut p),
        "probabilities"
    ));
    assert!(check(ob_map_get_bbx(map, &mut bbx), "ob_map_get_bbx"));
    assert!(check(ob_map_threads(map, &mut threads), "ob_map_threads"));
    assert!(check(
        ob_map_num_changes_detected(map, &mut changes),
        "changes"
    ));
    assert!(check(
        ob_map_change_detection_enabled(map, &mut detect),
        "cd"
    ));
    format!("{o:?} {p:?} {bbx:?} threads {threads}, change detection {detect} ({changes})")
}

/// `ob_map_equal(a, b)` of live maps.
///
/// # Safety
/// `a` and `b` must be live maps.
unsafe fn equal(a: *const ob_map, b: *const ob_map) -> bool {
    let mut raw = 0u8;
    let ok = check(ob_map_equal(a, b, bool_out(true, &mut raw)), "ob_map_equal");
    assert!(ok);
    written_bool(raw, "ob_map_equal").expect("ob_map_equal wrote its result")
}

/// Whether a live map holds a NaN log-odds: then, as OctoMap's `operator==` compares log-odds
/// with `==`, `ob_map_equal` finds it unequal to every map, itself and its copies included.
///
/// # Safety
/// `map` must be a live map.
unsafe fn holds_nan(map: *const ob_map) -> bool {
    let (handle, nodes) = tree_nodes(map, 0);
    let nan = nodes.iter().any(|n| n.log_odds.is_nan());
    ob_tree_nodes_free(handle);
    nan
}

/// A snapshot of a live map's nodes down to `max_depth` (valid), its handle and its nodes (valid
/// until the handle is freed).
///
/// # Safety
/// `map` must be a live map.
unsafe fn tree_nodes<'a>(
    map: *const ob_map,
    max_depth: u32,
) -> (*mut ob_tree_nodes, &'a [TreeNode]) {
    let mut nodes = null_mut();
    assert!(check(
        ob_map_tree_nodes(map, max_depth, &mut nodes),
        "ob_map_tree_nodes"
    ));
    let (mut data, mut n) = (null(), 0usize);
    assert!(check(ob_tree_nodes_view(nodes, &mut data, &mut n), "view"));
    (nodes, view_of(data, n, "ob_tree_nodes_view"))
}

/// Checks the order of a node snapshot (OctoMap's `tree_iterator`, depth first): the root first
/// and only there at depth 0, every node at most one level below the one before it and at most
/// at `max_depth` (1 to 16), and a node an inner one (not `is_leaf`) exactly when a child follows
/// it (so that nodes at `max_depth` are leaves).
fn check_tree_order(nodes: &[TreeNode], max_depth: u32, what: &str) {
    for (i, n) in nodes.iter().enumerate() {
        assert!(
            n.depth <= max_depth,
            "{what}: node {i} at depth {} (max {max_depth})",
            n.depth
        );
        assert_eq!(
            n.depth == 0,
            i == 0,
            "{what}: node {i} at depth {}",
            n.depth
        );
        let next = nodes.get(i + 1).map(|m| m.depth);
        assert!(
            next.is_none_or(|d| d <= n.depth + 1),
            "{what}: node {} at depth {next:?} after depth {}",
            i + 1,
            n.depth
        );
        assert_eq!(
            n.is_leaf,
            next != Some(n.depth + 1),
            "{what}: node {i} (depth {}) is_leaf {} with the next at depth {next:?}",
            n.depth,
            n.is_leaf
        );
    }
}

/// Checks a fresh snapshot of a live map's nodes down to `depth` (valid, 0 = 16): its order
/// ([`check_tree_order`]), the node sizes of the map's resolution, the map's walked node count
/// (all of it at the full depth, with the leaves its leaf count), the full snapshot's nodes down
/// to `depth`, and as its leaves the leaves of `ob_map_leaves` at the same depth.
///
/// # Safety
/// `map` must be a live map.
unsafe fn check_tree_nodes(map: *const ob_map, nodes: &[TreeNode], depth: u32) {
    let max = if depth == 0 { 16 } else { depth };
    check_tree_order(nodes, max, "ob_map_tree_nodes");
    let r = resolution(map);
    for n in nodes {
        assert_eq!(
            n.size,
            r * f64::from(1u32 << (16 - n.depth)),
            "the size of a node at depth {}",
            n.depth
        );
    }
    let walked = count(map, ob_map_calc_num_nodes, "ob_map_calc_num_nodes");
    assert_eq!(nodes.is_empty(), walked == 0, "an empty snapshot");
    assert!(
        nodes.len() <= walked,
        "more nodes than ob_map_calc_num_nodes"
    );
    let node = |n: &TreeNode| (n.key, n.depth, n.log_odds.to_bits());
    if max == 16 {
        assert_eq!(
            nodes.len(),
            walked,
            "ob_map_tree_nodes against calc_num_nodes"
        );
        let leaves = count(map, ob_map_num_leaf_nodes, "ob_map_num_leaf_nodes");
        let snapshot = nodes.iter().filter(|n| n.is_leaf).count();
        assert_eq!(
            snapshot, leaves,
            "leaves of ob_map_tree_nodes against num_leaf_nodes"
        );
    } else {
        let (all, full) = tree_nodes(map, 0);
        assert!(
            full.iter()
                .filter(|n| n.depth <= max)
                .map(node)
                .eq(nodes.iter().map(node)),
            "ob_map_tree_nodes at depth {max} against the full snapshot"
        );
        ob_tree_nodes_free(all);
    }
    let mut leaves = null_mut();
    assert!(check(
        ob_map_leaves(map, depth, null(), null(), &mut leaves),
        "ob_map_leaves"
    ));
    let (mut data, mut n) = (null(), 0usize);
    assert!(check(ob_leaves_view(leaves, &mut data, &mut n), "view"));
    let leaf = |l: &Leaf| (l.key, l.depth, l.log_odds.to_bits(), l.size, l.center);
    let same = view_of(data, n, "ob_leaves_view").iter().map(leaf).eq(nodes
        .iter()
        .filter(|n| n.is_leaf)
        .map(|n| (n.key, n.depth, n.log_odds.to_bits(), n.size, n.center)));
    ob_leaves_free(leaves);
    assert!(
        same,
        "the leaves of ob_map_tree_nodes against ob_map_leaves at depth {max}"
    );
}

/// Checks a live map after a successful `ob_map_delete_node` of `key` at `depth` (valid, 0 = 16;
/// `key` `None` for a point outside the key range, which deletes nothing) that wrote `deleted`
/// (`None`: `out` was NULL), with `before` the map's kept and walked node counts before it: the
/// kept count not below the walked one, the root never deleted, OctoMap's return value (true
/// when the map was empty or the root lost its last child), and no node left at `depth` on the
/// key's path.
///
/// # Safety
/// `map` must be a live map.
unsafe fn check_deleted(
    map: *const ob_map,
    key: Option<OcTreeKey>,
    depth: u32,
    before: (usize, usize),
    deleted: Option<bool>,
) {
    let size = count(map, ob_map_size, "ob_map_size");
    let walked = count(map, ob_map_calc_num_nodes, "ob_map_calc_num_nodes");
    assert!(
        walked <= size,
        "{walked} nodes walked, {size} kept after a delete"
    );
    assert_eq!(walked == 0, before.1 == 0, "a delete emptied the map");
    let Some(key) = key else {
        assert_eq!((size, walked), before, "a point out of range deleted nodes");
        assert_ne!(deleted, Some(true), "a point out of range gave true");
        return;
    };
    if let Some(deleted) = deleted {
        let emptied = before.1 == 0 || (before.1 > 1 && walked == 1);
        assert_eq!(
            deleted, emptied,
            "ob_map_delete_node's value ({before:?} -> {walked})"
        );
    }
    let d = if depth == 0 { 16 } else { depth };
    let (mut found, mut node) = (
        false,
        NodeInfo {
            log_odds: 0.0,
            depth: 0,
        },
    );
    assert!(check(
        ob_map_search(map, key, d, &mut found, &mut node),
        "ob_map_search"
    ));
    assert!(
        !found || node.depth < d,
        "a node at depth {} of {key:?} after deleting it at depth {d}",
        node.depth
    );
}

unsafe fn call(op: u8, s: usize, input: &mut Input, h: &mut Handles, paths: &[CString; 3]) {
    let valid = input.u8();
    // Bits of `valid` choose which pointers are valid: bit 0 the handle, the others outputs.
    let v = |bit: u32| valid & (1 << bit) != 0 || valid == 0xff;
    let updater = if v(0) { h.updaters[s] } else { null_mut() };
    let batch = if v(0) { h.batches[s] } else { null_mut() };
    let map = if v(0) { h.maps[s] } else { null_mut() };
    let other_batch = if v(1) { h.batches[1 - s] } else { null_mut() };
    let path = |input: &mut Input| -> *const c_char {
        match input.below(4) {
            3 => null(),
            i => paths[i].as_ptr(),
        }
    };
    match op {
        // --- globals ---------------------------------------------------------------------
        0 => {
            let code = input.u8() as i8 as c_int;
            c_str(ob_status_str(code), "ob_status_str");
            c_str(ob_version_string(), "ob_version_string");
            let o = ob_options_default();
            assert_eq!((o.threads, o.method, o.strict), (0, OB_METHOD_AUTO, false));
            let p = ob_update_params_default();
            assert!(p.maxrange < 0.0 && !p.discretize && !p.use_bbx_limit);
        }
        // --- updater ---------------------------------------------------------------------
        1 | 2 => {
            let res = input.pick(&RESOLUTIONS);
            let o = options(input);
            let mut out = null_mut();
            let ok = check(
                ob_updater_new(res, opt_const(v(1), &o), opt(v(2), &mut out)),
                "ob_updater_new",
            );
            keep(ok, &mut h.updaters[s], out, ob_updater_free);
        }
        3 => {
            ob_updater_free(h.updaters[s]);
            h.updaters[s] = null_mut();
        }
        4 => {
            let mut out = SENTINEL_F64;
            let ok = check(
                ob_updater_resolution(updater, opt(v(1), &mut out)),
                "resolution",
            );
            unchanged(ok, out, SENTINEL_F64, "ob_updater_resolution");
        }
        5..=8 => {
            let mut xyz = points(input);
            let n = xyz.len() / 3;
            let origin = point(input);
            let frame = pose(input);
            let mut p = params(input);
            let mut res = f64::NAN;
            if !updater.is_null() {
                assert!(check(
                    ob_updater_resolution(updater, &mut res),
                    "resolution"
                ));
            }
            p.discretize = bound_discretize(p.discretize, res, &mut xyz);
            // NULL or the points, with their count, or a count no memory holds (checked
            // before any read).
            let (ptr, count) = match input.below(8) {
                0 => (null(), n),
                1 => (null(), usize::MAX / 2),
                2 => (xyz.as_ptr(), usize::MAX / 4),
                _ if n == 0 && v(5) => (null(), 0),
                _ => (xyz.as_ptr(), n),
            };
            let target = if v(4) { other_batch } else { batch };
            let ok = check(
                ob_updater_compute_update(
                    updater,
                    ptr,
                    count,
                    opt_const(v(1), &origin).cast(),
                    opt_const(v(2), &frame),
                    opt_const(v(3), &p),
                    target,
                ),
                "ob_updater_compute_update",
            );
            if ok {
                let (mut keys, mut n) = (null(), 0usize);
                assert!(check(
                    ob_batch_free_cells(target, &mut keys, &mut n),
                    "view"
                ));
                read_keys(keys, n, true, "ob_batch_free_cells");
                let (mut t, mut tn) = (null(), 0usize);
                assert!(check(
                    ob_batch_thread_stats(target, &mut t, &mut tn),
                    "view"
                ));
                let threads = view_of(t, tn, "ob_batch_thread_stats");
                check_threads(threads, &batch_stats(target));
                // The updater's distribution is this batch's: a distributing method's threads
                // have the estimated workloads of their shares and cast at most their rays.
                let (mut d, mut dn) = (null(), 0usize);
                assert!(check(
                    ob_updater_distribution(updater, &mut d, &mut dn),
                    "view"
                ));
                let shares = view_of(d, dn, "ob_updater_distribution");
                if !shares.is_empty() {
                    assert_eq!(shares.len(), threads.len(), "shares and threads");
                    for (share, thread) in shares.iter().zip(threads) {
                        assert_eq!(share.workload, thread.workload, "a share's workload");
                        assert!(share.rays as u64 >= thread.rays, "a share's rays");
                    }
                }
            }
        }
        9 => {
            let p = point(input);
            let mut out = OcTreeKey::new(1, 2, 3);
            let ok = check(
                ob_updater_coord_to_key(updater, opt_const(v(1), &p).cast(), opt(v(2), &mut out)),
                "ob_updater_coord_to_key",
            );
            unchanged(ok, out, OcTreeKey::new(1, 2, 3), "ob_updater_coord_to_key");
        }
        10 => {
            let mut out = [SENTINEL_F64 as f32; 3];
            let k = key(input);
            let ok = check(
                ob_updater_key_to_coord(updater, k, opt(v(1), &mut out).cast()),
                "ob_updater_key_to_coord",
            );
            unchanged(ok, out, [SENTINEL_F64 as f32; 3], "ob_updater_key_to_coord");
        }
        11 | 12 => {
            let (o, e) = (point(input), point(input));
            let ray = if v(3) { h.rays[s] } else { null_mut() };
            check(
                ob_updater_compute_ray_keys(
                    updater,
                    opt_const(v(1), &o).cast(),
                    opt_const(v(2), &e).cast(),
                    ray,
                ),
                "ob_updater_compute_ray_keys",
            );
        }
        13 => {
            let mut out = SENTINEL_USIZE;
            let ok = check(ob_updater_threads(updater, opt(v(1), &mut out)), "threads");
            unchanged(ok, out, SENTINEL_USIZE, "ob_updater_threads");
        }
        14 => {
            let (mut d, mut n) = (sentinel_ptr(), SENTINEL_USIZE);
            let ok = getter(
                ob_updater_distribution(updater, opt(v(1), &mut d), opt(v(2), &mut n)),
                updater.is_null() || !v(1) || !v(2),
                "ob_updater_distribution",
            );
            unchanged(ok, (d, n), (sentinel_ptr(), SENTINEL_USIZE), "distribution");
            if ok {
                let shares = view_of(d, n, "ob_updater_distribution");
                if !shares.is_empty() {
                    // One share per thread of the updater.
                    let mut threads = 0usize;
                    assert!(check(ob_updater_threads(updater, &mut threads), "threads"));
                    assert!(threads <= MAX_THREADS);
                    assert_eq!(shares.len(), threads, "ob_updater_distribution's shares");
                }
            }
        }
        // --- batch -----------------------------------------------------------------------
        15 => {
            let mut out = null_mut();
            let ok = check(ob_batch_new(opt(v(1), &mut out)), "ob_batch_new");
            keep(ok, &mut h.batches[s], out, ob_batch_free);
        }
        16 => {
            ob_batch_free(h.batches[s]);
            h.batches[s] = null_mut();
        }
        17 | 18 => {
            let (mut keys, mut n) = (sentinel_ptr(), SENTINEL_USIZE);
            let (f, what) = if op == 17 {
                (ob_batch_free_cells as ViewFn<_, _>, "ob_batch_free_cells")
            } else {
                (
                    ob_batch_occupied_cells as ViewFn<_, _>,
                    "ob_batch_occupied_cells",
                )
            };
            let ok = getter(
                f(batch, opt(v(1), &mut keys), opt(v(2), &mut n)),
                batch.is_null() || !v(1) || !v(2),
                what,
            );
            unchanged(ok, (keys, n), (sentinel_ptr(), SENTINEL_USIZE), what);
            if ok {
                read_keys(keys, n, true, what);
                // The statistics count the same keys.
                let stats = batch_stats(batch);
                let counted = if op == 17 {
                    stats.free_keys
                } else {
                    stats.occupied_keys
                };
                assert_eq!(n as u64, counted, "{what}: the count of the statistics");
            }
        }
        19 => {
            let mut out = BatchStats {
                points: 77,
                ..BatchStats::default()
            };
            let ok = check(ob_batch_get_stats(batch, opt(v(1), &mut out)), "stats");
            unchanged(ok, out.points, 77, "ob_batch_get_stats");
        }
        20 => {
            let mut out = SENTINEL_F64;
            let ok = check(
                ob_batch_resolution(batch, opt(v(1), &mut out)),
                "resolution",
            );
            unchanged(ok, out, SENTINEL_F64, "ob_batch_resolution");
        }
        21 => {
            let (mut t, mut n) = (sentinel_ptr(), SENTINEL_USIZE);
            let ok = getter(
                ob_batch_thread_stats(batch, opt(v(1), &mut t), opt(v(2), &mut n)),
                batch.is_null() || !v(1) || !v(2),
                "ob_batch_thread_stats",
            );
            unchanged(
                ok,
                (t, n),
                (sentinel_ptr(), SENTINEL_USIZE),
                "ob_batch_thread_stats",
            );
            if ok {
                let threads = view_of(t, n, "ob_batch_thread_stats");
                assert!(threads.len() <= MAX_THREADS);
                check_threads(threads, &batch_stats(batch));
            }
        }
        // --- key ray ---------------------------------------------------------------------
        22 => {
            let mut out = null_mut();
            let ok = check(ob_key_ray_new(opt(v(1), &mut out)), "ob_key_ray_new");
            keep(ok, &mut h.rays[s], out, ob_key_ray_free);
        }
        23 => {
            ob_key_ray_free(h.rays[s]);
            h.rays[s] = null_mut();
        }
        24 => {
            let ray = if v(0) { h.rays[s] } else { null_mut() };
            let (mut keys, mut n) = (sentinel_ptr(), SENTINEL_USIZE);
            let ok = getter(
                ob_key_ray_view(ray, opt(v(1), &mut keys), opt(v(2), &mut n)),
                ray.is_null() || !v(1) || !v(2),
                "ob_key_ray_view",
            );
            unchanged(
                ok,
                (keys, n),
                (sentinel_ptr(), SENTINEL_USIZE),
                "ob_key_ray_view",
            );
            if ok {
                read_keys(keys, n, false, "ob_key_ray_view");
            }
        }
        // --- map: lifetime and parameters --------------------------------------------------
        25 => {
            let res = input.pick(&RESOLUTIONS);
            let o = options(input);
            let mut out = null_mut();
            let ok = check(
                ob_map_new(res, opt_const(v(1), &o), opt(v(2), &mut out)),
                "ob_map_new",
            );
            keep(ok, &mut h.maps[s], out, ob_map_free);
        }
        26 => {
            // A map of a kind (OcTree, ColorOcTree, OcTreeStamped, or none such), on which
            // every other operation then runs.
            let res = input.pick(&RESOLUTIONS);
            let o = options(input);
            let kind = input.pick(&KINDS);
            let mut out = null_mut();
            let ok = check(
                ob_map_new_kind(res, opt_const(v(1), &o), kind, opt(v(2), &mut out)),
                "ob_map_new_kind",
            );
            if ok {
                let mut k = 99;
                assert!(check(ob_map_get_kind(out, &mut k), "ob_map_get_kind"));
                assert_eq!(k, kind, "ob_map_get_kind");
            } else {
                assert!(out.is_null(), "ob_map_new_kind failed and wrote a map");
            }
            keep(ok, &mut h.maps[s], out, ob_map_free);
        }
        27 => {
            ob_map_free(h.maps[s]);
            h.maps[s] = null_mut();
        }
        28 => {
            let (mut r, mut t) = (SENTINEL_F64, SENTINEL_USIZE);
            let ok = check(
                ob_map_resolution(map, opt(v(1), &mut r)),
                "ob_map_resolution",
            );
            unchanged(ok, r, SENTINEL_F64, "ob_map_resolution");
            let ok = check(ob_map_threads(map, opt(v(2), &mut t)), "ob_map_threads");
            unchanged(ok, t, SENTINEL_USIZE, "ob_map_threads");
        }
        29 => {
            let mut o = Occupancy {
                prob_hit_log: 77.0,
                prob_miss_log: 0.0,
                occupancy_thres_log: 0.0,
                clamping_thres_min_log: 0.0,
                clamping_thres_max_log: 0.0,
            };
            let ok = check(
                ob_map_get_occupancy(map, opt(v(1), &mut o)),
                "get_occupancy",
            );
            unchanged(ok, o.prob_hit_log, 77.0, "ob_map_get_occupancy");
            let mut p = Probabilities {
                hit: SENTINEL_F64,
                ..Probabilities::default()
            };
            let ok = check(
                ob_map_get_probabilities(map, opt(v(2), &mut p)),
                "probabilities",
            );
            unchanged(ok, p.hit, SENTINEL_F64, "ob_map_get_probabilities");
        }
        30 => {
            let o = Occupancy {
                prob_hit_log: input.pick(&FLOATS),
                prob_miss_log: input.pick(&FLOATS),
                occupancy_thres_log: input.pick(&FLOATS),
                clamping_thres_min_log: input.pick(&FLOATS),
                clamping_thres_max_log: input.pick(&FLOATS),
            };
            check(
                ob_map_set_occupancy(map, opt_const(v(1), &o)),
                "ob_map_set_occupancy",
            );
        }
        31..=35 => {
            let p = input.pick(&DOUBLES);
            let f = [
                ob_map_set_prob_hit,
                ob_map_set_prob_miss,
                ob_map_set_occupancy_thres,
                ob_map_set_clamping_thres_min,
                ob_map_set_clamping_thres_max,
            ][(op - 31) as usize];
            check(f(map, p), "a probability setter");
        }
        36 => {
            let l = input.pick(&FLOATS);
            let (mut a, mut b) = (true, true);
            let ok = check(
                ob_map_is_node_occupied(map, l, opt(v(1), &mut a)),
                "occupied",
            );
            unchanged(ok, a, true, "ob_map_is_node_occupied");
            let ok = check(
                ob_map_is_node_at_threshold(map, l, opt(v(2), &mut b)),
                "at thres",
            );
            unchanged(ok, b, true, "ob_map_is_node_at_threshold");
        }
        // --- map: updates ----------------------------------------------------------------
        37 | 38 => {
            let (k, u, lazy) = (key(input), input.pick(&FLOATS), input.bool());
            let mut out = 77f32;
            let ok = check(
                ob_map_update_node(map, k, u, lazy, opt(v(1), &mut out)),
                "ob_map_update_node",
            );
            unchanged(ok, out, 77.0, "ob_map_update_node");
        }
        39 | 40 => {
            let (k, hit, lazy) = (key(input), input.bool(), input.bool());
            let mut out = 77f32;
            let ok = check(
                ob_map_update_node_occupied(map, k, hit, lazy, opt(v(1), &mut out)),
                "ob_map_update_node_occupied",
            );
            unchanged(ok, out, 77.0, "ob_map_update_node_occupied");
        }
        41 => {
            let (p, u, lazy) = (point(input), input.pick(&FLOATS), input.bool());
            let mut out = 77f32;
            let ok = check(
                ob_map_update_node_point(
                    map,
                    opt_const(v(1), &p).cast(),
                    u,
                    lazy,
                    opt(v(2), &mut out),
                ),
                "ob_map_update_node_point",
            );
            unchanged(ok, out, 77.0, "ob_map_update_node_point");
        }
        42 => {
            let (p, hit, lazy) = (point(input), input.bool(), input.bool());
            let mut out = 77f32;
            let ok = check(
                ob_map_update_node_point_occupied(
                    map,
                    opt_const(v(1), &p).cast(),
                    hit,
                    lazy,
                    opt(v(2), &mut out),
                ),
                "ob_map_update_node_point_occupied",
            );
            unchanged(ok, out, 77.0, "ob_map_update_node_point_occupied");
        }
        43..=46 => {
            let mut xyz = points(input);
            let n = xyz.len() / 3;
            let origin = point(input);
            let frame = pose(input);
            let maxrange = match input.u8() {
                0..=127 => -1.0,
                128 => f64::NAN,
                m => (m - 128) as f64 / 10.0,
            };
            let (lazy, discretize) = (input.bool(), input.bool());
            let mut res = f64::NAN;
            if !map.is_null() {
                assert!(check(ob_map_resolution(map, &mut res), "resolution"));
            }
            let discretize = bound_discretize(discretize, res, &mut xyz);
            let count = if input.u8() == 0 { usize::MAX / 8 } else { n };
            let inserted = check(
                ob_map_insert_point_cloud(
                    map,
                    if count == n && (n > 0 || v(4)) {
                        xyz.as_ptr()
                    } else {
                        null()
                    },
                    count,
                    opt_const(v(1), &origin).cast(),
                    opt_const(v(2), &frame),
                    maxrange,
                    lazy,
                    discretize,
                ),
                "ob_map_insert_point_cloud",
            );
            let mut stats = ob_insert_stats {
                batch: BatchStats {
                    points: 77,
                    ..BatchStats::default()
                },
                apply_seconds: SENTINEL_F64,
                tasks: SENTINEL_USIZE,
            };
            let ok = getter(
                ob_map_last_insert_stats(map, opt(v(3), &mut stats)),
                map.is_null() || !v(3),
                "ob_map_last_insert_stats",
            );
            unchanged(
                ok,
                (stats.batch.points, stats.apply_seconds, stats.tasks),
                (77, SENTINEL_F64, SENTINEL_USIZE),
                "ob_map_last_insert_stats",
            );
            if ok && inserted {
                assert_eq!(stats.batch.points, n as u64, "the inserted points");
            }
        }
        47 => {
            let b = if v(1) {
                h.batches[input.below(2)]
            } else {
                null_mut()
            };
            check(
                ob_map_apply_batch(map, b, input.bool()),
                "ob_map_apply_batch",
            );
        }
        48 | 49 => {
            // Keys from fuzz bytes, or a batch's views.
            let nf = input.below(24);
            let no = input.below(12);
            let f: Vec<OcTreeKey> = (0..nf).map(|_| key(input)).collect();
            let o: Vec<OcTreeKey> = (0..no).map(|_| key(input)).collect();
            let (mut fp, mut fnn) = (f.as_ptr(), nf);
            let (mut op_, mut on) = (o.as_ptr(), no);
            if v(2) && !h.batches[s].is_null() {
                assert!(check(
                    ob_batch_free_cells(h.batches[s], &mut fp, &mut fnn),
                    "view"
                ));
                assert!(check(
                    ob_batch_occupied_cells(h.batches[s], &mut op_, &mut on),
                    "view"
                ));
            }
            if !v(3) && fnn == 0 {
                fp = null();
            }
            if input.u8() == 0 {
                // A count that no memory holds, with its pointer.
                on = usize::MAX / 3;
            }
            check(
                ob_map_update_keys(map, fp, fnn, op_, on, input.bool()),
                "ob_map_update_keys",
            );
        }
        // --- map: whole-tree operations --------------------------------------------------
        50 => {
            check(ob_map_update_inner_occupancy(map), "update_inner_occupancy");
        }
        51 => {
            check(ob_map_prune(map), "ob_map_prune");
        }
        52 => {
            if !map.is_null() && expanded_leaves(map) > MAX_EXPANDED_LEAVES {
                check(ob_map_expand(null_mut()), "ob_map_expand");
            } else {
                check(ob_map_expand(map), "ob_map_expand");
            }
        }
        53 => {
            check(ob_map_to_max_likelihood(map), "ob_map_to_max_likelihood");
        }
        54 => {
            check(ob_map_clear(map), "ob_map_clear");
        }
        55 => {
            check(ob_map_reset_change_detection(map), "reset_change_detection");
        }
        // --- map: queries ----------------------------------------------------------------
        56 => {
            let (k, depth) = (key(input), input.pick(&DEPTHS));
            let (mut found, mut node) = (
                true,
                NodeInfo {
                    log_odds: 77.0,
                    depth: 77,
                },
            );
            let ok = check(
                ob_map_search(map, k, depth, opt(v(1), &mut found), opt(v(2), &mut node)),
                "ob_map_search",
            );
            unchanged(ok, (found, node.depth), (true, 77), "ob_map_search");
            if ok && found {
                assert!(node.depth <= 16);
            }
        }
        57 => {
            let (p, depth) = (point(input), input.pick(&DEPTHS));
            let (mut found, mut node) = (
                true,
                NodeInfo {
                    log_odds: 77.0,
                    depth: 77,
                },
            );
            let ok = check(
                ob_map_search_point(
                    map,
                    opt_const(v(3), &p).cast(),
                    depth,
                    opt(v(1), &mut found),
                    opt(v(2), &mut node),
                ),
                "ob_map_search_point",
            );
            unchanged(ok, (found, node.depth), (true, 77), "ob_map_search_point");
        }
        58 => {
            let (o, d) = (point(input), point(input));
            let ignore = input.bool();
            // A ray that ignores unknown cells runs to the key range's end without a range.
            let range = match (input.below(4), ignore) {
                (0, false) => -1.0,
                (1, false) => f64::NAN,
                (b, _) => b as f64 * 2.0 + 1.0,
            };
            let mut out = ob_ray_hit {
                hit: true,
                end_set: true,
                end: [7.0; 3],
            };
            let ok = getter(
                ob_map_cast_ray(
                    map,
                    opt_const(v(1), &o).cast(),
                    opt_const(v(2), &d).cast(),
                    ignore,
                    range,
                    opt(v(3), &mut out),
                ),
                map.is_null() || !v(1) || !v(2) || !v(3),
                "ob_map_cast_ray",
            );
            unchanged(
                ok,
                (out.hit, out.end_set, out.end),
                (true, true, [7.0; 3]),
                "ob_map_cast_ray",
            );
            // OctoMap sets `end` whenever it reports a hit.
            assert!(!ok || !out.hit || out.end_set, "a hit without an end");
        }
        59 => {
            let mut n = [SENTINEL_USIZE; 4];
            let fs = [
                ob_map_size,
                ob_map_num_leaf_nodes,
                ob_map_memory_usage,
                ob_map_num_changes_detected,
            ];
            for (i, f) in fs.iter().enumerate() {
                let ok = check(f(map, opt(v(i as u32 + 1), &mut n[i])), "a map count");
                unchanged(ok, n[i], SENTINEL_USIZE, "a map count");
            }
            let mut vol = SENTINEL_F64;
            let ok = check(ob_map_volume(map, opt(v(5), &mut vol)), "ob_map_volume");
            unchanged(ok, vol, SENTINEL_F64, "ob_map_volume");
            let mut on = true;
            let ok = check(
                ob_map_change_detection_enabled(map, opt(v(6), &mut on)),
                "cd",
            );
            unchanged(ok, on, true, "ob_map_change_detection_enabled");
        }
        60 => {
            for (i, f) in [ob_map_metric_min, ob_map_metric_max, ob_map_metric_size]
                .iter()
                .enumerate()
            {
                let mut out = [SENTINEL_F64; 3];
                let ok = check(f(map, opt(v(i as u32 + 1), &mut out).cast()), "metric");
                unchanged(ok, out, [SENTINEL_F64; 3], "a metric extent");
            }
        }
        61 => {
            let p = point(input);
            let mut out = OcTreeKey::new(1, 2, 3);
            let ok = check(
                ob_map_coord_to_key(map, opt_const(v(1), &p).cast(), opt(v(2), &mut out)),
                "ob_map_coord_to_key",
            );
            unchanged(ok, out, OcTreeKey::new(1, 2, 3), "ob_map_coord_to_key");
        }
        62 => {
            let (k, depth) = (key(input), input.pick(&DEPTHS));
            let mut out = [SENTINEL_F64; 3];
            let ok = check(
                ob_map_key_to_coord(map, k, depth, opt(v(1), &mut out).cast()),
                "ob_map_key_to_coord",
            );
            unchanged(ok, out, [SENTINEL_F64; 3], "ob_map_key_to_coord");
        }
        // --- map: bounding box and change detection --------------------------------------
        63 | 64 => {
            let p = point(input);
            let f = if op == 63 {
                ob_map_set_bbx_min
            } else {
                ob_map_set_bbx_max
            };
            check(f(map, opt_const(v(1), &p).cast()), "ob_map_set_bbx");
            check(
                ob_map_use_bbx_limit(map, input.bool()),
                "ob_map_use_bbx_limit",
            );
        }
        65 => {
            let mut bbx = ob_bbx {
                min: [7.0; 3],
                max: [7.0; 3],
                enabled: true,
            };
            let ok = getter(
                ob_map_get_bbx(map, opt(v(1), &mut bbx)),
                map.is_null() || !v(1),
                "ob_map_get_bbx",
            );
            unchanged(
                ok,
                (bbx.min, bbx.max, bbx.enabled),
                ([7.0; 3], [7.0; 3], true),
                "ob_map_get_bbx",
            );
            let p = point(input);
            let mut inside = true;
            let ok = check(
                ob_map_in_bbx(map, opt_const(v(4), &p).cast(), opt(v(5), &mut inside)),
                "ob_map_in_bbx",
            );
            unchanged(ok, inside, true, "ob_map_in_bbx");
        }
        66 => {
            check(
                ob_map_enable_change_detection(map, input.bool()),
                "change detection",
            );
        }
        67 => {
            // A snapshot of the changed keys: the map's count of them, distinct, in Morton order.
            let mut out = null_mut();
            let ok = getter(
                ob_map_changed_keys(map, opt(v(1), &mut out)),
                map.is_null() || !v(1),
                "ob_map_changed_keys",
            );
            keep(ok, &mut h.changed[s], out, ob_changed_keys_free);
            if ok {
                let (mut data, mut n) = (null(), 0usize);
                assert!(check(ob_changed_keys_view(out, &mut data, &mut n), "view"));
                let keys = view_of(data, n, "ob_changed_keys_view");
                let mut count = SENTINEL_USIZE;
                assert!(check(
                    ob_map_num_changes_detected(map, &mut count),
                    "changes"
                ));
                assert_eq!(n, count, "ob_map_changed_keys against num_changes_detected");
                assert!(
                    keys.windows(2)
                        .all(|w| w[0].key.morton() < w[1].key.morton()),
                    "changed keys not in ascending Morton order"
                );
            }
        }
        68 => {
            // The view of a snapshot of changed keys, then (v(3)) its end.
            let keys = if v(0) { h.changed[s] } else { null_mut() };
            let (mut data, mut n) = (sentinel_ptr(), SENTINEL_USIZE);
            let ok = getter(
                ob_changed_keys_view(keys, opt(v(1), &mut data), opt(v(2), &mut n)),
                keys.is_null() || !v(1) || !v(2),
                "ob_changed_keys_view",
            );
            unchanged(
                ok,
                (data, n),
                (sentinel_ptr(), SENTINEL_USIZE),
                "ob_changed_keys_view",
            );
            if ok {
                view_of(data, n, "ob_changed_keys_view");
            }
            if v(3) {
                ob_changed_keys_free(h.changed[s]);
                h.changed[s] = null_mut();
            }
        }
        69 => {
            let depth = input.pick(&DEPTHS);
            let (lo, hi) = (key(input), key(input));
            // Both corners of the box, none, or (v(3) alone) only one: a NULL argument.
            let (min, max) = (v(1), v(1) || v(3));
            let mut out = null_mut();
            let status = ob_map_leaves(
                map,
                depth,
                if min { &lo } else { null() },
                if max { &hi } else { null() },
                opt(v(2), &mut out),
            );
            let ok = check(status, "ob_map_leaves");
            if map.is_null() || min != max {
                assert_eq!(status, ob_status::OB_NULL_ARGUMENT, "ob_map_leaves");
            } else if depth > 16 {
                assert_eq!(status, ob_status::OB_INVALID_ARGUMENT, "ob_map_leaves");
            } else if !v(2) {
                assert_eq!(status, ob_status::OB_NULL_ARGUMENT, "ob_map_leaves");
            }
            keep(ok, &mut h.leaves[s], out, ob_leaves_free);
            if ok && !min && (depth == 0 || depth == 16) {
                // Every leaf of the tree: OctoMap's getNumLeafNodes.
                let (mut data, mut n) = (null(), 0usize);
                assert!(check(ob_leaves_view(out, &mut data, &mut n), "view"));
                view_of(data, n, "ob_leaves_view");
                let mut leaves = SENTINEL_USIZE;
                assert!(check(ob_map_num_leaf_nodes(map, &mut leaves), "leaves"));
                assert_eq!(n, leaves, "ob_map_leaves against ob_map_num_leaf_nodes");
            }
        }
        70 => {
            let l = if v(0) { h.leaves[s] } else { null_mut() };
            let (mut data, mut n) = (sentinel_ptr(), SENTINEL_USIZE);
            let ok = getter(
                ob_leaves_view(l, opt(v(1), &mut data), opt(v(2), &mut n)),
                l.is_null() || !v(1) || !v(2),
                "ob_leaves_view",
            );
            unchanged(
                ok,
                (data, n),
                (sentinel_ptr(), SENTINEL_USIZE),
                "ob_leaves_view",
            );
            if ok {
                let leaves = view_of(data, n, "ob_leaves_view");
                assert!(leaves.iter().all(|l| l.depth <= 16));
            }
        }
        71 => {
            ob_leaves_free(h.leaves[s]);
            h.leaves[s] = null_mut();
        }
        // --- map: files ------------------------------------------------------------------
        72 => {
            check(ob_map_write_binary(map, path(input)), "ob_map_write_binary");
        }
        73 => {
            check(
                ob_map_write_binary_const(map, path(input)),
                "write_binary_const",
            );
        }
        74 => {
            check(ob_map_write(map, path(input)), "ob_map_write");
        }
        75 => {
            check(ob_map_read_binary(map, path(input)), "ob_map_read_binary");
        }
        76 => {
            let o = options(input);
            let mut out = null_mut();
            let ok = check(
                ob_map_read(path(input), opt_const(v(1), &o), opt(v(2), &mut out)),
                "ob_map_read",
            );
            keep(ok, &mut h.maps[s], out, ob_map_free);
        }
        77 => {
            let mut out = null_mut();
            let o = opt(v(1), &mut out);
            let status = match input.below(3) {
                0 => ob_map_write_binary_buffer(map, o),
                1 => ob_map_write_binary_const_buffer(map, o),
                _ => ob_map_write_buffer(map, o),
            };
            let ok = check(status, "a write buffer");
            keep(ok, &mut h.bytes[s], out, ob_bytes_free);
        }
        78 | 79 => {
            // Fuzz bytes, or a buffer the library wrote, as a .bt.
            let n = input.u8() as usize * 8;
            let blob = input.bytes(n).to_vec();
            let (mut data, mut len) = (blob.as_ptr(), blob.len());
            if v(2) && !h.bytes[s].is_null() {
                assert!(check(
                    ob_bytes_view(h.bytes[s], &mut data, &mut len),
                    "view"
                ));
            }
            if v(3) {
                data = null();
            }
            check(
                ob_map_read_binary_buffer(map, data, len),
                "read_binary_buffer",
            );
        }
        80 | 81 => {
            let n = input.u8() as usize * 8;
            let blob = input.bytes(n).to_vec();
            let (mut data, mut len) = (blob.as_ptr(), blob.len());
            if v(2) && !h.bytes[s].is_null() {
                assert!(check(
                    ob_bytes_view(h.bytes[s], &mut data, &mut len),
                    "view"
                ));
            }
            if v(3) {
                data = null();
            }
            let o = options(input);
            let mut out = null_mut();
            let ok = check(
                ob_map_read_buffer(data, len, opt_const(v(4), &o), opt(v(5), &mut out)),
                "ob_map_read_buffer",
            );
            keep(ok, &mut h.maps[s], out, ob_map_free);
        }
        82 => {
            let b = if v(0) { h.bytes[s] } else { null_mut() };
            let (mut data, mut n) = (sentinel_ptr(), SENTINEL_USIZE);
            let ok = getter(
                ob_bytes_view(b, opt(v(1), &mut data), opt(v(2), &mut n)),
                b.is_null() || !v(1) || !v(2),
                "ob_bytes_view",
            );
            unchanged(
                ok,
                (data, n),
                (sentinel_ptr(), SENTINEL_USIZE),
                "ob_bytes_view",
            );
            if ok {
                let bytes = view_of(data, n, "ob_bytes_view");
                assert!(bytes.starts_with(b"# Octomap OcTree"), "a tree file");
            }
        }
        83 => {
            ob_bytes_free(h.bytes[s]);
            h.bytes[s] = null_mut();
        }
        // --- map: the tree as a whole, nodes ---------------------------------------------
        84 => {
            // A copy into this slot (the original freed) or (v(2)) the other one: equal to the
            // original, with its counts, parameters, bounding box and change detection.
            let mut out = null_mut();
            let ok = getter(
                ob_map_clone(map, opt(v(1), &mut out)),
                map.is_null() || !v(1),
                "ob_map_clone",
            );
            if ok {
                assert!(!out.is_null(), "ob_map_clone: a NULL map");
                let same = !holds_nan(map);
                assert_eq!(equal(map, out), same, "a copy unequal");
                assert_eq!(equal(out, map), same, "a copy unequal");
                assert_eq!(equal(out, out), same, "a copy unequal to itself");
                assert_eq!(tree_summary(out), tree_summary(map), "a copy's tree");
                assert_eq!(params_summary(out), params_summary(map), "a copy's options");
            }
            let target = if v(2) { 1 - s } else { s };
            keep(ok, &mut h.maps[target], out, ob_map_free);
        }
        85 => {
            // A map against itself or (v(2)) the other slot's: every map equal to itself,
            // symmetric, equal maps with the same counts.
            let b = if v(1) {
                h.maps[if v(2) { 1 - s } else { s }]
            } else {
                null_mut()
            };
            let mut raw = 0u8;
            let ok = getter(
                ob_map_equal(map, b, bool_out(v(3), &mut raw)),
                map.is_null() || b.is_null() || !v(3),
                "ob_map_equal",
            );
            let eq = written_bool(raw, "ob_map_equal");
            assert_eq!(eq.is_some(), ok, "ob_map_equal wrote its output and failed");
            if let Some(eq) = eq {
                assert_eq!(equal(map, map), !holds_nan(map), "a map against itself");
                assert_eq!(equal(b, b), !holds_nan(b), "a map against itself");
                assert!(!eq || !holds_nan(map), "equal maps with a NaN log-odds");
                assert_eq!(equal(b, map), eq, "ob_map_equal not symmetric");
                if eq {
                    assert_eq!(tree_summary(map), tree_summary(b), "equal maps' counts");
                }
            }
        }
        86 => {
            let depth = input.pick(&DEPTHS);
            let mut out = null_mut();
            let status = ob_map_tree_nodes(map, depth, opt(v(1), &mut out));
            let ok = check(status, "ob_map_tree_nodes");
            let expected = if map.is_null() {
                ob_status::OB_NULL_ARGUMENT
            } else if depth > 16 {
                ob_status::OB_INVALID_ARGUMENT
            } else if !v(1) {
                ob_status::OB_NULL_ARGUMENT
            } else {
                ob_status::OB_OK
            };
            assert_eq!(status, expected, "ob_map_tree_nodes at depth {depth}");
            keep(ok, &mut h.tree_nodes[s], out, ob_tree_nodes_free);
            if ok {
                let (mut data, mut n) = (null(), 0usize);
                assert!(check(ob_tree_nodes_view(out, &mut data, &mut n), "view"));
                check_tree_nodes(map, view_of(data, n, "ob_tree_nodes_view"), depth);
            }
        }
        87 => {
            // The view of a node snapshot (of a map that may have changed since, or is gone):
            // in OctoMap's order.
            let nodes = if v(0) { h.tree_nodes[s] } else { null_mut() };
            let (mut data, mut n) = (sentinel_ptr(), SENTINEL_USIZE);
            let ok = getter(
                ob_tree_nodes_view(nodes, opt(v(1), &mut data), opt(v(2), &mut n)),
                nodes.is_null() || !v(1) || !v(2),
                "ob_tree_nodes_view",
            );
            unchanged(
                ok,
                (data, n),
                (sentinel_ptr(), SENTINEL_USIZE),
                "ob_tree_nodes_view",
            );
            if ok {
                let nodes = view_of(data, n, "ob_tree_nodes_view");
                check_tree_order(nodes, 16, "ob_tree_nodes_view");
            }
        }
        88 => {
            ob_tree_nodes_free(h.tree_nodes[s]);
            h.tree_nodes[s] = null_mut();
        }
        89 => {
            // The walked node count (never above the kept one) and the dense grid's bytes (0
            // for an empty map, else from the metric size).
            let (mut walked, mut grid) = (SENTINEL_USIZE, SENTINEL_USIZE as u64);
            let ok = getter(
                ob_map_calc_num_nodes(map, opt(v(1), &mut walked)),
                map.is_null() || !v(1),
                "ob_map_calc_num_nodes",
            );
            unchanged(ok, walked, SENTINEL_USIZE, "ob_map_calc_num_nodes");
            let ok = getter(
                ob_map_memory_full_grid(map, opt(v(2), &mut grid)),
                map.is_null() || !v(2),
                "ob_map_memory_full_grid",
            );
            unchanged(ok, grid, SENTINEL_USIZE as u64, "ob_map_memory_full_grid");
            if !map.is_null() {
                let (_, size, walked, _, grid) = tree_summary(map);
                assert!(walked <= size, "{walked} nodes walked, {size} kept");
                if walked == 0 {
                    assert_eq!(grid, 0, "the dense grid of an empty map");
                } else {
                    let (mut m, r) = ([SENTINEL_F64; 3], resolution(map));
                    assert!(check(ob_map_metric_size(map, m.as_mut_ptr()), "metric"));
                    let bytes = (m[0] / r) * (m[1] / r) * (m[2] / r) * 4.0;
                    assert_eq!(grid, bytes as u64, "the dense grid of {m:?} at {r}");
                }
            }
        }
        92 => node_call(map, s, input, h, v),
        93 => kind_call(map, s, input, h, v),
        _ => {
            // 90: ob_map_delete_node of a key, 91: ob_map_delete_node_point (a point out of the
            // key range deletes nothing); `out` NULL or not.
            let depth = input.pick(&DEPTHS);
            let before = (!map.is_null()).then(|| {
                (
                    count(map, ob_map_size, "ob_map_size"),
                    count(map, ob_map_calc_num_nodes, "ob_map_calc_num_nodes"),
                )
            });
            let mut raw = 0u8;
            let out = bool_out(v(1), &mut raw);
            let (status, null, k, what) = if op == 90 {
                let k = key(input);
                let status = ob_map_delete_node(map, k, depth, out);
                (status, map.is_null(), Some(k), "ob_map_delete_node")
            } else {
                let p = point(input);
                let mut k = OcTreeKey::new(1, 2, 3);
                let in_range = !map.is_null()
                    && check(ob_map_coord_to_key(map, p.as_ptr(), &mut k), "coord_to_key");
                let xyz = opt_const(v(2), &p).cast();
                let status = ob_map_delete_node_point(map, xyz, depth, out);
                let null = map.is_null() || !v(2);
                (
                    status,
                    null,
                    in_range.then_some(k),
                    "ob_map_delete_node_point",
                )
            };
            let ok = check(status, what);
            let expected = if null {
                ob_status::OB_NULL_ARGUMENT
            } else if depth > 16 {
                ob_status::OB_INVALID_ARGUMENT
            } else {
                ob_status::OB_OK
            };
            assert_eq!(status, expected, "{what} at depth {depth}");
            let deleted = written_bool(raw, what);
            assert_eq!(deleted.is_some(), ok && v(1), "{what}'s output");
            if let (true, Some(before)) = (ok, before) {
                check_deleted(map, k, depth, before, deleted);
            }
        }
    }
}

/// Op 93: a call of the map kinds (colours, data, stamps, the clock) on a map of any kind, with
/// NULL or valid pointers: the status the kind and arguments call for (`OB_INVALID_ARGUMENT`
/// also for a stale handle); a failure changes nothing.
///
/// # Safety
/// `map` NULL or live.
unsafe fn kind_call(
    map: *mut ob_map,
    s: usize,
    input: &mut Input,
    h: &mut Handles,
    v: impl Fn(u32) -> bool,
) {
    let mut kind = 99;
    if !map.is_null() {
        assert!(check(ob_map_get_kind(map, &mut kind), "ob_map_get_kind"));
        assert!(kind <= 2, "ob_map_get_kind: {kind}");
    }
    let before = (!map.is_null()).then(|| {
        let mut copy = null_mut();
        assert!(check(ob_map_clone(map, &mut copy), "ob_map_clone"));
        copy
    });
    let k = key(input);
    let nodes = if map.is_null() {
        0
    } else {
        count(map, ob_map_calc_num_nodes, "ob_map_calc_num_nodes")
    };
    let (mut raw, mut word) = (0u8, SENTINEL_U32);
    let found = bool_out(v(2), &mut raw);
    let (status, what, expected) = match input.below(8) {
        0 => {
            let op = input.pick(&[OB_COLOR_SET, OB_COLOR_AVERAGE, OB_COLOR_INTEGRATE, 3]);
            let st = ob_map_color_node(map, opt_const(v(1), &k), 1, 2, 3, op, found);
            let e = if map.is_null() || !v(1) {
                ob_status::OB_NULL_ARGUMENT
            } else if kind != OB_MAP_COLOR_OCTREE || op > 2 {
                ob_status::OB_INVALID_ARGUMENT
            } else {
                ob_status::OB_OK
            };
            (st, "ob_map_color_node", e)
        }
        1 => {
            let depth = input.pick(&DEPTHS);
            let st =
                ob_map_search_data(map, opt_const(v(1), &k), depth, found, opt(v(3), &mut word));
            let e = if map.is_null() || !v(1) || !v(2) || !v(3) {
                ob_status::OB_NULL_ARGUMENT
            } else if depth > 16 {
                ob_status::OB_INVALID_ARGUMENT
            } else {
                ob_status::OB_OK
            };
            if st == ob_status::OB_OK && written_bool(raw, "ob_map_search_data") == Some(false) {
                assert_eq!(
                    word, SENTINEL_U32,
                    "ob_map_search_data wrote data of no node"
                );
            }
            (st, "ob_map_search_data", e)
        }
        2 => {
            let st = ob_map_last_update_time(map, opt(v(1), &mut word));
            let e = if map.is_null() || !v(1) {
                ob_status::OB_NULL_ARGUMENT
            } else if kind != OB_MAP_OCTREE_STAMPED {
                ob_status::OB_INVALID_ARGUMENT
            } else {
                ob_status::OB_OK
            };
            (st, "ob_map_last_update_time", e)
        }
        3 => {
            let st = ob_map_degrade_outdated_nodes(map, input.u32());
            let e = if map.is_null() {
                ob_status::OB_NULL_ARGUMENT
            } else if kind != OB_MAP_OCTREE_STAMPED {
                ob_status::OB_INVALID_ARGUMENT
            } else {
                ob_status::OB_OK
            };
            (st, "ob_map_degrade_outdated_nodes", e)
        }
        4 => {
            let capacity = input.below(nodes + 3);
            let mut buf = vec![SENTINEL_U32; capacity];
            let mut n = SENTINEL_USIZE;
            let out = if v(1) { buf.as_mut_ptr() } else { null_mut() };
            let st = ob_map_get_data(map, out, capacity, opt(v(3), &mut n));
            let words = if kind == OB_MAP_OCTREE { 0 } else { nodes };
            let e = if map.is_null() || !v(3) {
                ob_status::OB_NULL_ARGUMENT
            } else if v(1) && words > 0 && capacity < words {
                ob_status::OB_INVALID_ARGUMENT
            } else {
                ob_status::OB_OK
            };
            if !map.is_null() && v(3) {
                assert_eq!(n, words, "ob_map_get_data's count");
            }
            (st, "ob_map_get_data", e)
        }
        5 => {
            let n = input.below(nodes + 2);
            let words: Vec<u32> = (0..n).map(|_| input.u32()).collect();
            let data = if v(1) { words.as_ptr() } else { null() };
            let st = ob_map_set_data(map, data, n);
            let expect_n = if kind == OB_MAP_OCTREE { 0 } else { nodes };
            let e = if map.is_null() || (!v(1) && n > 0) {
                ob_status::OB_NULL_ARGUMENT
            } else if n != expect_n {
                ob_status::OB_INVALID_ARGUMENT
            } else {
                ob_status::OB_OK
            };
            (st, "ob_map_set_data", e)
        }
        6 => {
            let mut node = h.nodes[s];
            let st = ob_map_node_data(map, node, opt(v(1), &mut word));
            let e = if map.is_null() || !v(1) {
                ob_status::OB_NULL_ARGUMENT
            } else {
                st // a stale or foreign handle: OB_INVALID_ARGUMENT, checked below
            };
            let st2 = ob_map_set_node_data(map, opt(v(2), &mut node), input.u32());
            if map.is_null() || !v(2) {
                assert_eq!(st2, ob_status::OB_NULL_ARGUMENT, "ob_map_set_node_data");
            } else if kind == OB_MAP_OCTREE {
                assert_eq!(st2, ob_status::OB_INVALID_ARGUMENT, "ob_map_set_node_data");
            }
            if check(st2, "ob_map_set_node_data") {
                h.nodes[s] = node;
            }
            (st, "ob_map_node_data", e)
        }
        _ => {
            // A clock of the time the user pointer encodes, or the system clock.
            let t = input.u32() as usize;
            let clock: ob_clock = if v(1) { Some(fuzz_clock) } else { None };
            let st = ob_map_set_clock(map, clock, t as *mut std::ffi::c_void);
            let e = if map.is_null() {
                ob_status::OB_NULL_ARGUMENT
            } else {
                ob_status::OB_OK
            };
            (st, "ob_map_set_clock", e)
        }
    };
    let ok = check(status, what);
    if status != expected {
        assert_eq!(
            status,
            ob_status::OB_INVALID_ARGUMENT,
            "{what}: {status:?}, expected {expected:?}"
        );
    }
    if let Some(copy) = before {
        if !ok && !holds_nan(map) {
            assert!(equal(copy, map), "{what} failed and changed the map");
        }
        let (_, size, walked, _, _) = tree_summary(map);
        assert!(walked <= size, "{what}: {walked} nodes walked, {size} kept");
        ob_map_free(copy);
    }
}

/// The fuzz's stamped clock: the time its user pointer encodes.
unsafe extern "C" fn fuzz_clock(user: *mut std::ffi::c_void) -> u32 {
    user as usize as u32
}

/// Op 92: a node-handle call (`ob_map_root`, the queries, the edits) with the slot's handle
/// (fresh, stale, another map's, or with a word altered by the input) or NULL. A failure
/// changes nothing; a success keeps the tree's counts consistent and the handles it returns.
///
/// # Safety
/// `map` NULL or live.
unsafe fn node_call(
    map: *mut ob_map,
    s: usize,
    input: &mut Input,
    h: &mut Handles,
    v: impl Fn(u32) -> bool,
) {
    let mut node = h.nodes[s];
    if input.below(4) == 0 {
        // SAFETY: a handle is four words of plain integers (and padding), any bits allowed.
        let mut words: [u64; 4] = std::mem::transmute(node);
        words[input.below(4)] ^= u64::from(input.u32()) << input.below(33);
        // SAFETY: as above.
        node = std::mem::transmute::<[u64; 4], NodeHandle>(words);
    }
    let before = (!map.is_null()).then(|| {
        let mut copy = null_mut();
        assert!(check(ob_map_clone(map, &mut copy), "ob_map_clone"));
        copy
    });
    let child = input.below(9) as std::ffi::c_uint;
    let value = input.pick(&FLOATS);
    let (mut raw, mut out) = (0u8, NodeHandle::default());
    let mut info = TreeNode {
        key: OcTreeKey::new(0, 0, 0),
        depth: 99,
        log_odds: 0.0,
        is_leaf: false,
        size: 0.0,
        center: [0.0; 3],
    };
    let bool_arg = bool_out(v(2), &mut raw);
    let np = opt(v(1), &mut node);
    let (status, what, nulls) = match input.below(15) {
        0 => {
            let st = ob_map_root(map, bool_arg, opt(v(3), &mut out));
            if st == ob_status::OB_OK && written_bool(raw, "ob_map_root") == Some(true) {
                h.nodes[s] = out;
            }
            (st, "ob_map_root", !v(2) || !v(3))
        }
        1 => {
            let st = ob_map_node(map, node, opt(v(2), &mut info));
            if st == ob_status::OB_OK {
                assert!(info.depth <= 16, "ob_map_node: depth {}", info.depth);
            }
            (st, "ob_map_node", !v(2))
        }
        2 => (
            ob_map_node_has_children(map, node, bool_arg),
            "has_children",
            !v(2),
        ),
        3 => (
            ob_map_node_child_exists(map, node, child, bool_arg),
            "child_exists",
            !v(2),
        ),
        4 => {
            let st = ob_map_node_child(map, node, child, opt(v(2), &mut out));
            if st == ob_status::OB_OK {
                h.nodes[s] = out;
            }
            (st, "ob_map_node_child", !v(2))
        }
        5 => (
            ob_map_is_node_collapsible(map, node, bool_arg),
            "collapsible",
            !v(2),
        ),
        6 => {
            let st = ob_map_create_node_child(map, np, child, opt(v(2), &mut out));
            if st == ob_status::OB_OK {
                h.nodes[1 - s] = out;
            }
            (st, "ob_map_create_node_child", !v(1) || !v(2))
        }
        7 => (
            ob_map_delete_node_child(map, np, child),
            "delete_node_child",
            !v(1),
        ),
        8 => (ob_map_expand_node(map, np), "ob_map_expand_node", !v(1)),
        9 => (
            ob_map_prune_node(map, np, bool_arg),
            "ob_map_prune_node",
            !v(1),
        ),
        10 => (
            ob_map_set_node_log_odds(map, np, value),
            "set_node_log_odds",
            !v(1),
        ),
        11 => (
            ob_map_update_node_log_odds(map, np, value),
            "update_node_log_odds",
            !v(1),
        ),
        12 => (
            ob_map_integrate_node(map, np, input.bool()),
            "ob_map_integrate_node",
            !v(1),
        ),
        13 => (
            ob_map_node_to_max_likelihood(map, np),
            "node_to_max_likelihood",
            !v(1),
        ),
        _ => (
            ob_map_update_occupancy_children(map, np),
            "update_occupancy_children",
            !v(1),
        ),
    };
    let ok = check(status, what);
    if map.is_null() || nulls {
        assert_eq!(
            status,
            ob_status::OB_NULL_ARGUMENT,
            "{what} with a NULL argument"
        );
    } else if !ok {
        assert_eq!(status, ob_status::OB_INVALID_ARGUMENT, "{what}");
    }
    if ok && v(1) {
        h.nodes[s] = node; // refreshed by the edits
    }
    if let Some(copy) = before {
        if !ok && !holds_nan(map) {
            assert!(equal(copy, map), "{what} failed and changed the map");
        }
        let (_, size, walked, _, _) = tree_summary(map);
        assert!(walked <= size, "{what}: {walked} nodes walked, {size} kept");
        ob_map_free(copy);
    }
}
