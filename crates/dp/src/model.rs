//! What the user implements: the model, a terminal cost, and an optional observer.

use std::ops::ControlFlow;

/// A discrete-time model in DynaProg's vocabulary: `(x, u, w) -> (x_next, cost, infeasible)`.
///
/// Stage `k` of a solve with horizon `N` maps a state `x` (one value per state axis), a control
/// `u` (one value per control axis) and the stage's exogenous input `w = inputs[k]` to the next
/// state and the stage cost. The engine owns every loop; the model only answers single queries
/// and writes its outputs in place, so nothing allocates per call.
///
/// The optional split (DynaProg's "external" and "internal" parts): whatever depends only on
/// `(k, u, w)` goes into [`Model::prepare`], which the engine calls once per stage and control and
/// whose result ([`Model::StageData`]) it hands to every [`Model::step`] of that stage and control.
/// For a vehicle model almost all the work is there; `step` then adds the state-coupled terms.
///
/// Stage indices are relative to the solve: `0..N` for controls and inputs, `0..=N` for states.
/// A model used inside a receding-horizon loop reads its absolute time from its input.
pub trait Model: Sync {
    /// The exogenous input of one stage (a drive-cycle sample, a disturbance); `()` if none.
    type Input: Sync;
    /// What [`Model::prepare`] computes for one stage and control; `()` if the model is not split.
    type StageData: Default + Send + Sync;

    /// The state-independent part of stage `stage` for control `u`: fill `data` and return
    /// `false` if the control is infeasible at this stage whatever the state (it is then skipped
    /// for every state, which is the cheapest kind of infeasibility).
    ///
    /// The default does nothing and accepts every control.
    fn prepare(
        &self,
        stage: usize,
        u: &[f64],
        input: &Self::Input,
        data: &mut Self::StageData,
    ) -> bool {
        let _ = (stage, u, input, data);
        true
    }

    /// The only controls of stage `stage` that [`Model::prepare`] can accept, if the model knows
    /// them without preparing each (a table that marks its useful controls): their indices in
    /// the stage's control grid (the grid's order, the last control axis fastest; for one
    /// categorical axis, the value's position), strictly increasing. The engine then prepares
    /// these only and takes every other control as refused, which gives the same solve as
    /// `None` when every control `prepare` accepts is listed.
    ///
    /// The default `None` prepares every control; a list that is not strictly increasing or
    /// names a control past the grid is ignored (every control is prepared).
    fn candidate_controls<'a>(&self, stage: usize, input: &'a Self::Input) -> Option<&'a [u32]> {
        let _ = (stage, input);
        None
    }

    /// The state-dependent part: write the next state into `x_next` and return the stage cost, or
    /// `None` if `(x, u)` is infeasible at this stage.
    ///
    /// A cost of `+inf` also means infeasible. NaN (in the cost or in `x_next`) and `-inf` are
    /// model bugs and make the solve fail with [`DpError::ModelNan`](crate::DpError::ModelNan),
    /// naming the stage, state node, control and output.
    fn step(
        &self,
        stage: usize,
        x: &[f64],
        u: &[f64],
        input: &Self::Input,
        data: &Self::StageData,
        x_next: &mut [f64],
    ) -> Option<f64>;

    /// `true`: the engine calls [`Model::step_block`] instead of [`Model::step`] in its
    /// minimisations. The default `false` keeps the per-control loop, which is the faster one
    /// for a model with nothing to share between the controls at a state.
    const STEP_BLOCKS: bool = false;

    /// [`Model::step`] for a block of controls at one state, DPM's way of calling a model on
    /// many points at once: write control `j`'s next state into
    /// `x_next[j * x.len()..(j + 1) * x.len()]` and its cost into `costs[j]` (`+inf` if
    /// infeasible, as `step`'s `None`).
    ///
    /// The default calls `step` once per control. Override it when a term depends only on the
    /// state (a battery's open-circuit voltage and resistance at this state of charge): compute
    /// it once per call instead of once per control, and set [`Model::STEP_BLOCKS`]. The
    /// backward pass and the value-based forward step then call only this; the results must
    /// equal `step`'s bit for bit (forward simulations still call `step`).
    fn step_block(
        &self,
        stage: usize,
        x: &[f64],
        input: &Self::Input,
        controls: &ControlBlock<'_, Self::StageData>,
        x_next: &mut [f64],
        costs: &mut [f64],
    ) {
        let nx = x.len();
        for (j, (u, data)) in controls.iter().enumerate() {
            let xn = &mut x_next[j * nx..(j + 1) * nx];
            costs[j] = self
                .step(stage, x, u, input, data, xn)
                .unwrap_or(f64::INFINITY);
        }
    }

    /// Per-stage bounds of the continuous state axes at stage `stage` (`0..=N`).
    ///
    /// `lo` and `hi` arrive filled with each axis' own bounds; overwrite the entries of the axes
    /// whose grid moves at this stage (DPM's time-varying grids). The axis keeps its number of
    /// points and relative spacing. Entries of categorical axes are ignored. Called once per stage
    /// per solve; bounds that are not finite or not increasing fail the solve with
    /// [`DpError::StageBounds`](crate::DpError::StageBounds).
    fn state_bounds(&self, stage: usize, lo: &mut [f64], hi: &mut [f64]) {
        let _ = (stage, lo, hi);
    }

    /// Per-stage bounds of the continuous control axes at stage `stage` (`0..N`), as
    /// [`Model::state_bounds`]; `lo == hi` is allowed (every point of the axis then has the same
    /// value, which is harmless: ties go to the lowest index).
    fn control_bounds(&self, stage: usize, input: &Self::Input, lo: &mut [f64], hi: &mut [f64]) {
        let _ = (stage, input, lo, hi);
    }

    /// Names of the signals [`Model::record`] writes along a forward simulation.
    fn signal_names(&self) -> &[&str] {
        &[]
    }

    /// One step of a forward simulation at its chosen `(x, u)`: [`Model::step`] and
    /// [`Model::record`] in one call, so that what the step computes on the way (a battery
    /// current, an operating point) reaches the signals without being computed twice.
    ///
    /// The default calls `step`, then `record` if the step is feasible. A model whose signals
    /// need the step's intermediate values overrides it (and keeps `step`, which the backward
    /// pass calls alone in its hot loop). The engine calls it once per simulated stage; the
    /// signals of a stage that turns out infeasible (a next state off the grid) are discarded.
    #[allow(clippy::too_many_arguments)]
    fn step_and_record(
        &self,
        stage: usize,
        x: &[f64],
        u: &[f64],
        input: &Self::Input,
        data: &Self::StageData,
        x_next: &mut [f64],
        signals: &mut [f64],
    ) -> Option<f64> {
        let cost = self.step(stage, x, u, input, data, x_next)?;
        self.record(stage, x, u, input, data, signals);
        Some(cost)
    }

    /// Writes the named signals (one per [`Model::signal_names`]) for the chosen `(x, u)` of a
    /// forward simulation: cost components, operating points, anything worth plotting. Called
    /// by the default [`Model::step_and_record`].
    fn record(
        &self,
        stage: usize,
        x: &[f64],
        u: &[f64],
        input: &Self::Input,
        data: &Self::StageData,
        signals: &mut [f64],
    ) {
        let _ = (stage, x, u, input, data, signals);
    }
}

/// The controls of one [`Model::step_block`] call: their values and their stage data
/// ([`Model::prepare`]'s), in the engine's fixed control order.
#[derive(Debug, Clone, Copy)]
pub struct ControlBlock<'a, D> {
    indices: &'a [u32],
    u: &'a [f64],
    nu: usize,
    data: &'a [D],
}

impl<'a, D> ControlBlock<'a, D> {
    /// The controls `indices` of the table `u` (`nu` values per control, control `c` at
    /// `u[c * nu..(c + 1) * nu]`) with their stage data `data[c]`: for testing a model's
    /// [`Model::step_block`] against its [`Model::step`]. `None` if `u` and `data` do not hold
    /// the same number of controls or an index is out of range.
    pub fn new(indices: &'a [u32], u: &'a [f64], nu: usize, data: &'a [D]) -> Option<Self> {
        let fits = u.len() == nu.checked_mul(data.len())?
            && indices.iter().all(|&c| (c as usize) < data.len());
        fits.then(|| Self::of_stage(indices, u, nu, data))
    }

    /// [`ControlBlock::new`] for the engine's own tables, which are consistent by construction.
    pub(crate) fn of_stage(indices: &'a [u32], u: &'a [f64], nu: usize, data: &'a [D]) -> Self {
        Self {
            indices,
            u,
            nu,
            data,
        }
    }

    /// Number of controls in the block.
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    /// `true` if the block has no control.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// Each control's stage data, in order (cheaper than [`ControlBlock::iter`] for a model
    /// whose `prepare` kept all it needs of the control).
    pub fn stage_data(&self) -> impl Iterator<Item = &'a D> + '_ {
        let data = self.data;
        self.indices.iter().map(move |&c| &data[c as usize])
    }

    /// Each control's values (one per control axis) and stage data, in order.
    pub fn iter(&self) -> impl Iterator<Item = (&'a [f64], &'a D)> + '_ {
        let (u, nu, data) = (self.u, self.nu, self.data);
        self.indices.iter().map(move |&c| {
            let c = c as usize;
            (&u[c * nu..c * nu + nu], &data[c])
        })
    }
}

/// A terminal cost `F(x_N)`, supplied per solve.
///
/// Any `Fn(&[f64]) -> f64 + Sync` closure is one; [`NoTerminalCost`] is zero, and
/// [`ValueTable`](crate::ValueTable) turns a stored cost-to-go (an offline solve) into one.
/// `+inf` marks a forbidden final state; NaN and `-inf` are errors.
pub trait TerminalCost: Sync {
    /// The cost of ending in state `x`.
    fn terminal_cost(&self, x: &[f64]) -> f64;
}

impl<F: Fn(&[f64]) -> f64 + Sync> TerminalCost for F {
    fn terminal_cost(&self, x: &[f64]) -> f64 {
        self(x)
    }
}

/// The zero terminal cost (the paper's `J*(x(N)) = 0`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NoTerminalCost;

impl TerminalCost for NoTerminalCost {
    fn terminal_cost(&self, _x: &[f64]) -> f64 {
        0.0
    }
}

/// What an [`Observer`] is told after each backward stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub struct Progress {
    /// The stage just finished (counting down from `horizon - 1` to 0).
    pub stage: usize,
    /// Stages finished so far in this solve.
    pub stages_done: usize,
    /// Stages in this solve.
    pub horizon: usize,
    /// `(state, control)` evaluations so far in this solve.
    pub evaluations: u64,
}

/// A progress and cancellation hook, called once per backward stage (a command-line tool turns it
/// into a progress bar). Returning `ControlFlow::Break(())` stops the solve with
/// [`Status::Cancelled`](crate::Status::Cancelled).
///
/// Any `FnMut(&Progress) -> ControlFlow<()>` closure is an observer; [`NoObserver`] does nothing.
pub trait Observer {
    /// Called after stage `progress.stage` is complete.
    fn stage_done(&mut self, progress: &Progress) -> ControlFlow<()>;
}

impl<F: FnMut(&Progress) -> ControlFlow<()>> Observer for F {
    fn stage_done(&mut self, progress: &Progress) -> ControlFlow<()> {
        self(progress)
    }
}

/// An observer that never cancels and reports nothing.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NoObserver;

impl Observer for NoObserver {
    fn stage_done(&mut self, _progress: &Progress) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
}
