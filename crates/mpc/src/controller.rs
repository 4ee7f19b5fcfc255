//! The steppable receding-horizon controller.

use std::time::Instant;

use lifedrive_dp::{
    DpError, FinalConstraint, ForwardMode, Model, NoTerminalCost, Problem, Solution, Solver,
    Status, Storage, TerminalCost, Trajectory, ValueTable,
};

use crate::error::setting;
use crate::history::History;
use crate::{
    Fallback, FallbackReason, InfeasibleScenario, MpcError, MpcSettings, PlanFollowing, Predictor,
    RunStatus, StepStatus, TerminalSchedule,
};

/// A receding-horizon controller around the DP engine (the paper's section 3.3, Fig. 3), built
/// once and then stepped by a caller that owns the clock and the plant.
///
/// At every step `j` [`Mpc::step`] (or [`Mpc::step_with`])
///
/// 1. records the measured input in a bounded history and predicts the inputs of steps
///    `j..j + h` with a [`Predictor`], where `h = m_p`, or `min(m_p, N - j)` when the run's length
///    `N` was given to [`Mpc::start`] (the end-of-run policy: no horizon looks past the last
///    step, and the last `m_p` steps are solved to the end of the run);
/// 2. solves the `h`-stage problem with the DP engine, ending on the terminal cost of its end
///    step ([`TerminalSchedule`]);
/// 3. returns the optimal first control, re-optimised at the plant's exact state
///    ([`Solution::first_control`](lifedrive_dp::Solution::first_control)), in a [`Decision`];
///    with `m_c > 1` the next `m_c - 1` steps take their controls from the same solve, either the
///    stored plan of its forward pass (open loop within the control horizon, the default) or
///    re-minimised at the plant's actual state when their step comes ([`PlanFollowing`]), and
///    then it solves again.
///
/// Where the horizon gives no usable control the decision is the [`Fallback`]'s, and says why
/// ([`StepStatus::Fallback`]). A caller whose plant refuses the control calls [`Mpc::reject`].
/// [`Mpc::run`] drives a whole recorded run on top of these steps.
///
/// Everything is allocated by [`Mpc::new`] and during the first steps; later steps (and later
/// runs) allocate nothing, provided the predictor and model do not.
pub struct Mpc<M: Model> {
    pub(crate) settings: MpcSettings,
    solver: Solver<M>,
    fallback: Solver<M>,
    predicted: Vec<M::Input>,
    /// The expected cost-to-go of stage 1 over a predictor's scenarios, and one scenario's.
    expected: ValueTable,
    scenario: ValueTable,
    /// The weight of the finite scenarios at each state ([`InfeasibleScenario::Skip`]).
    finite_weight: Vec<f64>,
    history: History<M::Input>,
    plan: Trajectory,
    u: Vec<f64>,
    nx: usize,
    /// Buffers of [`Mpc::run`] (plant state, next state, signals), kept here so that a second
    /// run allocates nothing.
    pub(crate) run_buffers: RunBuffers,
    /// Where the controller is in its run.
    cursor: Cursor,
}

/// The plant-side buffers of a run.
#[derive(Debug, Default)]
pub(crate) struct RunBuffers {
    pub(crate) x: Vec<f64>,
    pub(crate) xn: Vec<f64>,
    pub(crate) signals: Vec<f64>,
}

/// The controller's position: the next step, the run's length and the running control horizon.
#[derive(Debug, Clone, Copy, Default)]
struct Cursor {
    /// The step the next call of [`Mpc::step`] decides.
    next: usize,
    /// The run's length, if known.
    steps: Option<usize>,
    /// Entries of the plan of the last solve that may still be applied (0: solve next time).
    plan_len: usize,
    /// The next entry of that plan.
    plan_pos: usize,
    /// Stages of the last horizon solve.
    solve_h: usize,
    /// The absolute step at which the last horizon ends (its terminal cost).
    solve_end: usize,
}

impl<M: Model> std::fmt::Debug for Mpc<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mpc")
            .field("settings", &self.settings)
            .field("solver", &self.solver)
            .field("next_step", &self.cursor.next)
            .finish_non_exhaustive()
    }
}

/// What the controller decided at a step: apply a control, or stop.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Verdict {
    /// Apply [`Decision::controls`]; the status says how they were obtained.
    Apply(StepStatus),
    /// No control can be given: the run ends with this status
    /// ([`RunStatus::NoFeasibleControl`] or [`RunStatus::StateOutsideGrid`]).
    Stop(RunStatus),
}

/// The controller's answer at one step: the controls to apply, how they were obtained (solve,
/// plan, fallback and why), the horizon solved and the computing time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision<'a> {
    step: usize,
    controls: &'a [f64],
    verdict: Verdict,
    horizon: usize,
    solve_s: f64,
    evaluations: u64,
}

impl<'a> Decision<'a> {
    /// The step decided (`0, 1, ...` since [`Mpc::start`]).
    pub fn step(&self) -> usize {
        self.step
    }

    /// The controls to apply (one per control axis), or `None` if the controller stops.
    pub fn controls(&self) -> Option<&'a [f64]> {
        match self.verdict {
            Verdict::Apply(_) => Some(self.controls),
            Verdict::Stop(_) => None,
        }
    }

    /// Apply or stop, and why.
    pub fn verdict(&self) -> Verdict {
        self.verdict
    }

    /// How the controls were obtained, or `None` if the controller stops.
    pub fn status(&self) -> Option<StepStatus> {
        match self.verdict {
            Verdict::Apply(s) => Some(s),
            Verdict::Stop(_) => None,
        }
    }

    /// Why the step fell back, if it did.
    pub fn fallback(&self) -> Option<FallbackReason> {
        match self.verdict {
            Verdict::Apply(StepStatus::Fallback { reason }) => Some(reason),
            _ => None,
        }
    }

    /// The horizon (stages) solved at this step: `h` for a horizon solve, 1 for a fallback, 0
    /// for a step that read a plan.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// The controller's computing time for this decision, in seconds.
    pub fn solve_s(&self) -> f64 {
        self.solve_s
    }

    /// `(state, control)` evaluations of the backward passes run for this decision.
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }
}

/// What the step computed, before it is wrapped into a [`Decision`].
enum Choice {
    /// Apply the control in `Mpc::u`.
    Apply(StepStatus),
    /// The horizon gave nothing usable: take the fallback.
    Fallback(FallbackReason),
    /// End the run.
    Stop(RunStatus),
}

impl<M: Model> Mpc<M>
where
    M::Input: Clone,
{
    /// A controller for `problem` (state and control axes, final-state constraint, DP settings)
    /// with `settings`.
    ///
    /// The problem's final-state constraint applies at the end of every horizon (a terminal
    /// constraint); the fallback solver has none. The horizon solver gets a capacity of `m_p`
    /// stages; a second one-stage solver (serial, no final constraint) serves the fallback.
    ///
    /// # Errors
    /// [`MpcError::Setting`] for settings that fail [`MpcSettings::validate`], or for
    /// `m_c > 1` with a value-based plan under
    /// [`Storage::PolicyOnly`](lifedrive_dp::Storage::PolicyOnly) (which keeps no cost-to-go
    /// beyond stage 1); [`MpcError::Solver`] if the DP engine refuses the problem (memory limit,
    /// thread pool).
    pub fn new(problem: Problem, settings: MpcSettings) -> Result<Self, MpcError> {
        settings.validate()?;
        if settings.control_horizon > 1
            && settings.plan_mode == ForwardMode::ValueBased
            && problem.settings().storage == Storage::PolicyOnly
        {
            return Err(setting(
                "plan_mode",
                "ValueBased",
                format!(
                    "a value-based plan of m_c = {} controls needs Storage::Full; use \
                     ForwardMode::PolicyBased or m_c = 1 with Storage::PolicyOnly",
                    settings.control_horizon
                ),
            ));
        }
        let mut fallback_settings = problem.settings().clone();
        fallback_settings.threads = Some(1);
        let fallback_problem = problem
            .clone()
            .with_final_constraint(FinalConstraint::None)
            .and_then(|p| p.with_settings(fallback_settings))
            .map_err(|source| MpcError::Solver { source })?;
        let nx = problem.states().len();
        let nu = problem.controls().len();
        let solver = Solver::new(problem, settings.prediction_horizon)
            .map_err(|source| MpcError::Solver { source })?;
        let fallback =
            Solver::new(fallback_problem, 1).map_err(|source| MpcError::Solver { source })?;
        Ok(Self {
            settings,
            solver,
            fallback,
            predicted: Vec::new(),
            expected: ValueTable::default(),
            scenario: ValueTable::default(),
            finite_weight: Vec::new(),
            history: History::new(),
            plan: Trajectory::new(),
            u: vec![0.0; nu],
            nx,
            run_buffers: RunBuffers::default(),
            cursor: Cursor::default(),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }

    /// The horizon problem.
    pub fn problem(&self) -> &Problem {
        self.solver.problem()
    }

    /// The measured inputs the controller remembers, oldest first, the latest last: as many as
    /// the last predictor asked for ([`Predictor::history`]).
    pub fn history(&self) -> &[M::Input] {
        self.history.window()
    }

    /// The controls of the last decision (zeros before the first).
    pub fn last_controls(&self) -> &[f64] {
        &self.u
    }

    /// The step the next call of [`Mpc::step`] decides.
    pub fn next_step(&self) -> usize {
        self.cursor.next
    }

    /// Starts a new run at step 0: forgets the input history and any running plan. With
    /// `steps = Some(n)` the run has `n` steps and the horizon shrinks at its end
    /// (`h = min(m_p, n - j)`); with `None` every horizon has `m_p` stages.
    ///
    /// Reset the predictor too ([`Predictor::reset`]) if it keeps state. A new controller is
    /// started with `None`.
    ///
    /// # Errors
    /// [`MpcError::EmptyInput`] for `Some(0)`.
    pub fn start(&mut self, steps: Option<usize>) -> Result<(), MpcError> {
        if steps == Some(0) {
            return Err(MpcError::EmptyInput);
        }
        self.cursor = Cursor {
            steps,
            ..Cursor::default()
        };
        self.history.clear();
        Ok(())
    }

    /// Decides step [`Mpc::next_step`] from the plant's state `x` and the input measured at
    /// this step, with a zero terminal cost. A causal predictor sees the remembered inputs
    /// ([`Mpc::history`]); an oracle needs [`Mpc::step_with`] and the preview.
    ///
    /// # Errors
    /// As [`Mpc::step_with`].
    pub fn step(
        &mut self,
        model: &M,
        x: &[f64],
        measured: &M::Input,
        predictor: &mut dyn Predictor<M::Input>,
    ) -> Result<Decision<'_>, MpcError> {
        self.step_with(model, x, measured, predictor, &NoTerminalCost, &[])
    }

    /// As [`Mpc::step`], ending every horizon on `terminal`'s cost for its end step, and giving
    /// an oracle predictor the true inputs `preview` from this step on (`preview[0]` the current
    /// one; ignored by a causal predictor).
    ///
    /// # Errors
    /// [`MpcError::DimensionMismatch`] for an `x` of the wrong length; [`MpcError::RunOver`] for
    /// a step beyond the run's length; [`MpcError::NoPreview`] for an oracle given a preview
    /// shorter than the horizon; [`MpcError::MissingTerminal`] if `terminal` has no cost for the
    /// horizon's end step; [`MpcError::InitialState`] for a state off the grid at step 0 (later
    /// it is [`Verdict::Stop`]); [`MpcError::Solve`] for a failed solve (a NaN from the model).
    pub fn step_with(
        &mut self,
        model: &M,
        x: &[f64],
        measured: &M::Input,
        predictor: &mut dyn Predictor<M::Input>,
        terminal: &dyn TerminalSchedule,
        preview: &[M::Input],
    ) -> Result<Decision<'_>, MpcError> {
        let started = Instant::now();
        let j = self.begin_step(x)?;
        self.history.push(measured, predictor.history());
        let mut evaluations = 0;
        let mut horizon = 0;
        let choice = if self.cursor.plan_pos < self.cursor.plan_len {
            self.follow_plan(model, j, x, terminal, &mut evaluations)?
        } else {
            let (choice, h) =
                self.solve_horizon(model, j, x, predictor, terminal, preview, &mut evaluations)?;
            horizon = h;
            choice
        };
        if self.cursor.plan_len > 0 && self.cursor.plan_pos == 0 {
            self.cursor.plan_pos = 1;
        }
        let verdict = match choice {
            Choice::Apply(status) => Verdict::Apply(status),
            Choice::Stop(status) => Verdict::Stop(status),
            Choice::Fallback(reason) => {
                horizon = 1;
                self.take_fallback(model, j, x, measured, reason, &mut evaluations)?
            }
        };
        Ok(Decision {
            step: j,
            controls: &self.u,
            verdict,
            horizon,
            solve_s: started.elapsed().as_secs_f64(),
            evaluations,
        })
    }

    /// The plant refused the control of the last decision (step [`Mpc::next_step`] `- 1`): drops
    /// the rest of its plan and decides the step again with the [`Fallback`] (the one-step solve
    /// with the true input `measured`), or stops if the fallback is [`Fallback::Stop`] or has no
    /// feasible control. A caller whose plant refuses the fallback's control too ends the run.
    ///
    /// # Errors
    /// [`MpcError::NothingToReject`] before the first step; [`MpcError::DimensionMismatch`] and
    /// [`MpcError::Solve`] as [`Mpc::step_with`].
    pub fn reject(
        &mut self,
        model: &M,
        x: &[f64],
        measured: &M::Input,
    ) -> Result<Decision<'_>, MpcError> {
        let started = Instant::now();
        let Some(j) = self.cursor.next.checked_sub(1) else {
            return Err(MpcError::NothingToReject);
        };
        self.check_state(x)?;
        // The rest of the plan was made for a step that did not happen.
        self.cursor.plan_len = 0;
        let mut evaluations = 0;
        let verdict = self.take_fallback(
            model,
            j,
            x,
            measured,
            FallbackReason::PlantRejected,
            &mut evaluations,
        )?;
        Ok(Decision {
            step: j,
            controls: &self.u,
            verdict,
            horizon: 1,
            solve_s: started.elapsed().as_secs_f64(),
            evaluations,
        })
    }

    fn check_state(&self, x: &[f64]) -> Result<(), MpcError> {
        if x.len() != self.nx {
            return Err(MpcError::DimensionMismatch {
                field: "state",
                got: x.len(),
                expected: self.nx,
            });
        }
        Ok(())
    }

    /// Checks the state and the run's length, and advances the cursor: the step to decide.
    fn begin_step(&mut self, x: &[f64]) -> Result<usize, MpcError> {
        self.check_state(x)?;
        let j = self.cursor.next;
        if let Some(steps) = self.cursor.steps
            && j >= steps
        {
            return Err(MpcError::RunOver { step: j, steps });
        }
        self.cursor.next += 1;
        Ok(j)
    }

    /// Predicts and solves a new horizon at step `j`: the choice and the horizon length.
    #[allow(clippy::too_many_arguments)]
    fn solve_horizon(
        &mut self,
        model: &M,
        j: usize,
        x: &[f64],
        predictor: &mut dyn Predictor<M::Input>,
        terminal: &dyn TerminalSchedule,
        preview: &[M::Input],
        evaluations: &mut u64,
    ) -> Result<(Choice, usize), MpcError> {
        let m_p = self.settings.prediction_horizon;
        let h = self.cursor.steps.map_or(m_p, |n| m_p.min(n - j));
        self.cursor.plan_len = 0;
        self.cursor.plan_pos = 0;
        self.cursor.solve_h = h;
        self.cursor.solve_end = j + h;
        if predictor.scenario_weights().len() >= 2 && h >= 2 {
            let term = end_cost(terminal, j + h)?;
            let first = self.solve_scenarios(model, j, x, h, predictor, term, preview)?;
            *evaluations += first.1;
            return Ok((first.0, h));
        }
        self.predict(j, h, predictor, preview, None)?;
        let term = end_cost(terminal, j + h)?;
        let mut solution = self
            .solver
            .solve(model, &self.predicted[..h], term)
            .map_err(|source| MpcError::Solve {
                step: j,
                what: "horizon solve",
                source,
            })?;
        *evaluations += solution.report().evaluations;
        let first = first_choice(&mut solution, j, x, &mut self.u)?;
        let plan_stages = self.settings.control_horizon.min(h);
        let Choice::Apply(status) = first else {
            return Ok((first, h));
        };
        if plan_stages <= 1 {
            return Ok((first, h));
        }
        let choice = match self.settings.plan_following {
            PlanFollowing::Reoptimised => {
                // Later entries are re-minimised at the plant's state when their step comes.
                self.cursor.plan_len = plan_stages;
                Choice::Apply(status)
            }
            PlanFollowing::Stored => {
                solution
                    .simulate_into(x, self.settings.plan_mode, plan_stages, &mut self.plan)
                    .map_err(|source| MpcError::Solve {
                        step: j,
                        what: "control-horizon plan",
                        source,
                    })?;
                if let Some(u) = self.plan.control(0) {
                    // Identical to the first control for a value-based plan; for a
                    // policy-based one the plan's own first entry keeps the plan consistent.
                    self.u.copy_from_slice(u);
                    self.cursor.plan_len = self.plan.stages();
                    Choice::Apply(status)
                } else {
                    Choice::Fallback(FallbackReason::Horizon(self.plan.status()))
                }
            }
        };
        Ok((choice, h))
    }

    /// A horizon of weighted scenarios ([`Predictor::scenario_weights`]) at step `j`: each
    /// scenario's horizon is solved, and the first control minimises the first stage's cost
    /// plus the weighted mean of the scenarios' cost-to-go at stage 1. The choice and the
    /// evaluations.
    #[allow(clippy::too_many_arguments)]
    fn solve_scenarios(
        &mut self,
        model: &M,
        j: usize,
        x: &[f64],
        h: usize,
        predictor: &mut dyn Predictor<M::Input>,
        term: &dyn TerminalCost,
        preview: &[M::Input],
    ) -> Result<(Choice, u64), MpcError> {
        let solve_error = |source| MpcError::Solve {
            step: j,
            what: "scenario horizon solve",
            source,
        };
        let mut evaluations = 0;
        let mut total = 0.0;
        let count = predictor.scenario_weights().len();
        let skip = predictor.infeasible_scenario() == InfeasibleScenario::Skip;
        for s in 0..count {
            let w = predictor
                .scenario_weights()
                .get(s)
                .copied()
                .unwrap_or(f64::NAN);
            if !(w.is_finite() && w > 0.0) {
                return Err(setting(
                    "scenario_weights",
                    w,
                    format!("positive weights (scenario {s} of step {j})"),
                ));
            }
            total += w;
            self.predict(j, h, predictor, preview, Some(s))?;
            let solution = self
                .solver
                .solve(model, &self.predicted[..h], term)
                .map_err(solve_error)?;
            evaluations += solution.report().evaluations;
            let table = if s == 0 {
                &mut self.expected
            } else {
                &mut self.scenario
            };
            solution.value_table_into(1, table).map_err(solve_error)?;
            if skip {
                let n = self.expected.values().len();
                self.finite_weight.resize(n, 0.0);
                if s == 0 {
                    self.finite_weight.fill(0.0);
                }
                let values = if s == 0 {
                    None
                } else {
                    Some(self.scenario.values())
                };
                for (i, (e, ws)) in self
                    .expected
                    .values_mut()
                    .iter_mut()
                    .zip(self.finite_weight.iter_mut())
                    .enumerate()
                {
                    let v = values.map_or(*e, |vs| vs.get(i).copied().unwrap_or(f64::INFINITY));
                    if s == 0 {
                        *e = 0.0;
                    }
                    if v.is_finite() {
                        *e += w * v;
                        *ws += w;
                    }
                }
            } else if s == 0 {
                self.expected.values_mut().iter_mut().for_each(|v| *v *= w);
            } else {
                for (e, v) in self
                    .expected
                    .values_mut()
                    .iter_mut()
                    .zip(self.scenario.values())
                {
                    *e += w * v;
                }
            }
        }
        if (total - 1.0).abs() > 1e-9 {
            return Err(setting(
                "scenario_weights",
                total,
                format!("weights that sum to 1 (step {j})"),
            ));
        }
        if skip {
            for (e, ws) in self
                .expected
                .values_mut()
                .iter_mut()
                .zip(&self.finite_weight)
            {
                *e = if *ws > 0.0 { *e / ws } else { f64::INFINITY };
            }
        }
        // Stage 0 is the measured input in every scenario.
        let mut solution = self
            .solver
            .solve(model, &self.predicted[..1], &self.expected)
            .map_err(solve_error)?;
        evaluations += solution.report().evaluations;
        let first = first_choice(&mut solution, j, x, &mut self.u)?;
        Ok((first, evaluations))
    }

    /// Fills the first `h` predicted inputs (sizing the buffer at the first use), of scenario
    /// `scenario` if given.
    fn predict(
        &mut self,
        j: usize,
        h: usize,
        predictor: &mut dyn Predictor<M::Input>,
        preview: &[M::Input],
        scenario: Option<usize>,
    ) -> Result<(), MpcError> {
        let m_p = self.settings.prediction_horizon;
        if self.predicted.len() != m_p
            && let Some(current) = self.history.window().last()
        {
            self.predicted.clear();
            self.predicted.resize(m_p, current.clone());
        }
        let out = &mut self.predicted[..h];
        if predictor.is_oracle() {
            if preview.len() < h {
                return Err(MpcError::NoPreview {
                    step: j,
                    needed: h,
                    got: preview.len(),
                });
            }
            match scenario {
                Some(s) => predictor.predict_scenario(j, preview, s, out),
                None => predictor.predict(j, preview, out),
            }
        } else {
            let known = self.history.window();
            match scenario {
                Some(s) => predictor.predict_scenario(j, known, s, out),
                None => predictor.predict(j, known, out),
            }
        }
        Ok(())
    }

    /// Entry `plan_pos` of the running control horizon at step `j`.
    fn follow_plan(
        &mut self,
        model: &M,
        j: usize,
        x: &[f64],
        terminal: &dyn TerminalSchedule,
        evaluations: &mut u64,
    ) -> Result<Choice, MpcError> {
        let offset = self.cursor.plan_pos;
        self.cursor.plan_pos += 1;
        match self.settings.plan_following {
            PlanFollowing::Stored => match self.plan.control(offset) {
                Some(u) => {
                    self.u.copy_from_slice(u);
                    Ok(Choice::Apply(StepStatus::Planned { offset }))
                }
                // The cursor never runs past the plan; if it did, the plan is over.
                None => {
                    self.cursor.plan_len = 0;
                    Ok(Choice::Fallback(FallbackReason::Horizon(
                        self.plan.status(),
                    )))
                }
            },
            PlanFollowing::Reoptimised => {
                // A solution borrows its solver and inputs, so it cannot outlive the step that
                // made it: the backward pass is run again on the same predicted inputs (which
                // gives the same tables, bit for bit) and stage `offset` re-entered.
                let h = self.cursor.solve_h;
                let term = end_cost(terminal, self.cursor.solve_end)?;
                let mut solution = self
                    .solver
                    .solve(model, &self.predicted[..h], term)
                    .map_err(|source| MpcError::Solve {
                        step: j,
                        what: "control-horizon step",
                        source,
                    })?;
                *evaluations += solution.report().evaluations;
                let mode = self.settings.plan_mode;
                match solution.simulate_from(offset, x, mode, 1, &mut self.plan) {
                    Ok(()) if let Some(u) = self.plan.control(0) => {
                        self.u.copy_from_slice(u);
                        Ok(Choice::Apply(StepStatus::Planned { offset }))
                    }
                    Ok(()) => {
                        self.cursor.plan_len = 0;
                        Ok(Choice::Fallback(FallbackReason::Horizon(
                            self.plan.status(),
                        )))
                    }
                    Err(e) => {
                        self.cursor.plan_len = 0;
                        off_grid(j, e, "control-horizon step")
                    }
                }
            }
        }
    }

    /// The [`Fallback`] at step `j`: the one-step solve with the true input, or a stop.
    fn take_fallback(
        &mut self,
        model: &M,
        j: usize,
        x: &[f64],
        measured: &M::Input,
        reason: FallbackReason,
        evaluations: &mut u64,
    ) -> Result<Verdict, MpcError> {
        let stop = Verdict::Stop(RunStatus::NoFeasibleControl { step: j });
        if self.settings.fallback == Fallback::Stop {
            return Ok(stop);
        }
        let solve_err = |source| MpcError::Solve {
            step: j,
            what: "fallback solve",
            source,
        };
        // The current true input is known at step j (the causality contract of Predictor).
        let mut solution = self
            .fallback
            .solve(model, std::slice::from_ref(measured), &NoTerminalCost)
            .map_err(solve_err)?;
        *evaluations += solution.report().evaluations;
        let first = match solution.first_control(x, &mut self.u) {
            Ok(first) => first,
            Err(DpError::StateOutsideGrid { .. } | DpError::NotACategory { .. }) => {
                return Ok(stop);
            }
            Err(e) => return Err(solve_err(e)),
        };
        if first.status != Status::Solved || first.control_index.is_none() {
            return Ok(stop);
        }
        Ok(Verdict::Apply(StepStatus::Fallback { reason }))
    }
}

/// The terminal cost of a horizon ending at `end_step`.
fn end_cost(
    terminal: &dyn TerminalSchedule,
    end_step: usize,
) -> Result<&dyn TerminalCost, MpcError> {
    terminal
        .terminal(end_step)
        .ok_or_else(|| MpcError::MissingTerminal {
            end_step,
            covered: terminal.coverage(),
        })
}

/// The first control, re-optimised at the plant's exact state, says whether the horizon is
/// usable (and, with a level-set constraint, whether it reaches its target).
fn first_choice<M: Model>(
    solution: &mut Solution<'_, M>,
    j: usize,
    x: &[f64],
    u: &mut [f64],
) -> Result<Choice, MpcError> {
    match solution.first_control(x, u) {
        Ok(first) => Ok(match (first.status, first.control_index) {
            (Status::Solved, Some(_)) => Choice::Apply(StepStatus::Solved),
            (Status::TargetMissed { level }, Some(_)) => {
                Choice::Apply(StepStatus::TargetMissed { level })
            }
            (status, _) => Choice::Fallback(FallbackReason::Horizon(status)),
        }),
        Err(e) => off_grid(j, e, "first control"),
    }
}

/// A state off the grid at step `j > 0` ends the run; at step 0 it is the caller's bad initial
/// state; anything else is a failed solve.
fn off_grid(j: usize, e: DpError, what: &'static str) -> Result<Choice, MpcError> {
    match e {
        DpError::StateOutsideGrid { .. } | DpError::NotACategory { .. } => {
            if j == 0 {
                Err(MpcError::InitialState { source: e })
            } else {
                Ok(Choice::Stop(RunStatus::StateOutsideGrid { step: j }))
            }
        }
        source => Err(MpcError::Solve {
            step: j,
            what,
            source,
        }),
    }
}
