//! The optimality properties of issue 5: perfect preview with a horizon reaching the end equals
//! the DP optimum exactly; no closed loop beats the DP optimum; and the classes of problems on
//! which a longer horizon provably never does worse (with a counterexample outside them).

mod common;

use common::{Step, Table, Tracker, serial, tracker_problem};
use lifedrive_mpc::dp::{ForwardMode, NoTerminalCost, Solver, Status, Storage, Trajectory};
use lifedrive_mpc::{
    ClosedLoop, DecayTable, DecayingRequest, Field, Fixed, HoldLast, Mpc, MpcSettings, PerEndStep,
    PerfectPreview, PlanFollowing, Predictor, RunStatus, StepStatus,
};
use proptest::prelude::*;

/// The offline optimum of the tracker over `inputs` with terminal cost `2 p²`.
fn tracker_optimum(inputs: &[f64], x0: &[f64]) -> Trajectory {
    let mut solver =
        Solver::<Tracker>::new(tracker_problem(serial(Storage::Full)), inputs.len()).unwrap();
    let terminal = |x: &[f64]| 2.0 * x[0] * x[0];
    let mut solution = solver.solve(&Tracker, inputs, &terminal).unwrap();
    solution.simulate(x0, ForwardMode::ValueBased).unwrap()
}

fn assert_same_trajectory(closed: &ClosedLoop, dp: &Trajectory) {
    assert_eq!(closed.status(), RunStatus::Completed);
    assert_eq!(closed.steps(), dp.stages());
    for j in 0..=dp.stages() {
        assert_eq!(closed.state(j), dp.state(j), "state {j}");
    }
    for j in 0..dp.stages() {
        assert_eq!(closed.control(j), dp.control(j), "control {j}");
    }
    assert_eq!(closed.stage_costs(), dp.stage_costs());
    assert_eq!(closed.terminal_cost(), dp.terminal_cost());
    assert_eq!(closed.total_cost(), dp.total_cost());
}

proptest! {
    /// Perfect preview and `m_p >= N`: the closed loop is the DP optimum, state for state and
    /// bit for bit, on an interpolated two-state grid, for every `m_c` and both storage modes.
    #[test]
    fn perfect_preview_to_the_end_is_the_dp_optimum(
        inputs in prop::collection::vec(-1.0f64..1.0, 1..7),
        p0 in -0.5f64..0.5,
        v0 in -0.5f64..0.5,
        extra in 0usize..3,
        m_c_pick in 0usize..8,
        policy_only in any::<bool>(),
        reoptimised in any::<bool>(),
    ) {
        let x0 = [p0, v0];
        let dp = tracker_optimum(&inputs, &x0);
        prop_assume!(dp.status() == Status::Solved);
        let m_p = inputs.len() + extra;
        let (storage, m_c) = if policy_only {
            (Storage::PolicyOnly, 1)
        } else {
            (Storage::Full, 1 + m_c_pick % m_p)
        };
        let settings = MpcSettings {
            plan_following: if reoptimised { PlanFollowing::Reoptimised } else { PlanFollowing::Stored },
            ..MpcSettings::new(m_p, m_c)
        };
        let mut mpc = Mpc::new(tracker_problem(serial(storage)), settings).unwrap();
        let terminal = Fixed(|x: &[f64]| 2.0 * x[0] * x[0]);
        let closed = mpc
            .run(&Tracker, &inputs, &x0, &mut PerfectPreview)
            .terminal(&terminal)
            .execute()
            .unwrap();
        assert_same_trajectory(&closed, &dp);
        prop_assert_eq!(closed.fallbacks(), 0);
        prop_assert_eq!(closed.signal("error").unwrap(), dp.signal("error").unwrap());
    }

    /// No closed loop costs less than the optimum over all control sequences on the same plant,
    /// whatever the predictor and horizons; with perfect preview to the end it is that optimum.
    #[test]
    fn closed_loop_never_beats_the_optimum(
        seed in any::<u64>(),
        n in 1usize..6,
        nx in 1usize..4,
        nu in 1usize..4,
        m_p in 1usize..7,
        m_c_pick in 0usize..6,
        which in 0usize..4,
        x0_pick in 0usize..3,
    ) {
        let table = Table::random(seed, n, nx, nu, 0.2, false);
        let inputs = table.inputs(seed);
        let x0 = x0_pick % nx;
        let optimum = table.enumerate(x0, &inputs);
        let m_c = 1 + m_c_pick % m_p;
        let mut mpc = Mpc::new(table.problem(serial(Storage::Full)), MpcSettings::new(m_p, m_c)).unwrap();
        let mut decay = DecayingRequest::new(
            Field::new(|s: &Step| s.w, |s: &mut Step, w| s.w = w),
            DecayTable { thresholds: vec![2.0], time_constants_s: vec![0.5, 2.0], ..DecayTable::paper() },
            1.0,
        ).unwrap();
        // A causal predictor that also gets the time wrong: it believes the future repeats the
        // current step.
        let mut stale = |j: usize, known: &[Step], out: &mut [Step]| {
            for (i, o) in out.iter_mut().enumerate() {
                // The current step is the last one a causal predictor sees.
                *o = Step { k: j, w: known[known.len() - 1].w + i as f64 };
            }
        };
        let predictor: &mut dyn Predictor<Step> = match which {
            0 => &mut PerfectPreview,
            1 => &mut HoldLast,
            2 => &mut decay,
            _ => &mut stale,
        };
        let closed = mpc.run(&table, &inputs, &[x0 as f64], predictor).execute().unwrap();
        if closed.status() == RunStatus::Completed {
            let optimum = optimum.expect("a completed closed loop is a feasible sequence");
            prop_assert!(closed.total_cost() >= optimum, "{} < {}", closed.total_cost(), optimum);
        }
        if which == 0 && m_p >= n && let Some(optimum) = optimum {
            prop_assert_eq!(closed.status(), RunStatus::Completed);
            prop_assert_eq!(closed.total_cost(), optimum);
            prop_assert_eq!(closed.fallbacks(), 0);
        }
    }

    /// Class 2: stage costs and feasibility independent of the state (every transition on the
    /// grid), zero terminal cost. Every horizon's first control is the per-stage optimum, so all
    /// horizons give the same closed loop, which is the optimum: a longer horizon is never worse.
    #[test]
    fn state_free_problems_are_horizon_independent(
        seed in any::<u64>(),
        n in 1usize..7,
        nx in 1usize..4,
        nu in 1usize..4,
        x0_pick in 0usize..3,
    ) {
        let table = Table::random(seed, n, nx, nu, 0.0, true);
        let inputs = table.inputs(seed);
        let x0 = [(x0_pick % nx) as f64];
        let optimum = table.enumerate(x0_pick % nx, &inputs).unwrap();
        let mut first: Option<ClosedLoop> = None;
        for m_p in 1..=n + 1 {
            let mut mpc = Mpc::new(table.problem(serial(Storage::PolicyOnly)), MpcSettings::new(m_p, 1)).unwrap();
            let closed = mpc.run(&table, &inputs, &x0, &mut PerfectPreview).execute().unwrap();
            prop_assert_eq!(closed.status(), RunStatus::Completed);
            prop_assert_eq!(closed.total_cost(), optimum, "m_p = {}", m_p);
            if let Some(f) = &first {
                prop_assert_eq!(closed.control_series("u"), f.control_series("u"));
            } else {
                first = Some(closed);
            }
        }
    }

    /// Class 3: every horizon ends on the exact offline cost-to-go of its end step. Then every
    /// horizon length gives the DP optimum exactly (on random categorical problems with
    /// infeasible transitions, and on the interpolated tracker).
    #[test]
    fn exact_terminal_costs_make_every_horizon_optimal(
        seed in any::<u64>(),
        n in 1usize..6,
        nx in 1usize..4,
        nu in 1usize..4,
        x0_pick in 0usize..3,
        tracker_inputs in prop::collection::vec(-1.0f64..1.0, 1..6),
    ) {
        let table = Table::random(seed, n, nx, nu, 0.2, false);
        let inputs = table.inputs(seed);
        let x0 = [(x0_pick % nx) as f64];
        let mut solver = Solver::<Table>::new(table.problem(serial(Storage::Full)), n).unwrap();
        let mut solution = solver.solve(&table, &inputs, &NoTerminalCost).unwrap();
        let dp = solution.simulate(&x0, ForwardMode::ValueBased).unwrap();
        let tables = PerEndStep((0..=n).map(|e| solution.value_table(e).unwrap()).collect());
        if dp.status() == Status::Solved {
            prop_assert_eq!(Some(dp.total_cost()), table.enumerate(x0_pick % nx, &inputs));
            for m_p in 1..=n {
                let mut mpc = Mpc::new(table.problem(serial(Storage::Full)), MpcSettings::new(m_p, 1)).unwrap();
                let closed = mpc
                    .run(&table, &inputs, &x0, &mut PerfectPreview)
                    .terminal(&tables)
                    .execute()
                    .unwrap();
                assert_same_trajectory(&closed, &dp);
            }
        }

        // The tracker, with interpolated cost-to-go tables as terminal costs.
        let n = tracker_inputs.len();
        let x0 = [0.3, -0.2];
        let mut solver = Solver::<Tracker>::new(tracker_problem(serial(Storage::Full)), n).unwrap();
        let mut solution = solver.solve(&Tracker, &tracker_inputs, &NoTerminalCost).unwrap();
        let dp = solution.simulate(&x0, ForwardMode::ValueBased).unwrap();
        prop_assert_eq!(dp.status(), Status::Solved);
        let tables = PerEndStep((0..=n).map(|e| solution.value_table(e).unwrap()).collect());
        for m_p in 1..=n {
            let mut mpc = Mpc::new(tracker_problem(serial(Storage::PolicyOnly)), MpcSettings::new(m_p, 1)).unwrap();
            let closed = mpc
                .run(&Tracker, &tracker_inputs, &x0, &mut PerfectPreview)
                .terminal(&tables)
                .execute()
                .unwrap();
            assert_same_trajectory(&closed, &dp);
        }
    }
}

/// Outside those classes a longer horizon can do worse: two modes, a switching cost of 3, and
/// per-step mode costs; from mode 0, `m_p = 1` costs 15 and `m_p = 2` costs 18 (the optimum,
/// reached by `m_p = 5`, is 15).
#[test]
fn longer_horizon_can_be_worse_in_general() {
    let mode_cost = [[2.0, 5.0], [4.0, 4.0], [5.0, 0.0], [3.0, 5.0], [4.0, 1.0]];
    let n = mode_cost.len();
    let mut next = Vec::new();
    let mut cost = Vec::new();
    for a in &mode_cost {
        for x in 0..2 {
            for (u, &mode) in a.iter().enumerate() {
                next.push(Some(u));
                cost.push(mode + if u == x { 0.0 } else { 3.0 });
            }
        }
    }
    let table = Table {
        n,
        nx: 2,
        nu: 2,
        next,
        cost,
        w_weight: 0.0,
    };
    let inputs: Vec<Step> = (0..n).map(|k| Step { k, w: 0.0 }).collect();
    let cost_with = |m_p: usize| {
        let mut mpc = Mpc::new(
            table.problem(serial(Storage::Full)),
            MpcSettings::new(m_p, 1),
        )
        .unwrap();
        let closed = mpc
            .run(&table, &inputs, &[0.0], &mut PerfectPreview)
            .execute()
            .unwrap();
        assert_eq!(closed.status(), RunStatus::Completed);
        closed.total_cost()
    };
    assert_eq!(table.enumerate(0, &inputs), Some(15.0));
    assert_eq!(cost_with(1), 15.0);
    assert_eq!(cost_with(2), 18.0);
    assert_eq!(cost_with(5), 15.0);
}

/// `m_c > 1` applies the plan of each solve: statuses and horizons follow the schedule, the
/// horizon shrinking at the end of the run.
#[test]
fn control_horizon_schedule() {
    let inputs: Vec<f64> = (0..10).map(|k| (k as f64 * 0.7).sin()).collect();
    let mut mpc = Mpc::new(
        tracker_problem(serial(Storage::Full)),
        MpcSettings::new(4, 3),
    )
    .unwrap();
    let closed = mpc
        .run(&Tracker, &inputs, &[0.2, 0.1], &mut HoldLast)
        .execute()
        .unwrap();
    assert_eq!(closed.status(), RunStatus::Completed);
    assert_eq!(closed.horizons(), &[4, 0, 0, 4, 0, 0, 4, 0, 0, 1]);
    let planned = |offset| StepStatus::Planned { offset };
    assert_eq!(
        closed.step_statuses(),
        &[
            StepStatus::Solved,
            planned(1),
            planned(2),
            StepStatus::Solved,
            planned(1),
            planned(2),
            StepStatus::Solved,
            planned(1),
            planned(2),
            StepStatus::Solved,
        ]
    );
    assert_eq!(closed.timing().solves, 4);
    // Evaluations: every node and control at every stage of every horizon (nothing infeasible
    // on this grid's control table, but next states off the grid still count as evaluations).
    assert_eq!(closed.evaluations(), 121 * 9 * (4 + 4 + 4 + 1));

    // A policy-based plan works in low-memory storage and keeps the same schedule.
    let settings = MpcSettings {
        plan_mode: ForwardMode::PolicyBased,
        ..MpcSettings::new(4, 3)
    };
    let mut mpc = Mpc::new(tracker_problem(serial(Storage::PolicyOnly)), settings).unwrap();
    let policy = mpc
        .run(&Tracker, &inputs, &[0.2, 0.1], &mut HoldLast)
        .execute()
        .unwrap();
    assert_eq!(policy.status(), RunStatus::Completed);
    assert_eq!(policy.horizons(), closed.horizons());
    assert_eq!(policy.step_statuses(), closed.step_statuses());
}

/// With `m_c = 1` the horizon is `min(m_p, N - j)`: the end-of-cycle policy.
#[test]
fn horizon_shrinks_at_the_end_of_the_run() {
    let inputs = [0.1, -0.3, 0.5, 0.0, 0.2, 0.9, -0.4];
    let mut mpc = Mpc::new(
        tracker_problem(serial(Storage::PolicyOnly)),
        MpcSettings::new(3, 1),
    )
    .unwrap();
    let closed = mpc
        .run(&Tracker, &inputs, &[0.0, 0.0], &mut HoldLast)
        .execute()
        .unwrap();
    assert_eq!(closed.horizons(), &[3, 3, 3, 3, 3, 2, 1]);
    assert!(
        closed
            .step_statuses()
            .iter()
            .all(|s| *s == StepStatus::Solved)
    );
    assert_eq!(closed.evaluations(), 121 * 9 * 18);
}

/// Why "never below the DP optimum" is tested on exact problems only: on an interpolated grid
/// the DP's trajectory is itself only near-optimal (its cost-to-go is interpolated between
/// nodes), and a greedy closed loop can come out cheaper. On the tracker, from rest, with
/// requests (-2, 0, 0), `m_p = 1` costs 0.41656 against the DP's 0.432285 (3.6 % less).
#[test]
fn interpolated_dp_is_not_a_lower_bound() {
    let inputs = [-2.0, 0.0, 0.0];
    let x0 = [0.0, 0.0];
    let mut solver = Solver::<Tracker>::new(tracker_problem(serial(Storage::Full)), 3).unwrap();
    let dp = solver
        .solve(&Tracker, &inputs, &NoTerminalCost)
        .unwrap()
        .simulate(&x0, ForwardMode::ValueBased)
        .unwrap();
    let mut mpc = Mpc::new(
        tracker_problem(serial(Storage::PolicyOnly)),
        MpcSettings::new(1, 1),
    )
    .unwrap();
    let closed = mpc
        .run(&Tracker, &inputs, &x0, &mut HoldLast)
        .execute()
        .unwrap();
    assert_eq!(closed.status(), RunStatus::Completed);
    assert!(
        (dp.total_cost() - 0.432285).abs() < 1e-9,
        "{}",
        dp.total_cost()
    );
    assert!(
        (closed.total_cost() - 0.41656).abs() < 1e-9,
        "{}",
        closed.total_cost()
    );
}
