//! Buffers the threads of a step share, by raw pointer, under the barriers' discipline.

use std::ops::Range;

/// A buffer shared by the team. Safety rests on the pass structure: between two barriers a
/// thread writes only indices no other thread reads or writes.
pub struct Shared<T> {
    ptr: *mut T,
    len: usize,
}

unsafe impl<T: Send> Send for Shared<T> {}
unsafe impl<T: Send> Sync for Shared<T> {}

impl<T> Shared<T> {
    pub fn new(v: &mut [T]) -> Shared<T> {
        Shared {
            ptr: v.as_mut_ptr(),
            len: v.len(),
        }
    }
    /// # Safety
    /// No thread writes any part of the buffer until the next barrier.
    pub unsafe fn all(&self) -> &[T] {
        std::slice::from_raw_parts(self.ptr, self.len)
    }
    /// # Safety
    /// Only this thread touches `r` until the next barrier.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn part(&self, r: Range<usize>) -> &mut [T] {
        assert!(r.start <= r.end && r.end <= self.len);
        std::slice::from_raw_parts_mut(self.ptr.add(r.start), r.end - r.start)
    }
}
