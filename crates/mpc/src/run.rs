//! A whole recorded run, driven step by step through [`Mpc::step_with`].

use std::ops::ControlFlow;

use lifedrive_dp::{Model, NoTerminalCost};

use crate::controller::RunBuffers;
use crate::{
    ClosedLoop, ModelPlant, Mpc, MpcError, Plant, Predictor, RunStatus, StepStatus,
    TerminalSchedule, Verdict,
};

/// What an [`MpcObserver`] is told after each closed-loop step.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct StepProgress {
    /// The step just applied (`0..steps`).
    pub step: usize,
    /// Steps in the run.
    pub steps: usize,
    /// Solves so far (horizon and fallback).
    pub solves: usize,
    /// Fallbacks so far.
    pub fallbacks: usize,
    /// `(state, control)` evaluations so far.
    pub evaluations: u64,
    /// Realised stage costs so far.
    pub cost_so_far: f64,
}

/// A progress and cancellation hook, called once per closed-loop step (a command-line tool turns
/// it into a progress bar). Returning `ControlFlow::Break(())` ends the run with
/// [`RunStatus::Cancelled`]; the trajectory so far is kept.
///
/// Any `FnMut(&StepProgress) -> ControlFlow<()>` closure is an observer.
pub trait MpcObserver {
    /// Called after step `progress.step` has been applied to the plant.
    fn step_done(&mut self, progress: &StepProgress) -> ControlFlow<()>;
}

impl<F: FnMut(&StepProgress) -> ControlFlow<()>> MpcObserver for F {
    fn step_done(&mut self, progress: &StepProgress) -> ControlFlow<()> {
        self(progress)
    }
}

impl<M: Model> Mpc<M>
where
    M::Input: Clone,
{
    /// Starts describing a closed-loop run over the true inputs `inputs` (one per step) from the
    /// plant state `x0`, predicting with `predictor`. By default the plant is the model fed the
    /// true input ([`ModelPlant`]), the terminal cost is zero and nothing observes the run; see
    /// [`Run::plant`], [`Run::terminal`] and [`Run::observer`]. [`Run::execute`] runs it.
    pub fn run<'a>(
        &'a mut self,
        model: &'a M,
        inputs: &'a [M::Input],
        x0: &'a [f64],
        predictor: &'a mut dyn Predictor<M::Input>,
    ) -> Run<'a, M> {
        Run {
            mpc: self,
            model,
            inputs,
            x0,
            predictor,
            plant: None,
            terminal: &NoTerminalCost,
            observer: None,
        }
    }
}

/// A closed-loop run being described: built by [`Mpc::run`], executed by [`Run::execute`].
///
/// It is the loop a caller owning the plant would write: [`Mpc::start`] with the run's length,
/// then per step [`Mpc::step_with`] (the oracle's preview is the rest of `inputs`), the plant,
/// and [`Mpc::reject`] if the plant refuses the control.
pub struct Run<'a, M: Model> {
    mpc: &'a mut Mpc<M>,
    model: &'a M,
    inputs: &'a [M::Input],
    x0: &'a [f64],
    predictor: &'a mut dyn Predictor<M::Input>,
    plant: Option<&'a mut dyn Plant<M::Input>>,
    terminal: &'a dyn TerminalSchedule,
    observer: Option<&'a mut dyn MpcObserver>,
}

impl<M: Model> std::fmt::Debug for Run<'_, M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Run")
            .field("steps", &self.inputs.len())
            .field("x0", &self.x0)
            .finish_non_exhaustive()
    }
}

/// What one step of a run did to the plant.
struct Applied {
    status: StepStatus,
    cost: f64,
    horizon: usize,
    controller_s: f64,
}

impl<'a, M: Model> Run<'a, M>
where
    M::Input: Clone,
{
    /// Drives `plant` instead of the model fed the true input.
    pub fn plant(mut self, plant: &'a mut dyn Plant<M::Input>) -> Self {
        self.plant = Some(plant);
        self
    }

    /// Ends every horizon on the schedule's terminal cost (default: zero).
    pub fn terminal(mut self, terminal: &'a dyn TerminalSchedule) -> Self {
        self.terminal = terminal;
        self
    }

    /// Reports every step to `observer`, which may cancel the run.
    pub fn observer(mut self, observer: &'a mut dyn MpcObserver) -> Self {
        self.observer = Some(observer);
        self
    }

    /// Runs the closed loop.
    ///
    /// # Errors
    /// As [`Run::execute_into`].
    pub fn execute(self) -> Result<ClosedLoop, MpcError> {
        let mut out = ClosedLoop::new();
        self.execute_into(&mut out)?;
        Ok(out)
    }

    /// Runs the closed loop into `out`, reusing its buffers (a second run of the same length
    /// allocates nothing).
    ///
    /// An infeasible horizon, a fallback, a stop or a cancellation is an outcome, recorded in
    /// `out` ([`ClosedLoop::status`], [`ClosedLoop::step_statuses`]).
    ///
    /// # Errors
    /// [`MpcError::EmptyInput`] for no inputs, [`MpcError::DimensionMismatch`] for an `x0` of the
    /// wrong length, [`MpcError::InitialState`] for an `x0` off the grid,
    /// [`MpcError::MissingTerminal`] for a schedule with a gap, [`MpcError::Solve`] for a failed
    /// solve (a NaN from the model), [`MpcError::PlantNan`] for a NaN from the plant,
    /// [`MpcError::TerminalNan`] for a NaN terminal cost at the final state.
    pub fn execute_into(self, out: &mut ClosedLoop) -> Result<(), MpcError> {
        let mut default_plant;
        let plant: &mut dyn Plant<M::Input> = match self.plant {
            Some(p) => p,
            None => {
                default_plant = ModelPlant::new(self.model);
                &mut default_plant
            }
        };
        // The plant-side buffers leave the controller for the run (a move, no allocation), so
        // that the controller can be stepped while they are read.
        let mut buffers = std::mem::take(&mut self.mpc.run_buffers);
        let result = drive(
            self.mpc,
            self.model,
            self.inputs,
            self.x0,
            self.predictor,
            plant,
            self.terminal,
            self.observer,
            &mut buffers,
            out,
        );
        self.mpc.run_buffers = buffers;
        result
    }
}

/// Checks the run's inputs once, before the first step.
fn validate<M: Model>(
    mpc: &Mpc<M>,
    steps: usize,
    x0: &[f64],
    terminal: &dyn TerminalSchedule,
) -> Result<(), MpcError>
where
    M::Input: Clone,
{
    if steps == 0 {
        return Err(MpcError::EmptyInput);
    }
    let nx = mpc.problem().states().len();
    if x0.len() != nx {
        return Err(MpcError::DimensionMismatch {
            field: "initial state",
            got: x0.len(),
            expected: nx,
        });
    }
    // Every end step a horizon (or the final cost) will ask for.
    for end_step in mpc.settings.prediction_horizon.min(steps)..=steps {
        if terminal.terminal(end_step).is_none() {
            return Err(MpcError::MissingTerminal {
                end_step,
                covered: terminal.coverage(),
            });
        }
    }
    Ok(())
}

/// The closed loop: start, then decide, apply and record each step.
#[allow(clippy::too_many_arguments)]
fn drive<M: Model>(
    mpc: &mut Mpc<M>,
    model: &M,
    inputs: &[M::Input],
    x0: &[f64],
    predictor: &mut dyn Predictor<M::Input>,
    plant: &mut dyn Plant<M::Input>,
    terminal: &dyn TerminalSchedule,
    mut observer: Option<&mut dyn MpcObserver>,
    buffers: &mut RunBuffers,
    out: &mut ClosedLoop,
) -> Result<(), MpcError>
where
    M::Input: Clone,
{
    let steps = inputs.len();
    validate(mpc, steps, x0, terminal)?;
    let ns = plant.signal_names().len();
    {
        let problem = mpc.problem();
        let dims = (problem.states().len(), problem.controls().len(), ns);
        let names = (problem.states(), problem.controls(), plant.signal_names());
        out.reset(dims, steps, mpc.settings.step_s, names);
    }
    let RunBuffers { x, xn, signals } = buffers;
    x.clear();
    x.extend_from_slice(x0);
    xn.clear();
    xn.resize(x0.len(), 0.0);
    signals.clear();
    signals.resize(ns, 0.0);
    out.states.extend_from_slice(x0);
    mpc.start(Some(steps))?;
    predictor.reset();

    let mut solves = 0usize;
    let mut cost_so_far = 0.0;
    for (j, input) in inputs.iter().enumerate() {
        let step = decide_and_apply(
            mpc,
            model,
            (j, input, &inputs[j..]),
            predictor,
            plant,
            terminal,
            (x, xn, signals),
            out,
        )?;
        let Some(Applied {
            status,
            cost,
            horizon,
            controller_s,
        }) = step
        else {
            break;
        };
        if matches!(status, StepStatus::Fallback { .. }) {
            out.fallbacks += 1;
        }
        if horizon > 0 {
            solves += 1;
            out.solve_times_s.push(controller_s);
        }
        out.controls.extend_from_slice(mpc.last_controls());
        out.stage_costs.push(cost);
        out.signals.extend_from_slice(signals);
        out.states.extend_from_slice(xn);
        out.statuses.push(status);
        out.horizons.push(horizon);
        out.step_times_s.push(controller_s);
        std::mem::swap(x, xn);
        cost_so_far += cost;
        if let Some(obs) = observer.as_deref_mut() {
            let progress = StepProgress {
                step: j,
                steps,
                solves,
                fallbacks: out.fallbacks,
                evaluations: out.evaluations,
                cost_so_far,
            };
            if obs.step_done(&progress).is_break() {
                out.status = RunStatus::Cancelled { step: j };
                break;
            }
        }
    }
    if out.status == RunStatus::Completed {
        let f = terminal
            .terminal(steps)
            .unwrap_or(&NoTerminalCost)
            .terminal_cost(x);
        if f.is_nan() || f == f64::NEG_INFINITY {
            return Err(MpcError::TerminalNan {
                value: f,
                state: x.clone(),
            });
        }
        out.terminal_cost = f;
    }
    out.finish_timing();
    Ok(())
}

/// One step of the run: the controller's decision applied to the plant, with the fallback if
/// the plant refuses it. `None` if the run stops here (`out.status` says why).
#[allow(clippy::too_many_arguments)]
fn decide_and_apply<M: Model>(
    mpc: &mut Mpc<M>,
    model: &M,
    (j, input, preview): (usize, &M::Input, &[M::Input]),
    predictor: &mut dyn Predictor<M::Input>,
    plant: &mut dyn Plant<M::Input>,
    terminal: &dyn TerminalSchedule,
    (x, xn, signals): (&[f64], &mut [f64], &mut [f64]),
    out: &mut ClosedLoop,
) -> Result<Option<Applied>, MpcError>
where
    M::Input: Clone,
{
    let d = mpc.step_with(model, x, input, predictor, terminal, preview)?;
    out.evaluations += d.evaluations();
    let mut horizon = d.horizon();
    let mut controller_s = d.solve_s();
    let mut status = match d.verdict() {
        Verdict::Apply(s) => s,
        Verdict::Stop(s) => {
            out.status = s;
            return Ok(None);
        }
    };
    let mut cost = apply(plant, j, x, mpc.last_controls(), input, xn, signals, out)?;
    if cost.is_none() && !matches!(status, StepStatus::Fallback { .. }) {
        let d = mpc.reject(model, x, input)?;
        out.evaluations += d.evaluations();
        controller_s += d.solve_s();
        horizon = d.horizon();
        status = match d.verdict() {
            Verdict::Apply(s) => s,
            Verdict::Stop(s) => {
                out.status = s;
                return Ok(None);
            }
        };
        cost = apply(plant, j, x, mpc.last_controls(), input, xn, signals, out)?;
    }
    let Some(cost) = cost else {
        out.status = RunStatus::NoFeasibleControl { step: j };
        return Ok(None);
    };
    Ok(Some(Applied {
        status,
        cost,
        horizon,
        controller_s,
    }))
}

/// Asks the plant, checking its outputs: `Ok(None)` if it rejects the control.
#[allow(clippy::too_many_arguments)]
fn apply<I>(
    plant: &mut dyn Plant<I>,
    j: usize,
    x: &[f64],
    u: &[f64],
    input: &I,
    xn: &mut [f64],
    signals: &mut [f64],
    out: &ClosedLoop,
) -> Result<Option<f64>, MpcError> {
    let Some(cost) = plant.apply(j, x, u, input, xn, signals) else {
        return Ok(None);
    };
    if cost.is_nan() || cost == f64::NEG_INFINITY {
        return Err(MpcError::PlantNan {
            step: j,
            output: "stage cost".to_owned(),
            value: cost,
        });
    }
    if cost == f64::INFINITY {
        return Ok(None);
    }
    if let Some(k) = xn.iter().position(|v| v.is_nan()) {
        let name = out.state_names.get(k).map(String::as_str).unwrap_or("?");
        return Err(MpcError::PlantNan {
            step: j,
            output: format!("next state `{name}`"),
            value: xn[k],
        });
    }
    Ok(Some(cost))
}
