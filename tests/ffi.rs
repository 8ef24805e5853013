//! The C ABI called from Rust as a C program calls it: handles, key views, statistics, the map,
//! and NULL, misaligned and out-of-range arguments. Small on purpose: `scripts/sanitizers.sh`
//! runs it under Miri, which checks the raw pointers of `src/ffi` (and, through a three-thread
//! updater and map, the team, the merge and the parallel apply) for undefined behaviour. The C++
//! tests in `cpp_tests/` cover the same ABI at full size.

use std::ffi::CStr;
use std::ptr;

use octobatch::ffi::*;
use octobatch::{Method, OcTreeKey, Options, Scan, UpdateParams, Updater};

/// Fails with the library's message unless `status` is `OB_OK`.
fn ok(status: ob_status) {
    assert_eq!(status, ob_status::OB_OK, "{}", last_error());
}

fn last_error() -> String {
    // SAFETY: the message is a NUL-terminated string that lives until the next failing call.
    unsafe { CStr::from_ptr(ob_last_error_message()) }
        .to_string_lossy()
        .into_owned()
}

/// A small scan: rays from near the origin in every direction, with a NaN and a far point.
fn points() -> Vec<[f32; 3]> {
    let mut x: u32 = 17;
    let mut next = || {
        x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (x >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0
    };
    let mut p: Vec<[f32; 3]> = (0..40).map(|_| [next(), next(), next() * 0.5]).collect();
    p.push([f32::NAN, 0.0, 0.0]);
    p.push([1e9, 0.0, 0.0]);
    p
}

/// The keys of a view written by `view(keys, n)`, copied out.
fn keys_of(view: impl FnOnce(*mut *const OcTreeKey, *mut usize) -> ob_status) -> Vec<OcTreeKey> {
    let (mut keys, mut n) = (ptr::null(), usize::MAX);
    ok(view(&mut keys, &mut n));
    if n == 0 {
        return Vec::new();
    }
    assert!(!keys.is_null());
    // SAFETY: the view holds `n` keys and lives as long as its batch.
    unsafe { std::slice::from_raw_parts(keys, n) }.to_vec()
}

#[test]
fn batches_through_the_c_abi_equal_the_rust_api() {
    let points = points();
    let origin = [0.05f32, -0.02, 0.01];
    let reference = Updater::new(
        0.1,
        Options {
            threads: 1,
            method: Method::Serial,
            strict: false,
        },
    )
    .unwrap()
    .compute_update(&Scan::new(&points, origin), &UpdateParams::default())
    .unwrap();
    assert!(!reference.free().is_empty() && !reference.occupied().is_empty());

    for method in [OB_METHOD_AUTO, OB_METHOD_KD_BALANCED, OB_METHOD_SHARED] {
        // SAFETY: every pointer handed in is valid for what the function reads or writes, and
        // every handle is freed once.
        unsafe {
            let mut options = ob_options_default();
            options.threads = 3;
            options.method = method;
            let mut updater = ptr::null_mut();
            ok(ob_updater_new(0.1, &options, &mut updater));
            let mut batch = ptr::null_mut();
            ok(ob_batch_new(&mut batch));
            let params = ob_update_params_default();
            for _ in 0..2 {
                // Twice: the second call reuses the updater's and the batch's buffers.
                ok(ob_updater_compute_update(
                    updater,
                    points.as_ptr().cast(),
                    points.len(),
                    origin.as_ptr(),
                    ptr::null(),
                    &params,
                    batch,
                ));
                let free = keys_of(|k, n| ob_batch_free_cells(batch, k, n));
                let occupied = keys_of(|k, n| ob_batch_occupied_cells(batch, k, n));
                assert_eq!(free, reference.free(), "method {method}");
                assert_eq!(occupied, reference.occupied(), "method {method}");
            }
            let mut stats = std::mem::zeroed();
            ok(ob_batch_get_stats(batch, &mut stats));
            assert_eq!(stats.skipped_points, 2);
            let (mut data, mut threads) = (ptr::null(), 0);
            ok(ob_batch_thread_stats(batch, &mut data, &mut threads));
            let per_thread = std::slice::from_raw_parts(data, threads);
            let rays: u64 = per_thread.iter().map(|t| t.rays).sum();
            assert_eq!(rays, stats.rays);
            ob_batch_free(batch);
            ob_updater_free(updater);
        }
    }
}

#[test]
fn bad_arguments_are_errors_not_accesses() {
    let points = points();
    // SAFETY: as above; the bad pointers are NULL or misaligned and must not be read.
    unsafe {
        let mut updater = ptr::null_mut();
        assert_eq!(
            ob_updater_new(0.1, ptr::null(), ptr::null_mut()),
            ob_status::OB_NULL_ARGUMENT
        );
        assert_eq!(
            ob_updater_new(-1.0, ptr::null(), &mut updater),
            ob_status::OB_INVALID_ARGUMENT
        );
        assert!(last_error().contains("resolution"), "{}", last_error());
        ok(ob_updater_new(0.2, ptr::null(), &mut updater));
        let mut batch = ptr::null_mut();
        ok(ob_batch_new(&mut batch));
        let origin = [0.0f32; 3];
        let compute = |xyz: *const f32, n: usize, origin: *const f32| {
            ob_updater_compute_update(updater, xyz, n, origin, ptr::null(), ptr::null(), batch)
        };
        assert_eq!(
            compute(ptr::null(), 3, origin.as_ptr()),
            ob_status::OB_NULL_ARGUMENT
        );
        assert_eq!(
            compute(points.as_ptr().cast(), 1, ptr::null()),
            ob_status::OB_NULL_ARGUMENT
        );
        // One byte past a float: misaligned.
        let misaligned = points.as_ptr().cast::<u8>().add(1).cast::<f32>();
        assert_eq!(
            compute(misaligned, 1, origin.as_ptr()),
            ob_status::OB_INVALID_ARGUMENT
        );
        assert_eq!(
            compute(points.as_ptr().cast(), usize::MAX / 4, origin.as_ptr()),
            ob_status::OB_INVALID_ARGUMENT
        );
        // A failed call leaves the batch as it was (empty), and NULL outputs are refused.
        assert!(keys_of(|k, n| ob_batch_free_cells(batch, k, n)).is_empty());
        let mut n = 0;
        assert_eq!(
            ob_batch_free_cells(batch, ptr::null_mut(), &mut n),
            ob_status::OB_NULL_ARGUMENT
        );
        ok(compute(ptr::null(), 0, origin.as_ptr()));
        let mut key = OcTreeKey::new(0, 0, 0);
        ok(ob_updater_coord_to_key(updater, origin.as_ptr(), &mut key));
        assert_eq!(key, OcTreeKey::new(32768, 32768, 32768));
        let far = [1e9f32, 0.0, 0.0];
        assert_eq!(
            ob_updater_coord_to_key(updater, far.as_ptr(), &mut key),
            ob_status::OB_OUT_OF_RANGE
        );
        let mut ray = ptr::null_mut();
        ok(ob_key_ray_new(&mut ray));
        let end = [1.0f32, 0.3, -0.2];
        ok(ob_updater_compute_ray_keys(
            updater,
            origin.as_ptr(),
            end.as_ptr(),
            ray,
        ));
        let ray_keys = keys_of(|k, n| ob_key_ray_view(ray, k, n));
        assert!(ray_keys.len() >= 5, "{ray_keys:?}");
        assert_eq!(ray_keys[0], key, "the ray starts in the origin's cell");
        ob_key_ray_free(ray);
        ob_batch_free(batch);
        ob_updater_free(updater);
        // Freeing NULL does nothing.
        ob_key_ray_free(ptr::null_mut());
        ob_batch_free(ptr::null_mut());
        ob_updater_free(ptr::null_mut());
        ob_map_free(ptr::null_mut());
        let name = CStr::from_ptr(ob_status_str(ob_status::OB_FORMAT as i32));
        assert_eq!(name.to_str(), Ok("OB_FORMAT"));
    }
}

#[test]
fn a_map_through_the_c_abi() {
    let points = points();
    // SAFETY: as above.
    unsafe {
        let mut options = ob_options_default();
        options.threads = 3;
        let mut map = ptr::null_mut();
        ok(ob_map_new(0.1, &options, &mut map));
        ok(ob_map_enable_change_detection(map, true));
        let origin = [0.0f32; 3];
        ok(ob_map_insert_point_cloud(
            map,
            points.as_ptr().cast(),
            points.len(),
            origin.as_ptr(),
            ptr::null(),
            -1.0,
            false,
            false,
        ));
        let mut size = 0;
        ok(ob_map_size(map, &mut size));
        assert!(size > 17);
        // The end point of a ray is occupied.
        let (mut found, mut node) = (false, std::mem::zeroed());
        ok(ob_map_search_point(
            map,
            points[0].as_ptr(),
            0,
            &mut found,
            &mut node,
        ));
        assert!(found && node.log_odds > 0.0);
        // Changed keys: a snapshot, and its view.
        let mut keys = ptr::null_mut();
        ok(ob_map_changed_keys(map, &mut keys));
        let (mut data, mut n) = (ptr::null(), 0);
        ok(ob_changed_keys_view(keys, &mut data, &mut n));
        assert!(n > 0);
        let changed = std::slice::from_raw_parts(data, n);
        assert!(changed.iter().all(|c: &ob_changed_key| c.is_new));
        ob_changed_keys_free(keys);
        // Keys applied directly; then the leaves as a snapshot.
        let free = [OcTreeKey::new(40000, 40000, 40000)];
        let occupied = [OcTreeKey::new(40001, 40000, 40000)];
        ok(ob_map_update_keys(
            map,
            free.as_ptr(),
            1,
            occupied.as_ptr(),
            1,
            false,
        ));
        let mut leaves = ptr::null_mut();
        ok(ob_map_leaves(map, 0, ptr::null(), ptr::null(), &mut leaves));
        let (mut data, mut count) = (ptr::null(), 0);
        ok(ob_leaves_view(leaves, &mut data, &mut count));
        let all = std::slice::from_raw_parts(data, count);
        assert!(all.iter().any(|l| l.key == occupied[0] && l.log_odds > 0.0));
        assert!(all.iter().any(|l| l.key == free[0] && l.log_odds < 0.0));
        ob_leaves_free(leaves);
        ok(ob_map_prune(map));
        ok(ob_map_clear(map));
        ok(ob_map_size(map, &mut size));
        assert_eq!(size, 0);
        ob_map_free(map);
    }
}
