//! The single-motor baseline: EM2 always in neutral.

use std::time::Instant;

use crate::ems::Ems;
use crate::result::{EmsResult, StrategyKind};
use crate::settings::Weights;
use crate::tables::{StageTables, available_torque_nm};
use crate::{EmsError, Shortfall};

impl Ems {
    /// EM2 always in neutral: EM1 alone closes the balance at every step.
    ///
    /// # Errors
    /// [`EmsError::Unfollowable`] at the first step EM1 alone cannot drive, with its shortfall.
    pub fn em1_only(&self, tables: &StageTables, weights: &Weights) -> Result<EmsResult, EmsError> {
        weights.validate()?;
        let started = Instant::now();
        for stage in &tables.stages {
            let neutral = stage.entries.first().copied().unwrap_or_default();
            if !neutral.is_feasible() && neutral.over_limits != 0 {
                // Neutral follows the request but passes a static limit.
                let (_, shortfall) = crate::tables::overload(
                    [self.sun.pitting_step(), self.pinion.pitting_step()],
                    [
                        self.sun.bending().map(|b| b.step()),
                        self.pinion.bending().map(|b| b.step()),
                    ],
                    neutral.em1_torque_nm,
                    0.0,
                );
                return Err(EmsError::Unfollowable {
                    step: stage.step,
                    time_s: stage.time_s,
                    dt_s: stage.dt_s,
                    shortfall,
                });
            }
            if !neutral.is_feasible() {
                let slice = self.powertrain.at_wheel_speed(stage.request.speed_rad_s)?;
                let available_nm =
                    available_torque_nm(&self.powertrain, &slice, stage.request.speed_rad_s, false);
                return Err(EmsError::Unfollowable {
                    step: stage.step,
                    time_s: stage.time_s,
                    dt_s: stage.dt_s,
                    shortfall: Shortfall::Torque {
                        required_nm: stage.request.torque_nm,
                        available_nm,
                        shortfall_nm: stage.request.torque_nm - available_nm,
                    },
                });
            }
        }
        let controls = vec![0usize; tables.len()];
        let runtime_s = started.elapsed().as_secs_f64();
        self.evaluate(
            tables,
            &controls,
            weights,
            StrategyKind::Em1Only,
            runtime_s,
            tables.len() as u64,
        )
    }
}
