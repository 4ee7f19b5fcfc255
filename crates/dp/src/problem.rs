//! The problem definition: axes, final-state constraint and settings, validated once.

use serde::{Deserialize, Serialize};

use crate::{Axis, DpError};

/// How an infeasible `(x, u)` or state enters the cost-to-go.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Infeasibility {
    /// True infinity (the default): infeasible nodes hold `f64::INFINITY`, and an interpolation
    /// with any infinite corner of positive weight is infinite, so an infeasible region never
    /// leaks a finite value.
    Infinite,
    /// DPM's and DynaProg's finite "infinity": an infeasible `(x, u)` costs `penalty`, the
    /// cost-to-go is capped at `penalty`, and interpolation blends it with finite neighbours (the
    /// bias of dp.md §3). Reproduces the MATLAB toolboxes' numbers (DPM's default `MyInf` is 1e4,
    /// DynaProg's `myInf` 1e6). A node at the cap counts as infeasible.
    Finite {
        /// The finite stand-in for infinity; must exceed every feasible cost-to-go.
        penalty: f64,
    },
}

/// How an interpolation treats a cell with an infinite (infeasible) corner of positive weight.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum InfiniteCorners {
    /// The query is infeasible (the default): no finite value ever leaks into an infeasible
    /// region. Conservative: where the state moves less than a cell per stage, the infeasible
    /// region can grow by up to a cell per stage near a state bound (the reachable set erodes).
    #[default]
    Infeasible,
    /// The finite corners are used with their weights renormalised to one, and the query is
    /// counted in [`SolveReport::renormalised`](crate::SolveReport::renormalised). Optimistic by
    /// at most one cell next to an infeasible region; forward passes still check every step at
    /// the exact state, so an optimistic value can cost feasibility only there (reported as
    /// [`Status::NoFeasibleControl`](crate::Status::NoFeasibleControl)). The choice for slowly
    /// moving states with hard bounds (a battery's state of charge), together with
    /// [`FinalConstraint::LevelSet`] for the final state: the optimism compounds backwards, so a
    /// [`FinalConstraint::Hard`] target inside the grid would leak away one cell per stage. The
    /// grid's own bounds never leak: a next state outside the grid stays infeasible.
    Renormalise,
}

/// Where the cost-to-go of the last stage comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum TerminalEval {
    /// The terminal cost and the final constraint are evaluated exactly at each next state of
    /// the last stage (the default: no interpolation error at the end of the horizon).
    #[default]
    Exact,
    /// DPM's way: the terminal cost (with the final constraint's infinity or penalty) is
    /// tabulated on the final stage's grid and interpolated like every other cost-to-go. The
    /// level-set function `I_N` is still evaluated exactly at the next state, as DPM does.
    GridTable,
}

/// Which controls the level-set method minimises the cost-to-go over in the backward pass
/// (the forward passes always keep the target reachable when they can).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum LevelSetVariant {
    /// Ours (the default): only over the controls whose next state keeps the target reachable
    /// (`I_{k+1}(x') <= 0`, the set `U^R` of Elbert et al.; DynaProg since its 2026 fix). The
    /// stored cost-to-go is then the cost of a trajectory that can meet the constraint, so it
    /// is never pulled down by a cheaper control that gives the target up.
    #[default]
    Reachable,
    /// DPM's (`dpm.m` v1.1.2): where the target is reachable (`I_k(x) <= 0`), the minimum over
    /// *all* controls, with DPM's `MyInf` cut; elsewhere the cost of the control that minimises
    /// `I_{k+1}`. A next state outside the grid counts as infeasible for the cost but its level
    /// is interpolated at the next state clamped into the grid, and a model-infeasible control
    /// has the level `MyInf` ([`Infeasibility::Finite`]'s penalty; infinity otherwise). Gives DPM's numbers (1.39 on the two-tank
    /// benchmark); the cost-to-go can be lower than any trajectory that meets the target,
    /// which the value-based forward pass then corrects by restricting its controls.
    Dpm,
}

/// What the solver keeps after the backward pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Storage {
    /// The cost-to-go (and level-set function) of every stage plus the policy: any forward mode,
    /// value queries at any stage. `(N+1)·∏N_x·8` bytes per table.
    Full,
    /// Only the policy (as control indices) for every stage, plus the two rolling cost-to-go
    /// buffers of the backward pass, which end up holding stages 0 and 1. Forward passes are
    /// policy-based, except that the first stage can still be re-optimised at the exact initial
    /// state ([`Solution::first_control`](crate::Solution::first_control)), which is what a
    /// receding-horizon controller needs.
    PolicyOnly,
}

/// Solver settings: a plain struct with defaults, checked by [`Settings::validate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    /// Infinite (default) or finite-penalty infeasibility.
    pub infeasibility: Infeasibility,
    /// Strict (default) or renormalising interpolation next to infeasible nodes.
    pub infinite_corners: InfiniteCorners,
    /// Full (default) or low-memory storage.
    pub storage: Storage,
    /// `None` (default): run in the ambient rayon pool. `Some(n)`: the solver builds its own pool
    /// of `n` threads once; `Some(1)` is strictly serial.
    pub threads: Option<usize>,
    /// A stage runs in parallel only if its `(state, control)` evaluations reach this number;
    /// smaller stages take the serial path (no rayon overhead: microsecond solves for MPC).
    /// Results are bit-identical either way.
    pub parallel_min_evaluations: u64,
    /// [`Model::prepare`](crate::Model::prepare) runs in parallel over controls if a stage has at
    /// least this many.
    pub parallel_min_controls: usize,
    /// State nodes per parallel task.
    pub chunk_nodes: usize,
    /// `true` (default): the backward pass covers stage 0 on the whole grid, so the cost-to-go
    /// and policy of stage 0 are stored. `false`: it stops at stage 1, and stage 0 is only ever
    /// minimised at the exact initial state ([`Solution::first_control`](crate::Solution::first_control),
    /// and every forward pass, whatever its mode, starts with that value-based step). Saves
    /// `1/N` of the work of each solve: for a receding-horizon controller, which only needs the
    /// first control from the exact state.
    pub stage_zero_on_grid: bool,
    /// [`Solver::new`](crate::Solver::new) refuses to allocate more than this.
    pub max_memory_bytes: u64,
    /// Exact (default) or DPM's tabulated terminal cost-to-go.
    pub terminal: TerminalEval,
    /// Our (default) or DPM's level-set minimisation.
    pub level_set: LevelSetVariant,
    /// How far (in state units, default `1e-9`) a final state may lie outside a hard or
    /// level-set target and still count as inside: the one tolerance of the backward pass's
    /// [`FinalConstraint::Hard`] terminal cost and of the forward passes' final status
    /// ([`Status::TargetMissed`](crate::Status::TargetMissed)). The boundary-line method uses
    /// the larger of this and its line tolerance ([`Problem::target_tolerance`]).
    pub target_tolerance: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            infeasibility: Infeasibility::Infinite,
            infinite_corners: InfiniteCorners::Infeasible,
            storage: Storage::Full,
            threads: None,
            parallel_min_evaluations: 50_000,
            parallel_min_controls: 512,
            chunk_nodes: 64,
            stage_zero_on_grid: true,
            max_memory_bytes: 8 << 30,
            terminal: TerminalEval::Exact,
            level_set: LevelSetVariant::Reachable,
            target_tolerance: 1e-9,
        }
    }
}

impl Settings {
    /// DPM's numerical scheme (`dpm.m` v1.1.2), for reproducing its numbers: a finite `MyInf`
    /// ([`Infeasibility::Finite`], every `Q = c + J` cut at it, infeasible pairs costing it), the
    /// terminal cost tabulated on the final grid ([`TerminalEval::GridTable`]) and DPM's
    /// level-set minimisation ([`LevelSetVariant::Dpm`]). Ties go to the first control in order
    /// (first axis fastest), as in DPM; a node where every control is cut at `MyInf` keeps no
    /// control, and [`ForwardMode::InterpolatedPolicy`](crate::ForwardMode::InterpolatedPolicy)
    /// then uses the first control there, which is DPM's first minimum. Use it with
    /// [`FinalConstraint::Hard`] for DPM's `none` (MyInf outside the target) or
    /// [`FinalConstraint::LevelSet`] for its `LevelSet`, and simulate with
    /// `InterpolatedPolicy` (`none`) or `ValueBased` (`LevelSet`), as DPM does.
    ///
    /// Differences that remain: DPM snaps interpolation indices at 1e-8 of a cell, this engine
    /// at 1e-9; and a next state outside the grid is infeasible here, not clamped, in the
    /// forward pass (it is reported as [`Status::NoFeasibleControl`](crate::Status)).
    pub fn dpm(my_inf: f64) -> Self {
        Self {
            infeasibility: Infeasibility::Finite { penalty: my_inf },
            terminal: TerminalEval::GridTable,
            level_set: LevelSetVariant::Dpm,
            ..Self::default()
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`DpError::Setting`] naming the field, its value and the allowed range.
    pub fn validate(&self) -> Result<(), DpError> {
        if let Infeasibility::Finite { penalty } = self.infeasibility
            && !(penalty.is_finite() && penalty > 0.0)
        {
            return Err(setting(
                "infeasibility.penalty",
                penalty,
                "must be finite and positive",
            ));
        }
        if self.threads == Some(0) {
            return Err(setting("threads", 0, "must be at least 1 (or None)"));
        }
        if self.chunk_nodes == 0 {
            return Err(setting("chunk_nodes", 0, "must be at least 1"));
        }
        if self.max_memory_bytes == 0 {
            return Err(setting("max_memory_bytes", 0, "must be positive"));
        }
        if !(self.target_tolerance.is_finite() && self.target_tolerance >= 0.0) {
            return Err(setting(
                "target_tolerance",
                self.target_tolerance,
                "must be finite and non-negative",
            ));
        }
        Ok(())
    }
}

fn setting(field: &str, value: impl std::fmt::Display, reason: &'static str) -> DpError {
    DpError::Setting {
        field: field.to_owned(),
        value: value.to_string(),
        reason,
    }
}

/// A box target set `lo_i <= x_i <= hi_i`; use `-inf`/`inf` for unconstrained components.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetBox {
    /// Lower bound per state axis.
    pub lo: Vec<f64>,
    /// Upper bound per state axis.
    pub hi: Vec<f64>,
}

impl TargetBox {
    /// A box from its bounds (checked when the constraint is attached to a problem).
    pub fn new(lo: Vec<f64>, hi: Vec<f64>) -> Self {
        Self { lo, hi }
    }

    /// Signed distance-like level: `max_i max(lo_i - x_i, x_i - hi_i)`, `<= 0` exactly inside
    /// (Elbert et al. 2013). Unconstrained components contribute `-inf`; with none constrained
    /// the level is `-inf` (always inside).
    pub fn level(&self, x: &[f64]) -> f64 {
        let mut l = f64::NEG_INFINITY;
        for ((&xi, &lo), &hi) in x.iter().zip(&self.lo).zip(&self.hi) {
            l = l.max(lo - xi).max(xi - hi);
        }
        l
    }

    /// Weighted distance outside the box: `sum_i w_i (max(lo_i - x_i, 0) + max(x_i - hi_i, 0))`.
    pub fn weighted_violation(&self, x: &[f64], weights: &[f64]) -> f64 {
        let mut s = 0.0;
        for (((&xi, &lo), &hi), &w) in x.iter().zip(&self.lo).zip(&self.hi).zip(weights) {
            let d = (lo - xi).max(0.0) + (xi - hi).max(0.0);
            if d > 0.0 {
                s += w * d;
            }
        }
        s
    }

    fn validate(&self, n_states: usize, what: &str) -> Result<(), DpError> {
        for (field, v) in [("lo", &self.lo), ("hi", &self.hi)] {
            if v.len() != n_states {
                return Err(DpError::DimensionMismatch {
                    field: format!("{what} {field}"),
                    got: v.len(),
                    expected: n_states,
                });
            }
        }
        for (i, (&lo, &hi)) in self.lo.iter().zip(&self.hi).enumerate() {
            if lo.is_nan() || hi.is_nan() || lo > hi {
                return Err(DpError::Setting {
                    field: format!("{what} component {i}"),
                    value: format!("[{lo}, {hi}]"),
                    reason: "bounds must not be NaN and lo must not exceed hi",
                });
            }
        }
        Ok(())
    }
}

/// How the boundary-line method finds its lines (Sundström, Ambühl & Guzzella 2010).
///
/// Both walk backwards from the target's bounds: the lower line at stage `k` is the lowest state
/// from which the lower line of stage `k + 1` can still be reached, the upper line the highest
/// state from which the upper one can. Both assume that the next state grows with the state
/// (a state of charge, a tank level).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum LineMethod {
    /// DPM's: for every grid control, the state `x_k` with `f(x_k, u) = x_{k+1}` by the
    /// fixed-point iteration `x <- x + (x_{k+1} - f(x, u))`, started at `x_{k+1}` and stopped when
    /// the residual is below `tolerance` or after `max_iterations` updates; the lower line is the
    /// minimum over the controls, the upper the maximum (first control on ties). The iteration
    /// converges where `f` moves with a slope near one in `x`; where it does not, DPM keeps the
    /// last iterate, and so does this engine (counted in
    /// [`SolveReport::line_unconverged`](crate::SolveReport::line_unconverged)).
    InvertedModel {
        /// Largest residual `|f(x_k, u) - x_{k+1}|` accepted (DPM's `Tol`, 1e-8).
        tolerance: f64,
        /// Most fixed-point updates per control (DPM's `Iter`, 5).
        max_iterations: usize,
    },
    /// From the model's own reachability, with no inversion: bisection on the stage's state
    /// range for the lowest (highest) state from which some grid control reaches the next lower
    /// (upper) line, to `tolerance` in state units or after `max_iterations` halvings. Needs
    /// only that reachability is monotone in the state; every bisection step evaluates every
    /// control once.
    Reachability {
        /// Width of the final bracket, in state units.
        tolerance: f64,
        /// Most halvings per line and stage.
        max_iterations: usize,
    },
}

/// Where the state grid of each stage lies under the boundary-line method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum LineGrid {
    /// The model's grid (DPM's `FixedGrid = 1`): nodes outside the lines are infeasible, and
    /// the cost-to-go between a line and the first node inside is interpolated towards the
    /// line's cost.
    Fixed,
    /// The grid of stage `k` spans the lines of stage `k` with the axis' points (DPM's
    /// `FixedGrid = 0`, its default): every node lies between the lines, the outer ones on them.
    /// A side whose line lies outside the model's bounds keeps the model's bound.
    Moving,
}

/// The boundary-line method (Sundström, Ambühl & Guzzella 2010; DPM's `Line`) for one
/// continuous state with final-state bounds: the lowest and highest states from which the
/// target's bounds can still be reached are computed per stage with their costs before each
/// stage is minimised, states outside them are infeasible, and the cost-to-go next to a line is
/// interpolated towards the line's cost rather than blended with an infeasible node. The lines
/// and costs are [`Solution::boundary_line`](crate::Solution::boundary_line).
///
/// Only for problems with exactly one state axis, continuous
/// ([`DpError::BoundaryLineStates`] otherwise).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundaryLine {
    /// The final-state bounds (a side at `±inf` has no line).
    pub target: TargetBox,
    /// How the lines are computed.
    pub lines: LineMethod,
    /// Fixed or moving state grid.
    pub grid: LineGrid,
}

impl BoundaryLine {
    /// DPM's options of `hev_main.m`: lines from the inverted model (`Iter = 5`, `Tol = 1e-8`)
    /// and a moving grid (`FixedGrid = 0`).
    pub fn dpm(target: TargetBox) -> Self {
        Self {
            target,
            lines: LineMethod::InvertedModel {
                tolerance: 1e-8,
                max_iterations: 5,
            },
            grid: LineGrid::Moving,
        }
    }

    /// The line tolerance and the iteration cap of either method.
    pub(crate) fn tolerance_and_cap(&self) -> (f64, usize) {
        match self.lines {
            LineMethod::InvertedModel {
                tolerance,
                max_iterations,
            }
            | LineMethod::Reachability {
                tolerance,
                max_iterations,
            } => (tolerance, max_iterations),
        }
    }

    fn validate(&self, states: &[Axis]) -> Result<(), DpError> {
        let continuous = crate::axis::continuous_count(states);
        if states.len() != 1 || continuous != 1 {
            return Err(DpError::BoundaryLineStates {
                states: states.len(),
                continuous,
            });
        }
        self.target.validate(1, "final constraint")?;
        let (tolerance, max_iterations) = self.tolerance_and_cap();
        if !(tolerance.is_finite() && tolerance > 0.0) {
            return Err(DpError::Setting {
                field: "boundary line tolerance".to_owned(),
                value: tolerance.to_string(),
                reason: "must be finite and positive",
            });
        }
        if max_iterations == 0 {
            return Err(DpError::Setting {
                field: "boundary line max_iterations".to_owned(),
                value: "0".to_owned(),
                reason: "must be at least 1",
            });
        }
        Ok(())
    }
}

/// How the final state is constrained (in addition to the terminal cost of the solve).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[non_exhaustive]
pub enum FinalConstraint {
    /// No constraint (the default).
    #[default]
    None,
    /// A hard target set: final states outside cost infinity (or the finite penalty, which is
    /// DPM's and DynaProg's `rift`).
    Hard(TargetBox),
    /// A linear penalty on the distance outside the target (DynaProg's `linear`):
    /// `sum_i weights_i · distance_i`.
    Penalty {
        /// The target set.
        target: TargetBox,
        /// Penalty per unit distance outside, per state axis (finite, non-negative).
        weights: Vec<f64>,
    },
    /// The level-set method (Elbert et al. 2013): a second function `I_k` tracks whether the
    /// target can still be reached, controls are restricted to those that keep it reachable, and
    /// the cost-to-go is never blended with a penalty.
    LevelSet(TargetBox),
    /// The boundary-line method (DPM's `Line`, one continuous state only): the target is
    /// enforced by lines per stage, see [`BoundaryLine`]. Final states outside the target cost
    /// infinity (or the finite penalty), as with [`FinalConstraint::Hard`].
    BoundaryLine(BoundaryLine),
}

impl FinalConstraint {
    pub(crate) fn validate(&self, states: &[Axis]) -> Result<(), DpError> {
        let n_states = states.len();
        match self {
            Self::None => Ok(()),
            Self::BoundaryLine(b) => b.validate(states),
            Self::Hard(t) => t.validate(n_states, "final constraint"),
            Self::LevelSet(t) => t.validate(n_states, "final constraint"),
            Self::Penalty { target, weights } => {
                target.validate(n_states, "final constraint")?;
                if weights.len() != n_states {
                    return Err(DpError::DimensionMismatch {
                        field: "final constraint weights".to_owned(),
                        got: weights.len(),
                        expected: n_states,
                    });
                }
                for (i, &w) in weights.iter().enumerate() {
                    if !(w.is_finite() && w >= 0.0) {
                        return Err(DpError::Setting {
                            field: format!("final constraint weight {i}"),
                            value: w.to_string(),
                            reason: "must be finite and non-negative",
                        });
                    }
                }
                Ok(())
            }
        }
    }

    pub(crate) fn target(&self) -> Option<&TargetBox> {
        match self {
            Self::None => None,
            Self::Hard(t) | Self::LevelSet(t) => Some(t),
            Self::Penalty { target, .. } => Some(target),
            Self::BoundaryLine(b) => Some(&b.target),
        }
    }

    pub(crate) fn boundary_line(&self) -> Option<&BoundaryLine> {
        match self {
            Self::BoundaryLine(b) => Some(b),
            _ => None,
        }
    }

    pub(crate) fn is_level_set(&self) -> bool {
        matches!(self, Self::LevelSet(_))
    }
}

/// Bytes a solver of a given shape allocates, computed before allocating.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub struct MemoryEstimate {
    /// Cost-to-go tables.
    pub value_bytes: u64,
    /// Level-set tables (zero without the level-set method).
    pub level_bytes: u64,
    /// Policy (control indices of 1, 2 or 4 bytes).
    pub policy_bytes: u64,
    /// Per-stage grids, the control table, per-task scratch (excluding the model's stage data).
    pub scratch_bytes: u64,
    /// One [`Model::StageData`](crate::Model::StageData) per control (known only with the model
    /// type; zero from [`Problem::memory_estimate`]).
    pub stage_data_bytes: u64,
    /// The sum.
    pub total_bytes: u64,
}

/// A validated problem: state axes, control axes, final-state constraint and settings.
///
/// The horizon (number of stages) is a property of each solve: the exogenous inputs passed to
/// [`Solver::solve`](crate::Solver::solve), up to the capacity given to
/// [`Solver::new`](crate::Solver::new).
///
/// Deserialising validates exactly like [`Problem::new`], [`Problem::with_final_constraint`] and
/// [`Problem::with_settings`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ProblemSpec", into = "ProblemSpec")]
pub struct Problem {
    pub(crate) states: Vec<Axis>,
    pub(crate) controls: Vec<Axis>,
    pub(crate) constraint: FinalConstraint,
    pub(crate) settings: Settings,
}

/// The serialised form of a [`Problem`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct ProblemSpec {
    states: Vec<Axis>,
    controls: Vec<Axis>,
    #[serde(default)]
    final_constraint: FinalConstraint,
    #[serde(default)]
    settings: Settings,
}

impl TryFrom<ProblemSpec> for Problem {
    type Error = DpError;
    fn try_from(spec: ProblemSpec) -> Result<Self, DpError> {
        Problem::new(spec.states, spec.controls)?
            .with_final_constraint(spec.final_constraint)?
            .with_settings(spec.settings)
    }
}

impl From<Problem> for ProblemSpec {
    fn from(p: Problem) -> Self {
        Self {
            states: p.states,
            controls: p.controls,
            final_constraint: p.constraint,
            settings: p.settings,
        }
    }
}

/// The largest number of state nodes or controls (indices are `u32`, with one sentinel).
pub(crate) const MAX_INDEX: u64 = u32::MAX as u64 - 1;

impl Problem {
    /// A problem over the product of `states` and the product of `controls`.
    ///
    /// Any number of axes of each; no state axes is a pure per-stage minimisation, no control axes
    /// a single (implicit) control. Continuous state axes need at least two points (a cell to
    /// interpolate in); use a categorical axis for a fixed value.
    ///
    /// # Errors
    /// [`DpError::TooFewPoints`] for a one-point continuous state axis, [`DpError::DuplicateAxis`]
    /// for a repeated name, [`DpError::TooLarge`] if a grid exceeds `u32` indices.
    pub fn new(states: Vec<Axis>, controls: Vec<Axis>) -> Result<Self, DpError> {
        for a in &states {
            if !a.is_categorical() && a.len() < 2 {
                return Err(DpError::TooFewPoints {
                    axis: a.name().to_owned(),
                    got: a.len(),
                    min: 2,
                });
            }
        }
        let continuous = crate::axis::continuous_count(&states);
        if continuous > crate::grid::MAX_CONTINUOUS {
            return Err(DpError::TooLarge {
                what: "continuous state axes",
                count: continuous as u64,
                limit: crate::grid::MAX_CONTINUOUS as u64,
            });
        }
        let mut names: Vec<&str> = states.iter().chain(&controls).map(Axis::name).collect();
        names.sort_unstable();
        for w in names.windows(2) {
            if let [a, b] = *w
                && a == b
            {
                return Err(DpError::DuplicateAxis { axis: a.to_owned() });
            }
        }
        for (what, axes) in [("state grid", &states), ("control grid", &controls)] {
            let count = axes
                .iter()
                .try_fold(1u64, |acc, a| acc.checked_mul(a.len() as u64))
                .unwrap_or(u64::MAX);
            if count > MAX_INDEX {
                return Err(DpError::TooLarge {
                    what,
                    count,
                    limit: MAX_INDEX,
                });
            }
        }
        Ok(Self {
            states,
            controls,
            constraint: FinalConstraint::None,
            settings: Settings::default(),
        })
    }

    /// Attaches a final-state constraint.
    ///
    /// # Errors
    /// [`DpError::DimensionMismatch`] if the target's length is not the number of state axes,
    /// [`DpError::Setting`] for NaN or reversed bounds or bad weights.
    pub fn with_final_constraint(mut self, constraint: FinalConstraint) -> Result<Self, DpError> {
        constraint.validate(&self.states)?;
        self.constraint = constraint;
        Ok(self)
    }

    /// Replaces the settings.
    ///
    /// # Errors
    /// As [`Settings::validate`].
    pub fn with_settings(mut self, settings: Settings) -> Result<Self, DpError> {
        settings.validate()?;
        self.settings = settings;
        Ok(self)
    }

    /// The state axes.
    pub fn states(&self) -> &[Axis] {
        &self.states
    }

    /// The control axes.
    pub fn controls(&self) -> &[Axis] {
        &self.controls
    }

    /// The final-state constraint.
    pub fn final_constraint(&self) -> &FinalConstraint {
        &self.constraint
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The tolerance of the final target, in the backward pass and in the final status:
    /// [`Settings::target_tolerance`], or the line tolerance of a
    /// [`FinalConstraint::BoundaryLine`] if that is larger (a state that follows a line within
    /// its tolerance must be able to end on the target).
    pub fn target_tolerance(&self) -> f64 {
        let tol = self.settings.target_tolerance;
        match self.constraint.boundary_line() {
            Some(b) => tol.max(b.tolerance_and_cap().0),
            None => tol,
        }
    }

    /// Number of state grid nodes, `∏ N_x`.
    pub fn state_nodes(&self) -> usize {
        self.states.iter().map(Axis::len).product()
    }

    /// Number of controls on the grid, `∏ N_u`.
    pub fn control_count(&self) -> usize {
        self.controls.iter().map(Axis::len).product()
    }

    /// Bytes per stored policy entry: 1, 2 or 4, the smallest that holds every control index and
    /// the "infeasible" sentinel.
    pub fn policy_index_bytes(&self) -> usize {
        let n = self.control_count();
        if n < u8::MAX as usize {
            1
        } else if n < u16::MAX as usize {
            2
        } else {
            4
        }
    }

    /// The level-set backward pass on at most two continuous state axes reads the next stage's
    /// values and levels interleaved ([`crate::Solver`] keeps one such table of the nodes).
    pub(crate) fn interleaves_levels(&self) -> bool {
        self.constraint.is_level_set() && crate::axis::continuous_count(&self.states) <= 2
    }

    /// What a solver with capacity `max_horizon` stages will allocate (stage data excluded).
    pub fn memory_estimate(&self, max_horizon: usize) -> MemoryEstimate {
        let nodes = self.state_nodes() as u64;
        let controls = self.control_count() as u64;
        let stages = max_horizon as u64;
        let f = 8u64;
        let tables = match self.settings.storage {
            Storage::Full => stages.saturating_add(1),
            Storage::PolicyOnly => 2,
        };
        let value_bytes = tables.saturating_mul(nodes).saturating_mul(f);
        let level_bytes = if self.constraint.is_level_set() {
            value_bytes
        } else {
            0
        };
        let policy_bytes = stages
            .saturating_mul(nodes)
            .saturating_mul(self.policy_index_bytes() as u64);
        let nx = self.states.len() as u64;
        let nu = self.controls.len() as u64;
        let grid_points: u64 = self.states.iter().map(|a| a.len() as u64).sum();
        let per_stage_grid = grid_points * f + nx * (2 * f + 48);
        let grids = stages.saturating_add(1).saturating_mul(per_stage_grid);
        let control_table = controls * (nu * f + 4 + 1);
        let pairs = if self.interleaves_levels() { 2 * f } else { 0 };
        let stage_scratch = nodes * (4 + f + 1 + pairs);
        let chunks = nodes.div_ceil(self.settings.chunk_nodes.max(1) as u64);
        let chunk_scratch = chunks * (nx * 4 + nu + 8) * f;
        // Two line points per stage (state, cost, control, flags) and the first nodes inside.
        let lines = if self.constraint.boundary_line().is_some() {
            stages.saturating_add(1).saturating_mul(2 * (3 * f + 8 + 8))
        } else {
            0
        };
        let scratch_bytes = grids + control_table + stage_scratch + chunk_scratch + lines;
        let total_bytes = value_bytes
            .saturating_add(level_bytes)
            .saturating_add(policy_bytes)
            .saturating_add(scratch_bytes);
        MemoryEstimate {
            value_bytes,
            level_bytes,
            policy_bytes,
            scratch_bytes,
            stage_data_bytes: 0,
            total_bytes,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deserialised_problems_are_validated() {
        let good = Problem::new(
            vec![Axis::uniform("x", 0.0, 1.0, 3).unwrap()],
            vec![Axis::uniform("u", 0.0, 1.0, 2).unwrap()],
        )
        .unwrap();
        let spec = ProblemSpec::from(good.clone());
        assert_eq!(Problem::try_from(spec.clone()).unwrap(), good);
        let mut bad = spec.clone();
        bad.settings.chunk_nodes = 0;
        assert!(matches!(
            Problem::try_from(bad),
            Err(DpError::Setting { .. })
        ));
        let mut bad = spec.clone();
        bad.final_constraint = FinalConstraint::Hard(TargetBox::new(vec![], vec![]));
        assert!(matches!(
            Problem::try_from(bad),
            Err(DpError::DimensionMismatch { .. })
        ));
        let mut bad = spec;
        bad.controls.push(Axis::uniform("x", 0.0, 1.0, 2).unwrap());
        assert!(matches!(
            Problem::try_from(bad),
            Err(DpError::DuplicateAxis { .. })
        ));
    }
}
