//! The C ABI's own rules, tested from inside: poisoned handles after a panic (forced through
//! the test-only hook [`super::panic_at_borrow`]) and the views' NULL arguments.

use std::ffi::CStr;
use std::ptr;

use super::*;

/// The last error message on this thread.
fn last_error() -> String {
    // SAFETY: `ob_last_error_message` never returns NULL, and the string lives until the next
    // failing call on this thread.
    unsafe { CStr::from_ptr(ob_last_error_message()) }
        .to_string_lossy()
        .into_owned()
}

/// A new map of one thread.
fn new_map() -> *mut ob_map {
    let options = ob_options {
        threads: 1,
        ..ob_options_default()
    };
    let mut map = ptr::null_mut();
    // SAFETY: both pointers are valid.
    let status = unsafe { ob_map_new(0.1, &options, &mut map) };
    assert_eq!(status, ob_status::OB_OK);
    map
}

#[test]
fn a_panic_poisons_the_map_and_only_that_map() {
    let (map, other) = (new_map(), new_map());
    panic_at_borrow(1);
    // SAFETY: the maps are live until freed below; every output is valid.
    unsafe {
        assert_eq!(ob_map_prune(map), ob_status::OB_PANIC);
        assert!(last_error().contains("forced by the test hook"));
        let mut n = 7;
        assert_eq!(ob_map_size(map, &mut n), ob_status::OB_PANIC);
        assert!(last_error().contains("map is poisoned"), "{}", last_error());
        assert_eq!(n, 7, "no output on failure");
        assert_eq!(ob_map_clear(map), ob_status::OB_PANIC);
        // The poison comes first, whatever the other arguments.
        assert_eq!(ob_map_size(map, ptr::null_mut()), ob_status::OB_PANIC);
        assert_eq!(ob_map_size(other, &mut n), ob_status::OB_OK);
        assert_eq!(n, 0);
        ob_map_free(map);
        ob_map_free(other);
    }
}

#[test]
fn a_panic_poisons_every_handle_of_the_call() {
    // SAFETY: every handle is live until freed at the end; every output is valid.
    unsafe {
        let (mut u, mut b, mut u2, mut b2) = (
            ptr::null_mut(),
            ptr::null_mut(),
            ptr::null_mut(),
            ptr::null_mut(),
        );
        for (updater, batch) in [(&mut u, &mut b), (&mut u2, &mut b2)] {
            assert_eq!(ob_updater_new(0.1, ptr::null(), updater), ob_status::OB_OK);
            assert_eq!(ob_batch_new(batch), ob_status::OB_OK);
        }
        let (points, origin) = ([[1.0f32, 0.5, 0.25]], [0.0f32; 3]);
        let update = |u, b| {
            let xyz = points.as_ptr().cast();
            ob_updater_compute_update(u, xyz, 1, origin.as_ptr(), ptr::null(), ptr::null(), b)
        };
        // The panic comes at the second handle, the batch: both are poisoned.
        panic_at_borrow(2);
        assert_eq!(update(u, b), ob_status::OB_PANIC);
        assert_eq!(update(u, b2), ob_status::OB_PANIC);
        assert!(
            last_error().contains("updater is poisoned"),
            "{}",
            last_error()
        );
        assert_eq!(update(u2, b), ob_status::OB_PANIC);
        assert!(
            last_error().contains("batch is poisoned"),
            "{}",
            last_error()
        );
        let (mut data, mut n) = (ptr::null(), 0);
        assert_eq!(
            ob_batch_free_cells(b, &mut data, &mut n),
            ob_status::OB_PANIC
        );
        // The others work on.
        assert_eq!(update(u2, b2), ob_status::OB_OK);
        assert_eq!(
            ob_batch_occupied_cells(b2, &mut data, &mut n),
            ob_status::OB_OK
        );
        assert_eq!(n, 1);
        ob_updater_free(u);
        ob_batch_free(b);
        ob_updater_free(u2);
        ob_batch_free(b2);
    }
}

#[test]
fn views_of_snapshots_check_their_arguments() {
    let map = new_map();
    // SAFETY: the map and the snapshots are live until freed; outputs are valid or NULL.
    unsafe {
        let mut keys = ptr::null_mut();
        assert_eq!(
            ob_map_changed_keys(map, ptr::null_mut()),
            ob_status::OB_NULL_ARGUMENT
        );
        assert_eq!(ob_map_changed_keys(map, &mut keys), ob_status::OB_OK);
        let (mut data, mut n) = (ptr::null(), 9);
        assert_eq!(
            ob_changed_keys_view(ptr::null(), &mut data, &mut n),
            ob_status::OB_NULL_ARGUMENT
        );
        assert_eq!(
            ob_changed_keys_view(keys, ptr::null_mut(), &mut n),
            ob_status::OB_NULL_ARGUMENT
        );
        assert_eq!(n, 9, "both outputs or neither");
        assert_eq!(
            ob_changed_keys_view(keys, &mut data, &mut n),
            ob_status::OB_OK
        );
        assert!(n == 0 && data.is_null());
        ob_changed_keys_free(keys);
        ob_changed_keys_free(ptr::null_mut());
        let mut hit = ob_ray_hit::default();
        let (origin, direction) = ([0.0f32; 3], [1.0f32, 0.0, 0.0]);
        let cast = |out| ob_map_cast_ray(map, origin.as_ptr(), direction.as_ptr(), false, 5.0, out);
        assert_eq!(cast(ptr::null_mut()), ob_status::OB_NULL_ARGUMENT);
        assert_eq!(cast(&mut hit), ob_status::OB_OK);
        assert!(!hit.hit);
        let mut bbx = ob_bbx::default();
        assert_eq!(
            ob_map_get_bbx(map, ptr::null_mut()),
            ob_status::OB_NULL_ARGUMENT
        );
        assert_eq!(ob_map_get_bbx(map, &mut bbx), ob_status::OB_OK);
        assert!(!bbx.enabled);
        let mut stats = ob_insert_stats::default();
        assert_eq!(
            ob_map_last_insert_stats(map, ptr::null_mut()),
            ob_status::OB_NULL_ARGUMENT
        );
        assert_eq!(ob_map_last_insert_stats(map, &mut stats), ob_status::OB_OK);
        assert_eq!(stats.batch.points, 0);
        ob_map_free(map);
    }
}
