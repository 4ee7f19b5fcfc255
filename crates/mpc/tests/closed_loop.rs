//! Closed-loop behaviour: fallbacks and their statuses, stops, cancellation, the causality
//! contract of predictors, a plant that differs from the model, timing and result reuse.

mod common;

use std::ops::ControlFlow;

use common::{Tracker, serial, tracker_problem};
use lifedrive_mpc::dp::{Axis, FinalConstraint, Model, Problem, Status, Storage, TargetBox};
use lifedrive_mpc::{
    ClosedLoop, DecayingRequest, Fallback, FallbackReason, HoldLast, Mpc, MpcSettings,
    PerfectPreview, Plant, Predictor, RunStatus, Scalar, StepProgress, StepStatus,
};

/// `x' = x + u` on `x` in [0, 10] (11 points), `u` in {-1, 0, 1}; the cost pulls towards 10, so
/// even the greedy one-step control climbs.
struct Climb;

impl Model for Climb {
    type Input = ();
    type StageData = ();
    fn step(
        &self,
        _k: usize,
        x: &[f64],
        u: &[f64],
        _w: &(),
        _d: &(),
        xn: &mut [f64],
    ) -> Option<f64> {
        xn[0] = x[0] + u[0];
        Some(0.01 * (xn[0] - 10.0).powi(2) + 0.001 * u[0] * u[0])
    }
}

fn climb_problem(constraint: FinalConstraint) -> Problem {
    Problem::new(
        vec![Axis::uniform("x", 0.0, 10.0, 11).unwrap()],
        vec![Axis::uniform("u", -1.0, 1.0, 3).unwrap()],
    )
    .unwrap()
    .with_settings(serial(Storage::Full))
    .unwrap()
    .with_final_constraint(constraint)
    .unwrap()
}

fn target() -> TargetBox {
    TargetBox::new(vec![9.0], vec![10.0])
}

#[test]
fn unreachable_hard_target_falls_back_until_reachable() {
    let mut mpc = Mpc::new(
        climb_problem(FinalConstraint::Hard(target())),
        MpcSettings::new(3, 1),
    )
    .unwrap();
    let inputs = [(); 12];
    let closed = mpc
        .run(&Climb, &inputs, &[0.0], &mut HoldLast)
        .execute()
        .unwrap();
    assert_eq!(closed.status(), RunStatus::Completed);
    let infeasible = StepStatus::Fallback {
        reason: FallbackReason::Horizon(Status::InitialStateInfeasible),
    };
    assert_eq!(&closed.step_statuses()[..6], &[infeasible; 6]);
    assert_eq!(closed.step_statuses()[6], StepStatus::Solved);
    assert_eq!(closed.fallbacks(), 6);
    assert_eq!(&closed.horizons()[..7], &[1, 1, 1, 1, 1, 1, 3]);
    // The fallback is the greedy feasible step: it climbs.
    assert_eq!(
        closed.state_series("x").unwrap()[..8],
        [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
    );
    assert!(closed.state(12).unwrap()[0] >= 9.0);
}

#[test]
fn unreachable_level_set_target_takes_the_closest_approach() {
    let mut mpc = Mpc::new(
        climb_problem(FinalConstraint::LevelSet(target())),
        MpcSettings::new(3, 1),
    )
    .unwrap();
    let inputs = [(); 9];
    let closed = mpc
        .run(&Climb, &inputs, &[0.0], &mut HoldLast)
        .execute()
        .unwrap();
    assert_eq!(closed.status(), RunStatus::Completed);
    for (j, s) in closed.step_statuses()[..6].iter().enumerate() {
        // From x = j, three steps up reach j + 3, which misses 9 by 6 - j.
        assert_eq!(
            *s,
            StepStatus::TargetMissed {
                level: (6 - j) as f64
            },
            "step {j}"
        );
    }
    assert_eq!(closed.step_statuses()[6], StepStatus::Solved);
    assert_eq!(closed.fallbacks(), 0);
    assert_eq!(closed.control_series("u").unwrap()[..6], [1.0; 6]);

    // With m_c = 2 every solve reports the miss, and the plan's second control follows.
    let mut mpc = Mpc::new(
        climb_problem(FinalConstraint::LevelSet(target())),
        MpcSettings::new(3, 2),
    )
    .unwrap();
    let closed = mpc
        .run(&Climb, &inputs, &[0.0], &mut HoldLast)
        .execute()
        .unwrap();
    let missed = |level: f64| StepStatus::TargetMissed { level };
    let planned = StepStatus::Planned { offset: 1 };
    assert_eq!(
        &closed.step_statuses()[..6],
        &[
            missed(6.0),
            planned,
            missed(4.0),
            planned,
            missed(2.0),
            planned
        ]
    );
    assert_eq!(closed.control_series("u").unwrap()[..6], [1.0; 6]);
}

/// `x' = x + u` on [-3, 3] (13 points), `u` in [-1, 1] (5 points), feasible only if `u <= w`;
/// the cost pulls towards 2.
struct Capped;

impl Model for Capped {
    type Input = f64;
    type StageData = ();
    fn prepare(&self, _k: usize, u: &[f64], w: &f64, _d: &mut ()) -> bool {
        u[0] <= *w
    }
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
        Some((xn[0] - 2.0).powi(2))
    }
}

fn capped(settings: MpcSettings) -> Mpc<Capped> {
    let problem = Problem::new(
        vec![Axis::uniform("x", -3.0, 3.0, 13).unwrap()],
        vec![Axis::uniform("u", -1.0, 1.0, 5).unwrap()],
    )
    .unwrap()
    .with_settings(serial(Storage::Full))
    .unwrap();
    Mpc::new(problem, settings).unwrap()
}

#[test]
fn plant_rejection_falls_back_with_the_true_input() {
    let mut mpc = capped(MpcSettings::new(3, 1));
    // A predictor that is wrong about the present: it sees a request one higher than measured.
    let mut liar = |_j: usize, known: &[f64], out: &mut [f64]| {
        let w = known.last().copied().unwrap_or(0.0);
        out.fill(w + 1.0);
    };
    let inputs = [0.0; 4];
    let closed = mpc
        .run(&Capped, &inputs, &[0.0], &mut liar)
        .execute()
        .unwrap();
    assert_eq!(closed.status(), RunStatus::Completed);
    let rejected = StepStatus::Fallback {
        reason: FallbackReason::PlantRejected,
    };
    assert_eq!(closed.step_statuses(), &[rejected; 4]);
    assert_eq!(closed.control_series("u").unwrap(), vec![0.0; 4]);
    assert_eq!(closed.fallbacks(), 4);
}

#[test]
fn rejected_plan_entry_is_dropped() {
    let mut mpc = capped(MpcSettings::new(3, 2));
    // Holding the first request (1) predicts that climbing stays allowed; at step 1 it is not.
    let inputs = [1.0, 0.0, 0.0, 0.0];
    let closed = mpc
        .run(&Capped, &inputs, &[0.0], &mut HoldLast)
        .execute()
        .unwrap();
    assert_eq!(closed.status(), RunStatus::Completed);
    assert_eq!(
        closed.step_statuses(),
        &[
            StepStatus::Solved,
            StepStatus::Fallback {
                reason: FallbackReason::PlantRejected
            },
            StepStatus::Solved,
            StepStatus::Planned { offset: 1 },
        ]
    );
    assert_eq!(closed.horizons(), &[3, 1, 2, 0]);
    assert_eq!(
        closed.control_series("u").unwrap(),
        vec![1.0, 0.0, 0.0, 0.0]
    );
}

#[test]
fn no_feasible_control_stops_at_the_step() {
    // At step 3 no control is feasible for any state.
    let inputs = [1.0, 1.0, 1.0, -5.0, 1.0];
    let mut mpc = capped(MpcSettings::new(3, 1));
    let closed = mpc
        .run(&Capped, &inputs, &[0.0], &mut PerfectPreview)
        .execute()
        .unwrap();
    assert_eq!(closed.status(), RunStatus::NoFeasibleControl { step: 3 });
    assert_eq!(closed.steps(), 3);
    let dead = |stage| StepStatus::Fallback {
        reason: FallbackReason::Horizon(Status::Infeasible { stage }),
    };
    assert_eq!(
        closed.step_statuses(),
        &[StepStatus::Solved, dead(2), dead(1)]
    );
    assert_eq!(closed.terminal_cost(), 0.0);
    assert_eq!(closed.state_series("x").unwrap().len(), 4);

    let mut stop = capped(MpcSettings {
        fallback: Fallback::Stop,
        ..MpcSettings::new(3, 1)
    });
    let closed = stop
        .run(&Capped, &inputs, &[0.0], &mut PerfectPreview)
        .execute()
        .unwrap();
    assert_eq!(closed.status(), RunStatus::NoFeasibleControl { step: 1 });
    assert_eq!(closed.steps(), 1);
}

/// The tracker plus a disturbance the model does not know, and a jump off the grid at `jump`.
struct Disturbed {
    jump: Option<usize>,
    push: f64,
}

impl Plant<f64> for Disturbed {
    fn signal_names(&self) -> &[&str] {
        &["disturbance", "w"]
    }
    fn apply(
        &mut self,
        j: usize,
        x: &[f64],
        u: &[f64],
        w: &f64,
        xn: &mut [f64],
        s: &mut [f64],
    ) -> Option<f64> {
        let c = Tracker.step(j, x, u, w, &(), xn)?;
        xn[1] += self.push;
        if self.jump == Some(j) {
            xn[0] = 5.0;
        }
        s[0] = self.push;
        s[1] = *w;
        Some(c)
    }
}

#[test]
fn the_state_carried_is_the_plants() {
    let inputs = [0.3, -0.2, 0.1, 0.4, 0.0];
    let mut mpc = Mpc::new(
        tracker_problem(serial(Storage::PolicyOnly)),
        MpcSettings::new(3, 1),
    )
    .unwrap();
    let mut plant = Disturbed {
        jump: None,
        push: 0.05,
    };
    let closed = mpc
        .run(&Tracker, &inputs, &[0.1, 0.0], &mut HoldLast)
        .plant(&mut plant)
        .execute()
        .unwrap();
    assert_eq!(closed.status(), RunStatus::Completed);
    for (j, w) in inputs.iter().enumerate() {
        let (x, u) = (closed.state(j).unwrap(), closed.control(j).unwrap()[0]);
        let next = [x[0] + 0.5 * x[1], 0.8 * x[1] + u + 0.1 * w + 0.05];
        assert_eq!(closed.state(j + 1), Some(&next[..]), "step {j}");
    }
    assert_eq!(closed.signal_names(), ["disturbance", "w"]);
    assert_eq!(closed.signal("w").unwrap(), inputs);
    assert_eq!(closed.signals(2), Some(&[0.05, 0.1][..]));
    assert_eq!(closed.signals(closed.steps()), None);
    assert_eq!(closed.control(closed.steps()), None);
    assert!(closed.state(closed.steps()).is_some());
    assert_eq!(closed.signal("nope"), None);

    let mut plant = Disturbed {
        jump: Some(1),
        push: 0.05,
    };
    let closed = mpc
        .run(&Tracker, &inputs, &[0.1, 0.0], &mut HoldLast)
        .plant(&mut plant)
        .execute()
        .unwrap();
    assert_eq!(closed.status(), RunStatus::StateOutsideGrid { step: 2 });
    assert_eq!(closed.steps(), 2);
}

#[test]
fn observer_sees_progress_and_can_cancel() {
    let inputs = [0.3, -0.2, 0.1, 0.4, 0.0, 0.2];
    let mut mpc = Mpc::new(
        tracker_problem(serial(Storage::Full)),
        MpcSettings::new(3, 1),
    )
    .unwrap();
    let mut seen: Vec<StepProgress> = Vec::new();
    let mut observer = |p: &StepProgress| {
        seen.push(*p);
        if p.step == 2 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    let closed = mpc
        .run(&Tracker, &inputs, &[0.0, 0.0], &mut HoldLast)
        .observer(&mut observer)
        .execute()
        .unwrap();
    assert_eq!(closed.status(), RunStatus::Cancelled { step: 2 });
    assert_eq!(closed.steps(), 3);
    assert_eq!(seen.len(), 3);
    for (j, p) in seen.iter().enumerate() {
        assert_eq!((p.step, p.steps, p.solves, p.fallbacks), (j, 6, j + 1, 0));
        assert_eq!(p.evaluations, 121 * 9 * 3 * (j as u64 + 1));
        assert_eq!(
            p.cost_so_far,
            closed.stage_costs()[..=j].iter().sum::<f64>()
        );
    }
}

/// Records what the controller lets it see.
#[derive(Default)]
struct Recorder {
    oracle: bool,
    history: usize,
    resets: usize,
    seen: Vec<(usize, usize, usize)>,
    firsts: Vec<f64>,
}

impl Predictor<f64> for Recorder {
    fn predict(&mut self, step: usize, known: &[f64], out: &mut [f64]) {
        self.seen.push((step, known.len(), out.len()));
        self.firsts.push(known[0]);
        if self.oracle {
            PerfectPreview.predict(step, known, out);
        } else {
            HoldLast.predict(step, known, out);
        }
    }
    fn is_oracle(&self) -> bool {
        self.oracle
    }
    fn history(&self) -> usize {
        self.history
    }
    fn reset(&mut self) {
        self.resets += 1;
    }
}

/// A causal predictor sees at most its history, ending at the current step; an oracle the true
/// inputs from the current step on.
#[test]
fn causal_predictors_cannot_look_ahead() {
    let inputs = [0.3, -0.2, 0.1, 0.4, 0.0];
    let mut mpc = Mpc::new(
        tracker_problem(serial(Storage::Full)),
        MpcSettings::new(3, 1),
    )
    .unwrap();
    for (oracle, history) in [(false, 1), (false, 3), (false, 9), (true, 1)] {
        let mut rec = Recorder {
            oracle,
            history,
            ..Recorder::default()
        };
        mpc.run(&Tracker, &inputs, &[0.0, 0.0], &mut rec)
            .execute()
            .unwrap();
        assert_eq!(rec.resets, 1);
        let expected: Vec<_> = (0..5)
            .map(|j| {
                let seen = if oracle { 5 - j } else { (j + 1).min(history) };
                (j, seen, 3.min(5 - j))
            })
            .collect();
        assert_eq!(rec.seen, expected, "oracle {oracle}, history {history}");
        let firsts: Vec<f64> = (0..5usize)
            .map(|j| {
                inputs[if oracle {
                    j
                } else {
                    (j + 1).saturating_sub(history)
                }]
            })
            .collect();
        assert_eq!(rec.firsts, firsts, "oracle {oracle}, history {history}");
        assert_eq!(mpc.history().len(), 5.min(history));
    }
}

#[test]
fn timing_and_real_time_factor_are_consistent() {
    let inputs: Vec<f64> = (0..12).map(|k| (k as f64).cos()).collect();
    let mut mpc = Mpc::new(
        tracker_problem(serial(Storage::Full)),
        MpcSettings {
            step_s: 0.5,
            ..MpcSettings::new(4, 2)
        },
    )
    .unwrap();
    let mut decay = DecayingRequest::paper(Scalar);
    let closed = mpc
        .run(&Tracker, &inputs, &[0.0, 0.0], &mut decay)
        .execute()
        .unwrap();
    let t = closed.timing();
    assert_eq!(t.solves, 6);
    assert_eq!(closed.step_times_s().len(), 12);
    assert_eq!(closed.simulated_s(), 6.0);
    assert_eq!(closed.step_s(), 0.5);
    assert_eq!(t.total_s, closed.step_times_s().iter().sum::<f64>());
    assert_eq!(closed.real_time_factor(), t.total_s / 6.0);
    assert!(t.mean_s > 0.0 && t.median_s <= t.p99_s && t.p99_s <= t.max_s);
    assert!(t.mean_s <= t.max_s && t.mean_s * 6.0 <= t.total_s * (1.0 + 1e-12));
}

#[test]
fn results_are_deterministic_and_reusable() {
    let inputs: Vec<f64> = (0..8).map(|k| (k as f64 * 0.3).sin()).collect();
    let mut mpc = Mpc::new(
        tracker_problem(serial(Storage::Full)),
        MpcSettings::new(3, 1),
    )
    .unwrap();
    let mut out = ClosedLoop::new();
    mpc.run(&Tracker, &inputs, &[0.5, 0.0], &mut HoldLast)
        .execute_into(&mut out)
        .unwrap();
    let first = out.clone();
    mpc.run(&Tracker, &inputs[..3], &[0.0, 0.0], &mut HoldLast)
        .execute_into(&mut out)
        .unwrap();
    assert_eq!(out.steps(), 3);
    mpc.run(&Tracker, &inputs, &[0.5, 0.0], &mut HoldLast)
        .execute_into(&mut out)
        .unwrap();
    assert_eq!(out.state_series("p"), first.state_series("p"));
    assert_eq!(out.state_series("v"), first.state_series("v"));
    assert_eq!(out.control_series("u"), first.control_series("u"));
    assert_eq!(out.total_cost(), first.total_cost());
    assert_eq!(out.step_statuses(), first.step_statuses());
    assert_eq!(out.state_names(), ["p", "v"]);
    assert_eq!(out.control_names(), ["u"]);
    assert_eq!(out.signal_names(), ["error"]);
    assert_eq!(out.state(99), None);
}

/// With `PlanFollowing::Reoptimised` a planned step re-enters stage `k` of its solve at the
/// plant's actual state: the control equals the first control of a fresh solve over the remaining
/// predicted inputs from that state (the model is stage-invariant), and differs from the stored
/// plan once the disturbed plant has drifted.
#[test]
fn reoptimised_plan_steps_use_the_actual_state() {
    use lifedrive_mpc::PlanFollowing;
    use lifedrive_mpc::dp::{NoTerminalCost, Solver};
    let inputs = [0.3, -0.2, 0.1, 0.4, 0.0, 0.2, -0.3, 0.5];
    let n = inputs.len();
    let (m_p, m_c) = (4, 3);
    let run = |following| {
        let settings = MpcSettings {
            plan_following: following,
            ..MpcSettings::new(m_p, m_c)
        };
        let mut mpc = Mpc::new(tracker_problem(serial(Storage::Full)), settings).unwrap();
        let mut plant = Disturbed {
            jump: None,
            push: 0.3,
        };
        mpc.run(&Tracker, &inputs, &[0.1, 0.0], &mut HoldLast)
            .plant(&mut plant)
            .execute()
            .unwrap()
    };
    let reoptimised = run(PlanFollowing::Reoptimised);
    let stored = run(PlanFollowing::Stored);
    assert_eq!(reoptimised.status(), RunStatus::Completed);
    assert_eq!(reoptimised.step_statuses(), stored.step_statuses());
    let mut fresh = Solver::<Tracker>::new(tracker_problem(serial(Storage::Full)), m_p).unwrap();
    let mut differs = false;
    for (j, status) in reoptimised.step_statuses().iter().enumerate() {
        let StepStatus::Planned { offset } = *status else {
            continue;
        };
        let solved_at = j - offset;
        let h = m_p.min(n - solved_at);
        // HoldLast predicted inputs[solved_at] for every stage of that solve.
        let rest = vec![inputs[solved_at]; h - offset];
        let mut u = [0.0];
        let mut solution = fresh.solve(&Tracker, &rest, &NoTerminalCost).unwrap();
        solution
            .first_control(reoptimised.state(j).unwrap(), &mut u)
            .unwrap();
        assert_eq!(reoptimised.control(j), Some(&u[..]), "step {j}");
        differs |= stored.control(j) != reoptimised.control(j);
    }
    assert!(
        differs,
        "the stored plan never differed from the re-optimised one"
    );
}
