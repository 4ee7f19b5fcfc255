//! The greedy baseline: the instantaneous optimum of the stage cost, no look-ahead.

use std::time::Instant;

use crate::EmsError;
use crate::ems::Ems;
use crate::result::{EmsResult, StrategyKind};
use crate::settings::Weights;
use crate::tables::StageTables;

impl Ems {
    /// The instantaneous optimum of the stepwise stage cost including the shift cost from the
    /// position engaged in the previous step (no look-ahead); ties go to the lowest control
    /// index, as in the DP engine.
    ///
    /// # Errors
    /// [`EmsError::Setting`] for bad weights.
    pub fn greedy(&self, tables: &StageTables, weights: &Weights) -> Result<EmsResult, EmsError> {
        weights.validate()?;
        let started = Instant::now();
        let layout = tables.layout;
        let mut controls = Vec::with_capacity(tables.len());
        let mut gear = 0usize;
        let mut evaluations = 0u64;
        for stage in &tables.stages {
            let mut best = f64::INFINITY;
            let mut arg = 0usize;
            for (c, e) in stage.entries.iter().enumerate() {
                if !e.pareto {
                    continue;
                }
                evaluations += 1;
                let g = layout.gear_index(c);
                let stage_cost = e.energy_j + weights.beta * e.fatigue_sq;
                let shift = weights.shift.cost_j(
                    g == gear,
                    stage.em2_kinetic_j[gear],
                    stage.em2_kinetic_j[g],
                );
                let cost = stage_cost + shift;
                if cost < best {
                    best = cost;
                    arg = c;
                }
            }
            controls.push(arg);
            gear = layout.gear_index(arg);
        }
        let runtime_s = started.elapsed().as_secs_f64();
        self.evaluate(
            tables,
            &controls,
            weights,
            StrategyKind::Greedy,
            runtime_s,
            evaluations,
        )
    }
}
