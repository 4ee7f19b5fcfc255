//! The result of a backward pass: value queries, forward simulation, first controls.

use serde::{Deserialize, Serialize};

use crate::grid::{self, AxisLoc, Cell, Located};
use crate::line::Corner;
use crate::policy::NONE;
use crate::solver::{
    self, Best, NextTables, NextValue, StageEnv, StageRun, build_controls, nan_error, prepare_all,
    target_level,
};
use crate::{Axis, DpError, FinalConstraint, LinePoint, Model, SolveReport, Solver, TerminalCost};

/// How a forward simulation chooses its controls.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ForwardMode {
    /// Re-minimise every stage at the actual (off-grid) state against the stored cost-to-go
    /// (DPM's and DynaProg's default; accurate on coarse grids, needs
    /// [`Storage::Full`](crate::Storage::Full) beyond the first stage). One evaluation of every
    /// control per stage.
    #[default]
    ValueBased,
    /// Read the stored policy at the state node nearest to the actual state (per axis; categorical
    /// axes exactly). Controls, discrete or not, are never interpolated, so the applied control is
    /// always one the backward pass chose; it is re-checked for feasibility at the actual state.
    PolicyBased,
    /// DPM's forward pass for `none` and `Line` (`UseUmap = 1`): the stored control map of the
    /// stage is interpolated multilinearly at the actual state (clamped into the grid), so the
    /// applied control need not lie on the control grid; the model is then prepared and stepped
    /// at that control. Categorical control axes are never interpolated: they take the value of
    /// the corner of largest weight (the nearest node of the cell). A corner node without a
    /// feasible control takes the first control in finite-penalty mode (DPM's first minimum
    /// over controls all cut at `MyInf`) and is left out, with the other weights renormalised,
    /// with true infinity. [`Trajectory::control_index`] is `None` for such stages. Where the
    /// model rules the interpolated control out at the actual state (a control between two
    /// feasible ones need not be feasible: a torque limit, an engine that decouples only at
    /// one end), the control of the corner of largest weight is applied instead, with its
    /// index (DPM would apply the infeasible one). With [`FinalConstraint::BoundaryLine`], a
    /// state beyond a line takes the line's control, and one between a line and the first
    /// node inside blends the line's control with the node's. The cost is the sum of the stage
    /// costs along this simulation, as DPM reports it.
    InterpolatedPolicy,
}

/// The outcome of a forward pass (or of the first step from a state). Not an error.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Status {
    /// A feasible trajectory over the whole horizon (or the requested stages), meeting the final
    /// constraint if one was set.
    #[default]
    Solved,
    /// At `stage` every state node has an infinite cost-to-go (the backward pass's
    /// [`SolveReport::dead_stage`]): no initial state can be completed; `stage` is where the
    /// infeasibility starts.
    Infeasible {
        /// The last stage with no feasible node.
        stage: usize,
    },
    /// The initial state's cost-to-go is infinite (at the cap in finite-penalty mode) although other
    /// states of stage 0 are feasible.
    InitialStateInfeasible,
    /// The forward pass found no feasible control at the state it reached at `stage` (possible off
    /// the grid, where the interpolated cost-to-go is finite but the exact state is not, or for a
    /// stored control that is infeasible at the actual state).
    NoFeasibleControl {
        /// The stage at which the pass stopped.
        stage: usize,
    },
    /// The final state misses the target set (hard or level-set constraint) by `level > 0`
    /// (the largest distance outside, in state units). With the level-set method the trajectory
    /// is then the one that comes closest (Elbert et al.'s fallback).
    TargetMissed {
        /// `max_i max(lo_i - x_i, x_i - hi_i)` at the final (or predicted next) state.
        level: f64,
    },
    /// The backward pass was cancelled by its observer after `stage`; nothing can be simulated.
    Cancelled {
        /// The stage after which it stopped.
        stage: usize,
    },
}

/// The first control of the optimal trajectory from a given state (receding-horizon use).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct FirstStep {
    /// Whether a feasible control exists ([`Status::Solved`] if so).
    pub status: Status,
    /// Linear index of the control on stage 0's grid, if one was found.
    pub control_index: Option<usize>,
    /// The stage cost of that control at the given state.
    pub stage_cost: f64,
    /// Stage cost plus the cost-to-go of the next state: the predicted optimal cost.
    pub cost_to_go: f64,
}

/// A recorded forward simulation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    status: Status,
    first_stage: usize,
    nx: usize,
    nu: usize,
    ns: usize,
    states: Vec<f64>,
    controls: Vec<f64>,
    control_indices: Vec<u32>,
    stage_costs: Vec<f64>,
    signals: Vec<f64>,
    state_names: Vec<String>,
    control_names: Vec<String>,
    signal_names: Vec<String>,
    terminal_cost: f64,
    final_level: f64,
    edge_count: usize,
    first_edge: Option<(usize, usize)>,
}

impl Trajectory {
    /// An empty trajectory, to be filled (and its buffers reused) by
    /// [`Solution::simulate_into`].
    pub fn new() -> Self {
        Self::default()
    }

    /// Whether the trajectory is complete and feasible.
    pub fn status(&self) -> Status {
        self.status
    }

    /// The stage the simulation started at (0 unless [`Solution::simulate_from`] was used);
    /// index 0 of the accessors is this stage.
    pub fn first_stage(&self) -> usize {
        self.first_stage
    }

    /// Stages simulated (controls applied).
    pub fn stages(&self) -> usize {
        self.stage_costs.len()
    }

    /// Sum of the stage costs plus the terminal cost (for a complete trajectory).
    /// Zero (not `-0`) for an empty trajectory.
    pub fn total_cost(&self) -> f64 {
        self.stage_costs.iter().fold(0.0, |a, &c| a + c) + self.terminal_cost
    }

    /// Terminal cost at the final state, with the penalty of a
    /// [`FinalConstraint::Penalty`]; zero for a trajectory cut short.
    pub fn terminal_cost(&self) -> f64 {
        self.terminal_cost
    }

    /// The target's level at the final state (`<= 0` inside); `-inf` without a target.
    pub fn final_level(&self) -> f64 {
        self.final_level
    }

    /// State `k` (`0..=stages()`), `None` beyond the simulated stages.
    pub fn state(&self, k: usize) -> Option<&[f64]> {
        block(&self.states, k, self.nx, self.stages() + 1)
    }

    /// The final state (`state(stages())`), `None` for a trajectory that never started.
    pub fn final_state(&self) -> Option<&[f64]> {
        self.state(self.stages())
    }

    /// Control applied at stage `k` (`0..stages()`), `None` beyond the simulated stages.
    pub fn control(&self, k: usize) -> Option<&[f64]> {
        block(&self.controls, k, self.nu, self.stages())
    }

    /// Linear index of the control applied at stage `k`.
    /// `None` for a stage out of range or an interpolated control
    /// ([`ForwardMode::InterpolatedPolicy`]).
    pub fn control_index(&self, k: usize) -> Option<usize> {
        self.control_indices
            .get(k)
            .filter(|&&c| c != NONE)
            .map(|&c| c as usize)
    }

    /// Stage costs.
    pub fn stage_costs(&self) -> &[f64] {
        &self.stage_costs
    }

    /// The model's signals at stage `k` (in [`Model::signal_names`] order), `None` beyond the
    /// simulated stages.
    pub fn signals(&self, k: usize) -> Option<&[f64]> {
        block(&self.signals, k, self.ns, self.stages())
    }

    /// One named signal over all stages, or `None` if the model has no such signal.
    pub fn signal(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.signal_names.iter().position(|n| n == name)?;
        Some(self.signals.chunks(self.ns).map(|s| s[j]).collect())
    }

    /// One state component over all stages, by axis name.
    pub fn state_series(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.state_names.iter().position(|n| n == name)?;
        Some(self.states.chunks(self.nx).map(|s| s[j]).collect())
    }

    /// One control component over all stages, by axis name.
    pub fn control_series(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.control_names.iter().position(|n| n == name)?;
        Some(self.controls.chunks(self.nu).map(|s| s[j]).collect())
    }

    /// State axis names.
    pub fn state_names(&self) -> &[String] {
        &self.state_names
    }

    /// Control axis names.
    pub fn control_names(&self) -> &[String] {
        &self.control_names
    }

    /// Signal names.
    pub fn signal_names(&self) -> &[String] {
        &self.signal_names
    }

    /// How many `(stage, axis)` pairs of stages `1..=stages()` have a continuous state on its
    /// grid's bound: a trajectory that hugs the grid edge suggests the grid is too narrow.
    pub fn edge_count(&self) -> usize {
        self.edge_count
    }

    /// The first such `(stage, state axis)`.
    pub fn first_edge(&self) -> Option<(usize, usize)> {
        self.first_edge
    }

    fn reset<M: Model>(&mut self, states: &[Axis], controls: &[Axis], model: &M) {
        self.nx = states.len();
        self.nu = controls.len();
        let names = model.signal_names();
        self.ns = names.len();
        self.status = Status::Solved;
        self.first_stage = 0;
        self.states.clear();
        self.controls.clear();
        self.control_indices.clear();
        self.stage_costs.clear();
        self.signals.clear();
        self.terminal_cost = 0.0;
        self.final_level = f64::NEG_INFINITY;
        self.edge_count = 0;
        self.first_edge = None;
        sync_names(&mut self.state_names, states.iter().map(Axis::name));
        sync_names(&mut self.control_names, controls.iter().map(Axis::name));
        sync_names(&mut self.signal_names, names.iter().copied());
    }
}

/// Entry `k` of `count` blocks of `width` values (`None` for `k >= count`; a zero width gives
/// an empty block for every stage in range).
fn block(v: &[f64], k: usize, width: usize, count: usize) -> Option<&[f64]> {
    if k >= count {
        return None;
    }
    v.get(k * width..(k + 1) * width)
}

/// Replaces `dst` by `src` only if they differ (so a reused trajectory allocates nothing).
fn sync_names<'s>(dst: &mut Vec<String>, src: impl Iterator<Item = &'s str> + Clone) {
    if !dst.iter().map(String::as_str).eq(src.clone()) {
        dst.clear();
        dst.extend(src.map(str::to_owned));
    }
}

/// A cost-to-go table of one stage with its grid, owned: a [`TerminalCost`] for later solves
/// (an MPC horizon ending on an offline value function).
///
/// Off-grid queries are interpolated with the engine's rules; outside the grid it is `+inf`.
/// The default is an empty table of no state axes (NaN for any state), to fill with
/// [`Solution::value_table_into`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ValueTable {
    locs: Vec<AxisLoc>,
    coords: Vec<f64>,
    values: Vec<f64>,
    renormalise: bool,
}

impl ValueTable {
    /// The tabulated values (first state axis fastest).
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The tabulated values, to change in place (for example the weighted mean of the tables
    /// of several solves on one grid).
    pub fn values_mut(&mut self) -> &mut [f64] {
        &mut self.values
    }

    /// Interpolated value at `x` (with the [`InfiniteCorners`](crate::InfiniteCorners) rule of
    /// the solve it came from): `+inf` outside the grid, NaN for a wrong length (so that a solve
    /// using it reports [`DpError::TerminalNan`]).
    pub fn value(&self, x: &[f64]) -> f64 {
        if x.len() != self.locs.len() {
            return f64::NAN;
        }
        let mut cell = Cell::default();
        match grid::locate(&self.locs, &self.coords, x, &mut cell) {
            Located::Inside => {
                let v = grid::interp(&self.values, &cell);
                if v == f64::INFINITY && self.renormalise {
                    cell.interp_finite(&self.values)
                } else {
                    v
                }
            }
            Located::Outside(_) => f64::INFINITY,
            Located::Nan(_) => f64::NAN,
        }
    }
}

impl TerminalCost for ValueTable {
    fn terminal_cost(&self, x: &[f64]) -> f64 {
        self.value(x)
    }
}

/// A solved problem: borrowed from its [`Solver`] together with the model, inputs and terminal
/// cost it was solved for, so forward passes cannot mix them up.
pub struct Solution<'a, M: Model> {
    solver: &'a mut Solver<M>,
    model: &'a M,
    inputs: &'a [M::Input],
    terminal: &'a dyn TerminalCost,
}

impl<M: Model> std::fmt::Debug for Solution<'_, M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Solution")
            .field("report", &self.solver.report)
            .finish_non_exhaustive()
    }
}

impl<'a, M: Model> Solution<'a, M> {
    pub(crate) fn new(
        solver: &'a mut Solver<M>,
        model: &'a M,
        inputs: &'a [M::Input],
        terminal: &'a dyn TerminalCost,
    ) -> Self {
        Self {
            solver,
            model,
            inputs,
            terminal,
        }
    }

    /// Statistics and diagnostics of the backward pass.
    pub fn report(&self) -> &SolveReport {
        &self.solver.report
    }

    /// Stages solved.
    pub fn horizon(&self) -> usize {
        self.solver.report.horizon
    }

    fn check_stage(&self, stage: usize) -> Result<(), DpError> {
        if stage > self.horizon() {
            return Err(DpError::StageOutOfRange {
                stage,
                horizon: self.horizon(),
            });
        }
        Ok(())
    }

    /// Stages below the one a cancelled solve stopped after were not computed, nor stage 0
    /// without [`Settings::stage_zero_on_grid`](crate::Settings::stage_zero_on_grid).
    fn check_computed(&self, stage: usize, what: &'static str) -> Result<(), DpError> {
        if stage < self.solver.first_grid_stage() && stage < self.horizon() {
            return Err(DpError::NotStored {
                what,
                stage,
                why: "Settings::stage_zero_on_grid is false",
            });
        }
        match self.solver.report.cancelled_at {
            Some(at) if stage < at => Err(DpError::NotStored {
                what,
                stage,
                why: "the solve was cancelled before this stage",
            }),
            _ => Ok(()),
        }
    }

    fn check_value_stored(&self, stage: usize, what: &'static str) -> Result<(), DpError> {
        self.check_stage(stage)?;
        self.check_computed(stage, what)?;
        if !self.solver.has_value(stage) {
            return Err(DpError::NotStored {
                what,
                stage,
                why: "Storage::PolicyOnly keeps stages 0 and 1 only",
            });
        }
        if what == "level-set function" && !self.solver.problem.constraint.is_level_set() {
            return Err(DpError::NotStored {
                what,
                stage,
                why: "the final constraint is not FinalConstraint::LevelSet",
            });
        }
        Ok(())
    }

    /// The cost-to-go table of `stage` on its grid (first state axis fastest).
    ///
    /// # Errors
    /// [`DpError::StageOutOfRange`], or [`DpError::NotStored`] in low-memory storage.
    pub fn values(&self, stage: usize) -> Result<&[f64], DpError> {
        self.check_value_stored(stage, "cost-to-go")?;
        let n = self.solver.shape.nodes;
        let s = self.solver.slot(stage) * n;
        Ok(&self.solver.tables.values[s..s + n])
    }

    /// The level-set table `I_k` of `stage` (level-set method only).
    ///
    /// # Errors
    /// As [`Solution::values`], and [`DpError::NotStored`] without the level-set method.
    pub fn levels(&self, stage: usize) -> Result<&[f64], DpError> {
        self.check_value_stored(stage, "level-set function")?;
        let n = self.solver.shape.nodes;
        let s = self.solver.slot(stage) * n;
        Ok(&self.solver.tables.levels[s..s + n])
    }

    /// The boundary lines of `stage` (boundary-line method), lower and upper: the extreme
    /// states from which the target's bounds can still be reached and the cost of following
    /// them. `None` without [`FinalConstraint::BoundaryLine`], for a stage out of range, and for
    /// a stage the backward pass did not compute (a cancelled or dead solve, stage 0 without
    /// [`Settings::stage_zero_on_grid`](crate::Settings::stage_zero_on_grid)).
    pub fn boundary_line(&self, stage: usize) -> Option<(LinePoint, LinePoint)> {
        let s = &*self.solver;
        s.problem.constraint.boundary_line()?;
        if stage > self.horizon() || self.check_computed(stage, "boundary line").is_err() {
            return None;
        }
        let computed_from = s.report.dead_stage.map_or(0, |d| d + 1);
        if stage < computed_from && stage < self.horizon() {
            return None;
        }
        s.lines.stages.get(stage).map(|l| (l.lower, l.upper))
    }

    /// The stored policy: the control index chosen at `(stage, node)`, `None` if infeasible.
    ///
    /// # Errors
    /// [`DpError::StageOutOfRange`] for `stage >= horizon`, [`DpError::NodeOutOfRange`],
    /// [`DpError::NotStored`] for a stage a cancelled solve did not reach.
    pub fn policy(&self, stage: usize, node: usize) -> Result<Option<usize>, DpError> {
        if stage >= self.horizon() {
            return Err(DpError::StageOutOfRange {
                stage,
                horizon: self.horizon(),
            });
        }
        self.check_node(node)?;
        self.check_computed(stage, "policy")?;
        let n = self.solver.shape.nodes;
        Ok(self.solver.tables.policy.get(stage, n, node))
    }

    /// The control values the stored policy chose at `(stage, node)`, on that stage's control
    /// grid (after [`Model::control_bounds`], so they can differ from stage to stage), written
    /// into `u`; returns the control index as [`Solution::policy`] does, `None` (and `u`
    /// untouched) where nothing is feasible.
    ///
    /// # Errors
    /// As [`Solution::policy`], [`DpError::DimensionMismatch`] for a wrong `u` length, and an
    /// error of the model's control bounds.
    pub fn policy_values(
        &mut self,
        stage: usize,
        node: usize,
        u: &mut [f64],
    ) -> Result<Option<usize>, DpError> {
        let nu = self.solver.shape.nu;
        self.check_len("control output", u.len(), nu)?;
        let Some(ci) = self.policy(stage, node)? else {
            return Ok(None);
        };
        self.stage_controls(stage, false)?;
        u.copy_from_slice(&self.solver.controls.u[ci * nu..ci * nu + nu]);
        Ok(Some(ci))
    }

    /// The grid points of state axis `axis` at `stage` (after the model's stage bounds and,
    /// with a moving boundary-line grid, spanning the stage's lines).
    ///
    /// # Errors
    /// [`DpError::StageOutOfRange`], [`DpError::AxisOutOfRange`].
    pub fn grid_points(&self, stage: usize, axis: usize) -> Result<&[f64], DpError> {
        self.check_stage(stage)?;
        let (locs, coords) = self.solver.grids.stage(&self.solver.shape, stage);
        locs.get(axis)
            .map(|l| &coords[l.off..l.off + l.n])
            .ok_or(DpError::AxisOutOfRange {
                axis,
                axes: locs.len(),
            })
    }

    /// The coordinates of state node `node` at `stage`, written into `x`.
    ///
    /// # Errors
    /// [`DpError::StageOutOfRange`], [`DpError::NodeOutOfRange`], [`DpError::DimensionMismatch`]
    /// for a wrong `x` length.
    pub fn node_state(&self, stage: usize, node: usize, x: &mut [f64]) -> Result<(), DpError> {
        self.check_stage(stage)?;
        self.check_len("state", x.len(), self.solver.shape.nx)?;
        let (locs, coords) = self.solver.grids.stage(&self.solver.shape, stage);
        self.check_node(node)?;
        grid::node_state(locs, coords, node, x);
        Ok(())
    }

    fn check_node(&self, node: usize) -> Result<(), DpError> {
        let nodes = self.solver.shape.nodes;
        if node >= nodes {
            return Err(DpError::NodeOutOfRange { node, nodes });
        }
        Ok(())
    }

    fn check_len(&self, field: &str, got: usize, expected: usize) -> Result<(), DpError> {
        if got != expected {
            return Err(DpError::DimensionMismatch {
                field: field.to_owned(),
                got,
                expected,
            });
        }
        Ok(())
    }

    /// Validates a state at a stage and returns its located cell.
    fn locate_state(&self, stage: usize, x: &[f64], cell: &mut Cell) -> Result<(), DpError> {
        self.check_len("state", x.len(), self.solver.shape.nx)?;
        let (locs, coords) = self.solver.grids.stage(&self.solver.shape, stage);
        match grid::locate(locs, coords, x, cell) {
            Located::Inside => Ok(()),
            Located::Outside(j) | Located::Nan(j) => {
                let a = &self.solver.problem.states[j];
                let l = &locs[j];
                if a.is_categorical() {
                    Err(DpError::NotACategory {
                        stage,
                        axis: a.name().to_owned(),
                        value: x[j],
                    })
                } else {
                    Err(DpError::StateOutsideGrid {
                        stage,
                        axis: a.name().to_owned(),
                        value: x[j],
                        lo: l.lo,
                        hi: l.hi,
                    })
                }
            }
        }
    }

    /// The cost-to-go `V_stage(x)` at any state of the stage's grid range (interpolated, or
    /// towards a boundary line's cost next to it; at the final stage, the terminal cost and
    /// constraint evaluated exactly). `+inf` (the cap) if infeasible.
    ///
    /// # Errors
    /// [`DpError::StateOutsideGrid`] / [`DpError::NotACategory`] for a state off the grid,
    /// [`DpError::NotStored`] in low-memory storage, [`DpError::StageOutOfRange`].
    pub fn value(&self, stage: usize, x: &[f64]) -> Result<f64, DpError> {
        self.check_value_stored(stage, "cost-to-go")?;
        let mut cell = Cell::default();
        self.locate_state(stage, x, &mut cell)?;
        if stage == self.horizon() {
            let f = self.terminal.terminal_cost(x);
            return Ok(solver::terminal_value(
                &self.solver.problem.constraint,
                self.solver.problem.target_tolerance(),
                f,
                x,
            )
            .min(self.solver.cap));
        }
        Ok(self.stored_value(stage, x, &cell))
    }

    /// The stored cost-to-go of stage `stage < horizon` at `x` (located in `cell`): the
    /// boundary lines' rule where they apply, else the interpolation.
    fn stored_value(&self, stage: usize, x: &[f64], cell: &Cell) -> f64 {
        let n = self.solver.shape.nodes;
        let table = &self.solver.tables.values[self.solver.slot(stage) * n..][..n];
        if self.boundary_line(stage).is_some()
            && let Some(line) = self.solver.lines.stages.get(stage)
        {
            match line.value(table, x[0]) {
                Err(()) => return self.solver.cap,
                Ok(Some(v)) => return v.min(self.solver.cap),
                Ok(None) => {}
            }
        }
        self.interp(table, cell)
    }

    /// Interpolation with the problem's [`InfiniteCorners`](crate::InfiniteCorners) rule.
    fn interp(&self, table: &[f64], cell: &Cell) -> f64 {
        let v = grid::interp(table, cell);
        if v == f64::INFINITY && self.renormalise() {
            cell.interp_finite(table)
        } else {
            v
        }
    }

    fn renormalise(&self) -> bool {
        self.solver.problem.settings.infinite_corners == crate::InfiniteCorners::Renormalise
    }

    /// The level-set function `I_stage(x)` (level-set method only): `<= 0` where the target can
    /// still be reached.
    ///
    /// # Errors
    /// As [`Solution::value`].
    pub fn level(&self, stage: usize, x: &[f64]) -> Result<f64, DpError> {
        self.check_value_stored(stage, "level-set function")?;
        let mut cell = Cell::default();
        self.locate_state(stage, x, &mut cell)?;
        if stage == self.horizon() {
            return Ok(target_level(&self.solver.problem.constraint, x));
        }
        let n = self.solver.shape.nodes;
        let s = self.solver.slot(stage) * n;
        Ok(self.interp(&self.solver.tables.levels[s..s + n], &cell))
    }

    /// An owned copy of the cost-to-go of `stage` with its grid, usable as the terminal cost of
    /// another solve.
    ///
    /// # Errors
    /// As [`Solution::values`].
    pub fn value_table(&self, stage: usize) -> Result<ValueTable, DpError> {
        let mut table = ValueTable::default();
        self.value_table_into(stage, &mut table)?;
        Ok(table)
    }

    /// [`Solution::value_table`] into `out`, reusing its buffers (no allocation once they are
    /// large enough).
    ///
    /// # Errors
    /// As [`Solution::values`]; `out` is unchanged then.
    pub fn value_table_into(&self, stage: usize, out: &mut ValueTable) -> Result<(), DpError> {
        let values = self.values(stage)?;
        let (locs, coords) = self.solver.grids.stage(&self.solver.shape, stage);
        out.values.clear();
        out.values.extend_from_slice(values);
        out.locs.clear();
        out.locs.extend_from_slice(locs);
        out.coords.clear();
        out.coords.extend_from_slice(coords);
        out.renormalise = self.renormalise();
        Ok(())
    }

    /// The optimal first control from the exact state `x0`, re-optimised against the cost-to-go
    /// of stage 1 (works in both storage modes; allocates nothing). Writes the control into `u`.
    ///
    /// # Errors
    /// [`DpError::DimensionMismatch`] for wrong `x0` or `u` lengths, [`DpError::StateOutsideGrid`]
    /// / [`DpError::NotACategory`] for an `x0` off the grid, [`DpError::ForwardNan`].
    pub fn first_control(&mut self, x0: &[f64], u: &mut [f64]) -> Result<FirstStep, DpError> {
        self.check_len("control output", u.len(), self.solver.shape.nu)?;
        let mut cell = Cell::default();
        self.locate_state(0, x0, &mut cell)?;
        if let Some(status) = self.blocked(0) {
            return Ok(FirstStep {
                status,
                ..FirstStep::default()
            });
        }
        let b = self.value_step(0, x0)?;
        if b.control == NONE {
            return Ok(FirstStep {
                status: Status::InitialStateInfeasible,
                control_index: None,
                stage_cost: f64::INFINITY,
                cost_to_go: f64::INFINITY,
            });
        }
        let ci = b.control as usize;
        let nu = self.solver.shape.nu;
        u.copy_from_slice(&self.solver.controls.u[ci * nu..ci * nu + nu]);
        let cost = self
            .redo_step(0, x0, Some(ci), None)
            .unwrap_or(f64::INFINITY);
        let status = if self.solver.problem.constraint.is_level_set() && b.level > 0.0 {
            Status::TargetMissed { level: b.level }
        } else if b.value >= self.solver.cap {
            Status::InitialStateInfeasible
        } else {
            Status::Solved
        };
        Ok(FirstStep {
            status,
            control_index: Some(ci),
            stage_cost: cost,
            cost_to_go: b.value,
        })
    }

    /// Simulates the whole horizon from `x0` and records it.
    ///
    /// # Errors
    /// As [`Solution::simulate_into`].
    pub fn simulate(&mut self, x0: &[f64], mode: ForwardMode) -> Result<Trajectory, DpError> {
        let mut t = Trajectory::new();
        self.simulate_into(x0, mode, usize::MAX, &mut t)?;
        Ok(t)
    }

    /// Simulates at most `max_stages` stages from `x0` into `traj`, reusing its buffers (no
    /// allocation once they are large enough). The terminal cost and final checks apply only if
    /// the pass reaches the end of the horizon.
    ///
    /// # Errors
    /// As [`Solution::simulate_from`].
    pub fn simulate_into(
        &mut self,
        x0: &[f64],
        mode: ForwardMode,
        max_stages: usize,
        traj: &mut Trajectory,
    ) -> Result<(), DpError> {
        self.simulate_from(0, x0, mode, max_stages, traj)
    }

    /// Simulates at most `max_stages` stages starting at stage `stage` from state `x` (DPM's
    /// restart from a stored solution). The trajectory's index 0 is stage `stage`
    /// ([`Trajectory::first_stage`]).
    ///
    /// # Errors
    /// [`DpError::StageOutOfRange`], [`DpError::DimensionMismatch`],
    /// [`DpError::StateOutsideGrid`] / [`DpError::NotACategory`] for `x`, [`DpError::NotStored`]
    /// for a value-based pass needing cost-to-go tables that low-memory storage did not keep,
    /// [`DpError::ForwardNan`].
    pub fn simulate_from(
        &mut self,
        stage: usize,
        x: &[f64],
        mode: ForwardMode,
        max_stages: usize,
        traj: &mut Trajectory,
    ) -> Result<(), DpError> {
        self.check_stage(stage)?;
        let mut cell = Cell::default();
        self.locate_state(stage, x, &mut cell)?;
        let h = self.horizon();
        let end = stage + (h - stage).min(max_stages);
        // A value-based stage k reads V_{k+1}, except the last one (the terminal cost).
        let need = end.min(h.saturating_sub(1));
        if mode == ForwardMode::ValueBased && need > stage && !self.solver.has_value(need) {
            return Err(DpError::NotStored {
                what: "cost-to-go",
                stage: need,
                why: "a value-based forward pass needs Storage::Full",
            });
        }
        traj.reset(
            &self.solver.problem.states,
            &self.solver.problem.controls,
            self.model,
        );
        traj.first_stage = stage;
        traj.states.extend_from_slice(x);
        if let Some(status) = self.blocked(stage) {
            traj.status = status;
            return Ok(());
        }
        if self.solver.has_value(stage) {
            let v = if stage == h {
                self.value(stage, x)?
            } else {
                self.stored_value(stage, x, &cell)
            };
            if v >= self.solver.cap {
                traj.status = Status::InitialStateInfeasible;
                return Ok(());
            }
        }
        let nu = self.solver.shape.nu;
        let mut xs = std::mem::take(&mut self.solver.fwd.x);
        xs.copy_from_slice(x);
        let result = self.run_forward(&mut xs, mode, stage..end, traj, nu);
        self.solver.fwd.x = xs;
        result?;
        if traj.status == Status::Solved && stage + traj.stages() == h {
            self.finish(traj);
        }
        Ok(())
    }

    fn run_forward(
        &mut self,
        x: &mut [f64],
        mode: ForwardMode,
        stages: std::ops::Range<usize>,
        traj: &mut Trajectory,
        nu: usize,
    ) -> Result<(), DpError> {
        let start = stages.start;
        for k in stages {
            let on_grid = k >= self.solver.first_grid_stage();
            // `None`: an interpolated control (in the forward scratch); `Some(ci)`: a grid one.
            let mut fallback = None;
            let choice: Option<Option<usize>> = match mode {
                ForwardMode::PolicyBased if on_grid => self.nearest_policy_control(k, x)?.map(Some),
                ForwardMode::InterpolatedPolicy if on_grid => {
                    match self.interpolated_control(k, x)? {
                        Some((true, near)) => {
                            fallback = Some(near);
                            Some(None)
                        }
                        Some((false, near)) => self.prepare_one(k, near).then_some(Some(near)),
                        None => None,
                    }
                }
                // Value-based, and stage 0 without the grid pass (no stored policy).
                _ => {
                    let b = self.value_step(k, x)?;
                    (b.control != NONE).then_some(Some(b.control as usize))
                }
            };
            let Some(mut ci) = choice else {
                // Nothing feasible from the very state the pass started at is the initial
                // state's infeasibility, whether or not its cost-to-go was tabulated.
                traj.status = if k == start {
                    Status::InitialStateInfeasible
                } else {
                    Status::NoFeasibleControl { stage: k }
                };
                return Ok(());
            };
            let ns = traj.ns;
            let at = traj.signals.len();
            traj.signals.resize(at + ns, 0.0);
            let mut cost = self.redo_step(k, x, ci, Some(&mut traj.signals[at..at + ns]));
            let mut cell = Cell::default();
            if let Some(near) = fallback
                && !self.interpolated_ok(k, cost, &mut cell)
            {
                // An interpolated control the model rules out at the actual state (controls
                // between two feasible ones need not be feasible), or one that leaves the next
                // stage's boundary lines: the control of the line it crosses, else the nearest
                // corner's.
                let line = self.crossed_line(k).and_then(|p| p.control);
                for cand in line.into_iter().chain([near]) {
                    if self.prepare_one(k, cand) {
                        ci = Some(cand);
                        cost = self.redo_step(k, x, ci, Some(&mut traj.signals[at..at + ns]));
                        if self.interpolated_ok(k, cost, &mut cell) {
                            break;
                        }
                    }
                }
            }
            // The next state is in the solver's forward scratch after redo_step.
            let xn = &self.solver.fwd.xn;
            let Some(cost) = cost.filter(|_| self.next_inside(k, Some(0.0), &mut cell)) else {
                traj.signals.truncate(at);
                traj.status = Status::NoFeasibleControl { stage: k };
                return Ok(());
            };
            let (locs, _) = self.solver.grids.stage(&self.solver.shape, k + 1);
            for (j, (l, &v)) in locs.iter().zip(xn.iter()).enumerate() {
                let continuous = matches!(l.kind, grid::LocKind::Uniform | grid::LocKind::Grid);
                if continuous && (v <= l.lo || v >= l.hi) {
                    traj.edge_count += 1;
                    if traj.first_edge.is_none() {
                        traj.first_edge = Some((k + 1, j));
                    }
                }
            }
            let s = &*self.solver;
            let u = match ci {
                Some(ci) => &s.controls.u[ci * nu..ci * nu + nu],
                None => &s.fwd_u[..],
            };
            traj.controls.extend_from_slice(u);
            traj.control_indices.push(ci.map_or(NONE, |ci| ci as u32));
            traj.stage_costs.push(cost);
            traj.states.extend_from_slice(xn);
            x.copy_from_slice(&self.solver.fwd.xn);
        }
        Ok(())
    }

    /// Whether a feasible step of stage `k` (`cost`) left its next state (in the forward
    /// scratch) on the grid of stage `k + 1`.
    fn next_inside(&self, k: usize, cost: Option<f64>, cell: &mut Cell) -> bool {
        let (locs, coords) = self.solver.grids.stage(&self.solver.shape, k + 1);
        cost.is_some() && grid::locate(locs, coords, &self.solver.fwd.xn, cell) == Located::Inside
    }

    /// Whether an interpolated step of stage `k` is acceptable: feasible, on the next grid and
    /// (boundary-line method) between the next stage's lines.
    fn interpolated_ok(&self, k: usize, cost: Option<f64>, cell: &mut Cell) -> bool {
        self.next_inside(k, cost, cell) && self.crossed_line(k).is_none()
    }

    /// The line of stage `k` whose side the next state in the forward scratch left (beyond
    /// the line of stage `k + 1` by more than the tolerance), if any.
    fn crossed_line(&self, k: usize) -> Option<LinePoint> {
        let s = &*self.solver;
        let (now, next) = (s.lines.stages.get(k)?, s.lines.stages.get(k + 1)?);
        let x = s.fwd.xn[0];
        if next.lower.active && x < next.lower.state - next.tol {
            Some(now.lower)
        } else if next.upper.active && x > next.upper.state + next.tol {
            Some(now.upper)
        } else {
            None
        }
    }

    /// Terminal cost and final checks of a complete trajectory.
    fn finish(&self, traj: &mut Trajectory) {
        let nx = traj.nx;
        let at = traj.states.len() - nx;
        // Field-level borrows: the final state is read while other fields are written.
        let xn = &traj.states[at..];
        let c = &self.solver.problem.constraint;
        let f = self.terminal.terminal_cost(xn);
        traj.terminal_cost = match c {
            FinalConstraint::Penalty { target, weights } => {
                f + target.weighted_violation(xn, weights)
            }
            _ => f,
        };
        if let Some(t) = c.target() {
            traj.final_level = t.level(xn);
            if matches!(
                c,
                FinalConstraint::Hard(_)
                    | FinalConstraint::LevelSet(_)
                    | FinalConstraint::BoundaryLine(_)
            ) && traj.final_level > self.solver.problem.target_tolerance()
            {
                traj.status = Status::TargetMissed {
                    level: traj.final_level,
                };
            }
        }
    }

    /// A status that stops every forward pass from `stage` before it starts.
    fn blocked(&self, stage: usize) -> Option<Status> {
        let r = &self.solver.report;
        if let Some(at) = r.cancelled_at {
            return Some(Status::Cancelled { stage: at });
        }
        r.dead_stage
            .filter(|&d| d >= stage)
            .map(|d| Status::Infeasible { stage: d })
    }

    /// Makes the control table hold stage `k`'s grid. If it does not already, it is rebuilt and,
    /// with `all`, every control is prepared; otherwise no control's data counts as prepared.
    /// Returns whether every control's data is that of stage `k`.
    fn stage_controls(&mut self, k: usize, all: bool) -> Result<bool, DpError> {
        let s = &mut *self.solver;
        if s.controls.prepared == Some(k) {
            return Ok(true);
        }
        let input = &self.inputs[k];
        build_controls(
            &s.problem.controls,
            &s.shape,
            &mut s.controls,
            self.model,
            k,
            input,
        )?;
        if all {
            let nu = s.shape.nu;
            let _ = prepare_all(&mut s.controls, self.model, k, input, nu, false, None);
            s.controls.prepared = Some(k);
        } else {
            s.controls.prepared = None;
        }
        Ok(all)
    }

    /// Re-minimises stage `k` at the exact state `x`.
    fn value_step(&mut self, k: usize, x: &[f64]) -> Result<Best, DpError> {
        self.stage_controls(k, true)?;
        let s = &mut *self.solver;
        let input = &self.inputs[k];
        let (locs, coords) = s.grids.stage(&s.shape, k);
        let (next_locs, next_coords) = s.grids.stage(&s.shape, k + 1);
        let env = StageEnv {
            model: self.model,
            stage: k,
            input,
            locs,
            coords,
            u: &s.controls.u,
            nu: s.shape.nu,
            data: &s.controls.data,
            feasible: &s.controls.feasible,
            cap: s.cap,
            dpm_level_set: false,
        };
        let mut nan = None;
        let h = s.report.horizon;
        let n = s.shape.nodes;
        let at = s.slot(k + 1) * n;
        let sc = &mut s.fwd;
        let next = NextTables {
            locs: next_locs,
            coords: next_coords,
            v: &s.tables.values[at..at + n],
            l: if s.problem.constraint.is_level_set() {
                &s.tables.levels[at..at + n]
            } else {
                &[]
            },
            pairs: None,
            last: k + 1 == h,
            terminal: self.terminal,
            line: s.lines.stages.get(k + 1),
        };
        let point = Point {
            x,
            xn: &mut sc.xn,
            block: &mut sc.block,
            cell: &mut sc.cell,
            nan: &mut nan,
        };
        let b = solver::dispatch(&s.problem, &s.shape, &env, &next, point);
        if let Some(nan) = nan {
            return Err(match nan_error(&s.problem.states, k, nan) {
                DpError::ModelNan {
                    stage,
                    control,
                    output,
                    value,
                    ..
                } => DpError::ForwardNan {
                    stage,
                    control,
                    output,
                    value,
                },
                other => other,
            });
        }
        Ok(b)
    }

    /// The stored control at the node nearest to `x`, prepared at stage `k`.
    fn nearest_policy_control(&mut self, k: usize, x: &[f64]) -> Result<Option<usize>, DpError> {
        let s = &mut *self.solver;
        let (locs, coords) = s.grids.stage(&s.shape, k);
        let Some(node) = grid::nearest_node(locs, coords, x) else {
            return Ok(None);
        };
        let Some(ci) = s.tables.policy.get(k, s.shape.nodes, node) else {
            return Ok(None);
        };
        if self.stage_controls(k, false)? {
            // Everything of this stage is prepared already (stage 0 after the backward pass).
            return Ok(self.solver.controls.ok[ci].then_some(ci));
        }
        // Only this control's data is made fresh.
        let s = &mut *self.solver;
        let input = &self.inputs[k];
        let nu = s.shape.nu;
        let ok = self.model.prepare(
            k,
            &s.controls.u[ci * nu..ci * nu + nu],
            input,
            &mut s.controls.data[ci],
        );
        Ok(ok.then_some(ci))
    }

    /// Steps the model at `(x, control ci)` of stage `k` (controls and data already prepared;
    /// `None`: the interpolated control of the forward scratch), recording the signals if
    /// given; leaves the next state in the forward scratch.
    fn redo_step(
        &mut self,
        k: usize,
        x: &[f64],
        ci: Option<usize>,
        signals: Option<&mut [f64]>,
    ) -> Option<f64> {
        let s = &mut *self.solver;
        let nu = s.shape.nu;
        let (u, data) = match ci {
            Some(ci) => (&s.controls.u[ci * nu..ci * nu + nu], &s.controls.data[ci]),
            None => (&s.fwd_u[..], &s.fwd_data),
        };
        let input = &self.inputs[k];
        let cost = match signals {
            Some(sig) => self
                .model
                .step_and_record(k, x, u, input, data, &mut s.fwd.xn, sig)?,
            None => self.model.step(k, x, u, input, data, &mut s.fwd.xn)?,
        };
        (cost < f64::INFINITY && cost > f64::NEG_INFINITY).then_some(cost)
    }

    /// DPM's interpolated control map of stage `k` at `x` (clamped into the grid), written into
    /// the forward scratch and prepared there. Returns whether the model accepted the
    /// interpolated control and the control of the corner of largest weight (the fallback);
    /// `None` if no corner has a control.
    fn interpolated_control(
        &mut self,
        k: usize,
        x: &[f64],
    ) -> Result<Option<(bool, usize)>, DpError> {
        self.stage_controls(k, false)?;
        let s = &mut *self.solver;
        let input = &self.inputs[k];
        let (locs, coords) = s.grids.stage(&s.shape, k);
        s.fwd_xc.copy_from_slice(x);
        solver::clamp_into(locs, &mut s.fwd_xc);
        let cell = &mut s.fwd.cell;
        if grid::locate(locs, coords, &s.fwd_xc, cell) != Located::Inside {
            return Ok(None);
        }
        let nodes = s.shape.nodes;
        let nu = s.shape.nu;
        let finite = s.cap < f64::INFINITY;
        let policy = &s.tables.policy;
        let cell = &*cell;
        // A corner's weight and control: the stored one, or DPM's first control at a node
        // where every control is cut at MyInf.
        let corner = |mask: usize| -> (f64, Option<usize>) {
            let mut w = 1.0;
            let mut idx = cell.base;
            for d in 0..cell.m {
                if mask >> d & 1 == 1 {
                    w *= cell.frac[d];
                    idx += cell.stride[d];
                } else {
                    w *= 1.0 - cell.frac[d];
                }
            }
            (w, policy.get(k, nodes, idx))
        };
        let mut wsum = 0.0;
        let mut nearest: Option<(f64, usize)> = None;
        s.fwd_u.fill(0.0);
        let mut add = |w: f64, ci: Option<usize>| {
            let Some(ci) = ci.or(finite.then_some(0)) else {
                return;
            };
            wsum += w;
            if nearest.is_none_or(|(wb, _)| w > wb) {
                nearest = Some((w, ci));
            }
            for (acc, &uj) in s.fwd_u.iter_mut().zip(&s.controls.u[ci * nu..ci * nu + nu]) {
                *acc += w * uj;
            }
        };
        // Boundary-line method: beyond a line its control; between a line and the first node
        // inside, the line's control blended with the node's.
        let line = s.lines.stages.get(k);
        match line.and_then(|l| l.corners(s.fwd_xc[0]).map(|c| (l, c))) {
            Some((l, corners)) => {
                for (w, c) in corners {
                    if w > 0.0 {
                        let ci = match c {
                            Corner::Lower => l.lower.control,
                            Corner::Upper => l.upper.control,
                            Corner::Node(i) => policy.get(k, nodes, i),
                        };
                        add(w, ci);
                    }
                }
            }
            None => {
                for mask in 0..(1usize << cell.m) {
                    let (w, ci) = corner(mask);
                    add(w, ci);
                }
            }
        }
        let Some((_, near)) = nearest else {
            return Ok(None);
        };
        if wsum.is_nan() || wsum <= 0.0 {
            return Ok(None);
        }
        for (j, a) in s.problem.controls.iter().enumerate() {
            s.fwd_u[j] = if a.is_categorical() {
                s.controls.u[near * nu + j]
            } else {
                s.fwd_u[j] / wsum
            };
        }
        let ok = self.model.prepare(k, &s.fwd_u, input, &mut s.fwd_data);
        Ok(Some((ok, near)))
    }

    /// Prepares grid control `ci` of stage `k` (controls of stage `k` built); `false` if the
    /// model rules it out.
    fn prepare_one(&mut self, k: usize, ci: usize) -> bool {
        let s = &mut *self.solver;
        if s.controls.prepared == Some(k) {
            return s.controls.ok[ci];
        }
        let nu = s.shape.nu;
        self.model.prepare(
            k,
            &s.controls.u[ci * nu..ci * nu + nu],
            &self.inputs[k],
            &mut s.controls.data[ci],
        )
    }
}

/// The minimisation at one exact state (a value-based forward step).
struct Point<'p> {
    x: &'p [f64],
    xn: &'p mut [f64],
    block: &'p mut solver::Block,
    cell: &'p mut Cell,
    nan: &'p mut Option<solver::NanInfo>,
}

impl<M: Model> StageRun<M> for Point<'_> {
    type Out = Best;
    fn run<N: NextValue, const LS: bool>(self, env: &StageEnv<'_, M>, next: &N) -> Best {
        solver::best_control::<M, N, LS>(
            env,
            next,
            self.x,
            self.xn,
            self.block,
            self.cell,
            self.nan,
            usize::MAX,
        )
    }
}
