//! `ob_map`'s node handles: OctoMap's navigation and editing of single nodes (`getRoot`,
//! `getNodeChild`, `createNodeChild`, `expandNode`, `pruneNode`, `updateNodeLogOdds`, ...).
//!
//! An `ob_node_handle` stays valid until its map's next change; a change made through a handle
//! (the calls below that take `ob_node_handle*`) refreshes that handle. A stale handle, or one of
//! another map, gives `OB_INVALID_ARGUMENT` and changes nothing.

use std::ffi::c_uint;

use super::map::{ob_map, optional};
use super::{arg, guard, handle, handle_mut, ob_status, write, Failure, Result};
use crate::map::{Map, NodeHandle, TreeNode};

/// OctoMap's `getRoot()`: `*exists` tells whether the map has a root (it has none while empty);
/// where it has, its handle goes to `*out`.
///
/// # Safety
/// `map` NULL or live; `exists` and `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_root(
    map: *const ob_map,
    exists: *mut bool,
    out: *mut NodeHandle,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        if exists.is_null() || out.is_null() {
            return Err(Failure::null("exists or out is NULL"));
        }
        let root = handle(map, "map")?.root();
        write(exists, root.is_some(), "exists")?;
        if let Some(r) = root {
            write(out, r, "out")?;
        }
        Ok(())
    })
}

/// Runs `f` on the map and the node for a read-only call and writes its result to `out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
unsafe fn query<T>(
    map: *const ob_map,
    node: NodeHandle,
    out: *mut T,
    f: impl FnOnce(&Map, &NodeHandle) -> crate::error::Result<T>,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let m = handle(map, "map")?;
        if out.is_null() {
            return Err(Failure::null("out is NULL"));
        }
        write(out, f(m, &node)?, "out")
    })
}

/// Runs the change `f` on the map through `*node`, refreshes `*node` and writes `f`'s result to
/// `out` (which may be NULL).
///
/// # Safety
/// `map` NULL or live; `node` NULL or readable and writable; `out` NULL or writable.
unsafe fn change<T>(
    map: *mut ob_map,
    node: *mut NodeHandle,
    out: *mut T,
    f: impl FnOnce(&mut Map, &mut NodeHandle) -> crate::error::Result<T>,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { change_body(map, node, out, f) })
}

/// [`change`] inside the panic boundary.
///
/// # Safety
/// As [`change`].
unsafe fn change_body<T>(
    map: *mut ob_map,
    node: *mut NodeHandle,
    out: *mut T,
    f: impl FnOnce(&mut Map, &mut NodeHandle) -> crate::error::Result<T>,
) -> Result<()> {
    // SAFETY: as the caller promises.
    let mut h = unsafe { *arg(node, "node")? };
    // SAFETY: as the caller promises.
    let m = unsafe { handle_mut(map, "map")? };
    let v = f(m, &mut h)?;
    // SAFETY: as the caller promises.
    unsafe {
        node.write(h);
        optional(out, v);
    }
    Ok(())
}

/// The node of `node` as `ob_map_tree_nodes` shows it (key, depth, log-odds, size, centre;
/// `is_leaf` when it has no children), to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_node(
    map: *const ob_map,
    node: NodeHandle,
    out: *mut TreeNode,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { query(map, node, out, |m, h| m.node(h)) }
}

/// OctoMap's `nodeHasChildren(node)`, to `*out`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_node_has_children(
    map: *const ob_map,
    node: NodeHandle,
    out: *mut bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { query(map, node, out, |m, h| m.node_has_children(h)) }
}

/// OctoMap's `nodeChildExists(node, child)`, to `*out`; `OB_INVALID_ARGUMENT` for a child index
/// above 7.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_node_child_exists(
    map: *const ob_map,
    node: NodeHandle,
    child: c_uint,
    out: *mut bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { query(map, node, out, |m, h| m.node_child_exists(h, child)) }
}

/// OctoMap's `getNodeChild(node, child)`: the child's handle to `*out`; `OB_INVALID_ARGUMENT`
/// where the child does not exist (where OctoMap's assertion fails).
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_node_child(
    map: *const ob_map,
    node: NodeHandle,
    child: c_uint,
    out: *mut NodeHandle,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { query(map, node, out, |m, h| m.node_child(h, child)) }
}

/// OctoMap's `isNodeCollapsible(node)`, to `*out`: all eight children exist, have no children
/// and equal log-odds.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_is_node_collapsible(
    map: *const ob_map,
    node: NodeHandle,
    out: *mut bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { query(map, node, out, |m, h| m.is_node_collapsible(h)) }
}

/// OctoMap's `createNodeChild(node, child)`: a new child of log-odds 0 (`ob_map_size` grows by
/// one), its handle to `*out`; `*node` is refreshed. `OB_INVALID_ARGUMENT` where the child exists
/// (OctoMap's assertion), the node is at depth 16 or the index is above 7.
///
/// # Safety
/// `map` NULL or live; `node` NULL or readable and writable; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_create_node_child(
    map: *mut ob_map,
    node: *mut NodeHandle,
    child: c_uint,
    out: *mut NodeHandle,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        if out.is_null() {
            return Err(Failure::null("out is NULL"));
        }
        change_body(map, node, out, |m, h| m.create_node_child(h, child))
    })
}

/// OctoMap's `deleteNodeChild(node, child)`: the child goes with everything below it;
/// `ob_map_size` drops by one, as in OctoMap (which does not count the nodes below). `*node` is
/// refreshed. `OB_INVALID_ARGUMENT` where the child does not exist.
///
/// # Safety
/// `map` NULL or live; `node` NULL or readable and writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_delete_node_child(
    map: *mut ob_map,
    node: *mut NodeHandle,
    child: c_uint,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe {
        change(map, node, std::ptr::null_mut(), |m, h| {
            m.delete_node_child(h, child)
        })
    }
}

/// OctoMap's `expandNode(node)`: eight children with the node's log-odds (`ob_map_size` grows
/// by eight); `*node` is refreshed. `OB_INVALID_ARGUMENT` where the node has children (OctoMap's
/// assertion) or is at depth 16.
///
/// # Safety
/// `map` NULL or live; `node` NULL or readable and writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_expand_node(map: *mut ob_map, node: *mut NodeHandle) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { change(map, node, std::ptr::null_mut(), Map::expand_node) }
}

/// OctoMap's `pruneNode(node)`: where the node is collapsible it takes its children's log-odds
/// and loses them (`ob_map_size` drops by eight); whether it did goes to `*out` (may be NULL).
/// `*node` is refreshed.
///
/// # Safety
/// `map` NULL or live; `node` NULL or readable and writable; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_prune_node(
    map: *mut ob_map,
    node: *mut NodeHandle,
    out: *mut bool,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { change(map, node, out, Map::prune_node) }
}

/// OcTreeNode's `setLogOdds(value)`: the node's log-odds becomes `value`, unclamped; the nodes
/// above keep theirs. `*node` is refreshed.
///
/// # Safety
/// `map` NULL or live; `node` NULL or readable and writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_set_node_log_odds(
    map: *mut ob_map,
    node: *mut NodeHandle,
    value: f32,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe {
        change(map, node, std::ptr::null_mut(), |m, h| {
            m.set_node_log_odds(h, value)
        })
    }
}

/// OctoMap's `updateNodeLogOdds(node, update)`: adds `update` and clamps to the clamping
/// bounds; the nodes above keep theirs. `*node` is refreshed.
///
/// # Safety
/// `map` NULL or live; `node` NULL or readable and writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_update_node_log_odds(
    map: *mut ob_map,
    node: *mut NodeHandle,
    update: f32,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe {
        change(map, node, std::ptr::null_mut(), |m, h| {
            m.update_node_log_odds(h, update)
        })
    }
}

/// OctoMap's `integrateHit(node)` (`integrate_miss` false) or `integrateMiss(node)` (true):
/// `ob_map_update_node_log_odds` with the hit or miss log-odds. `*node` is refreshed.
///
/// # Safety
/// `map` NULL or live; `node` NULL or readable and writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_integrate_node(
    map: *mut ob_map,
    node: *mut NodeHandle,
    occupied: bool,
) -> ob_status {
    let f = if occupied {
        Map::integrate_hit
    } else {
        Map::integrate_miss
    };
    // SAFETY: the pointers are as the caller promises.
    unsafe { change(map, node, std::ptr::null_mut(), f) }
}

/// OctoMap's `nodeToMaxLikelihood(node)`: the upper clamping bound when the node is occupied,
/// else the lower one. `*node` is refreshed.
///
/// # Safety
/// `map` NULL or live; `node` NULL or readable and writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_node_to_max_likelihood(
    map: *mut ob_map,
    node: *mut NodeHandle,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { change(map, node, std::ptr::null_mut(), Map::node_to_max_likelihood) }
}

/// OcTreeNode's `updateOccupancyChildren()`: the node takes its children's largest log-odds
/// (`-FLT_MAX` when it has none, as OctoMap's `getMaxChildLogOdds`). `*node` is refreshed.
///
/// # Safety
/// `map` NULL or live; `node` NULL or readable and writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_update_occupancy_children(
    map: *mut ob_map,
    node: *mut NodeHandle,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe {
        change(
            map,
            node,
            std::ptr::null_mut(),
            Map::update_occupancy_children,
        )
    }
}

/// The data beside the node's log-odds, to `*out`: a colour map's colour as
/// `r | g << 8 | b << 16` (ColorOcTreeNode's `getColor`), a stamped map's time stamp
/// (OcTreeNodeStamped's `getTimestamp`), 0 for an `OcTree`.
///
/// # Safety
/// `map` NULL or live; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_node_data(
    map: *const ob_map,
    node: NodeHandle,
    out: *mut u32,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe { query(map, node, out, |m, h| m.node_data_word(h)) }
}

/// Sets the data beside the node's log-odds (ColorOcTreeNode's `setColor`, as
/// `r | g << 8 | b << 16`; OcTreeNodeStamped's `setTimestamp`); refreshes `*node`.
/// `OB_INVALID_ARGUMENT` for an `OcTree`, whose nodes hold none.
///
/// # Safety
/// `map` NULL or live; `node` NULL or readable and writable.
#[no_mangle]
pub unsafe extern "C" fn ob_map_set_node_data(
    map: *mut ob_map,
    node: *mut NodeHandle,
    data: u32,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    unsafe {
        change(map, node, std::ptr::null_mut::<()>(), |m, h| {
            m.set_node_data_word(h, data)
        })
    }
}
