//! The predicted stages of a receding horizon: the predictor that builds the stage tables of the
//! predicted requests (the controller's), and its forecast error on a recorded cycle.

use lifedrive_mpc::{DecayTable, Forecaster, InfeasibleScenario, Predictor};
use lifedrive_powertrain::{Vehicle, WheelRequest};

use crate::EmsError;
use crate::ems::Ems;
use crate::settings::{Prediction, ScenarioGap, SpeedPrediction, StageScenarios};
use crate::tables::{HeldSpeed, Stage, StageBuilder, StageTables};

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
    /// The speed forecaster of [`Prediction::Speed`] and [`Prediction::SampleSpeed`].
    forecaster: Option<Box<dyn Forecaster + Send>>,
    /// Recent measured speeds and the forecast (reused).
    recent: Vec<f64>,
    values: Vec<f64>,
    /// What the predicted stages at the held speed share ([`StageBuilder::fill_held`]).
    held: HeldSpeed,
    /// The expected-cost stages of [`Prediction::SampleSpeedScenarios`].
    scenarios: Option<Scenarios>,
    /// The speed paths of [`Prediction::SampleSpeedPaths`] and
    /// [`Prediction::SampleSpeedEmpiricalPaths`].
    paths: Option<Paths>,
    /// The scenario being predicted (none: the forecast).
    path: Option<usize>,
}

/// The scenarios of [`Prediction::SampleSpeedPaths`] and
/// [`Prediction::SampleSpeedEmpiricalPaths`].
struct Paths {
    /// Per scenario, the offset of the samples 1, 2, ... steps ahead (the last holds beyond);
    /// empty for none (the Gauss-Hermite point `z = 0`).
    offsets: Vec<Vec<f64>>,
    /// Whether the forecast is clipped at 0 before the offset is added (the empirical paths
    /// are errors of the clipped forecast).
    clip: bool,
    /// The scenarios' weights (the controller reads them).
    weights: Vec<f64>,
    /// What the controller does with a scenario that cannot be followed.
    infeasible: InfeasibleScenario,
}

/// The scenarios of [`Prediction::SampleSpeedScenarios`] and their working memory.
struct Scenarios {
    /// The spread of each of the first stages' increment, m/s.
    spread_m_s: Vec<f64>,
    /// Gauss-Hermite points and weights.
    nodes: &'static [(f64, f64)],
    /// What a control takes in a scenario where it is infeasible.
    gap: ScenarioGap,
    /// One stage per scenario (reused).
    stages: Vec<Stage>,
    /// [`mark_pareto`]'s working memory.
    pareto: Vec<(f64, f64, usize)>,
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
    /// A forecast of the sampled speeds, each stage the step between two samples.
    SampleSpeed,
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
        let mut scenarios = None;
        let mut paths = None;
        let (mode, table, speed) = match prediction {
            Prediction::ExpDecay { table, speed } => (Mode::ExpDecay, table.clone(), *speed),
            Prediction::PerfectPreview => (
                Mode::PerfectPreview,
                DecayTable::paper(),
                SpeedPrediction::Hold,
            ),
            Prediction::HoldLast => (Mode::HoldLast, DecayTable::paper(), SpeedPrediction::Hold),
            Prediction::Speed(spec) | Prediction::SampleSpeed(spec) => {
                let f = spec.build()?;
                let mode = if f.is_oracle() {
                    Mode::PerfectPreview
                } else if matches!(prediction, Prediction::SampleSpeed(_)) {
                    Mode::SampleSpeed
                } else {
                    Mode::Speed
                };
                forecaster = Some(f);
                (mode, DecayTable::paper(), SpeedPrediction::Hold)
            }
            Prediction::SampleSpeedScenarios {
                spec,
                scenarios: plan,
            } => {
                plan.validate()?;
                let (mode, f) = sample_forecaster(spec)?;
                forecaster = Some(f);
                scenarios = Some(Scenarios {
                    spread_m_s: plan.spread_m_s.clone(),
                    nodes: StageScenarios::nodes(plan.points)?,
                    gap: plan.gap,
                    stages: Vec::new(),
                    pareto: Vec::new(),
                });
                (mode, DecayTable::paper(), SpeedPrediction::Hold)
            }
            Prediction::SampleSpeedPaths { spec, paths: plan } => {
                plan.validate()?;
                let (mode, f) = sample_forecaster(spec)?;
                forecaster = Some(f);
                let nodes = StageScenarios::nodes(plan.points)?;
                // The truth has no scenarios.
                paths = (mode == Mode::SampleSpeed).then(|| Paths {
                    offsets: nodes
                        .iter()
                        .map(|&(z, _)| {
                            if z == 0.0 {
                                Vec::new()
                            } else {
                                plan.offset_m_s.iter().map(|s| z * s).collect()
                            }
                        })
                        .collect(),
                    clip: false,
                    weights: nodes.iter().map(|n| n.1).collect(),
                    infeasible: InfeasibleScenario::Infinite,
                });
                (mode, DecayTable::paper(), SpeedPrediction::Hold)
            }
            Prediction::SampleSpeedEmpiricalPaths { spec, paths: plan } => {
                plan.validate()?;
                let (mode, f) = sample_forecaster(spec)?;
                forecaster = Some(f);
                paths = (mode == Mode::SampleSpeed).then(|| Paths {
                    offsets: plan
                        .scenarios
                        .iter()
                        .map(|s| s.path.iter().map(|x| plan.scale * x).collect())
                        .collect(),
                    clip: true,
                    weights: plan.scenarios.iter().map(|s| s.weight).collect(),
                    infeasible: plan.infeasible,
                });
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
            held: HeldSpeed::default(),
            scenarios,
            paths,
            path: None,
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
            // With the speed held every stage of the horizon shares it: fill incrementally.
            let held = (speed == SpeedPrediction::Hold).then_some(&mut self.held);
            fill_predicted(
                &mut self.builder,
                held,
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

/// The forecaster of a sampled-speed prediction and its mode (an oracle sees the true stages).
fn sample_forecaster(
    spec: &lifedrive_mpc::PredictorSpec,
) -> Result<(Mode, Box<dyn Forecaster + Send>), EmsError> {
    let f = spec.build()?;
    let mode = if f.is_oracle() {
        Mode::PerfectPreview
    } else {
        Mode::SampleSpeed
    };
    Ok((mode, f))
}

/// Fills a predicted stage for `request` at `(speed, grade)`, reusing the previous stage's
/// table for an equal request (and, given `held`, what the stages at one speed share). A
/// request that cannot be made (a non-finite forecast) or a stage that is not feasible keeps all
/// entries infeasible, and the horizon falls back.
fn fill_predicted(
    builder: &mut StageBuilder<'_>,
    held: Option<&mut HeldSpeed>,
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
            let filled = match held {
                Some(held) => builder.fill_held(held, &request, dt, stage),
                None => builder.fill(&request, dt, stage),
            };
            if filled.is_err() {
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
    stage.forget_front();
    stage
        .entries
        .iter_mut()
        .for_each(|e| *e = crate::tables::Entry::INFEASIBLE);
}

impl StagePredictor<'_> {
    /// The stages of a speed forecast, written into `out[1..]` (`out[0]` the current stage).
    ///
    /// [`Mode::Speed`] forecasts the steps' mean speeds (one value past the horizon, for the
    /// last stage's centred difference). [`Mode::SampleSpeed`] forecasts the cycle's samples:
    /// the forecaster sees the samples of the measured stages (each one's start, then the
    /// current one's end) and predicted stage `i` runs from predicted sample `i - 1` to `i`.
    fn speed(&mut self, known: &[Stage], out: &mut [Stage]) {
        let samples = self.mode == Mode::SampleSpeed;
        let Self {
            builder,
            vehicle,
            forecaster,
            recent,
            values,
            scenarios,
            paths,
            path,
            ..
        } = self;
        let (Some(current), Some(forecaster)) = (known.last(), forecaster.as_mut()) else {
            return;
        };
        let Some((first, rest)) = out.split_first_mut() else {
            return;
        };
        first.clone_from(current);
        let vehicle: &Vehicle = vehicle;
        recent.clear();
        if samples {
            recent.extend(known.iter().map(|s| end_samples(vehicle, s).0));
            recent.push(end_samples(vehicle, current).1);
        } else {
            recent.extend(known.iter().map(|s| s.speed_m_s));
        }
        values.clear();
        values.resize(rest.len() + if samples { 1 } else { 2 }, 0.0);
        forecaster.forecast(recent, values);
        // A scenario of the speed paths: the forecast moved by its offsets.
        if let Some((paths, offsets)) = paths
            .as_ref()
            .filter(|_| samples)
            .and_then(|p| Some((p, p.offsets.get((*path)?)?)))
            .filter(|(_, o)| !o.is_empty())
        {
            let last = offsets.last().copied().unwrap_or(0.0);
            for (i, v) in values.iter_mut().enumerate().skip(1) {
                let offset = offsets.get(i - 1).copied().unwrap_or(last);
                if paths.clip {
                    *v = v.max(0.0) + offset;
                } else {
                    *v += offset;
                }
            }
        }
        let dt = current.dt_s;
        let mut previous: &Stage = first;
        // An expected-cost stage's table is not that of its request: the next stage must not
        // reuse it for an equal request.
        let mut averaged = false;
        for (i, stage) in rest.iter_mut().enumerate() {
            let ahead = i + 1;
            let at = |k: usize| values.get(k).copied().unwrap_or(f64::NAN);
            let (ends, (v, a)) = if samples {
                let (v0, v1) = (at(ahead - 1).max(0.0), at(ahead).max(0.0));
                ((v0, v1), (0.5 * (v0 + v1), (v1 - v0) / dt))
            } else {
                let v = at(ahead).max(0.0);
                let a = (at(ahead + 1) - at(ahead - 1)) / (2.0 * dt);
                ((v, v), (v, if v == 0.0 { a.max(0.0) } else { a }))
            };
            let request = vehicle.wheel_request(v, a, current.grade);
            match request {
                Ok(r) if averaged && r == previous.request => {
                    stage.speed_m_s = v;
                    stage.grade = current.grade;
                    if builder.fill(&r, dt, stage).is_err() {
                        infeasible(stage);
                    }
                }
                _ => fill_predicted(builder, None, request, (v, current.grade), previous, stage),
            }
            averaged = false;
            if let Some(plan) = scenarios.as_mut()
                && let Some(&spread) = plan.spread_m_s.get(i)
                && samples
                && spread > 0.0
            {
                expect_stage(builder, vehicle, plan, spread, ends, current.grade, stage);
                averaged = true;
            }
            stage.step = current.step + ahead;
            stage.time_s = current.time_s + ahead as f64 * dt;
            previous = stage;
        }
    }
}

/// Replaces `stage`'s table (built for the forecast, running from sample `v0` to `v1`) by the
/// expected table over the scenarios of [`StageScenarios`]: the end sample moved by `z_k spread`,
/// each control's energy, damage increments and fatigue term the weighted mean over the
/// scenarios (where it is infeasible or has another EM1 torque, as [`ScenarioGap`] says; a
/// control infeasible at the forecast stays so), the Pareto marks recomputed.
fn expect_stage(
    builder: &mut StageBuilder<'_>,
    vehicle: &Vehicle,
    plan: &mut Scenarios,
    spread: f64,
    (v0, v1): (f64, f64),
    grade: f64,
    stage: &mut Stage,
) {
    if !stage.entries.iter().any(|e| e.is_feasible()) {
        return;
    }
    let dt = stage.dt_s;
    let Scenarios {
        nodes,
        gap,
        stages,
        pareto,
        ..
    } = plan;
    // The scenario closest to the forecast stands for it (z = 0 for an odd count).
    let centre = nodes
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.0.abs().total_cmp(&b.1.0.abs()))
        .map_or(0, |(k, _)| k);
    if stages.len() < nodes.len() {
        stages.resize_with(nodes.len(), Stage::default);
    }
    for (k, (&(z, _), s)) in nodes.iter().zip(stages.iter_mut()).enumerate() {
        if k == centre {
            continue;
        }
        let end = (v1 + z * spread).max(0.0);
        let (v, a) = (0.5 * (v0 + end), (end - v0) / dt);
        s.speed_m_s = v;
        s.grade = grade;
        let built = vehicle
            .wheel_request(v, a, grade)
            .map_err(EmsError::from)
            .and_then(|r| builder.fill(&r, dt, s));
        if built.is_err() {
            infeasible(s);
        }
    }
    let w_centre = nodes.get(centre).map_or(1.0, |n| n.1);
    for (c, e) in stage.entries.iter_mut().enumerate() {
        if !e.is_feasible() {
            continue;
        }
        let values = |o: &crate::tables::Entry| {
            [
                o.energy_j,
                o.fatigue_sq,
                o.sun_damage,
                o.pinion_damage,
                o.sun_bending,
                o.pinion_bending,
            ]
        };
        let mut w_sum = w_centre;
        let mut sum = values(e).map(|x| w_centre * x);
        let mut lost = false;
        for (k, (&(_, w), s)) in nodes.iter().zip(stages.iter()).enumerate() {
            if k == centre {
                continue;
            }
            let o = s
                .entries
                .get(c)
                .filter(|o| o.is_feasible() && o.em1_torque_nm == e.em1_torque_nm);
            let x = match (o, *gap) {
                (Some(o), _) => values(o),
                (None, ScenarioGap::Forecast) => values(e),
                (None, ScenarioGap::Skip) => continue,
                (None, ScenarioGap::Infeasible) => {
                    lost = true;
                    break;
                }
            };
            w_sum += w;
            for (acc, x) in sum.iter_mut().zip(x) {
                *acc += w * x;
            }
        }
        if lost {
            *e = crate::tables::Entry::INFEASIBLE;
            continue;
        }
        let [energy, fatigue, sun, pinion, sun_b, pinion_b] = sum.map(|x| x / w_sum);
        e.energy_j = energy;
        e.fatigue_sq = fatigue;
        e.sun_damage = sun;
        e.pinion_damage = pinion;
        e.sun_bending = sun_b;
        e.pinion_bending = pinion_b;
        e.pareto = false;
    }
    // Controls: neutral, then n per gear.
    let n = stage.entries.len().saturating_sub(1) / 2;
    stage.mark_front(n, pareto);
}

/// The spread (root-mean-square) of the forecast error of the increment `v_i - v_{i-1}` of
/// the sampled speeds `i = 1..=stages` steps ahead (`v_0` the measured sample), of `spec`
/// replayed on `series` (sampled speeds, e.g. [`crate::trip_sample_speeds`] of the training
/// trips) as the controller calls it: the [`StageScenarios::spread_m_s`] of a
/// [`Prediction::SampleSpeedScenarios`].
///
/// # Errors
/// [`EmsError::Mpc`] for a forecaster that does not build; [`EmsError::Setting`] naming
/// `stages` for 0 or series too short to compare any forecast.
pub fn sample_increment_spread(
    spec: &lifedrive_mpc::PredictorSpec,
    series: &[Vec<f64>],
    stages: usize,
) -> Result<Vec<f64>, EmsError> {
    error_spread(spec, series, stages, true)
}

/// The spread (root-mean-square) of the forecast error of the sampled speeds themselves,
/// `max(0, forecast v_i) - v_i` for `i = 1..=stages` steps ahead, of `spec` replayed on `series`
/// as the controller calls it: the [`SpeedPaths::offset_m_s`](crate::SpeedPaths::offset_m_s)
/// of a [`Prediction::SampleSpeedPaths`] at scale 1.
///
/// # Errors
/// As [`sample_increment_spread`].
pub fn sample_forecast_spread(
    spec: &lifedrive_mpc::PredictorSpec,
    series: &[Vec<f64>],
    stages: usize,
) -> Result<Vec<f64>, EmsError> {
    error_spread(spec, series, stages, false)
}

/// The forecast-error paths of `spec` replayed on `series` (sampled speeds, e.g.
/// [`crate::trip_sample_speeds`] of the training trips) as the controller calls it: one path per
/// measured sample that has `stages` samples after it, entry `i` the recorded sample `i + 1`
/// steps ahead less the forecast clipped at 0 (so `max(0, forecast) + path` is the record). For
/// [`lifedrive_mpc::cluster_paths`] and the [`EmpiricalPaths::scenarios`](crate::EmpiricalPaths)
/// of a [`Prediction::SampleSpeedEmpiricalPaths`]. The perfect preview's paths are zero.
///
/// # Errors
/// As [`sample_increment_spread`].
pub fn sample_forecast_residuals(
    spec: &lifedrive_mpc::PredictorSpec,
    series: &[Vec<f64>],
    stages: usize,
) -> Result<Vec<Vec<f64>>, EmsError> {
    if stages == 0 {
        return Err(crate::error::setting(
            "stages",
            0,
            "at least one step ahead to record the error of",
        ));
    }
    let mut forecaster = spec.build()?;
    let history = forecaster.history().max(1);
    let mut out = vec![0.0; stages + 1];
    let mut paths = Vec::new();
    for samples in series {
        for now in 0..samples.len().saturating_sub(stages) {
            let recent = samples
                .get((now + 1).saturating_sub(history)..=now)
                .unwrap_or_default();
            if forecaster.is_oracle() {
                paths.push(vec![0.0; stages]);
                continue;
            }
            forecaster.forecast(recent, &mut out);
            paths.push(
                (0..stages)
                    .map(|i| samples[now + i + 1] - out[i + 1].max(0.0))
                    .collect(),
            );
        }
    }
    if paths.is_empty() {
        return Err(crate::error::setting(
            "stages",
            stages,
            "series longer than the stages, to compare a forecast",
        ));
    }
    Ok(paths)
}

/// The RMS forecast error of the samples (or, with `increments`, of their increments) per step
/// ahead.
fn error_spread(
    spec: &lifedrive_mpc::PredictorSpec,
    series: &[Vec<f64>],
    stages: usize,
    increments: bool,
) -> Result<Vec<f64>, EmsError> {
    if stages == 0 {
        return Err(crate::error::setting(
            "stages",
            0,
            "at least one stage to estimate the spread of",
        ));
    }
    let paths = sample_forecast_residuals(spec, series, stages)?;
    let mut sum = vec![0.0; stages];
    for path in &paths {
        // The error is the residual's negative (exactly), its square the same.
        let mut before = 0.0;
        for (acc, &r) in sum.iter_mut().zip(path) {
            let error = -r;
            let e = if increments { error - before } else { error };
            *acc += e * e;
            before = error;
        }
    }
    let count = paths.len() as f64;
    Ok(sum.iter().map(|s| (s / count).sqrt()).collect())
}

/// The sampled speeds a measured stage runs between, m/s: its mean speed less and plus half its
/// acceleration times its duration, the acceleration recovered from the wheel force through
/// eq. (1) (which is affine in the acceleration); a stage at rest stands at 0 at both ends.
fn end_samples(vehicle: &Vehicle, stage: &Stage) -> (f64, f64) {
    let v = stage.speed_m_s;
    if v <= 0.0 {
        return (0.0, 0.0);
    }
    let resist = vehicle
        .wheel_request(v, 0.0, stage.grade)
        .map_or(stage.request.force_n, |w| w.force_n);
    let a = (stage.request.force_n - resist) / (vehicle.mass_factor * vehicle.mass_kg);
    let half = 0.5 * a * stage.dt_s;
    ((v - half).max(0.0), (v + half).max(0.0))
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
            Mode::Speed | Mode::SampleSpeed => self.speed(known, out),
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

    fn scenario_weights(&self) -> &[f64] {
        self.paths.as_ref().map_or(&[], |p| &p.weights)
    }

    fn predict_scenario(
        &mut self,
        step: usize,
        known: &[Stage],
        scenario: usize,
        out: &mut [Stage],
    ) {
        self.path = Some(scenario);
        self.predict(step, known, out);
        self.path = None;
    }

    fn infeasible_scenario(&self) -> InfeasibleScenario {
        self.paths
            .as_ref()
            .map_or(InfeasibleScenario::Infinite, |p| p.infeasible)
    }
}

/// The forecast error of a [`Prediction`] on the stages of a recorded cycle: the RMSE of the
/// predicted stages' speed and wheel torque per step ahead, as the controller would see them.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StageForecastError {
    /// RMSE of the step's mean speed, m/s; entry `i` is `i + 1` steps ahead.
    pub speed_m_s: Vec<f64>,
    /// RMSE of the requested wheel torque, N m; entry `i` is `i + 1` steps ahead.
    pub wheel_torque_nm: Vec<f64>,
    /// Forecasts compared at each step ahead.
    pub samples: Vec<usize>,
}

impl StageForecastError {
    /// The errors of several cycles pooled (the mean square error over every forecast compared,
    /// each cycle weighted by its samples), up to the shortest `max_ahead` among them.
    pub fn pooled(parts: &[Self]) -> Self {
        let n = parts.iter().map(|p| p.samples.len()).min().unwrap_or(0);
        let mut out = Self {
            speed_m_s: vec![0.0; n],
            wheel_torque_nm: vec![0.0; n],
            samples: vec![0; n],
        };
        for i in 0..n {
            let (mut v, mut t, mut m) = (0.0, 0.0, 0usize);
            for p in parts {
                let k = p.samples[i];
                if k > 0 {
                    v += k as f64 * p.speed_m_s[i] * p.speed_m_s[i];
                    t += k as f64 * p.wheel_torque_nm[i] * p.wheel_torque_nm[i];
                    m += k;
                }
            }
            let rms = |s: f64| {
                if m > 0 {
                    (s / m as f64).sqrt()
                } else {
                    f64::NAN
                }
            };
            out.speed_m_s[i] = rms(v);
            out.wheel_torque_nm[i] = rms(t);
            out.samples[i] = m;
        }
        out
    }
}

/// The forecast error of `prediction` on `tables` (the stages of one recorded cycle) for
/// `1..=max_ahead` steps ahead: the predicted stages are built exactly as [`Ems::mpc`]'s
/// controller builds them (the causal predictors see only the measured stages so far, the perfect
/// preview the true ones), and each stage's mean speed and requested wheel torque is compared
/// with the true stage's. For a speed forecast the wheel torque is the road load (eqs. 1-2) of
/// the predicted speeds; for exp-decay it is eq. (18)'s decayed torque; a held request holds
/// both. The horizon `m_p` predicts `m_p - 1` steps ahead.
///
/// # Errors
/// [`EmsError::Mpc`] for `max_ahead = 0` or empty tables, [`EmsError::Setting`] for a
/// predictor that does not build.
pub fn stage_forecast_error(
    ems: &Ems,
    tables: &StageTables,
    prediction: &Prediction,
    max_ahead: usize,
) -> Result<StageForecastError, EmsError> {
    let mut predictor =
        StagePredictor::new(ems.builder()?, ems.powertrain().vehicle(), prediction)?;
    let speed = |s: &Stage| s.speed_m_s;
    let torque = |s: &Stage| s.request.torque_nm;
    let error = lifedrive_mpc::forecast_error(
        &mut predictor,
        tables.stages(),
        max_ahead,
        &[("speed", &speed), ("wheel_torque", &torque)],
    )?;
    let series = |c: usize| {
        (1..=max_ahead)
            .map(|i| error.rmse(c, i).unwrap_or(f64::NAN))
            .collect()
    };
    Ok(StageForecastError {
        speed_m_s: series(0),
        wheel_torque_nm: series(1),
        samples: (1..=max_ahead)
            .map(|i| error.samples(i).unwrap_or(0))
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::EmsSettings;
    use lifedrive_mpc::{Arx, ArxSignal, Bounds, PredictorSpec};
    use lifedrive_powertrain::DriveCycle;

    /// The largest wheel-torque error, N m, of `prediction`'s stages 1..4 ahead from step 6 on
    /// over a cycle whose sampled speeds are a cubic, predicted by the exact cubic extrapolator
    /// `v(t + 1) = 4 v(t) - 6 v(t - 1) + 4 v(t - 2) - v(t - 3)`.
    fn cubic_error(wrap: fn(PredictorSpec) -> Prediction) -> f64 {
        let ems = Ems::from_dir(
            concat!(env!("CARGO_MANIFEST_DIR"), "/../../maps/speed4e"),
            EmsSettings::default(),
        )
        .unwrap();
        let v: Vec<f64> = (0..26)
            .map(|k| 2.0 + 0.001 * f64::from(k).powi(3))
            .collect();
        let cycle = DriveCycle::from_samples("cubic", 1.0, v.clone(), vec![0.0; v.len()]).unwrap();
        let tables = ems.stage_tables(&cycle).unwrap();
        let stages = tables.stages();
        let cubic = Arx::new(
            ArxSignal::Level,
            vec![4.0, -6.0, 4.0, -1.0],
            0.0,
            Bounds::default(),
        )
        .unwrap();
        let prediction = wrap(PredictorSpec::Arx(cubic));
        let mut p = StagePredictor::new(
            ems.builder().unwrap(),
            ems.powertrain().vehicle(),
            &prediction,
        )
        .unwrap();
        let mut out = vec![Stage::default(); 5];
        let mut worst: f64 = 0.0;
        for k in 6..stages.len() - 4 {
            p.predict(k, &stages[k + 1 - p.history()..=k], &mut out);
            for (o, s) in out.iter().zip(&stages[k..]) {
                worst = worst.max((o.request.torque_nm - s.request.torque_nm).abs());
            }
        }
        worst
    }

    /// The committed maps' problem and the tables of a 12-s ramp from 8 m/s at 0.5 m/s^2.
    fn ramp() -> (Ems, StageTables) {
        let ems = Ems::from_dir(
            concat!(env!("CARGO_MANIFEST_DIR"), "/../../maps/speed4e"),
            EmsSettings::default(),
        )
        .unwrap();
        let v: Vec<f64> = (0..12).map(|k| 8.0 + 0.5 * f64::from(k)).collect();
        let cycle = DriveCycle::from_samples("ramp", 1.0, v.clone(), vec![0.0; v.len()]).unwrap();
        let tables = ems.stage_tables(&cycle).unwrap();
        (ems, tables)
    }

    /// An AR(1) on the levels with coefficient 1: the last sample held.
    fn hold_last_sample() -> PredictorSpec {
        PredictorSpec::Arx(Arx::new(ArxSignal::Level, vec![1.0], 0.0, Bounds::default()).unwrap())
    }

    /// Stages 1-3 of scenario `s` run at the means of consecutive `sample` speeds.
    fn assert_stage_speeds(out: &[Stage], sample: [f64; 4], s: usize) {
        for i in 1..4 {
            assert_eq!(
                out[i].speed_m_s,
                0.5 * (sample[i - 1] + sample[i]),
                "{s} {i}"
            );
        }
    }

    /// Each prediction is refused with an [`EmsError::Setting`] naming its field.
    fn assert_refused(ems: &Ems, cases: Vec<(Prediction, &str)>) {
        let vehicle = ems.powertrain().vehicle();
        for (bad, field) in cases {
            let e = StagePredictor::new(ems.builder().unwrap(), vehicle, &bad).err();
            assert!(
                matches!(&e, Some(EmsError::Setting { field: f, .. }) if f == field),
                "{field}: {e:?}"
            );
        }
    }

    /// A path scenario is the forecast moved by `z` times the offsets (the last one held), the
    /// centre one the forecast itself, with the Gauss-Hermite weights; bad paths are errors.
    #[test]
    fn a_path_scenario_is_the_forecast_moved_along_its_offsets() {
        use crate::settings::{SpeedPaths, StageScenarios};
        let (ems, tables) = ramp();
        let stages = tables.stages();
        let vehicle = ems.powertrain().vehicle();
        let spec = hold_last_sample();
        let paths = |offset_m_s: Vec<f64>, points| Prediction::SampleSpeedPaths {
            spec: spec.clone(),
            paths: SpeedPaths { offset_m_s, points },
        };
        let mut p = StagePredictor::new(ems.builder().unwrap(), vehicle, &paths(vec![0.2, 0.4], 3))
            .unwrap();
        let nodes = StageScenarios::nodes(3).unwrap();
        assert_eq!(
            p.scenario_weights(),
            &nodes.iter().map(|n| n.1).collect::<Vec<_>>()[..]
        );
        let mut point = vec![Stage::default(); 4];
        p.predict(5, &stages[5..=5], &mut point);
        let v0 = end_samples(vehicle, &stages[5]).1;
        for (s, &(z, _)) in nodes.iter().enumerate() {
            let mut out = vec![Stage::default(); 4];
            p.predict_scenario(5, &stages[5..=5], s, &mut out);
            assert_stage_speeds(&out, [v0, v0 + z * 0.2, v0 + z * 0.4, v0 + z * 0.4], s);
            if z == 0.0 {
                assert_eq!(out[1].entries, point[1].entries);
            }
        }
        // After a scenario the point forecast is the forecast again.
        let mut again = vec![Stage::default(); 4];
        p.predict(5, &stages[5..=5], &mut again);
        assert_eq!(again[3].speed_m_s, point[3].speed_m_s);
        assert_refused(
            &ems,
            vec![
                (paths(vec![0.2], 4), "paths.points"),
                (paths(vec![], 3), "paths.offset_m_s"),
                (paths(vec![0.1, -0.2], 5), "paths.offset_m_s[1]"),
            ],
        );
    }

    /// An empirical scenario is the forecast plus its scaled path (the last value held), with
    /// the scenarios' own weights; bad scenarios are errors naming the field.
    #[test]
    fn an_empirical_scenario_is_the_forecast_plus_its_path() {
        use crate::settings::EmpiricalPaths;
        use lifedrive_mpc::WeightedPath;
        let (ems, tables) = ramp();
        let stages = tables.stages();
        let vehicle = ems.powertrain().vehicle();
        let spec = hold_last_sample();
        let scenario = |weight, path: &[f64]| WeightedPath {
            weight,
            path: path.to_vec(),
        };
        let paths = |scenarios, scale| Prediction::SampleSpeedEmpiricalPaths {
            spec: spec.clone(),
            paths: EmpiricalPaths {
                scenarios,
                scale,
                ..EmpiricalPaths::default()
            },
        };
        let good = vec![scenario(0.25, &[-0.4, -1.0]), scenario(0.75, &[0.1, 0.2])];
        let mut p = StagePredictor::new(ems.builder().unwrap(), vehicle, &paths(good.clone(), 0.5))
            .unwrap();
        assert_eq!(p.scenario_weights(), &[0.25, 0.75]);
        assert_eq!(p.infeasible_scenario(), InfeasibleScenario::Skip);
        let v0 = end_samples(vehicle, &stages[5]).1;
        for (s, path) in [[-0.4, -1.0], [0.1, 0.2]].iter().enumerate() {
            let mut out = vec![Stage::default(); 4];
            p.predict_scenario(5, &stages[5..=5], s, &mut out);
            let sample = [
                v0,
                v0 + 0.5 * path[0],
                v0 + 0.5 * path[1],
                v0 + 0.5 * path[1],
            ];
            assert_stage_speeds(&out, sample, s);
        }
        let mut bad_weight = good.clone();
        bad_weight[1].weight = 0.7;
        let mut nan = good.clone();
        nan[0].path[1] = f64::NAN;
        let mut negative = good.clone();
        negative[0].weight = -0.25;
        assert_refused(
            &ems,
            vec![
                (paths(good[..1].to_vec(), 1.0), "paths.scenarios"),
                (paths(bad_weight, 1.0), "paths.scenarios[..].weight"),
                (paths(negative, 1.0), "paths.scenarios[0].weight"),
                (paths(nan, 1.0), "paths.scenarios[0].path[1]"),
                (paths(good.clone(), -1.0), "paths.scale"),
            ],
        );
    }

    /// A residual path plus the forecast clipped at 0 is the record.
    #[test]
    fn forecast_residuals_add_up_to_the_record() {
        let series = vec![vec![3.0, 2.0, 0.5, 0.0, 0.0, 1.0], vec![1.0, 2.0, 3.0]];
        // A trend extrapolated: 2 v_t - v_{t-1}, which goes below 0 after a fall.
        let spec = PredictorSpec::Arx(
            Arx::new(ArxSignal::Level, vec![2.0, -1.0], 0.0, Bounds::default()).unwrap(),
        );
        let paths = crate::sample_forecast_residuals(&spec, &series, 2).unwrap();
        assert_eq!(paths.len(), 4 + 1);
        let mut f = spec.build().unwrap();
        let mut out = vec![0.0; 3];
        // Sample 2 of the first trip (0.5 after 2.0): forecasts -1.0, -2.5, clipped to 0.
        f.forecast(&series[0][1..=2], &mut out);
        assert_eq!(out[1], -1.0);
        assert_eq!(paths[2], vec![0.0 - 0.0, 0.0 - 0.0]);
        f.forecast(&series[0][0..=1], &mut out);
        assert_eq!(paths[1], vec![0.5 - out[1].max(0.0), 0.0 - out[2].max(0.0)]);
        assert!(crate::sample_forecast_residuals(&spec, &series, 0).is_err());
    }

    #[test]
    fn an_expected_stage_is_the_weighted_mean_of_its_scenarios_tables() {
        use crate::settings::{ScenarioGap, StageScenarios};
        let (ems, tables) = ramp();
        let stages = tables.stages();
        let vehicle = ems.powertrain().vehicle();
        // Hold the last sample: stage 1 runs from v(6) to v(6), its scenarios to v(6) +- z s.
        let spec = hold_last_sample();
        let spread = 0.3;
        let predict = |points: usize, spread: f64| {
            let prediction = Prediction::SampleSpeedScenarios {
                spec: spec.clone(),
                scenarios: StageScenarios {
                    spread_m_s: vec![spread],
                    points,
                    gap: ScenarioGap::Forecast,
                },
            };
            let mut p = StagePredictor::new(ems.builder().unwrap(), vehicle, &prediction).unwrap();
            let mut out = vec![Stage::default(); 3];
            p.predict(5, &stages[5..=5], &mut out);
            out
        };
        let plain = {
            let mut p = StagePredictor::new(
                ems.builder().unwrap(),
                vehicle,
                &Prediction::SampleSpeed(spec.clone()),
            )
            .unwrap();
            let mut out = vec![Stage::default(); 3];
            p.predict(5, &stages[5..=5], &mut out);
            out
        };
        // One point, or no spread, is the forecast's table.
        assert_eq!(predict(1, spread)[1].entries, plain[1].entries);
        assert_eq!(predict(3, 0.0)[1].entries, plain[1].entries);
        let expected = predict(3, spread);
        // Stage 2 is built from the forecast alone, not reused from the averaged stage 1.
        assert_eq!(expected[2].entries, plain[2].entries);
        // Stage 1: by hand from the three scenarios' tables.
        let v0 = end_samples(vehicle, &stages[5]).1;
        let nodes = StageScenarios::nodes(3).unwrap();
        let mut builder = ems.builder().unwrap();
        let scenario: Vec<Stage> = nodes
            .iter()
            .map(|&(z, _)| {
                let end = v0 + z * spread;
                let r = vehicle
                    .wheel_request(0.5 * (v0 + end), end - v0, 0.0)
                    .unwrap();
                let mut s = Stage::default();
                builder.fill(&r, 1.0, &mut s).unwrap();
                s
            })
            .collect();
        let mut checked = 0;
        for (c, e) in expected[1].entries.iter().enumerate() {
            let all = scenario.iter().all(|s| {
                s.entries[c].is_feasible() && s.entries[c].em1_torque_nm == e.em1_torque_nm
            });
            if !e.is_feasible() || !all {
                continue;
            }
            let mean: f64 = nodes
                .iter()
                .zip(&scenario)
                .map(|(&(_, w), s)| w * s.entries[c].energy_j)
                .sum();
            assert!(
                (e.energy_j - mean).abs() <= 1e-9 * mean.abs(),
                "{c}: {} vs {mean}",
                e.energy_j
            );
            assert_ne!(e.energy_j, plain[1].entries[c].energy_j, "{c}");
            checked += 1;
        }
        assert!(checked > 10, "{checked}");
    }

    #[test]
    fn a_right_sample_forecast_gives_the_true_requests_and_a_mean_speed_one_does_not() {
        // The samples are recovered from the stages and the stages formed from the samples.
        let samples = cubic_error(Prediction::SampleSpeed);
        assert!(samples < 1e-6, "{samples}");
        // Forecasting the means is exact too (a cubic's means are a cubic), but the centred
        // difference of the means is not the step's acceleration.
        let means = cubic_error(Prediction::Speed);
        assert!(means > 1.0, "{means}");
    }
}
