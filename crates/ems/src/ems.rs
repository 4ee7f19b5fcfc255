//! The problem instance: powertrain, the two gear parts, settings; tables and strategies.

use std::path::Path;
use std::time::Instant;

use lifedrive_dp::{ForwardMode, NoTerminalCost, Problem, Solver, Status, Storage};
use lifedrive_fatigue::{FailureMode, GearPart, StepDamage};
use lifedrive_load::LoadOptions;
use lifedrive_powertrain::{DriveCycle, Speed4e, WheelRequest};

use crate::memory::{MemoryPlan, TableStorage};
use crate::model::{Accumulated, Stepwise, control_axis, dp_settings, gear_axis, stepwise_problem};
use crate::result::{EmsResult, FlankDamages, ModeResult, PartResult, StepRecord, StrategyKind};
use crate::settings::{AccumulatedSettings, EmsSettings, FlankAccounting, MpcOptions, Weights};
use crate::tables::{ControlLayout, Stage, StageBuilder, StageTables, available_torque_nm};
use crate::{EmsError, Shortfall};

/// A strategy, for [`Ems::run`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Strategy {
    /// DP over the whole cycle with the stepwise fatigue cost (eqs. 11-16).
    Dp,
    /// DP over the whole cycle with the accumulated damage difference as a state.
    DpAccumulated(AccumulatedSettings),
    /// Receding horizon with DP inside.
    Mpc(MpcOptions),
    /// The instantaneous optimum of the same stage cost (shift cost included).
    Greedy,
    /// EM2 always in neutral.
    Em1Only,
}

/// The fatigue-aware energy management problem of the Speed4E vehicle.
///
/// Holds the powertrain, the two gear parts of eq. (14) (the sun of ST1's first stage and the
/// pinion of ST2's first stage) and the discretisation. [`Ems::stage_tables`] computes
/// everything that depends only on (stage, control) once; every strategy then runs on the
/// tables with its own [`Weights`].
#[derive(Debug, Clone)]
pub struct Ems {
    powertrain: Speed4e,
    sun: GearPart,
    pinion: GearPart,
    settings: EmsSettings,
}

/// The initial state of every run: ST2 in neutral (EM2 decoupled at the start of a cycle).
const INITIAL_GEAR: f64 = 0.0;

impl Ems {
    /// The problem for a powertrain, the ST1 sun and the ST2 pinion.
    ///
    /// # Errors
    /// [`EmsError::Setting`] for bad settings.
    pub fn new(
        powertrain: Speed4e,
        sun: GearPart,
        pinion: GearPart,
        settings: EmsSettings,
    ) -> Result<Self, EmsError> {
        settings.validate()?;
        let options = settings.conventions.curve_options();
        Ok(Self {
            powertrain,
            sun: sun.with_curve_options(options)?,
            pinion: pinion.with_curve_options(options)?,
            settings,
        })
    }

    /// Loads the powertrain (`vehicle.ron`, `em1.ron`, `em2.ron`, `st1.ron`, `st2.ron`) and the
    /// parts (`st1_sun.ron`, `st2_pinion.ron`) from a directory such as `maps/speed4e`.
    ///
    /// # Errors
    /// [`EmsError::Powertrain`] or [`EmsError::PartFile`] naming the file.
    pub fn from_dir(dir: impl AsRef<Path>, settings: EmsSettings) -> Result<Self, EmsError> {
        Self::from_dir_with(dir, settings, LoadOptions::default()).map(|(ems, _)| ems)
    }

    /// As [`Ems::from_dir`], with load options; returns the warnings of every file
    /// (implausible values under [`lifedrive_load::Plausibility::Warn`]).
    ///
    /// # Errors
    /// As [`Ems::from_dir`].
    pub fn from_dir_with(
        dir: impl AsRef<Path>,
        settings: EmsSettings,
        options: LoadOptions,
    ) -> Result<(Self, Vec<EmsError>), EmsError> {
        let dir = dir.as_ref();
        let (powertrain, warnings) = Speed4e::from_dir_with(dir, options)?;
        let mut warnings: Vec<EmsError> = warnings.into_iter().map(EmsError::from).collect();
        let mut part = |name: &str| {
            let path = dir.join(name);
            match GearPart::load_ron_with(&path, options) {
                Ok((part, w)) => {
                    warnings.extend(w.into_iter().map(|source| EmsError::PartFile {
                        path: path.clone(),
                        source,
                    }));
                    Ok(part)
                }
                Err(source) => Err(EmsError::PartFile { path, source }),
            }
        };
        let (sun, pinion) = (part("st1_sun.ron")?, part("st2_pinion.ron")?);
        Ok((Self::new(powertrain, sun, pinion, settings)?, warnings))
    }

    /// The powertrain.
    pub fn powertrain(&self) -> &Speed4e {
        &self.powertrain
    }

    /// The ST1 sun (first part of eq. (14)), with the settings' Miner variant and static
    /// convention.
    pub fn sun(&self) -> &GearPart {
        &self.sun
    }

    /// The ST2 pinion (second part of eq. (14)), with the settings' Miner variant and static
    /// convention.
    pub fn pinion(&self) -> &GearPart {
        &self.pinion
    }

    /// The settings.
    pub fn settings(&self) -> &EmsSettings {
        &self.settings
    }

    /// The same problem with another powertrain (a calibrated vehicle mass, say).
    pub fn with_powertrain(&self, powertrain: Speed4e) -> Self {
        Self {
            powertrain,
            ..self.clone()
        }
    }

    /// The same problem with other parts (calibrated face widths, say), given the settings'
    /// Miner variant and static convention.
    ///
    /// # Errors
    /// [`EmsError::Fatigue`] if a part rejects the conventions.
    pub fn with_parts(&self, sun: GearPart, pinion: GearPart) -> Result<Self, EmsError> {
        Self::new(self.powertrain.clone(), sun, pinion, self.settings.clone())
    }

    /// The same problem with other settings.
    ///
    /// # Errors
    /// [`EmsError::Setting`] for bad settings.
    pub fn with_settings(&self, settings: EmsSettings) -> Result<Self, EmsError> {
        Self::new(
            self.powertrain.clone(),
            self.sun.clone(),
            self.pinion.clone(),
            settings,
        )
    }

    pub(crate) fn builder(&self) -> Result<StageBuilder<'_>, EmsError> {
        StageBuilder::new(&self.powertrain, &self.sun, &self.pinion, &self.settings)
    }

    /// The control layout of this problem's tables.
    ///
    /// # Errors
    /// As [`Speed4e::at_wheel_speed`] (never for a validated powertrain).
    pub fn layout(&self) -> Result<ControlLayout, EmsError> {
        Ok(self.builder()?.layout())
    }

    /// The stage tables of a cycle: the road load of every step (eqs. 1-2), then for every
    /// control its operating point (eqs. 3-4, 10), battery energy and both damage increments,
    /// with one per-speed slice of the maps per stage.
    ///
    /// # Errors
    /// [`EmsError::Unfollowable`] naming the first step no control can follow and what is
    /// missing; [`EmsError::Powertrain`] from the road load.
    pub fn stage_tables(&self, cycle: &DriveCycle) -> Result<StageTables, EmsError> {
        let started = Instant::now();
        let load = self.powertrain.vehicle().road_load(cycle)?;
        let mut builder = self.builder()?;
        let mut stages = Vec::with_capacity(load.requests().len());
        for ((k, request), step) in load.requests().iter().enumerate().zip(cycle.steps()) {
            let mut stage = Stage {
                step: k,
                time_s: cycle.time_s().get(k).copied().unwrap_or(0.0),
                speed_m_s: step.speed_m_s,
                grade: step.grade,
                ..Stage::default()
            };
            if let Some(shortfall) = builder.fill(request, step.duration_s, &mut stage)? {
                return Err(EmsError::Unfollowable {
                    step: k,
                    time_s: stage.time_s,
                    dt_s: step.duration_s,
                    shortfall,
                });
            }
            stages.push(stage);
        }
        Ok(StageTables {
            cycle_name: cycle.name().to_owned(),
            distance_m: cycle.distance_m(),
            step_s: cycle.step_s(),
            layout: builder.layout(),
            stages,
            build_s: started.elapsed().as_secs_f64(),
            operating_points: builder.operating_points,
        })
    }

    /// What a strategy over `cycle` would hold with the stage tables kept and streamed, and the
    /// storage it gets under the settings' budget and choice ([`EmsSettings::memory_budget_bytes`],
    /// [`EmsSettings::storage`]). Only [`Strategy::Dp`] and [`Strategy::Mpc`] can stream; the
    /// others need the tables.
    ///
    /// # Errors
    /// [`EmsError::MemoryBudget`] if no storage fits, naming the estimate and the budget;
    /// [`EmsError::Setting`] for bad MPC options.
    pub fn memory_plan(
        &self,
        cycle: &DriveCycle,
        strategy: &Strategy,
    ) -> Result<MemoryPlan, EmsError> {
        let layout = self.layout()?;
        let steps = cycle.step_count();
        let held = crate::memory::cycle_bytes(steps);
        let block = self.settings.streaming_block_steps;
        let tables = self.tables_bytes(layout, steps, 1)?;
        let (tables, streaming, what) = match strategy {
            Strategy::Mpc(o) => {
                let m_p = o.prediction_horizon.min(steps.max(1));
                (
                    tables + crate::mpc::controller_bytes(layout, m_p) + steps as u64 * 8,
                    held + crate::streaming::mpc_bytes(layout, steps, block, m_p),
                    format!("mpc (m_p = {}) on {steps} steps", o.prediction_horizon),
                )
            }
            Strategy::Dp => (
                tables,
                held + crate::streaming::dp_bytes(layout, steps, block),
                format!("dp on {steps} steps"),
            ),
            _ => return self.tables_plan(cycle, 1),
        };
        crate::memory::choose(
            &what,
            self.settings.storage,
            tables,
            streaming,
            self.settings.resolved_memory_budget(),
        )
    }

    /// What the stage tables of `cycle` and `runs` DP results with their per-step records
    /// would hold: the plan of a study that shares one set of tables (a beta sweep).
    ///
    /// # Errors
    /// [`EmsError::MemoryBudget`] if that is above the budget, or streaming is forced.
    pub fn tables_plan(&self, cycle: &DriveCycle, runs: usize) -> Result<MemoryPlan, EmsError> {
        let steps = cycle.step_count();
        let tables = self.tables_bytes(self.layout()?, steps, runs)?;
        let choice = match self.settings.storage {
            crate::StorageChoice::Streaming => crate::StorageChoice::Streaming,
            _ => crate::StorageChoice::Tables,
        };
        crate::memory::choose(
            &format!("stage tables for {runs} results on {steps} steps"),
            choice,
            tables,
            u64::MAX,
            self.settings.resolved_memory_budget(),
        )
    }

    /// Bytes of the tables of `steps` stages, a DP solver over them and `runs` results.
    fn tables_bytes(
        &self,
        layout: ControlLayout,
        steps: usize,
        runs: usize,
    ) -> Result<u64, EmsError> {
        let solver = stepwise_problem(layout, Storage::PolicyOnly, Some(1))?
            .memory_estimate(steps.max(1))
            .total_bytes;
        // Per result: its records, its controls and the engine's trajectory.
        let per_run = crate::memory::RECORD_BYTES + 8 + 64;
        let per_step = crate::memory::stage_bytes(layout) + runs as u64 * per_run;
        Ok(crate::memory::cycle_bytes(steps)
            .saturating_add((steps as u64).saturating_mul(per_step))
            .saturating_add(solver))
    }

    /// Runs [`Strategy::Dp`] or [`Strategy::Mpc`] (the others: any strategy) over `cycle` in the
    /// storage [`Ems::memory_plan`] chooses, refusing before it starts if none fits. With the
    /// tables kept this is [`Ems::stage_tables`] then [`Ems::run`]; streamed, the same numbers
    /// in bounded memory, and the result keeps no per-step records
    /// ([`EmsResult::storage`] says which). `sink`, if given, receives every step's record in
    /// order, in both storages.
    ///
    /// # Errors
    /// [`EmsError::MemoryBudget`] as [`Ems::memory_plan`]; those of [`Ems::stage_tables`] (the
    /// same error, naming the same step, in both storages) and of the strategy.
    pub fn run_cycle(
        &self,
        cycle: &DriveCycle,
        weights: &Weights,
        strategy: &Strategy,
        mut sink: Option<crate::StepSink<'_>>,
    ) -> Result<EmsResult, EmsError> {
        weights.validate()?;
        if let Strategy::Mpc(o) = strategy {
            o.validate()?;
        }
        let plan = self.memory_plan(cycle, strategy)?;
        match (plan.storage, strategy) {
            (TableStorage::Streaming, Strategy::Dp) => self.dp_streaming(cycle, weights, sink),
            (TableStorage::Streaming, Strategy::Mpc(o)) => {
                self.mpc_streaming(cycle, weights, &o.clamped(cycle.step_count()), sink)
            }
            _ => {
                let tables = self.stage_tables(cycle)?;
                let result = self.run(&tables, weights, strategy)?;
                if let Some(sink) = sink.as_mut() {
                    for record in &result.steps {
                        sink(record)?;
                    }
                }
                Ok(result)
            }
        }
    }

    /// Runs a strategy.
    ///
    /// # Errors
    /// As the strategy's own method.
    pub fn run(
        &self,
        tables: &StageTables,
        weights: &Weights,
        strategy: &Strategy,
    ) -> Result<EmsResult, EmsError> {
        match strategy {
            Strategy::Dp => self.dp(tables, weights),
            Strategy::DpAccumulated(s) => self.dp_accumulated(tables, weights, s),
            Strategy::Mpc(o) => self.mpc(tables, weights, o),
            Strategy::Greedy => self.greedy(tables, weights),
            Strategy::Em1Only => self.em1_only(tables, weights),
        }
    }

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
        let mut sweep = DpSweep::with_threads(tables, self.settings.threads)?;
        let mut solved = Vec::with_capacity(betas.len());
        for &beta in betas {
            let w = Weights { beta, ..*weights };
            let started = Instant::now();
            let (controls, evaluations) = sweep.controls(&w)?;
            solved.push((controls, w, started.elapsed().as_secs_f64(), evaluations));
        }
        let runs: Vec<Run<'_>> = solved
            .iter()
            .map(|(controls, w, runtime_s, evaluations)| Run {
                controls,
                weights: *w,
                strategy: StrategyKind::Dp,
                runtime_s: *runtime_s,
                evaluations: *evaluations,
            })
            .collect();
        self.evaluate_runs(tables, &runs)
    }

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

    /// The result of applying `controls` (one table index per step, starting in neutral): the
    /// whole trajectory recomputed from the powertrain, energies, damages, lives.
    ///
    /// # Errors
    /// [`EmsError::Setting`] for a wrong number of controls, an index out of the table or an
    /// infeasible control (naming the step).
    pub fn evaluate(
        &self,
        tables: &StageTables,
        controls: &[usize],
        weights: &Weights,
        strategy: StrategyKind,
        runtime_s: f64,
        evaluations: u64,
    ) -> Result<EmsResult, EmsError> {
        let run = Run {
            controls,
            weights: *weights,
            strategy,
            runtime_s,
            evaluations,
        };
        let mut out = self.evaluate_runs(tables, std::slice::from_ref(&run))?;
        out.pop().ok_or(EmsError::NoTrajectory {
            strategy: strategy.name(),
            reason: "nothing evaluated".to_owned(),
        })
    }

    /// [`Ems::evaluate`] for several control sequences at once, resolving the maps once per
    /// stage for all of them.
    pub(crate) fn evaluate_runs(
        &self,
        tables: &StageTables,
        runs: &[Run<'_>],
    ) -> Result<Vec<EmsResult>, EmsError> {
        for run in runs {
            run.weights.validate()?;
            if run.controls.len() != tables.len() {
                return Err(crate::error::setting(
                    "controls",
                    format!("{} values", run.controls.len()),
                    format!("one control per step: {}", tables.len()),
                ));
            }
        }
        let mut eval = Evaluation::new(self)?;
        let mut acc: Vec<Accumulator> = runs
            .iter()
            .map(|_| Accumulator::new(self, tables.len()))
            .collect();
        for (k, stage) in tables.stages.iter().enumerate() {
            eval.at_stage(stage)?;
            for (run, a) in runs.iter().zip(acc.iter_mut()) {
                let record = eval.add(stage, tables.layout, &run.weights, run.controls[k], a)?;
                a.steps.push(record);
            }
        }
        let info = CycleInfo::of(tables);
        Ok(runs
            .iter()
            .zip(acc)
            .map(|(run, a)| a.finish(self, &info, run))
            .collect())
    }
}

/// What an evaluation pass resolves once: the per-speed slice of the maps and the parts' steps.
pub(crate) struct Evaluation<'e> {
    slice: lifedrive_powertrain::Speed4eAtSpeed<'e>,
    sun: &'e StepDamage,
    pinion: &'e StepDamage,
    sun_root: Option<&'e StepDamage>,
    pinion_root: Option<&'e StepDamage>,
}

impl<'e> Evaluation<'e> {
    pub(crate) fn new(ems: &'e Ems) -> Result<Self, EmsError> {
        Ok(Self {
            slice: ems.powertrain.at_wheel_speed(0.0)?,
            sun: ems.sun.pitting_step(),
            pinion: ems.pinion.pitting_step(),
            sun_root: ems.sun.bending().map(|b| b.step()),
            pinion_root: ems.pinion.bending().map(|b| b.step()),
        })
    }

    /// Resolves the maps at the stage's wheel speed (only if it moved).
    pub(crate) fn at_stage(&mut self, stage: &Stage) -> Result<(), EmsError> {
        let w = stage.request.speed_rad_s;
        if self.slice.wheel_speed_rad_s().to_bits() != w.to_bits() {
            self.slice.set_wheel_speed(w)?;
        }
        Ok(())
    }

    /// Applies control `c` at `stage` (resolved by [`Evaluation::at_stage`]) to the sums `a`;
    /// returns the step's record.
    pub(crate) fn add(
        &mut self,
        stage: &Stage,
        layout: ControlLayout,
        weights: &Weights,
        c: usize,
        a: &mut Accumulator,
    ) -> Result<StepRecord, EmsError> {
        let Self {
            slice,
            sun,
            pinion,
            sun_root,
            pinion_root,
        } = self;
        let (sun, pinion, sun_root, pinion_root) = (*sun, *pinion, *sun_root, *pinion_root);
        let request: &WheelRequest = &stage.request;
        let bad = |why: &str| {
            crate::error::setting(
                format!("controls[{}]", stage.step),
                c,
                format!("a feasible control of the step's table: {why}"),
            )
        };
        let entry = stage
            .entries
            .get(c)
            .ok_or_else(|| bad("index out of the table"))?;
        if !entry.is_feasible() {
            return Err(bad("this one is infeasible"));
        }
        let g = layout.gear_index(c);
        let p = slice
            .operating_point(request.torque_nm, entry.em1_torque_nm, layout.gear(c))
            .map_err(|e| bad(&e.to_string()))?;
        let shift_j = weights.shift.cost_j(
            g == a.gear,
            stage.em2_kinetic_j[a.gear],
            stage.em2_kinetic_j[g],
        );
        if g != a.gear {
            a.shift_count += 1;
        }
        a.gear = g;
        let dt = stage.dt_s;
        let (t1, w1) = (p.em1.torque_nm, p.em1.speed_rad_s);
        let (t2, w2) = (p.em2.torque_nm, p.em2.speed_rad_s);
        let bound = stage.limit_bound;
        let (sd, ss) = a
            .sun
            .pitting
            .record(sun, t1, w1, dt, bound & Stage::SUN_FLANK);
        let (pd, ps) = a
            .pinion
            .pitting
            .record(pinion, t2, w2, dt, bound & Stage::PINION_FLANK);
        let root =
            |m: &mut Option<ModeAcc>, s: Option<&StepDamage>, t, w, bit| match (m.as_mut(), s) {
                (Some(m), Some(s)) => m.record(s, t, w, dt, bound & bit).0,
                _ => 0.0,
            };
        let sb = root(&mut a.sun.bending, sun_root, t1, w1, Stage::SUN_ROOT);
        let pb = root(
            &mut a.pinion.bending,
            pinion_root,
            t2,
            w2,
            Stage::PINION_ROOT,
        );
        a.deviation_sq += (sd - pd) * (sd - pd);
        a.fatigue_term += entry.fatigue_sq;
        if entry.over_limits != 0 {
            a.overload_steps += 1;
            a.max_overload = a.max_overload.max(stage.overload);
        }
        let loss_w = p.total_loss_w() - p.brake_loss_w;
        a.battery += p.battery_power_w() * dt + shift_j;
        a.wheel += p.wheel_power_w() * dt;
        a.loss += loss_w * dt;
        a.brake += p.brake_loss_w * dt;
        a.aux += p.auxiliary_power_w * dt;
        a.shift += shift_j;
        Ok(StepRecord {
            time_s: stage.time_s,
            speed_m_s: stage.speed_m_s,
            wheel_speed_rad_s: request.speed_rad_s,
            wheel_torque_nm: request.torque_nm,
            wheel_power_w: p.wheel_power_w(),
            control: c,
            gear: layout.gear(c).index(),
            em1_torque_nm: p.em1.torque_nm,
            em1_speed_rad_s: p.em1.speed_rad_s,
            em2_torque_nm: p.em2.torque_nm,
            em2_speed_rad_s: p.em2.speed_rad_s,
            battery_power_w: p.battery_power_w(),
            loss_power_w: loss_w,
            brake_power_w: p.brake_loss_w,
            auxiliary_power_w: p.auxiliary_power_w,
            shift_energy_j: shift_j,
            sun_stress_mpa: ss,
            pinion_stress_mpa: ps,
            sun_damage: sd,
            pinion_damage: pd,
            sun_bending_damage: sb,
            pinion_bending_damage: pb,
        })
    }
}

/// What a result takes from its cycle.
pub(crate) struct CycleInfo {
    pub(crate) name: String,
    pub(crate) distance_m: f64,
    /// Time spent building stage tables, s.
    pub(crate) tables_s: f64,
    pub(crate) storage: crate::TableStorage,
}

impl CycleInfo {
    fn of(tables: &StageTables) -> Self {
        Self {
            name: tables.cycle_name.clone(),
            distance_m: tables.distance_m,
            tables_s: tables.build_s,
            storage: crate::TableStorage::Tables,
        }
    }
}

/// One control sequence to evaluate, with what produced it.
pub(crate) struct Run<'c> {
    pub(crate) controls: &'c [usize],
    pub(crate) weights: Weights,
    pub(crate) strategy: StrategyKind,
    pub(crate) runtime_s: f64,
    pub(crate) evaluations: u64,
}

/// Sums of one failure mode of one part along a trajectory.
#[derive(Debug, Clone, Copy)]
struct ModeAcc {
    damage: FlankDamages,
    below_knee: f64,
    max_stress: f64,
    endurance_mpa: f64,
    static_limit_mpa: f64,
    steps_above_knee: usize,
    steps_limit_bound: usize,
}

impl ModeAcc {
    fn new(step: &StepDamage) -> Self {
        Self {
            damage: FlankDamages::default(),
            below_knee: 0.0,
            max_stress: 0.0,
            endurance_mpa: step.curve().sd_mpa(),
            static_limit_mpa: step.curve().static_limit_mpa(),
            steps_above_knee: 0,
            steps_limit_bound: 0,
        }
    }

    /// Adds one step; returns its damage and stress.
    fn record(
        &mut self,
        step: &StepDamage,
        torque_nm: f64,
        speed_rad_s: f64,
        dt_s: f64,
        bound: u8,
    ) -> (f64, f64) {
        let d = step.increment(torque_nm, speed_rad_s, dt_s);
        let stress = step.stress_mpa(torque_nm);
        self.damage.add(torque_nm, d);
        self.max_stress = self.max_stress.max(stress);
        if stress < self.endurance_mpa {
            self.below_knee += d;
        } else {
            self.steps_above_knee += 1;
        }
        if bound != 0 {
            self.steps_limit_bound += 1;
        }
        (d, stress)
    }

    fn finish(&self, distance_km: f64, flanks: FlankAccounting) -> ModeResult {
        let d = self.damage.accounted(flanks);
        let total = self.damage.total();
        ModeResult {
            damage: self.damage,
            life_km: if d > 0.0 {
                distance_km / d
            } else {
                f64::INFINITY
            },
            max_stress_mpa: self.max_stress,
            endurance_mpa: self.endurance_mpa,
            static_limit_mpa: self.static_limit_mpa,
            below_knee_share: if total > 0.0 {
                self.below_knee / total
            } else {
                0.0
            },
            steps_above_knee: self.steps_above_knee,
            steps_limit_bound: self.steps_limit_bound,
        }
    }
}

/// Sums of one part along a trajectory.
#[derive(Debug, Clone, Copy)]
struct PartAcc {
    pitting: ModeAcc,
    bending: Option<ModeAcc>,
}

impl PartAcc {
    fn new(part: &GearPart) -> Self {
        Self {
            pitting: ModeAcc::new(part.pitting_step()),
            bending: part.bending().map(|b| ModeAcc::new(b.step())),
        }
    }

    fn finish(&self, name: &str, distance_km: f64, flanks: FlankAccounting) -> PartResult {
        let pitting = self.pitting.finish(distance_km, flanks);
        let bending = self.bending.map(|b| b.finish(distance_km, flanks));
        let (life_km, limiting_mode) = match bending {
            Some(b) if b.life_km < pitting.life_km => (b.life_km, FailureMode::Bending),
            _ => (pitting.life_km, FailureMode::Pitting),
        };
        PartResult {
            name: name.to_owned(),
            damage: pitting.damage,
            life_km,
            max_stress_mpa: pitting.max_stress_mpa,
            limiting_mode,
            pitting,
            bending,
        }
    }
}

/// Sums along one trajectory.
pub(crate) struct Accumulator {
    pub(crate) steps: Vec<StepRecord>,
    gear: usize,
    battery: f64,
    wheel: f64,
    loss: f64,
    brake: f64,
    aux: f64,
    shift: f64,
    shift_count: usize,
    deviation_sq: f64,
    fatigue_term: f64,
    sun: PartAcc,
    pinion: PartAcc,
    overload_steps: usize,
    max_overload: f64,
}

impl Accumulator {
    pub(crate) fn new(ems: &Ems, steps: usize) -> Self {
        Self {
            steps: Vec::with_capacity(steps),
            gear: 0,
            battery: 0.0,
            wheel: 0.0,
            loss: 0.0,
            brake: 0.0,
            aux: 0.0,
            shift: 0.0,
            shift_count: 0,
            deviation_sq: 0.0,
            fatigue_term: 0.0,
            sun: PartAcc::new(&ems.sun),
            pinion: PartAcc::new(&ems.pinion),
            overload_steps: 0,
            max_overload: 0.0,
        }
    }

    pub(crate) fn finish(self, ems: &Ems, info: &CycleInfo, run: &Run<'_>) -> EmsResult {
        let distance_km = info.distance_m / 1000.0;
        let conventions = ems.settings.conventions;
        let flanks = conventions.flanks;
        let sun = self.sun.finish(ems.sun.name(), distance_km, flanks);
        let pinion = self.pinion.finish(ems.pinion.name(), distance_km, flanks);
        let (service_life_km, limiting_part, limiting_mode) = if pinion.life_km < sun.life_km {
            (pinion.life_km, pinion.name.clone(), pinion.limiting_mode)
        } else {
            (sun.life_km, sun.name.clone(), sun.limiting_mode)
        };
        let damage_difference = sun.damage.total() - pinion.damage.total();
        let energy_kwh = self.battery / 3.6e6;
        let beta = run.weights.beta;
        let (sun_d, pinion_d) = (
            sun.damage.accounted(flanks),
            pinion.damage.accounted(flanks),
        );
        EmsResult {
            strategy: run.strategy,
            beta,
            cycle: info.name.clone(),
            distance_km,
            steps: self.steps,
            energy_kwh,
            energy_kwh_per_100km: energy_kwh / distance_km * 100.0,
            battery_energy_j: self.battery,
            wheel_energy_j: self.wheel,
            loss_energy_j: self.loss,
            brake_energy_j: self.brake,
            auxiliary_energy_j: self.aux,
            shift_energy_j: self.shift,
            shift_count: self.shift_count,
            fatigue_deviation_sq: self.deviation_sq,
            fatigue_term: self.fatigue_term,
            damage_difference,
            objective_j: self.battery + beta * self.fatigue_term,
            accumulated_objective_j: self.battery + beta * damage_difference * damage_difference,
            damage_ratio: if pinion_d > 0.0 {
                sun_d / pinion_d
            } else {
                f64::INFINITY
            },
            sun,
            pinion,
            service_life_km,
            limiting_part,
            limiting_mode,
            conventions,
            static_limits: ems.settings.static_limits,
            overload_steps: self.overload_steps,
            max_overload: self.max_overload,
            runtime_s: run.runtime_s,
            tables_s: info.tables_s,
            evaluations: run.evaluations,
            fallbacks: 0,
            solve_times: None,
            storage: info.storage,
            threads: match run.strategy {
                StrategyKind::Dp | StrategyKind::DpAccumulated | StrategyKind::Mpc => {
                    ems.settings.resolved_threads()
                }
                _ => 1,
            },
        }
    }
}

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
