//! The binary's allocator: the system allocator, with every large block marked for
//! transparent huge pages (`madvise(MADV_HUGEPAGE)`, Linux).
//!
//! A bed's columns (per sphere: position, velocity, spin, sums; per pair: ends, history,
//! bond loads) are blocks of megabytes that the pair kernel walks every step, end 2 of
//! each pair at scattered slots. With 4 KiB pages a 100k-sphere bonded bed spans some
//! 35,000 pages, far more than the TLB holds, and most pair loads also pay a page walk;
//! 2 MiB pages cut that by 512. Kernels whose policy is `madvise` (the common default,
//! and this machine's) give huge pages only to ranges marked so. Placement in memory
//! does not touch any result.

use std::alloc::{GlobalAlloc, Layout, System};

/// Size of a transparent huge page on x86-64 and aarch64 (4 KiB base pages).
const HUGE_PAGE: usize = 2 << 20;

/// Blocks from this size on are marked: below it a block holds at most one whole huge page.
const MARK_FROM: usize = 2 * HUGE_PAGE;

/// The system allocator, marking the whole huge pages inside each block of `MARK_FROM`
/// bytes or more (before they are first touched, where the block is fresh).
pub struct HugePages;

#[inline]
fn mark(ptr: *mut u8, size: usize) {
    #[cfg(target_os = "linux")]
    if size >= MARK_FROM && !ptr.is_null() {
        let start = (ptr as usize).next_multiple_of(HUGE_PAGE);
        let end = (ptr as usize + size) / HUGE_PAGE * HUGE_PAGE;
        if end > start {
            // SAFETY: [start, end) lies inside the block just allocated; the advice
            // changes how its pages are backed, never their contents. An error (a kernel
            // without transparent huge pages) leaves the block as it was.
            unsafe {
                libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (ptr, size);
}

// SAFETY: every call is passed to `System` unchanged; `mark` only advises the kernel.
unsafe impl GlobalAlloc for HugePages {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        mark(p, layout.size());
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(layout) };
        mark(p, layout.size());
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        mark(p, new_size);
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whether the mapping holding `addr` is marked for huge pages (`hg` in its
    /// `VmFlags`, /proc/self/smaps).
    #[cfg(target_os = "linux")]
    fn marked(addr: usize) -> bool {
        let smaps = std::fs::read_to_string("/proc/self/smaps").unwrap();
        let mut inside = false;
        for line in smaps.lines() {
            let range = line.split_whitespace().next().and_then(|r| r.split_once('-'));
            if let Some((lo, hi)) = range.and_then(|(a, b)| {
                Some((usize::from_str_radix(a, 16).ok()?, usize::from_str_radix(b, 16).ok()?))
            }) {
                inside = lo <= addr && addr < hi;
            } else if inside && line.starts_with("VmFlags:") {
                return line.split_whitespace().any(|f| f == "hg");
            }
        }
        false
    }

    /// The marked range is the whole huge pages inside the block, and a block keeps its
    /// contents through `realloc`.
    #[test]
    fn large_blocks_work_as_system_blocks() {
        let a = HugePages;
        let layout = Layout::from_size_align(3 * HUGE_PAGE + 123, 8).unwrap();
        unsafe {
            let p = a.alloc_zeroed(layout);
            assert!(!p.is_null());
            assert!(std::slice::from_raw_parts(p, layout.size()).iter().all(|&b| b == 0));
            for i in (0..layout.size()).step_by(4096) {
                *p.add(i) = (i / 4096) as u8;
            }
            #[cfg(target_os = "linux")]
            if std::path::Path::new("/sys/kernel/mm/transparent_hugepage/enabled").exists() {
                let page = (p as usize).next_multiple_of(HUGE_PAGE);
                assert!(marked(page), "the block's whole huge pages are not marked");
            }
            let q = a.realloc(p, layout, 5 * HUGE_PAGE);
            assert!(!q.is_null());
            for i in (0..layout.size()).step_by(4096) {
                assert_eq!(*q.add(i), (i / 4096) as u8);
            }
            a.dealloc(q, Layout::from_size_align(5 * HUGE_PAGE, 8).unwrap());
        }
    }
}
