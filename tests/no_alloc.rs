//! The stepping loop allocates nothing: a run ten times longer makes exactly as many
//! allocations as a short one (all of them at set-up), for every solver, interpreted or
//! with the generated kernel. Runs step on the calling thread, whose allocations count.

mod common;

use servoscope_engine::expr::Scope;
use servoscope_engine::{simulate, Inputs, RunSpec, Series};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    // Per thread: the test harness's own threads allocate while a run is measured.
    // Const-initialised with no destructor, so reading it never allocates.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[rustfmt::skip]
#[path = "../benches/kernels/ddv_actuator.rs"]
mod ddv_kernel;

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_of_a_run(solver: &str, kernel: bool, t_end: f64) -> usize {
    let model = common::ddv();
    let mut c = model
        .compile(&servoscope_blocks::registry(), &Scope::new())
        .unwrap();
    if kernel {
        c.attach_kernel(Box::new(ddv_kernel::DdvActuator)).unwrap();
    }
    let mut sim = model.diagram.simulation.clone();
    sim.solver = solver.into();
    sim.dt = if solver == "rk4" {
        Some(1.0 / 12000.0)
    } else {
        None
    };
    let mut inputs = Inputs::none(&c);
    // a 1 mm step and a sine of the load: the solver keeps working all run long
    let t: Vec<f64> = (0..=2000).map(|k| k as f64 * 1e-3).collect();
    let x: Vec<f64> = t
        .iter()
        .map(|&t| if t > 0.01 { 1e-3 } else { 0.0 })
        .collect();
    let f: Vec<f64> = t.iter().map(|&t| 1000.0 * (30.0 * t).sin()).collect();
    inputs.series[0] = Some(Series::new(t.clone(), x));
    inputs.series[1] = Some(Series::new(t.clone(), f));
    // the same number of output times for both lengths
    let outputs: Vec<f64> = (0..=100).map(|k| k as f64 * t_end / 100.0).collect();
    let spec = RunSpec {
        t_start: 0.0,
        t_end,
        output_times: Some(outputs),
        breakpoints: vec![0.01, 0.011],
        ..RunSpec::default()
    };
    let before = allocations();
    let tr = simulate(&mut c, &sim, &mut inputs, &spec, &mut |_| true).unwrap();
    let n = allocations() - before;
    assert!(tr.stats.steps > 100, "{solver}: the run did work");
    assert!(
        n > 0,
        "{solver}: set-up allocates, so the counter sees this thread"
    );
    n
}

#[test]
fn stepping_allocates_nothing() {
    for kernel in [false, true] {
        for solver in ["stiff", "dopri5", "rk4"] {
            let short = allocations_of_a_run(solver, kernel, 0.2);
            let long = allocations_of_a_run(solver, kernel, 2.0);
            assert_eq!(
                short, long,
                "{solver} (kernel {kernel}): {short} allocations for 0.2 s, {long} for 2 s"
            );
        }
    }
}
