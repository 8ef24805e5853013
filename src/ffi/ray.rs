//! `ob_key_ray`: the cells of one ray, as OctoMap's `KeyRay`.

use super::{arg, guard, ob_status, Failure};
use crate::key::OcTreeKey;

/// The keys of one cast ray (see `ob_updater_compute_ray_keys`). One thread at a time.
pub struct ob_key_ray(pub(crate) Vec<OcTreeKey>);

/// Creates an empty key ray in `*out`; free it with `ob_key_ray_free`.
///
/// # Safety
/// `out` must be NULL or valid for writing a pointer.
#[no_mangle]
pub unsafe extern "C" fn ob_key_ray_new(out: *mut *mut ob_key_ray) -> ob_status {
    guard(|| {
        if out.is_null() {
            return Err(Failure::null("out is NULL"));
        }
        out.write(Box::into_raw(Box::new(ob_key_ray(Vec::new()))));
        Ok(())
    })
}

/// Frees a key ray; NULL does nothing.
///
/// # Safety
/// `ray` must be NULL or a key ray from `ob_key_ray_new` that was not freed yet.
#[no_mangle]
pub unsafe extern "C" fn ob_key_ray_free(ray: *mut ob_key_ray) {
    super::free(ray)
}

/// Writes a view of the ray's keys to `*keys` and their count to `*n` (`*keys` may be NULL when
/// `*n` is 0). The view lives until the ray is freed or cast again.
///
/// # Safety
/// `ray` must be NULL or a live key ray; `keys` and `n` NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ob_key_ray_keys(
    ray: *const ob_key_ray,
    keys: *mut *const OcTreeKey,
    n: *mut usize,
) -> ob_status {
    guard(|| super::batch::view(&arg(ray, "ray")?.0, keys, n))
}
