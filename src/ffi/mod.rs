//! The C ABI: status codes, the per-thread last error, the panic boundary, and one module per C
//! type (`ob_updater`, `ob_batch`, `ob_key_ray`, `ob_map` with `ob_leaves`, `ob_changed_keys` and
//! `ob_bytes`; the map's whole-tree and node calls with `ob_tree_nodes` in `tree`).
//!
//! Conventions, for every exported function:
//! * the handle comes first and outputs last; outputs are written only when the call returns
//!   `OB_OK`;
//! * a NULL handle or buffer gives `OB_NULL_ARGUMENT`, never a crash; `*_free(NULL)` does nothing;
//! * a failure stores a message that `ob_last_error_message` returns on the same thread;
//! * the body runs inside a panic boundary: a panic becomes `OB_PANIC` and never unwinds into C;
//! * a handle passed to a call that returned `OB_PANIC` is poisoned: every later call on it
//!   returns `OB_PANIC` again, and only `*_free` works (see `Poison`);
//! * data of variable length comes back as a view (a pointer and a count) into a handle, valid
//!   while the handle lives and is not changed.
//!
//! One handle is used by one thread at a time; different handles may be used from many threads
//! at once.

#![allow(non_camel_case_types)]
#![deny(unsafe_op_in_unsafe_fn, clippy::undocumented_unsafe_blocks)]

mod batch;
mod kinds;
mod map;
mod nodes;
mod ray;
#[cfg(test)]
mod tests;
mod tree;
mod updater;

pub use batch::*;
pub use kinds::*;
pub use map::*;
pub use nodes::*;
pub use ray::*;
pub use tree::*;
pub use updater::*;

use std::cell::RefCell;
use std::ffi::{c_char, c_int, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};

use crate::batch::{Method, Options};
use crate::error::{Error, ErrorKind};
use crate::scan::{Pose, Scan};

/// The result of every C ABI call. Codes are never renumbered; new ones are appended.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ob_status {
    /// Success.
    OB_OK = 0,
    /// A required pointer or handle was NULL.
    OB_NULL_ARGUMENT = 1,
    /// An argument is not acceptable (NaN, non-positive resolution, unknown method, ...).
    OB_INVALID_ARGUMENT = 2,
    /// A coordinate or key lies outside the tree's key range.
    OB_OUT_OF_RANGE = 3,
    /// Reading or writing a file failed.
    OB_IO = 4,
    /// A file or buffer is not in the expected format.
    OB_FORMAT = 5,
    /// A panic inside octobatch was caught at the boundary (a bug: please report it). The
    /// handles passed to the call are poisoned: every later call with them returns `OB_PANIC`.
    OB_PANIC = 6,
    /// Memory that the input asked for could not be allocated; the handle stays usable (a map
    /// that ran out while applying updates is cleared, see `ob_map_insert_point_cloud`).
    OB_OUT_OF_MEMORY = 7,
}

impl From<ErrorKind> for ob_status {
    fn from(kind: ErrorKind) -> Self {
        match kind {
            ErrorKind::InvalidArgument => ob_status::OB_INVALID_ARGUMENT,
            ErrorKind::OutOfRange => ob_status::OB_OUT_OF_RANGE,
            ErrorKind::Io => ob_status::OB_IO,
            ErrorKind::Format => ob_status::OB_FORMAT,
            ErrorKind::OutOfMemory => ob_status::OB_OUT_OF_MEMORY,
        }
    }
}

/// A failed C ABI call: its status and message. The core's errors convert into it (their kind
/// gives the status); a NULL argument is the C ABI's own ([`Failure::null`]), and so is a
/// panic, which [`guard`] reports.
#[derive(Debug)]
pub(crate) struct Failure {
    status: ob_status,
    message: String,
}

impl Failure {
    /// `OB_NULL_ARGUMENT`: `message` says which argument.
    pub(crate) fn null(message: impl Into<String>) -> Self {
        Self {
            status: ob_status::OB_NULL_ARGUMENT,
            message: message.into(),
        }
    }
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        Self {
            status: e.kind().into(),
            message: e.message().to_owned(),
        }
    }
}

/// The result of the C ABI's bodies and helpers.
pub(crate) type Result<T> = std::result::Result<T, Failure>;

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
    /// The poison flags of the handles that the running call has borrowed (see [`Poison`]).
    static BORROWED: RefCell<Vec<*const Poison>> = const { RefCell::new(Vec::new()) };
}

/// Whether a handle is poisoned: set when a call that borrowed the handle panicked, which may
/// have left it half changed. A poisoned handle fails every later call with `OB_PANIC` (rather
/// than answering from a state that no rule describes); freeing it works as always.
#[derive(Debug, Default)]
pub(crate) struct Poison(AtomicBool);

/// A C handle type: a tuple struct of the value it owns and its [`Poison`] flag.
pub(crate) trait Handle: Sized {
    /// What the handle owns.
    type Value;
    /// A new handle owning `value`, not poisoned.
    fn wrap(value: Self::Value) -> Self;
    /// The value and the flag.
    fn parts(&self) -> (&Self::Value, &Poison);
    /// The value, to change it.
    fn value_mut(&mut self) -> &mut Self::Value;
}

/// Implements [`Handle`] for tuple structs `name(pub(crate) Value, Poison)`.
macro_rules! handles {
    ($($name:ident($value:ty)),* $(,)?) => {$(
        impl $crate::ffi::Handle for $name {
            type Value = $value;
            fn wrap(value: $value) -> Self {
                Self(value, Default::default())
            }
            fn parts(&self) -> (&$value, &$crate::ffi::Poison) {
                (&self.0, &self.1)
            }
            fn value_mut(&mut self) -> &mut $value {
                &mut self.0
            }
        }
    )*};
}
pub(crate) use handles;

#[cfg(test)]
thread_local! {
    /// The test-only hook: the handle borrows left on this thread before one panics (0: none).
    static PANIC_AT: std::cell::Cell<u32> = const { std::cell::Cell::new(0) };
}

/// Makes the `nth` handle borrowed from now on, on this thread, panic as a bug would, after it
/// was noted for poisoning (tests only).
#[cfg(test)]
pub(crate) fn panic_at_borrow(nth: u32) {
    PANIC_AT.with(|p| p.set(nth));
}

/// Admits a handle named `what` to the running call: `OB_PANIC` when it is poisoned; otherwise
/// its flag is noted, so that a panic in this call poisons it.
fn admit(poison: &Poison, what: &str) -> Result<()> {
    if poison.0.load(Ordering::Relaxed) {
        return Err(Failure {
            status: ob_status::OB_PANIC,
            message: format!("{what} is poisoned: an earlier call on it panicked; free it"),
        });
    }
    BORROWED.with(|b| b.borrow_mut().push(poison));
    #[cfg(test)]
    if PANIC_AT.with(|p| p.replace(p.get().saturating_sub(1)) == 1) {
        panic!("forced by the test hook");
    }
    Ok(())
}

/// Borrows the handle at `ptr` for a call that only reads it: `OB_NULL_ARGUMENT` naming `what`
/// for NULL, `OB_PANIC` when it is poisoned.
///
/// # Safety
/// `ptr` must be NULL or a live handle that nothing changes during `'a`.
pub(crate) unsafe fn handle<'a, H: Handle + 'a>(ptr: *const H, what: &str) -> Result<&'a H::Value> {
    // SAFETY: as the caller promises.
    let h = unsafe { ptr.as_ref() }.ok_or_else(|| Failure::null(format!("{what} is NULL")))?;
    let (value, poison) = h.parts();
    admit(poison, what)?;
    Ok(value)
}

/// [`handle`] for a call that changes the handle.
///
/// # Safety
/// `ptr` must be NULL or a live handle that nothing else uses during `'a`.
pub(crate) unsafe fn handle_mut<'a, H: Handle + 'a>(
    ptr: *mut H,
    what: &str,
) -> Result<&'a mut H::Value> {
    // SAFETY: as the caller promises.
    let h = unsafe { ptr.as_mut() }.ok_or_else(|| Failure::null(format!("{what} is NULL")))?;
    admit(h.parts().1, what)?;
    Ok(h.value_mut())
}

/// Boxes a new handle owning `value` into `*out` (free it with the type's `*_free`).
///
/// # Safety
/// `out` must be NULL or valid for writing a pointer.
pub(crate) unsafe fn new_handle<H: Handle>(value: H::Value, out: *mut *mut H) -> Result<()> {
    if out.is_null() {
        // (Checked before boxing: the value is dropped here, not leaked.)
        return Err(Failure::null("out is NULL"));
    }
    // SAFETY: `out` is non-null and, as the caller promises, writable.
    unsafe { out.write(Box::into_raw(Box::new(H::wrap(value)))) };
    Ok(())
}

/// Writes a view of `items` to `*data` (NULL when empty) and `*n`, both or neither.
///
/// # Safety
/// `data` and `n` must be NULL or valid for writes.
pub(crate) unsafe fn view<T>(items: &[T], data: *mut *const T, n: *mut usize) -> Result<()> {
    if data.is_null() || n.is_null() {
        let what = if data.is_null() { "data" } else { "n" };
        return Err(Failure::null(format!("{what} is NULL")));
    }
    let start = if items.is_empty() {
        std::ptr::null()
    } else {
        items.as_ptr()
    };
    // SAFETY: both are non-null, and the caller promises that they are writable.
    unsafe {
        data.write(start);
        n.write(items.len());
    }
    Ok(())
}

fn set_last_error(message: &str) {
    let c = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

/// Runs `body` inside the panic boundary and turns its result into a status code (running out
/// of memory deep inside, see [`crate::memory`], into `OB_OUT_OF_MEMORY`).
pub(crate) fn guard(body: impl FnOnce() -> Result<()>) -> ob_status {
    BORROWED.with(|b| b.borrow_mut().clear());
    // The body's own result, or running out of memory inside it.
    let caught = catch_unwind(AssertUnwindSafe(|| {
        crate::memory::catch(|| Ok(body())).unwrap_or_else(|oom| Err(oom.into()))
    }));
    if caught.is_err() {
        poison_borrowed();
    }
    match caught {
        Ok(Ok(())) => ob_status::OB_OK,
        Ok(Err(e)) => {
            set_last_error(&e.message);
            e.status
        }
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            set_last_error(&format!("internal error (panic): {what}"));
            ob_status::OB_PANIC
        }
    }
}

/// Poisons the handles that the running call borrowed (it panicked).
fn poison_borrowed() {
    BORROWED.with(|b| {
        for &poison in b.borrow().iter() {
            // SAFETY: the call borrowed these handles, and the C caller keeps them alive for the
            // whole call, so they still exist while the call returns.
            unsafe { (*poison).0.store(true, Ordering::Relaxed) };
        }
    });
}

/// The options at `o` (NULL: the defaults), their method code checked.
///
/// # Safety
/// `o` must be NULL or point to an `ob_options`.
pub(crate) unsafe fn options(o: *const ob_options) -> Result<Options> {
    // SAFETY: the caller passes NULL or a valid pointer.
    let o = unsafe { o.as_ref() }
        .copied()
        .unwrap_or_else(|| ob_options_default());
    let method = Method::ALL
        .get(o.method as usize)
        .copied()
        .ok_or_else(|| Error::invalid(format!("unknown method code {}", o.method)))?;
    Ok(Options {
        threads: o.threads as usize,
        method,
        strict: o.strict,
    })
}

/// The scan of the `n` points at `xyz` (see [`points`]), the sensor origin at `origin` and,
/// unless `frame` is NULL, the frame pose at `frame`.
///
/// # Safety
/// `xyz` must be NULL or valid for reads of `3 * n` floats, `origin` NULL or valid for three,
/// `frame` NULL or point to an `ob_pose`.
pub(crate) unsafe fn scan<'a>(
    xyz: *const f32,
    n: usize,
    origin: *const f32,
    frame: *const ob_pose,
) -> Result<Scan<'a>> {
    // SAFETY: as the caller promises for each pointer.
    let (points, origin, frame) =
        unsafe { (points(xyz, n)?, point(origin, "origin")?, frame.as_ref()) };
    let scan = Scan::new(points, origin);
    Ok(match frame {
        Some(f) => scan.with_frame(Pose {
            translation: f.translation,
            rotation: f.rotation,
        }),
        None => scan,
    })
}

/// Frees a handle made by `Box::into_raw` (the body of every `ob_*_free`): NULL does nothing,
/// and a panic while dropping is caught, never unwinding into C.
///
/// # Safety
/// `handle` must be NULL or a live handle of type `T`, not used again.
pub(crate) unsafe fn free<T>(handle: *mut T) {
    if !handle.is_null() {
        // SAFETY: the caller passes a live handle from `Box::into_raw`, which is freed once.
        let _ = catch_unwind(AssertUnwindSafe(|| drop(unsafe { Box::from_raw(handle) })));
    }
}

/// Reads `*ptr`, or fails with `OB_NULL_ARGUMENT` naming `what`.
///
/// # Safety
/// `ptr` must be NULL or valid for reads of a `T` for the lifetime `'a`.
pub(crate) unsafe fn arg<'a, T>(ptr: *const T, what: &str) -> Result<&'a T> {
    // SAFETY: as the caller promises.
    unsafe { ptr.as_ref() }.ok_or_else(|| Failure::null(format!("{what} is NULL")))
}

/// Reads three floats, or fails with `OB_NULL_ARGUMENT` naming `what`.
///
/// # Safety
/// `ptr` must be NULL or valid for reads of three `float`s.
pub(crate) unsafe fn point(ptr: *const f32, what: &str) -> Result<[f32; 3]> {
    // SAFETY: as the caller promises; `f32` has the alignment of `[f32; 3]`.
    unsafe { arg(ptr.cast::<[f32; 3]>(), what) }.copied()
}

/// Writes `values` to the array at `out`, or fails with `OB_NULL_ARGUMENT` naming `what`.
///
/// # Safety
/// `out` must be NULL or valid for writes of `values.len()` items.
pub(crate) unsafe fn write_array<T: Copy>(out: *mut T, values: &[T], what: &str) -> Result<()> {
    if out.is_null() {
        return Err(Failure::null(format!("{what} is NULL")));
    }
    // SAFETY: `out` is non-null and, as the caller promises, writable for `values.len()`
    // items; `values` is a distinct Rust slice, so the two do not overlap.
    unsafe { std::ptr::copy_nonoverlapping(values.as_ptr(), out, values.len()) };
    Ok(())
}

/// The `n` items at `p` as a slice, or an error naming the argument `what`: `OB_NULL_ARGUMENT`
/// when `p` is NULL with a count, `OB_INVALID_ARGUMENT` when it is misaligned or `n` items would
/// span more than `isize::MAX` bytes (checked before any arithmetic on `n`, so that no count
/// wraps or reaches an allocation).
///
/// # Safety
/// `p` must be NULL or valid for reads of `n` items of `T` for `'a`.
pub(crate) unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T]> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(Failure::null(format!("{what} is NULL with a count of {n}")));
    }
    if (p as usize) % std::mem::align_of::<T>() != 0 {
        return Err(Error::invalid(format!("{what} is not aligned")).into());
    }
    if n > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return Err(Error::invalid(format!(
            "{what}: a count of {n} is more than memory can hold"
        ))
        .into());
    }
    // SAFETY: `p` is non-null and aligned, the caller promises `n` readable items, and the
    // slice spans at most `isize::MAX` bytes.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// The `n` points at `xyz` (x0 y0 z0 x1 ...), as [`slice()`] checks them.
///
/// # Safety
/// `xyz` must be NULL or valid for reads of `3 * n` floats.
pub(crate) unsafe fn points<'a>(xyz: *const f32, n: usize) -> Result<&'a [[f32; 3]]> {
    // SAFETY: as the caller promises; `slice` checks the alignment.
    unsafe { slice(xyz.cast::<[f32; 3]>(), n, "xyz") }
}

/// Writes `value` to `out`, or fails with `OB_NULL_ARGUMENT` naming `what`.
///
/// # Safety
/// `out` must be NULL or valid for writes of a `T`.
pub(crate) unsafe fn write<T>(out: *mut T, value: T, what: &str) -> Result<()> {
    if out.is_null() {
        return Err(Failure::null(format!("{what} is NULL")));
    }
    // SAFETY: `out` is non-null and, as the caller promises, writable.
    unsafe { out.write(value) };
    Ok(())
}

/// The name of a status code (`"OB_OK"`, `"OB_NULL_ARGUMENT"`, ...), or `"OB_UNKNOWN_STATUS"`.
///
/// The string is static. Thread-safe.
#[no_mangle]
pub extern "C" fn ob_status_str(status: c_int) -> *const c_char {
    let name: &'static [u8] = match status {
        0 => b"OB_OK\0",
        1 => b"OB_NULL_ARGUMENT\0",
        2 => b"OB_INVALID_ARGUMENT\0",
        3 => b"OB_OUT_OF_RANGE\0",
        4 => b"OB_IO\0",
        5 => b"OB_FORMAT\0",
        6 => b"OB_PANIC\0",
        7 => b"OB_OUT_OF_MEMORY\0",
        _ => b"OB_UNKNOWN_STATUS\0",
    };
    name.as_ptr().cast()
}

/// The message of the last failed call on this thread ("" when none failed yet).
///
/// The string stays valid until the next failing call on this thread. Never NULL. Thread-safe:
/// each thread has its own message.
#[no_mangle]
pub extern "C" fn ob_last_error_message() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// The library's version, `"MAJOR.MINOR.PATCH"` (compare with `OCTOBATCH_VERSION_STRING`).
///
/// The string is static. Thread-safe.
#[no_mangle]
pub extern "C" fn ob_version_string() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}
