//! The problem instance: powertrain, the two gear parts, settings, and the stage tables of a
//! cycle. Each strategy lives in its own module (`dp`, `dp_accumulated`, `greedy`, `em1_only`,
//! `mpc`) as an `impl Ems` block; `evaluate` recomputes any control sequence's trajectory and
//! `strategy` dispatches by name.

use std::path::Path;
use std::time::Instant;

use lifedrive_fatigue::GearPart;
use lifedrive_load::LoadOptions;
use lifedrive_powertrain::{DriveCycle, Speed4e};

use lifedrive_dp::Storage;
use lifedrive_powertrain::WheelRequest;

use crate::memory::{MemoryPlan, TableStorage};
use crate::model::stepwise_problem;
use crate::result::EmsResult;
use crate::settings::Weights;
use crate::strategy::Strategy;

use crate::EmsError;
use crate::parallel::chunked;
use crate::settings::EmsSettings;
use crate::tables::{ControlLayout, Stage, StageBuilder, StageTables};

/// The fatigue-aware energy management problem of the Speed4E vehicle.
///
/// Holds the powertrain, the two gear parts of eq. (14) (the sun of ST1's first stage and the
/// pinion of ST2's first stage) and the discretisation. [`Ems::stage_tables`] computes
/// everything that depends only on (stage, control) once; every strategy then runs on the
/// tables with its own [`Weights`](crate::Weights).
#[derive(Debug, Clone)]
pub struct Ems {
    pub(crate) powertrain: Speed4e,
    pub(crate) sun: GearPart,
    pub(crate) pinion: GearPart,
    pub(crate) settings: EmsSettings,
    /// What a step the vehicle cannot follow gives (kept apart from [`EmsSettings`], whose
    /// fields the Python binding spells out; see [`Ems::with_on_unfollowable`]).
    pub(crate) on_unfollowable: crate::OnUnfollowable,
}

/// Fewer stages than this per thread are built on one thread: a WLTC stage takes about 5 us,
/// starting a thread about 20-50 us.
const MIN_STAGES_PER_THREAD: usize = 200;

/// The initial state of every run: ST2 in neutral (EM2 decoupled at the start of a cycle).
pub(crate) const INITIAL_GEAR: f64 = 0.0;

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
            on_unfollowable: crate::OnUnfollowable::Error,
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
        Ok(
            Self::new(self.powertrain.clone(), sun, pinion, self.settings.clone())?
                .with_on_unfollowable(self.on_unfollowable),
        )
    }

    /// The same problem with other settings.
    ///
    /// # Errors
    /// [`EmsError::Setting`] for bad settings.
    pub fn with_settings(&self, settings: EmsSettings) -> Result<Self, EmsError> {
        Ok(Self::new(
            self.powertrain.clone(),
            self.sun.clone(),
            self.pinion.clone(),
            settings,
        )?
        .with_on_unfollowable(self.on_unfollowable))
    }

    /// The same problem with another answer to a step the vehicle cannot follow: an error
    /// ([`crate::OnUnfollowable::Error`], the default of every constructor) or driven with the
    /// most the powertrain delivers and counted ([`crate::OnUnfollowable::Drive`]). Every
    /// result records it ([`crate::EmsResult::on_unfollowable`]).
    #[must_use]
    pub fn with_on_unfollowable(&self, on_unfollowable: crate::OnUnfollowable) -> Self {
        Self {
            on_unfollowable,
            ..self.clone()
        }
    }

    /// What a step the vehicle cannot follow gives ([`Ems::with_on_unfollowable`]).
    pub fn on_unfollowable(&self) -> crate::OnUnfollowable {
        self.on_unfollowable
    }

    pub(crate) fn builder(&self) -> Result<StageBuilder<'_>, EmsError> {
        let mut builder =
            StageBuilder::new(&self.powertrain, &self.sun, &self.pinion, &self.settings)?;
        builder.drive = self.on_unfollowable == crate::OnUnfollowable::Drive;
        Ok(builder)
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
    /// with one per-speed slice of the maps per stage. Cycles of a few hundred steps and more
    /// are built in contiguous chunks on the settings' threads ([`EmsSettings::threads`]); the
    /// tables do not depend on the thread count.
    ///
    /// # Errors
    /// [`EmsError::Unfollowable`] naming the first step no control can follow and what is
    /// missing; [`EmsError::NonFinite`] naming the part, quantity and input of a NaN or an
    /// infinity in the model; [`EmsError::Powertrain`] from the road load.
    pub fn stage_tables(&self, cycle: &DriveCycle) -> Result<StageTables, EmsError> {
        let started = Instant::now();
        let load = self.powertrain.vehicle().road_load(cycle)?;
        let requests = load.requests();
        // Stages are independent: contiguous chunks on the settings' threads, each with its own
        // builder (per-speed slice), give the same tables in the same order.
        let chunks = chunked(
            requests.len(),
            self.settings.resolved_threads(),
            MIN_STAGES_PER_THREAD,
            |range| self.fill_stages(cycle, requests, range),
        );
        let mut stages = Vec::with_capacity(requests.len());
        let mut operating_points = 0;
        // The first error in step order: each chunk stops at its own first one.
        for chunk in chunks {
            let (part, points) = chunk?;
            stages.extend(part);
            operating_points += points;
        }
        Ok(StageTables {
            cycle_name: cycle.name().to_owned(),
            distance_m: cycle.distance_m(),
            step_s: cycle.step_s(),
            layout: self.layout()?,
            stages,
            build_s: started.elapsed().as_secs_f64(),
            operating_points,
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

    /// The stages of steps `range` of `cycle` (wheel requests `requests`), and the operating
    /// points evaluated for them.
    fn fill_stages(
        &self,
        cycle: &DriveCycle,
        requests: &[WheelRequest],
        range: std::ops::Range<usize>,
    ) -> Result<(Vec<Stage>, u64), EmsError> {
        let mut builder = self.builder()?;
        let mut stages = Vec::with_capacity(range.len());
        let steps = cycle.steps().skip(range.start);
        for ((k, request), step) in range.clone().zip(&requests[range]).zip(steps) {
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
        Ok((stages, builder.operating_points))
    }
}
