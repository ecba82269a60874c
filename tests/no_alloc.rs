//! The fused evaluation and the mechanics' right-hand side do not allocate: a counting
//! global allocator around the calls.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::SVector;

use knuckle::specs::knuckle_boom;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn fused_evaluation_does_not_allocate() {
    let mut out = knuckle_boom::Output::default();
    let values: [f64; knuckle_boom::NPARAM] =
        knuckle_boom::SPEC.configuration("long").unwrap().values.try_into().unwrap();
    let q = SVector::from([0.1, 0.9, -1.0]);
    // Count before and after a batch of calls; the counter is process-wide, so
    // the harness's own allocations happen outside the window.
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for _ in 0..100 {
        knuckle_boom::long::evaluate(&q, &mut out).unwrap();
        knuckle_boom::short::evaluate(&q, &mut out).unwrap();
        knuckle_boom::parametric::evaluate(&q, &values, &mut out).unwrap();
        knuckle_boom::long::mass_matrix_and_derivatives(&q, &mut out.mass_matrix, &mut out.dmass_dq).unwrap();
        let p = knuckle::mechanics::momentum(&out, &SVector::from([0.1, 0.2, -0.1]));
        let flows = knuckle::mechanics::flows(&out, &p, &knuckle::mechanics::Efforts::default(), 4, &q).unwrap();
        std::hint::black_box(flows);
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert_eq!(after - before, 0, "the fused evaluation allocated");
    // The counter works: an allocation in the window is seen.
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > before && v.len() == 16);
}
