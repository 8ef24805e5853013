//! `ob_map`: the Rust-owned occupancy octree (`octobatch::Map`), with `ob_leaves` (a snapshot of
//! leaves) and `ob_bytes` (a file in memory).
//!
//! Every function follows the module's conventions. Optional outputs are marked "may be NULL".
//! File buffers come back as an `ob_bytes` handle that the caller frees with `ob_bytes_free`.

use std::ffi::{c_char, c_double, c_uint, CStr};
use std::path::PathBuf;

use super::{
    arg, guard, handle, handle_mut, handles, new_handle, ob_batch, ob_options, ob_pose, ob_status,
    point, points, slice, view, write, write_array, Failure, Poison, Result,
};
use crate::batch::BatchStats;
use crate::error::Error;
use crate::key::OcTreeKey;
use crate::map::{Leaf, Map, NodeInfo, Occupancy, Probabilities};

/// An occupancy octree with OctoMap's semantics and files. One thread at a time; different maps
/// may be used from many threads at once.
///
/// After `fork()`, a map made before it works in the child too (the child has none of its
/// threads, so the calling thread does all the work there, with the same results) and is freed
/// there as anywhere. `ob_map_free` returns after the map's threads have exited.
pub struct ob_map(pub(crate) Map, Poison);

/// A snapshot of leaves (see `ob_map_leaves`). One thread at a time.
pub struct ob_leaves(Vec<Leaf>, Poison);

/// The changed keys of change detection, a snapshot (see `ob_map_changed_keys`). One thread at
/// a time.
pub struct ob_changed_keys(Vec<ob_changed_key>, Poison);

/// Bytes in memory, such as a `.bt` or `.ot` file (see `ob_map_write_binary_buffer`).
pub struct ob_bytes(Vec<u8>, Poison);

handles!(
    ob_map(Map),
    ob_leaves(Vec<Leaf>),
    ob_changed_keys(Vec<ob_changed_key>),
    ob_bytes(Vec<u8>),
);

/// One changed key of change detection.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct ob_changed_key {
    /// The leaf's key.
    pub key: OcTreeKey,
    /// True when the node was created (OctoMap's `true`), false when its occupancy flipped.
    pub is_new: bool,
}

/// OctoMap's `castRay` result (see `ob_map_cast_ray`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct ob_ray_hit {
    /// OctoMap's return value: the ray hit an occupied cell.
    pub hit: bool,
    /// Whether OctoMap sets its `end` argument; `end` is meaningful only then.
    pub end_set: bool,
    /// The centre of the cell where the ray stopped.
    pub end: [f32; 3],
}

/// What the last `ob_map_insert_point_cloud` did (see `ob_map_last_insert_stats`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct ob_insert_stats {
    /// The statistics of its batch.
    pub batch: BatchStats,
    /// Seconds that applying the batch took.
    pub apply_seconds: c_double,
    /// Subtrees the apply was split into (1: serial).
    pub tasks: usize,
}

/// The bounding-box limit of a map (see `ob_map_get_bbx`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct ob_bbx {
    /// Minimum corner (OctoMap's `getBBXMin`).
    pub min: [f32; 3],
    /// Maximum corner (OctoMap's `getBBXMax`).
    pub max: [f32; 3],
    /// Whether the limit is on (OctoMap's `bbxSet`).
    pub enabled: bool,
}

/// # Safety
/// `path` must be NULL or a NUL-terminated string.
unsafe fn path(path: *const c_char) -> Result<PathBuf> {
    if path.is_null() {
        return Err(Failure::null("path is NULL"));
    }
    // SAFETY: non-null, and the caller promises a NUL-terminated string.
    let bytes = unsafe { CStr::from_ptr(path) }.to_bytes();
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        Ok(PathBuf::from(std::ffi::OsStr::from_bytes(bytes)))
    }
    #[cfg(not(unix))]
    {
        Ok(PathBuf::from(String::from_utf8_lossy(bytes).into_owned()))
    }
}

/// # Safety
/// `data` must be NULL only when `n` is 0, otherwise valid for reads of `n` bytes.
unsafe fn bytes<'a>(data: *const u8, n: usize) -> Result<&'a [u8]> {
    // SAFETY: as the caller promises.
    unsafe { slice(data, n, "data") }
}

/// Writes `value` to `*out` unless `out` is NULL (an optional output).
///
/// # Safety
/// `out` must be NULL or valid for writing a `T`.
pub(super) unsafe fn optional<T>(out: *mut T, value: T) {
    if !out.is_null() {
        // SAFETY: non-null, and writable as the caller promises.
        unsafe { out.write(value) };
    }
}

/// # Safety
/// `min` and `max` must be NULL or point to keys.
unsafe fn key_box(
    min: *const OcTreeKey,
    max: *const OcTreeKey,
) -> Result<Option<(OcTreeKey, OcTreeKey)>> {
    // SAFETY: as the caller promises.
    match unsafe { (min.as_ref(), max.as_ref()) } {
        (None, None) => Ok(None),
        (Some(a), Some(b)) => Ok(Some((*a, *b))),
        _ => Err(Failure::null(
            "bbx_min and bbx_max must both be NULL or both be set",
        )),
    }
}

/// Runs `op` on the map behind `map` (`OB_NULL_ARGUMENT` for NULL).
///
/// # Safety
/// `map` must be NULL or live.
unsafe fn on_map(map: *mut ob_map, op: impl FnOnce(&mut Map)) -> ob_status {
    // SAFETY: as the caller promises.
    guard(|| unsafe { handle_mut(map, "map") }.map(op))
}

/// Writes what `get` reads of the map behind `map` to `*out` (`OB_NULL_ARGUMENT` for NULLs).
///
/// # Safety
/// `map` must be NULL or live, `out` NULL or writable.
unsafe fn from_map<T>(map: *const ob_map, out: *mut T, get: impl FnOnce(&Map) -> T) -> ob_status {
    // SAFETY: as the caller promises.
    guard(|| unsafe { write(out, get(handle(map, "map")?), "out") })
}

/// `depth` as a tree depth: `OB_INVALID_ARGUMENT` above 16.
pub(super) fn depth_arg(depth: c_uint) -> Result<u32> {
    if depth > 16 {
        return Err(Error::invalid(format!("depth {depth} is above 16")).into());
    }
    Ok(depth)
}

// --- lifetime ----------------------------------------------------------------------------------

/// Creates an empty map with cells of `resolution` metres and OctoMap's default parameters in
/// `*out` (free it with `ob_map_free`). `options` (may be NULL for the defaults) sets the
/// threads of batching and applying and the batching method.
///
/// Fails with `OB_INVALID_ARGUMENT` for a resolution that is not finite and positive, an
/// unknown method or too many threads.
///
/// # Safety
/// `options` must be NULL or point to an `ob_options`; `out` NULL or valid for writing a pointer.
#[no_mangle]
pub unsafe extern "C" fn ob_map_new(
    resolution: c_double,
    options: *const ob_options,
    out: *mut *mut ob_map,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { super::ob_map_new_kind(resolution, options, super::OB_MAP_OCTREE, out) }
}

/// Frees a map; NULL does nothing.
///
/// # Safety
/// `map` must be NULL or a map from this library that was not freed yet.
#[no_mangle]
pub unsafe extern "C" fn ob_map_free(map: *mut ob_map) {
    // SAFETY: the handle is as the caller promises.
    unsafe { super::free(map) }
}

/// Writes the map's resolution to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_resolution(map: *const ob_map, out: *mut c_double) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write(out, handle(map, "map")?.resolution(), "out") })
}

/// Writes the number of threads the map works with to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_threads(map: *const ob_map, out: *mut usize) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write(out, handle(map, "map")?.threads(), "out") })
}

// --- parameters --------------------------------------------------------------------------------

/// Copies the occupancy parameters in log-odds (as the tree uses them) to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_get_occupancy(
    map: *const ob_map,
    out: *mut Occupancy,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write(out, handle(map, "map")?.occupancy(), "out") })
}

/// Sets the log-odds parameters directly (to copy them from an `octomap::OcTree` exactly).
/// `OB_INVALID_ARGUMENT` for NaN.
///
/// # Safety
/// `map` NULL or live; `occupancy` NULL or readable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_set_occupancy(
    map: *mut ob_map,
    occupancy: *const Occupancy,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle_mut(map, "map")?;
        Ok(m.set_occupancy(*arg(occupancy, "occupancy")?)?)
    })
}

/// Copies the parameters as probabilities, as last set, to `*out` (OctoMap's getters return
/// `probability(log-odds)` instead; see `ob_map_get_occupancy`).
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_get_probabilities(
    map: *const ob_map,
    out: *mut Probabilities,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write(out, handle(map, "map")?.probabilities(), "out") })
}

/// OctoMap's `setProbHit`: `OB_INVALID_ARGUMENT` unless in [0.5, 1).
///
/// # Safety
/// `map` must be NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_set_prob_hit(map: *mut ob_map, probability: c_double) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { Ok(handle_mut(map, "map")?.set_prob_hit(probability)?) })
}
/// OctoMap's `setProbMiss`: `OB_INVALID_ARGUMENT` unless in (0, 0.5].
///
/// # Safety
/// `map` must be NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_set_prob_miss(
    map: *mut ob_map,
    probability: c_double,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { Ok(handle_mut(map, "map")?.set_prob_miss(probability)?) })
}
/// OctoMap's `setOccupancyThres`: `OB_INVALID_ARGUMENT` unless in (0, 1).
///
/// # Safety
/// `map` must be NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_set_occupancy_thres(
    map: *mut ob_map,
    probability: c_double,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { Ok(handle_mut(map, "map")?.set_occupancy_thres(probability)?) })
}
/// OctoMap's `setClampingThresMin`: `OB_INVALID_ARGUMENT` unless in (0, 1).
///
/// # Safety
/// `map` must be NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_set_clamping_thres_min(
    map: *mut ob_map,
    probability: c_double,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { Ok(handle_mut(map, "map")?.set_clamping_thres_min(probability)?) })
}
/// OctoMap's `setClampingThresMax`: `OB_INVALID_ARGUMENT` unless in (0, 1).
///
/// # Safety
/// `map` must be NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_set_clamping_thres_max(
    map: *mut ob_map,
    probability: c_double,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { Ok(handle_mut(map, "map")?.set_clamping_thres_max(probability)?) })
}

/// OctoMap's `isNodeOccupied` for a node of log-odds `log_odds`, to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_is_node_occupied(
    map: *const ob_map,
    log_odds: f32,
    out: *mut bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write(out, handle(map, "map")?.is_occupied(log_odds), "out") })
}

/// OctoMap's `isNodeAtThreshold` for a node of log-odds `log_odds`, to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_is_node_at_threshold(
    map: *const ob_map,
    log_odds: f32,
    out: *mut bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write(out, handle(map, "map")?.is_at_threshold(log_odds), "out") })
}

// --- updates -----------------------------------------------------------------------------------

/// OctoMap's `updateNode(key, log_odds_update, lazy_eval)`. The cell's log-odds afterwards goes
/// to `*log_odds` (may be NULL).
///
/// # Safety
/// `map` NULL or live; `log_odds` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_update_node(
    map: *mut ob_map,
    key: OcTreeKey,
    log_odds_update: f32,
    lazy_eval: bool,
    log_odds: *mut f32,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let v = handle_mut(map, "map")?.update_node(key, log_odds_update, lazy_eval);
        optional(log_odds, v);
        Ok(())
    })
}

/// OctoMap's `updateNode(key, occupied, lazy_eval)`: a hit (`prob_hit`) or a miss
/// (`prob_miss`). The cell's log-odds afterwards goes to `*log_odds` (may be NULL).
///
/// # Safety
/// `map` NULL or live; `log_odds` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_update_node_occupied(
    map: *mut ob_map,
    key: OcTreeKey,
    occupied: bool,
    lazy_eval: bool,
    log_odds: *mut f32,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let v = handle_mut(map, "map")?.update_node_occupied(key, occupied, lazy_eval);
        optional(log_odds, v);
        Ok(())
    })
}

/// OctoMap's `updateNode(point, log_odds_update, lazy_eval)` for the point `xyz` (3 floats):
/// `OB_OUT_OF_RANGE` (and no change) when it is outside the key range or not finite.
///
/// # Safety
/// `map` NULL or live; `xyz` NULL or 3 readable floats; `log_odds` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_update_node_point(
    map: *mut ob_map,
    xyz: *const f32,
    log_odds_update: f32,
    lazy_eval: bool,
    log_odds: *mut f32,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle_mut(map, "map")?;
        let p = point(xyz, "xyz")?;
        let v = m
            .update_node_point(p, log_odds_update, lazy_eval)
            .ok_or_else(|| Error::out_of_range(format!("point {p:?} is outside the key range")))?;
        optional(log_odds, v);
        Ok(())
    })
}

/// OctoMap's `updateNode(point, occupied, lazy_eval)`; `OB_OUT_OF_RANGE` as
/// `ob_map_update_node_point`.
///
/// # Safety
/// `map` NULL or live; `xyz` NULL or 3 readable floats; `log_odds` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_update_node_point_occupied(
    map: *mut ob_map,
    xyz: *const f32,
    occupied: bool,
    lazy_eval: bool,
    log_odds: *mut f32,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle_mut(map, "map")?;
        let p = point(xyz, "xyz")?;
        let key = m
            .keys()
            .point_to_key_checked(p)
            .ok_or_else(|| Error::out_of_range(format!("point {p:?} is outside the key range")))?;
        optional(log_odds, m.update_node_occupied(key, occupied, lazy_eval));
        Ok(())
    })
}

/// OctoMap's `insertPointCloud(scan, sensor_origin, maxrange, lazy_eval, discretize)`, and with
/// `frame` (may be NULL) `insertPointCloud(scan, sensor_origin, frame_origin, ...)`: batches the
/// `n` points at `xyz` (see `ob_updater_compute_update`) with the map's bounding-box limit and
/// applies the batch, in parallel over subtrees. Errors as `ob_updater_compute_update`; on
/// failure the map is unchanged, except after `OB_OUT_OF_MEMORY` while nodes were being added:
/// then the map, which may have been half-updated, is cleared (empty and usable).
///
/// # Safety
/// `map` NULL or live; `xyz` valid for `3 n` floats (NULL when `n` is 0); `origin` NULL or 3
/// readable floats; `frame` NULL or readable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_insert_point_cloud(
    map: *mut ob_map,
    xyz: *const f32,
    n: usize,
    origin: *const f32,
    frame: *const ob_pose,
    maxrange: c_double,
    lazy_eval: bool,
    discretize: bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle_mut(map, "map")?;
        let scan = super::scan(xyz, n, origin, frame)?;
        Ok(m.insert_scan(&scan, maxrange, lazy_eval, discretize)?)
    })
}

/// OctoMap's `insertRay(origin, end, maxrange, lazy_eval)`: the cells from `origin` to `end`
/// (3 floats each) updated as free, then `end`'s cell as occupied; with `maxrange > 0` a longer
/// ray is cut there and only its free cells are updated. Writes OctoMap's result to `*inserted`
/// (may be NULL): false, and nothing changed, when an end is outside the key range or not
/// finite.
///
/// # Safety
/// `map` NULL or live; `origin` and `end` NULL or 3 readable floats; `inserted` NULL or
/// writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_insert_ray(
    map: *mut ob_map,
    origin: *const f32,
    end: *const f32,
    maxrange: c_double,
    lazy_eval: bool,
    inserted: *mut bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle_mut(map, "map")?;
        let (origin, end) = (point(origin, "origin")?, point(end, "end")?);
        optional(inserted, m.insert_ray(origin, end, maxrange, lazy_eval));
        Ok(())
    })
}

/// OctoMap 1.9's `insertPointCloudRays(scan, sensor_origin, maxrange, lazy_eval)` on the `n`
/// points at `xyz`: for each point in turn, its ray's free cells, then its cell, through
/// `updateNode` one key at a time (every point counts). `maxrange` is ignored, as OctoMap 1.9
/// ignores it; points whose ray leaves the key range are skipped, as OctoMap skips them.
///
/// # Safety
/// `map` NULL or live; `xyz` valid for `3 n` floats (NULL when `n` is 0); `origin` NULL or 3
/// readable floats.
#[no_mangle]
pub unsafe extern "C" fn ob_map_insert_point_cloud_rays(
    map: *mut ob_map,
    xyz: *const f32,
    n: usize,
    origin: *const f32,
    _maxrange: c_double,
    lazy_eval: bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle_mut(map, "map")?;
        let (points, origin) = (points(xyz, n)?, point(origin, "origin")?);
        m.insert_point_cloud_rays(points, origin, lazy_eval);
        Ok(())
    })
}

/// Applies a batch as `insertPointCloud` does (every free key a miss, then every occupied key a
/// hit). Fails with `OB_INVALID_ARGUMENT`, the map unchanged, when the batch was made at another
/// resolution than the map's; with `OB_OUT_OF_MEMORY`, the map cleared, as
/// `ob_map_insert_point_cloud`.
///
/// # Safety
/// `map` and `batch` NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_apply_batch(
    map: *mut ob_map,
    batch: *const ob_batch,
    lazy_eval: bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle_mut(map, "map")?;
        Ok(m.apply_batch(handle(batch, "batch")?, lazy_eval)?)
    })
}

/// OctoMap's loop over key lists: `updateNode(key, false, lazy_eval)` for each of the `n_free`
/// keys at `free_cells`, in order, then `updateNode(key, true, lazy_eval)` for each of the
/// `n_occupied` keys at `occupied_cells` (e.g. an `octomap::KeySet` copied into arrays). Lists
/// without repeated keys and without keys in both are applied as a batch, in parallel; the
/// result is the same. The pointers may be NULL when their count is 0. `OB_OUT_OF_MEMORY` clears
/// the map, as `ob_map_insert_point_cloud`.
///
/// # Safety
/// `map` NULL or live; `free_cells` and `occupied_cells` valid for their counts.
#[no_mangle]
pub unsafe extern "C" fn ob_map_update_keys(
    map: *mut ob_map,
    free_cells: *const OcTreeKey,
    n_free: usize,
    occupied_cells: *const OcTreeKey,
    n_occupied: usize,
    lazy_eval: bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle_mut(map, "map")?;
        let free = slice(free_cells, n_free, "free_cells")?;
        m.update_keys(
            free,
            slice(occupied_cells, n_occupied, "occupied_cells")?,
            lazy_eval,
        );
        Ok(())
    })
}

/// What the last `ob_map_insert_point_cloud` did, to `*out`: its batch's statistics, the seconds
/// its apply took and the subtrees the apply was split into.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_last_insert_stats(
    map: *const ob_map,
    out: *mut ob_insert_stats,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle(map, "map")?;
        let (batch, apply) = (*m.last_batch().stats(), m.last_apply());
        let (apply_seconds, tasks) = (apply.seconds, apply.tasks);
        write(
            out,
            ob_insert_stats {
                batch,
                apply_seconds,
                tasks,
            },
            "out",
        )
    })
}

/// OctoMap's `updateInnerOccupancy()`: every inner node to its largest child.
///
/// # Safety
/// `map` must be NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_update_inner_occupancy(map: *mut ob_map) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { on_map(map, Map::update_inner_occupancy) }
}

/// OctoMap's `prune()`.
///
/// # Safety
/// `map` must be NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_prune(map: *mut ob_map) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { on_map(map, Map::prune) }
}

/// OctoMap's `expand()`: every pruned node expanded down to depth 16.
///
/// # Safety
/// `map` must be NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_expand(map: *mut ob_map) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { on_map(map, Map::expand) }
}

/// OctoMap's `toMaxLikelihood()`.
///
/// # Safety
/// `map` must be NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_to_max_likelihood(map: *mut ob_map) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { on_map(map, Map::to_max_likelihood) }
}

/// OctoMap's `clear()`: deletes every node.
///
/// # Safety
/// `map` must be NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_clear(map: *mut ob_map) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { on_map(map, Map::clear) }
}

/// OctoMap's `resetChangeDetection()`.
///
/// # Safety
/// `map` must be NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_reset_change_detection(map: *mut ob_map) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { on_map(map, Map::reset_change_detection) }
}

// --- queries -----------------------------------------------------------------------------------

/// OctoMap's `search(key, depth)` (`depth` 0 = 16): `*found` tells whether a node holds the key;
/// if so its log-odds and depth go to `*node`. `OB_INVALID_ARGUMENT` for a depth above 16.
///
/// # Safety
/// `map` NULL or live; `found` and `node` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_search(
    map: *const ob_map,
    key: OcTreeKey,
    depth: c_uint,
    found: *mut bool,
    node: *mut NodeInfo,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle(map, "map")?;
        let depth = depth_arg(depth)?;
        if found.is_null() || node.is_null() {
            return Err(Failure::null("found or node is NULL"));
        }
        let r = m.search(key, depth);
        found.write(r.is_some());
        if let Some(n) = r {
            node.write(n);
        }
        Ok(())
    })
}

/// OctoMap's `search(point, depth)`: as `ob_map_search`; a point outside the key range (or not
/// finite) is not found.
///
/// # Safety
/// `map` NULL or live; `xyz` NULL or 3 readable floats; `found` and `node` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_search_point(
    map: *const ob_map,
    xyz: *const f32,
    depth: c_uint,
    found: *mut bool,
    node: *mut NodeInfo,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle(map, "map")?;
        let p = point(xyz, "xyz")?;
        let depth = depth_arg(depth)?;
        if found.is_null() || node.is_null() {
            return Err(Failure::null("found or node is NULL"));
        }
        let r = m.search_point(p, depth);
        found.write(r.is_some());
        if let Some(n) = r {
            node.write(n);
        }
        Ok(())
    })
}

/// OctoMap's `castRay(origin, direction, end, ignoreUnknownCells, maxRange)`, to `*out`: its
/// return value, whether OctoMap sets `end`, and if so `end`. A ray from outside the key range
/// or with a zero direction is no hit, with no end.
///
/// # Safety
/// `map` NULL or live; `origin` and `direction` NULL or 3 readable floats; `out` NULL or
/// writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_cast_ray(
    map: *const ob_map,
    origin: *const f32,
    direction: *const f32,
    ignore_unknown: bool,
    max_range: c_double,
    out: *mut ob_ray_hit,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle(map, "map")?;
        let (o, d) = (point(origin, "origin")?, point(direction, "direction")?);
        let r = m.cast_ray(o, d, ignore_unknown, max_range);
        let (hit, end_set, end) = (r.hit, r.end.is_some(), r.end.unwrap_or_default());
        write(out, ob_ray_hit { hit, end_set, end }, "out")
    })
}

/// OctoMap's `size()`: the number of nodes, to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_size(map: *const ob_map, out: *mut usize) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { from_map(map, out, Map::size) }
}

/// OctoMap's `getNumLeafNodes()`, to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_num_leaf_nodes(map: *const ob_map, out: *mut usize) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { from_map(map, out, Map::num_leaf_nodes) }
}

/// The bytes the map holds (node store and the map itself), to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_memory_usage(map: *const ob_map, out: *mut usize) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { from_map(map, out, Map::memory_usage) }
}

/// OctoMap's `volume()`, to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_volume(map: *const ob_map, out: *mut c_double) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { from_map(map, out, Map::volume) }
}

/// OctoMap's `isChangeDetectionEnabled()`, to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_change_detection_enabled(
    map: *const ob_map,
    out: *mut bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { from_map(map, out, Map::change_detection_enabled) }
}

/// OctoMap's `numChangesDetected()`, to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_num_changes_detected(
    map: *const ob_map,
    out: *mut usize,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { from_map(map, out, Map::num_changes_detected) }
}

/// OctoMap's `getMetricMin(x, y, z)` to `out` (3 doubles).
///
/// # Safety
/// `map` NULL or live; `out` NULL or 3 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn ob_map_metric_min(map: *const ob_map, out: *mut c_double) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write_array(out, &handle(map, "map")?.metric_min(), "out") })
}
/// OctoMap's `getMetricMax(x, y, z)` to `out` (3 doubles).
///
/// # Safety
/// `map` NULL or live; `out` NULL or 3 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn ob_map_metric_max(map: *const ob_map, out: *mut c_double) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write_array(out, &handle(map, "map")?.metric_max(), "out") })
}
/// OctoMap's `getMetricSize(x, y, z)` to `out` (3 doubles).
///
/// # Safety
/// `map` NULL or live; `out` NULL or 3 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn ob_map_metric_size(map: *const ob_map, out: *mut c_double) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write_array(out, &handle(map, "map")?.metric_size(), "out") })
}

/// The key of the point `xyz` (OctoMap's `coordToKeyChecked`) to `*out`; `OB_OUT_OF_RANGE` when
/// it is outside the key range or not finite.
///
/// # Safety
/// `map` NULL or live; `xyz` NULL or 3 readable floats; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_coord_to_key(
    map: *const ob_map,
    xyz: *const f32,
    out: *mut OcTreeKey,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle(map, "map")?;
        let p = point(xyz, "xyz")?;
        let k = m
            .keys()
            .point_to_key_checked(p)
            .ok_or_else(|| Error::out_of_range(format!("point {p:?} is outside the key range")))?;
        write(out, k, "out")
    })
}

/// The centre of the node of key `key` at `depth` (OctoMap's `keyToCoord(key, depth)`, as
/// doubles; `depth` 16 for a cell) to `out` (3 doubles). `OB_INVALID_ARGUMENT` above 16.
///
/// # Safety
/// `map` NULL or live; `out` NULL or 3 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn ob_map_key_to_coord(
    map: *const ob_map,
    key: OcTreeKey,
    depth: c_uint,
    out: *mut c_double,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle(map, "map")?;
        write_array(out, &m.key_to_coord(key, depth_arg(depth)?), "out")
    })
}

// --- bounding box ------------------------------------------------------------------------------

/// OctoMap's `setBBXMin` (3 floats); `OB_OUT_OF_RANGE` (and no change) outside the key range.
///
/// # Safety
/// `map` NULL or live; `xyz` NULL or 3 readable floats.
#[no_mangle]
pub unsafe extern "C" fn ob_map_set_bbx_min(map: *mut ob_map, xyz: *const f32) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle_mut(map, "map")?;
        Ok(m.set_bbx_min(point(xyz, "xyz")?)?)
    })
}

/// OctoMap's `setBBXMax` (3 floats); `OB_OUT_OF_RANGE` (and no change) outside the key range.
///
/// # Safety
/// `map` NULL or live; `xyz` NULL or 3 readable floats.
#[no_mangle]
pub unsafe extern "C" fn ob_map_set_bbx_max(map: *mut ob_map, xyz: *const f32) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle_mut(map, "map")?;
        Ok(m.set_bbx_max(point(xyz, "xyz")?)?)
    })
}

/// OctoMap's `useBBXLimit`: limits `ob_map_insert_point_cloud` to the box.
///
/// # Safety
/// `map` must be NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_use_bbx_limit(map: *mut ob_map, enable: bool) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        handle_mut(map, "map")?.use_bbx_limit(enable);
        Ok(())
    })
}

/// The bounding-box limit, to `*out`: its corners and whether it is on.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_get_bbx(map: *const ob_map, out: *mut ob_bbx) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle(map, "map")?;
        let (min, max, enabled) = (m.bbx_min(), m.bbx_max(), m.bbx_set());
        write(out, ob_bbx { min, max, enabled }, "out")
    })
}

/// OctoMap's `inBBX(point)` to `*out`.
///
/// # Safety
/// `map` NULL or live; `xyz` NULL or 3 readable floats; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_in_bbx(
    map: *const ob_map,
    xyz: *const f32,
    out: *mut bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle(map, "map")?;
        write(out, m.in_bbx(point(xyz, "xyz")?), "out")
    })
}

// --- change detection --------------------------------------------------------------------------

/// OctoMap's `enableChangeDetection`.
///
/// # Safety
/// `map` must be NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_enable_change_detection(
    map: *mut ob_map,
    enable: bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        handle_mut(map, "map")?.enable_change_detection(enable);
        Ok(())
    })
}

/// A snapshot of the changed keys, in Morton order, in `*out` (free it with
/// `ob_changed_keys_free`; it does not change with the map).
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_changed_keys(
    map: *const ob_map,
    out: *mut *mut ob_changed_keys,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let keys = handle(map, "map")?.changed_keys().into_iter();
        let keys = keys.map(|(key, is_new)| ob_changed_key { key, is_new });
        new_handle(keys.collect(), out)
    })
}

/// A view of the snapshot's keys: `*data` (NULL when `*n` is 0) and `*n`, valid until
/// `ob_changed_keys_free`.
///
/// # Safety
/// `keys` NULL or live; `data` and `n` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_changed_keys_view(
    keys: *const ob_changed_keys,
    data: *mut *const ob_changed_key,
    n: *mut usize,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { view(handle(keys, "keys")?, data, n) })
}

/// Frees a snapshot of changed keys; NULL does nothing.
///
/// # Safety
/// `keys` must be NULL or a snapshot from `ob_map_changed_keys` that was not freed yet.
#[no_mangle]
pub unsafe extern "C" fn ob_changed_keys_free(keys: *mut ob_changed_keys) {
    // SAFETY: the handle is as the caller promises.
    unsafe { super::free(keys) }
}

// --- leaves ------------------------------------------------------------------------------------

/// A snapshot of the leaves in OctoMap's order (depth first, children 0..7), down to `max_depth`
/// (0 = 16), within the key box `bbx_min`..`bbx_max` (both NULL for none; OctoMap's
/// `leaf_bbx_iterator`), in `*out` (free it with `ob_leaves_free`; it does not change with the
/// map). `OB_INVALID_ARGUMENT` for a depth above 16.
///
/// # Safety
/// `map` NULL or live; `bbx_min`/`bbx_max` NULL or readable; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_leaves(
    map: *const ob_map,
    max_depth: c_uint,
    bbx_min: *const OcTreeKey,
    bbx_max: *const OcTreeKey,
    out: *mut *mut ob_leaves,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let (m, bbx) = (handle(map, "map")?, key_box(bbx_min, bbx_max)?);
        new_handle(m.leaves_bounded(depth_arg(max_depth)?, bbx).collect(), out)
    })
}

/// A view of the snapshot's leaves: `*data` (NULL when `*n` is 0) and `*n`, valid until
/// `ob_leaves_free`.
///
/// # Safety
/// `leaves` NULL or live; `data` and `n` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_leaves_view(
    leaves: *const ob_leaves,
    data: *mut *const Leaf,
    n: *mut usize,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { view(handle(leaves, "leaves")?, data, n) })
}

/// Frees a leaf snapshot; NULL does nothing.
///
/// # Safety
/// `leaves` must be NULL or a snapshot from `ob_map_leaves` that was not freed yet.
#[no_mangle]
pub unsafe extern "C" fn ob_leaves_free(leaves: *mut ob_leaves) {
    // SAFETY: the handle is as the caller promises.
    unsafe { super::free(leaves) }
}

// --- files -------------------------------------------------------------------------------------

/// OctoMap's `writeBinary(filename)`: converts the map to maximum likelihood and prunes it (this
/// changes the map, as in OctoMap), then writes the `.bt`. `OB_IO` when writing fails.
///
/// # Safety
/// `map` NULL or live; `path` NULL or a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn ob_map_write_binary(map: *mut ob_map, path: *const c_char) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle_mut(map, "map")?;
        Ok(m.write_binary_file(self::path(path)?)?)
    })
}

/// OctoMap's `writeBinaryConst(filename)`: the `.bt` of the map as it is.
///
/// # Safety
/// `map` NULL or live; `path` NULL or a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn ob_map_write_binary_const(
    map: *const ob_map,
    path: *const c_char,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        Ok(arg(map, "map")?
            .0
            .write_binary_const_file(self::path(path)?)?)
    })
}

/// OctoMap's `write(filename)`: the `.ot` with every node's log-odds.
///
/// # Safety
/// `map` NULL or live; `path` NULL or a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn ob_map_write(map: *const ob_map, path: *const c_char) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { Ok(handle(map, "map")?.write_file(self::path(path)?)?) })
}

/// OctoMap's `readBinary(filename)`: replaces the map's nodes and resolution by the `.bt` file.
/// `OB_IO` when it cannot be read, `OB_FORMAT` (with the byte offset in the message) when it is
/// not a valid `.bt`; on failure the map is unchanged.
///
/// # Safety
/// `map` NULL or live; `path` NULL or a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn ob_map_read_binary(map: *mut ob_map, path: *const c_char) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle_mut(map, "map")?;
        Ok(m.read_binary_file(self::path(path)?)?)
    })
}

/// OctoMap's `AbstractOcTree::read(filename)`: a new map from a `.ot` file (id `OcTree`) with
/// OctoMap's default parameters and `options` (may be NULL), in `*out`. `OB_IO`, `OB_FORMAT`.
///
/// # Safety
/// `path` NULL or a NUL-terminated string; `options` NULL or readable; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_read(
    path: *const c_char,
    options: *const ob_options,
    out: *mut *mut ob_map,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        if out.is_null() {
            return Err(Failure::null("out is NULL"));
        }
        let m = Map::read_file(self::path(path)?, super::options(options)?)?;
        new_handle(m, out)
    })
}

/// As `ob_map_write_binary`, into a new `ob_bytes` in `*out` (free it with `ob_bytes_free`).
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_write_binary_buffer(
    map: *mut ob_map,
    out: *mut *mut ob_bytes,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle_mut(map, "map")?;
        if out.is_null() {
            return Err(Failure::null("out is NULL"));
        }
        m.to_max_likelihood();
        m.prune();
        new_handle(m.binary_bytes(), out)
    })
}

/// As `ob_map_write_binary_const`, into a new `ob_bytes` in `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_write_binary_const_buffer(
    map: *const ob_map,
    out: *mut *mut ob_bytes,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { new_handle(handle(map, "map")?.binary_bytes(), out) })
}

/// As `ob_map_write`, into a new `ob_bytes` in `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_write_buffer(
    map: *const ob_map,
    out: *mut *mut ob_bytes,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { new_handle(handle(map, "map")?.full_bytes(), out) })
}

/// As `ob_map_read_binary`, from the `n` bytes at `data` (NULL when `n` is 0).
///
/// # Safety
/// `map` NULL or live; `data` valid for `n` bytes.
#[no_mangle]
pub unsafe extern "C" fn ob_map_read_binary_buffer(
    map: *mut ob_map,
    data: *const u8,
    n: usize,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle_mut(map, "map")?;
        Ok(m.read_binary(bytes(data, n)?)?)
    })
}

/// As `ob_map_read`, from the `n` bytes at `data` (NULL when `n` is 0).
///
/// # Safety
/// `data` valid for `n` bytes; `options` NULL or readable; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_read_buffer(
    data: *const u8,
    n: usize,
    options: *const ob_options,
    out: *mut *mut ob_map,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { super::ob_map_read_kind_buffer(data, n, options, super::OB_MAP_OCTREE, out) }
}

/// A view of the bytes: `*data` (NULL when `*n` is 0) and `*n`, valid until `ob_bytes_free`.
///
/// # Safety
/// `bytes` NULL or live; `data` and `n` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_bytes_view(
    bytes: *const ob_bytes,
    data: *mut *const u8,
    n: *mut usize,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { view(handle(bytes, "bytes")?, data, n) })
}

/// Frees bytes from this library; NULL does nothing.
///
/// # Safety
/// `bytes` must be NULL or bytes from this library that were not freed yet.
#[no_mangle]
pub unsafe extern "C" fn ob_bytes_free(bytes: *mut ob_bytes) {
    // SAFETY: the handle is as the caller promises.
    unsafe { super::free(bytes) }
}
