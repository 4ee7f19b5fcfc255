//! The Speed4E receding-horizon strategy as a controller another program steps: built once,
//! then called once per step with what the plant measured at that step.

use lifedrive_dp::{Model, NoTerminalCost, Storage};
use lifedrive_mpc::{FallbackReason, Mpc, MpcSettings, RunStatus, StepStatus, Verdict};
use lifedrive_powertrain::{CycleStep, St2Gear, Vehicle};

use crate::EmsError;
use crate::ems::Ems;
use crate::model::{Prepared, Stepwise, stepwise_problem};
use crate::predicted::StagePredictor;
use crate::settings::{MpcOptions, Weights};
use crate::tables::{ControlLayout, Stage, StageBuilder};

/// What the controller commands for one step: the EM1 torque and the ST2 position, with how
/// they were obtained.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// The step decided (`0, 1, ...` since [`Speed4eController::start`]).
    pub step: usize,
    /// The control's index in the step's table ([`ControlLayout`]).
    pub control: usize,
    /// EM1 torque command, N m (EM2 covers the rest of the wheel request).
    pub em1_torque_nm: f64,
    /// ST2 position command.
    pub gear: St2Gear,
    /// How the control was obtained (horizon solve, plan, fallback and why).
    pub status: StepStatus,
    /// Stages of the horizon solved for this command (1 for a fallback, 0 for a planned step).
    pub horizon: usize,
    /// The controller's computing time for this command, s (table of the measured step
    /// excluded).
    pub solve_s: f64,
    /// `(state, control)` evaluations of the backward passes run for it.
    pub evaluations: u64,
    /// The wheel torque of the measured request this step does not deliver, N m: 0, or what
    /// a step driven under [`crate::OnUnfollowable::Drive`] lacks.
    pub undelivered_nm: f64,
}

impl Command {
    /// Why the step fell back, if it did.
    pub fn fallback(&self) -> Option<FallbackReason> {
        match self.status {
            StepStatus::Fallback { reason } => Some(reason),
            _ => None,
        }
    }
}

/// The Speed4E MPC strategy ([`Ems::mpc`]) as a controller a program that owns the clock and
/// the plant steps: built once ([`Speed4eController::new`]), started per run, then one
/// [`Speed4eController::step`] per step with the step's measured speed, acceleration and grade
/// (nothing of the future). It keeps the engaged ST2 position (its DP state) and the input
/// history its predictor reads, and returns a [`Command`].
///
/// [`Ems::mpc`] replays a recorded cycle through this same controller, so a hand-driven loop
/// over a cycle gives the same controls, bit for bit.
///
/// A [`crate::Prediction::PerfectPreview`] controller needs the future and cannot be stepped
/// causally: its [`Speed4eController::step`] returns the engine's missing-preview error.
pub struct Speed4eController<'e> {
    vehicle: &'e Vehicle,
    mpc: Mpc<Stepwise>,
    model: Stepwise,
    predictor: StagePredictor<'e>,
    /// Builds the measured step's table.
    builder: StageBuilder<'e>,
    /// The measured step's stage (reused).
    measured: Stage,
    /// Scratch of the admissibility check.
    prepared: Prepared,
    layout: ControlLayout,
    /// Engaged ST2 position (0 neutral, 1 first, 2 second): the DP state.
    gear: usize,
    /// Start time of the next step, s.
    time_s: f64,
}

impl std::fmt::Debug for Speed4eController<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Speed4eController")
            .field("mpc", &self.mpc)
            .field("gear", &self.gear)
            .finish_non_exhaustive()
    }
}

/// The error of a run that stops at `step`.
pub(crate) fn stopped(status: RunStatus, step: usize) -> EmsError {
    let reason = match status {
        RunStatus::NoFeasibleControl { .. } => "no feasible control",
        RunStatus::StateOutsideGrid { .. } => "state outside the grid",
        RunStatus::Cancelled { .. } => "cancelled",
        _ => "unknown status",
    };
    EmsError::MpcStopped {
        step,
        reason: reason.to_owned(),
    }
}

/// The status of a control to apply, or the error of a stop at step `j`.
fn applied(verdict: Verdict, j: usize) -> Result<StepStatus, EmsError> {
    match verdict {
        Verdict::Apply(s) => Ok(s),
        Verdict::Stop(s) => Err(stopped(s, j)),
        _ => Err(stopped(RunStatus::NoFeasibleControl { step: j }, j)),
    }
}

impl<'e> Speed4eController<'e> {
    /// A controller for `ems`'s powertrain and parts with `weights` and `options`, for steps of
    /// `step_s` seconds (used for the predicted stages and the real-time factor).
    ///
    /// # Errors
    /// [`EmsError::Setting`] / [`EmsError::Mpc`] for bad weights, options or step duration,
    /// [`EmsError::MemoryBudget`] if the horizon's tables and solver would not fit the
    /// settings' memory budget, [`EmsError::Dp`] from the engine.
    pub fn new(
        ems: &'e Ems,
        weights: &Weights,
        options: &MpcOptions,
        step_s: f64,
    ) -> Result<Self, EmsError> {
        weights.validate()?;
        options.validate()?;
        let builder = ems.builder()?;
        let layout = builder.layout();
        let m_p = options.prediction_horizon;
        let estimate_bytes = crate::mpc::controller_bytes(layout, m_p);
        let budget_bytes = ems.settings().resolved_memory_budget();
        if estimate_bytes > budget_bytes {
            return Err(EmsError::MemoryBudget {
                what: format!("an MPC controller with m_p = {m_p}"),
                storage: crate::TableStorage::Streaming.name(),
                estimate_bytes,
                budget_bytes,
            });
        }
        let problem = stepwise_problem(layout, Storage::Full, ems.settings().threads)?;
        let settings = MpcSettings {
            step_s,
            ..MpcSettings::new(options.prediction_horizon, options.control_horizon)
        };
        settings.validate()?;
        let mpc = Mpc::new(problem, settings)?;
        let vehicle = ems.powertrain().vehicle();
        Ok(Self {
            vehicle,
            mpc,
            model: Stepwise {
                beta: weights.beta,
                shift: weights.shift,
                layout,
            },
            predictor: StagePredictor::new(ems.builder()?, vehicle, &options.prediction)?,
            builder,
            measured: Stage::default(),
            prepared: Prepared::default(),
            layout,
            gear: 0,
            time_s: 0.0,
        })
    }

    /// Starts a run at step 0 in neutral, forgetting the history. With `steps = Some(n)` the run
    /// has `n` steps and the horizon shrinks at its end (as [`Ems::mpc`] does); with `None`
    /// every horizon has `m_p` stages.
    ///
    /// # Errors
    /// [`EmsError::Mpc`] for `Some(0)`.
    pub fn start(&mut self, steps: Option<usize>) -> Result<(), EmsError> {
        self.mpc.start(steps)?;
        lifedrive_mpc::Predictor::reset(&mut self.predictor);
        self.gear = 0;
        self.time_s = 0.0;
        Ok(())
    }

    /// The control layout of its tables.
    pub fn layout(&self) -> ControlLayout {
        self.layout
    }

    /// The engaged ST2 position (the one the last command selected; neutral at the start).
    pub fn gear(&self) -> St2Gear {
        match self.gear {
            1 => St2Gear::First,
            2 => St2Gear::Second,
            _ => St2Gear::Neutral,
        }
    }

    /// The step the next call decides.
    pub fn next_step(&self) -> usize {
        self.mpc.next_step()
    }

    /// Operating points evaluated for tables so far (measured and predicted steps).
    pub fn operating_points(&self) -> u64 {
        self.builder.operating_points + self.predicted_operating_points()
    }

    /// Operating points evaluated for the predicted stages' tables so far.
    pub(crate) fn predicted_operating_points(&self) -> u64 {
        self.predictor.operating_points()
    }

    /// Decides the next step from what the plant measured over it: its mean speed,
    /// acceleration (the driver's request) and grade, as [`CycleStep`] gives them for a cycle.
    ///
    /// # Errors
    /// [`EmsError::Powertrain`] for a bad speed, acceleration or grade;
    /// [`EmsError::Unfollowable`] if no control can follow the request (naming the step);
    /// [`EmsError::MpcStopped`] if the controller has no feasible control; [`EmsError::Mpc`]
    /// from the engine (a step past the run's length, a perfect-preview predictor).
    pub fn step(&mut self, measured: &CycleStep) -> Result<Command, EmsError> {
        let request = self.vehicle.wheel_request(
            measured.speed_m_s,
            measured.acceleration_m_s2,
            measured.grade,
        )?;
        let mut stage = std::mem::take(&mut self.measured);
        stage.step = self.mpc.next_step();
        stage.time_s = self.time_s;
        stage.speed_m_s = measured.speed_m_s;
        stage.grade = measured.grade;
        let filled = self.builder.fill(&request, measured.duration_s, &mut stage);
        let command = match filled {
            Ok(None) => self.decide(&stage, &[]),
            Ok(Some(shortfall)) => Err(EmsError::Unfollowable {
                step: stage.step,
                time_s: stage.time_s,
                dt_s: measured.duration_s,
                shortfall,
            }),
            Err(e) => Err(e),
        };
        self.measured = stage;
        command
    }

    /// Decides the next step from its (true) stage table; an oracle predictor reads `preview`
    /// (the true stages from this step on). The path of both [`Speed4eController::step`] and
    /// the replay of [`Ems::mpc`].
    pub(crate) fn decide(&mut self, stage: &Stage, preview: &[Stage]) -> Result<Command, EmsError> {
        let x = [self.gear as f64];
        let d = self.mpc.step_with(
            &self.model,
            &x,
            stage,
            &mut self.predictor,
            &NoTerminalCost,
            preview,
        )?;
        let (j, mut horizon, mut solve_s, mut evaluations) =
            (d.step(), d.horizon(), d.solve_s(), d.evaluations());
        let mut status = applied(d.verdict(), j)?;
        let mut control = d.controls().and_then(|u| u.first()).map(|&u| u as usize);
        // A planned control (m_c > 1) was chosen on predicted tables: the true one may refuse it.
        if !self.admissible(stage, &x, control) && !matches!(status, StepStatus::Fallback { .. }) {
            let d = self.mpc.reject(&self.model, &x, stage)?;
            horizon = d.horizon();
            solve_s += d.solve_s();
            evaluations += d.evaluations();
            status = applied(d.verdict(), j)?;
            control = d.controls().and_then(|u| u.first()).map(|&u| u as usize);
        }
        let (Some(c), true) = (control, self.admissible(stage, &x, control)) else {
            return Err(stopped(RunStatus::NoFeasibleControl { step: j }, j));
        };
        let em1_torque_nm = stage.entries.get(c).map_or(0.0, |e| e.em1_torque_nm);
        self.gear = self.layout.gear_index(c);
        self.time_s = stage.time_s + stage.dt_s;
        Ok(Command {
            step: j,
            control: c,
            em1_torque_nm,
            gear: self.layout.gear(c),
            status,
            horizon,
            solve_s,
            evaluations,
            undelivered_nm: stage.undelivered_nm,
        })
    }

    /// Whether the true stage accepts `control` at state `x` (what the model plant of
    /// `lifedrive-mpc` checks).
    fn admissible(&mut self, stage: &Stage, x: &[f64], control: Option<usize>) -> bool {
        let Some(c) = control else {
            return false;
        };
        let u = [c as f64];
        let mut xn = [0.0];
        let j = stage.step;
        self.model.prepare(j, &u, stage, &mut self.prepared)
            && self
                .model
                .step(j, x, &u, stage, &self.prepared, &mut xn)
                .is_some_and(|cost| cost != f64::INFINITY)
    }
}
