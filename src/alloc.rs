//! A counting global allocator: the heap in use and its peak, for `pamip bench`'s peak-heap
//! column and the calibration of the memory model (`limits::estimate_memory`) in the tests.
//!
//! ```ignore
//! #[global_allocator]
//! static ALLOC: pamip::alloc::Counting<std::alloc::System> = pamip::alloc::Counting(std::alloc::System);
//! let base = pamip::alloc::reset();
//! // ... the work ...
//! let peak = pamip::alloc::peak() - base;
//! ```

use std::alloc::{GlobalAlloc, Layout};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

/// Wraps the allocator `A`, counting every byte it hands out (one process-wide count: a
/// process has one global allocator).
pub struct Counting<A>(pub A);

static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grew(by: usize) {
    let now = CURRENT.fetch_add(by, Relaxed) + by;
    PEAK.fetch_max(now, Relaxed);
}

unsafe impl<A: GlobalAlloc> GlobalAlloc for Counting<A> {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { self.0.alloc(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { self.0.dealloc(ptr, layout) };
        CURRENT.fetch_sub(layout.size(), Relaxed);
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { self.0.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            if new_size > layout.size() {
                grew(new_size - layout.size());
            } else {
                CURRENT.fetch_sub(layout.size() - new_size, Relaxed);
            }
        }
        p
    }
}

/// Restarts peak tracking; returns the heap in use now (the baseline).
pub fn reset() -> usize {
    let now = CURRENT.load(Relaxed);
    PEAK.store(now, Relaxed);
    now
}

/// The most heap in use since the last [`reset`] (0 unless a [`Counting`] allocator is the
/// process's global allocator).
pub fn peak() -> usize {
    PEAK.load(Relaxed)
}
