//! The strategies over a cycle whose stage tables are built block by block
//! ([`TableStorage::Streaming`]): bounded memory for any length of cycle, the same numbers as
//! with the tables kept.
//!
//! DP: the backward pass solves the blocks from the last to the first, each with the cost-to-go
//! of the next block's first stage as its terminal cost (the gear is categorical, so that cost
//! is exact and the recursion is the whole-cycle one, bit for bit), and keeps only the policy,
//! one control index per step and gear. The forward pass rebuilds each block's tables, reads
//! the controls from the policy at the gear reached and evaluates them. MPC: the controller
//! steps through a window of the block's tables and the horizon after it, then the window moves.

use std::time::Instant;

use lifedrive_dp::{Solver, Storage, TerminalCost};
use lifedrive_powertrain::DriveCycle;

use crate::controller::Speed4eController;
use crate::ems::Ems;
use crate::evaluate::{Accumulator, ControlSequence, CycleInfo, Evaluation};
use crate::memory::TableStorage;
use crate::model::{Stepwise, stepwise_problem};
use crate::result::{EmsResult, SolveTimes, StepRecord, StrategyKind};
use crate::settings::{MpcOptions, Weights};
use crate::tables::{ControlLayout, Stage, StageBuilder};
use crate::{EmsError, Shortfall};

/// Receives the record of every step of a run, in order (the trajectory a streaming result
/// does not keep).
pub type StepSink<'s> = &'s mut dyn FnMut(&StepRecord) -> Result<(), EmsError>;

/// The initial state of every run: ST2 in neutral.
const INITIAL_GEAR: usize = 0;

/// Number of gear nodes of the stepwise model's state.
const GEARS: usize = 3;

/// The cost-to-go of the first stage of the next block, per gear: the terminal cost of a block.
struct BoundaryCost([f64; GEARS]);

impl TerminalCost for BoundaryCost {
    fn terminal_cost(&self, x: &[f64]) -> f64 {
        // The gear axis holds 0.0, 1.0, 2.0 exactly.
        let g = x.first().map_or(0, |&v| v as usize).min(GEARS - 1);
        self.0[g]
    }
}

/// The policy of every step: a control index per step and gear, as narrow as the layout allows.
enum Policy {
    U16(Vec<u16>),
    U32(Vec<u32>),
}

impl Policy {
    const NONE: u32 = u32::MAX;

    fn new(layout: ControlLayout, steps: usize) -> Self {
        let len = steps * GEARS;
        if layout.count() < u16::MAX as usize {
            Self::U16(vec![u16::MAX; len])
        } else {
            Self::U32(vec![u32::MAX; len])
        }
    }

    /// Bytes per entry for `layout`.
    fn entry_bytes(layout: ControlLayout) -> u64 {
        if layout.count() < u16::MAX as usize {
            2
        } else {
            4
        }
    }

    fn set(&mut self, at: usize, c: Option<usize>) {
        let c = c.map_or(Self::NONE, |c| c as u32);
        match self {
            Self::U16(v) => v[at] = u16::try_from(c).unwrap_or(u16::MAX),
            Self::U32(v) => v[at] = c,
        }
    }

    fn get(&self, at: usize) -> Option<usize> {
        match self {
            Self::U16(v) => v.get(at).filter(|&&c| c != u16::MAX).map(|&c| c as usize),
            Self::U32(v) => v.get(at).filter(|&&c| c != u32::MAX).map(|&c| c as usize),
        }
    }
}

/// Steps per block for a cycle of `steps` and blocks of at most `block`.
fn block_len(steps: usize, block: usize) -> usize {
    steps.min(block).max(1)
}

/// Bytes a streaming DP over `steps` holds (the cycle excluded).
pub(crate) fn dp_bytes(layout: ControlLayout, steps: usize, block: usize) -> u64 {
    let block = block_len(steps, block) as u64;
    let problem = stepwise_problem(layout, Storage::PolicyOnly, Some(1));
    let solver = problem.map_or(0, |p| p.memory_estimate(block as usize).total_bytes);
    block * crate::memory::stage_bytes(layout)
        + solver
        + steps as u64 * GEARS as u64 * Policy::entry_bytes(layout)
        // The block's controls and the solver's trajectory.
        + block * 64
}

/// Bytes a streaming MPC with horizon `m_p` over `steps` holds (the cycle excluded).
pub(crate) fn mpc_bytes(layout: ControlLayout, steps: usize, block: usize, m_p: usize) -> u64 {
    let block = block_len(steps, block) as u64;
    (block + m_p as u64) * crate::memory::stage_bytes(layout)
        + crate::mpc::controller_bytes(layout, m_p)
        // The block's controls, and every step's solve time.
        + block * 8
        + steps as u64 * 8
}

/// Fills `stage` with step `k` of `cycle`.
fn fill_step(
    ems: &Ems,
    builder: &mut StageBuilder<'_>,
    cycle: &DriveCycle,
    k: usize,
    stage: &mut Stage,
) -> Result<(), EmsError> {
    let step = cycle.step(k).ok_or_else(|| {
        crate::error::setting(
            "step",
            k,
            format!("a step of the cycle (0..{})", cycle.step_count()),
        )
    })?;
    let request = ems.powertrain().vehicle().wheel_request(
        step.speed_m_s,
        step.acceleration_m_s2,
        step.grade,
    )?;
    stage.step = k;
    stage.time_s = cycle.time_s().get(k).copied().unwrap_or(0.0);
    stage.speed_m_s = step.speed_m_s;
    stage.grade = step.grade;
    if let Some(shortfall) = builder.fill(&request, step.duration_s, stage)? {
        return Err(unfollowable(stage, step.duration_s, shortfall));
    }
    Ok(())
}

fn unfollowable(stage: &Stage, dt_s: f64, shortfall: Shortfall) -> EmsError {
    EmsError::Unfollowable {
        step: stage.step,
        time_s: stage.time_s,
        dt_s,
        shortfall,
    }
}

/// The error [`Ems::stage_tables`] gives for `cycle`, found again once a streaming pass has
/// failed at a later step: first a road load that cannot be computed, then the first step the
/// vehicle cannot follow (the error `late` of the pass if none is found earlier).
fn first_error(ems: &Ems, cycle: &DriveCycle, late: EmsError) -> EmsError {
    let vehicle = ems.powertrain().vehicle();
    for step in cycle.steps() {
        if let Err(e) = vehicle.wheel_request(step.speed_m_s, step.acceleration_m_s2, step.grade) {
            return e.into();
        }
    }
    let Ok(mut builder) = ems.builder() else {
        return late;
    };
    let mut stage = Stage::default();
    for k in 0..cycle.step_count() {
        if let Err(e) = fill_step(ems, &mut builder, cycle, k, &mut stage) {
            return e;
        }
    }
    late
}

/// An engine error of the block starting at step `a`, its stage counted from the cycle's start.
fn in_cycle(mut e: lifedrive_dp::DpError, a: usize) -> lifedrive_dp::DpError {
    use lifedrive_dp::DpError;
    if let DpError::ModelNan { stage, .. } | DpError::StageBounds { stage, .. } = &mut e {
        *stage += a;
    }
    e
}

/// Fills `stages[..b - a]` with steps `a..b` of the cycle.
fn fill_block(
    ems: &Ems,
    builder: &mut StageBuilder<'_>,
    cycle: &DriveCycle,
    (a, b): (usize, usize),
    stages: &mut Vec<Stage>,
) -> Result<(), EmsError> {
    if stages.len() < b - a {
        stages.resize_with(b - a, Stage::default);
    }
    for (k, stage) in (a..b).zip(stages.iter_mut()) {
        if let Err(e) = fill_step(ems, builder, cycle, k, stage) {
            return Err(first_error(ems, cycle, e));
        }
    }
    Ok(())
}

/// The blocks of a cycle of `steps`, in order.
fn blocks(steps: usize, block: usize) -> impl DoubleEndedIterator<Item = (usize, usize)> {
    let b = block_len(steps, block);
    (0..steps.div_ceil(b)).map(move |i| (i * b, ((i + 1) * b).min(steps)))
}

/// The forward evaluation of a streaming run: the sums, and the sink.
struct Forward<'e, 's> {
    eval: Evaluation<'e>,
    acc: Accumulator,
    sink: Option<StepSink<'s>>,
}

impl<'e, 's> Forward<'e, 's> {
    fn new(ems: &'e Ems, sink: Option<StepSink<'s>>) -> Result<Self, EmsError> {
        Ok(Self {
            eval: Evaluation::new(ems)?,
            acc: Accumulator::new(ems, 0),
            sink,
        })
    }

    fn add(
        &mut self,
        stage: &Stage,
        layout: ControlLayout,
        weights: &Weights,
        c: usize,
    ) -> Result<(), EmsError> {
        self.eval.at_stage(stage)?;
        let record = self.eval.add(stage, layout, weights, c, &mut self.acc)?;
        if let Some(sink) = self.sink.as_mut() {
            sink(&record)?;
        }
        Ok(())
    }

    /// The result: `clock` is the run's start and the seconds spent on tables.
    fn finish(
        self,
        ems: &Ems,
        cycle: &DriveCycle,
        weights: &Weights,
        strategy: StrategyKind,
        (started, tables_s): (Instant, f64),
        evaluations: u64,
    ) -> EmsResult {
        let info = CycleInfo {
            name: cycle.name().to_owned(),
            distance_m: cycle.distance_m(),
            tables_s,
            storage: TableStorage::Streaming,
        };
        let run = ControlSequence {
            controls: &[],
            weights: *weights,
            strategy,
            runtime_s: started.elapsed().as_secs_f64() - tables_s,
            evaluations,
        };
        self.acc.finish(ems, &info, &run)
    }
}

impl Ems {
    /// DP over `cycle` with the stage tables streamed: the numbers of [`Ems::dp`] on
    /// [`Ems::stage_tables`], in memory that does not grow with the tables.
    pub(crate) fn dp_streaming(
        &self,
        cycle: &DriveCycle,
        weights: &Weights,
        sink: Option<StepSink<'_>>,
    ) -> Result<EmsResult, EmsError> {
        weights.validate()?;
        let started = Instant::now();
        let steps = cycle.step_count();
        let mut builder = self.builder()?;
        let layout = builder.layout();
        let problem = stepwise_problem(layout, Storage::PolicyOnly, self.settings().threads)?;
        let block = self.settings().streaming_block_steps;
        let mut solver = Solver::new(problem, block_len(steps, block))?;
        let model = Stepwise {
            beta: weights.beta,
            shift: weights.shift,
            layout,
        };
        let mut policy = Policy::new(layout, steps);
        let mut stages: Vec<Stage> = Vec::new();
        let mut boundary = BoundaryCost([0.0; GEARS]);
        let (mut evaluations, mut tables_s) = (0u64, 0.0);
        for (a, b) in blocks(steps, block).rev() {
            let t = Instant::now();
            fill_block(self, &mut builder, cycle, (a, b), &mut stages)?;
            tables_s += t.elapsed().as_secs_f64();
            let solution = solver
                .solve(&model, &stages[..b - a], &boundary)
                .map_err(|e| in_cycle(e, a))?;
            evaluations += solution.report().evaluations;
            for k in 0..b - a {
                for g in 0..GEARS {
                    policy.set((a + k) * GEARS + g, solution.policy(k, g)?);
                }
            }
            let v = solution.values(0)?;
            let mut next = [f64::INFINITY; GEARS];
            for (g, slot) in next.iter_mut().enumerate() {
                *slot = v.get(g).copied().unwrap_or(f64::INFINITY);
            }
            boundary = BoundaryCost(next);
        }
        let mut forward = Forward::new(self, sink)?;
        let mut gear = INITIAL_GEAR;
        for (a, b) in blocks(steps, block) {
            let t = Instant::now();
            fill_block(self, &mut builder, cycle, (a, b), &mut stages)?;
            tables_s += t.elapsed().as_secs_f64();
            for (k, stage) in (a..b).zip(&stages) {
                let c = policy
                    .get(k * GEARS + gear)
                    .ok_or_else(|| EmsError::NoTrajectory {
                        strategy: "dp",
                        reason: format!("no feasible control at step {k} in gear {gear}"),
                    })?;
                forward.add(stage, layout, weights, c)?;
                gear = layout.gear_index(c);
            }
        }
        Ok(forward.finish(
            self,
            cycle,
            weights,
            StrategyKind::Dp,
            (started, tables_s),
            evaluations,
        ))
    }

    /// MPC over `cycle` with the stage tables streamed: the numbers of [`Ems::mpc`] on
    /// [`Ems::stage_tables`], holding the tables of one block and its horizon.
    pub(crate) fn mpc_streaming(
        &self,
        cycle: &DriveCycle,
        weights: &Weights,
        options: &MpcOptions,
        sink: Option<StepSink<'_>>,
    ) -> Result<EmsResult, EmsError> {
        let started = Instant::now();
        let steps = cycle.step_count();
        let mut controller = Speed4eController::new(self, weights, options, cycle.step_s())?;
        controller.start(Some(steps.max(1)))?;
        let mut builder = self.builder()?;
        let layout = builder.layout();
        let m_p = options.prediction_horizon;
        // The window: the block's stages and, for an oracle, the horizon after it.
        let mut window: Vec<Stage> = Vec::new();
        let mut built = (0usize, 0usize);
        let mut forward = Forward::new(self, sink)?;
        let mut solve_times = Vec::with_capacity(steps);
        let (mut evaluations, mut fallbacks, mut tables_s) = (0u64, 0usize, 0.0);
        for (a, b) in blocks(steps, self.settings().streaming_block_steps) {
            let end = (b + m_p).min(steps);
            let t = Instant::now();
            // Keep the stages already built for this window, build the rest.
            let keep = built.1.saturating_sub(a).min(end - a);
            if keep > 0 {
                window.rotate_left(a - built.0);
            }
            if window.len() < end - a {
                window.resize_with(end - a, Stage::default);
            }
            for k in a + keep..end {
                if let Err(e) = fill_step(self, &mut builder, cycle, k, &mut window[k - a]) {
                    return Err(first_error(self, cycle, e));
                }
            }
            built = (a, end);
            tables_s += t.elapsed().as_secs_f64();
            for j in a..b {
                let stage = &window[j - a];
                let command =
                    controller.decide(stage, window.get(j - a..end - a).unwrap_or(&[]))?;
                evaluations += command.evaluations;
                if command.fallback().is_some() {
                    fallbacks += 1;
                }
                if command.horizon > 0 {
                    solve_times.push(command.solve_s);
                }
                forward.add(stage, layout, weights, command.control)?;
            }
        }
        let mut result = forward.finish(
            self,
            cycle,
            weights,
            StrategyKind::Mpc,
            (started, tables_s),
            evaluations + controller.predicted_operating_points(),
        );
        result.fallbacks = fallbacks;
        result.solve_times = Some(SolveTimes::of(&mut solve_times));
        Ok(result)
    }
}
