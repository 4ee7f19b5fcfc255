//! The receding-horizon strategy: the stepwise DP model inside `lifedrive-mpc`, stepped by
//! [`Speed4eController`] over the recorded stage tables ([`Ems::mpc`]).

use std::time::Instant;

use crate::EmsError;
use crate::controller::Speed4eController;
use crate::ems::Ems;
use crate::result::{EmsResult, SolveTimes, StrategyKind};
use crate::settings::{MpcOptions, Weights};
use crate::tables::StageTables;

impl Ems {
    /// Receding horizon with DP inside (see [`MpcOptions`]).
    ///
    /// # Errors
    /// [`EmsError::Setting`] / [`EmsError::Mpc`] for bad options, [`EmsError::MpcStopped`] if
    /// the run ends early.
    pub fn mpc(
        &self,
        tables: &StageTables,
        weights: &Weights,
        options: &MpcOptions,
    ) -> Result<EmsResult, EmsError> {
        crate::mpc::run(self, tables, weights, options)
    }
}

/// Runs the receding-horizon strategy: the recorded cycle replayed through a
/// [`Speed4eController`], step by step (an oracle predictor reads the true stages ahead).
pub(crate) fn run(
    ems: &Ems,
    tables: &StageTables,
    weights: &Weights,
    options: &MpcOptions,
) -> Result<EmsResult, EmsError> {
    let started = Instant::now();
    // A horizon longer than the cycle gives the same controls as one as long as the cycle
    // (checked first, so that the options' errors are those the caller wrote).
    options.validate()?;
    let options = &options.clamped(tables.len());
    let mut controller = Speed4eController::new(ems, weights, options, tables.step_s())?;
    let stages = tables.stages();
    controller.start(Some(stages.len()))?;
    let mut controls = Vec::with_capacity(stages.len());
    let mut solve_times = Vec::with_capacity(stages.len());
    let (mut evaluations, mut fallbacks) = (0, 0);
    for (j, stage) in stages.iter().enumerate() {
        let command = controller.decide(stage, stages.get(j..).unwrap_or_default())?;
        controls.push(command.control);
        evaluations += command.evaluations;
        if command.fallback().is_some() {
            fallbacks += 1;
        }
        if command.horizon > 0 {
            solve_times.push(command.solve_s);
        }
    }
    let runtime_s = started.elapsed().as_secs_f64();
    let mut result = ems.evaluate(
        tables,
        &controls,
        weights,
        StrategyKind::Mpc,
        runtime_s,
        evaluations + controller.predicted_operating_points(),
    )?;
    result.fallbacks = fallbacks;
    result.solve_times = Some(SolveTimes::of(&mut solve_times));
    Ok(result)
}

/// Bytes a controller with horizon `m_p` holds: the predicted stages' tables and the horizon
/// solver (stored cost-to-go and policy of every stage of the horizon).
pub(crate) fn controller_bytes(layout: crate::ControlLayout, m_p: usize) -> u64 {
    let solver = crate::model::stepwise_problem(layout, lifedrive_dp::Storage::Full, Some(1))
        .map_or(u64::MAX, |p| p.memory_estimate(m_p).total_bytes);
    (m_p as u64)
        .saturating_mul(crate::memory::stage_bytes(layout))
        .saturating_add(solver)
}
