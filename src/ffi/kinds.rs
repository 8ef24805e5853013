//! `ob_map`'s kinds: maps with OctoMap's `ColorOcTree` and `OcTreeStamped` semantics (a colour
//! or a time stamp per node), made and read as such, and their own calls. Every other `ob_map_*`
//! call works on every kind, with the kind's rules.

use std::ffi::{c_double, c_uint, c_void};

use super::map::{depth_arg, ob_map, optional};
use super::{arg, guard, handle, handle_mut, new_handle, ob_options, ob_status, write, Failure};
use crate::error::Error;
use crate::key::OcTreeKey;
use crate::map::{ColorOp, Map, MapKind};

/// The tree type of a map (see `ob_map_new_kind`).
pub type ob_map_kind = u32;
/// OctoMap's `OcTree`: log-odds only (what `ob_map_new` makes).
pub const OB_MAP_OCTREE: ob_map_kind = 0;
/// OctoMap's `ColorOcTree`: log-odds and an RGB colour per node (white until set).
pub const OB_MAP_COLOR_OCTREE: ob_map_kind = 1;
/// OctoMap's `OcTreeStamped`: log-odds and the time of the node's last update per node.
pub const OB_MAP_OCTREE_STAMPED: ob_map_kind = 2;

/// How `ob_map_color_node` changes a colour.
pub type ob_color_op = u32;
/// OctoMap's `setNodeColor`.
pub const OB_COLOR_SET: ob_color_op = 0;
/// OctoMap's `averageNodeColor`: the mean of the node's colour (where set) and the new one.
pub const OB_COLOR_AVERAGE: ob_color_op = 1;
/// OctoMap's `integrateNodeColor`: the colours weighted by the node's occupancy (where set).
pub const OB_COLOR_INTEGRATE: ob_color_op = 2;

/// A stamped map's clock: returns the time in seconds, called with the `user` pointer given to
/// `ob_map_set_clock`.
pub type ob_clock = Option<unsafe extern "C" fn(user: *mut c_void) -> u32>;

fn kind_arg(kind: ob_map_kind) -> super::Result<MapKind> {
    match kind {
        OB_MAP_OCTREE => Ok(MapKind::OcTree),
        OB_MAP_COLOR_OCTREE => Ok(MapKind::ColorOcTree),
        OB_MAP_OCTREE_STAMPED => Ok(MapKind::OcTreeStamped),
        k => Err(Error::invalid(format!("unknown map kind {k}")).into()),
    }
}

/// Creates an empty map of tree type `kind` (`OB_MAP_*`), otherwise as `ob_map_new`.
/// `OB_INVALID_ARGUMENT` also for an unknown kind.
///
/// # Safety
/// `options` NULL or readable; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_new_kind(
    resolution: c_double,
    options: *const ob_options,
    kind: ob_map_kind,
    out: *mut *mut ob_map,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        if out.is_null() {
            return Err(Failure::null("out is NULL"));
        }
        let m = Map::with_kind(resolution, super::options(options)?, kind_arg(kind)?)?;
        new_handle(m, out)
    })
}

/// The map's tree type (`OB_MAP_*`), to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_get_kind(map: *const ob_map, out: *mut ob_map_kind) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write(out, handle(map, "map")?.kind() as ob_map_kind, "out") })
}

/// As `ob_map_read_buffer` for a map of tree type `kind`: the `.ot`'s id must be the kind's
/// (`OcTree`, `ColorOcTree`, `OcTreeStamped`), else `OB_FORMAT`. A `ColorOcTree`'s file holds
/// its colours; an `OcTreeStamped`'s holds no stamps (they read as 0), as OctoMap writes it.
///
/// # Safety
/// `data` valid for `n` bytes (NULL when `n` is 0); `options` NULL or readable; `out` NULL or
/// writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_read_kind_buffer(
    data: *const u8,
    n: usize,
    options: *const ob_options,
    kind: ob_map_kind,
    out: *mut *mut ob_map,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        if out.is_null() {
            return Err(Failure::null("out is NULL"));
        }
        let bytes = super::slice(data, n, "data")?;
        let m = Map::read_kind(bytes, super::options(options)?, kind_arg(kind)?)?;
        new_handle(m, out)
    })
}

/// Changes the colour of the node that `search(*key)` finds (a pruned node above the cell
/// included) as `op` says (`OB_COLOR_*`: OctoMap's `setNodeColor`, `averageNodeColor`,
/// `integrateNodeColor`); `*found` (may be NULL) tells whether there was one (OctoMap returns
/// NULL where not; nothing changes then). `OB_INVALID_ARGUMENT` unless the map is a colour map,
/// or for an unknown `op`.
///
/// # Safety
/// `map` NULL or live; `key` NULL or readable; `found` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_color_node(
    map: *mut ob_map,
    key: *const OcTreeKey,
    r: u8,
    g: u8,
    b: u8,
    op: ob_color_op,
    found: *mut bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let key = *arg(key, "key")?;
        let op = match op {
            OB_COLOR_SET => ColorOp::Set,
            OB_COLOR_AVERAGE => ColorOp::Average,
            OB_COLOR_INTEGRATE => ColorOp::Integrate,
            o => return Err(Error::invalid(format!("unknown colour operation {o}")).into()),
        };
        let f = handle_mut(map, "map")?.color_node(key, [r, g, b], op)?;
        optional(found, f);
        Ok(())
    })
}

/// The data beside the log-odds of the node `search(*key, depth)` finds (a colour map's colour
/// as `r | g << 8 | b << 16`, a stamped map's time stamp, 0 for an `OcTree`) to `*out`, and
/// whether there is one to `*found` (`*out` is left alone in unknown space).
/// `OB_INVALID_ARGUMENT` for a depth above 16.
///
/// # Safety
/// `map` NULL or live; `key` NULL or readable; `found` and `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_search_data(
    map: *const ob_map,
    key: *const OcTreeKey,
    depth: c_uint,
    found: *mut bool,
    out: *mut u32,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let key = *arg(key, "key")?;
        let depth = depth_arg(depth)?;
        if found.is_null() || out.is_null() {
            return Err(Failure::null("found or out is NULL"));
        }
        let m = handle(map, "map")?;
        let at = m.locate_key(key, depth);
        write(found, at.is_some(), "found")?;
        if let Some((b, s)) = at {
            write(out, m.word_at(b, s), "out")?;
        }
        Ok(())
    })
}

/// OctoMap's `OcTreeStamped::getLastUpdateTime()`: the root's time stamp (0 for an empty map),
/// to `*out`. `OB_INVALID_ARGUMENT` unless the map is a stamped map.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_last_update_time(map: *const ob_map, out: *mut u32) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write(out, handle(map, "map")?.last_update_time()?, "out") })
}

/// OctoMap's `OcTreeStamped::degradeOutdatedNodes(time_thres)`: every occupied leaf stamped more
/// than `time_thres` seconds before the clock's time gets one miss. `OB_INVALID_ARGUMENT` unless
/// the map is a stamped map.
///
/// # Safety
/// `map` NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_degrade_outdated_nodes(
    map: *mut ob_map,
    time_thres: u32,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { Ok(handle_mut(map, "map")?.degrade_outdated_nodes(time_thres)?) })
}

/// A C clock and its user pointer, called on the thread that calls the map.
struct CClock(unsafe extern "C" fn(*mut c_void) -> u32, *mut c_void);

impl CClock {
    /// The clock's time.
    fn now(&self) -> u32 {
        // SAFETY: as the caller of `ob_map_set_clock` promises.
        unsafe { (self.0)(self.1) }
    }
}

// SAFETY: the caller of `ob_map_set_clock` promises that the clock may be called from any
// thread that uses the map (one at a time).
unsafe impl Send for CClock {}
// SAFETY: as above.
unsafe impl Sync for CClock {}

/// Sets where a stamped map's time (seconds) comes from: `clock(user)`, read once per operation
/// (an insert, an update, `degradeOutdatedNodes`), on the thread that calls the map; NULL for
/// the system clock (OctoMap's `time(NULL)`). A copy of the map shares the clock. Any kind of
/// map takes one; only a stamped map reads it.
///
/// # Safety
/// `map` NULL or live; `clock` NULL or a function that may be called with `user` whenever the map
/// is used, from whichever thread uses it, as long as the map (or a copy) lives. It must not use
/// the map.
#[no_mangle]
pub unsafe extern "C" fn ob_map_set_clock(
    map: *mut ob_map,
    clock: ob_clock,
    user: *mut c_void,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle_mut(map, "map")?;
        m.set_clock(clock.map(|f| {
            let c = CClock(f, user);
            std::sync::Arc::new(move || c.now()) as crate::map::Clock
        }));
        Ok(())
    })
}

/// Every node's data beside its log-odds (as `ob_map_search_data` gives them) in OctoMap's
/// `tree_iterator` order (depth first, children 0..7): `*count` (may not be NULL) gets the number
/// of nodes with data (0 for an `OcTree`), and the words go to `out` unless it is NULL (a first
/// call with NULL asks for the count); `OB_INVALID_ARGUMENT` where `capacity` is below the count
/// (`*count` is written anyway).
///
/// # Safety
/// `map` NULL or live; `out` NULL or valid for writing `capacity` words; `count` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_get_data(
    map: *const ob_map,
    out: *mut u32,
    capacity: usize,
    count: *mut usize,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        if count.is_null() {
            return Err(Failure::null("count is NULL"));
        }
        let words = handle(map, "map")?.data_words();
        count.write(words.len());
        if out.is_null() || words.is_empty() {
            return Ok(());
        }
        if capacity < words.len() {
            return Err(Error::invalid(format!(
                "capacity {capacity} is below the {} nodes",
                words.len()
            ))
            .into());
        }
        std::ptr::copy_nonoverlapping(words.as_ptr(), out, words.len());
        Ok(())
    })
}

/// Sets every node's data from the `n` words at `data`, in `ob_map_get_data`'s order.
/// `OB_INVALID_ARGUMENT`, the map unchanged, unless `n` is the number of nodes (0 for an
/// `OcTree`).
///
/// # Safety
/// `map` NULL or live; `data` valid for reading `n` words (NULL when `n` is 0).
#[no_mangle]
pub unsafe extern "C" fn ob_map_set_data(
    map: *mut ob_map,
    data: *const u32,
    n: usize,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let words = super::slice(data, n, "data")?;
        Ok(handle_mut(map, "map")?.set_data_words(words)?)
    })
}
