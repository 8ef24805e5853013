//! The arena's array of blocks, in memory pages of its own that grow without being copied.
//!
//! A `Vec` that grows moves to a new allocation whenever the allocator cannot extend it where it
//! lies, copying everything; for a tree of millions of blocks that is most of the time, and
//! growing by little, for a `memoryUsage` close to what the tree needs, means copying often (on
//! the corridor set at 0.05 m, a vector that grew by an eighth took a fifth of the apply's time
//! on one thread and a quarter on two). On Linux, [`Pages`] maps its own pages and grows with
//! `mremap`, which moves pages instead of copying them, so it grows by a thirty-second (at least
//! a page) at little cost. Elsewhere, under Miri, and built with `--cfg octobatch_vec_arena`, it
//! is a `Vec` that grows by an eighth. (ThreadSanitizer does not follow `mremap`: the range a move
//! leaves keeps its old accesses there, and a later mapping at that address shows as a race, so
//! `scripts/sanitizers.sh` builds its TSan tests with that flag.)

#[cfg(all(target_os = "linux", not(miri), not(octobatch_vec_arena)))]
pub(crate) use linux::{grow, trim, Pages};
#[cfg(not(all(target_os = "linux", not(miri), not(octobatch_vec_arena))))]
pub(crate) use vec::{grow, trim, Pages};

/// Gives back the room of the `Vec` `v` beyond what growing it by an eighth from a capacity of
/// `before` items to its length would have made: after a step that reserved room for the most
/// it could need, its capacity is what pushing item by item gives.
pub(crate) fn trim_vec<T>(v: &mut Vec<T>, before: usize) {
    v.shrink_to(match v.len() <= before {
        true => before,
        false => v.len().max(before + before / 8),
    });
}

/// The fallback: a `Vec` that grows by an eighth.
#[cfg(not(all(target_os = "linux", not(miri), not(octobatch_vec_arena))))]
mod vec {
    /// The arena's growable array of `T`: a `Vec` here.
    pub(crate) type Pages<T> = Vec<T>;

    /// Makes room in `v` for `additional` more items (and for an eighth more), unwinding with
    /// [`crate::memory::OutOfMemory`] (naming `what`) where the system has no memory for them.
    pub(crate) fn grow<T: Copy>(v: &mut Pages<T>, additional: usize, what: &str) {
        if v.capacity() - v.len() < additional {
            let more = additional.max(v.len() / 8).max(64);
            if v.try_reserve_exact(more).is_err() {
                let bytes = more as u128 * std::mem::size_of::<T>() as u128;
                crate::memory::unwind_out_of_memory(what, bytes);
            }
        }
    }

    /// Gives back the room of `v` beyond what growing it from a capacity of `before` items to
    /// its length would have made (see the Linux `trim`).
    pub(crate) fn trim<T: Copy>(v: &mut Pages<T>, before: usize) {
        super::trim_vec(v, before);
    }
}

/// Pages of their own on Linux, grown with `mremap`.
#[cfg(all(target_os = "linux", not(miri), not(octobatch_vec_arena)))]
mod linux {
    use std::ptr::NonNull;

    /// The system's page size: the smallest growth, and the granularity of the mapping.
    pub(super) fn page_size() -> usize {
        static PAGE: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
        // SAFETY: `sysconf` reads a constant of the system.
        *PAGE.get_or_init(|| match unsafe { libc::sysconf(libc::_SC_PAGESIZE) } {
            n if n > 0 && (n as usize).is_power_of_two() => n as usize,
            _ => 4096,
        })
    }

    /// Makes room in `v` for `additional` more items, unwinding with
    /// [`crate::memory::OutOfMemory`] (naming `what`) where the system has no memory for them.
    pub(crate) fn grow<T: Copy>(v: &mut Pages<T>, additional: usize, what: &str) {
        if v.try_reserve(additional).is_err() {
            let bytes = additional as u128 * std::mem::size_of::<T>() as u128;
            crate::memory::unwind_out_of_memory(what, bytes);
        }
    }

    /// The bytes of a mapping of `bytes` that grows to hold `need` bytes: by at least a
    /// thirty-second and by at least a page, in whole pages (`None` past `usize`).
    fn grown(bytes: usize, need: usize) -> Option<usize> {
        let page = page_size();
        need.max(bytes + (bytes / 32).max(page))
            .checked_next_multiple_of(page)
    }

    /// Gives back the room of `v` beyond what growing it from a capacity of `before` items to
    /// its length would have made: after a reservation of more room than was used (a parallel
    /// apply's), the array keeps what it would have kept had it grown item by item.
    pub(crate) fn trim<T: Copy>(v: &mut Pages<T>, before: usize) {
        let size = std::mem::size_of::<T>();
        let before = before * size;
        let need = v.len * size;
        let keep = match need > before {
            true => grown(before, need),
            false => before
                .max(page_size())
                .checked_next_multiple_of(page_size()),
        };
        if let Some(keep) = keep {
            v.shrink_to_bytes(keep);
        }
    }

    /// A growable array of `T` (not zero-sized) in anonymous pages of its own: the items in
    /// `0..len` are initialized, `bytes` are mapped (none while `bytes` is 0).
    pub(crate) struct Pages<T: Copy> {
        ptr: NonNull<T>,
        len: usize,
        bytes: usize,
    }

    // SAFETY: `Pages` owns its items as a `Vec` does.
    unsafe impl<T: Copy + Send> Send for Pages<T> {}
    // SAFETY: as above.
    unsafe impl<T: Copy + Sync> Sync for Pages<T> {}

    impl<T: Copy> Pages<T> {
        /// An empty array, which maps nothing.
        pub fn new() -> Self {
            assert!(
                std::mem::size_of::<T>() > 0,
                "no pages for zero-sized items"
            );
            assert!(std::mem::align_of::<T>() <= 4096);
            Self {
                ptr: NonNull::dangling(),
                len: 0,
                bytes: 0,
            }
        }

        /// The items it holds room for.
        pub fn capacity(&self) -> usize {
            self.bytes / std::mem::size_of::<T>()
        }

        /// Makes room for `additional` more items: grows by at least a thirty-second and by at
        /// least a page. Fails where the system has no memory for them.
        pub fn try_reserve(&mut self, additional: usize) -> Result<(), ()> {
            let need = self.len.checked_add(additional).ok_or(())?;
            if need <= self.capacity() {
                return Ok(());
            }
            let bytes = need.checked_mul(std::mem::size_of::<T>()).ok_or(())?;
            let bytes = grown(self.bytes, bytes).ok_or(())?;
            if bytes > isize::MAX as usize {
                return Err(());
            }
            // SAFETY: a fresh private anonymous mapping, or the one this array owns (mapped by
            // it, `self.bytes` long), moved where the kernel likes; nothing else points into it
            // while `&mut self` is held.
            let p = unsafe {
                if self.bytes == 0 {
                    libc::mmap(
                        std::ptr::null_mut(),
                        bytes,
                        libc::PROT_READ | libc::PROT_WRITE,
                        libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
                        -1,
                        0,
                    )
                } else {
                    libc::mremap(
                        self.ptr.as_ptr().cast(),
                        self.bytes,
                        bytes,
                        libc::MREMAP_MAYMOVE,
                    )
                }
            };
            if p == libc::MAP_FAILED {
                return Err(());
            }
            self.ptr = NonNull::new(p.cast()).ok_or(())?;
            self.bytes = bytes;
            Ok(())
        }

        /// Gives back the mapping beyond `bytes` (a multiple of the page size, at least one
        /// page and at least the bytes of the items); nothing where it is that long already.
        fn shrink_to_bytes(&mut self, bytes: usize) {
            debug_assert!(bytes % page_size() == 0 && bytes >= page_size());
            debug_assert!(bytes >= self.len * std::mem::size_of::<T>());
            if bytes >= self.bytes {
                return;
            }
            // SAFETY: the mapping this array owns, `self.bytes` long, shrunk where it lies
            // (no move); the items lie below `bytes`.
            let p = unsafe { libc::mremap(self.ptr.as_ptr().cast(), self.bytes, bytes, 0) };
            if p != libc::MAP_FAILED {
                self.bytes = bytes;
            }
        }

        /// The start of the mapping, valid for `capacity()` items (the first `len` of them
        /// initialized), for writers of the room beyond the items.
        pub fn as_mut_ptr(&mut self) -> *mut T {
            self.ptr.as_ptr()
        }

        /// Appends `item`.
        pub fn push(&mut self, item: T) {
            if self.len == self.capacity() {
                grow(self, 1, "an array of pages");
            }
            // SAFETY: in the mapping (room was made above); `len` counts it from now on.
            unsafe { self.ptr.as_ptr().add(self.len).write(item) };
            self.len += 1;
        }

        /// The room beyond the items, to write new ones into before [`Pages::set_len`] counts
        /// them (as `Vec::spare_capacity_mut`).
        pub fn spare_capacity_mut(&mut self) -> &mut [std::mem::MaybeUninit<T>] {
            // SAFETY: the mapping holds `capacity()` items, the first `len` of them
            // initialized; the rest are borrowed through `&mut self`, as uninitialized items
            // (`ptr` is dangling, and aligned, for none).
            unsafe {
                std::slice::from_raw_parts_mut(
                    self.ptr.as_ptr().add(self.len).cast(),
                    self.capacity() - self.len,
                )
            }
        }

        /// Makes the array `len` items long (as `Vec::set_len`).
        ///
        /// # Safety
        /// `len` must be at most `capacity()`, and the items up to `len` initialized.
        pub unsafe fn set_len(&mut self, len: usize) {
            debug_assert!(len <= self.capacity());
            self.len = len;
        }

        /// Makes the array `len` items long, new ones `item`.
        pub fn resize(&mut self, len: usize, item: T) {
            if len > self.len {
                grow(self, len - self.len, "an array of pages");
                for i in self.len..len {
                    // SAFETY: in the mapping (room was made above).
                    unsafe { self.ptr.as_ptr().add(i).write(item) };
                }
            }
            self.len = len;
        }
    }

    impl<T: Copy> Default for Pages<T> {
        fn default() -> Self {
            Self::new()
        }
    }

    impl<T: Copy> Drop for Pages<T> {
        fn drop(&mut self) {
            if self.bytes > 0 {
                // SAFETY: the mapping this array owns; nothing points into it any more.
                unsafe { libc::munmap(self.ptr.as_ptr().cast(), self.bytes) };
            }
        }
    }

    impl<T: Copy> std::ops::Deref for Pages<T> {
        type Target = [T];
        fn deref(&self) -> &[T] {
            // SAFETY: the first `len` items are initialized (`ptr` is dangling, and aligned,
            // for none).
            unsafe { std::slice::from_raw_parts(self.ptr.as_ptr(), self.len) }
        }
    }

    impl<T: Copy> std::ops::DerefMut for Pages<T> {
        fn deref_mut(&mut self) -> &mut [T] {
            // SAFETY: as in `deref`, borrowed mutably through `&mut self`.
            unsafe { std::slice::from_raw_parts_mut(self.ptr.as_ptr(), self.len) }
        }
    }

    impl<T: Copy> Clone for Pages<T> {
        fn clone(&self) -> Self {
            let mut copy = Self::new();
            grow(&mut copy, self.len, "a copy of an array of pages");
            // SAFETY: `copy` has room for `self.len` items, in a mapping of its own.
            unsafe {
                std::ptr::copy_nonoverlapping(self.ptr.as_ptr(), copy.ptr.as_ptr(), self.len)
            };
            copy.len = self.len;
            copy
        }
    }

    impl<T: Copy + std::fmt::Debug> std::fmt::Debug for Pages<T> {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.debug_list().entries(self.iter()).finish()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pages_grow_keep_their_items_and_copy() {
        let mut p: Pages<[u64; 8]> = Pages::default();
        assert!(p.is_empty());
        for i in 0..100_000u64 {
            p.push([i; 8]);
        }
        assert!(p.capacity() >= 100_000);
        let mut small: Pages<[u64; 8]> = Pages::default();
        small.resize(1, [1; 8]);
        #[cfg(all(target_os = "linux", not(miri), not(octobatch_vec_arena)))]
        {
            // Within a thirty-second (and a page) of what it holds; a small array takes a
            // page, not more.
            let page = linux::page_size();
            assert!(p.capacity() * 64 <= 100_000 * 64 * 33 / 32 + page);
            assert_eq!(small.capacity() * 64, page);
        }
        assert_eq!(small[0], [1; 8]);
        p.resize(100_010, [7; 8]);
        p.resize(100_005, [9; 8]);
        assert_eq!(p.len(), 100_005);
        assert_eq!(p[100_004], [7; 8]);
        assert!(p
            .iter()
            .take(100_000)
            .enumerate()
            .all(|(i, b)| *b == [i as u64; 8]));
        // Items written into the room beyond, then counted.
        grow(&mut p, 3, "the test's pages");
        for (i, item) in p.spare_capacity_mut()[..3].iter_mut().enumerate() {
            item.write([50 + i as u64; 8]);
        }
        // SAFETY: `grow` made room for the three items, written above.
        unsafe { p.set_len(p.len() + 3) };
        assert_eq!(p.len(), 100_008);
        assert_eq!(p[100_007], [52; 8]);
        p.resize(100_005, [0; 8]);
        let q = p.clone();
        p[3] = [0; 8];
        assert_eq!(q.len(), p.len());
        assert_eq!(q[3], [3; 8]);
        assert_eq!(&q[4..], &p[4..]);
    }

    #[test]
    fn pages_that_cannot_grow_unwind_out_of_memory() {
        let e = crate::memory::catch(|| -> crate::Result<()> {
            let mut p: Pages<[u64; 8]> = Pages::default();
            p.push([1; 8]);
            grow(&mut p, usize::MAX / 128, "the test's pages");
            unreachable!("no system has that much memory")
        })
        .unwrap_err();
        assert_eq!(e.kind(), crate::ErrorKind::OutOfMemory);
        assert!(e.message().contains("the test's pages"), "{}", e.message());
    }
}
