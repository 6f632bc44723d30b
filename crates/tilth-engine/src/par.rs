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

    /// # Safety
    /// Index `i` is read and written by one thread only while the slice is shared.
    #[inline]
    pub unsafe fn get(&self, i: usize) -> &T {
        assert!(i < self.len);
        unsafe { &*self.ptr.add(i) }
    }

    /// # Safety
    /// As for `get`; no other reference to index `i` exists.
    #[inline]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn get_mut(&self, i: usize) -> &mut T {
        assert!(i < self.len);
        unsafe { &mut *self.ptr.add(i) }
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
