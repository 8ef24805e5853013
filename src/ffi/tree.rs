//! `ob_map`'s calls on the tree as a whole and on single nodes: copying and comparing maps,
//! every node in OctoMap's order (the `ob_tree_nodes` snapshot), node counts, and deleting nodes.

use std::ffi::c_uint;

use super::map::{depth_arg, ob_map};
use super::{
    guard, handle, handle_mut, handles, new_handle, ob_key_ray, ob_status, point, view, write,
    Poison,
};
use crate::error::Error;
use crate::key::OcTreeKey;
use crate::map::TreeNode;

/// A snapshot of nodes, inner ones included (see `ob_map_tree_nodes`). One thread at a time.
pub struct ob_tree_nodes(Vec<TreeNode>, Poison);

handles!(ob_tree_nodes(Vec<TreeNode>));

/// OctoMap's copy constructor: a new map in `*out` (free it with `ob_map_free`) with the tree,
/// the parameters, the bounding box and change detection of `map`, and `map`'s options.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_clone(map: *const ob_map, out: *mut *mut ob_map) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { new_handle(handle(map, "map")?.clone(), out) })
}

/// OctoMap's `operator==`, to `*out`: the same resolution, node count and nodes (depth, key and
/// log-odds in iteration order); the parameters are not compared. Log-odds compare as floats, as in
/// OctoMap: a map holding a NaN is not equal even to itself.
///
/// # Safety
/// `a` and `b` NULL or live (they may be the same map); `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_equal(
    a: *const ob_map,
    b: *const ob_map,
    out: *mut bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write(out, handle(a, "a")? == handle(b, "b")?, "out") })
}

/// A snapshot of every node down to `max_depth` (0 = 16), inner nodes included, in OctoMap's
/// order (`begin_tree(maxDepth)`: depth first, children 0..7), in `*out` (free it with
/// `ob_tree_nodes_free`). `OB_INVALID_ARGUMENT` for a depth above 16.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_tree_nodes(
    map: *const ob_map,
    max_depth: c_uint,
    out: *mut *mut ob_tree_nodes,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let nodes = handle(map, "map")?.tree_nodes(depth_arg(max_depth)?);
        new_handle(nodes.collect(), out)
    })
}

/// A view of the snapshot's nodes: `*data` (NULL when `*n` is 0) and `*n`, valid until
/// `ob_tree_nodes_free`.
///
/// # Safety
/// `nodes` NULL or live; `data` and `n` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_tree_nodes_view(
    nodes: *const ob_tree_nodes,
    data: *mut *const TreeNode,
    n: *mut usize,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { view(handle(nodes, "nodes")?, data, n) })
}

/// Frees a node snapshot; NULL does nothing.
///
/// # Safety
/// `nodes` must be NULL or a snapshot from `ob_map_tree_nodes` that was not freed yet.
#[no_mangle]
pub unsafe extern "C" fn ob_tree_nodes_free(nodes: *mut ob_tree_nodes) {
    // SAFETY: the handle is as the caller promises.
    unsafe { super::free(nodes) }
}

/// OctoMap's `calcNumNodes()`: the nodes counted by walking the tree, to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_calc_num_nodes(map: *const ob_map, out: *mut usize) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write(out, handle(map, "map")?.calc_num_nodes(), "out") })
}

/// OctoMap's `memoryFullGrid()`: the bytes of a dense grid over the map's metric size, to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_memory_full_grid(map: *const ob_map, out: *mut u64) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write(out, handle(map, "map")?.memory_full_grid(), "out") })
}

/// OctoMap's `deleteNode(key, depth)` (`depth` 0 = 16): deletes the node with everything below
/// it (pruned nodes on the way are expanded; a parent left without children goes too) and writes
/// OctoMap's return value to `*out` (may be NULL): true when the map was empty or the root lost
/// its last child. As in OctoMap, `ob_map_size` drops by one per deleted node, not counting the
/// nodes below a deleted inner node (`ob_map_calc_num_nodes` counts what is left).
/// `OB_INVALID_ARGUMENT` for a depth above 16.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_delete_node(
    map: *mut ob_map,
    key: OcTreeKey,
    depth: c_uint,
    out: *mut bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let (m, depth) = (handle_mut(map, "map")?, depth_arg(depth)?);
        super::map::optional(out, m.delete_node(key, depth));
        Ok(())
    })
}

/// OctoMap's `deleteNode(point, depth)` on the point `xyz` (3 floats): as `ob_map_delete_node`;
/// a point outside the key range (or not finite) deletes nothing and gives false.
///
/// # Safety
/// `map` NULL or live; `xyz` NULL or 3 readable floats; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_delete_node_point(
    map: *mut ob_map,
    xyz: *const f32,
    depth: c_uint,
    out: *mut bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle_mut(map, "map")?;
        let (p, depth) = (point(xyz, "xyz")?, depth_arg(depth)?);
        super::map::optional(out, m.delete_node_point(p, depth));
        Ok(())
    })
}

/// OctoMap's `setResolution(r)`: the nodes stay, at the new cell size (their keys are kept, so
/// their coordinates scale). `OB_INVALID_ARGUMENT`, the map unchanged, for a resolution that is
/// not finite and positive (OctoMap takes any).
///
/// # Safety
/// `map` NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_set_resolution(map: *mut ob_map, resolution: f64) -> ob_status {
    // SAFETY: the pointer is as the caller promises.
    guard(|| unsafe { Ok(handle_mut(map, "map")?.set_resolution(resolution)?) })
}

/// OctoMap's `swapContent(other)`: the two maps swap their nodes (and node counts); everything
/// else (resolution, parameters, bounding box, change detection) stays with each map. `a` and `b`
/// may be the same map. `OB_INVALID_ARGUMENT`, both unchanged, for maps of different kinds.
///
/// # Safety
/// `a` and `b` NULL or live.
#[no_mangle]
pub unsafe extern "C" fn ob_map_swap_content(a: *mut ob_map, b: *mut ob_map) -> ob_status {
    // SAFETY: the pointers are as the caller promises; one map is borrowed once.
    guard(|| unsafe {
        let a = handle_mut(a, "a")?;
        if !std::ptr::eq(&*a, b.cast_const().cast()) {
            a.swap_content(handle_mut(b, "b")?)?;
        }
        Ok(())
    })
}

/// OctoMap's `computeRayKeys(origin, end, ray)` at the map's resolution, into `ray` (3 floats
/// each end): as `ob_updater_compute_ray_keys`.
///
/// # Safety
/// `map` and `ray` NULL or live; `origin` and `end` NULL or 3 readable floats.
#[no_mangle]
pub unsafe extern "C" fn ob_map_compute_ray_keys(
    map: *const ob_map,
    origin: *const f32,
    end: *const f32,
    ray: *mut ob_key_ray,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let (m, r) = (handle(map, "map")?, handle_mut(ray, "ray")?);
        let (o, e) = (point(origin, "origin")?, point(end, "end")?);
        super::ray::cast_into(m.keys(), o, e, r)
    })
}

/// OctoMap's `setNodeValue(key, log_odds_value, lazy_eval)`: the cell (created or expanded where
/// needed) gets `log_odds_value` clamped to the clamping bounds; its log-odds afterwards goes to
/// `*log_odds` (may be NULL).
///
/// # Safety
/// `map` NULL or live; `log_odds` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_set_node_value(
    map: *mut ob_map,
    key: OcTreeKey,
    log_odds_value: f32,
    lazy_eval: bool,
    log_odds: *mut f32,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let v = handle_mut(map, "map")?.set_node_value(key, log_odds_value, lazy_eval);
        super::map::optional(log_odds, v);
        Ok(())
    })
}

/// OctoMap's `setNodeValue(point, log_odds_value, lazy_eval)` on the point `xyz` (3 floats):
/// `OB_OUT_OF_RANGE` (and no change) when it is outside the key range or not finite.
///
/// # Safety
/// `map` NULL or live; `xyz` NULL or 3 readable floats; `log_odds` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_set_node_value_point(
    map: *mut ob_map,
    xyz: *const f32,
    log_odds_value: f32,
    lazy_eval: bool,
    log_odds: *mut f32,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let (m, p) = (handle_mut(map, "map")?, point(xyz, "xyz")?);
        let v = m.set_node_value_point(p, log_odds_value, lazy_eval);
        let v =
            v.ok_or_else(|| Error::out_of_range(format!("point {p:?} is outside the key range")))?;
        super::map::optional(log_odds, v);
        Ok(())
    })
}

/// OctoMap's `inBBX(key)`: whether `key` lies in the key box of the bounding box (its corners'
/// keys as `ob_map_set_bbx_min`/`_max` computed them), to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_in_bbx_key(
    map: *const ob_map,
    key: OcTreeKey,
    out: *mut bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write(out, handle(map, "map")?.in_bbx_key(key), "out") })
}

/// One coordinate's key at the map's resolution: OctoMap's `coordToKeyChecked(coordinate, key)`
/// when `checked` (`OB_OUT_OF_RANGE` outside the key range, or for NaN), else its unchecked
/// `coordToKey(coordinate)` (out-of-range values wrap as they do in OctoMap on x86-64), to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_coord_to_key_axis(
    map: *const ob_map,
    coordinate: f64,
    checked: bool,
    out: *mut u16,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let keys = handle(map, "map")?.keys();
        let key = match checked {
            true => keys.coord_to_key_checked(coordinate).ok_or_else(|| {
                Error::out_of_range(format!("coordinate {coordinate} is outside the key range"))
            })?,
            false => keys.coord_to_key(coordinate),
        };
        write(out, key, "out")
    })
}
