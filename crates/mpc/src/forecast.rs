//! Forecasters of one scalar channel of the input, and the predictor that applies one to a
//! [`Channel`].

use serde::{Deserialize, Serialize};

use crate::error::setting;
use crate::{Arx, Channel, DecayTable, DirectArx, MarkovChain, MpcError, Predictor};

/// Forecasts one scalar signal (a speed, a torque request) over the horizon.
///
/// `recent` holds the latest measured values, oldest first, the current one last (at most
/// [`Forecaster::history`] of them, fewer at the start of a run; never empty); `out[i]` is the
/// value predicted `i` steps ahead, so `out[0]` is the current value. A forecaster allocates
/// nothing in [`Forecaster::forecast`] after its first call.
///
/// An oracle forecaster ([`Forecaster::is_oracle`]) gets the true values from the current step
/// on instead; [`ChannelPredictor`] then copies the true inputs, so only the built-in perfect
/// preview ([`PredictorSpec::PerfectPreview`]) should return `true`.
pub trait Forecaster {
    /// Writes the values predicted for `0..out.len()` steps ahead into `out`.
    fn forecast(&mut self, recent: &[f64], out: &mut [f64]);

    /// How many recent values it reads (the current one included). The default is 1.
    fn history(&self) -> usize {
        1
    }

    /// Whether it needs the future (default `false`).
    fn is_oracle(&self) -> bool {
        false
    }

    /// Called at the start of every run. The default does nothing.
    fn reset(&mut self) {}
}

impl<F: Forecaster + ?Sized> Forecaster for Box<F> {
    fn forecast(&mut self, recent: &[f64], out: &mut [f64]) {
        (**self).forecast(recent, out);
    }
    fn history(&self) -> usize {
        (**self).history()
    }
    fn is_oracle(&self) -> bool {
        (**self).is_oracle()
    }
    fn reset(&mut self) {
        (**self).reset();
    }
}

/// A [`Forecaster`] applied to one [`Channel`] of the model's input: the channel's recent values
/// are forecast, and each predicted input is built by [`Channel::predicted`] (which derives the
/// other channels). Stage 0 of every horizon is the measured input, unchanged.
#[derive(Debug, Clone)]
pub struct ChannelPredictor<F, C> {
    forecaster: F,
    channel: C,
    recent: Vec<f64>,
    values: Vec<f64>,
}

impl<F: Forecaster, C> ChannelPredictor<F, C> {
    /// `forecaster` on `channel`.
    pub fn new(forecaster: F, channel: C) -> Self {
        Self {
            forecaster,
            channel,
            recent: Vec::new(),
            values: Vec::new(),
        }
    }

    /// The forecaster.
    pub fn forecaster(&self) -> &F {
        &self.forecaster
    }
}

impl<I: Clone, F: Forecaster, C: Channel<I>> Predictor<I> for ChannelPredictor<F, C> {
    fn predict(&mut self, _step: usize, known: &[I], out: &mut [I]) {
        if self.forecaster.is_oracle() {
            for (o, w) in out.iter_mut().zip(known) {
                o.clone_from(w);
            }
            return;
        }
        let Some(current) = known.last() else {
            return;
        };
        self.recent.clear();
        self.recent
            .extend(known.iter().map(|w| self.channel.get(w)));
        self.values.clear();
        self.values.resize(out.len(), 0.0);
        self.forecaster.forecast(&self.recent, &mut self.values);
        for (i, (o, &v)) in out.iter_mut().zip(&self.values).enumerate() {
            if i == 0 {
                o.clone_from(current);
            } else {
                self.channel.predicted(current, i, v, o);
            }
        }
    }

    fn is_oracle(&self) -> bool {
        self.forecaster.is_oracle()
    }

    fn history(&self) -> usize {
        self.forecaster.history()
    }

    fn reset(&mut self) {
        self.forecaster.reset();
    }
}

/// Working memory of a fitted forecaster: not part of the model, so always equal and never
/// serialised.
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch<T>(pub(crate) T);

impl<T> PartialEq for Scratch<T> {
    fn eq(&self, _other: &Self) -> bool {
        true
    }
}

/// The range a forecast is kept in (a speed is not negative).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Bounds {
    /// Lowest value (default `-inf`).
    pub min: f64,
    /// Highest value (default `+inf`).
    pub max: f64,
}

impl Default for Bounds {
    fn default() -> Self {
        Self {
            min: f64::NEG_INFINITY,
            max: f64::INFINITY,
        }
    }
}

impl Bounds {
    /// `min..=max`.
    pub fn new(min: f64, max: f64) -> Self {
        Self { min, max }
    }

    /// Checks `min <= max` (neither NaN).
    ///
    /// # Errors
    /// [`MpcError::Setting`] naming `{what}.bounds`.
    pub fn validate(&self, what: &str) -> Result<(), MpcError> {
        if self.min.is_nan() || self.max.is_nan() || self.min > self.max {
            return Err(setting(
                format!("{what}.bounds"),
                format!("{}..={}", self.min, self.max),
                "bounds must satisfy min <= max",
            ));
        }
        Ok(())
    }

    /// `v` clamped into the bounds.
    pub fn clamp(&self, v: f64) -> f64 {
        v.max(self.min).min(self.max)
    }
}

/// Checks a step duration.
fn check_step(what: &str, step_s: f64) -> Result<(), MpcError> {
    if !(step_s.is_finite() && step_s > 0.0) {
        return Err(setting(
            format!("{what}.step_s"),
            step_s,
            "the step duration must be finite and positive",
        ));
    }
    Ok(())
}

/// The current rate of change of `recent` per step (0 with a single value).
fn increment(recent: &[f64]) -> f64 {
    match recent {
        [.., before, now] => now - before,
        _ => 0.0,
    }
}

/// Hold the current value.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Hold;

impl Forecaster for Hold {
    fn forecast(&mut self, recent: &[f64], out: &mut [f64]) {
        let v = recent.last().copied().unwrap_or(f64::NAN);
        out.fill(v);
    }
}

/// The paper's exponential decay (eqs. 18-19) of the current value, with its time-constant
/// table.
#[derive(Debug, Clone, PartialEq)]
pub struct ExpDecay {
    table: DecayTable,
    step_s: f64,
}

impl ExpDecay {
    /// The decay with `table` over steps of `step_s` seconds.
    ///
    /// # Errors
    /// [`MpcError::Setting`] for a bad table or step.
    pub fn new(table: DecayTable, step_s: f64) -> Result<Self, MpcError> {
        table.validate()?;
        check_step("exp_decay", step_s)?;
        Ok(Self { table, step_s })
    }
}

impl Forecaster for ExpDecay {
    fn forecast(&mut self, recent: &[f64], out: &mut [f64]) {
        let v = recent.last().copied().unwrap_or(f64::NAN);
        self.table.predict_into(v, self.step_s, out);
    }
}

/// Constant acceleration: the current increment per step, `v(j) - v(j - 1)`, continues,
/// `out[i] = v(j) + i (v(j) - v(j - 1))`, kept in the bounds (at the start of a run, with no
/// previous value, the value is held).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ConstantAcceleration {
    bounds: Bounds,
}

impl ConstantAcceleration {
    /// The extrapolation kept in `bounds`.
    ///
    /// # Errors
    /// [`MpcError::Setting`] for bad bounds.
    pub fn new(bounds: Bounds) -> Result<Self, MpcError> {
        bounds.validate("constant_acceleration")?;
        Ok(Self { bounds })
    }
}

impl Forecaster for ConstantAcceleration {
    fn forecast(&mut self, recent: &[f64], out: &mut [f64]) {
        let v = recent.last().copied().unwrap_or(f64::NAN);
        let dv = increment(recent);
        let mut value = v;
        for (i, o) in out.iter_mut().enumerate() {
            if i > 0 {
                value = self.bounds.clamp(value + dv);
            }
            *o = value;
        }
    }

    fn history(&self) -> usize {
        2
    }
}

/// Decaying acceleration: the current increment decays exponentially with time constant
/// `time_constant_s`, `out[i] = out[i - 1] + dv exp(-(i - 1) step_s / T)`, kept in the bounds.
/// `T = +inf` is [`ConstantAcceleration`]; a small `T` tends to [`Hold`] after one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecayingAcceleration {
    ratio: f64,
    bounds: Bounds,
}

impl DecayingAcceleration {
    /// The decay of the increment with `time_constant_s` over steps of `step_s` seconds.
    ///
    /// # Errors
    /// [`MpcError::Setting`] for a time constant that is not positive, a bad step or bounds.
    pub fn new(time_constant_s: f64, step_s: f64, bounds: Bounds) -> Result<Self, MpcError> {
        if time_constant_s.is_nan() || time_constant_s <= 0.0 {
            return Err(setting(
                "decaying_acceleration.time_constant_s",
                time_constant_s,
                "the time constant must be positive (+inf keeps the acceleration)",
            ));
        }
        check_step("decaying_acceleration", step_s)?;
        bounds.validate("decaying_acceleration")?;
        Ok(Self {
            ratio: (-step_s / time_constant_s).exp(),
            bounds,
        })
    }
}

impl Forecaster for DecayingAcceleration {
    fn forecast(&mut self, recent: &[f64], out: &mut [f64]) {
        let v = recent.last().copied().unwrap_or(f64::NAN);
        let mut dv = increment(recent);
        let mut value = v;
        for (i, o) in out.iter_mut().enumerate() {
            if i > 0 {
                value = self.bounds.clamp(value + dv);
                dv *= self.ratio;
            }
            *o = value;
        }
    }

    fn history(&self) -> usize {
        2
    }
}

/// The true future of the channel (an oracle): [`ChannelPredictor`] copies the true inputs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Preview;

impl Forecaster for Preview {
    fn forecast(&mut self, recent: &[f64], out: &mut [f64]) {
        for (o, &v) in out.iter_mut().zip(recent) {
            *o = v;
        }
    }

    fn is_oracle(&self) -> bool {
        true
    }
}

/// A forecaster as configuration (RON, JSON): every built-in one, fitted models included.
/// [`PredictorSpec::build`] validates it and gives the forecaster; [`PredictorSpec::on`] the
/// predictor on a channel.
///
/// ```
/// use lifedrive_mpc::{Forecaster, PredictorSpec};
///
/// let spec: PredictorSpec = ron::from_str(
///     "DecayingAcceleration(time_constant_s: 3.0, step_s: 1.0, bounds: (min: 0.0))",
/// )?;
/// let mut f = spec.build()?;
/// let mut out = [0.0; 3];
/// f.forecast(&[10.0, 11.0], &mut out);
/// assert_eq!(out[0], 11.0);
/// assert!(out[2] > 12.0 && out[2] < 13.0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum PredictorSpec {
    /// [`Hold`].
    Hold,
    /// [`ExpDecay`]: eqs. (18)-(19).
    ExpDecay {
        /// The time-constant table (default: the paper's).
        #[serde(default)]
        table: DecayTable,
        /// Step duration in seconds.
        step_s: f64,
    },
    /// [`ConstantAcceleration`].
    ConstantAcceleration {
        /// The range of the forecast.
        #[serde(default)]
        bounds: Bounds,
    },
    /// [`DecayingAcceleration`].
    DecayingAcceleration {
        /// Time constant of the increment's decay in seconds.
        time_constant_s: f64,
        /// Step duration in seconds.
        step_s: f64,
        /// The range of the forecast.
        #[serde(default)]
        bounds: Bounds,
    },
    /// A fitted [`MarkovChain`].
    Markov(MarkovChain),
    /// A fitted [`Arx`] model.
    Arx(Arx),
    /// A fitted [`DirectArx`] model (one regression per step ahead).
    DirectArx(DirectArx),
    /// [`Preview`]: the true future (an oracle).
    PerfectPreview,
}

impl PredictorSpec {
    /// The forecaster, validated.
    ///
    /// # Errors
    /// [`MpcError::Setting`] or [`MpcError::Training`] naming what is wrong.
    pub fn build(&self) -> Result<Box<dyn Forecaster + Send>, MpcError> {
        Ok(match self {
            Self::Hold => Box::new(Hold),
            Self::ExpDecay { table, step_s } => Box::new(ExpDecay::new(table.clone(), *step_s)?),
            Self::ConstantAcceleration { bounds } => Box::new(ConstantAcceleration::new(*bounds)?),
            Self::DecayingAcceleration {
                time_constant_s,
                step_s,
                bounds,
            } => Box::new(DecayingAcceleration::new(
                *time_constant_s,
                *step_s,
                *bounds,
            )?),
            Self::Markov(chain) => {
                chain.validate()?;
                Box::new(chain.clone())
            }
            Self::Arx(model) => {
                model.validate()?;
                Box::new(model.clone())
            }
            Self::DirectArx(model) => {
                model.validate()?;
                Box::new(model.clone())
            }
            Self::PerfectPreview => Box::new(Preview),
        })
    }

    /// The predictor of `channel` with this forecaster.
    ///
    /// # Errors
    /// As [`PredictorSpec::build`].
    pub fn on<C>(
        &self,
        channel: C,
    ) -> Result<ChannelPredictor<Box<dyn Forecaster + Send>, C>, MpcError> {
        Ok(ChannelPredictor::new(self.build()?, channel))
    }

    /// A short name (`hold`, `exp-decay`, `markov`, ...), for reports.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Hold => "hold",
            Self::ExpDecay { .. } => "exp-decay",
            Self::ConstantAcceleration { .. } => "constant-acceleration",
            Self::DecayingAcceleration { .. } => "decaying-acceleration",
            Self::Markov(_) => "markov",
            Self::Arx(_) => "arx",
            Self::DirectArx(_) => "direct-arx",
            Self::PerfectPreview => "perfect-preview",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinematic_forecasts() -> Result<(), MpcError> {
        let mut out = [0.0; 4];
        ConstantAcceleration::new(Bounds::new(0.0, 12.5))?.forecast(&[9.0, 10.0], &mut out);
        assert_eq!(out, [10.0, 11.0, 12.0, 12.5]);
        ConstantAcceleration::default().forecast(&[3.0], &mut out);
        assert_eq!(out, [3.0; 4]);
        let mut d = DecayingAcceleration::new(1.0, 1.0, Bounds::default())?;
        d.forecast(&[0.0, 1.0], &mut out);
        let r = (-1.0f64).exp();
        assert_eq!(out[..3], [1.0, 2.0, 2.0 + r]);
        assert!((out[3] - (2.0 + r + r * r)).abs() < 1e-15);
        let mut inf = DecayingAcceleration::new(f64::INFINITY, 1.0, Bounds::default())?;
        inf.forecast(&[0.0, 1.0], &mut out);
        assert_eq!(out, [1.0, 2.0, 3.0, 4.0]);
        Hold.forecast(&[1.0, 2.0], &mut out);
        assert_eq!(out, [2.0; 4]);
        Ok(())
    }

    #[test]
    fn bad_settings_name_the_field() {
        let e = DecayingAcceleration::new(0.0, 1.0, Bounds::default()).err();
        assert_eq!(
            e.map(|e| e.to_string()).as_deref(),
            Some(
                "setting `decaying_acceleration.time_constant_s` = 0: the time constant must be \
                 positive (+inf keeps the acceleration)"
            )
        );
        let e = ConstantAcceleration::new(Bounds::new(1.0, 0.0)).err();
        assert_eq!(
            e.map(|e| e.to_string()).as_deref(),
            Some("setting `constant_acceleration.bounds` = 1..=0: bounds must satisfy min <= max")
        );
    }

    #[test]
    fn channel_predictor_keeps_stage_zero_and_derives() -> Result<(), MpcError> {
        let mut p = ChannelPredictor::new(
            ConstantAcceleration::default(),
            crate::Field::new(
                |w: &(f64, f64)| w.0,
                |w: &mut (f64, f64), v| *w = (v, 2.0 * v),
            ),
        );
        assert_eq!(Predictor::<(f64, f64)>::history(&p), 2);
        let mut out = [(0.0, 0.0); 3];
        p.predict(7, &[(1.0, 5.0), (2.0, 5.0)], &mut out);
        assert_eq!(out, [(2.0, 5.0), (3.0, 6.0), (4.0, 8.0)]);
        Ok(())
    }
}
