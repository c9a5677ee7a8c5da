//! Small helpers for the parallel loops: disjoint writes and per-thread scratch buffers.

use std::cell::UnsafeCell;
use std::sync::Mutex;

/// A slice that several threads write to at disjoint indices (each leaf owns a contiguous range
/// of particles, so the density and force passes never write the same element twice).
pub struct DisjointSlice<'a, T> {
    cells: &'a [UnsafeCell<T>],
}

// SAFETY: callers promise disjoint indices per thread (see `write`/`get`).
unsafe impl<T: Send> Sync for DisjointSlice<'_, T> {}
unsafe impl<T: Send> Send for DisjointSlice<'_, T> {}

impl<'a, T: Copy> DisjointSlice<'a, T> {
    pub fn new(slice: &'a mut [T]) -> Self {
        // SAFETY: UnsafeCell<T> has the same layout as T, and the unique borrow is held for 'a.
        let cells = unsafe { &*(slice as *mut [T] as *const [UnsafeCell<T>]) };
        DisjointSlice { cells }
    }

    /// # Safety
    /// No other thread may read or write index `i` during this pass.
    #[inline(always)]
    pub unsafe fn write(&self, i: usize, value: T) {
        unsafe { *self.cells[i].get() = value };
    }

    /// # Safety
    /// No other thread may write index `i` during this pass.
    #[inline(always)]
    pub unsafe fn get(&self, i: usize) -> T {
        unsafe { *self.cells[i].get() }
    }

    /// Elements `range` as one mutable slice.
    ///
    /// # Safety
    /// No other thread may read or write any of them while the slice lives.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn range_mut(&self, range: std::ops::Range<usize>) -> &mut [T] {
        let cells = &self.cells[range];
        // SAFETY: UnsafeCell<T> has T's layout; exclusivity is the caller's promise.
        unsafe { std::slice::from_raw_parts_mut(UnsafeCell::raw_get(cells.as_ptr()), cells.len()) }
    }

    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }
}

/// One scratch value per rayon worker, allocated once and reused every step (no allocation in
/// the hot loops). Indexed by `rayon::current_thread_index()`; the lock is never contended.
pub struct PerThread<T> {
    slots: Vec<Mutex<T>>,
}

impl<T: Default> PerThread<T> {
    pub fn new() -> Self {
        PerThread { slots: Vec::new() }
    }

    /// Makes sure there is a slot for every thread of the current rayon pool.
    pub fn ensure(&mut self) {
        let n = rayon::current_num_threads().max(1);
        while self.slots.len() < n {
            self.slots.push(Mutex::new(T::default()));
        }
    }

    /// The calling thread's slot.
    pub fn with<R>(&self, f: impl FnOnce(&mut T) -> R) -> R {
        let i = rayon::current_thread_index().unwrap_or(0) % self.slots.len();
        let mut guard = self.slots[i].lock().unwrap_or_else(|e| e.into_inner());
        f(&mut guard)
    }
}

impl<T: Default> Default for PerThread<T> {
    fn default() -> Self {
        Self::new()
    }
}

/// Runs `f` compiled for AVX2 and FMA where the processor has them (checked at run time, so one
/// binary serves every x86-64 machine), otherwise as built. Pass an `#[inline(always)]` closure:
/// its body, and the inlined functions it calls, are then compiled for the wider vectors. Rust does
/// not contract `a * b + c` into FMA on its own, so results are the same bit for bit either way.
#[inline(always)]
pub fn with_wide_vectors<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the features were detected on this processor.
            return unsafe { run_avx2_fma(f) };
        }
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_avx2_fma<R>(f: impl FnOnce() -> R) -> R {
    f()
}
