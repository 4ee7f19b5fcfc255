//! The controller stepped by hand, as a program that owns the plant and the clock would: it must
//! give the very same closed loop as `Mpc::run`, bit for bit, and perfect preview over the whole
//! run must still be the DP optimum.

mod common;

use common::{Tracker, serial, tracker_problem};
use lifedrive_mpc::dp::{ForwardMode, Model, NoTerminalCost, Solver, Storage};
use lifedrive_mpc::{
    Bounds, ChannelPredictor, ClosedLoop, ConstantAcceleration, DecayingRequest, HoldLast, Mpc,
    MpcError, MpcSettings, PerfectPreview, PlanFollowing, Predictor, RunStatus, Scalar, StepStatus,
    Verdict,
};

/// The tracker with a disturbance and a cap on the control: the plant refuses `|u| > cap`
/// sometimes, so rejections and fallbacks happen.
struct Picky {
    push: f64,
    cap: f64,
}

impl Picky {
    fn apply(&self, j: usize, x: &[f64], u: &[f64], w: f64, xn: &mut [f64]) -> Option<f64> {
        if u[0].abs() > self.cap && j % 3 == 1 {
            return None;
        }
        let c = Tracker.step(j, x, u, &w, &(), xn)?;
        xn[1] += self.push;
        Some(c)
    }
}

impl lifedrive_mpc::Plant<f64> for Picky {
    fn apply(
        &mut self,
        j: usize,
        x: &[f64],
        u: &[f64],
        w: &f64,
        xn: &mut [f64],
        _s: &mut [f64],
    ) -> Option<f64> {
        Picky::apply(self, j, x, u, *w, xn)
    }
}

/// What a hand-driven loop records.
#[derive(Debug, Default, PartialEq)]
struct Record {
    states: Vec<f64>,
    controls: Vec<f64>,
    costs: Vec<f64>,
    statuses: Vec<StepStatus>,
    horizons: Vec<usize>,
    status: Option<RunStatus>,
}

fn by_hand(
    mpc: &mut Mpc<Tracker>,
    inputs: &[f64],
    x0: &[f64],
    predictor: &mut dyn Predictor<f64>,
    plant: &Picky,
) -> Result<Record, MpcError> {
    let mut rec = Record::default();
    let mut x = x0.to_vec();
    let mut xn = vec![0.0; x.len()];
    rec.states.extend_from_slice(&x);
    mpc.start(Some(inputs.len()))?;
    predictor.reset();
    for (j, &w) in inputs.iter().enumerate() {
        let d = mpc.step_with(&Tracker, &x, &w, predictor, &NoTerminalCost, &inputs[j..])?;
        assert_eq!(d.step(), j);
        let mut horizon = d.horizon();
        let (mut status, u) = match (d.verdict(), d.controls()) {
            (Verdict::Apply(s), Some(u)) => (s, u.to_vec()),
            (v, _) => {
                rec.status = Some(match v {
                    Verdict::Stop(s) => s,
                    _ => RunStatus::Completed,
                });
                return Ok(rec);
            }
        };
        let mut u = u;
        let mut cost = plant.apply(j, &x, &u, w, &mut xn);
        if cost.is_none() && !matches!(status, StepStatus::Fallback { .. }) {
            let d = mpc.reject(&Tracker, &x, &w)?;
            horizon = d.horizon();
            match (d.verdict(), d.controls()) {
                (Verdict::Apply(s), Some(v)) => {
                    status = s;
                    u = v.to_vec();
                }
                (v, _) => {
                    rec.status = Some(match v {
                        Verdict::Stop(s) => s,
                        _ => RunStatus::Completed,
                    });
                    return Ok(rec);
                }
            }
            cost = plant.apply(j, &x, &u, w, &mut xn);
        }
        let Some(cost) = cost else {
            rec.status = Some(RunStatus::NoFeasibleControl { step: j });
            return Ok(rec);
        };
        rec.controls.extend_from_slice(&u);
        rec.costs.push(cost);
        rec.statuses.push(status);
        rec.horizons.push(horizon);
        rec.states.extend_from_slice(&xn);
        std::mem::swap(&mut x, &mut xn);
    }
    rec.status = Some(RunStatus::Completed);
    Ok(rec)
}

fn from_run(c: &ClosedLoop) -> Record {
    Record {
        states: (0..=c.steps())
            .flat_map(|j| c.state(j).unwrap_or_default().to_vec())
            .collect(),
        controls: (0..c.steps())
            .flat_map(|j| c.control(j).unwrap_or_default().to_vec())
            .collect(),
        costs: c.stage_costs().to_vec(),
        statuses: c.step_statuses().to_vec(),
        horizons: c.horizons().to_vec(),
        status: Some(c.status()),
    }
}

#[test]
fn stepping_by_hand_is_the_run_bit_for_bit() {
    let inputs: Vec<f64> = (0..24).map(|k| (k as f64 * 0.45).sin() * 3.0).collect();
    let x0 = [0.3, -0.2];
    let plant = Picky {
        push: 0.07,
        cap: 0.15,
    };
    let mut fallbacks = 0;
    for (storage, m_p, m_c, following, mode) in [
        (
            Storage::PolicyOnly,
            5,
            1,
            PlanFollowing::Stored,
            ForwardMode::ValueBased,
        ),
        (
            Storage::Full,
            6,
            3,
            PlanFollowing::Stored,
            ForwardMode::ValueBased,
        ),
        (
            Storage::Full,
            6,
            3,
            PlanFollowing::Reoptimised,
            ForwardMode::ValueBased,
        ),
        (
            Storage::Full,
            4,
            2,
            PlanFollowing::Stored,
            ForwardMode::PolicyBased,
        ),
    ] {
        let settings = MpcSettings {
            plan_following: following,
            plan_mode: mode,
            ..MpcSettings::new(m_p, m_c)
        };
        let mut mpc = Mpc::new(tracker_problem(serial(storage)), settings).unwrap();
        let mut decay = DecayingRequest::paper(Scalar);
        let mut accel = ChannelPredictor::new(
            ConstantAcceleration::new(Bounds::new(-2.0, 2.0)).unwrap(),
            Scalar,
        );
        let predictors: [&mut dyn Predictor<f64>; 4] =
            [&mut HoldLast, &mut PerfectPreview, &mut decay, &mut accel];
        for (i, predictor) in predictors.into_iter().enumerate() {
            let case = format!("{storage:?} m_p {m_p} m_c {m_c} {following:?} {mode:?} #{i}");
            let mut plant_for_run = Picky { ..plant };
            let run = mpc
                .run(&Tracker, &inputs, &x0, predictor)
                .plant(&mut plant_for_run)
                .execute()
                .unwrap();
            fallbacks += run.fallbacks();
            let hand = by_hand(&mut mpc, &inputs, &x0, predictor, &plant).unwrap();
            let run = from_run(&run);
            // Bit for bit: compare the bits, not the values (NaN-proof, -0.0-proof).
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&hand.states), bits(&run.states), "{case}: states");
            assert_eq!(
                bits(&hand.controls),
                bits(&run.controls),
                "{case}: controls"
            );
            assert_eq!(bits(&hand.costs), bits(&run.costs), "{case}: costs");
            assert_eq!(hand, run, "{case}");
        }
    }
    assert!(
        fallbacks > 0,
        "the picky plant never made the controller fall back"
    );
}

#[test]
fn stepped_perfect_preview_over_the_whole_run_is_the_dp_optimum() {
    let inputs: Vec<f64> = (0..12).map(|k| (k as f64 * 0.8).cos()).collect();
    let n = inputs.len();
    let x0 = [0.4, 0.0];
    let mut mpc = Mpc::new(
        tracker_problem(serial(Storage::Full)),
        MpcSettings::new(n, 1),
    )
    .unwrap();
    let plant = Picky {
        push: 0.0,
        cap: f64::INFINITY,
    };
    let hand = by_hand(&mut mpc, &inputs, &x0, &mut PerfectPreview, &plant).unwrap();
    let mut solver = Solver::<Tracker>::new(tracker_problem(serial(Storage::Full)), n).unwrap();
    let dp = solver
        .solve(&Tracker, &inputs, &NoTerminalCost)
        .unwrap()
        .simulate(&x0, ForwardMode::ValueBased)
        .unwrap();
    assert_eq!(hand.status, Some(RunStatus::Completed));
    for j in 0..n {
        assert_eq!(Some(&hand.controls[j..=j]), dp.control(j), "step {j}");
    }
    let total: f64 = hand.costs.iter().sum();
    assert_eq!(total, dp.total_cost());
}

#[test]
fn stepping_errors_say_what_is_wrong() {
    let mut mpc = Mpc::new(
        tracker_problem(serial(Storage::Full)),
        MpcSettings::new(3, 1),
    )
    .unwrap();
    let msg = |r: Result<(), MpcError>| r.err().map(|e| e.to_string());
    assert_eq!(
        msg(mpc.reject(&Tracker, &[0.0, 0.0], &0.0).map(|_| ())).as_deref(),
        Some("no step has been decided since the controller started: nothing to reject")
    );
    assert_eq!(
        msg(mpc
            .step(&Tracker, &[0.0, 0.0], &0.0, &mut PerfectPreview)
            .map(|_| ()))
        .as_deref(),
        Some(
            "step 0: the oracle predictor needs a preview of 3 inputs (this step's and the next \
             ones), 0 given; pass them to `Mpc::step_with`"
        )
    );
    mpc.start(Some(1)).unwrap();
    assert_eq!(
        msg(mpc.step(&Tracker, &[0.0], &0.0, &mut HoldLast).map(|_| ())).as_deref(),
        Some("state: 1 values given, 2 expected")
    );
    mpc.step(&Tracker, &[0.0, 0.0], &0.0, &mut HoldLast)
        .unwrap();
    assert_eq!(
        msg(mpc
            .step(&Tracker, &[0.0, 0.0], &0.0, &mut HoldLast)
            .map(|_| ()))
        .as_deref(),
        Some("step 1 asked of a controller started for a run of 1 steps")
    );
    assert_eq!(
        msg(mpc.start(Some(0))).as_deref(),
        Some(MpcError::EmptyInput.to_string()).as_deref()
    );
    // Unbounded: every horizon has m_p stages, for as long as the caller steps.
    mpc.start(None).unwrap();
    for j in 0..7 {
        let d = mpc
            .step(&Tracker, &[0.0, 0.1], &0.2, &mut HoldLast)
            .unwrap();
        assert_eq!((d.step(), d.horizon()), (j, 3));
        assert_eq!(d.status(), Some(StepStatus::Solved));
        assert!(d.controls().is_some() && d.fallback().is_none());
    }
}
