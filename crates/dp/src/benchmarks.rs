//! Reference problems with known answers, for validating the engine and comparing it with DPM
//! and DynaProg.

use crate::{Axis, ControlBlock, DpError, Model, Problem, TargetBox};

/// The two-tank benchmark of Elbert, Ebbesen & Guzzella (2013), as shipped with DPM
/// (`twostatesys.m`) and DynaProg (`example_two_tanks.m`).
///
/// Two tanks `x1, x2 ∈ [0, 1]` drain as `ẋ_i = -x_i / 2` and are filled by a split inflow
/// `u1 u2` and `u1 (1 - u2)` with `u1, u2 ∈ [0, 1]`; exactly discretised with step `ts`:
/// `x_i' = e^(-ts/2) x_i + 2 (1 - e^(-ts/2)) inflow_i`. Stage cost `(u1 + 0.1 |u2 - 0.5|) ts`.
/// From `x(0) = 0`, both tanks must end in `[0.5, 1]` after 2 s ([`TwoTanks::target`]); the
/// optimum is `2 ln 2` ([`TwoTanks::OPTIMUM`]).
///
/// The model is split as DPM's and DynaProg's are: the inflows and cost per control in
/// [`Model::prepare`], and the decay `e^(-ts/2) x_i`, which depends on the state only, once
/// per block of controls in [`Model::step_block`] ([`Model::STEP_BLOCKS`]); `step` gives the
/// same bits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoTanks {
    decay: f64,
    gain: f64,
    ts: f64,
}

/// The inflows and cost of one control: the state-independent part of [`TwoTanks`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Inflow {
    in1: f64,
    in2: f64,
    cost: f64,
}

impl TwoTanks {
    /// The analytic optimum `2 ln 2` of the 2-s problem.
    pub const OPTIMUM: f64 = 2.0 * std::f64::consts::LN_2;

    /// The model with time step `ts_s` (the benchmark uses 0.01 s, 200 stages).
    pub fn new(ts_s: f64) -> Self {
        let decay = (-0.5 * ts_s).exp();
        Self {
            decay,
            gain: 2.0 * (1.0 - decay),
            ts: ts_s,
        }
    }

    /// The final-state target `[0.5, 1]²`.
    pub fn target() -> TargetBox {
        TargetBox::new(vec![0.5, 0.5], vec![1.0, 1.0])
    }

    /// The problem on `states × states` nodes and `controls × controls` controls over the unit
    /// square (the benchmark: 51 and 21), without a final constraint.
    ///
    /// # Errors
    /// [`DpError`] for fewer than two nodes per axis.
    pub fn problem(states: usize, controls: usize) -> Result<Problem, DpError> {
        Problem::new(
            vec![
                Axis::uniform("x1", 0.0, 1.0, states)?,
                Axis::uniform("x2", 0.0, 1.0, states)?,
            ],
            vec![
                Axis::uniform("u1", 0.0, 1.0, controls)?,
                Axis::uniform("u2", 0.0, 1.0, controls)?,
            ],
        )
    }
}

impl Default for TwoTanks {
    fn default() -> Self {
        Self::new(0.01)
    }
}

impl Model for TwoTanks {
    type Input = ();
    type StageData = Inflow;

    fn prepare(&self, _stage: usize, u: &[f64], _input: &(), data: &mut Inflow) -> bool {
        data.in1 = self.gain * u[0] * u[1];
        data.in2 = self.gain * u[0] * (1.0 - u[1]);
        data.cost = (u[0] + 0.1 * (u[1] - 0.5).abs()) * self.ts;
        true
    }

    fn step(
        &self,
        _stage: usize,
        x: &[f64],
        _u: &[f64],
        _input: &(),
        data: &Inflow,
        x_next: &mut [f64],
    ) -> Option<f64> {
        x_next[0] = self.decay * x[0] + data.in1;
        x_next[1] = self.decay * x[1] + data.in2;
        Some(data.cost)
    }

    // The tanks' decay depends on the state only: once per block, not once per control.
    const STEP_BLOCKS: bool = true;

    fn step_block(
        &self,
        _stage: usize,
        x: &[f64],
        _input: &(),
        controls: &ControlBlock<'_, Inflow>,
        x_next: &mut [f64],
        costs: &mut [f64],
    ) {
        // The same products and sums as `step`, bit for bit.
        let (d1, d2) = (self.decay * x[0], self.decay * x[1]);
        for ((data, xn), cost) in controls
            .stage_data()
            .zip(x_next.chunks_exact_mut(2))
            .zip(costs.iter_mut())
        {
            xn[0] = d1 + data.in1;
            xn[1] = d2 + data.in2;
            *cost = data.cost;
        }
    }
}
