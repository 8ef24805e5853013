//! `ob_key_ray`: the cells of one ray, as OctoMap's `KeyRay`.

use super::{guard, handle, handles, new_handle, ob_status, view, Poison};
use crate::error::Error;
use crate::key::{KeyMath, OcTreeKey, Point3};

/// The keys of one cast ray (see `ob_updater_compute_ray_keys`). One thread at a time.
pub struct ob_key_ray(pub(crate) Vec<OcTreeKey>, Poison);

handles!(ob_key_ray(Vec<OcTreeKey>));

/// Creates an empty key ray in `*out`; free it with `ob_key_ray_free`.
///
/// # Safety
/// `out` must be NULL or valid for writing a pointer.
#[no_mangle]
pub unsafe extern "C" fn ob_key_ray_new(out: *mut *mut ob_key_ray) -> ob_status {
    // SAFETY: `out` is as the caller promises.
    guard(|| unsafe { new_handle(Vec::new(), out) })
}

/// Frees a key ray; NULL does nothing.
///
/// # Safety
/// `ray` must be NULL or a key ray from `ob_key_ray_new` that was not freed yet.
#[no_mangle]
pub unsafe extern "C" fn ob_key_ray_free(ray: *mut ob_key_ray) {
    // SAFETY: `ray` is as the caller promises.
    unsafe { super::free(ray) }
}

/// Writes a view of the ray's keys to `*data` and their count to `*n` (`*data` is NULL when `*n`
/// is 0). The view lives until the ray is freed or cast again.
///
/// # Safety
/// `ray` must be NULL or a live key ray; `data` and `n` NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ob_key_ray_view(
    ray: *const ob_key_ray,
    data: *mut *const OcTreeKey,
    n: *mut usize,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { view(handle(ray, "ray")?, data, n) })
}

/// Casts the ray `origin` -> `end` into `ray` with `keys`, as OctoMap's `computeRayKeys` (the body
/// of `ob_updater_compute_ray_keys` and `ob_map_compute_ray_keys`): `OB_OUT_OF_RANGE`, with `ray`
/// unchanged, when an end is outside the key range.
pub(super) fn cast_into(
    keys: &KeyMath,
    origin: Point3,
    end: Point3,
    ray: &mut Vec<OcTreeKey>,
) -> super::Result<()> {
    for (p, what) in [(origin, "origin"), (end, "end")] {
        if keys.point_to_key_checked(p).is_none() {
            let message = format!("ray {what} {p:?} is outside the key range");
            return Err(Error::out_of_range(message).into());
        }
    }
    Ok(crate::ray::compute_ray_keys(keys, origin, end, ray)?)
}
