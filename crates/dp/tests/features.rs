//! Behaviour of each engine feature: exogenous inputs, per-stage bounds, statuses, observers,
//! terminal handling, storage modes, signals, Bellman consistency and determinism.

use std::ops::ControlFlow;

use lifedrive_dp::{
    Axis, FinalConstraint, ForwardMode, Infeasibility, Model, NoTerminalCost, Problem, Progress,
    Settings, Solver, Status, Storage, TargetBox, TerminalCost, ValueTable,
};

/// `x' = x + u` with cost `w_k · |u| + 0.1 u²`, recording the input it saw.
struct Walk;

impl Model for Walk {
    type Input = f64;
    type StageData = f64;

    fn prepare(&self, _k: usize, u: &[f64], w: &f64, d: &mut f64) -> bool {
        *d = w * u[0].abs() + 0.1 * u[0] * u[0];
        true
    }

    fn step(
        &self,
        _k: usize,
        x: &[f64],
        u: &[f64],
        _w: &f64,
        d: &f64,
        xn: &mut [f64],
    ) -> Option<f64> {
        xn[0] = x[0] + u[0];
        Some(*d)
    }

    fn signal_names(&self) -> &[&str] {
        &["input", "stage"]
    }

    fn record(&self, k: usize, _x: &[f64], _u: &[f64], w: &f64, _d: &f64, s: &mut [f64]) {
        s[0] = *w;
        s[1] = k as f64;
    }
}

fn walk(n: usize) -> Problem {
    Problem::new(
        vec![Axis::uniform("x", 0.0, (n - 1) as f64, n).unwrap()],
        vec![Axis::uniform("u", -2.0, 2.0, 5).unwrap()],
    )
    .unwrap()
}

#[test]
fn stage_k_consumes_input_k() {
    let inputs: Vec<f64> = (0..6).map(|k| 1.0 + k as f64 * 0.5).collect();
    let mut solver = Solver::<Walk>::new(walk(11), 8).unwrap();
    // Reward reaching x = 10: the walk has to move, paying w_k per unit.
    let terminal = |x: &[f64]| 3.0 * (10.0 - x[0]);
    let mut sol = solver.solve(&Walk, &inputs, &terminal).unwrap();
    let t = sol.simulate(&[2.0], ForwardMode::ValueBased).unwrap();
    assert_eq!(t.status(), Status::Solved);
    assert_eq!(t.signal("input").unwrap(), inputs);
    assert_eq!(
        t.signal("stage").unwrap(),
        (0..6).map(f64::from).collect::<Vec<_>>()
    );
    // Movement is cheapest early (low w): the optimum moves at the first stages.
    let u = t.control_series("u").unwrap();
    assert_eq!(&u[..4], &[2.0, 2.0, 2.0, 2.0]);
    assert_eq!(t.state(6), Some(&[10.0][..]));
    assert!(t.signal("nothing").is_none());
    assert_eq!(t.state_names(), &["x".to_owned()]);
    assert_eq!(t.control_names(), &["u".to_owned()]);
}

/// A walk whose state grid moves up with the stage and whose control range is the input.
struct Moving;

impl Model for Moving {
    type Input = f64;
    type StageData = ();
    fn step(
        &self,
        _k: usize,
        x: &[f64],
        u: &[f64],
        _w: &f64,
        _d: &(),
        xn: &mut [f64],
    ) -> Option<f64> {
        xn[0] = x[0] + u[0];
        Some(u[0] * u[0])
    }
    fn state_bounds(&self, k: usize, lo: &mut [f64], hi: &mut [f64]) {
        lo[0] = k as f64;
        hi[0] = k as f64 + 4.0;
    }
    fn control_bounds(&self, _k: usize, w: &f64, lo: &mut [f64], hi: &mut [f64]) {
        lo[0] = 0.0;
        hi[0] = *w;
    }
}

/// [`Moving`] on 9 state nodes and 5 controls, rescaled per stage.
fn moving_problem() -> Problem {
    Problem::new(
        vec![Axis::uniform("x", 0.0, 4.0, 9).unwrap()],
        vec![Axis::uniform("u", 0.0, 1.0, 5).unwrap()],
    )
    .unwrap()
}

#[test]
fn per_stage_state_and_control_bounds() {
    let mut solver = Solver::<Moving>::new(moving_problem(), 4).unwrap();
    let inputs = [2.0, 1.0, 2.0, 0.0];
    let mut sol = solver.solve(&Moving, &inputs, &NoTerminalCost).unwrap();
    assert_eq!(
        sol.grid_points(3, 0).unwrap(),
        &[3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0, 6.5, 7.0]
    );
    // From x = 0 the walk must keep above the rising lower bound k; the last stage allows only
    // u = 0, so x_3 >= 4 is needed.
    let t = sol.simulate(&[0.0], ForwardMode::ValueBased).unwrap();
    assert_eq!(t.status(), Status::Solved);
    for (k, &w) in inputs.iter().enumerate() {
        assert!(
            t.state(k + 1).unwrap()[0] >= (k + 1) as f64 - 1e-12,
            "stage {k}"
        );
        assert!(t.control(k).unwrap()[0] <= w + 1e-12);
    }
    assert_eq!(t.control(3), Some(&[0.0][..]));
    // A total lift of at least 4 from x0 = 0, with |u| <= 2, 1, 2 on the first three stages.
    let total: f64 = (0..4).map(|k| t.control(k).unwrap()[0]).sum();
    assert!(total >= 4.0 - 1e-12);
    // The trajectory that rides the moving lower edge is flagged.
    assert!(t.edge_count() > 0);
}

#[test]
fn policy_values_follow_the_stage_control_grid() {
    let mut solver = Solver::<Moving>::new(moving_problem(), 4).unwrap();
    let inputs = [2.0, 1.0, 2.0, 0.0];
    let mut sol = solver.solve(&Moving, &inputs, &NoTerminalCost).unwrap();
    let mut u = [f64::NAN];
    for (k, &w) in inputs.iter().enumerate() {
        for node in 0..9 {
            // Index i of stage k's grid linspace(0, w, 5).
            if let Some(i) = sol.policy_values(k, node, &mut u).unwrap() {
                assert_eq!(u[0], w * i as f64 / 4.0, "stage {k} node {node}");
            }
        }
    }
    assert!(sol.policy_values(4, 0, &mut u).is_err());
    assert!(sol.policy_values(0, 0, &mut [0.0; 2]).is_err());
    // The forward pass still works after the control table moved.
    let t = sol.simulate(&[0.0], ForwardMode::ValueBased).unwrap();
    assert_eq!(t.status(), Status::Solved);
}

#[test]
fn observer_sees_every_stage_and_can_cancel() {
    let mut solver = Solver::<Walk>::new(walk(5), 10).unwrap();
    let inputs = [1.0; 10];
    let mut seen = Vec::new();
    let mut obs = |p: &Progress| {
        seen.push((p.stage, p.stages_done, p.horizon));
        ControlFlow::Continue(())
    };
    let sol = solver
        .solve_observed(&Walk, &inputs, &NoTerminalCost, &mut obs)
        .unwrap();
    assert_eq!(sol.report().evaluations, 10 * 5 * 5);
    assert_eq!(seen.len(), 10);
    assert_eq!(seen[0], (9, 1, 10));
    assert_eq!(seen[9], (0, 10, 10));

    let mut cancel = |p: &Progress| {
        if p.stage == 6 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    let mut sol = solver
        .solve_observed(&Walk, &inputs, &NoTerminalCost, &mut cancel)
        .unwrap();
    assert_eq!(sol.report().cancelled_at, Some(6));
    // What the cancelled solve did not reach is not handed out as if it were a result.
    assert!(sol.values(5).is_err());
    assert!(sol.policy(0, 0).is_err());
    assert!(sol.values(6).is_ok());
    let t = sol.simulate(&[1.0], ForwardMode::ValueBased).unwrap();
    assert_eq!(t.status(), Status::Cancelled { stage: 6 });
    let mut u = [0.0];
    assert_eq!(
        sol.first_control(&[1.0], &mut u).unwrap().status,
        Status::Cancelled { stage: 6 }
    );
}

/// A walk with one stage at which every control is forbidden above `x = limit`.
struct Gate {
    stage: usize,
    limit: f64,
}

impl Model for Gate {
    type Input = ();
    type StageData = ();
    fn step(
        &self,
        k: usize,
        x: &[f64],
        u: &[f64],
        _w: &(),
        _d: &(),
        xn: &mut [f64],
    ) -> Option<f64> {
        if k == self.stage && x[0] > self.limit {
            return None;
        }
        xn[0] = x[0] + u[0];
        Some(u[0].abs())
    }
}

#[test]
fn infeasibility_statuses() {
    let problem = Problem::new(
        vec![Axis::uniform("x", 0.0, 4.0, 5).unwrap()],
        vec![Axis::uniform("u", -1.0, 1.0, 3).unwrap()],
    )
    .unwrap();
    let mut solver = Solver::<Gate>::new(problem, 5).unwrap();
    // Every node forbidden at stage 3: the whole problem is dead from stage 3 on.
    let dead = Gate {
        stage: 3,
        limit: -1.0,
    };
    let mut sol = solver.solve(&dead, &[(); 5], &NoTerminalCost).unwrap();
    assert_eq!(sol.report().dead_stage, Some(3));
    let t = sol.simulate(&[2.0], ForwardMode::ValueBased).unwrap();
    assert_eq!(t.status(), Status::Infeasible { stage: 3 });
    assert_eq!(t.stages(), 0);
    assert_eq!(sol.values(0).unwrap(), &[f64::INFINITY; 5]);
    // Only high states forbidden at stage 1: x0 = 4 cannot get below 2 in one step.
    let gate = Gate {
        stage: 1,
        limit: 2.0,
    };
    let mut sol = solver.solve(&gate, &[(); 5], &NoTerminalCost).unwrap();
    assert_eq!(sol.report().dead_stage, None);
    let t = sol.simulate(&[4.0], ForwardMode::ValueBased).unwrap();
    assert_eq!(t.status(), Status::InitialStateInfeasible);
    let mut u = [0.0];
    let first = sol.first_control(&[4.0], &mut u).unwrap();
    assert_eq!(first.status, Status::InitialStateInfeasible);
    assert_eq!(first.control_index, None);
    // From 3 it works, stepping down first.
    let t = sol.simulate(&[3.0], ForwardMode::ValueBased).unwrap();
    assert_eq!(t.status(), Status::Solved);
    assert_eq!(t.control(0), Some(&[-1.0][..]));
    assert_eq!(t.total_cost(), 1.0);
}

#[test]
fn final_constraint_modes() {
    let target = TargetBox::new(vec![3.0], vec![4.0]);
    let cases = [
        (FinalConstraint::Hard(target.clone()), 3.0),
        (
            FinalConstraint::Penalty {
                target: target.clone(),
                weights: vec![0.5],
            },
            // Moving costs 1 per unit, missing costs 0.5 per unit: stay put at 0, pay 1.5.
            1.5,
        ),
        (FinalConstraint::LevelSet(target.clone()), 3.0),
    ];
    for (constraint, expected) in cases {
        let problem = Problem::new(
            vec![Axis::uniform("x", 0.0, 4.0, 5).unwrap()],
            vec![Axis::uniform("u", -1.0, 1.0, 3).unwrap()],
        )
        .unwrap()
        .with_final_constraint(constraint.clone())
        .unwrap();
        let mut solver = Solver::<Gate>::new(problem, 4).unwrap();
        let free = Gate {
            stage: 99,
            limit: 0.0,
        };
        let mut sol = solver.solve(&free, &[(); 4], &NoTerminalCost).unwrap();
        let t = sol.simulate(&[0.0], ForwardMode::ValueBased).unwrap();
        assert_eq!(t.status(), Status::Solved, "{constraint:?}");
        assert_eq!(t.total_cost(), expected, "{constraint:?}");
        assert_eq!(sol.value(0, &[0.0]).unwrap(), expected, "{constraint:?}");
        if let FinalConstraint::LevelSet(_) = constraint {
            assert_eq!(sol.level(4, &[2.0]).unwrap(), 1.0);
            // On the integer grid the best reachable level is 0 (x_4 = 3 or 4).
            assert_eq!(sol.level(0, &[0.0]).unwrap(), 0.0);
            assert_eq!(sol.levels(3).unwrap()[0], 2.0);
            assert_eq!(t.final_level(), 0.0);
        }
    }
    // Level set when the target cannot be reached: best effort and a clear status.
    let problem = Problem::new(
        vec![Axis::uniform("x", 0.0, 4.0, 5).unwrap()],
        vec![Axis::uniform("u", -1.0, 1.0, 3).unwrap()],
    )
    .unwrap()
    .with_final_constraint(FinalConstraint::LevelSet(target))
    .unwrap();
    let mut solver = Solver::<Gate>::new(problem, 2).unwrap();
    let free = Gate {
        stage: 99,
        limit: 0.0,
    };
    let mut sol = solver.solve(&free, &[(); 2], &NoTerminalCost).unwrap();
    assert_eq!(sol.report().level_set_empty_stage, None);
    let t = sol.simulate(&[0.0], ForwardMode::ValueBased).unwrap();
    assert_eq!(t.status(), Status::TargetMissed { level: 1.0 });
    assert_eq!(t.state(2), Some(&[2.0][..]));
    let mut u = [0.0];
    let first = sol.first_control(&[0.0], &mut u).unwrap();
    assert_eq!(first.status, Status::TargetMissed { level: 1.0 });
    assert_eq!(u, [1.0]);
}

#[test]
fn finite_penalty_mode_caps_the_cost_to_go() {
    let problem = Problem::new(
        vec![Axis::uniform("x", 0.0, 4.0, 5).unwrap()],
        vec![Axis::uniform("u", -1.0, 1.0, 3).unwrap()],
    )
    .unwrap()
    .with_final_constraint(FinalConstraint::Hard(TargetBox::new(vec![4.0], vec![4.0])))
    .unwrap()
    .with_settings(Settings {
        infeasibility: Infeasibility::Finite { penalty: 100.0 },
        ..Settings::default()
    })
    .unwrap();
    let mut solver = Solver::<Gate>::new(problem, 2).unwrap();
    let free = Gate {
        stage: 99,
        limit: 0.0,
    };
    let mut sol = solver.solve(&free, &[(); 2], &NoTerminalCost).unwrap();
    assert_eq!(sol.values(2).unwrap(), &[100.0, 100.0, 100.0, 100.0, 0.0]);
    assert_eq!(sol.values(0).unwrap(), &[100.0, 100.0, 2.0, 1.0, 0.0]);
    // Between an infeasible and a feasible node the finite penalty blends (the DPM bias).
    assert_eq!(sol.value(0, &[1.5]).unwrap(), 51.0);
    let t = sol.simulate(&[0.0], ForwardMode::ValueBased).unwrap();
    assert_eq!(t.status(), Status::InitialStateInfeasible);
}

#[test]
fn value_table_as_terminal_cost_reproduces_the_long_solve() {
    // Dynamic programming's principle of optimality, which a receding-horizon controller with an
    // offline terminal cost relies on: solving stages 0..j with V_j as terminal cost gives
    // exactly V_0 of the full solve.
    let problem = Problem::new(
        vec![Axis::uniform("x", 0.0, 3.0, 13).unwrap()],
        vec![Axis::uniform("u", -0.6, 0.6, 7).unwrap()],
    )
    .unwrap();
    let inputs: Vec<f64> = (0..12).map(|k| 1.0 + (k as f64 * 0.7).sin()).collect();
    let mut full = Solver::<Walk>::new(problem.clone(), 12).unwrap();
    let terminal = |x: &[f64]| 2.0 * (x[0] - 2.0).powi(2);
    let sol = full.solve(&Walk, &inputs, &terminal).unwrap();
    let v0 = sol.values(0).unwrap().to_vec();
    let table = sol.value_table(5).unwrap();
    assert_eq!(table.values(), sol.values(5).unwrap());
    assert_eq!(table.terminal_cost(&[10.0]), f64::INFINITY);
    assert!(table.terminal_cost(&[1.0, 2.0]).is_nan());
    // Into a reused table (filled from another stage first, then changed): the same table.
    let mut reused = ValueTable::default();
    assert!(reused.terminal_cost(&[1.0]).is_nan());
    sol.value_table_into(2, &mut reused).unwrap();
    reused.values_mut()[0] = -1.0;
    sol.value_table_into(5, &mut reused).unwrap();
    assert_eq!(reused, table);
    assert!(sol.value_table_into(13, &mut reused).is_err());
    assert_eq!(reused, table);
    // The weighted mean of two equal tables is the table; a changed value is used.
    reused
        .values_mut()
        .iter_mut()
        .for_each(|v| *v = 0.5 * *v + 0.5 * *v);
    assert_eq!(reused, table);
    reused.values_mut()[3] += 1.0;
    assert_eq!(
        reused.terminal_cost(&[0.75]),
        table.terminal_cost(&[0.75]) + 1.0
    );
    let mut short = Solver::<Walk>::new(problem, 12).unwrap();
    let sol = short.solve(&Walk, &inputs[..5], &table).unwrap();
    assert_eq!(sol.values(0).unwrap(), &v0[..]);
}

#[test]
fn first_control_matches_the_trajectory() {
    let mut solver = Solver::<Walk>::new(walk(9), 6).unwrap();
    let inputs = [0.5, 2.0, 0.3, 1.0, 1.0, 0.1];
    let terminal = |x: &[f64]| (x[0] - 6.0).abs() * 4.0;
    let mut sol = solver.solve(&Walk, &inputs, &terminal).unwrap();
    let mut u = [0.0];
    for x0 in [0.0, 1.5, 3.25, 8.0] {
        let t = sol.simulate(&[x0], ForwardMode::ValueBased).unwrap();
        let first = sol.first_control(&[x0], &mut u).unwrap();
        assert_eq!(first.status, Status::Solved);
        assert_eq!(Some(&u[..]), t.control(0));
        assert_eq!(first.control_index, t.control_index(0));
        assert_eq!(first.stage_cost, t.stage_costs()[0]);
        // On-grid moves from an on-grid start: the re-optimised value is the stored one and the
        // trajectory's cost (up to the order of summation).
        if x0.fract() == 0.0 {
            assert_eq!(first.cost_to_go, sol.value(0, &[x0]).unwrap());
            assert!((first.cost_to_go - t.total_cost()).abs() < 1e-12);
        }
        // Stopping after one stage gives the same first step; no terminal cost is added.
        let mut part = lifedrive_dp::Trajectory::new();
        sol.simulate_into(&[x0], ForwardMode::ValueBased, 1, &mut part)
            .unwrap();
        assert_eq!(part.stages(), 1);
        assert_eq!(part.control(0), t.control(0));
        assert_eq!(part.terminal_cost(), 0.0);
    }
}

/// Two continuous states, one categorical: a tank pair and a valve position.
struct Tanks;

impl Model for Tanks {
    type Input = f64;
    type StageData = ();
    fn step(
        &self,
        _k: usize,
        x: &[f64],
        u: &[f64],
        w: &f64,
        _d: &(),
        xn: &mut [f64],
    ) -> Option<f64> {
        let valve = u[1];
        xn[0] = 0.9 * x[0] + 0.3 * u[0] * valve;
        xn[1] = 0.9 * x[1] + 0.3 * u[0] * (1.0 - valve) - 0.05 * w;
        xn[2] = valve;
        let switch = if valve == x[2] { 0.0 } else { 0.2 };
        Some(u[0] * u[0] + (x[0] - 0.5).powi(2) + (x[1] - 0.4).powi(2) + switch)
    }
}

fn tanks(settings: Settings, constraint: FinalConstraint) -> Problem {
    Problem::new(
        vec![
            Axis::uniform("a", 0.0, 1.0, 15).unwrap(),
            Axis::grid("b", vec![0.0, 0.1, 0.25, 0.4, 0.6, 0.8, 1.0]).unwrap(),
            Axis::categorical("valve", vec![0.0, 1.0]).unwrap(),
        ],
        vec![
            Axis::uniform("q", 0.0, 1.0, 11).unwrap(),
            Axis::categorical("set", vec![0.0, 1.0]).unwrap(),
        ],
    )
    .unwrap()
    .with_final_constraint(constraint)
    .unwrap()
    .with_settings(settings)
    .unwrap()
}

#[test]
fn bellman_consistency_of_the_stored_cost_to_go() {
    let inputs: Vec<f64> = (0..5).map(|k| k as f64 * 0.2).collect();
    let mut solver =
        Solver::<Tanks>::new(tanks(Settings::default(), FinalConstraint::None), 5).unwrap();
    let terminal = |x: &[f64]| x[0] + x[1];
    let sol = solver.solve(&Tanks, &inputs, &terminal).unwrap();
    let nodes = 15 * 7 * 2;
    let mut x = [0.0; 3];
    let mut xn = [0.0; 3];
    let mut checked = 0;
    for (k, w) in inputs.iter().enumerate() {
        let v = sol.values(k).unwrap();
        for (node, &vk) in v.iter().enumerate().take(nodes) {
            sol.node_state(k, node, &mut x).unwrap();
            let mut best = f64::INFINITY;
            let mut arg = None;
            for c in 0..22 {
                let u = [(c % 11) as f64 / 10.0, (c / 11) as f64];
                let Some(cost) = Tanks.step(k, &x, &u, w, &(), &mut xn) else {
                    continue;
                };
                let next = if k == 4 {
                    let inside = sol.value(5, &xn).is_ok();
                    if inside { terminal(&xn) } else { f64::INFINITY }
                } else {
                    sol.value(k + 1, &xn).unwrap_or(f64::INFINITY)
                };
                if cost + next < best {
                    best = cost + next;
                    arg = Some(c);
                }
            }
            assert_eq!(vk, best, "stage {k} node {node}");
            assert_eq!(sol.policy(k, node).unwrap(), arg, "stage {k} node {node}");
            checked += 1;
        }
    }
    assert_eq!(checked, 5 * nodes);
}

#[test]
fn identical_bits_for_one_and_two_threads_and_both_storages() {
    let inputs: Vec<f64> = (0..8).map(|k| (k as f64).cos()).collect();
    let target = FinalConstraint::LevelSet(TargetBox::new(
        vec![0.3, 0.2, f64::NEG_INFINITY],
        vec![0.7, 0.6, f64::INFINITY],
    ));
    let run = |settings: Settings| {
        let mut solver = Solver::<Tanks>::new(tanks(settings, target.clone()), 8).unwrap();
        let mut sol = solver.solve(&Tanks, &inputs, &NoTerminalCost).unwrap();
        let v0 = sol.values(0).unwrap().to_vec();
        let l0 = sol.levels(0).unwrap().to_vec();
        let pol: Vec<Option<usize>> = (0..8)
            .flat_map(|k| (0..210).map(move |n| (k, n)))
            .map(|(k, n)| sol.policy(k, n).unwrap())
            .collect();
        let t = sol
            .simulate(&[0.1, 0.9, 1.0], ForwardMode::PolicyBased)
            .unwrap();
        (v0, l0, pol, t.total_cost().to_bits(), t.status())
    };
    let serial = run(Settings {
        threads: Some(1),
        ..Settings::default()
    });
    let parallel = run(Settings {
        threads: Some(2),
        parallel_min_evaluations: 0,
        parallel_min_controls: 0,
        chunk_nodes: 3,
        ..Settings::default()
    });
    let low = run(Settings {
        storage: Storage::PolicyOnly,
        threads: Some(2),
        parallel_min_evaluations: 0,
        ..Settings::default()
    });
    assert_eq!(serial, parallel);
    assert_eq!(serial, low);
    // A real problem, not a trivially infeasible one (the off-grid policy-based pass may
    // just miss the target: nearest-node controls).
    assert!(serial.0.iter().filter(|v| v.is_finite()).count() > 100);
    assert!(matches!(
        serial.4,
        Status::Solved | Status::TargetMissed { .. }
    ));
}

/// No state at all: a pure per-stage minimisation.
struct Stateless;

impl Model for Stateless {
    type Input = f64;
    type StageData = ();
    fn step(
        &self,
        _k: usize,
        _x: &[f64],
        u: &[f64],
        w: &f64,
        _d: &(),
        _xn: &mut [f64],
    ) -> Option<f64> {
        Some((u[0] - w).powi(2))
    }
}

#[test]
fn no_state_axes_is_a_per_stage_argmin() {
    let problem = Problem::new(vec![], vec![Axis::uniform("u", 0.0, 1.0, 11).unwrap()]).unwrap();
    assert_eq!(problem.state_nodes(), 1);
    let mut solver = Solver::<Stateless>::new(problem, 4).unwrap();
    let inputs = [0.12, 0.88, 0.5, 0.31];
    let mut sol = solver.solve(&Stateless, &inputs, &NoTerminalCost).unwrap();
    let t = sol.simulate(&[], ForwardMode::PolicyBased).unwrap();
    assert_eq!(t.status(), Status::Solved);
    let u = t.control_series("u").unwrap();
    assert_eq!(u, vec![0.1, 0.9, 0.5, 0.3]);
    // A zero-dimensional state exists at every stage; past the end there is none.
    assert_eq!(t.state(4), Some(&[][..]));
    assert_eq!(t.state(5), None);
    assert_eq!(t.control(4), None);
}

#[test]
fn memory_is_reported_and_the_policy_is_compact() {
    let problem = walk(11);
    assert_eq!(problem.policy_index_bytes(), 1);
    let est = problem.memory_estimate(100);
    assert_eq!(est.value_bytes, 101 * 11 * 8);
    assert_eq!(est.policy_bytes, 100 * 11);
    let mut solver = Solver::<Walk>::new(problem, 100).unwrap();
    let sol = solver.solve(&Walk, &[1.0; 100], &NoTerminalCost).unwrap();
    let reported = sol.report().memory_bytes;
    assert!(reported >= est.value_bytes + est.policy_bytes, "{reported}");
    assert!(reported < est.total_bytes * 2, "{reported} vs {est:?}");
    let wide = Problem::new(
        vec![Axis::uniform("x", 0.0, 1.0, 2).unwrap()],
        vec![Axis::uniform("u", 0.0, 1.0, 300).unwrap()],
    )
    .unwrap();
    assert_eq!(wide.policy_index_bytes(), 2);
}

#[test]
fn restarting_mid_horizon_continues_the_same_trajectory() {
    let mut solver = Solver::<Walk>::new(walk(9), 6).unwrap();
    let inputs = [0.5, 2.0, 0.3, 1.0, 1.0, 0.1];
    let terminal = |x: &[f64]| (x[0] - 6.0).abs() * 4.0;
    let mut sol = solver.solve(&Walk, &inputs, &terminal).unwrap();
    let full = sol.simulate(&[1.0], ForwardMode::ValueBased).unwrap();
    let mut rest = lifedrive_dp::Trajectory::new();
    sol.simulate_from(
        3,
        full.state(3).unwrap(),
        ForwardMode::ValueBased,
        usize::MAX,
        &mut rest,
    )
    .unwrap();
    assert_eq!(rest.first_stage(), 3);
    assert_eq!(rest.stages(), 3);
    assert_eq!(rest.status(), Status::Solved);
    for i in 0..3 {
        assert_eq!(rest.control(i), full.control(3 + i));
        assert_eq!(rest.state(i + 1), full.state(4 + i));
    }
    assert_eq!(rest.signal("stage").unwrap(), vec![3.0, 4.0, 5.0]);
    assert_eq!(rest.terminal_cost(), full.terminal_cost());
    // At the final stage there is nothing left but the terminal cost.
    sol.simulate_from(6, &[2.0], ForwardMode::PolicyBased, 5, &mut rest)
        .unwrap();
    assert_eq!(rest.stages(), 0);
    assert_eq!(rest.terminal_cost(), 16.0);
    assert!(
        sol.simulate_from(7, &[2.0], ForwardMode::PolicyBased, 5, &mut rest)
            .is_err()
    );
}

#[test]
fn skipping_stage_zero_on_the_grid_changes_nothing_from_the_initial_state() {
    let inputs: Vec<f64> = (0..6).map(|k| 0.2 + k as f64 * 0.1).collect();
    let run = |stage_zero_on_grid: bool| {
        let settings = Settings {
            stage_zero_on_grid,
            ..Settings::default()
        };
        let mut solver = Solver::<Tanks>::new(tanks(settings, FinalConstraint::None), 6).unwrap();
        let terminal = |x: &[f64]| x[0] + 2.0 * x[1];
        let mut sol = solver.solve(&Tanks, &inputs, &terminal).unwrap();
        let evaluations = sol.report().evaluations;
        let stored = sol.values(0).is_ok();
        let mut u = [0.0; 2];
        let first = sol.first_control(&[0.33, 0.7, 1.0], &mut u).unwrap();
        let value = sol
            .simulate(&[0.33, 0.7, 1.0], ForwardMode::ValueBased)
            .unwrap();
        let policy = sol
            .simulate(&[0.4, 0.25, 0.0], ForwardMode::PolicyBased)
            .unwrap();
        (evaluations, stored, first, u, value, policy.status())
    };
    let grid = run(true);
    let skip = run(false);
    assert!(grid.1);
    assert!(!skip.1);
    // Stage 0 on the grid is one sixth of the work here.
    assert_eq!(skip.0 * 6, grid.0 * 5);
    assert_eq!(grid.2, skip.2);
    assert_eq!(grid.3, skip.3);
    assert_eq!(grid.4, skip.4);
    assert_eq!(skip.5, Status::Solved);
}

#[test]
fn interpolated_policy_is_the_policy_on_nodes_and_blends_between_them() {
    let mut solver = Solver::<Walk>::new(walk(11), 6).unwrap();
    let inputs = [1.0, 0.5, 2.0, 1.0, 0.5, 1.0];
    let reward = |x: &[f64]| -10.0 * x[0];
    let mut sol = solver.solve(&Walk, &inputs, &reward).unwrap();
    // On the nodes (integer states and controls) it is the stored policy.
    let a = sol.simulate(&[3.0], ForwardMode::PolicyBased).unwrap();
    let b = sol
        .simulate(&[3.0], ForwardMode::InterpolatedPolicy)
        .unwrap();
    assert_eq!(a.status(), Status::Solved);
    assert_eq!(b.status(), Status::Solved);
    for k in 0..6 {
        assert_eq!(a.control(k), b.control(k), "stage {k}");
        assert_eq!(b.control_index(k), None);
    }
    assert_eq!(a.total_cost(), b.total_cost());
    // Between nodes 3 and 4 the first control is the weighted mean of theirs.
    let (mut u3, mut u4) = ([0.0], [0.0]);
    sol.policy_values(0, 3, &mut u3).unwrap().unwrap();
    sol.policy_values(0, 4, &mut u4).unwrap().unwrap();
    let c = sol
        .simulate(&[3.25], ForwardMode::InterpolatedPolicy)
        .unwrap();
    assert!((c.control(0).unwrap()[0] - (0.75 * u3[0] + 0.25 * u4[0])).abs() < 1e-12);
}
