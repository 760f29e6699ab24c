//! Once a run has started, stepping allocates nothing, with every noise feature on.
#![allow(unsafe_code)] // a GlobalAlloc impl is unsafe by definition; it only counts and forwards.

use lf_sim::{Scenario, Simulator};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;
thread_local! {
    // Per thread, so that the test harness's own threads do not count; const-initialized,
    // so reading it never allocates.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_allocates_nothing() {
    let scenario = Scenario::builtin("experiment1")
        .unwrap()
        .unwrap()
        .with(|f| {
            f.duration_secs = 300.0;
            f.noise.delay_samples = 3;
            f.noise.dropout_probability = 0.1;
            Ok(())
        })
        .unwrap();
    let mut sim = Simulator::new(&scenario, 11);
    let mut samples = 0;
    let before = allocations();
    while let Some(step) = sim.step() {
        assert!(step.is_ok());
        samples += 1;
    }
    let after = allocations();
    assert_eq!(samples, 2565);
    assert_eq!(after - before, 0, "allocations while stepping");
}
