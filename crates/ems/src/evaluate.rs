//! The one evaluator of a control sequence: the whole trajectory recomputed from the powertrain
//! (energies, damages per part, mode and flank, lives), shared by every strategy.

use lifedrive_fatigue::{FailureMode, GearPart, StepDamage};
use lifedrive_powertrain::WheelRequest;

use crate::EmsError;
use crate::ems::Ems;
use crate::result::{EmsResult, FlankDamages, ModeResult, PartResult, StepRecord, StrategyKind};
use crate::settings::{FlankAccounting, Weights};
use crate::tables::{ControlLayout, Stage, StageTables};

impl Ems {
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
        let run = ControlSequence {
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
        runs: &[ControlSequence<'_>],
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
        a.undelivered.add(stage);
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
pub(crate) struct ControlSequence<'c> {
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
    undelivered: crate::result::Undelivered,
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
            undelivered: crate::result::Undelivered::default(),
        }
    }

    pub(crate) fn finish(
        self,
        ems: &Ems,
        info: &CycleInfo,
        run: &ControlSequence<'_>,
    ) -> EmsResult {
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
            on_unfollowable: ems.on_unfollowable,
            undelivered: self.undelivered,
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
