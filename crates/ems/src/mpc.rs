//! The receding-horizon strategy: the stepwise DP model inside `lifedrive-mpc`, with a predictor
//! that builds the stage tables of the predicted requests.

use std::time::Instant;

use lifedrive_dp::Storage;
use lifedrive_mpc::{DecayTable, Mpc, MpcSettings, Predictor, RunStatus};
use lifedrive_powertrain::{Vehicle, WheelRequest};

use crate::EmsError;
use crate::ems::Ems;
use crate::model::{Stepwise, stepwise_problem};
use crate::result::{EmsResult, SolveTimes, StrategyKind};
use crate::settings::{MpcOptions, Prediction, SpeedPrediction, Weights};
use crate::tables::{Stage, StageBuilder, StageTables};

/// Predicts the horizon's stages, tables included.
///
/// Stage 0 of every horizon is the current step, whose request is measured: its table is the
/// true one. The predicted stages get their own tables, built with the same builder as the
/// offline tables (one per-speed slice each; with the speed held, a request equal to the
/// previous stage's reuses its table).
struct StagePredictor<'a> {
    builder: StageBuilder<'a>,
    vehicle: &'a Vehicle,
    mode: Mode,
    table: DecayTable,
    speed: SpeedPrediction,
}

/// The predictor's kind (the decay table and speed mode are fields, so nothing is cloned per
/// step).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    ExpDecay,
    PerfectPreview,
    HoldLast,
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

impl StagePredictor<'_> {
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
            if request == previous.request {
                stage.clone_from(previous);
            } else {
                stage.speed_m_s = speed_m_s;
                stage.grade = current.grade;
                // A bad predicted speed cannot happen (finite, >= 0); a stage that is not
                // feasible keeps all entries infeasible and the horizon falls back.
                if self.builder.fill(&request, dt, stage).is_err() {
                    stage
                        .entries
                        .iter_mut()
                        .for_each(|e| *e = crate::tables::Entry::INFEASIBLE);
                }
            }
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
        }
    }

    fn is_oracle(&self) -> bool {
        self.mode == Mode::PerfectPreview
    }
}

/// Runs the receding-horizon strategy.
pub(crate) fn run(
    ems: &Ems,
    tables: &StageTables,
    weights: &Weights,
    options: &MpcOptions,
) -> Result<EmsResult, EmsError> {
    weights.validate()?;
    options.validate()?;
    let started = Instant::now();
    let layout = tables.layout();
    let problem = stepwise_problem(layout, Storage::Full, ems.settings().threads)?;
    let settings = MpcSettings {
        step_s: tables.step_s(),
        ..MpcSettings::new(options.prediction_horizon, options.control_horizon)
    };
    let mut mpc = Mpc::new(problem, settings)?;
    let model = Stepwise {
        beta: weights.beta,
        shift: weights.shift,
        layout,
    };
    let (mode, table, speed) = match &options.prediction {
        Prediction::ExpDecay { table, speed } => (Mode::ExpDecay, table.clone(), *speed),
        Prediction::PerfectPreview => (
            Mode::PerfectPreview,
            DecayTable::paper(),
            SpeedPrediction::Hold,
        ),
        Prediction::HoldLast => (Mode::HoldLast, DecayTable::paper(), SpeedPrediction::Hold),
    };
    let mut predictor = StagePredictor {
        builder: ems.builder()?,
        vehicle: ems.powertrain().vehicle(),
        mode,
        table,
        speed,
    };
    let run = mpc
        .run(&model, tables.stages(), &[0.0], &mut predictor)
        .execute()?;
    let stopped = |step: usize, reason: &str| EmsError::MpcStopped {
        step,
        reason: reason.to_owned(),
    };
    match run.status() {
        RunStatus::Completed => {}
        RunStatus::NoFeasibleControl { step } => {
            return Err(stopped(step, "no feasible control"));
        }
        RunStatus::StateOutsideGrid { step } => {
            return Err(stopped(step, "state outside the grid"));
        }
        RunStatus::Cancelled { step } => return Err(stopped(step, "cancelled")),
        _ => return Err(stopped(run.steps(), "unknown status")),
    }
    let controls: Vec<usize> = (0..run.steps())
        .map(|j| run.control(j).first().map_or(0, |&u| u as usize))
        .collect();
    let runtime_s = started.elapsed().as_secs_f64();
    let mut result = ems.evaluate(
        tables,
        &controls,
        weights,
        StrategyKind::Mpc,
        runtime_s,
        run.evaluations() + predictor.builder.operating_points,
    )?;
    result.fallbacks = run.fallbacks();
    let timing = run.timing();
    result.solve_times = Some(SolveTimes {
        solves: timing.solves,
        mean_s: timing.mean_s,
        median_s: timing.median_s,
        p99_s: timing.p99_s,
        max_s: timing.max_s,
    });
    Ok(result)
}
