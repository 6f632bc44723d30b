//! Small helpers for deterministic parallel code.

use std::marker::PhantomData;

/// A slice that several threads write to at indices each of them owns exclusively
/// (two-pass list builds: count, prefix-sum, fill).
pub(crate) struct DisjointSlice<'a, T> {
    ptr: *mut T,
    len: usize,
    _life: PhantomData<&'a mut [T]>,
}

unsafe impl<T: Send> Send for DisjointSlice<'_, T> {}
unsafe impl<T: Send> Sync for DisjointSlice<'_, T> {}

impl<'a, T> DisjointSlice<'a, T> {
    pub fn new(s: &'a mut [T]) -> Self {
        Self { ptr: s.as_mut_ptr(), len: s.len(), _life: PhantomData }
    }

    /// # Safety
    /// No two threads may write the same index, and nobody reads the slice meanwhile.
    #[inline]
    pub unsafe fn write(&self, i: usize, v: T) {
        assert!(i < self.len);
        unsafe { self.ptr.add(i).write(v) }
    }
}

/// Exclusive prefix sum of `counts` into `starts` (`starts.len() == counts.len() + 1`).
pub(crate) fn prefix_sum(counts: &[u32], starts: &mut Vec<u32>) {
    starts.clear();
    starts.reserve(counts.len() + 1);
    let mut acc = 0u32;
    starts.push(0);
    for &c in counts {
        acc += c;
        starts.push(acc);
    }
}
