//! Predictors of the exogenous input over the prediction horizon.

use serde::{Deserialize, Serialize};

use crate::MpcError;
use crate::error::setting;

/// Predicts the exogenous input of the horizon problem at every step.
///
/// At closed-loop step `j` the controller calls [`Predictor::predict`] with `out` of length `h`
/// (the horizon, `m_p` or fewer at the end of a run); `out[i]` is the input predicted for step
/// `j + i`, i.e. for stage `i` of the horizon problem. `out` is the controller's own buffer,
/// reused from step to step: a predictor writes into it in place and allocates nothing.
///
/// # The causality contract
///
/// What `known` holds depends on the kind of predictor:
///
/// * a causal predictor ([`Predictor::is_oracle`] returns `false`, the default) gets the latest
///   measured inputs, oldest first, the current one (step `j`, measured: the driver's request)
///   last: at most [`Predictor::history`] of them, fewer at the start of a run. The controller
///   keeps them in a bounded ring buffer, so a causal predictor *cannot* look ahead;
/// * an oracle ([`PerfectPreview`], or a user type returning `true`) gets the true inputs from
///   step `j` on (`known[0]` is step `j`'s, at least `h` of them), for studies of what perfect
///   knowledge would give. A caller stepping the controller passes them
///   ([`Mpc::step_with`](crate::Mpc::step_with)); [`Mpc::run`](crate::Mpc::run) does it itself.
///
/// Any `FnMut(usize, &[I], &mut [I])` closure is a causal predictor that sees the current input
/// only. A predictor of one scalar channel of the input (speed, say) is a [`Forecaster`](crate::Forecaster)
/// on a [`Channel`] ([`ChannelPredictor`](crate::ChannelPredictor)).
///
/// # Example: a predictor of your own
///
/// A linear extrapolation of the last two inputs, which asks the controller to keep two:
///
/// ```
/// use lifedrive_mpc::Predictor;
///
/// struct Trend;
///
/// impl Predictor<f64> for Trend {
///     fn predict(&mut self, _step: usize, known: &[f64], out: &mut [f64]) {
///         let (Some(&now), before) = (known.last(), known.len().checked_sub(2)) else {
///             return;
///         };
///         let slope = before.map_or(0.0, |k| now - known[k]);
///         for (i, o) in out.iter_mut().enumerate() {
///             *o = now + slope * i as f64;
///         }
///     }
///
///     fn history(&self) -> usize {
///         2
///     }
/// }
///
/// let mut out = [0.0; 3];
/// Trend.predict(5, &[1.0, 1.5], &mut out);
/// assert_eq!(out, [1.5, 2.0, 2.5]);
/// ```
pub trait Predictor<I> {
    /// Writes the inputs predicted for steps `step..step + out.len()` into `out`.
    fn predict(&mut self, step: usize, known: &[I], out: &mut [I]);

    /// Whether the predictor needs the future (it then sees the true inputs from the current
    /// step on).
    fn is_oracle(&self) -> bool {
        false
    }

    /// How many of the latest inputs (the current one included) a causal predictor reads; the
    /// controller remembers that many. The default is 1, the current input.
    fn history(&self) -> usize {
        1
    }

    /// Called once at the start of every run (clear any filter state). The default does nothing.
    fn reset(&mut self) {}

    /// The weights of the scenarios the predictor forecasts (positive, summing to 1), or none
    /// (the default): a point forecast.
    ///
    /// With two or more, each horizon is solved once per scenario
    /// ([`Predictor::predict_scenario`]) and the first control minimises the first stage's cost
    /// plus the weighted mean of the scenarios' cost-to-go at stage 1: the expected cost over
    /// the scenarios, the first decision taken before the scenario is known. Such a horizon
    /// decides its first step only (the control horizon is 1 for it) and costs a solve per
    /// scenario.
    fn scenario_weights(&self) -> &[f64] {
        &[]
    }

    /// Writes the inputs of scenario `scenario` (an index into
    /// [`Predictor::scenario_weights`]) for steps `step..step + out.len()`, as
    /// [`Predictor::predict`] does; `out[0]` is the current step's, the same in every
    /// scenario. The default ignores `scenario`.
    fn predict_scenario(&mut self, step: usize, known: &[I], scenario: usize, out: &mut [I]) {
        let _ = scenario;
        self.predict(step, known, out);
    }

    /// What the expected cost-to-go of the scenarios takes from a scenario whose cost-to-go
    /// is infinite at a state (its inputs cannot be followed from there). The default,
    /// [`InfeasibleScenario::Infinite`], keeps it: the state is infeasible in expectation.
    fn infeasible_scenario(&self) -> InfeasibleScenario {
        InfeasibleScenario::Infinite
    }
}

/// What the expected cost-to-go over a predictor's scenarios
/// ([`Predictor::infeasible_scenario`]) takes from a scenario whose cost-to-go at a state of
/// stage 1 is infinite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum InfeasibleScenario {
    /// The default: the weighted mean is infinite at that state, as any one scenario says.
    #[default]
    Infinite,
    /// The scenario is left out at that state and the others' weights are renormalised
    /// (infinite only where every scenario is): a scenario the model cannot follow is taken
    /// for one that does not happen.
    Skip,
}

impl<I, F: FnMut(usize, &[I], &mut [I])> Predictor<I> for F {
    fn predict(&mut self, step: usize, known: &[I], out: &mut [I]) {
        self(step, known, out);
    }
}

/// The true future (an oracle, for studies): `out[i]` is the true input of step `j + i`.
///
/// With a horizon that reaches the end of the run it makes the closed loop equal to the offline
/// DP optimum.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PerfectPreview;

impl<I: Clone> Predictor<I> for PerfectPreview {
    fn predict(&mut self, _step: usize, known: &[I], out: &mut [I]) {
        // An oracle's `known` starts at the current step and covers the horizon (the controller
        // checks); zip stops early rather than panicking if it did not.
        for (o, w) in out.iter_mut().zip(known) {
            o.clone_from(w);
        }
    }

    fn is_oracle(&self) -> bool {
        true
    }
}

/// Hold the last value: every predicted input is the current one, `out[i] = inputs[j]`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct HoldLast;

impl<I: Clone> Predictor<I> for HoldLast {
    fn predict(&mut self, _step: usize, known: &[I], out: &mut [I]) {
        if let Some(w) = known.last() {
            for o in out {
                o.clone_from(w);
            }
        }
    }
}

/// Which value the thresholds of a [`DecayTable`] are compared with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ThresholdBasis {
    /// The magnitude `|M_req(j)|` (the default): a braking request of -1500 N m decays as fast
    /// as a driving request of +1500 N m. This follows the paper's rationale for eq. (19) ("the
    /// higher the requested torque, the shorter the duration of the request").
    #[default]
    Absolute,
    /// The signed request, as eq. (19) is literally written: every negative request falls in the
    /// lowest band.
    Signed,
}

/// The time-constant table `T_d(M_req(j))` of eq. (19), generic over the signal's unit.
///
/// `thresholds` (strictly increasing, `n` values) split the real line into `n + 1` bands;
/// `time_constants_s[b]` is the time constant of band `b`, where band `b` holds the requests
/// `thresholds[b - 1] <= M < thresholds[b]` (band 0 is everything below the first threshold, band
/// `n` everything from the last one up). A request equal to a threshold belongs to the band
/// above it, as in eq. (19).
///
/// The default is the paper's table for the wheel torque request in N m: 0.1 s below 100,
/// 1 s from 100 to below 1000, 0.1 s from 1000, applied to `|M_req|` ([`ThresholdBasis`]),
/// with a decayed request below [`DecayTable::DEFAULT_NEGLIGIBLE`] in magnitude taken as 0
/// (`negligible`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DecayTable {
    /// Band edges, strictly increasing and finite.
    pub thresholds: Vec<f64>,
    /// One time constant per band (`thresholds.len() + 1` values), in seconds, positive;
    /// `+inf` holds the request (no decay).
    pub time_constants_s: Vec<f64>,
    /// Whether bands are chosen on `|M|` (default) or on the signed `M`.
    pub basis: ThresholdBasis,
    /// A predicted (decayed) value smaller than this in magnitude is exactly 0, in the unit of
    /// the request (N m for the wheel torque); `0` keeps eq. (18) as it is. Eq. (18) falls as
    /// `e^-10` per 1-s step in the paper's fast bands, so a request of 1000 N m is 5e-2 N m one
    /// step ahead and 2e-6 N m two steps ahead: such a tail is far below any model's
    /// resolution, and as an exact 0 the predicted stages that follow are equal requests, whose
    /// tables a controller builds once. Default [`DecayTable::DEFAULT_NEGLIGIBLE`]; finite and
    /// `>= 0`. The current value (`ahead = 0`) is never changed.
    pub negligible: f64,
}

impl Default for DecayTable {
    fn default() -> Self {
        Self::paper()
    }
}

impl DecayTable {
    /// The default [`DecayTable::negligible`]: 1e-3, for a wheel torque in N m 4000 times
    /// finer than the 4 N m EM1 grid of the Speed4E study (it changes the study's MPC results by
    /// nothing at 9 digits: `docs/benchmarks.md`).
    pub const DEFAULT_NEGLIGIBLE: f64 = 1e-3;

    /// Eq. (19): `T_d` = 0.1 s for `|M| >= 1000`, 1 s for `100 <= |M| < 1000`, 0.1 s below 100;
    /// decayed values below [`DecayTable::DEFAULT_NEGLIGIBLE`] are 0 (set
    /// [`DecayTable::negligible`] to 0 for eq. 18 to the last bit).
    pub fn paper() -> Self {
        Self {
            thresholds: vec![100.0, 1000.0],
            time_constants_s: vec![0.1, 1.0, 0.1],
            basis: ThresholdBasis::Absolute,
            negligible: Self::DEFAULT_NEGLIGIBLE,
        }
    }

    /// The same table with [`DecayTable::negligible`] set to `negligible`.
    #[must_use]
    pub fn with_negligible(mut self, negligible: f64) -> Self {
        self.negligible = negligible;
        self
    }

    /// Checks the table.
    ///
    /// # Errors
    /// [`MpcError::Setting`] naming the entry (`decay.thresholds[1]`) and what is wrong.
    pub fn validate(&self) -> Result<(), MpcError> {
        for (i, &t) in self.thresholds.iter().enumerate() {
            if !t.is_finite() {
                return Err(setting(
                    format!("decay.thresholds[{i}]"),
                    t,
                    "thresholds must be finite",
                ));
            }
            if i > 0 && t <= self.thresholds[i - 1] {
                return Err(setting(
                    format!("decay.thresholds[{i}]"),
                    t,
                    format!(
                        "thresholds must strictly increase, but it follows {}",
                        self.thresholds[i - 1]
                    ),
                ));
            }
        }
        let expected = self.thresholds.len() + 1;
        if self.time_constants_s.len() != expected {
            return Err(setting(
                "decay.time_constants_s",
                format!("{} values", self.time_constants_s.len()),
                format!(
                    "one time constant per band is needed: {expected} for {} thresholds",
                    self.thresholds.len()
                ),
            ));
        }
        for (i, &td) in self.time_constants_s.iter().enumerate() {
            if td.is_nan() || td <= 0.0 {
                return Err(setting(
                    format!("decay.time_constants_s[{i}]"),
                    td,
                    "time constants must be positive (+inf holds the request)",
                ));
            }
        }
        if !(self.negligible.is_finite() && self.negligible >= 0.0) {
            return Err(setting(
                "decay.negligible",
                self.negligible,
                "finite and >= 0 (0 keeps every decayed value)",
            ));
        }
        Ok(())
    }

    /// The band of `request` (index into `time_constants_s`).
    pub fn band(&self, request: f64) -> usize {
        let m = match self.basis {
            ThresholdBasis::Absolute => request.abs(),
            ThresholdBasis::Signed => request,
        };
        // Thresholds are sorted, so the band is the number of thresholds at or below m.
        self.thresholds.partition_point(|&t| t <= m)
    }

    /// `T_d(request)` in seconds (NaN for a table that failed [`DecayTable::validate`]).
    pub fn time_constant_s(&self, request: f64) -> f64 {
        self.time_constants_s
            .get(self.band(request))
            .copied()
            .unwrap_or(f64::NAN)
    }

    /// Eq. (18): the request predicted `ahead` steps of `step_s` seconds after a current request
    /// of `request`, `request * exp(-ahead * step_s / T_d(request))`, or 0 where that is smaller
    /// in magnitude than [`DecayTable::negligible`]. `ahead = 0` gives `request` exactly.
    pub fn predict(&self, request: f64, ahead: usize, step_s: f64) -> f64 {
        if ahead == 0 {
            return request;
        }
        self.cut(request * (-(ahead as f64) * step_s / self.time_constant_s(request)).exp())
    }

    /// Eq. (18) for `ahead = 0..out.len()` at once (one table lookup), as
    /// [`DecayTable::predict`].
    pub fn predict_into(&self, request: f64, step_s: f64, out: &mut [f64]) {
        let rate = step_s / self.time_constant_s(request);
        for (i, o) in out.iter_mut().enumerate() {
            *o = if i == 0 {
                request
            } else {
                self.cut(request * (-(i as f64) * rate).exp())
            };
        }
    }

    /// A decayed value, or 0 below [`DecayTable::negligible`].
    #[inline]
    fn cut(&self, decayed: f64) -> f64 {
        if decayed.abs() < self.negligible {
            0.0
        } else {
            decayed
        }
    }
}

/// One scalar channel of an input: how to read it, and how to build a whole predicted input
/// from a predicted value of it.
///
/// Scalar predictors ([`DecayingRequest`], any [`Forecaster`](crate::Forecaster) through
/// [`ChannelPredictor`](crate::ChannelPredictor)) predict one channel (a speed, a torque
/// request) and need to write it into an input of the model's type; [`Channel::predicted`] is
/// also where the other channels are derived from the predicted one (a wheel torque request from
/// a predicted speed, a time stamp advanced). [`Scalar`] is the identity on `f64` inputs,
/// [`Component`] one entry of a `Vec<f64>` input and [`Field`] a getter and a setter closure.
pub trait Channel<I> {
    /// The scalar carried by `input`.
    fn get(&self, input: &I) -> f64;

    /// Writes into `out` the input predicted `ahead` steps after `current`, carrying `value` on
    /// this channel (implementations may derive other fields from it). `ahead = 0` is the
    /// current step itself, with its measured value.
    fn predicted(&self, current: &I, ahead: usize, value: f64, out: &mut I);
}

/// The input is the scalar itself (`f64`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Scalar;

impl Channel<f64> for Scalar {
    fn get(&self, input: &f64) -> f64 {
        *input
    }

    fn predicted(&self, _current: &f64, _ahead: usize, value: f64, out: &mut f64) {
        *out = value;
    }
}

/// Entry `index` of a vector input (`Vec<f64>`): the predicted input is a copy of the current one
/// with that entry replaced (the entry is left as it is if the input is shorter).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Component(pub usize);

impl Channel<Vec<f64>> for Component {
    fn get(&self, input: &Vec<f64>) -> f64 {
        input.get(self.0).copied().unwrap_or(f64::NAN)
    }

    fn predicted(&self, current: &Vec<f64>, _ahead: usize, value: f64, out: &mut Vec<f64>) {
        out.clone_from(current);
        if let Some(v) = out.get_mut(self.0) {
            *v = value;
        }
    }
}

/// A scalar field of a larger input, given by a getter and a setter: the predicted input is a
/// copy of the current one with the field replaced (the setter may derive other fields).
#[derive(Debug, Clone, Copy)]
pub struct Field<G, S> {
    get: G,
    set: S,
}

impl<G, S> Field<G, S> {
    /// The field read by `get` and written by `set`, e.g.
    /// `Field::new(|w: &Sample| w.torque_nm, |w: &mut Sample, v| w.torque_nm = v)`.
    pub fn new<I>(get: G, set: S) -> Self
    where
        G: Fn(&I) -> f64,
        S: Fn(&mut I, f64),
    {
        Self { get, set }
    }
}

impl<I: Clone, G: Fn(&I) -> f64, S: Fn(&mut I, f64)> Channel<I> for Field<G, S> {
    fn get(&self, input: &I) -> f64 {
        (self.get)(input)
    }

    fn predicted(&self, current: &I, _ahead: usize, value: f64, out: &mut I) {
        out.clone_from(current);
        (self.set)(out, value);
    }
}

/// The exponentially decaying request of eqs. (18)-(19) (Borhan et al. 2009):
/// `M(j + i) = M(j) exp(-i step_s / T_d(M(j)))`, with the current request `M(j)` measured.
///
/// Generic over where the scalar lives in the input ([`Channel`]). Stage 0 of the horizon gets the
/// current input unchanged (`i = 0`); with the paper's 1-s steps, `i step_s = i` seconds as in
/// eq. (18). A model that needs more than the one scalar (a vehicle speed that follows the
/// predicted torque through the road-load equation) implements its own [`Predictor`], reusing
/// [`DecayTable`].
#[derive(Debug, Clone)]
pub struct DecayingRequest<S> {
    channel: S,
    table: DecayTable,
    step_s: f64,
}

impl<S> DecayingRequest<S> {
    /// The predictor for `channel` with `table` and steps of `step_s` seconds.
    ///
    /// # Errors
    /// [`MpcError::Setting`] for a table that fails [`DecayTable::validate`] or a `step_s` that
    /// is not finite and positive.
    pub fn new(channel: S, table: DecayTable, step_s: f64) -> Result<Self, MpcError> {
        table.validate()?;
        if !(step_s.is_finite() && step_s > 0.0) {
            return Err(setting(
                "step_s",
                step_s,
                "the step duration must be finite and positive",
            ));
        }
        Ok(Self {
            channel,
            table,
            step_s,
        })
    }

    /// The paper's predictor: the default table and 1-s steps.
    pub fn paper(channel: S) -> Self {
        Self {
            channel,
            table: DecayTable::paper(),
            step_s: 1.0,
        }
    }

    /// The time-constant table.
    pub fn table(&self) -> &DecayTable {
        &self.table
    }
}

impl<I, S: Channel<I>> Predictor<I> for DecayingRequest<S> {
    fn predict(&mut self, _step: usize, known: &[I], out: &mut [I]) {
        let Some(current) = known.last() else {
            return;
        };
        let m = self.channel.get(current);
        for (i, o) in out.iter_mut().enumerate() {
            let v = self.table.predict(m, i, self.step_s);
            self.channel.predicted(current, i, v, o);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_table_bands_follow_eq_19() {
        let t = DecayTable::paper();
        for (m, td) in [
            (0.0, 0.1),
            (99.9, 0.1),
            (100.0, 1.0),
            (999.0, 1.0),
            (1000.0, 0.1),
            (5000.0, 0.1),
            (-50.0, 0.1),
            (-500.0, 1.0),
            (-1000.0, 0.1),
        ] {
            assert_eq!(t.time_constant_s(m), td, "M = {m}");
        }
        let signed = DecayTable {
            basis: ThresholdBasis::Signed,
            ..DecayTable::paper()
        };
        assert_eq!(signed.time_constant_s(-500.0), 0.1);
        assert_eq!(signed.time_constant_s(500.0), 1.0);
    }

    #[test]
    fn eq_18_decays_from_the_current_request() {
        let t = DecayTable::paper();
        assert_eq!(t.predict(500.0, 0, 1.0), 500.0);
        assert!((t.predict(500.0, 1, 1.0) - 500.0 * (-1.0f64).exp()).abs() < 1e-12);
        assert!((t.predict(500.0, 3, 0.5) - 500.0 * (-1.5f64).exp()).abs() < 1e-12);
        assert!((t.predict(2000.0, 1, 1.0) - 2000.0 * (-10.0f64).exp()).abs() < 1e-12);
        let mut out = [0.0; 4];
        t.predict_into(-500.0, 1.0, &mut out);
        for (i, &v) in out.iter().enumerate() {
            assert_eq!(v, t.predict(-500.0, i, 1.0));
        }
    }

    #[test]
    fn a_negligible_decayed_value_is_zero_and_zero_keeps_eq_18() -> Result<(), MpcError> {
        let exact = DecayTable::paper().with_negligible(0.0);
        let cut = DecayTable::paper().with_negligible(1e-3);
        exact.validate()?;
        cut.validate()?;
        // 1500 N m decays as e^-10 per step: 6.8e-2 one step ahead, 3.1e-6 two steps ahead.
        for m in [1500.0, -1500.0] {
            assert_eq!(cut.predict(m, 0, 1.0), m);
            assert_eq!(cut.predict(m, 1, 1.0), exact.predict(m, 1, 1.0));
            assert!(exact.predict(m, 2, 1.0).abs() > 0.0);
            assert_eq!(cut.predict(m, 2, 1.0).to_bits(), 0.0f64.to_bits());
            let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
            cut.predict_into(m, 1.0, &mut a);
            exact.predict_into(m, 1.0, &mut b);
            assert_eq!(a, [m, b[1], 0.0, 0.0]);
        }
        for bad in [-1.0, f64::NAN, f64::INFINITY] {
            let e = DecayTable::paper().with_negligible(bad).validate().err();
            assert!(
                e.map(|e| e.to_string())
                    .is_some_and(|e| e.starts_with("setting `decay.negligible`")),
                "{bad}"
            );
        }
        Ok(())
    }

    #[test]
    fn infinite_time_constant_holds() -> Result<(), MpcError> {
        let t = DecayTable {
            thresholds: vec![],
            time_constants_s: vec![f64::INFINITY],
            basis: ThresholdBasis::Absolute,
            negligible: 0.0,
        };
        t.validate()?;
        assert_eq!(t.predict(42.0, 7, 1.0), 42.0);
        Ok(())
    }

    #[test]
    fn bad_tables_name_the_entry() {
        let cases = [
            (
                vec![100.0, 100.0],
                vec![1.0; 3],
                "setting `decay.thresholds[1]` = 100: thresholds must strictly increase, but it follows 100",
            ),
            (
                vec![f64::NAN],
                vec![1.0; 2],
                "setting `decay.thresholds[0]` = NaN: thresholds must be finite",
            ),
            (
                vec![100.0],
                vec![1.0],
                "setting `decay.time_constants_s` = 1 values: one time constant per band is needed: 2 for 1 thresholds",
            ),
            (
                vec![100.0],
                vec![1.0, 0.0],
                "setting `decay.time_constants_s[1]` = 0: time constants must be positive (+inf holds the request)",
            ),
            (
                vec![100.0],
                vec![f64::NAN, 1.0],
                "setting `decay.time_constants_s[0]` = NaN: time constants must be positive (+inf holds the request)",
            ),
        ];
        for (thresholds, time_constants_s, msg) in cases {
            let table = DecayTable {
                thresholds,
                time_constants_s,
                ..DecayTable::paper()
            };
            let err = DecayingRequest::new(Scalar, table, 1.0).err();
            assert_eq!(err.map(|e| e.to_string()).as_deref(), Some(msg));
        }
        let err = DecayingRequest::new(Scalar, DecayTable::paper(), 0.0).err();
        assert_eq!(
            err.map(|e| e.to_string()).as_deref(),
            Some("setting `step_s` = 0: the step duration must be finite and positive")
        );
    }

    #[test]
    fn predictors_fill_the_buffer() {
        let inputs = [1.0, 2.0, 3.0, 4.0, 5.0];
        let mut out = [0.0; 3];
        PerfectPreview.predict(1, &inputs[1..], &mut out);
        assert_eq!(out, [2.0, 3.0, 4.0]);
        HoldLast.predict(1, &inputs[..2], &mut out);
        assert_eq!(out, [2.0; 3]);
        let mut p = DecayingRequest::paper(Scalar);
        p.predict(1, &[0.0, 500.0], &mut out);
        assert_eq!(out[0], 500.0);
        assert!((out[2] - 500.0 * (-2.0f64).exp()).abs() < 1e-12);
        assert!(!Predictor::<f64>::is_oracle(&p));
        assert!(Predictor::<f64>::is_oracle(&PerfectPreview));
    }

    #[test]
    fn field_channel_replaces_one_field() {
        #[derive(Debug, Clone, PartialEq)]
        struct Sample {
            t_s: f64,
            torque_nm: f64,
        }
        let mut p = DecayingRequest::paper(Field::new(
            |w: &Sample| w.torque_nm,
            |w: &mut Sample, v| w.torque_nm = v,
        ));
        let known = [Sample {
            t_s: 3.0,
            torque_nm: 1500.0,
        }];
        let mut out = vec![
            Sample {
                t_s: 0.0,
                torque_nm: 0.0
            };
            2
        ];
        p.predict(0, &known, &mut out);
        assert_eq!(out[0], known[0]);
        assert_eq!(out[1].t_s, 3.0);
        assert!((out[1].torque_nm - 1500.0 * (-10.0f64).exp()).abs() < 1e-12);
    }
}
