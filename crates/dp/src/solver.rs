//! The solver: a workspace allocated once, and the backward recursion.

use std::ops::ControlFlow;

use rayon::prelude::*;

use crate::grid::{self, AxisLoc, Cell, Located};
use crate::line::{BoundaryNext, LineEnv, LineStage, Lines};
use crate::policy::{NONE, PolicyStore};
use crate::problem::MAX_INDEX;
use crate::{
    Axis, ControlBlock, DpError, FinalConstraint, Infeasibility, InfiniteCorners, LevelSetVariant,
    MemoryEstimate, Model, NoObserver, Observer, Problem, Progress, Solution, Storage,
    TerminalCost, TerminalEval,
};

/// Dimensions derived once from the problem.
#[derive(Debug, Clone)]
pub(crate) struct Shape {
    pub(crate) nx: usize,
    pub(crate) nu: usize,
    pub(crate) nodes: usize,
    pub(crate) n_controls: usize,
    pub(crate) state_strides: Vec<usize>,
    pub(crate) ctrl_strides: Vec<usize>,
    pub(crate) ctrl_off: Vec<usize>,
    /// Sum of state axis lengths (coordinates per stage).
    pub(crate) state_pts: usize,
    /// Number of continuous state axes.
    pub(crate) continuous: usize,
}

fn strides(axes: &[Axis]) -> Vec<usize> {
    let mut s = Vec::with_capacity(axes.len());
    let mut acc = 1;
    for a in axes {
        s.push(acc);
        acc *= a.len();
    }
    s
}

impl Shape {
    fn new(p: &Problem) -> Self {
        let mut ctrl_off = Vec::with_capacity(p.controls.len());
        let mut off = 0;
        for a in &p.controls {
            ctrl_off.push(off);
            off += a.len();
        }
        Self {
            nx: p.states.len(),
            nu: p.controls.len(),
            nodes: p.state_nodes(),
            n_controls: p.control_count(),
            state_strides: strides(&p.states),
            ctrl_strides: strides(&p.controls),
            ctrl_off,
            state_pts: p.states.iter().map(Axis::len).sum(),
            continuous: crate::axis::continuous_count(&p.states),
        }
    }
}

/// The state grids of every stage of the current solve.
#[derive(Debug, Clone)]
pub(crate) struct Grids {
    pub(crate) coords: Vec<f64>,
    pub(crate) locs: Vec<AxisLoc>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// Stages `0..fixed` hold their grids for good: every state axis is categorical, whose
    /// points do not depend on the stage's bounds, so a solve builds only stages not built yet.
    fixed: usize,
}

impl Grids {
    pub(crate) fn stage(&self, shape: &Shape, k: usize) -> (&[AxisLoc], &[f64]) {
        (
            &self.locs[k * shape.nx..(k + 1) * shape.nx],
            &self.coords[k * shape.state_pts..(k + 1) * shape.state_pts],
        )
    }
}

/// The control grid of the current stage and the model's per-control data.
#[derive(Debug)]
pub(crate) struct Controls<D> {
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// The stage whose controls and data are all prepared (for this solve), if any: the forward
    /// pass reuses stage 0 of the backward pass instead of preparing it again.
    pub(crate) prepared: Option<usize>,
    /// Bounds the control table was last built for, per axis (NaN: never built).
    built_lo: Vec<f64>,
    built_hi: Vec<f64>,
    points: Vec<f64>,
    pub(crate) u: Vec<f64>,
    pub(crate) data: Vec<D>,
    pub(crate) ok: Vec<bool>,
    pub(crate) feasible: Vec<u32>,
    /// Every control axis is categorical and the table is built: categorical points ignore the
    /// stage's bounds, so [`build_controls`] has nothing left to do.
    fixed: bool,
}

/// Which NaN a chunk saw first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum NanOutput {
    Cost,
    State(usize),
    Terminal,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct NanInfo {
    pub(crate) node: usize,
    pub(crate) control: usize,
    pub(crate) output: NanOutput,
    pub(crate) value: f64,
}

/// Scratch of one parallel task.
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    pub(crate) x: Vec<f64>,
    pub(crate) xn: Vec<f64>,
    pub(crate) cell: Cell,
    pub(crate) nan: Option<NanInfo>,
    pub(crate) block: Block,
}

impl Scratch {
    /// The scratch of states with `nx` axes, with its [`Block`] buffers.
    pub(crate) fn new(nx: usize) -> Self {
        Self {
            x: vec![0.0; nx],
            xn: vec![0.0; nx],
            cell: Cell::default(),
            nan: None,
            block: Block {
                xn: vec![0.0; BLOCK * nx],
                costs: vec![0.0; BLOCK],
                ql: vec![[0.0; 2]; BLOCK],
                ok: vec![false; BLOCK],
            },
        }
    }

    /// Bytes held by its buffers.
    fn bytes(&self) -> usize {
        (self.x.len() + self.xn.len() + self.block.xn.len() + self.block.costs.len())
            * std::mem::size_of::<f64>()
            + self.block.ql.len() * std::mem::size_of::<[f64; 2]>()
            + self.block.ok.len()
            + std::mem::size_of::<Self>()
    }
}

/// Controls per [`Model::step_block`] call, and per block of the minimisation.
pub(crate) const BLOCK: usize = 32;

/// The next states, costs and next-stage values of one block of controls: one
/// [`Model::step_block`] call, or as many [`Model::step`] calls.
#[derive(Debug, Clone, Default)]
pub(crate) struct Block {
    pub(crate) xn: Vec<f64>,
    pub(crate) costs: Vec<f64>,
    /// Each control's total (stage cost plus next value) and next level, where `ok`.
    pub(crate) ql: Vec<[f64; 2]>,
    pub(crate) ok: Vec<bool>,
}

/// Cost-to-go, level-set and policy tables.
#[derive(Debug, Clone)]
pub(crate) struct Tables {
    pub(crate) values: Vec<f64>,
    pub(crate) levels: Vec<f64>,
    pub(crate) policy: PolicyStore,
    /// Per-stage scratch: chosen controls, and levels when the level set is off.
    stage_policy: Vec<u32>,
    stage_level: Vec<f64>,
}

/// Summary of the last backward pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub struct SolveReport {
    /// Stages solved (the number of inputs passed).
    pub horizon: usize,
    /// `(state, control)` evaluations ([`Model::step`] calls).
    pub evaluations: u64,
    /// [`Model::prepare`] calls.
    pub prepare_calls: u64,
    /// The last stage (the first met by the backward pass) at which every state node has an
    /// infinite cost-to-go: no initial state can be completed feasibly. Earlier stages are then
    /// infeasible too and were not computed.
    pub dead_stage: Option<usize>,
    /// Level-set method: the last stage at which `I_k > 0` at every node (the target is out of
    /// reach from the whole grid: over-constrained, or a grid too coarse).
    pub level_set_empty_stage: Option<usize>,
    /// The stage after which an [`Observer`] cancelled the solve.
    pub cancelled_at: Option<usize>,
    /// Interpolations that touched an infinite corner and were renormalised over the finite ones
    /// ([`InfiniteCorners::Renormalise`]); each is a next state that the strict rule would have
    /// called infeasible.
    pub renormalised: u64,
    /// Bytes the solver holds.
    pub memory_bytes: u64,
    /// A remedy, when the settings explain a failure: a [`SolveReport::dead_stage`] under a
    /// [`FinalConstraint::Hard`] target with true infinity names the level set.
    pub hint: Option<&'static str>,
    /// Boundary-line method with [`LineMethod::InvertedModel`](crate::LineMethod): the
    /// controls whose fixed-point iteration stopped at the cap with a residual above the
    /// tolerance (their last iterate is used, as in DPM).
    pub line_unconverged: u64,
}

/// The remedy for a hard target that nothing can reach on the grid.
const HARD_TARGET_HINT: &str = "no state can reach the hard final target on this grid: with true \
    infinity an interpolation touching an infeasible node is infeasible, so the reachable set \
    erodes by up to a cell per stage where the state moves less than a cell; use \
    FinalConstraint::LevelSet for the target (or a finite penalty, Settings::dpm)";

/// A reusable DP workspace for one problem shape and model type.
///
/// Allocated once by [`Solver::new`] for horizons up to a capacity; every [`Solver::solve`]
/// reuses its buffers, so repeated solves (a receding-horizon controller, a parameter sweep)
/// allocate nothing.
pub struct Solver<M: Model> {
    pub(crate) problem: Problem,
    pub(crate) capacity: usize,
    pub(crate) shape: Shape,
    pub(crate) grids: Grids,
    pub(crate) controls: Controls<M::StageData>,
    pub(crate) tables: Tables,
    pub(crate) chunks: Vec<Scratch>,
    pub(crate) fwd: Scratch,
    /// The interpolated control of a forward step and its state, clamped into the grid.
    pub(crate) fwd_u: Vec<f64>,
    pub(crate) fwd_xc: Vec<f64>,
    /// The model's stage data for an interpolated (off-grid) control.
    pub(crate) fwd_data: M::StageData,
    pool: Option<rayon::ThreadPool>,
    pub(crate) report: SolveReport,
    /// The boundary lines of every stage (boundary-line method only).
    pub(crate) lines: Lines,
    /// The value substituted for an infinite cost-to-go: `inf` or the finite penalty.
    pub(crate) cap: f64,
    /// Stage `k + 1`'s cost-to-go and level interleaved, node by node, for the level-set
    /// backward pass on small grids: one load per corner serves both interpolations.
    pairs: Vec<[f64; 2]>,
}

impl<M: Model> std::fmt::Debug for Solver<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Solver")
            .field("problem", &self.problem)
            .field("capacity", &self.capacity)
            .field("report", &self.report)
            .finish_non_exhaustive()
    }
}

impl<M: Model> Solver<M> {
    /// Allocates a workspace for horizons of up to `max_horizon` stages.
    ///
    /// # Errors
    /// [`DpError::Horizon`] for `max_horizon = 0`, [`DpError::Memory`] if the estimate exceeds
    /// [`Settings::max_memory_bytes`](crate::Settings::max_memory_bytes) (nothing is allocated
    /// then), [`DpError::ThreadPool`] if a requested thread pool cannot be built.
    pub fn new(problem: Problem, max_horizon: usize) -> Result<Self, DpError> {
        if max_horizon == 0 {
            return Err(DpError::Horizon {
                horizon: 0,
                capacity: 0,
            });
        }
        let est = Self::estimate(&problem, max_horizon);
        if est.total_bytes > problem.settings.max_memory_bytes {
            return Err(DpError::Memory {
                required_bytes: est.total_bytes,
                limit_bytes: problem.settings.max_memory_bytes,
            });
        }
        let shape = Shape::new(&problem);
        let pool = match problem.settings.threads {
            Some(n) if n > 1 => Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .map_err(|e| DpError::ThreadPool {
                        threads: n,
                        reason: e.to_string(),
                    })?,
            ),
            _ => None,
        };
        let stages = max_horizon + 1;
        let grids = Grids {
            coords: vec![0.0; stages * shape.state_pts],
            locs: vec![AxisLoc::default(); stages * shape.nx],
            lo: vec![0.0; shape.nx],
            hi: vec![0.0; shape.nx],
            fixed: 0,
        };
        let ctrl_pts: usize = problem.controls.iter().map(Axis::len).sum();
        let controls = Controls {
            lo: vec![0.0; shape.nu],
            hi: vec![0.0; shape.nu],
            prepared: None,
            built_lo: vec![f64::NAN; shape.nu],
            built_hi: vec![f64::NAN; shape.nu],
            points: vec![0.0; ctrl_pts],
            u: vec![0.0; shape.n_controls * shape.nu],
            data: (0..shape.n_controls)
                .map(|_| M::StageData::default())
                .collect(),
            ok: vec![false; shape.n_controls],
            feasible: Vec::with_capacity(shape.n_controls),
            fixed: false,
        };
        let tables_n = match problem.settings.storage {
            Storage::Full => stages,
            Storage::PolicyOnly => 2,
        };
        let level_set = problem.constraint.is_level_set();
        let tables = Tables {
            values: vec![f64::INFINITY; tables_n * shape.nodes],
            levels: if level_set {
                vec![f64::INFINITY; tables_n * shape.nodes]
            } else {
                Vec::new()
            },
            policy: PolicyStore::new(problem.policy_index_bytes(), max_horizon * shape.nodes),
            stage_policy: vec![NONE; shape.nodes],
            stage_level: if level_set {
                Vec::new()
            } else {
                vec![0.0; shape.nodes]
            },
        };
        let n_chunks = shape.nodes.div_ceil(problem.settings.chunk_nodes);
        let chunks = (0..n_chunks).map(|_| Scratch::new(shape.nx)).collect();
        let cap = match problem.settings.infeasibility {
            Infeasibility::Infinite => f64::INFINITY,
            Infeasibility::Finite { penalty } => penalty,
        };
        let fwd = Scratch::new(shape.nx);
        let pairs = if problem.interleaves_levels() {
            vec![[0.0; 2]; shape.nodes]
        } else {
            Vec::new()
        };
        let lines = Lines {
            stages: if problem.constraint.boundary_line().is_some() {
                vec![LineStage::default(); stages]
            } else {
                Vec::new()
            },
            unconverged: 0,
        };
        let (fwd_u, fwd_xc) = (vec![0.0; shape.nu], vec![0.0; shape.nx]);
        Ok(Self {
            report: SolveReport {
                memory_bytes: est.total_bytes,
                ..SolveReport::default()
            },
            problem,
            capacity: max_horizon,
            shape,
            grids,
            controls,
            tables,
            chunks,
            fwd,
            fwd_u,
            fwd_xc,
            fwd_data: M::StageData::default(),
            lines,
            pool,
            cap,
            pairs,
        })
    }

    /// Bytes actually held by the workspace's buffers.
    pub fn allocated_bytes(&self) -> u64 {
        let f = std::mem::size_of::<f64>();
        let t = &self.tables;
        let c = &self.controls;
        let g = &self.grids;
        let bytes = (t.values.len() + t.levels.len() + t.stage_level.len()) * f
            + t.policy.bytes()
            + t.stage_policy.len() * 4
            + (g.coords.len() + g.lo.len() + g.hi.len()) * f
            + g.locs.len() * std::mem::size_of::<AxisLoc>()
            + (c.lo.len() + c.hi.len() + c.points.len() + c.u.len()) * f
            + c.data.len() * std::mem::size_of::<M::StageData>()
            + c.ok.len()
            + c.feasible.capacity() * 4
            + self.chunks.iter().map(Scratch::bytes).sum::<usize>()
            + self.fwd.bytes()
            + self.lines.stages.len() * std::mem::size_of::<LineStage>()
            + self.pairs.len() * 2 * f;
        bytes as u64
    }

    fn estimate(problem: &Problem, max_horizon: usize) -> MemoryEstimate {
        let mut est = problem.memory_estimate(max_horizon);
        est.stage_data_bytes = (problem.control_count() as u64)
            .saturating_mul(std::mem::size_of::<M::StageData>() as u64);
        est.total_bytes = est.total_bytes.saturating_add(est.stage_data_bytes);
        est
    }

    /// What this solver allocated (including one [`Model::StageData`] per control).
    pub fn memory_estimate(&self) -> MemoryEstimate {
        Self::estimate(&self.problem, self.capacity)
    }

    /// The problem this workspace was built for.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The longest horizon it can solve.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Solves the problem over `inputs.len()` stages (stage `k` consumes `inputs[k]`) with the
    /// given terminal cost, by Bellman's backward recursion.
    ///
    /// # Errors
    /// [`DpError::Horizon`] for no inputs or more than the capacity, [`DpError::StageBounds`] for
    /// bad per-stage bounds from the model, [`DpError::ModelNan`] / [`DpError::TerminalNan`] for a
    /// NaN from the model or the terminal cost. Infeasibility is not an error: see
    /// [`Solution::report`] and the status of the forward pass.
    pub fn solve<'a>(
        &'a mut self,
        model: &'a M,
        inputs: &'a [M::Input],
        terminal: &'a dyn TerminalCost,
    ) -> Result<Solution<'a, M>, DpError> {
        self.solve_observed(model, inputs, terminal, &mut NoObserver)
    }

    /// As [`Solver::solve`], calling `observer` after every stage (progress, cancellation).
    ///
    /// # Errors
    /// As [`Solver::solve`].
    pub fn solve_observed<'a>(
        &'a mut self,
        model: &'a M,
        inputs: &'a [M::Input],
        terminal: &'a dyn TerminalCost,
        observer: &mut dyn Observer,
    ) -> Result<Solution<'a, M>, DpError> {
        self.backward(model, inputs, terminal, observer)?;
        Ok(Solution::new(self, model, inputs, terminal))
    }

    /// Slot of stage `k` in the value and level tables.
    pub(crate) fn slot(&self, k: usize) -> usize {
        match self.problem.settings.storage {
            Storage::Full => k,
            Storage::PolicyOnly => k % 2,
        }
    }

    /// The first stage the backward pass computes on the whole grid (0, or 1 without stage 0).
    pub(crate) fn first_grid_stage(&self) -> usize {
        usize::from(!self.problem.settings.stage_zero_on_grid)
    }

    /// Whether the cost-to-go of stage `k` is held after a complete solve.
    pub(crate) fn has_value(&self, k: usize) -> bool {
        k <= self.report.horizon
            && (k >= self.first_grid_stage() || k == self.report.horizon)
            && match self.problem.settings.storage {
                Storage::Full => true,
                Storage::PolicyOnly => k <= 1,
            }
    }

    fn backward(
        &mut self,
        model: &M,
        inputs: &[M::Input],
        terminal: &dyn TerminalCost,
        observer: &mut dyn Observer,
    ) -> Result<(), DpError> {
        let h = inputs.len();
        // Invalidate the previous solution first: an error below leaves no stale result behind.
        self.report = SolveReport {
            horizon: 0,
            memory_bytes: self.allocated_bytes(),
            ..SolveReport::default()
        };
        if h == 0 || h > self.capacity {
            return Err(DpError::Horizon {
                horizon: h,
                capacity: self.capacity,
            });
        }
        for c in &mut self.chunks {
            c.nan = None;
            c.cell.renormalised = 0;
        }
        self.controls.prepared = None;
        self.build_state_grids(model, h)?;
        self.lines.unconverged = 0;
        if self.problem.constraint.boundary_line().is_some() {
            self.final_lines(terminal, h)?;
        }
        self.terminal_tables(terminal, h)?;
        let level_set = self.problem.constraint.is_level_set();
        let nodes = self.shape.nodes;
        let mut evaluations = 0u64;
        let mut prepare_calls = 0u64;
        let first = self.first_grid_stage().min(h);
        for k in (first..h).rev() {
            let input = &inputs[k];
            build_controls(
                &self.problem.controls,
                &self.shape,
                &mut self.controls,
                model,
                k,
                input,
            )?;
            let par_prep = self.problem.settings.threads != Some(1)
                && self.shape.n_controls >= self.problem.settings.parallel_min_controls;
            let calls = prepare_all(
                &mut self.controls,
                model,
                k,
                input,
                self.shape.nu,
                par_prep,
                self.pool.as_ref(),
            );
            self.controls.prepared = Some(k);
            prepare_calls += calls as u64;
            if self.problem.constraint.boundary_line().is_some() {
                self.stage_lines(model, k, input);
            }
            let work = nodes as u64 * self.controls.feasible.len() as u64;
            evaluations += work;
            let parallel = self.problem.settings.threads != Some(1)
                && work >= self.problem.settings.parallel_min_evaluations
                && self.chunks.len() > 1;
            if self.controls.feasible.is_empty() {
                self.tables.stage_policy.fill(NONE);
            } else {
                self.run_stage(model, k, h, input, terminal, level_set, parallel);
            }
            if let Some(nan) = self.chunks.iter().find_map(|c| c.nan) {
                return Err(nan_error(&self.problem.states, k, nan));
            }
            self.tables.policy.write_stage(k, &self.tables.stage_policy);
            if level_set {
                let s = self.slot(k) * nodes;
                let lv = &self.tables.levels[s..s + nodes];
                if self.report.level_set_empty_stage.is_none() && lv.iter().all(|&l| l > 0.0) {
                    self.report.level_set_empty_stage = Some(k);
                }
            }
            let progress = Progress {
                stage: k,
                stages_done: h - k,
                horizon: h,
                evaluations,
            };
            if self.tables.stage_policy.iter().all(|&c| c == NONE) {
                self.report.dead_stage = Some(k);
                if matches!(self.problem.constraint, FinalConstraint::Hard(_))
                    && self.cap == f64::INFINITY
                {
                    self.report.hint = Some(HARD_TARGET_HINT);
                }
                self.fill_dead(k);
                break;
            }
            if let ControlFlow::Break(()) = observer.stage_done(&progress) {
                self.report.cancelled_at = Some(k);
                break;
            }
        }
        self.report.horizon = h;
        self.report.renormalised = self.chunks.iter().map(|c| c.cell.renormalised).sum();
        self.report.evaluations = evaluations;
        self.report.prepare_calls = prepare_calls;
        self.report.line_unconverged = self.lines.unconverged;
        Ok(())
    }

    /// The lines of the final stage: the target's bounds, with the terminal cost there; with a
    /// moving grid, the final grid spans them.
    fn final_lines(&mut self, terminal: &dyn TerminalCost, h: usize) -> Result<(), DpError> {
        let Some(b) = self.problem.constraint.boundary_line() else {
            return Ok(());
        };
        let (locs, coords) = self.grids.stage(&self.shape, h);
        let (glo, ghi) = (locs[0].lo, locs[0].hi);
        let cap = self.cap;
        let point = |bound: f64, lower: bool| -> Result<crate::LinePoint, DpError> {
            let inside = if lower { bound > glo } else { bound < ghi };
            if !bound.is_finite() || !inside {
                let edge = if lower { glo } else { ghi };
                return Ok(crate::LinePoint {
                    state: edge,
                    cost: cap,
                    control: None,
                    active: false,
                });
            }
            let x = bound.clamp(glo, ghi);
            let f = terminal.terminal_cost(&[x]);
            if is_bad(f) {
                return Err(DpError::TerminalNan {
                    node: grid::nearest_node(locs, coords, &[x]).unwrap_or(0),
                    value: f,
                });
            }
            Ok(crate::LinePoint {
                state: x,
                cost: f.min(cap),
                control: None,
                active: true,
            })
        };
        let line = LineStage {
            lower: point(b.target.lo[0], true)?,
            upper: point(b.target.hi[0], false)?,
            lo_node: None,
            hi_node: None,
            tol: b.tolerance_and_cap().0,
            inner: (0.0, 0.0),
        };
        self.set_line(h, line);
        Ok(())
    }

    /// The lines of stage `k` from those of `k + 1` (controls of stage `k` prepared).
    fn stage_lines(&mut self, model: &M, k: usize, input: &M::Input) {
        let Some(b) = self.problem.constraint.boundary_line() else {
            return;
        };
        let loc = self.grids.locs[k * self.shape.nx];
        let env = LineEnv {
            model,
            stage: k,
            input,
            controls: &self.controls,
            nu: self.shape.nu,
            method: b.lines,
            cap: self.cap,
            glo: loc.lo,
            ghi: loc.hi,
        };
        let next = self.lines.stages[k + 1];
        let mut unconverged = 0;
        let line = LineStage {
            lower: env.point(&next.lower, true, &mut unconverged),
            upper: env.point(&next.upper, false, &mut unconverged),
            lo_node: None,
            hi_node: None,
            tol: next.tol,
            inner: (0.0, 0.0),
        };
        self.lines.unconverged += unconverged;
        self.set_line(k, line);
    }

    /// Stores the lines of stage `k`, moves its grid onto them (moving grid) and finds the
    /// nodes next to them.
    fn set_line(&mut self, k: usize, mut line: LineStage) {
        let moving = self
            .problem
            .constraint
            .boundary_line()
            .is_some_and(|b| b.grid == crate::LineGrid::Moving);
        let (lo, hi) = (line.lower.state, line.upper.state);
        // An empty span (nothing reaches the target) keeps the model's grid: every next state
        // is then outside the lines.
        if moving && lo < hi && (line.lower.active || line.upper.active) {
            let g = &mut self.grids;
            // Widened by the line tolerance (within the model's bounds), so that a state on a
            // line within the tolerance is on the grid too.
            let (glo, ghi) = (g.locs[k].lo, g.locs[k].hi);
            g.lo[0] = if line.lower.active {
                (lo - line.tol).max(glo)
            } else {
                lo
            };
            g.hi[0] = if line.upper.active {
                (hi + line.tol).min(ghi)
            } else {
                hi
            };
            let pts = self.shape.state_pts;
            grid::build_stage(
                &self.problem.states,
                &self.shape.state_strides,
                &g.lo,
                &g.hi,
                &mut g.coords[k * pts..(k + 1) * pts],
                &mut g.locs[k..k + 1],
            );
        }
        let (locs, coords) = self.grids.stage(&self.shape, k);
        line.set_nodes(&locs[0], coords);
        self.lines.stages[k] = line;
    }

    /// Stage `k` and all before it are infeasible: fill their tables without computing them.
    fn fill_dead(&mut self, k: usize) {
        let nodes = self.shape.nodes;
        let cap = self.cap;
        let level_set = self.problem.constraint.is_level_set();
        for j in 0..=k {
            let s = self.slot(j) * nodes;
            self.tables.values[s..s + nodes].fill(cap);
            if level_set {
                self.tables.levels[s..s + nodes].fill(f64::INFINITY);
            }
            self.tables.policy.clear_stage(j, nodes);
        }
    }

    fn build_state_grids(&mut self, model: &M, h: usize) -> Result<(), DpError> {
        let shape = &self.shape;
        let g = &mut self.grids;
        // Categorical points ignore the bounds (and are not checked against them).
        let categorical = shape.continuous == 0;
        let first = if categorical { g.fixed.min(h + 1) } else { 0 };
        for k in first..=h {
            for (j, a) in self.problem.states.iter().enumerate() {
                g.lo[j] = a.lo();
                g.hi[j] = a.hi();
            }
            model.state_bounds(k, &mut g.lo, &mut g.hi);
            for (j, a) in self.problem.states.iter().enumerate() {
                if a.is_categorical() {
                    continue;
                }
                let (lo, hi) = (g.lo[j], g.hi[j]);
                let reason = if !(lo.is_finite() && hi.is_finite()) {
                    Some("bounds must be finite")
                } else if lo >= hi {
                    Some("lo must be below hi")
                } else {
                    None
                };
                if let Some(reason) = reason {
                    return Err(DpError::StageBounds {
                        stage: k,
                        role: "state",
                        axis: a.name().to_owned(),
                        lo,
                        hi,
                        reason,
                    });
                }
            }
            grid::build_stage(
                &self.problem.states,
                &shape.state_strides,
                &g.lo,
                &g.hi,
                &mut g.coords[k * shape.state_pts..(k + 1) * shape.state_pts],
                &mut g.locs[k * shape.nx..(k + 1) * shape.nx],
            );
        }
        if categorical {
            g.fixed = g.fixed.max(h + 1);
        }
        Ok(())
    }

    /// `V_N` (and `I_N`) on the grid of stage `h`.
    fn terminal_tables(&mut self, terminal: &dyn TerminalCost, h: usize) -> Result<(), DpError> {
        let nodes = self.shape.nodes;
        let s = self.slot(h) * nodes;
        let (locs, coords) = self.grids.stage(&self.shape, h);
        let x = &mut self.fwd.x;
        let level_set = self.problem.constraint.is_level_set();
        for node in 0..nodes {
            grid::node_state(locs, coords, node, x);
            let f = terminal.terminal_cost(x);
            if is_bad(f) {
                return Err(DpError::TerminalNan { node, value: f });
            }
            self.tables.values[s + node] = terminal_value(
                &self.problem.constraint,
                self.problem.target_tolerance(),
                f,
                x,
            )
            .min(self.cap);
            if level_set {
                self.tables.levels[s + node] = target_level(&self.problem.constraint, x);
            }
        }
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn run_stage(
        &mut self,
        model: &M,
        k: usize,
        h: usize,
        input: &M::Input,
        terminal: &dyn TerminalCost,
        level_set: bool,
        parallel: bool,
    ) {
        let nodes = self.shape.nodes;
        let chunk = self.problem.settings.chunk_nodes;
        let storage = self.problem.settings.storage;
        let (locs, coords) = self.grids.stage(&self.shape, k);
        let (next_locs, next_coords) = self.grids.stage(&self.shape, k + 1);
        let env = StageEnv {
            model,
            stage: k,
            input,
            locs,
            coords,
            u: &self.controls.u,
            nu: self.shape.nu,
            data: &self.controls.data,
            feasible: &self.controls.feasible,
            cap: self.cap,
            dpm_level_set: self.problem.settings.level_set == LevelSetVariant::Dpm,
        };
        let (cur_v, next_v) = split_slots(&mut self.tables.values, storage, k, nodes);
        let (cur_l, next_l): (&mut [f64], &[f64]) = if level_set {
            split_slots(&mut self.tables.levels, storage, k, nodes)
        } else {
            (&mut self.tables.stage_level, &[])
        };
        // The last stage reads the final constraint exactly, not the interleaved table.
        let pairs = if level_set && !self.pairs.is_empty() && k + 1 < h {
            for ((p, &v), &l) in self.pairs.iter_mut().zip(next_v).zip(next_l) {
                *p = [v, l];
            }
            Some(&self.pairs[..])
        } else {
            None
        };
        let job = Job {
            v: cur_v,
            l: cur_l,
            p: &mut self.tables.stage_policy,
            chunks: &mut self.chunks,
            chunk,
            parallel,
            pool: self.pool.as_ref(),
        };
        let next = NextTables {
            locs: next_locs,
            coords: next_coords,
            v: next_v,
            l: next_l,
            pairs,
            last: k + 1 == h,
            terminal,
            line: self.lines.stages.get(k + 1),
        };
        dispatch(&self.problem, &self.shape, &env, &next, job);
    }
}

/// Stage `k`'s slot (mutable) and stage `k + 1`'s (shared) in a table.
fn split_slots(
    table: &mut [f64],
    storage: Storage,
    k: usize,
    nodes: usize,
) -> (&mut [f64], &[f64]) {
    match storage {
        Storage::Full => {
            let (a, b) = table[k * nodes..(k + 2) * nodes].split_at_mut(nodes);
            (a, b)
        }
        Storage::PolicyOnly => {
            let (a, b) = table[..2 * nodes].split_at_mut(nodes);
            if k.is_multiple_of(2) { (a, b) } else { (b, a) }
        }
    }
}

pub(crate) fn nan_error(states: &[Axis], stage: usize, nan: NanInfo) -> DpError {
    let output = match nan.output {
        NanOutput::Cost => "stage cost".to_owned(),
        NanOutput::State(j) => format!(
            "next state `{}`",
            states.get(j).map(Axis::name).unwrap_or("?")
        ),
        NanOutput::Terminal => "terminal cost".to_owned(),
    };
    DpError::ModelNan {
        stage,
        node: nan.node,
        control: nan.control,
        output,
        value: nan.value,
    }
}

/// `F(x)` combined with the final constraint (before capping).
pub(crate) fn terminal_value(c: &FinalConstraint, tol: f64, f: f64, x: &[f64]) -> f64 {
    match c {
        FinalConstraint::None | FinalConstraint::LevelSet(_) => f,
        FinalConstraint::Hard(t)
        | FinalConstraint::BoundaryLine(crate::BoundaryLine { target: t, .. }) => {
            if t.level(x) <= tol { f } else { f64::INFINITY }
        }
        FinalConstraint::Penalty { target, weights } => f + target.weighted_violation(x, weights),
    }
}

/// `I_N(x)`: the target's level, or 0 (always reachable) if no component is constrained.
pub(crate) fn target_level(c: &FinalConstraint, x: &[f64]) -> f64 {
    match c.target() {
        Some(t) => {
            let l = t.level(x);
            if l == f64::NEG_INFINITY { 0.0 } else { l }
        }
        None => 0.0,
    }
}

/// Builds the control grid of stage `k` (bounds from the model, then the product table).
pub(crate) fn build_controls<M: Model>(
    axes: &[Axis],
    shape: &Shape,
    c: &mut Controls<M::StageData>,
    model: &M,
    k: usize,
    input: &M::Input,
) -> Result<(), DpError> {
    if c.fixed {
        return Ok(());
    }
    for (j, a) in axes.iter().enumerate() {
        c.lo[j] = a.lo();
        c.hi[j] = a.hi();
    }
    model.control_bounds(k, input, &mut c.lo, &mut c.hi);
    let nu = shape.nu;
    for (j, a) in axes.iter().enumerate() {
        let (lo, hi) = if a.is_categorical() {
            (a.lo(), a.hi())
        } else {
            (c.lo[j], c.hi[j])
        };
        let reason = if !(lo.is_finite() && hi.is_finite()) {
            Some("bounds must be finite")
        } else if lo > hi {
            Some("lo must not exceed hi")
        } else {
            None
        };
        if let Some(reason) = reason {
            return Err(DpError::StageBounds {
                stage: k,
                role: "control",
                axis: a.name().to_owned(),
                lo,
                hi,
                reason,
            });
        }
        // Rewrite this axis' column of the control table only if its bounds changed since the
        // last stage built (categorical axes: once).
        if c.built_lo[j] == lo && c.built_hi[j] == hi {
            continue;
        }
        c.built_lo[j] = lo;
        c.built_hi[j] = hi;
        let n = a.len();
        let pts = &mut c.points[shape.ctrl_off[j]..shape.ctrl_off[j] + n];
        a.write_points(lo, hi, pts);
        // Control ci has digit (ci / stride) % n on this axis: runs of `stride` equal values,
        // cycling through the points (no division per entry).
        let stride = shape.ctrl_strides[j];
        let mut rows = c.u.chunks_exact_mut(nu).map(|row| &mut row[j]);
        'fill: loop {
            for &p in pts.iter() {
                for _ in 0..stride {
                    match rows.next() {
                        Some(uj) => *uj = p,
                        None => break 'fill,
                    }
                }
            }
        }
    }
    c.fixed = axes.iter().all(Axis::is_categorical);
    Ok(())
}

/// Calls [`Model::prepare`] for every control of stage `k` (or only for the model's
/// [`Model::candidate_controls`]) and lists the feasible ones; the number of `prepare` calls.
pub(crate) fn prepare_all<M: Model>(
    c: &mut Controls<M::StageData>,
    model: &M,
    k: usize,
    input: &M::Input,
    nu: usize,
    parallel: bool,
    pool: Option<&rayon::ThreadPool>,
) -> usize {
    if let Some(only) = model.candidate_controls(k, input)
        && prepare_listed(c, model, k, input, nu, only)
    {
        return only.len();
    }
    let u = &c.u;
    let prep = |(ci, (d, ok)): (usize, (&mut M::StageData, &mut bool))| {
        *ok = model.prepare(k, &u[ci * nu..ci * nu + nu], input, d);
    };
    if parallel {
        let mut job = || {
            c.data
                .par_iter_mut()
                .zip(c.ok.par_iter_mut())
                .enumerate()
                .with_min_len(16)
                .for_each(prep);
        };
        match pool {
            Some(p) => p.install(job),
            None => job(),
        }
    } else {
        c.data
            .iter_mut()
            .zip(c.ok.iter_mut())
            .enumerate()
            .for_each(prep);
    }
    c.feasible.clear();
    // Indices fit in u32: Problem::new caps the control count at MAX_INDEX.
    debug_assert!(c.ok.len() as u64 <= MAX_INDEX);
    c.feasible.extend(
        c.ok.iter()
            .enumerate()
            .filter(|&(_, &ok)| ok)
            .map(|(i, _)| i as u32),
    );
    c.ok.len()
}

/// [`prepare_all`] for the listed controls only, the others refused; `false` (nothing done) for
/// a list that is not strictly increasing or names a control past the grid.
fn prepare_listed<M: Model>(
    c: &mut Controls<M::StageData>,
    model: &M,
    k: usize,
    input: &M::Input,
    nu: usize,
    only: &[u32],
) -> bool {
    let n = c.ok.len();
    let increasing = only.windows(2).all(|w| w[0] < w[1]);
    if !increasing || only.last().is_some_and(|&i| i as usize >= n) {
        return false;
    }
    c.ok.fill(false);
    c.feasible.clear();
    for &i in only {
        let ci = i as usize;
        let ok = model.prepare(k, &c.u[ci * nu..ci * nu + nu], input, &mut c.data[ci]);
        c.ok[ci] = ok;
        if ok {
            c.feasible.push(i);
        }
    }
    true
}

/// Everything the per-node minimisation of one stage needs.
pub(crate) struct StageEnv<'a, M: Model> {
    pub(crate) model: &'a M,
    pub(crate) stage: usize,
    pub(crate) input: &'a M::Input,
    pub(crate) locs: &'a [AxisLoc],
    pub(crate) coords: &'a [f64],
    pub(crate) u: &'a [f64],
    pub(crate) nu: usize,
    pub(crate) data: &'a [M::StageData],
    pub(crate) feasible: &'a [u32],
    pub(crate) cap: f64,
    /// [`LevelSetVariant::Dpm`] in a backward pass (forward passes always restrict to `U^R`).
    pub(crate) dpm_level_set: bool,
}

/// One use of a stage's minimisation: the backward pass over all nodes of the stage, or a
/// forward step at one exact state. [`dispatch`] hands it the right next-stage evaluator.
pub(crate) trait StageRun<M: Model> {
    /// What the run produces.
    type Out;
    /// Runs with the next stage evaluated by `next` (the level-set variant if `LS`).
    fn run<N: NextValue, const LS: bool>(self, env: &StageEnv<'_, M>, next: &N) -> Self::Out;
}

/// The stored tables of stage `k + 1` (or the terminal ones) a stage minimises against.
pub(crate) struct NextTables<'a> {
    pub(crate) locs: &'a [AxisLoc],
    pub(crate) coords: &'a [f64],
    pub(crate) v: &'a [f64],
    pub(crate) l: &'a [f64],
    /// `v` and `l` interleaved (the backward level-set pass on small grids, before its last
    /// stage, only).
    pub(crate) pairs: Option<&'a [[f64; 2]]>,
    /// Stage `k` is the last of the solve: `k + 1` is the final stage.
    pub(crate) last: bool,
    pub(crate) terminal: &'a dyn TerminalCost,
    /// The boundary lines of stage `k + 1` (boundary-line method only).
    pub(crate) line: Option<&'a LineStage>,
}

/// The one place where the final-constraint method and the terminal evaluation pick the
/// next-stage evaluator of a stage, for the backward pass and the value-based forward pass.
pub(crate) fn dispatch<M: Model, R: StageRun<M>>(
    problem: &Problem,
    shape: &Shape,
    env: &StageEnv<'_, M>,
    t: &NextTables<'_>,
    run: R,
) -> R::Out {
    let level_set = problem.constraint.is_level_set();
    if t.last && problem.settings.terminal == TerminalEval::Exact {
        let next = TerminalNext {
            locs: t.locs,
            coords: t.coords,
            terminal: t.terminal,
            constraint: &problem.constraint,
            cap: env.cap,
            tol: problem.target_tolerance(),
        };
        run_with(level_set, run, env, &next)
    } else {
        // The locator is chosen once per stage, so that each is monomorphised into the loop.
        if shape.continuous > 2 {
            interp_run(
                level_set,
                run,
                env,
                InterpNext::of(problem, t, None::<grid::AnySmall>),
                t,
            )
        } else if let Some(u) = grid::UniformAxes::<1>::of(t.locs) {
            interp_run(level_set, run, env, InterpNext::of(problem, t, Some(u)), t)
        } else if let Some(c) = grid::IotaAxes::<1>::of(t.locs) {
            // One categorical axis (the MPC's gear): the next value read at the node.
            interp_run(level_set, run, env, InterpNext::of(problem, t, Some(c)), t)
        } else if let Some(u) = grid::UniformAxes::<2>::of(t.locs) {
            interp_run(level_set, run, env, InterpNext::of(problem, t, Some(u)), t)
        } else {
            interp_run(
                level_set,
                run,
                env,
                InterpNext::of(problem, t, Some(grid::AnySmall)),
                t,
            )
        }
    }
}

/// Runs `run` against the interpolated tables, through the boundary lines where there are.
#[inline(always)]
fn interp_run<M: Model, R: StageRun<M>, L: grid::SmallLocator>(
    level_set: bool,
    run: R,
    env: &StageEnv<'_, M>,
    next: InterpNext<'_, L>,
    t: &NextTables<'_>,
) -> R::Out {
    match t.line {
        Some(line) => {
            let next = BoundaryNext {
                inner: next,
                v: t.v,
                line,
            };
            run.run::<_, false>(env, &next)
        }
        None => run_with(level_set, run, env, &next),
    }
}

/// Runs `run` monomorphised for the level set or not.
#[inline(always)]
fn run_with<M: Model, R: StageRun<M>, N: NextValue>(
    level_set: bool,
    run: R,
    env: &StageEnv<'_, M>,
    next: &N,
) -> R::Out {
    if level_set {
        run.run::<N, true>(env, next)
    } else {
        run.run::<N, false>(env, next)
    }
}

/// The cost-to-go (and level) at a next state.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) enum Next {
    #[default]
    Outside,
    Nan(NanOutput, f64),
    Value(f64, f64),
}

/// How the next stage's cost-to-go is evaluated.
pub(crate) trait NextValue: Sync {
    /// The evaluator has a straight-line [`NextValue::eval_raw_block`] that pays for a pass of
    /// its own over a block of next states (the level set `LS` if given, with DPM's variant if
    /// `dpm`), before the selection walks them. Elsewhere the selection evaluates control by
    /// control, which measured cheaper (callgrind, DPM's HEV example: its next states are often
    /// outside the grid or of infeasible controls, which the selection takes one at a time).
    #[inline(always)]
    fn block_pass<const LS: bool>(&self, _dpm: bool) -> bool {
        false
    }

    /// The value and level at `xn`, before [`NextValue::settle`]; no side effect, so that it
    /// may be evaluated for a control that turns out infeasible.
    fn eval_raw<const LS: bool>(&self, xn: &[f64], cell: &mut Cell) -> Next;

    /// Completes [`NextValue::eval_raw`]: the finite-corner fallback of
    /// [`InfiniteCorners::Renormalise`](crate::InfiniteCorners::Renormalise), counted in `cell`.
    #[inline(always)]
    fn settle<const LS: bool>(&self, raw: Next, _xn: &[f64], _cell: &mut Cell) -> Next {
        raw
    }

    /// The value and level at `xn`.
    #[inline(always)]
    fn eval<const LS: bool>(&self, xn: &[f64], cell: &mut Cell) -> Next {
        let raw = self.eval_raw::<LS>(xn, cell);
        self.settle::<LS>(raw, xn, cell)
    }

    /// Whether [`NextValue::settle`] may change the raw value `v` and level `l`.
    #[inline(always)]
    fn settles(&self, _v: f64, _l: f64) -> bool {
        false
    }

    /// [`NextValue::eval_raw`] of each next state of `xs` (`nx` coordinates each) whose stage
    /// cost in `costs` is finite: where it is a [`Next::Value`] that needs no
    /// [`NextValue::settle`], the total `cost + value` and the level into `ql` and `true`
    /// into `ok`; elsewhere `false` (the selection takes those few from the start, in order).
    /// The interleaved level-set block (our level set only) may also pass an infeasible
    /// `+inf` cost with its `+inf` total, which that selection never takes.
    #[inline(always)]
    fn eval_raw_block<const LS: bool>(
        &self,
        xs: &[f64],
        nx: usize,
        costs: &[f64],
        ql: &mut [[f64; 2]],
        ok: &mut [bool],
        cell: &mut Cell,
    ) {
        for (((xn, &cost), o), k) in xs.chunks_exact(nx).zip(costs).zip(ql).zip(ok) {
            *k = put(self, cost, self.eval_raw::<LS>(xn, cell), o);
        }
    }

    /// DPM's level-set lookup of a next state outside the grid: the level at `xn` clamped into
    /// the grid (exactly at `xn` on the final stage), and the cost-to-go there. Clamps `xn`.
    fn eval_clamped(&self, xn: &mut [f64], cell: &mut Cell) -> Option<(f64, f64)>;
}

/// Writes the total and level of a control of stage cost `cost` whose next stage gives `raw`
/// into `ql`, if the cost is finite and `raw` a [`Next::Value`] that `next` does not settle
/// (`true`).
#[inline(always)]
fn put<N: NextValue + ?Sized>(next: &N, cost: f64, raw: Next, ql: &mut [f64; 2]) -> bool {
    match raw {
        Next::Value(v, l) if cost.is_finite() && !next.settles(v, l) => {
            *ql = [cost + v, l];
            true
        }
        _ => false,
    }
}

/// Clamps the continuous coordinates of `xn` into the stage's grid box; `false` if a
/// categorical one is not a category (then nothing can be interpolated).
pub(crate) fn clamp_into(locs: &[AxisLoc], xn: &mut [f64]) -> bool {
    for (l, x) in locs.iter().zip(xn.iter_mut()) {
        if matches!(l.kind, grid::LocKind::Uniform | grid::LocKind::Grid) {
            *x = x.clamp(l.lo, l.hi);
        }
    }
    true
}

/// Interpolation in the stored tables of stage `k + 1`.
pub(crate) struct InterpNext<'a, L> {
    pub(crate) locs: &'a [AxisLoc],
    pub(crate) coords: &'a [f64],
    pub(crate) v: &'a [f64],
    pub(crate) l: &'a [f64],
    /// At most two continuous state axes: the register-only path with this locator.
    pub(crate) locator: Option<L>,
    /// `v` and `l` interleaved, when there is a locator and the level is interpolated.
    pub(crate) pairs: Option<&'a [[f64; 2]]>,
    /// [`InfiniteCorners::Renormalise`](crate::InfiniteCorners::Renormalise).
    pub(crate) renormalise: bool,
    /// The final stage with [`TerminalEval::GridTable`]: the level is the target's, exactly.
    pub(crate) exact_level: Option<&'a FinalConstraint>,
}

impl<'a, L> InterpNext<'a, L> {
    /// The evaluator of the tables `t`, locating with `locator` (`None`: the general path).
    fn of(problem: &'a Problem, t: &NextTables<'a>, locator: Option<L>) -> Self {
        Self {
            locs: t.locs,
            coords: t.coords,
            v: t.v,
            l: t.l,
            pairs: t.pairs,
            locator,
            renormalise: problem.settings.infinite_corners == InfiniteCorners::Renormalise,
            exact_level: t.last.then_some(&problem.constraint),
        }
    }

    /// The value and level at `xn` from the interleaved table (the level set's small grids).
    #[inline(always)]
    fn small_pair(&self, locator: &L, pairs: &[[f64; 2]], xn: &[f64]) -> Next
    where
        L: grid::SmallLocator,
    {
        match locator.locate(self.locs, self.coords, xn) {
            Ok(c) => {
                let [v, l] = grid::interp_small_pair(pairs, &c);
                Next::Value(v, l)
            }
            Err(Located::Nan(j)) => Next::Nan(NanOutput::State(j), f64::NAN),
            Err(_) => Next::Outside,
        }
    }

    /// [`NextValue::eval_raw_block`] from the interleaved table, with the locator's fast path;
    /// `RN`: [`InterpNext::renormalise`], fixed for the loop.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn pair_block<const RN: bool>(
        &self,
        locator: &L,
        pairs: &[[f64; 2]],
        xs: &[f64],
        nx: usize,
        costs: &[f64],
        ql: &mut [[f64; 2]],
        ok: &mut [bool],
    ) where
        L: grid::SmallLocator,
    {
        let total = |xn: &[f64], cost: f64, o: &mut [f64; 2]| {
            match locator.interp_pair_inside(self.locs, self.coords, pairs, xn) {
                Some([v, l]) if !(RN && (v == f64::INFINITY || l == f64::INFINITY)) => {
                    // `v` is finite or `+inf` (the tables hold no NaN and no `-inf`, and the
                    // fast path's weights are positive), so the total is NaN or `-inf` exactly
                    // where the cost is (the model's bugs, for the selection to report); an
                    // infeasible `+inf` cost gives a `+inf` total, which our level set's
                    // selection never takes, as if it were skipped: one compare.
                    let total = cost + v;
                    *o = [total, l];
                    total > f64::NEG_INFINITY
                }
                _ => false,
            }
        };
        #[cfg(target_arch = "x86_64")]
        if L::AXES == 2
            && nx == 2
            && crate::simd::available()
            && let Some(u) = locator.uniform2()
        {
            // SAFETY: `pairs_block`'s only contract is the CPU feature it is compiled for,
            // AVX2, which `available` has just tested. This is the crate's one `unsafe`.
            #[allow(unsafe_code)]
            let left = unsafe { crate::simd::pairs_block(&u, pairs, RN, xs, costs, ql, ok) };
            // The groups the kernel left (not all strictly inside) and the controls past its
            // full groups, state by state as below.
            let lanes = crate::simd::LANES;
            let n = costs.len().min(ql.len()).min(ok.len()).min(xs.len() / 2);
            let full = (n / lanes).min(64);
            let mut rest = left
                & if full == 64 {
                    u64::MAX
                } else {
                    (1 << full) - 1
                };
            let mut one = |i: usize| {
                if let (Some(xn), Some(&cost), Some(o), Some(k)) = (
                    xs.get(2 * i..2 * i + 2),
                    costs.get(i),
                    ql.get_mut(i),
                    ok.get_mut(i),
                ) {
                    *k = total(xn, cost, o);
                }
            };
            while rest != 0 {
                let g = rest.trailing_zeros() as usize;
                rest &= rest - 1;
                for i in g * lanes..(g + 1) * lanes {
                    one(i);
                }
            }
            for i in full * lanes..n {
                one(i);
            }
            return;
        }
        if L::AXES > 0 && L::AXES == nx {
            // States of a fixed number of coordinates.
            for (((xn, &cost), o), k) in xs.chunks_exact(L::AXES).zip(costs).zip(ql).zip(ok) {
                *k = total(xn, cost, o);
            }
        } else {
            for (((xn, &cost), o), k) in xs.chunks_exact(nx).zip(costs).zip(ql).zip(ok) {
                *k = total(xn, cost, o);
            }
        }
    }

    /// The value and level at `xn` on at most two continuous axes.
    #[inline(always)]
    fn small<const LS: bool>(&self, locator: &L, xn: &[f64]) -> Next
    where
        L: grid::SmallLocator,
    {
        match locator.locate(self.locs, self.coords, xn) {
            Ok(c) => Next::Value(
                grid::interp_small(self.v, &c),
                self.level::<LS>(xn, |t| grid::interp_small(t, &c)),
            ),
            Err(Located::Nan(j)) => Next::Nan(NanOutput::State(j), f64::NAN),
            Err(_) => Next::Outside,
        }
    }

    /// The value and level at `xn` on any grid.
    #[inline(always)]
    fn general<const LS: bool>(&self, xn: &[f64], cell: &mut Cell) -> Next {
        match grid::locate(self.locs, self.coords, xn, cell) {
            Located::Inside => Next::Value(
                grid::interp(self.v, cell),
                self.level::<LS>(xn, |t| grid::interp(t, cell)),
            ),
            Located::Outside(_) => Next::Outside,
            Located::Nan(j) => Next::Nan(NanOutput::State(j), f64::NAN),
        }
    }

    /// The finite-corner value and level at `xn` (located again, so that the common path keeps
    /// its cell in registers), counted in `cell`; `(v, l)` as they are if `xn` is not inside
    /// (it is: its value was found).
    #[cold]
    #[inline(never)]
    fn renormalised<const LS: bool>(
        &self,
        xn: &[f64],
        cell: &mut Cell,
        (v, l): (f64, f64),
    ) -> (f64, f64)
    where
        L: grid::SmallLocator,
    {
        let finite = match &self.locator {
            Some(locator) => match locator.locate(self.locs, self.coords, xn) {
                Ok(c) => (
                    c.interp_finite(self.v),
                    self.level::<LS>(xn, |t| c.interp_finite(t)),
                ),
                Err(_) => return (v, l),
            },
            None => {
                if grid::locate(self.locs, self.coords, xn, cell) != Located::Inside {
                    return (v, l);
                }
                (
                    cell.interp_finite(self.v),
                    self.level::<LS>(xn, |t| cell.interp_finite(t)),
                )
            }
        };
        cell.renormalised += 1;
        finite
    }

    #[inline(always)]
    fn level<const LS: bool>(&self, xn: &[f64], interp: impl FnOnce(&[f64]) -> f64) -> f64 {
        if !LS {
            return 0.0;
        }
        match self.exact_level {
            Some(c) => target_level(c, xn),
            None => interp(self.l),
        }
    }
}

impl<L: grid::SmallLocator> NextValue for InterpNext<'_, L> {
    #[inline(always)]
    fn block_pass<const LS: bool>(&self, dpm: bool) -> bool {
        // Our level set on the interleaved table.
        LS && !dpm && self.pairs.is_some() && self.locator.is_some()
    }

    #[inline(always)]
    fn eval_raw<const LS: bool>(&self, xn: &[f64], cell: &mut Cell) -> Next {
        match &self.locator {
            Some(locator) => match (self.pairs, LS) {
                (Some(pairs), true) => self.small_pair(locator, pairs, xn),
                _ => self.small::<LS>(locator, xn),
            },
            None => self.general::<LS>(xn, cell),
        }
    }

    /// [`NextValue::eval_raw`] then [`NextValue::settle`] in one body, so that the control's
    /// selection matches on what it builds (no [`Next`] in memory).
    #[inline(always)]
    fn eval<const LS: bool>(&self, xn: &[f64], cell: &mut Cell) -> Next {
        let (v, l) = match &self.locator {
            Some(locator) => match locator.locate(self.locs, self.coords, xn) {
                Ok(c) => match (self.pairs, LS) {
                    (Some(pairs), true) => {
                        let [v, l] = grid::interp_small_pair(pairs, &c);
                        (v, l)
                    }
                    _ => (
                        grid::interp_small(self.v, &c),
                        self.level::<LS>(xn, |t| grid::interp_small(t, &c)),
                    ),
                },
                Err(Located::Nan(j)) => return Next::Nan(NanOutput::State(j), f64::NAN),
                Err(_) => return Next::Outside,
            },
            None => match grid::locate(self.locs, self.coords, xn, cell) {
                Located::Inside => (
                    grid::interp(self.v, cell),
                    self.level::<LS>(xn, |t| grid::interp(t, cell)),
                ),
                Located::Outside(_) => return Next::Outside,
                Located::Nan(j) => return Next::Nan(NanOutput::State(j), f64::NAN),
            },
        };
        // The rare path: only queries touching an infeasible corner get there.
        let (v, l) = if self.renormalise && (v == f64::INFINITY || l == f64::INFINITY) {
            self.renormalised::<LS>(xn, cell, (v, l))
        } else {
            (v, l)
        };
        Next::Value(v, l)
    }

    #[inline(always)]
    fn settle<const LS: bool>(&self, raw: Next, xn: &[f64], cell: &mut Cell) -> Next {
        match raw {
            // The rare path: only queries touching an infeasible corner get there.
            Next::Value(v, l) if self.renormalise && (v == f64::INFINITY || l == f64::INFINITY) => {
                let (v, l) = self.renormalised::<LS>(xn, cell, (v, l));
                Next::Value(v, l)
            }
            raw => raw,
        }
    }

    #[inline(always)]
    fn settles(&self, v: f64, l: f64) -> bool {
        self.renormalise && (v == f64::INFINITY || l == f64::INFINITY)
    }

    #[inline(always)]
    fn eval_raw_block<const LS: bool>(
        &self,
        xs: &[f64],
        nx: usize,
        costs: &[f64],
        ql: &mut [[f64; 2]],
        ok: &mut [bool],
        cell: &mut Cell,
    ) {
        // The evaluator's kind is resolved once per block, so that each loop is straight, and
        // a locator of a fixed number of axes walks states of that many coordinates.
        let states = |ql, ok| xs.chunks_exact(nx).zip(costs).zip(ql).zip(ok);
        match &self.locator {
            Some(locator) => match (self.pairs, LS) {
                (Some(pairs), true) => {
                    if self.renormalise {
                        self.pair_block::<true>(locator, pairs, xs, nx, costs, ql, ok);
                    } else {
                        self.pair_block::<false>(locator, pairs, xs, nx, costs, ql, ok);
                    }
                }
                _ => {
                    for (((xn, &cost), o), k) in states(ql, ok) {
                        *k = put(self, cost, self.small::<LS>(locator, xn), o);
                    }
                }
            },
            None => {
                for (((xn, &cost), o), k) in states(ql, ok) {
                    *k = put(self, cost, self.general::<LS>(xn, cell), o);
                }
            }
        }
    }

    fn eval_clamped(&self, xn: &mut [f64], cell: &mut Cell) -> Option<(f64, f64)> {
        let exact = self.exact_level.map(|c| target_level(c, xn));
        if !clamp_into(self.locs, xn)
            || grid::locate(self.locs, self.coords, xn, cell) != Located::Inside
        {
            return None;
        }
        let v = grid::interp(self.v, cell);
        let l = exact.unwrap_or_else(|| grid::interp(self.l, cell));
        Some((v, l))
    }
}

/// The last stage: the terminal cost and constraint evaluated exactly at the next state (no
/// interpolation error; DPM does the same for the level-set function).
pub(crate) struct TerminalNext<'a> {
    pub(crate) locs: &'a [AxisLoc],
    pub(crate) coords: &'a [f64],
    pub(crate) terminal: &'a dyn TerminalCost,
    pub(crate) constraint: &'a FinalConstraint,
    pub(crate) cap: f64,
    /// [`Settings::target_tolerance`](crate::Settings::target_tolerance).
    pub(crate) tol: f64,
}

impl NextValue for TerminalNext<'_> {
    #[inline(always)]
    fn eval_raw<const LS: bool>(&self, xn: &[f64], cell: &mut Cell) -> Next {
        match grid::locate(self.locs, self.coords, xn, cell) {
            Located::Inside => {
                let f = self.terminal.terminal_cost(xn);
                if is_bad(f) {
                    return Next::Nan(NanOutput::Terminal, f);
                }
                let v = terminal_value(self.constraint, self.tol, f, xn).min(self.cap);
                let l = if LS {
                    target_level(self.constraint, xn)
                } else {
                    0.0
                };
                Next::Value(v, l)
            }
            Located::Outside(_) => Next::Outside,
            Located::Nan(j) => Next::Nan(NanOutput::State(j), f64::NAN),
        }
    }

    fn eval_clamped(&self, xn: &mut [f64], _cell: &mut Cell) -> Option<(f64, f64)> {
        // Off the final grid there is no terminal cost: only the level, exactly.
        Some((self.cap, target_level(self.constraint, xn)))
    }
}

/// The minimisation at one state.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Best {
    pub(crate) value: f64,
    pub(crate) level: f64,
    pub(crate) control: u32,
}

/// Bellman's minimisation at state `x` (level-set variant if `LS`): fixed control order, strict
/// `<`, so ties go to the lowest control index and the result does not depend on threads.
///
/// `xn` holds one next state; `block` the next states and costs of a [`Model::step_block`]
/// call (used only by models that opt in with [`Model::STEP_BLOCKS`]).
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn best_control<M: Model, N: NextValue, const LS: bool>(
    env: &StageEnv<'_, M>,
    next: &N,
    x: &[f64],
    xn: &mut [f64],
    block: &mut Block,
    cell: &mut Cell,
    nan: &mut Option<NanInfo>,
    node: usize,
) -> Best {
    // DPM's variant is resolved here, once per state, so that the loop carries only one.
    if LS && env.dpm_level_set {
        minimise::<M, N, LS, true>(env, next, x, xn, block, cell, nan, node)
    } else {
        minimise::<M, N, LS, false>(env, next, x, xn, block, cell, nan, node)
    }
}

/// [`best_control`] with DPM's level-set variant fixed at compile time.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn minimise<M: Model, N: NextValue, const LS: bool, const DPM: bool>(
    env: &StageEnv<'_, M>,
    next: &N,
    x: &[f64],
    xn: &mut [f64],
    block: &mut Block,
    cell: &mut Cell,
    nan: &mut Option<NanInfo>,
    node: usize,
) -> Best {
    let dpm = LS && DPM;
    let mut sel = Selection::new(if LS && !dpm { f64::INFINITY } else { env.cap });
    let nu = env.nu;
    let nx = x.len();
    if nx > 0 && next.block_pass::<LS>(dpm) {
        // Three passes per block of controls, each a short loop with few live values: the
        // model's next states and costs, the next stage's values there, then the selection in
        // control order (so the first NaN and every tie are as with one pass per control).
        let Block {
            xn: xs,
            costs,
            ql,
            ok,
        } = block;
        let all = nu > 0 && env.feasible.len() == env.data.len();
        for (b, controls) in env.feasible.chunks(BLOCK).enumerate() {
            let n = controls.len();
            let (Some(xs), Some(costs), Some(ql), Some(ok)) = (
                xs.get_mut(..n * nx),
                costs.get_mut(..n),
                ql.get_mut(..n),
                ok.get_mut(..n),
            ) else {
                break;
            };
            if M::STEP_BLOCKS {
                let controls_block = ControlBlock::of_stage(controls, env.u, nu, env.data);
                env.model
                    .step_block(env.stage, x, env.input, &controls_block, xs, costs);
            } else if all {
                // Every control is feasible (the list is sorted and distinct, so it is 0..n):
                // walk the controls and their data in step, with no index checks.
                let first = b * BLOCK;
                let us = env.u.get(first * nu..).unwrap_or_default().chunks_exact(nu);
                let data = env.data.get(first..).unwrap_or_default();
                for (((u, d), xn), cost) in us
                    .zip(data)
                    .zip(xs.chunks_exact_mut(nx))
                    .zip(costs.iter_mut())
                {
                    *cost = env
                        .model
                        .step(env.stage, x, u, env.input, d, xn)
                        .unwrap_or(f64::INFINITY);
                }
            } else {
                for ((&c, xn), cost) in controls
                    .iter()
                    .zip(xs.chunks_exact_mut(nx))
                    .zip(costs.iter_mut())
                {
                    let ci = c as usize;
                    let u = &env.u[ci * nu..ci * nu + nu];
                    *cost = env
                        .model
                        .step(env.stage, x, u, env.input, &env.data[ci], xn)
                        .unwrap_or(f64::INFINITY);
                }
            }
            next.eval_raw_block::<LS>(xs, nx, costs, ql, ok, cell);
            for ((((&c, &cost), &[total, l]), &ok), xn) in controls
                .iter()
                .zip(costs.iter())
                .zip(ql.iter())
                .zip(ok.iter())
                .zip(xs.chunks_exact_mut(nx))
            {
                if ok {
                    sel.take_total::<LS>(env.cap, c, total, l, dpm);
                } else {
                    // The rare paths (an infeasible or NaN cost, a next state outside the grid
                    // or NaN, the renormalised-corner fallback), from the start.
                    sel.consider::<M, N, LS>(env, next, c, Some(cost), xn, cell, nan, node, dpm);
                }
            }
        }
    } else if M::STEP_BLOCKS {
        for controls in env.feasible.chunks(BLOCK) {
            let n = controls.len();
            let (Some(xs), Some(costs)) = (block.xn.get_mut(..n * nx), block.costs.get_mut(..n))
            else {
                break;
            };
            let controls_block = ControlBlock::of_stage(controls, env.u, nu, env.data);
            env.model
                .step_block(env.stage, x, env.input, &controls_block, xs, costs);
            if nx == 0 {
                for (&c, &cost) in controls.iter().zip(costs.iter()) {
                    sel.consider::<M, N, LS>(
                        env,
                        next,
                        c,
                        Some(cost),
                        &mut [],
                        cell,
                        nan,
                        node,
                        dpm,
                    );
                }
                continue;
            }
            for ((&c, &cost), xn) in controls
                .iter()
                .zip(costs.iter())
                .zip(xs.chunks_exact_mut(nx))
            {
                sel.consider::<M, N, LS>(env, next, c, Some(cost), xn, cell, nan, node, dpm);
            }
        }
    } else {
        for &c in env.feasible {
            let ci = c as usize;
            let u = &env.u[ci * nu..ci * nu + nu];
            let cost = env
                .model
                .step(env.stage, x, u, env.input, &env.data[ci], xn);
            sel.consider::<M, N, LS>(env, next, c, cost, xn, cell, nan, node, dpm);
        }
    }
    sel.finish::<LS>(dpm, env.cap)
}

/// The running minimum of [`best_control`], and the control closest to the target.
struct Selection {
    best: f64,
    arg: u32,
    min_l: f64,
    arg_l: u32,
    val_l: f64,
}

impl Selection {
    #[inline(always)]
    fn new(best: f64) -> Self {
        Self {
            best,
            arg: NONE,
            min_l: f64::INFINITY,
            arg_l: NONE,
            val_l: f64::INFINITY,
        }
    }

    /// Control `c` with stage cost `cost` (`None` or `+inf`: infeasible) and next state `xn`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn consider<M: Model, N: NextValue, const LS: bool>(
        &mut self,
        env: &StageEnv<'_, M>,
        next: &N,
        c: u32,
        cost: Option<f64>,
        xn: &mut [f64],
        cell: &mut Cell,
        nan: &mut Option<NanInfo>,
        node: usize,
        dpm: bool,
    ) {
        let Some(cost) = self.feasible_cost(env, c, cost, nan, node, dpm) else {
            return;
        };
        let value = next.eval::<LS>(xn, cell);
        self.take::<M, N, LS>(env, next, c, cost, value, xn, cell, nan, node, dpm);
    }

    /// The stage cost of control `c` if it is feasible; records a NaN, and DPM's level of a
    /// model-infeasible control, otherwise.
    #[inline(always)]
    fn feasible_cost<M: Model>(
        &mut self,
        env: &StageEnv<'_, M>,
        c: u32,
        cost: Option<f64>,
        nan: &mut Option<NanInfo>,
        node: usize,
        dpm: bool,
    ) -> Option<f64> {
        match cost {
            Some(cost) if is_bad(cost) => {
                record_nan(nan, node, c as usize, NanOutput::Cost, cost);
                None
            }
            Some(cost) if cost < f64::INFINITY => Some(cost),
            _ => {
                // DPM: a model-infeasible control has the level MyInf.
                if dpm && env.cap < self.min_l {
                    self.min_l = env.cap;
                    self.arg_l = c;
                    self.val_l = env.cap;
                }
                None
            }
        }
    }

    /// Control `c` of feasible stage cost `cost`, whose next state `xn` has `value`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn take<M: Model, N: NextValue, const LS: bool>(
        &mut self,
        env: &StageEnv<'_, M>,
        next: &N,
        c: u32,
        cost: f64,
        value: Next,
        xn: &mut [f64],
        cell: &mut Cell,
        nan: &mut Option<NanInfo>,
        node: usize,
        dpm: bool,
    ) {
        let ci = c as usize;
        let (vn, ln) = match value {
            Next::Value(v, l) => (v, l),
            Next::Outside => {
                // DPM: infeasible for the cost, but its level is looked up clamped.
                if dpm
                    && let Some((v, l)) = next.eval_clamped(xn, cell)
                    && l < self.min_l
                {
                    self.min_l = l;
                    self.arg_l = c;
                    self.val_l = env.cap + v;
                }
                return;
            }
            Next::Nan(o, value) => {
                let value = match o {
                    NanOutput::State(j) => xn.get(j).copied().unwrap_or(value),
                    _ => value,
                };
                record_nan(nan, node, ci, o, value);
                return;
            }
        };
        self.take_total::<LS>(env.cap, c, cost + vn, ln, dpm);
    }

    /// Control `c` of total `total` (its feasible stage cost plus the next value) and next
    /// level `ln`.
    #[inline(always)]
    fn take_total<const LS: bool>(&mut self, cap: f64, c: u32, total: f64, ln: f64, dpm: bool) {
        if dpm {
            // DPM: the minimum over all controls of Q cut at MyInf, first minimum on ties.
            let q = total.min(cap);
            if q < self.best {
                self.best = q;
                self.arg = c;
            }
            if ln < self.min_l {
                self.min_l = ln;
                self.arg_l = c;
                self.val_l = total;
            }
        } else if LS {
            // A cheaper control that keeps the target reachable: branch-free (the two tests
            // disagree often); one closer to the target than any before: rare.
            if total < self.best && ln <= 0.0 {
                self.best = total;
                self.arg = c;
            }
            if ln < self.min_l {
                self.approach(total, ln, c);
            }
        } else if total < self.best {
            self.best = total;
            self.arg = c;
        }
    }

    /// The level set's update for a control closer to the target than any before (if its cost
    /// is finite). Out of line, so that the common case of [`Selection::take`] stays short.
    #[cold]
    #[inline(never)]
    fn approach(&mut self, total: f64, ln: f64, c: u32) {
        if total < f64::INFINITY {
            self.min_l = ln;
            self.arg_l = c;
            self.val_l = total;
        }
    }

    /// The minimisation's result.
    #[inline(always)]
    fn finish<const LS: bool>(self, dpm: bool, cap: f64) -> Best {
        let Self {
            mut best,
            mut arg,
            min_l,
            arg_l,
            val_l,
        } = self;
        if dpm {
            // Where the target is out of reach, the (uncut) cost of the control closest to it.
            if min_l > 0.0 && arg_l != NONE {
                best = val_l;
                arg = arg_l;
            }
            Best {
                value: best,
                level: min_l,
                control: arg,
            }
        } else if LS {
            if arg == NONE && arg_l != NONE {
                best = val_l;
                arg = arg_l;
            }
            Best {
                value: best.min(cap),
                level: min_l,
                control: arg,
            }
        } else {
            Best {
                value: best,
                level: 0.0,
                control: arg,
            }
        }
    }
}

#[inline]
fn record_nan(
    nan: &mut Option<NanInfo>,
    node: usize,
    control: usize,
    output: NanOutput,
    value: f64,
) {
    if nan.is_none() {
        *nan = Some(NanInfo {
            node,
            control,
            output,
            value,
        });
    }
}

/// One task's share of a stage: its index, value, level and policy slices, and its scratch.
type ChunkItem<'s> = (
    usize,
    (
        ((&'s mut [f64], &'s mut [f64]), &'s mut [u32]),
        &'s mut Scratch,
    ),
);

/// NaN or `-inf`: a value no model, cost or terminal may return.
#[inline]
pub(crate) fn is_bad(v: f64) -> bool {
    v.is_nan() || v == f64::NEG_INFINITY
}

/// The output slices of one stage and how to split them over tasks.
struct Job<'a> {
    v: &'a mut [f64],
    l: &'a mut [f64],
    p: &'a mut [u32],
    chunks: &'a mut [Scratch],
    chunk: usize,
    parallel: bool,
    pool: Option<&'a rayon::ThreadPool>,
}

impl<M: Model> StageRun<M> for Job<'_> {
    type Out = ();
    fn run<N: NextValue, const LS: bool>(self, env: &StageEnv<'_, M>, next: &N) {
        let chunk = self.chunk;
        let body = |(ci, (((v, l), p), sc)): ChunkItem<'_>| {
            let first = ci * chunk;
            let Scratch {
                x,
                cell,
                nan,
                xn,
                block,
            } = sc;
            for (i, ((vo, lo), po)) in v.iter_mut().zip(l.iter_mut()).zip(p.iter_mut()).enumerate()
            {
                let node = first + i;
                grid::node_state(env.locs, env.coords, node, x);
                let b = best_control::<M, N, LS>(env, next, x, xn, block, cell, nan, node);
                *vo = b.value;
                *lo = b.level;
                *po = b.control;
            }
        };
        if self.parallel {
            let (v, l, p, chunks) = (self.v, self.l, self.p, self.chunks);
            let mut job = move || {
                v.par_chunks_mut(chunk)
                    .zip(l.par_chunks_mut(chunk))
                    .zip(p.par_chunks_mut(chunk))
                    .zip(chunks.par_iter_mut())
                    .enumerate()
                    .for_each(body);
            };
            match self.pool {
                Some(pool) => pool.install(job),
                None => job(),
            }
        } else {
            self.v
                .chunks_mut(chunk)
                .zip(self.l.chunks_mut(chunk))
                .zip(self.p.chunks_mut(chunk))
                .zip(self.chunks.iter_mut())
                .enumerate()
                .for_each(body);
        }
    }
}
