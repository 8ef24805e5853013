//! Allocations that the caller's input or a file's contents size, made fallible.
//!
//! Rust aborts the process when an allocation fails. Where a size comes from outside (a point
//! count, a file's node count, the cells a scan's rays cross), octobatch reserves the memory with
//! `try_reserve` instead, and running out becomes [`ErrorKind::OutOfMemory`]
//! (`OB_OUT_OF_MEMORY` at the C ABI):
//! * where the caller can take a `Result`, [`reserve`] returns the error;
//! * deep inside a parallel cast or apply, where the growth of a working set would otherwise
//!   have to thread a `Result` through every cell, [`reserve_or_unwind`] unwinds with an
//!   [`OutOfMemory`] payload (without calling the panic hook, so nothing is printed), and
//!   [`catch`] turns that payload back into the error at the public entry points.
//!
//! What still aborts: small fixed-size allocations (handles, messages, per-thread scratch of a
//! few kilobytes), the thread pools' own bookkeeping, and memory that the operating system
//! promised but cannot deliver when it is touched (Linux's overcommit: then the kernel's OOM
//! killer ends the process, which no library can prevent).

use std::collections::TryReserveError;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};

use crate::error::{Error, ErrorKind, Result};

/// The payload of the unwinding that [`reserve_or_unwind`] starts: what could not be allocated.
#[derive(Debug)]
pub(crate) struct OutOfMemory(pub Error);

/// The error for `additional` more items of `T` that `what` could not get.
fn error<T>(what: &str, additional: usize, e: TryReserveError) -> Error {
    let bytes = (additional as u128) * std::mem::size_of::<T>() as u128;
    Error::new(
        ErrorKind::OutOfMemory,
        format!("out of memory: {bytes} more bytes for {what} ({e})"),
    )
}

/// Makes room for `additional` more items in `v`, or fails with [`ErrorKind::OutOfMemory`]
/// naming `what`.
pub(crate) fn reserve<T>(v: &mut Vec<T>, additional: usize, what: &str) -> Result<()> {
    v.try_reserve(additional)
        .map_err(|e| error::<T>(what, additional, e))
}

/// Makes room for exactly `additional` more items in `v`, or fails as [`reserve`] does.
pub(crate) fn reserve_exact<T>(v: &mut Vec<T>, additional: usize, what: &str) -> Result<()> {
    v.try_reserve_exact(additional)
        .map_err(|e| error::<T>(what, additional, e))
}

/// [`reserve_exact`], unwinding with [`OutOfMemory`] instead of returning the error.
pub(crate) fn reserve_or_unwind<T>(v: &mut Vec<T>, additional: usize, what: &str) {
    if let Err(e) = reserve_exact(v, additional, what) {
        resume_unwind(Box::new(OutOfMemory(e)))
    }
}

/// `len` zero bytes in memory that the system hands out zeroed, so that a page costs nothing
/// until it is touched (a `resize` would write every page at once), with huge pages asked for
/// ([`huge_pages`]); unwinds as [`reserve_or_unwind`] does where it cannot be had.
pub(crate) fn zeroed_bytes_or_unwind(len: usize, what: &str) -> Vec<u8> {
    let Ok(layout) = std::alloc::Layout::array::<u8>(len) else {
        unwind_out_of_memory(what, len as u128)
    };
    if len == 0 {
        return Vec::new();
    }
    // SAFETY: the layout's size is not zero.
    let ptr = unsafe { std::alloc::alloc_zeroed(layout) };
    if ptr.is_null() {
        unwind_out_of_memory(what, len as u128)
    }
    huge_pages(ptr, len);
    // SAFETY: the global allocator gave `ptr` for the layout of `len` bytes, all of them
    // initialized (to zero); a `Vec<u8>` of capacity `len` gives it back with that layout.
    unsafe { Vec::from_raw_parts(ptr, len, len) }
}

/// Asks Linux to back the `bytes` bytes from `start` with huge pages (2 MiB) where it can
/// (`madvise(MADV_HUGEPAGE)`, which transparent huge pages need in their default `madvise`
/// mode): for large grids and arrays whose items are touched all over, so that they fault in and
/// miss the TLB far less. Only whole huge pages inside the range are asked for; elsewhere, or
/// where the kernel says no, nothing changes. The range must lie in one allocation.
fn huge_pages(start: *mut u8, bytes: usize) {
    #[cfg(all(target_os = "linux", not(miri)))]
    {
        const HUGE: usize = 2 << 20;
        let (start, end) = (start as usize, start as usize + bytes);
        let (first, last) = (start.next_multiple_of(HUGE), end / HUGE * HUGE);
        if first < last {
            // SAFETY: the range lies inside the caller's allocation; the advice changes how the
            // kernel backs it, not its contents.
            unsafe {
                libc::madvise(
                    first as *mut libc::c_void,
                    last - first,
                    libc::MADV_HUGEPAGE,
                )
            };
        }
    }
    #[cfg(not(all(target_os = "linux", not(miri))))]
    let _ = (start, bytes);
}

/// Unwinds with [`OutOfMemory`]: `bytes` more bytes for `what` could not be had.
pub(crate) fn unwind_out_of_memory(what: &str, bytes: u128) -> ! {
    let e = Error::new(
        ErrorKind::OutOfMemory,
        format!("out of memory: {bytes} more bytes for {what}"),
    );
    resume_unwind(Box::new(OutOfMemory(e)))
}

/// Runs `body`, turning an unwinding with an [`OutOfMemory`] payload into its error; any other
/// panic goes on unwinding.
pub(crate) fn catch<R>(body: impl FnOnce() -> Result<R>) -> Result<R> {
    catch_unwind(AssertUnwindSafe(body)).unwrap_or_else(|payload| {
        match payload.downcast::<OutOfMemory>() {
            Ok(oom) => Err(oom.0),
            Err(other) => resume_unwind(other),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn impossible_sizes_are_errors() {
        let mut v = vec![0u64; 3];
        let e = reserve(&mut v, usize::MAX / 4, "the test").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::OutOfMemory);
        assert!(e.message().contains("the test"), "{}", e.message());
        assert!(reserve_exact(&mut v, usize::MAX / 8, "the test").is_err());
        assert_eq!(v, [0, 0, 0]);
        reserve(&mut v, 5, "the test").unwrap();
        assert!(v.capacity() >= 8);
    }

    #[test]
    fn an_unwinding_is_caught_as_the_error() {
        let e = catch(|| -> Result<()> {
            let mut v: Vec<u32> = Vec::new();
            reserve_or_unwind(&mut v, usize::MAX / 2, "a working set");
            unreachable!("the reservation cannot succeed")
        })
        .unwrap_err();
        assert_eq!(e.kind(), ErrorKind::OutOfMemory);
        assert_eq!(catch(|| Ok(5)), Ok(5));
        let other = std::panic::catch_unwind(|| catch(|| -> Result<()> { panic!("other") }));
        assert!(other.is_err(), "other panics go on");
    }

    #[test]
    fn zeroed_bytes_are_zero_or_the_error() {
        for len in [0, 1, 4095, 5 << 20] {
            let mut v = zeroed_bytes_or_unwind(len, "a grid");
            assert_eq!((v.len(), v.capacity()), (len, len));
            assert!(v.iter().all(|&b| b == 0));
            // The memory is the vector's own: written, grown and dropped as any other.
            v.iter_mut().step_by(4096).for_each(|b| *b = 1);
            v.push(2);
            assert_eq!(
                v.iter().filter(|&&b| b != 0).count(),
                len.div_ceil(4096) + 1
            );
        }
        // (A size the allocator is asked for and refuses would stop a sanitizer's run.)
        let e = catch(|| -> Result<()> {
            zeroed_bytes_or_unwind(usize::MAX, "a grid");
            unreachable!("so many bytes cannot be had")
        })
        .unwrap_err();
        assert_eq!(e.kind(), ErrorKind::OutOfMemory);
        assert!(e.message().contains("a grid"), "{}", e.message());
    }
}
