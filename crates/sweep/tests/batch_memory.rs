//! `simulate_columns` checks a batch's values before it allocates anything in proportion to
//! its rows: the peak of the heap during a refused call, counted by a global allocator, stays
//! far below one row's case per row.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use drivesweep_sweep::simulate_columns;

/// The system allocator, counting the bytes in use and their peak.
struct Counting;

static IN_USE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let now = IN_USE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
        PEAK.fetch_max(now, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        IN_USE.fetch_sub(layout.size(), Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[test]
fn a_batch_refused_at_row_0_allocates_nothing_per_row() {
    // Regression: 1e7 all-NaN rows took 8 GB (a case per row, built before row 0 was
    // checked). 1e6 rows here: the old code's cases alone were over 400 MB.
    let rows = 1_000_000;
    let speeds = vec![f64::NAN; rows];
    let torques = vec![50.0; rows];
    let names = vec!["torque_nm".to_string(), "speed_rpm".to_string()];
    let before = IN_USE.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let e = simulate_columns(&names, &[&torques, &speeds], None, None).unwrap_err();
    let peak = PEAK.load(Ordering::Relaxed) - before;
    assert!(
        format!("{e:#}").starts_with("row 0: parameter `speed_rpm` cannot be null"),
        "{e:#}"
    );
    // a few kB of names, messages and the parameter table; one f64 a row would be 8 MB
    assert!(peak < 1 << 20, "peak {peak} bytes for {rows} rows");
}
