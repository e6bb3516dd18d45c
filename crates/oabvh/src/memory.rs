//! Memory hints for the build's large arrays and the traversal's node reads: software
//! prefetch of data a loop will reach shortly (where the hardware prefetcher cannot guess
//! the address, as through an index map), and transparent huge pages for arrays of many
//! megabytes (fewer page faults while they are first written, fewer TLB misses when they
//! are read out of order).

/// Asks the cache for the `bytes` bytes from `p` on: every 64-byte line they touch, also
/// where `p` is not at a line's start (a 36-byte triangle may span two). Never faults,
/// whatever the address.
#[inline(always)]
pub(crate) fn prefetch_bytes<T>(p: *const T, bytes: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        // From the start of `p`'s line (addresses formed by wrapping, never dereferenced).
        let lead = p as usize % 64;
        let line = p.cast::<i8>().wrapping_sub(lead);
        let mut off = 0;
        while off < lead + bytes {
            // SAFETY: a prefetch is only a hint; it never faults, even on a bad address.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(line.wrapping_add(off)) };
            off += 64;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (p, bytes);
}

/// Asks the cache for all of `*r`.
#[inline(always)]
pub(crate) fn prefetch<T>(r: &T) {
    prefetch_bytes(r, std::mem::size_of::<T>());
}

/// Arrays smaller than this keep ordinary pages.
const HUGE_MIN_BYTES: usize = 2 << 20;

/// The huge page size the advice is aligned to.
const HUGE_PAGE: usize = 2 << 20;

/// An empty vector with room for `cap` elements whose memory, where it is large, the
/// kernel is asked to back with transparent huge pages (Linux; elsewhere, and where the
/// kernel has them switched off, an ordinary vector).
pub(crate) fn huge_vec<T>(cap: usize) -> Vec<T> {
    let v = Vec::with_capacity(cap);
    advise_huge(v.as_ptr(), cap.saturating_mul(std::mem::size_of::<T>()));
    v
}

/// [`huge_vec`] holding `len` copies of `value`.
pub(crate) fn huge_vec_of<T: Clone>(len: usize, value: T) -> Vec<T> {
    let mut v = huge_vec(len);
    v.resize(len, value);
    v
}

/// Asks for huge pages under a slice that has not been touched yet: for `vec![0; n]` of
/// large n, whose zeroed pages the allocator takes from the kernel unwritten (so a pass
/// that writes only some elements never writes the rest).
pub(crate) fn advise_untouched<T>(v: &[T]) {
    advise_huge(v.as_ptr(), std::mem::size_of_val(v));
}

fn advise_huge<T>(p: *const T, bytes: usize) {
    #[cfg(target_os = "linux")]
    if bytes >= HUGE_MIN_BYTES {
        // Only whole huge pages inside the allocation are advised.
        let start = (p as usize).next_multiple_of(HUGE_PAGE);
        let end = (p as usize + bytes) & !(HUGE_PAGE - 1);
        if end > start {
            // SAFETY: [start, end) lies inside the vector's own allocation; the advice
            // changes how pages are backed, never their contents. A refusal (an old
            // kernel, huge pages off) leaves ordinary pages, so the result is ignored.
            unsafe {
                libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (p, bytes, HUGE_MIN_BYTES, HUGE_PAGE);
}
