//! The offline optimum: DP over the whole cycle with the stepwise cost (eqs. 11-16). Every
//! whole-cycle DP of the stepwise problem in this crate runs through [`DpSweep`] (one reusable
//! workspace): [`Ems::dp`], [`Ems::dp_sweep`] and the calibration's runs (the MPC's horizon DPs
//! run inside `lifedrive-mpc`).

use std::time::Instant;

use lifedrive_dp::{ForwardMode, NoTerminalCost, Solver, Status, Storage};

use crate::EmsError;
use crate::ems::{Ems, INITIAL_GEAR};
use crate::evaluate::ControlSequence;
use crate::model::{Stepwise, stepwise_problem};
use crate::parallel::chunked;
use crate::result::{EmsResult, StrategyKind};
use crate::settings::{EmsSettings, Weights};
use crate::tables::StageTables;

impl Ems {
    /// DP over the whole cycle with the stepwise cost `P_batt dt + beta (dD_sun - dD_pinion)^2`
    /// plus the shift cost; state: the engaged ST2 position, starting in neutral.
    ///
    /// # Errors
    /// [`EmsError::Setting`] for bad weights, [`EmsError::Dp`] from the engine.
    pub fn dp(&self, tables: &StageTables, weights: &Weights) -> Result<EmsResult, EmsError> {
        let mut sweep = DpSweep::with_threads(tables, self.settings.threads)?;
        sweep.solve(self, weights)
    }

    /// DP for every `beta` in `betas` (with the shift cost of `weights`) on the same tables and
    /// one reused solver workspace.
    ///
    /// # Errors
    /// As [`Ems::dp`].
    pub fn dp_sweep(
        &self,
        tables: &StageTables,
        betas: &[f64],
        weights: &Weights,
    ) -> Result<Vec<EmsResult>, EmsError> {
        // The weights are independent problems on the same tables: contiguous chunks of them
        // on the settings' threads, each chunk solved on its own serial workspace (a stepwise
        // DP stage is too small for the engine's parallel path) and evaluated, results in
        // input order.
        let chunks = chunked(
            betas.len(),
            self.settings.resolved_threads(),
            MIN_BETAS_PER_THREAD,
            |range| -> Result<Vec<EmsResult>, EmsError> {
                let serial = if range.len() == betas.len() {
                    self.settings.threads
                } else {
                    Some(1)
                };
                let mut sweep = DpSweep::with_threads(tables, serial)?;
                let solved = betas[range]
                    .iter()
                    .map(|&beta| {
                        let w = Weights { beta, ..*weights };
                        let started = Instant::now();
                        let (controls, evaluations) = sweep.controls(&w)?;
                        Ok((controls, w, started.elapsed().as_secs_f64(), evaluations))
                    })
                    .collect::<Result<Vec<_>, EmsError>>()?;
                let runs: Vec<ControlSequence<'_>> = solved
                    .iter()
                    .map(|(controls, w, runtime_s, evaluations)| ControlSequence {
                        controls,
                        weights: *w,
                        strategy: StrategyKind::Dp,
                        runtime_s: *runtime_s,
                        evaluations: *evaluations,
                    })
                    .collect();
                self.evaluate_runs(tables, &runs)
            },
        );
        let mut results = Vec::with_capacity(betas.len());
        for chunk in chunks {
            results.extend(chunk?);
        }
        Ok(results)
    }
}

/// Fewer weights than this per thread are solved on one thread (one WLTC solve takes about
/// 10 ms, far more than starting a thread).
const MIN_BETAS_PER_THREAD: usize = 1;

/// A reusable DP workspace over one set of stage tables (a beta sweep allocates it once).
pub struct DpSweep<'t> {
    tables: &'t StageTables,
    solver: Solver<Stepwise>,
    threads: usize,
}

impl std::fmt::Debug for DpSweep<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DpSweep")
            .field("stages", &self.tables.len())
            .finish_non_exhaustive()
    }
}

impl<'t> DpSweep<'t> {
    /// A workspace for `tables` on the ambient thread pool (as [`EmsSettings::threads`] `None`).
    ///
    /// # Errors
    /// [`EmsError::Dp`] if the engine refuses the problem.
    pub fn new(tables: &'t StageTables) -> Result<Self, EmsError> {
        Self::with_threads(tables, None)
    }

    /// A workspace for `tables` whose solves run on `threads` threads (`None`: the ambient
    /// pool; see [`EmsSettings::threads`]).
    ///
    /// # Errors
    /// [`EmsError::Setting`] for `Some(0)`, [`EmsError::Dp`] if the engine refuses the problem
    /// or cannot build the pool.
    pub fn with_threads(tables: &'t StageTables, threads: Option<usize>) -> Result<Self, EmsError> {
        let settings = EmsSettings {
            threads,
            ..EmsSettings::default()
        };
        settings.validate()?;
        let problem = stepwise_problem(tables.layout, Storage::PolicyOnly, threads)?;
        Ok(Self {
            tables,
            solver: Solver::new(problem, tables.len().max(1))?,
            threads: settings.resolved_threads(),
        })
    }

    /// The thread count this workspace's solves run with.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// The optimal controls (one table index per step) for `weights`, and the engine's
    /// `(state, control)` evaluations.
    ///
    /// # Errors
    /// [`EmsError::Setting`] for bad weights, [`EmsError::Dp`] from the engine,
    /// [`EmsError::NoTrajectory`] if the forward pass fails.
    pub fn controls(&mut self, weights: &Weights) -> Result<(Vec<usize>, u64), EmsError> {
        weights.validate()?;
        let model = Stepwise {
            beta: weights.beta,
            shift: weights.shift,
            layout: self.tables.layout,
        };
        let mut solution = self
            .solver
            .solve(&model, &self.tables.stages, &NoTerminalCost)?;
        let evaluations = solution.report().evaluations;
        // The state is categorical, so the stored policy is exact: the policy-based pass reads
        // the control the backward pass chose at the very state reached.
        let traj = solution.simulate(&[INITIAL_GEAR], ForwardMode::PolicyBased)?;
        if traj.status() != Status::Solved {
            return Err(EmsError::NoTrajectory {
                strategy: "dp",
                reason: format!("{:?}", traj.status()),
            });
        }
        let controls = (0..traj.stages())
            .map(|k| traj.control_index(k).unwrap_or(0))
            .collect();
        Ok((controls, evaluations))
    }

    /// The DP result for `weights`.
    ///
    /// # Errors
    /// As [`DpSweep::controls`].
    pub fn solve(&mut self, ems: &Ems, weights: &Weights) -> Result<EmsResult, EmsError> {
        let started = Instant::now();
        let (controls, evaluations) = self.controls(weights)?;
        let runtime_s = started.elapsed().as_secs_f64();
        let mut result = ems.evaluate(
            self.tables,
            &controls,
            weights,
            StrategyKind::Dp,
            runtime_s,
            evaluations,
        )?;
        result.threads = self.threads;
        Ok(result)
    }
}
