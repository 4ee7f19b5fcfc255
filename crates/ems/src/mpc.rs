//! The receding-horizon strategy: the stepwise DP model inside `lifedrive-mpc`, with a predictor
//! that builds the stage tables of the predicted requests.

use std::time::Instant;

use lifedrive_mpc::{DecayTable, Forecaster, Predictor};
use lifedrive_powertrain::{Vehicle, WheelRequest};

use crate::EmsError;
use crate::controller::Speed4eController;
use crate::ems::Ems;
use crate::result::{EmsResult, SolveTimes, StrategyKind};
use crate::settings::{MpcOptions, Prediction, SpeedPrediction, Weights};
use crate::tables::{Stage, StageBuilder, StageTables};

/// Predicts the horizon's stages, tables included.
///
/// Stage 0 of every horizon is the current step, whose request is measured: its table is the
/// true one. The predicted stages get their own tables, built with the same builder as the
/// offline tables (one per-speed slice each; with the speed held, a request equal to the
/// previous stage's reuses its table).
pub(crate) struct StagePredictor<'a> {
    builder: StageBuilder<'a>,
    vehicle: &'a Vehicle,
    mode: Mode,
    table: DecayTable,
    speed: SpeedPrediction,
    /// The speed forecaster of [`Prediction::Speed`].
    forecaster: Option<Box<dyn Forecaster + Send>>,
    /// Recent measured speeds and the forecast (reused).
    recent: Vec<f64>,
    values: Vec<f64>,
}

/// The predictor's kind (the decay table and speed mode are fields, so nothing is cloned per
/// step).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    ExpDecay,
    PerfectPreview,
    HoldLast,
    /// A speed forecast, the requests derived through the road load.
    Speed,
}

/// What the predicted stages take from the current one.
#[derive(Debug, Clone, Copy)]
struct Current {
    step: usize,
    time_s: f64,
    dt_s: f64,
    speed_m_s: f64,
    grade: f64,
    torque_nm: f64,
}

impl<'a> StagePredictor<'a> {
    /// The predictor of `prediction`, building its tables with `builder`.
    pub(crate) fn new(
        builder: StageBuilder<'a>,
        vehicle: &'a Vehicle,
        prediction: &Prediction,
    ) -> Result<Self, EmsError> {
        let mut forecaster = None;
        let (mode, table, speed) = match prediction {
            Prediction::ExpDecay { table, speed } => (Mode::ExpDecay, table.clone(), *speed),
            Prediction::PerfectPreview => (
                Mode::PerfectPreview,
                DecayTable::paper(),
                SpeedPrediction::Hold,
            ),
            Prediction::HoldLast => (Mode::HoldLast, DecayTable::paper(), SpeedPrediction::Hold),
            Prediction::Speed(spec) => {
                let f = spec.build()?;
                let mode = if f.is_oracle() {
                    Mode::PerfectPreview
                } else {
                    Mode::Speed
                };
                forecaster = Some(f);
                (mode, DecayTable::paper(), SpeedPrediction::Hold)
            }
        };
        Ok(Self {
            builder,
            vehicle,
            mode,
            table,
            speed,
            forecaster,
            recent: Vec::new(),
            values: Vec::new(),
        })
    }

    /// Operating points evaluated for the predicted stages so far.
    pub(crate) fn operating_points(&self) -> u64 {
        self.builder.operating_points
    }

    /// The requests of an exp-decay horizon, written into `out[1..]`.
    fn decay(&mut self, out: &mut [Stage]) {
        let Some((first, rest)) = out.split_first_mut() else {
            return;
        };
        let current = Current {
            step: first.step,
            time_s: first.time_s,
            dt_s: first.dt_s,
            speed_m_s: first.speed_m_s,
            grade: first.grade,
            torque_nm: first.request.torque_nm,
        };
        let (table, speed) = (&self.table, self.speed);
        let m0 = current.torque_nm;
        let dt = current.dt_s;
        let r = self.vehicle.wheel_radius_m;
        let mut speed_m_s = current.speed_m_s;
        let mut torque_nm = m0;
        let mut previous: &Stage = first;
        for (i, stage) in rest.iter_mut().enumerate() {
            let ahead = i + 1;
            if speed == SpeedPrediction::Dynamics && speed_m_s > 0.0 {
                // Eq. (1) at zero acceleration is the resistance at this speed.
                let resist = self
                    .vehicle
                    .wheel_request(speed_m_s, 0.0, current.grade)
                    .map(|w| w.force_n)
                    .unwrap_or(0.0);
                let a =
                    (torque_nm / r - resist) / (self.vehicle.mass_factor * self.vehicle.mass_kg);
                speed_m_s = (speed_m_s + a * dt).max(0.0);
            }
            torque_nm = table.predict(m0, ahead, dt);
            if speed_m_s == 0.0 {
                torque_nm = 0.0;
            }
            let w = speed_m_s / r;
            let request = WheelRequest {
                speed_rad_s: w,
                torque_nm,
                power_w: torque_nm * w,
                force_n: torque_nm / r,
            };
            fill_predicted(
                &mut self.builder,
                Ok(request),
                (speed_m_s, current.grade),
                previous,
                stage,
            );
            stage.step = current.step + ahead;
            stage.time_s = current.time_s + ahead as f64 * dt;
            previous = stage;
        }
    }
}

/// Fills a predicted stage for `request` at `(speed, grade)`, reusing the previous stage's
/// table for an equal request. A request that cannot be made (a non-finite forecast) or a stage
/// that is not feasible keeps all entries infeasible, and the horizon falls back.
fn fill_predicted(
    builder: &mut StageBuilder<'_>,
    request: Result<WheelRequest, lifedrive_powertrain::Error>,
    (speed_m_s, grade): (f64, f64),
    previous: &Stage,
    stage: &mut Stage,
) {
    let dt = previous.dt_s;
    match request {
        Ok(request) if request == previous.request => stage.clone_from(previous),
        Ok(request) => {
            stage.speed_m_s = speed_m_s;
            stage.grade = grade;
            if builder.fill(&request, dt, stage).is_err() {
                infeasible(stage);
            }
        }
        Err(_) => {
            stage.clone_from(previous);
            stage.speed_m_s = speed_m_s;
            // Never equal to a request, so no later stage reuses this table.
            stage.request.speed_rad_s = f64::NAN;
            infeasible(stage);
        }
    }
}

/// Marks every control of `stage` infeasible.
fn infeasible(stage: &mut Stage) {
    stage
        .entries
        .iter_mut()
        .for_each(|e| *e = crate::tables::Entry::INFEASIBLE);
}

impl StagePredictor<'_> {
    /// The stages of a speed forecast, written into `out[1..]` (`out[0]` the current stage).
    fn speed(&mut self, known: &[Stage], out: &mut [Stage]) {
        let Self {
            builder,
            vehicle,
            forecaster,
            recent,
            values,
            ..
        } = self;
        let (Some(current), Some(forecaster)) = (known.last(), forecaster.as_mut()) else {
            return;
        };
        let Some((first, rest)) = out.split_first_mut() else {
            return;
        };
        first.clone_from(current);
        recent.clear();
        recent.extend(known.iter().map(|s| s.speed_m_s));
        // One value past the horizon, for the last stage's centred difference.
        values.clear();
        values.resize(rest.len() + 2, 0.0);
        forecaster.forecast(recent, values);
        let dt = current.dt_s;
        let mut previous: &Stage = first;
        for (i, stage) in rest.iter_mut().enumerate() {
            let ahead = i + 1;
            let at = |k: usize| values.get(k).copied().unwrap_or(f64::NAN);
            let v = at(ahead).max(0.0);
            let mut a = (at(ahead + 1) - at(ahead - 1)) / (2.0 * dt);
            if v == 0.0 {
                a = a.max(0.0);
            }
            let request = vehicle.wheel_request(v, a, current.grade);
            fill_predicted(builder, request, (v, current.grade), previous, stage);
            stage.step = current.step + ahead;
            stage.time_s = current.time_s + ahead as f64 * dt;
            previous = stage;
        }
    }
}

impl Predictor<Stage> for StagePredictor<'_> {
    fn predict(&mut self, _step: usize, known: &[Stage], out: &mut [Stage]) {
        match self.mode {
            Mode::PerfectPreview => {
                // An oracle sees the true stages from the current step on.
                for (o, s) in out.iter_mut().zip(known) {
                    o.clone_from(s);
                }
            }
            Mode::HoldLast => {
                if let Some(current) = known.last() {
                    for (i, o) in out.iter_mut().enumerate() {
                        o.clone_from(current);
                        o.step = current.step + i;
                        o.time_s = current.time_s + i as f64 * current.dt_s;
                    }
                }
            }
            Mode::ExpDecay => {
                let Some(current) = known.last() else {
                    return;
                };
                if let Some(o) = out.first_mut() {
                    o.clone_from(current);
                }
                self.decay(out);
            }
            Mode::Speed => self.speed(known, out),
        }
    }

    fn is_oracle(&self) -> bool {
        self.mode == Mode::PerfectPreview
    }

    fn history(&self) -> usize {
        self.forecaster.as_ref().map_or(1, |f| f.history().max(1))
    }

    fn reset(&mut self) {
        if let Some(f) = self.forecaster.as_mut() {
            f.reset();
        }
    }
}

/// Runs the receding-horizon strategy: the recorded cycle replayed through a
/// [`Speed4eController`], step by step (an oracle predictor reads the true stages ahead).
pub(crate) fn run(
    ems: &Ems,
    tables: &StageTables,
    weights: &Weights,
    options: &MpcOptions,
) -> Result<EmsResult, EmsError> {
    let started = Instant::now();
    // A horizon longer than the cycle gives the same controls as one as long as the cycle
    // (checked first, so that the options' errors are those the caller wrote).
    options.validate()?;
    let options = &options.clamped(tables.len());
    let mut controller = Speed4eController::new(ems, weights, options, tables.step_s())?;
    let stages = tables.stages();
    controller.start(Some(stages.len()))?;
    let mut controls = Vec::with_capacity(stages.len());
    let mut solve_times = Vec::with_capacity(stages.len());
    let (mut evaluations, mut fallbacks) = (0, 0);
    for (j, stage) in stages.iter().enumerate() {
        let command = controller.decide(stage, stages.get(j..).unwrap_or_default())?;
        controls.push(command.control);
        evaluations += command.evaluations;
        if command.fallback().is_some() {
            fallbacks += 1;
        }
        if command.horizon > 0 {
            solve_times.push(command.solve_s);
        }
    }
    let runtime_s = started.elapsed().as_secs_f64();
    let mut result = ems.evaluate(
        tables,
        &controls,
        weights,
        StrategyKind::Mpc,
        runtime_s,
        evaluations + controller.predicted_operating_points(),
    )?;
    result.fallbacks = fallbacks;
    result.solve_times = Some(SolveTimes::of(&mut solve_times));
    Ok(result)
}

/// Bytes a controller with horizon `m_p` holds: the predicted stages' tables and the horizon
/// solver (stored cost-to-go and policy of every stage of the horizon).
pub(crate) fn controller_bytes(layout: crate::ControlLayout, m_p: usize) -> u64 {
    let solver = crate::model::stepwise_problem(layout, lifedrive_dp::Storage::Full, Some(1))
        .map_or(u64::MAX, |p| p.memory_estimate(m_p).total_bytes);
    (m_p as u64)
        .saturating_mul(crate::memory::stage_bytes(layout))
        .saturating_add(solver)
}
