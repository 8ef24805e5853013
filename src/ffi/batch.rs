//! `ob_batch`: the free and occupied cells of one scan, and their statistics.

use super::{guard, handle, handles, new_handle, ob_status, view, write, Poison};
use crate::batch::{Batch, BatchStats, ThreadStats};
use crate::key::OcTreeKey;

/// A batch of keys. Its key arrays live as long as the batch and until it is filled again.
///
/// One thread at a time may use a batch; it may be moved between threads.
pub struct ob_batch(pub(crate) Batch, Poison);

handles!(ob_batch(Batch));

/// Creates an empty batch in `*out`; free it with `ob_batch_free`.
///
/// # Safety
/// `out` must be NULL or valid for writing a pointer.
#[no_mangle]
pub unsafe extern "C" fn ob_batch_new(out: *mut *mut ob_batch) -> ob_status {
    // SAFETY: `out` is as the caller promises.
    guard(|| unsafe { new_handle(Batch::new(), out) })
}

/// Frees a batch made by `ob_batch_new`; NULL does nothing. Its views become invalid.
///
/// # Safety
/// `batch` must be NULL or a batch from `ob_batch_new` that was not freed yet.
#[no_mangle]
pub unsafe extern "C" fn ob_batch_free(batch: *mut ob_batch) {
    // SAFETY: `batch` is as the caller promises.
    unsafe { super::free(batch) }
}

/// Writes a view of the batch's free cells (OctoMap's `free_cells`, in Morton order) to `*data`
/// and their count to `*n`. `*data` is NULL when `*n` is 0. The view lives until the batch is
/// freed or filled again.
///
/// # Safety
/// `batch` must be NULL or a live batch; `data` and `n` NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ob_batch_free_cells(
    batch: *const ob_batch,
    data: *mut *const OcTreeKey,
    n: *mut usize,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { view(handle(batch, "batch")?.free(), data, n) })
}

/// Writes a view of the batch's occupied cells (OctoMap's `occupied_cells`, in Morton order) to
/// `*data` and their count to `*n`, as `ob_batch_free_cells`.
///
/// # Safety
/// `batch` must be NULL or a live batch; `data` and `n` NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ob_batch_occupied_cells(
    batch: *const ob_batch,
    data: *mut *const OcTreeKey,
    n: *mut usize,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { view(handle(batch, "batch")?.occupied(), data, n) })
}

/// Copies the batch's statistics to `*out`.
///
/// # Safety
/// `batch` must be NULL or a live batch; `out` NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ob_batch_get_stats(
    batch: *const ob_batch,
    out: *mut BatchStats,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write(out, *handle(batch, "batch")?.stats(), "out") })
}

/// Writes the resolution of the updater that filled the batch last to `*out` (0 while the batch
/// was never filled): its keys are cells of that size.
///
/// # Safety
/// `batch` must be NULL or a live batch; `out` NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ob_batch_resolution(batch: *const ob_batch, out: *mut f64) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { write(out, handle(batch, "batch")?.resolution(), "out") })
}

/// Writes a view of what each thread did for the batch (one entry per thread, in thread order)
/// to `*data` and the number of entries to `*n`, as `ob_batch_free_cells`.
///
/// # Safety
/// `batch` must be NULL or a live batch; `data` and `n` NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ob_batch_thread_stats(
    batch: *const ob_batch,
    data: *mut *const ThreadStats,
    n: *mut usize,
) -> ob_status {
    // SAFETY: the pointers are as the caller promises.
    guard(|| unsafe { view(handle(batch, "batch")?.thread_stats(), data, n) })
}
