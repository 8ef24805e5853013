//! `ob_updater`: batches scans into `ob_batch`es, and the key math of its resolution.

use std::cell::OnceCell;
use std::ffi::c_double;

use super::{
    guard, handle, handle_mut, handles, new_handle, ob_batch, ob_key_ray, ob_status, point, view,
    write, write_array, Poison,
};
use crate::batch::{BoundingBox, Options, UpdateParams, Updater};
use crate::error::Error;
use crate::key::OcTreeKey;

/// A batching method (`OB_METHOD_*`).
pub type ob_method = u32;
/// `Method::Serial`: one thread, the reference.
pub const OB_METHOD_SERIAL: ob_method = 0;
/// `Method::Shared`: OctoMap's OpenMP scheme with one locked set.
pub const OB_METHOD_SHARED: ob_method = 1;
/// `Method::KdMidpoint`: the paper's k-d ray distribution, midpoint splits.
pub const OB_METHOD_KD_MIDPOINT: ob_method = 2;
/// `Method::KdBalanced`: the paper's k-d ray distribution, workload-balanced splits.
pub const OB_METHOD_KD_BALANCED: ob_method = 3;
/// `Method::Auto`: the fastest exact method (the default).
pub const OB_METHOD_AUTO: ob_method = 4;

/// Settings of an updater; start from `ob_options_default()`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct ob_options {
    /// Worker threads; 0 means one per core.
    pub threads: u32,
    /// One of `OB_METHOD_*`.
    pub method: ob_method,
    /// When true, non-finite or out-of-range points fail the scan instead of being skipped.
    pub strict: bool,
}

/// Per-scan settings; start from `ob_update_params_default()`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct ob_update_params {
    /// Rays longer than this are cut there and add no occupied cell; negative: no limit. Not NaN.
    pub maxrange: c_double,
    /// Reduce end points to one per voxel, at its centre (OctoMap's `computeDiscreteUpdate`).
    pub discretize: bool,
    /// Limit the update to the box `bbx_min`..`bbx_max` (OctoMap's `useBBXLimit`).
    pub use_bbx_limit: bool,
    /// Minimum corner of the box.
    pub bbx_min: [f32; 3],
    /// Maximum corner of the box.
    pub bbx_max: [f32; 3],
}

/// A frame pose as `octomap::pose6d` stores it: translation, then quaternion `w, x, y, z`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct ob_pose {
    /// Translation x, y, z.
    pub translation: [f32; 3],
    /// Rotation quaternion w (OctoMap's u), x, y, z.
    pub rotation: [f32; 4],
}

/// Batches scans for one resolution. One thread at a time; different updaters may run at once.
///
/// After `fork()`, an updater made before it works in the child too (the child has none of its
/// threads, so the calling thread does all the work there, with the same results) and is freed
/// there as anywhere. `ob_updater_free` returns after the updater's threads have exited.
pub struct ob_updater(State, Poison);

handles!(ob_updater(State));

/// One thread's share of a batch's ray distribution (see `ob_updater_distribution`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ob_thread_share {
    /// Smallest azimuth of the share's box in spherical coordinates (radians).
    pub azimuth_min: f32,
    /// Largest azimuth of the box.
    pub azimuth_max: f32,
    /// Smallest polar angle of the box (radians).
    pub polar_min: f32,
    /// Largest polar angle of the box.
    pub polar_max: f32,
    /// Rays in the share.
    pub rays: usize,
    /// Estimated workload: cells to traverse.
    pub workload: u64,
}

/// What an `ob_updater` owns: the updater and, made when first asked for, the C form of its last
/// batch's distribution.
pub(crate) struct State {
    updater: Updater,
    shares: OnceCell<Vec<ob_thread_share>>,
}

impl State {
    /// The shares of the last batch's distribution, one per thread (none when it was not
    /// distributed).
    fn shares(&self) -> &[ob_thread_share] {
        self.shares.get_or_init(|| {
            let Some(d) = self.updater.distribution() else {
                return Vec::new();
            };
            (0..d.threads())
                .map(|t| {
                    let b = d.boxes.get(t).copied().unwrap_or_default();
                    ob_thread_share {
                        azimuth_min: b.azimuth[0],
                        azimuth_max: b.azimuth[1],
                        polar_min: b.polar[0],
                        polar_max: b.polar[1],
                        rays: d.rays_of(t).len(),
                        workload: d.workload_of(t),
                    }
                })
                .collect()
        })
    }
}

/// The default options: all cores, `OB_METHOD_AUTO`, not strict. Thread-safe.
#[no_mangle]
pub extern "C" fn ob_options_default() -> ob_options {
    let o = Options::default();
    ob_options {
        threads: o.threads as u32,
        method: OB_METHOD_AUTO,
        strict: o.strict,
    }
}

/// The default per-scan settings: no maxrange (-1), no discretize, no box. Thread-safe.
#[no_mangle]
pub extern "C" fn ob_update_params_default() -> ob_update_params {
    ob_update_params {
        maxrange: -1.0,
        discretize: false,
        use_bbx_limit: false,
        bbx_min: [0.0; 3],
        bbx_max: [0.0; 3],
    }
}

/// The parameters at `p` (NULL: the defaults).
///
/// # Safety
/// `p` must be NULL or point to an `ob_update_params`.
unsafe fn update_params(p: *const ob_update_params) -> UpdateParams {
    // SAFETY: as the caller promises.
    let p = unsafe { p.as_ref() }
        .copied()
        .unwrap_or_else(|| ob_update_params_default());
    UpdateParams {
        maxrange: p.maxrange,
        discretize: p.discretize,
        bbx: p.use_bbx_limit.then_some(BoundingBox {
            min: p.bbx_min,
            max: p.bbx_max,
        }),
    }
}

/// Creates an updater for cells of `resolution` metres in `*out` (free it with
/// `ob_updater_free`). `options` may be NULL for the defaults.
///
/// Fails with `OB_INVALID_ARGUMENT` when the resolution is not finite and positive, the method
/// code is unknown, or there are more than `OB_MAX_THREADS` threads.
///
/// # Safety
/// `options` must be NULL or point to an `ob_options`; `out` NULL or valid for writing a pointer.
#[no_mangle]
pub unsafe extern "C" fn ob_updater_new(
    resolution: c_double,
    options: *const ob_options,
    out: *mut *mut ob_updater,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let updater = Updater::new(resolution, super::options(options)?)?;
        let shares = OnceCell::new();
        new_handle(State { updater, shares }, out)
    })
}

/// Frees an updater; NULL does nothing.
///
/// # Safety
/// `updater` must be NULL or an updater from `ob_updater_new` that was not freed yet.
#[no_mangle]
pub unsafe extern "C" fn ob_updater_free(updater: *mut ob_updater) {
    // SAFETY: `updater` is as the caller promises.
    unsafe { super::free(updater) }
}

/// Writes the updater's resolution to `*out`.
///
/// # Safety
/// `updater` must be NULL or live; `out` NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ob_updater_resolution(
    updater: *const ob_updater,
    out: *mut c_double,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write(out, updater_ref(updater)?.resolution(), "out") })
}

/// Batches one scan into `batch`, replacing its contents (and reusing its memory).
///
/// `xyz` holds `n` interleaved points (`x0 y0 z0 x1 ...`, the memory of an `octomap::Pointcloud`)
/// and may be NULL when `n` is 0. `origin` is the sensor origin (3 floats). `frame` may be NULL;
/// otherwise points and origin are first transformed by it, as
/// `OcTree::insertPointCloud(scan, sensor_origin, frame_origin)`. `params` may be NULL for the
/// defaults.
///
/// Non-finite points, and points whose end lies outside the key range, are skipped as OctoMap
/// skips them and counted in the statistics (with `strict`, they fail the call instead).
/// Errors: `OB_NULL_ARGUMENT`; `OB_INVALID_ARGUMENT` for a non-finite origin, pose or box, a NaN
/// maxrange, or (strict) a non-finite point; `OB_OUT_OF_RANGE` for an origin or box corner
/// outside the key range, or (strict) an out-of-range point; `OB_OUT_OF_MEMORY` when the scan's
/// working sets do not fit in memory. On failure `batch` is unchanged, except after
/// `OB_OUT_OF_MEMORY`: then it is empty.
///
/// # Safety
/// Pointers must be NULL or valid for the sizes above; `updater` and `batch` must not be used by
/// another thread during the call.
#[no_mangle]
pub unsafe extern "C" fn ob_updater_compute_update(
    updater: *mut ob_updater,
    xyz: *const f32,
    n: usize,
    origin: *const f32,
    frame: *const ob_pose,
    params: *const ob_update_params,
    batch: *mut ob_batch,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let state = handle_mut(updater, "updater")?;
        let b = handle_mut(batch, "batch")?;
        let scan = super::scan(xyz, n, origin, frame)?;
        state.shares.take();
        Ok(state
            .updater
            .compute_update_into(&scan, &update_params(params), b)?)
    })
}

/// Writes the key of the point `xyz` (3 floats) to `*out` (OctoMap's `coordToKeyChecked`).
/// Fails with `OB_OUT_OF_RANGE` when a coordinate is outside the key range or not finite.
///
/// # Safety
/// `updater` NULL or live; `xyz` NULL or 3 readable floats; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_updater_coord_to_key(
    updater: *const ob_updater,
    xyz: *const f32,
    out: *mut OcTreeKey,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let u = updater_ref(updater)?;
        let p = point(xyz, "xyz")?;
        let key = u
            .keys()
            .point_to_key_checked(p)
            .ok_or_else(|| Error::out_of_range(format!("point {p:?} is outside the key range")))?;
        write(out, key, "out")
    })
}

/// Writes the centre of the cell `key` to `xyz_out` (3 floats, OctoMap's `keyToCoord`).
///
/// # Safety
/// `updater` NULL or live; `xyz_out` NULL or 3 writable floats.
#[no_mangle]
pub unsafe extern "C" fn ob_updater_key_to_coord(
    updater: *const ob_updater,
    key: OcTreeKey,
    xyz_out: *mut f32,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let p = updater_ref(updater)?.keys().key_to_point(key);
        write_array(xyz_out, &p, "xyz_out")
    })
}

/// Casts the ray `origin` -> `end` (3 floats each) into `ray` as OctoMap's `computeRayKeys`:
/// the origin's cell first, up to and excluding the end's cell, with no length cap.
/// Fails with `OB_OUT_OF_RANGE` when either end is outside the key range; `ray` is then unchanged.
///
/// # Safety
/// `updater` and `ray` NULL or live; `origin` and `end` NULL or 3 readable floats.
#[no_mangle]
pub unsafe extern "C" fn ob_updater_compute_ray_keys(
    updater: *const ob_updater,
    origin: *const f32,
    end: *const f32,
    ray: *mut ob_key_ray,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe {
        let (u, r) = (updater_ref(updater)?, handle_mut(ray, "ray")?);
        let (o, e) = (point(origin, "origin")?, point(end, "end")?);
        super::ray::cast_into(u.keys(), o, e, r)
    })
}

/// Writes the number of threads the updater works with (`threads = 0` resolved) to `*out`.
///
/// # Safety
/// `updater` must be NULL or live; `out` NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ob_updater_threads(
    updater: *const ob_updater,
    out: *mut usize,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write(out, updater_ref(updater)?.threads(), "out") })
}

/// Writes a view of the last batch's ray distribution, one share per thread, to `*data` and
/// the number of shares to `*n` (0 when the last batch was not distributed: only
/// `OB_METHOD_KD_MIDPOINT` and `OB_METHOD_KD_BALANCED` distribute rays up front). The view
/// lives until the updater is freed or batches again.
///
/// # Safety
/// `updater` NULL or live; `data` and `n` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn ob_updater_distribution(
    updater: *const ob_updater,
    data: *mut *const ob_thread_share,
    n: *mut usize,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { view(handle(updater, "updater")?.shares(), data, n) })
}

/// The updater behind `updater`, for reading.
///
/// # Safety
/// As [`handle`].
unsafe fn updater_ref<'a>(updater: *const ob_updater) -> super::Result<&'a Updater> {
    // SAFETY: as the caller promises.
    unsafe { handle(updater, "updater") }.map(|s| &s.updater)
}
