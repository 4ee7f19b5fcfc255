//! Predictors of weighted scenarios: the first control minimises the expected cost over them.

mod common;

use common::{Tracker, serial, tracker_problem};
use lifedrive_mpc::dp::{Axis, Model, Problem, Storage};
use lifedrive_mpc::{HoldLast, InfeasibleScenario, Mpc, MpcError, MpcSettings, Predictor};

/// A position `x` in {0, 1}; the control is the next position. Moving costs 0.5; being at 1
/// during a step costs that step's input `w` (a price, negative for a gain).
struct Switch;

impl Model for Switch {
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
        xn[0] = u[0];
        Some(if u[0] == x[0] { 0.0 } else { 0.5 } + w * u[0])
    }
}

fn switch_problem() -> Problem {
    Problem::new(
        vec![Axis::categorical("x", vec![0.0, 1.0]).unwrap()],
        vec![Axis::categorical("u", vec![0.0, 1.0]).unwrap()],
    )
    .unwrap()
    .with_settings(serial(Storage::Full))
    .unwrap()
}

/// Scenarios of the next step's price: `out[0]` the current input, `out[1..]` the scenario's.
struct Prices {
    prices: Vec<f64>,
    weights: Vec<f64>,
}

impl Predictor<f64> for Prices {
    fn predict(&mut self, _step: usize, known: &[f64], out: &mut [f64]) {
        // The point forecast: the scenarios' mean.
        let mean = self
            .prices
            .iter()
            .zip(&self.weights)
            .map(|(p, w)| p * w)
            .sum();
        out.fill(mean);
        out[0] = known[known.len() - 1];
    }
    fn scenario_weights(&self) -> &[f64] {
        &self.weights
    }
    fn predict_scenario(&mut self, _step: usize, known: &[f64], s: usize, out: &mut [f64]) {
        out.fill(self.prices[s]);
        out[0] = known[known.len() - 1];
    }
}

/// The first move from 0 at a price of -0.2 now: 0.3 now, and worth it only if being at 1 next
/// step pays. Next step's price is -3 (weight 0.7 in all) or +3. Being at 1 is worth
/// V(1) - V(0) = -0.5 at -3 and +0.5 at +3 (the moving cost bounds it), so the expected gain is
/// 0.7 x -0.5 + 0.3 x 0.5 = -0.2: staying is better (0 < 0.3 - 0.2). At the mean price, -1.2,
/// the gain is -0.5 and moving is better; so it is with the scenario -3 alone.
#[test]
fn the_first_control_minimises_the_expected_cost_of_the_scenarios() {
    let mut mpc = Mpc::new(switch_problem(), MpcSettings::new(2, 1)).unwrap();
    let mut expected = Prices {
        prices: vec![-3.0, 3.0, -3.0],
        weights: vec![0.35, 0.3, 0.35],
    };
    let d = mpc.step(&Switch, &[0.0], &-0.2, &mut expected).unwrap();
    assert_eq!(d.controls(), Some(&[0.0][..]), "stays");
    // The same prices as a point forecast of their mean, and the first scenario alone (one
    // weight: a point forecast): moves.
    for price in [-1.2, -3.0] {
        let mut mpc = Mpc::new(switch_problem(), MpcSettings::new(2, 1)).unwrap();
        let mut point = Prices {
            prices: vec![price],
            weights: vec![1.0],
        };
        let d = mpc.step(&Switch, &[0.0], &-0.2, &mut point).unwrap();
        assert_eq!(d.controls(), Some(&[1.0][..]), "moves at {price}");
    }
}

#[test]
fn equal_scenarios_give_the_point_forecasts_closed_loop_bit_for_bit() {
    /// Hold-last, twice, as two scenarios of weight 1/2.
    struct TwiceHold;
    impl Predictor<f64> for TwiceHold {
        fn predict(&mut self, step: usize, known: &[f64], out: &mut [f64]) {
            HoldLast.predict(step, known, out);
        }
        fn scenario_weights(&self) -> &[f64] {
            &[0.5, 0.5]
        }
    }
    let inputs: Vec<f64> = (0..14).map(|k| (k as f64 * 0.9).sin()).collect();
    let settings = MpcSettings::new(4, 1);
    let mut a = Mpc::new(tracker_problem(serial(Storage::Full)), settings.clone()).unwrap();
    let mut b = Mpc::new(tracker_problem(serial(Storage::Full)), settings).unwrap();
    let point = a
        .run(&Tracker, &inputs, &[0.0, 0.0], &mut HoldLast)
        .execute()
        .unwrap();
    let twice = b
        .run(&Tracker, &inputs, &[0.0, 0.0], &mut TwiceHold)
        .execute()
        .unwrap();
    let bits = |xs: &[f64]| xs.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for name in ["p", "v"] {
        assert_eq!(
            bits(&point.state_series(name).unwrap()),
            bits(&twice.state_series(name).unwrap())
        );
    }
    assert_eq!(point.total_cost().to_bits(), twice.total_cost().to_bits());
    assert!(
        twice.evaluations() > point.evaluations(),
        "a solve per scenario"
    );
}

#[test]
fn bad_weights_are_errors_naming_the_step() {
    for weights in [vec![0.5, 0.6], vec![1.5, -0.5], vec![0.5, f64::NAN]] {
        let mut mpc = Mpc::new(switch_problem(), MpcSettings::new(2, 1)).unwrap();
        let mut bad = Prices {
            prices: vec![1.0, 2.0],
            weights,
        };
        let e = mpc.step(&Switch, &[0.0], &0.0, &mut bad).err();
        assert!(
            matches!(&e, Some(MpcError::Setting { field, reason, .. })
                if field == "scenario_weights" && reason.contains("step 0")),
            "{e:?}"
        );
    }
}

/// [`Switch`] whose step cannot be taken at a price that is not finite.
struct GatedSwitch;

impl Model for GatedSwitch {
    type Input = f64;
    type StageData = ();
    fn step(&self, k: usize, x: &[f64], u: &[f64], w: &f64, d: &(), xn: &mut [f64]) -> Option<f64> {
        if !w.is_finite() {
            return None;
        }
        Switch.step(k, x, u, w, d, xn)
    }
}

/// [`Prices`] with the convention for a scenario that cannot be followed.
struct GatedPrices(Prices, InfeasibleScenario);

impl Predictor<f64> for GatedPrices {
    fn predict(&mut self, step: usize, known: &[f64], out: &mut [f64]) {
        self.0.predict(step, known, out);
    }
    fn scenario_weights(&self) -> &[f64] {
        &self.0.weights
    }
    fn predict_scenario(&mut self, step: usize, known: &[f64], s: usize, out: &mut [f64]) {
        self.0.predict_scenario(step, known, s, out);
    }
    fn infeasible_scenario(&self) -> InfeasibleScenario {
        self.1
    }
}

/// Next step's price is -3 (0.54), +3 (0.06) or one the model cannot take (0.4). Skipped, the
/// others weigh 0.9 and 0.1: being at 1 next step gains 0.9 x -0.5 + 0.1 x 0.5 = -0.4, more
/// than moving costs now (0.3), so the controller moves, as it does with the two scenarios
/// alone. Kept, every state is infeasible in expectation and the controller falls back (to the
/// cheapest step now: staying).
#[test]
fn a_scenario_that_cannot_be_followed_is_skipped_or_makes_the_horizon_infeasible() {
    let prices = || Prices {
        prices: vec![-3.0, 3.0, f64::INFINITY],
        weights: vec![0.54, 0.06, 0.4],
    };
    let decide = |predictor: &mut dyn Predictor<f64>| {
        let mut mpc = Mpc::new(switch_problem(), MpcSettings::new(2, 1)).unwrap();
        let d = mpc.step(&GatedSwitch, &[0.0], &-0.2, predictor).unwrap();
        (d.controls().map(<[f64]>::to_vec), d.fallback().is_some())
    };
    let skipped = decide(&mut GatedPrices(prices(), InfeasibleScenario::Skip));
    assert_eq!(skipped, (Some(vec![1.0]), false), "moves");
    let two = decide(&mut Prices {
        prices: vec![-3.0, 3.0],
        weights: vec![0.9, 0.1],
    });
    assert_eq!(skipped, two);
    let kept = decide(&mut GatedPrices(prices(), InfeasibleScenario::Infinite));
    assert_eq!(kept, (Some(vec![0.0]), true), "falls back and stays");
    // The default is to keep it.
    assert_eq!(decide(&mut prices()), kept);
}
