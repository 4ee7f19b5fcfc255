//! After warm-up the receding-horizon loop allocates nothing per step, proven with a counting
//! global allocator: the horizon problem is rebuilt in place in the solver's workspace, the
//! predicted inputs go into a reused buffer and the closed-loop record was reserved up front.
//!
//! Implementing `GlobalAlloc` needs `unsafe impl`; this file is the only place in the crate that
//! allows unsafe code (the library forbids it).
#![allow(unsafe_code)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ops::ControlFlow;

use common::{Tracker, serial, tracker_problem};
use lifedrive_mpc::dp::{Model, Storage};
use lifedrive_mpc::{
    Arx, ArxSignal, Bounds, ChannelPredictor, Classes, ClosedLoop, DecayingAcceleration,
    DecayingRequest, HoldLast, MarkovChain, MarkovPath, Mpc, MpcSettings, PerfectPreview,
    PlanFollowing, Predictor, RunStatus, Scalar, StepProgress,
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

const STEPS: usize = 40;

/// Runs the tracker over `STEPS` steps and returns the allocations made during each step (read
/// by the observer after each step) and during the whole run.
fn run_counted(
    mpc: &mut Mpc<Tracker>,
    inputs: &[f64],
    predictor: &mut dyn Predictor<f64>,
    out: &mut ClosedLoop,
) -> ([usize; STEPS], usize) {
    let mut marks = [0usize; STEPS];
    let start = allocations();
    let mut observer = |p: &StepProgress| {
        marks[p.step] = allocations();
        ControlFlow::Continue(())
    };
    mpc.run(&Tracker, inputs, &[0.4, -0.1], predictor)
        .observer(&mut observer)
        .execute_into(out)
        .unwrap();
    let total = allocations() - start;
    assert_eq!(out.status(), RunStatus::Completed);
    let mut per_step = [0usize; STEPS];
    for j in 1..STEPS {
        per_step[j] = marks[j] - marks[j - 1];
    }
    per_step[0] = marks[0] - start;
    (per_step, total)
}

#[test]
fn no_allocation_per_step_after_warm_up() {
    let inputs: Vec<f64> = (0..STEPS).map(|k| (k as f64 * 0.4).sin()).collect();
    let mut decay = DecayingRequest::paper(Scalar);
    let predictors: [&mut dyn Predictor<f64>; 3] = [&mut PerfectPreview, &mut HoldLast, &mut decay];
    for (i, predictor) in predictors.into_iter().enumerate() {
        for (storage, m_p, m_c, following) in [
            (Storage::PolicyOnly, 9, 1, PlanFollowing::Stored),
            (Storage::Full, 5, 1, PlanFollowing::Stored),
            (Storage::Full, 6, 2, PlanFollowing::Stored),
            (Storage::Full, 6, 3, PlanFollowing::Reoptimised),
        ] {
            let case =
                format!("predictor {i}, {storage:?}, m_p = {m_p}, m_c = {m_c}, {following:?}");
            let settings = MpcSettings {
                plan_following: following,
                ..MpcSettings::new(m_p, m_c)
            };
            let mut mpc = Mpc::new(tracker_problem(serial(storage)), settings).unwrap();
            let mut out = ClosedLoop::new();
            // The first run warms up during its first control horizon: the result's buffers, the
            // predicted-input buffer, and the plan's buffers at their first use (the first solve
            // for a stored plan, the first planned step for a re-optimised one).
            let (per_step, _) = run_counted(&mut mpc, &inputs, predictor, &mut out);
            assert!(
                per_step[m_c..].iter().all(|&a| a == 0),
                "{case}: allocations per step of the first run {per_step:?}"
            );
            // A second run of the same length into the same result allocates nothing at all
            // (the timing statistics sort the solve times in place).
            let (per_step, total) = run_counted(&mut mpc, &inputs, predictor, &mut out);
            assert_eq!(per_step, [0; STEPS], "{case}: second run");
            assert_eq!(total, 0, "{case}: second run in total");
        }
    }
}

/// A caller stepping the controller itself (`step`, then its own plant) allocates nothing per
/// step after the first control horizon, with the trained and kinematic predictors too.
#[test]
fn stepping_by_hand_allocates_nothing_after_warm_up() {
    let inputs: Vec<f64> = (0..STEPS).map(|k| (k as f64 * 0.4).sin()).collect();
    // A sine with a jitter (a pure sine is an exact AR(2) and would make order 3 singular).
    let train: Vec<f64> = (0..200)
        .map(|k| (k as f64 * 0.13).sin() * 1.2 + ((k * k) % 7) as f64 * 0.01)
        .collect();
    let mut markov = ChannelPredictor::new(
        MarkovChain::fit(
            Classes::new(-1.5, 1.5, 8),
            Classes::new(-0.3, 0.3, 5),
            MarkovPath::Expected,
            Bounds::default(),
            &[&train],
        )
        .unwrap(),
        Scalar,
    );
    let mut likely = ChannelPredictor::new(
        MarkovChain::fit(
            Classes::new(-1.5, 1.5, 8),
            Classes::new(-0.3, 0.3, 5),
            MarkovPath::MostLikely,
            Bounds::default(),
            &[&train],
        )
        .unwrap(),
        Scalar,
    );
    let mut arx = ChannelPredictor::new(
        Arx::fit(ArxSignal::Increment, 3, Bounds::default(), &[&train]).unwrap(),
        Scalar,
    );
    let mut accel = ChannelPredictor::new(
        DecayingAcceleration::new(2.0, 1.0, Bounds::default()).unwrap(),
        Scalar,
    );
    let predictors: [&mut dyn Predictor<f64>; 5] = [
        &mut HoldLast,
        &mut markov,
        &mut likely,
        &mut arx,
        &mut accel,
    ];
    for (i, predictor) in predictors.into_iter().enumerate() {
        for (m_p, m_c, following) in [
            (9, 1, PlanFollowing::Stored),
            (6, 3, PlanFollowing::Stored),
            (6, 3, PlanFollowing::Reoptimised),
        ] {
            let case = format!("predictor {i}, m_p = {m_p}, m_c = {m_c}, {following:?}");
            let settings = MpcSettings {
                plan_following: following,
                ..MpcSettings::new(m_p, m_c)
            };
            let mut mpc = Mpc::new(tracker_problem(serial(Storage::Full)), settings).unwrap();
            let mut x = vec![0.4, -0.1];
            let mut xn = vec![0.0; 2];
            let mut per_step = [0usize; STEPS];
            mpc.start(None).unwrap();
            for (j, w) in inputs.iter().enumerate() {
                let before = allocations();
                let d = mpc.step(&Tracker, &x, w, predictor).unwrap();
                let u = d.controls().unwrap();
                Tracker.step(j, &x, u, w, &(), &mut xn).unwrap();
                std::mem::swap(&mut x, &mut xn);
                per_step[j] = allocations() - before;
            }
            assert!(
                per_step[m_c + 1..].iter().all(|&a| a == 0),
                "{case}: allocations per step {per_step:?}"
            );
        }
    }
}
