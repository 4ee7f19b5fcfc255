//! DP with the accumulated damage difference as a continuous state and a terminal cost.

use std::time::Instant;

use lifedrive_dp::{ForwardMode, Problem, Solver, Status, Storage};

use crate::EmsError;
use crate::ems::{Ems, INITIAL_GEAR};
use crate::model::{Accumulated, control_axis, dp_settings, gear_axis};
use crate::result::{EmsResult, StrategyKind};
use crate::settings::{AccumulatedSettings, Weights};
use crate::tables::StageTables;

impl Ems {
    /// DP over the whole cycle with the accumulated damage difference as a continuous state and
    /// the terminal cost `beta Delta_N^2` (see [`AccumulatedSettings`]).
    ///
    /// # Errors
    /// [`EmsError::Setting`] for bad settings, [`EmsError::Dp`] from the engine,
    /// [`EmsError::NoTrajectory`] if the forward pass fails.
    pub fn dp_accumulated(
        &self,
        tables: &StageTables,
        weights: &Weights,
        settings: &AccumulatedSettings,
    ) -> Result<EmsResult, EmsError> {
        weights.validate()?;
        settings.validate()?;
        let started = Instant::now();
        // The band: the imbalance of the energy optimum, widened by the band factor.
        let reference = self.dp(
            tables,
            &Weights {
                beta: 0.0,
                ..*weights
            },
        )?;
        let mut delta: f64 = 0.0;
        let mut widest: f64 = 0.0;
        for (s, stage) in reference.steps.iter().zip(&tables.stages) {
            if let Some(e) = stage.entries.get(s.control) {
                delta += e.difference(settings.measure);
            }
            widest = widest.max(delta.abs());
        }
        let scale = settings.band_factor * widest.max(f64::MIN_POSITIVE);
        let layout = tables.layout;
        let problem = Problem::new(
            vec![
                gear_axis()?,
                lifedrive_dp::Axis::uniform("delta", -1.0, 1.0, settings.grid_points)?,
            ],
            vec![control_axis(layout)?],
        )?
        .with_settings(dp_settings(Storage::Full, self.settings.threads))?;
        let model = Accumulated {
            shift: weights.shift,
            layout,
            inverse_scale: 1.0 / scale,
            measure: settings.measure,
        };
        let mut solver = Solver::<Accumulated>::new(problem, tables.len())?;
        let beta = weights.beta;
        let terminal = move |x: &[f64]| {
            let d = x[1] * scale;
            beta * d * d
        };
        let mut solution = solver.solve(&model, &tables.stages, &terminal)?;
        let evaluations = solution.report().evaluations;
        let traj = solution.simulate(&[INITIAL_GEAR, 0.0], ForwardMode::ValueBased)?;
        if traj.status() != Status::Solved {
            return Err(EmsError::NoTrajectory {
                strategy: "dp_accumulated",
                reason: format!("{:?}", traj.status()),
            });
        }
        let controls: Vec<usize> = (0..traj.stages())
            .map(|k| traj.control_index(k).unwrap_or(0))
            .collect();
        let runtime_s = started.elapsed().as_secs_f64();
        self.evaluate(
            tables,
            &controls,
            weights,
            StrategyKind::DpAccumulated,
            runtime_s,
            evaluations + reference.evaluations,
        )
    }
}
