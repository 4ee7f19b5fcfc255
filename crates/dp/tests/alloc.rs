//! Warm reuse: after the first solve, repeated solves of the same shape (a receding-horizon loop
//! with changing inputs, initial states and horizons) allocate nothing, proven with a counting
//! global allocator.
//!
//! Implementing `GlobalAlloc` needs `unsafe impl`; this file is the only place in the crate that
//! allows unsafe code (the library forbids it).
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use lifedrive_dp::{
    Axis, FinalConstraint, ForwardMode, Model, Problem, Settings, Solver, Status, Storage,
    TargetBox, Trajectory,
};

/// Counts allocations made by the current thread (other test threads do not interfere).
struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: defers to the system allocator; the counter is a const-initialised thread-local that
// never allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCS.with(Cell::get)
}

/// The shape of the EMS horizon problem: engaged gear (categorical) and a damage difference
/// (continuous); controls: a torque whose range follows the input, and a gear command.
struct Ems;

#[derive(Default)]
struct Table {
    power_w: f64,
    damage: f64,
}

impl Model for Ems {
    type Input = f64;
    type StageData = Table;

    fn prepare(&self, _k: usize, u: &[f64], w: &f64, d: &mut Table) -> bool {
        let torque = u[0];
        let rest = w - torque;
        d.power_w = torque * torque * 0.01 + rest.abs() * (1.0 + 0.2 * u[1]);
        d.damage = 1e-3 * (torque.abs() - rest.abs() * 0.5 * u[1]);
        u[1] != 0.0 || rest.abs() < 50.0
    }

    fn step(
        &self,
        _k: usize,
        x: &[f64],
        u: &[f64],
        _w: &f64,
        d: &Table,
        xn: &mut [f64],
    ) -> Option<f64> {
        xn[0] = u[1];
        xn[1] = x[1] + d.damage;
        let shift = if x[0] == u[1] { 0.0 } else { 5.0 };
        Some(d.power_w + shift + 10.0 * x[1] * x[1])
    }

    fn control_bounds(&self, _k: usize, w: &f64, lo: &mut [f64], hi: &mut [f64]) {
        lo[0] = -w.abs().min(100.0);
        hi[0] = w.abs().min(100.0);
    }

    fn signal_names(&self) -> &[&str] {
        &["power_w"]
    }

    fn record(&self, _k: usize, _x: &[f64], _u: &[f64], _w: &f64, d: &Table, s: &mut [f64]) {
        s[0] = d.power_w;
    }
}

fn ems_problem() -> Problem {
    Problem::new(
        vec![
            Axis::categorical("gear", vec![0.0, 1.0, 2.0]).unwrap(),
            Axis::uniform("damage", -0.5, 0.5, 11).unwrap(),
        ],
        vec![
            Axis::uniform("torque_nm", -100.0, 100.0, 41).unwrap(),
            Axis::categorical("gear_cmd", vec![0.0, 1.0, 2.0]).unwrap(),
        ],
    )
    .unwrap()
}

#[test]
fn repeated_solves_allocate_nothing() {
    check(ems_problem(), ForwardMode::ValueBased);
}

#[test]
fn repeated_level_set_solves_in_low_memory_allocate_nothing() {
    let problem = ems_problem()
        .with_final_constraint(FinalConstraint::LevelSet(TargetBox::new(
            vec![f64::NEG_INFINITY, -0.2],
            vec![f64::INFINITY, 0.2],
        )))
        .unwrap()
        .with_settings(Settings {
            storage: Storage::PolicyOnly,
            ..Settings::default()
        })
        .unwrap();
    check(problem, ForwardMode::PolicyBased);
}

fn check(problem: Problem, mode: ForwardMode) {
    let capacity = 10;
    let mut solver = Solver::<Ems>::new(problem, capacity).unwrap();
    let cycle: Vec<f64> = (0..200).map(|j| 80.0 * (j as f64 * 0.05).sin()).collect();
    let mut traj = Trajectory::new();
    let mut u = [0.0; 2];
    let mut x = [1.0, 0.0];
    let mut steps = 0;
    let run_step = |solver: &mut Solver<Ems>,
                    j: usize,
                    x: &mut [f64; 2],
                    u: &mut [f64; 2],
                    traj: &mut Trajectory| {
        // The horizon shrinks at the end of the run.
        let h = capacity.min(cycle.len() - j);
        let weight = 1.0 + j as f64 * 1e-3;
        let terminal = move |x: &[f64]| weight * x[1].abs();
        let mut sol = solver.solve(&Ems, &cycle[j..j + h], &terminal).unwrap();
        let first = sol.first_control(x, u).unwrap();
        assert_eq!(first.status, Status::Solved, "step {j}");
        sol.simulate_into(x, mode, 2, traj).unwrap();
        if mode == ForwardMode::ValueBased {
            assert_eq!(traj.control(0), Some(&u[..]));
        }
        x.copy_from_slice(traj.state(1).unwrap());
    };
    // Warm-up: the first solve and the first trajectory size their buffers.
    run_step(&mut solver, 0, &mut x, &mut u, &mut traj);
    let before = allocations();
    for j in 1..cycle.len() {
        run_step(&mut solver, j, &mut x, &mut u, &mut traj);
        steps += 1;
    }
    let after = allocations();
    assert_eq!(steps, 199);
    assert_eq!(after - before, 0, "allocations over {steps} solves");
}
