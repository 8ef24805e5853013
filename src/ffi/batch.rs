//! `ob_batch`: the free and occupied keys of one scan, and their statistics.

use super::{arg, guard, ob_status, write, Failure};
use crate::batch::{Batch, BatchStats, ThreadStats};
use crate::key::OcTreeKey;

/// A batch of keys. Its key arrays live as long as the batch and until it is filled again.
///
/// One thread at a time may use a batch; it may be moved between threads.
pub struct ob_batch(pub(crate) Batch);

/// Creates an empty batch in `*out`; free it with `ob_batch_free`.
///
/// # Safety
/// `out` must be NULL or valid for writing a pointer.
#[no_mangle]
pub unsafe extern "C" fn ob_batch_new(out: *mut *mut ob_batch) -> ob_status {
    guard(|| {
        if out.is_null() {
            return Err(Failure::null("out is NULL"));
        }
        out.write(Box::into_raw(Box::new(ob_batch(Batch::new()))));
        Ok(())
    })
}

/// Frees a batch made by `ob_batch_new`; NULL does nothing. Its key views become invalid.
///
/// # Safety
/// `batch` must be NULL or a batch from `ob_batch_new` that was not freed yet.
#[no_mangle]
pub unsafe extern "C" fn ob_batch_free(batch: *mut ob_batch) {
    super::free(batch)
}

/// Writes a view of the batch's free keys (Morton order) to `*keys` and their count to `*n`.
/// `*keys` may be NULL when `*n` is 0. The view lives until the batch is freed or filled again.
///
/// # Safety
/// `batch` must be NULL or a live batch; `keys` and `n` NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ob_batch_free_keys(
    batch: *const ob_batch,
    keys: *mut *const OcTreeKey,
    n: *mut usize,
) -> ob_status {
    guard(|| {
        let b = &arg(batch, "batch")?.0;
        view(b.free(), keys, n)
    })
}

/// Writes a view of the batch's occupied keys (Morton order) to `*keys` and their count to `*n`.
/// `*keys` may be NULL when `*n` is 0. The view lives until the batch is freed or filled again.
///
/// # Safety
/// `batch` must be NULL or a live batch; `keys` and `n` NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ob_batch_occupied_keys(
    batch: *const ob_batch,
    keys: *mut *const OcTreeKey,
    n: *mut usize,
) -> ob_status {
    guard(|| {
        let b = &arg(batch, "batch")?.0;
        view(b.occupied(), keys, n)
    })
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
    guard(|| {
        let b = &arg(batch, "batch")?.0;
        write(out, *b.stats(), "out")
    })
}

/// Writes the resolution of the updater that filled the batch last to `*out` (0 while the batch
/// was never filled): its keys are cells of that size.
///
/// # Safety
/// `batch` must be NULL or a live batch; `out` NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ob_batch_resolution(batch: *const ob_batch, out: *mut f64) -> ob_status {
    guard(|| write(out, arg(batch, "batch")?.0.resolution(), "out"))
}

/// Writes a key view to the two outputs, both or neither.
///
/// # Safety
/// `keys` and `n` must be NULL or valid for writes.
pub(crate) unsafe fn view(
    slice: &[OcTreeKey],
    keys: *mut *const OcTreeKey,
    n: *mut usize,
) -> super::Result<()> {
    if keys.is_null() || n.is_null() {
        return Err(Failure::null(if keys.is_null() {
            "keys is NULL"
        } else {
            "n is NULL"
        }));
    }
    keys.write(if slice.is_empty() {
        std::ptr::null()
    } else {
        slice.as_ptr()
    });
    n.write(slice.len());
    Ok(())
}

/// Writes the number of per-thread entries of the batch's statistics to `*n`.
///
/// # Safety
/// `batch` must be NULL or a live batch; `n` NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ob_batch_thread_count(batch: *const ob_batch, n: *mut usize) -> ob_status {
    guard(|| write(n, arg(batch, "batch")?.0.thread_stats().len(), "n"))
}

/// Copies what thread `index` did for the batch to `*out`; `OB_OUT_OF_RANGE` when `index` is not
/// below `ob_batch_thread_count`.
///
/// # Safety
/// `batch` must be NULL or a live batch; `out` NULL or valid for writes.
#[no_mangle]
pub unsafe extern "C" fn ob_batch_thread_stats(
    batch: *const ob_batch,
    index: usize,
    out: *mut ThreadStats,
) -> ob_status {
    guard(|| {
        let threads = arg(batch, "batch")?.0.thread_stats();
        if out.is_null() {
            return Err(Failure::null("out is NULL"));
        }
        let t = threads.get(index).ok_or_else(|| {
            crate::Error::out_of_range(format!(
                "thread index {index} is not below {}",
                threads.len()
            ))
        })?;
        write(out, *t, "out")
    })
}
