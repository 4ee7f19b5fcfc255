//! Stage tables: everything that depends only on (stage, control), computed once.
//!
//! A stage is one step of the cycle (from sample `k` to `k + 1`, at the step's mean speed and
//! acceleration). Its controls are, in this order (the DP engine breaks ties by lowest index):
//!
//! - index 0: ST2 in **neutral**, EM1 closes the balance alone: `T_EM1 = max(T_min, T*)` with
//!   `T*` the exact inverse of ST1 for `M_req + T_drag`; the friction brake takes what EM1
//!   cannot recuperate; infeasible if `T* > T_max` (a grid value would never meet a traction
//!   request exactly, so neutral has this one control);
//! - indices `1..=n`: **first gear** with the `n` EM1 torques of the stage's grid (ascending);
//! - indices `n+1..=2n`: **second gear** with the same torques.
//!
//! In gear, EM2's torque closes eq. (3) exactly and the brake takes what EM2 cannot recuperate
//! at its generating limit (the powertrain's operating point). The EM1 grid of a stage is EM1's
//! lower limit at the stage's speed, every multiple of the grid step strictly between the limits,
//! and the upper limit; stages whose limits are narrower than the widest pad the grid with
//! infeasible entries, so that every stage has the same number of controls.

use std::path::Path;
use std::time::Instant;

use lifedrive_fatigue::{FailureMode, GearPart, StepDamage};
use lifedrive_powertrain::{
    DriveCycle, Em1Place, Infeasible, OperatingPoint, Speed4e, Speed4eAtSpeed, St2Gear,
    WheelRequest,
};

use crate::settings::{BetaScaling, EmsSettings, FlankAccounting, StaticLimits};
use crate::{Ems, EmsError, Shortfall};

mod held;
pub(crate) use held::HeldSpeed;

/// One (stage, control) of the tables: what the optimisers need, nothing more.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Entry {
    /// EM1 torque of this control, N m.
    pub em1_torque_nm: f64,
    /// Battery energy of the stage, `P_batt dt`, J; `+inf` if the control is infeasible.
    pub energy_j: f64,
    /// Pitting damage increment of the ST1 sun in the stage (on its loaded flank).
    pub sun_damage: f64,
    /// Pitting damage increment of the ST2 pinion in the stage (on its loaded flank).
    pub pinion_damage: f64,
    /// EM2 torque of this control, N m (0 in neutral): its sign gives the pinion's flank.
    pub em2_torque_nm: f64,
    /// Root-bending damage increment of the ST1 sun (0 if bending is not modelled).
    pub sun_bending: f64,
    /// Root-bending damage increment of the ST2 pinion (0 if bending is not modelled).
    pub pinion_bending: f64,
    /// The fatigue term of the stepwise cost, without `beta`: eq. (14)'s squared difference
    /// under the settings' flank accounting, times the `beta` time-step factor.
    pub fatigue_sq: f64,
    /// The static limits this control passes ([`Stage::limit_bound`]'s bits; 0 when the
    /// limits are ignored). Such a control is infeasible, unless no control of the stage was
    /// admissible and the settings keep the least overload ([`Stage::overload`]).
    pub over_limits: u8,
    /// Whether the control is on the Pareto front of its ST2 position in (energy,
    /// `fatigue_sq`): no other control of the same position is at least as good in
    /// both (ties go to the lower index). Only these can be optimal for the stepwise cost, for
    /// any `beta >= 0` and any state, because the shift cost and the next state depend on the
    /// position alone.
    pub pareto: bool,
}

impl Entry {
    /// An infeasible entry.
    pub const INFEASIBLE: Self = Self {
        em1_torque_nm: 0.0,
        energy_j: f64::INFINITY,
        sun_damage: 0.0,
        pinion_damage: 0.0,
        em2_torque_nm: 0.0,
        sun_bending: 0.0,
        pinion_bending: 0.0,
        fatigue_sq: 0.0,
        over_limits: 0,
        pareto: false,
    };

    /// Whether the control is feasible.
    #[inline(always)]
    pub fn is_feasible(&self) -> bool {
        self.energy_j < f64::INFINITY
    }

    /// `dD_sun - dD_pinion` of eq. (14).
    #[inline(always)]
    pub fn damage_difference(&self) -> f64 {
        self.sun_damage - self.pinion_damage
    }

    /// The same difference counting only the damage of the drive flanks (motoring torque).
    #[inline(always)]
    pub fn drive_damage_difference(&self) -> f64 {
        let sun = if self.em1_torque_nm > 0.0 {
            self.sun_damage
        } else {
            0.0
        };
        let pinion = if self.em2_torque_nm > 0.0 {
            self.pinion_damage
        } else {
            0.0
        };
        sun - pinion
    }

    /// The difference under a measure.
    #[inline(always)]
    pub fn difference(&self, measure: crate::DamageMeasure) -> f64 {
        match measure {
            crate::DamageMeasure::BothFlanks => self.damage_difference(),
            crate::DamageMeasure::DriveFlanks => self.drive_damage_difference(),
        }
    }
}

impl Default for Entry {
    fn default() -> Self {
        Self::INFEASIBLE
    }
}

/// How control indices map to (ST2 position, EM1 grid point).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ControlLayout {
    grid_len: usize,
}

impl ControlLayout {
    /// A layout with `grid_len` EM1 torques per gear.
    pub fn new(grid_len: usize) -> Self {
        Self { grid_len }
    }

    /// EM1 torques per gear, `n`.
    pub fn grid_len(&self) -> usize {
        self.grid_len
    }

    /// Controls per stage, `2 n + 1`.
    pub fn count(&self) -> usize {
        2 * self.grid_len + 1
    }

    /// The ST2 position index (0 neutral, 1 first, 2 second) of control `c`.
    #[inline(always)]
    pub fn gear_index(&self, c: usize) -> usize {
        if c == 0 {
            0
        } else if c <= self.grid_len {
            1
        } else {
            2
        }
    }

    /// The ST2 position of control `c`.
    pub fn gear(&self, c: usize) -> St2Gear {
        match self.gear_index(c) {
            0 => St2Gear::Neutral,
            1 => St2Gear::First,
            _ => St2Gear::Second,
        }
    }

    /// The control of grid point `j` in gear `gear` (`None` for neutral or `j >= n`).
    pub fn control(&self, gear: St2Gear, j: usize) -> Option<usize> {
        if j >= self.grid_len {
            return None;
        }
        match gear {
            St2Gear::Neutral => None,
            St2Gear::First => Some(1 + j),
            St2Gear::Second => Some(1 + self.grid_len + j),
        }
    }
}

/// One stage of the problem: the request and the table of its controls (the DP model's input).
///
/// `clone_from` copies into the target's own entry buffer (no allocation once it is large
/// enough), so a receding horizon that copies stages every step allocates nothing.
#[derive(Debug, PartialEq, Default)]
pub struct Stage {
    /// Step of the cycle (absolute, also inside a receding horizon).
    pub step: usize,
    /// Start time of the step, s.
    pub time_s: f64,
    /// Duration, s.
    pub dt_s: f64,
    /// Mean vehicle speed, m/s.
    pub speed_m_s: f64,
    /// Mean grade (rise over run).
    pub grade: f64,
    /// The wheel request of eqs. (1)-(2).
    pub request: WheelRequest,
    /// EM2's rotor kinetic energy `0.5 J w^2` in each ST2 position (0 neutral), J.
    pub em2_kinetic_j: [f64; 3],
    /// Machine speeds of the stage's feasible controls, rad/s: EM1's (the same for every
    /// control), then EM2's in first and second gear (0 where no control of the gear is
    /// feasible; EM2 stands in neutral).
    pub machine_speeds_rad_s: [f64; 3],
    /// One entry per control (see the module docs for the order).
    pub entries: Vec<Entry>,
    /// The static limits that made a control on the stage's Pareto front (energy, fatigue term)
    /// inadmissible, a control some weight `beta` might have chosen without the limits: bits [`Stage::SUN_FLANK`], [`Stage::SUN_ROOT`], [`Stage::PINION_FLANK`],
    /// [`Stage::PINION_ROOT`].
    pub limit_bound: u8,
    /// When no control was admissible and the least overload was kept: its stress over the
    /// static strength (> 1); 0 otherwise.
    pub overload: f64,
    /// The wheel torque of the cycle's request this stage does not deliver, N m: 0, or, for a
    /// step driven under [`crate::OnUnfollowable::Drive`], the request's torque less the most
    /// the powertrain delivers (then [`Stage::request`] is the delivered one).
    pub undelivered_nm: f64,
    /// The controls marked [`Entry::pareto`], ascending, when `front_indexed`.
    pub(crate) front: Vec<u32>,
    /// Whether `front` lists the marks (set where the builders mark them, cleared where they
    /// rewrite the entries).
    pub(crate) front_indexed: bool,
}

impl Clone for Stage {
    fn clone(&self) -> Self {
        let mut out = Self::default();
        out.clone_from(self);
        out
    }

    fn clone_from(&mut self, source: &Self) {
        // Destructured, so that a new field cannot be forgotten here.
        let Self {
            step,
            time_s,
            dt_s,
            speed_m_s,
            grade,
            request,
            em2_kinetic_j,
            machine_speeds_rad_s,
            entries,
            limit_bound,
            overload,
            undelivered_nm,
            front,
            front_indexed,
        } = source;
        self.step = *step;
        self.time_s = *time_s;
        self.dt_s = *dt_s;
        self.speed_m_s = *speed_m_s;
        self.grade = *grade;
        self.request = *request;
        self.em2_kinetic_j = *em2_kinetic_j;
        self.machine_speeds_rad_s = *machine_speeds_rad_s;
        self.entries.clear();
        self.entries.extend_from_slice(entries);
        self.limit_bound = *limit_bound;
        self.overload = *overload;
        self.undelivered_nm = *undelivered_nm;
        self.front.clear();
        // Room for every control once, so that no later front allocates.
        self.front.reserve(entries.len());
        self.front.extend_from_slice(front);
        self.front_indexed = *front_indexed;
    }
}

impl Stage {
    /// [`Stage::limit_bound`] bit: the ST1 sun's flank static strength.
    pub const SUN_FLANK: u8 = 1;
    /// [`Stage::limit_bound`] bit: the ST1 sun's root static strength.
    pub const SUN_ROOT: u8 = 2;
    /// [`Stage::limit_bound`] bit: the ST2 pinion's flank static strength.
    pub const PINION_FLANK: u8 = 4;
    /// [`Stage::limit_bound`] bit: the ST2 pinion's root static strength.
    pub const PINION_ROOT: u8 = 8;

    /// Number of feasible controls.
    pub fn feasible_count(&self) -> usize {
        self.entries.iter().filter(|e| e.is_feasible()).count()
    }

    /// The controls marked [`Entry::pareto`], ascending, as the stage's builder marked them
    /// (the stepwise DP prepares only these); `None` for a stage the crate's builders did not
    /// mark (a default stage, a stage with no feasible control, or one rebuilt by hand), whose
    /// marks are then read control by control. A stage whose marks are changed by hand after
    /// it was built must call [`Stage::index_pareto`].
    pub fn pareto_controls(&self) -> Option<&[u32]> {
        self.front_indexed.then_some(&self.front[..])
    }

    /// Lists the controls marked [`Entry::pareto`] for [`Stage::pareto_controls`] (the
    /// builders do it; call it after changing the marks by hand).
    pub fn index_pareto(&mut self) {
        self.front.clear();
        self.front.reserve(self.entries.len());
        self.front.extend(
            self.entries
                .iter()
                .enumerate()
                .filter(|(_, e)| e.pareto)
                .map(|(c, _)| c as u32),
        );
        self.front_indexed = true;
    }

    /// Marks the Pareto front ([`mark_pareto`]) and lists it.
    pub(crate) fn mark_front(&mut self, n: usize, scratch: &mut Vec<(f64, f64, usize)>) {
        mark_pareto(&mut self.entries, n, scratch, &mut self.front);
        self.front_indexed = true;
    }

    /// Forgets the list of the front (the entries are being rewritten).
    pub(crate) fn forget_front(&mut self) {
        self.front_indexed = false;
    }
}

/// The stage tables of a whole cycle, shared by every strategy, state and weight.
#[derive(Debug, Clone, PartialEq)]
pub struct StageTables {
    pub(crate) cycle_name: String,
    pub(crate) distance_m: f64,
    pub(crate) step_s: f64,
    pub(crate) layout: ControlLayout,
    pub(crate) stages: Vec<Stage>,
    pub(crate) build_s: f64,
    pub(crate) operating_points: u64,
}

impl StageTables {
    /// The cycle's name.
    pub fn cycle_name(&self) -> &str {
        &self.cycle_name
    }

    /// Distance of the cycle, m (the `L_cycle` of eq. (8)).
    pub fn distance_m(&self) -> f64 {
        self.distance_m
    }

    /// Step duration, s.
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// The control layout.
    pub fn layout(&self) -> ControlLayout {
        self.layout
    }

    /// The stages, one per cycle step.
    pub fn stages(&self) -> &[Stage] {
        &self.stages
    }

    /// Number of stages.
    pub fn len(&self) -> usize {
        self.stages.len()
    }

    /// Whether there are no stages (never, for a validated cycle).
    pub fn is_empty(&self) -> bool {
        self.stages.is_empty()
    }

    /// Wall-clock time spent building the tables, s.
    pub fn build_s(&self) -> f64 {
        self.build_s
    }

    /// Operating points evaluated to build them.
    pub fn operating_points(&self) -> u64 {
        self.operating_points
    }
}

/// Stage tables before the gear parts are assessed: every control's operating point and
/// battery energy, with the static limits not applied ([`Ems::operating_tables`]).
///
/// They depend on the powertrain, the EM1 grid step and the cycle only, so one build serves
/// every set of gear parts, fatigue conventions and static-limit settings
/// ([`Ems::assess`]): the calibration's face-width searches and the sensitivity study use this
/// to evaluate no map twice.
#[derive(Debug, Clone, PartialEq)]
pub struct OperatingTables {
    tables: StageTables,
    powertrain: Speed4e,
    em1_step_nm: f64,
}

impl OperatingTables {
    /// The powertrain they were built for.
    pub fn powertrain(&self) -> &Speed4e {
        &self.powertrain
    }

    /// The cycle's name.
    pub fn cycle_name(&self) -> &str {
        &self.tables.cycle_name
    }

    /// Number of stages.
    pub fn len(&self) -> usize {
        self.tables.len()
    }

    /// Whether there are no stages (never, for a validated cycle).
    pub fn is_empty(&self) -> bool {
        self.tables.is_empty()
    }
}

impl Ems {
    /// The operating points of every (stage, control) of `cycle`, for [`Ems::assess`] with any
    /// gear parts and fatigue settings.
    ///
    /// # Errors
    /// As [`Ems::stage_tables`], except static-limit shortfalls (they depend on the parts).
    pub fn operating_tables(&self, cycle: &DriveCycle) -> Result<OperatingTables, EmsError> {
        let raw = self.with_settings(EmsSettings {
            static_limits: StaticLimits::Ignore,
            ..self.settings().clone()
        })?;
        Ok(OperatingTables {
            tables: raw.stage_tables(cycle)?,
            powertrain: self.powertrain().clone(),
            em1_step_nm: self.settings().em1_step_nm,
        })
    }

    /// The stage tables of this problem from operating tables: the same as
    /// [`Ems::stage_tables`] on their cycle, bit for bit, without evaluating a map.
    ///
    /// # Errors
    /// [`EmsError::Setting`] when `points` were built for another powertrain or EM1 grid step;
    /// [`EmsError::Unfollowable`] naming the first step no control passes the static limits of.
    pub fn assess(&self, points: &OperatingTables) -> Result<StageTables, EmsError> {
        if points.powertrain != *self.powertrain() {
            return Err(crate::error::setting(
                "operating tables",
                format!(
                    "built for another powertrain (cycle `{}`)",
                    points.cycle_name()
                ),
                "tables built by `operating_tables` of a problem with this powertrain",
            ));
        }
        let step = self.settings().em1_step_nm;
        if points.em1_step_nm.to_bits() != step.to_bits() {
            return Err(crate::error::setting(
                "em1_step_nm",
                step,
                format!("the operating tables' {} N m", points.em1_step_nm),
            ));
        }
        let started = Instant::now();
        let mut builder = self.builder()?;
        let mut tables = points.tables.clone();
        for stage in &mut tables.stages {
            if let Some(shortfall) = builder.assess(stage)? {
                return Err(EmsError::Unfollowable {
                    step: stage.step,
                    time_s: stage.time_s,
                    dt_s: stage.dt_s,
                    shortfall,
                });
            }
        }
        tables.build_s = started.elapsed().as_secs_f64();
        tables.operating_points = 0;
        Ok(tables)
    }
}

/// The first non-finite value of a stage's evaluation: which part (0 sun, 1 pinion, 2
/// battery), what, its value and the input that produced it.
#[derive(Debug, Clone, Copy)]
struct NonFinite {
    part: usize,
    quantity: &'static str,
    value: f64,
    torque_nm: f64,
    speed_rad_s: f64,
}

/// The first of `values` (quantity, value) that is not finite, for part `part` at `(t, w)`.
#[inline]
fn first_non_finite(
    part: usize,
    t: f64,
    w: f64,
    values: [(&'static str, f64); 2],
) -> Option<NonFinite> {
    values
        .into_iter()
        .find(|(_, v)| !v.is_finite())
        .map(|(quantity, value)| NonFinite {
            part,
            quantity,
            value,
            torque_nm: t,
            speed_rad_s: w,
        })
}

/// The first non-finite stress or damage of the two parts (sun first; pitting, then root
/// bending) at their inputs `at` (torque, speed).
#[cold]
fn non_finite_damage(
    flank: [&StepDamage; 2],
    root: [Option<&StepDamage>; 2],
    at: [(f64, f64); 2],
    pitting: [f64; 2],
    bending: [f64; 2],
) -> Option<NonFinite> {
    (0..2).find_map(|part| {
        let (t, w) = at[part];
        let root_stress = root[part].map_or(0.0, |s| s.stress_mpa(t));
        first_non_finite(
            part,
            t,
            w,
            [
                ("contact stress", flank[part].stress_mpa(t)),
                ("pitting damage", pitting[part]),
            ],
        )
        .or_else(|| {
            first_non_finite(
                part,
                t,
                w,
                [
                    ("root stress", root_stress),
                    ("root-bending damage", bending[part]),
                ],
            )
        })
    })
}

/// One gear part's share of a control's fatigue: its torque and speed, damage increments and
/// static-limit bits ([`Stage::limit_bound`]'s).
#[derive(Debug, Clone, Copy, Default)]
struct Side {
    torque_nm: f64,
    speed_rad_s: f64,
    pitting: f64,
    bending: f64,
    over: u8,
}

/// The grid of a stage's gears as [`StageBuilder::fill_exact`] lays it out: the lower limit,
/// then the multiples from index `first` on, then the upper limit.
#[derive(Debug, Clone, Copy)]
struct Run {
    first: usize,
}

/// What of the sun's side depends on one of EM1's grid torques alone
/// ([`StageBuilder::sun_cycle`]): a stage multiplies it by its load cycles.
#[derive(Debug, Clone, Copy)]
struct SunCycle {
    /// The torque's bits (the grid torque it was computed for).
    torque_bits: u64,
    /// The flank's and the root's damage of one load cycle ([`StepDamage::cycle_damage`]).
    pitting: f64,
    bending: f64,
    /// The static-limit bits.
    over: u8,
}

/// The load cycles of the pinion's flank and root at one EM2 speed and step
/// ([`StageBuilder::pinion_cycles`]).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct PinionCycles {
    speed_rad_s: f64,
    flank: f64,
    root: Option<f64>,
}

impl PinionCycles {
    /// The EM2 speed's bits (for checks that a point is at that speed).
    pub(crate) fn speed_bits(&self) -> u64 {
        self.speed_rad_s.to_bits()
    }
}

/// Fills stages: one per-speed slice of the powertrain, reused from stage to stage.
pub(crate) struct StageBuilder<'a> {
    model: &'a Speed4e,
    /// The two parts of eq. (14), sun first: their names and files in errors.
    parts: [&'a GearPart; 2],
    slice: Speed4eAtSpeed<'a>,
    sun: &'a StepDamage,
    pinion: &'a StepDamage,
    sun_root: Option<&'a StepDamage>,
    pinion_root: Option<&'a StepDamage>,
    flanks: FlankAccounting,
    beta_scaling: BetaScaling,
    limits: StaticLimits,
    /// Drive an unfollowable step with the most the powertrain delivers
    /// ([`crate::OnUnfollowable::Drive`]; set by [`Ems::builder`]).
    pub(crate) drive: bool,
    /// Multiples of the grid step within EM1's absolute limits, ascending.
    multiples: Vec<f64>,
    /// Where each multiple lies on EM1's map axes (the same at every speed).
    places: Vec<Em1Place>,
    /// The sun's side of each multiple but its load cycles (the same at every speed).
    sun_cycles: Vec<SunCycle>,
    layout: ControlLayout,
    em2_inertia_kg_m2: f64,
    ratios: [f64; 2],
    /// The Pareto pass's candidates (reused).
    scratch: Vec<(f64, f64, usize)>,
    /// The sun's side per grid index in [`StageBuilder::assess`] (reused).
    suns: Vec<Option<(u64, Side)>>,
    pub(crate) operating_points: u64,
}

impl<'a> StageBuilder<'a> {
    /// A builder for `model`, the parts `sun` and `pinion` and an EM1 grid step.
    pub(crate) fn new(
        model: &'a Speed4e,
        sun: &'a GearPart,
        pinion: &'a GearPart,
        settings: &EmsSettings,
    ) -> Result<Self, EmsError> {
        let em1_step_nm = settings.em1_step_nm;
        let em1 = model.em1();
        let lo = em1.min_torque_nm().min_y();
        let hi = em1.max_torque_nm().max_y();
        let first = (lo / em1_step_nm).ceil() as i64;
        let last = (hi / em1_step_nm).floor() as i64;
        let multiples: Vec<f64> = (first..=last)
            .map(|k| k as f64 * em1_step_nm)
            .filter(|&t| t > lo && t < hi)
            .collect();
        let layout = ControlLayout::new(multiples.len() + 2);
        let ratios = [
            model.st2_ratio(St2Gear::First).unwrap_or(f64::NAN),
            model.st2_ratio(St2Gear::Second).unwrap_or(f64::NAN),
        ];
        let slice = model.at_wheel_speed(0.0)?;
        let places = multiples.iter().map(|&t| slice.em1_place(t)).collect();
        let mut builder = Self {
            model,
            parts: [sun, pinion],
            slice,
            sun: sun.pitting_step(),
            pinion: pinion.pitting_step(),
            sun_root: sun.bending().map(|b| b.step()),
            pinion_root: pinion.bending().map(|b| b.step()),
            flanks: settings.conventions.flanks,
            beta_scaling: settings.conventions.beta_scaling,
            limits: settings.static_limits,
            drive: false,
            multiples,
            places,
            sun_cycles: Vec::new(),
            layout,
            em2_inertia_kg_m2: model.em2().rotor_inertia_kg_m2(),
            ratios,
            scratch: Vec::with_capacity(layout.grid_len()),
            suns: Vec::with_capacity(layout.grid_len()),
            operating_points: 0,
        };
        builder.sun_cycles = builder
            .multiples
            .iter()
            .map(|&t| builder.sun_cycle(t))
            .collect();
        Ok(builder)
    }

    pub(crate) fn layout(&self) -> ControlLayout {
        self.layout
    }

    /// Fills `out` for a request; returns what is missing if no control is feasible. Under
    /// [`crate::OnUnfollowable::Drive`] such a request is driven instead with the largest
    /// wheel torque in its direction that some control delivers ([`StageBuilder::drive`]).
    /// `out.step` and `out.time_s` name the stage in errors.
    ///
    /// # Errors
    /// As [`StageBuilder::fill_exact`].
    pub(crate) fn fill(
        &mut self,
        request: &WheelRequest,
        dt_s: f64,
        out: &mut Stage,
    ) -> Result<Option<Shortfall>, EmsError> {
        out.undelivered_nm = 0.0;
        match self.fill_exact(request, dt_s, out)? {
            Some(shortfall) if self.drive => self.drive(request, dt_s, out, shortfall),
            other => Ok(other),
        }
    }

    /// Fills `out` with the largest wheel torque between 0 and the request's that some control
    /// delivers: the motors' torque limit (the torque shortfall's `available_nm`) if a control
    /// delivers it, else (the battery's limit, losses or a static limit bind first) found by
    /// bisection to the last bit (feasibility grows as the torque shrinks towards 0: less
    /// motor torque, battery power and stress). Returns `shortfall` when not even a zero torque
    /// can be delivered (an EM1 over-speed) or the request is not a drive torque.
    fn drive(
        &mut self,
        request: &WheelRequest,
        dt_s: f64,
        out: &mut Stage,
        shortfall: Shortfall,
    ) -> Result<Option<Shortfall>, EmsError> {
        let required = request.torque_nm;
        let at = |torque_nm: f64| WheelRequest {
            torque_nm,
            power_w: torque_nm * request.speed_rad_s,
            force_n: request.force_n * torque_nm / required,
            ..*request
        };
        if matches!(shortfall, Shortfall::Speed { .. }) || required.is_nan() || required <= 0.0 {
            return Ok(Some(shortfall));
        }
        let mut delivered = match shortfall {
            Shortfall::Torque { available_nm, .. } if available_nm > 0.0 => {
                (self.fill_exact(&at(available_nm), dt_s, out)?.is_none()).then_some(available_nm)
            }
            _ => None,
        };
        if delivered.is_none() {
            if self.fill_exact(&at(0.0), dt_s, out)?.is_some() {
                self.fill_exact(request, dt_s, out)?;
                return Ok(Some(shortfall));
            }
            // Bisection: `lo` is delivered, `hi` is not; 60 halvings reach the last bit.
            let (mut lo, mut hi) = (0.0, required);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                if self.fill_exact(&at(mid), dt_s, out)?.is_none() {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            self.fill_exact(&at(lo), dt_s, out)?;
            delivered = Some(lo);
        }
        let delivered = delivered.unwrap_or(0.0);
        out.undelivered_nm = required - delivered;
        Ok(None)
    }

    /// EM2's rotor kinetic energy in each ST2 position at wheel speed `w`, into `out`.
    fn kinetic(&self, w: f64, out: &mut Stage) {
        for (k, ratio) in self.ratios.iter().enumerate() {
            let w2 = ratio * w;
            out.em2_kinetic_j[k + 1] = 0.5 * self.em2_inertia_kg_m2 * w2 * w2;
        }
        out.em2_kinetic_j[0] = 0.0;
    }

    /// Fills `out` for exactly this request; returns what is missing if no control is feasible.
    /// `out.step` and `out.time_s` name the stage in errors.
    ///
    /// # Errors
    /// [`EmsError::Powertrain`] for a negative or non-finite wheel speed;
    /// [`EmsError::NonFinite`] naming the part, the quantity and the input if a stress, a
    /// damage increment or the battery energy of a control is NaN or infinite.
    pub(crate) fn fill_exact(
        &mut self,
        request: &WheelRequest,
        dt_s: f64,
        out: &mut Stage,
    ) -> Result<Option<Shortfall>, EmsError> {
        let n = self.layout.grid_len();
        out.request = *request;
        out.dt_s = dt_s;
        out.entries.clear();
        out.entries.resize(self.layout.count(), Entry::INFEASIBLE);
        out.forget_front();
        let w = request.speed_rad_s;
        // Consecutive predicted stages often share the speed: resolve the maps only if it moved.
        if self.slice.wheel_speed_rad_s().to_bits() != w.to_bits() {
            self.slice.set_wheel_speed(w)?;
        }
        self.kinetic(w, out);
        let (t_min, t_max) = match self.slice.em1_torque_limits_nm() {
            Ok(l) => l,
            Err(Infeasible::Em1OverSpeed {
                speed_rad_s,
                max_rad_s,
            }) => {
                return Ok(Some(Shortfall::Speed {
                    em1_speed_rad_s: speed_rad_s,
                    max_rad_s,
                    shortfall_rad_s: speed_rad_s - max_rad_s,
                }));
            }
            Err(_) => return Ok(Some(self.torque_shortfall(request)?)),
        };
        let torque = request.torque_nm;
        let mut feasible = 0usize;
        let mut battery_min_w = f64::INFINITY;
        // Neutral: EM1 closes the balance alone, recuperating down to its limit.
        let closing = self
            .slice
            .em1_torque_for_wheel_torque(torque + self.slice.neutral_drag_torque_nm());
        let neutral_torque = closing.max(t_min);
        let slice = &self.slice;
        let speeds = &mut out.machine_speeds_rad_s;
        *speeds = [0.0; 3];
        // The first non-finite value in control order (its index with it).
        let mut bad: Option<(usize, NonFinite)> = None;
        let mut record = |c: usize,
                          gear: St2Gear,
                          point: Result<OperatingPoint, Infeasible>,
                          entries: &mut [Entry]| match point {
            Ok(p) => {
                speeds[0] = p.em1.speed_rad_s;
                if gear != St2Gear::Neutral {
                    speeds[usize::from(gear.index())] = p.em2.speed_rad_s;
                }
                let energy_j = p.battery_power_w() * dt_s;
                // A NaN or an infinity would surface far away, as a NaN stage cost of the DP
                // (or, here, as a control silently infeasible): name it.
                if !energy_j.is_finite() && bad.is_none_or(|(first, _)| c < first) {
                    bad = Some((
                        c,
                        NonFinite {
                            part: 2,
                            quantity: "battery energy",
                            value: energy_j,
                            torque_nm: p.em1.torque_nm,
                            speed_rad_s: p.em1.speed_rad_s,
                        },
                    ));
                }
                entries[c] = Entry {
                    em1_torque_nm: p.em1.torque_nm,
                    energy_j,
                    em2_torque_nm: p.em2.torque_nm,
                    ..Entry::INFEASIBLE
                };
                feasible += 1;
            }
            Err(Infeasible::BatteryDischargeAboveMax { power_w, .. }) => {
                battery_min_w = battery_min_w.min(power_w);
            }
            Err(_) => {}
        };
        let mut points = 1u64;
        record(
            0,
            St2Gear::Neutral,
            slice.operating_point(torque, neutral_torque, St2Gear::Neutral),
            &mut out.entries,
        );
        // The grid of this stage: the lower limit, the multiples inside, the upper limit. EM1's
        // side of a control depends on its torque alone, so it is evaluated once for both
        // gears (`operating_point` is `em1_side` then `complete`: the same values).
        let gears = [St2Gear::First, St2Gear::Second]
            .map(|gear| (gear, slice.em2_torque_limits_nm(gear).is_ok()));
        // The multiples strictly inside the limits, a run of the ascending list, with their
        // places found once in `new`.
        let first = self.multiples.partition_point(|&t| t <= t_min);
        let inside = first..self.multiples.partition_point(|&t| t < t_max).max(first);
        let torques = std::iter::once((t_min, None))
            .chain(self.places[inside].iter().map(|p| (p.torque_nm(), Some(p))))
            .chain((t_max > t_min).then_some((t_max, None)));
        let any_gear = gears.iter().any(|&(_, open)| open);
        let run = Run { first };
        for (j, (t, place)) in torques
            .enumerate()
            .take(if any_gear { usize::MAX } else { 0 })
        {
            let em1 = match place {
                Some(place) => slice.em1_side_at(place),
                None => slice.em1_side(t),
            };
            for (g, &(gear, open)) in gears.iter().enumerate() {
                if !open {
                    continue;
                }
                let point = match &em1 {
                    Ok(em1) => slice.complete(torque, em1, gear),
                    Err(e) => Err(*e),
                };
                record(1 + g * n + j, gear, point, &mut out.entries);
                points += 1;
            }
        }
        self.operating_points += points;
        if let Some((_, b)) = bad {
            return Err(self.non_finite(out, b));
        }
        if feasible > 0 {
            return self.assess_run(out, Some(run));
        }
        Ok(Some(self.shortfall(request, battery_min_w)?))
    }

    /// The fatigue half of [`StageBuilder::fill`], for a stage whose feasible entries hold
    /// their operating points (torques, energy) and whose machine speeds are set: the damage
    /// increments and fatigue term of every feasible control, the static limits and the Pareto
    /// marks. It depends on the gear parts and the fatigue conventions only, so a stage filled
    /// for other parts is re-assessed for these without evaluating a map again
    /// ([`Ems::assess`]). Returns the static-limit shortfall of a stage left with no
    /// admissible control.
    ///
    /// # Errors
    /// [`EmsError::NonFinite`] naming the part, quantity and input of the first NaN or
    /// infinity.
    pub(crate) fn assess(&mut self, out: &mut Stage) -> Result<Option<Shortfall>, EmsError> {
        self.assess_run(out, None)
    }

    /// [`StageBuilder::assess`] of a stage filled by [`StageBuilder::fill_exact`] with the grid
    /// `run`: the grid torques after the lower limit are the multiples from index `run.first`
    /// on, whose sun's sides come from [`StageBuilder::sun_cycle`]'s values, found once in
    /// `new`, times the stage's load cycles (the same bits as [`StageBuilder::sun_side`]; a
    /// torque that is not that multiple's bits, or any torque when `run` is `None`, is
    /// evaluated as before).
    fn assess_run(
        &mut self,
        out: &mut Stage,
        run: Option<Run>,
    ) -> Result<Option<Shortfall>, EmsError> {
        let dt_s = out.dt_s;
        let scale = self.beta_scaling.factor(dt_s);
        let w1 = out.machine_speeds_rad_s[0];
        let n = self.layout.grid_len();
        let mut bad: Option<NonFinite> = None;
        // The load cycles of this stage: the sun's, and the pinion's per EM2 speed (neutral's
        // 0, then the gears').
        let sun_cycles = self.sun.cycles(w1, dt_s);
        let sun_root_cycles = self.sun_root.map(|r| r.cycles(w1, dt_s));
        let w2s = [
            0.0,
            out.machine_speeds_rad_s[1],
            out.machine_speeds_rad_s[2],
        ];
        let pinions = w2s.map(|w2| self.pinion_cycles(w2, dt_s));
        // The sun's side depends on EM1's torque alone: the first gear's, by grid index, serves
        // the second where the torque is the same bits.
        let mut suns = std::mem::take(&mut self.suns);
        suns.clear();
        suns.resize(n, None);
        // The controls that may be feasible: all, or neutral and each gear's run.
        for (c, e) in out.entries.iter_mut().enumerate() {
            if !e.is_feasible() {
                continue;
            }
            // EM2 stands in neutral (index 0 is EM1's speed).
            let g = self.layout.gear_index(c).min(2);
            let t1 = e.em1_torque_nm;
            let j = c.checked_sub(1).map(|k| k % n.max(1));
            // A multiple of the grid (index `run + j - 1`) with this torque's bits.
            let cycle = match (run, j) {
                (Some(Run { first, .. }), Some(j)) if j > 0 => self
                    .sun_cycles
                    .get(first + j - 1)
                    .filter(|s| s.torque_bits == t1.to_bits()),
                _ => None,
            };
            let sun = match (cycle, j.and_then(|j| suns.get_mut(j))) {
                (Some(cycle), _) => Side {
                    torque_nm: t1,
                    speed_rad_s: w1,
                    pitting: sun_cycles * cycle.pitting,
                    bending: sun_root_cycles.map_or(0.0, |n| n * cycle.bending),
                    over: cycle.over,
                },
                (None, Some(Some((bits, side)))) if *bits == t1.to_bits() => *side,
                (None, Some(slot)) => {
                    let side = self.sun_side(t1, w1, dt_s);
                    *slot = Some((t1.to_bits(), side));
                    side
                }
                (None, None) => self.sun_side(t1, w1, dt_s),
            };
            let pinion = self.pinion_side_at(e.em2_torque_nm, &pinions[g]);
            if let Some(b) = self.assess_entry(e, sun, pinion, scale)
                && bad.is_none()
            {
                bad = Some(b);
            }
        }
        self.suns = suns;
        if let Some(b) = bad {
            return Err(self.non_finite(out, b));
        }
        Ok(self.finish(out))
    }

    /// What of the sun's side of a grid torque `t1` does not depend on the speed: the damage of
    /// one load cycle of the flank and the root, and the static-limit bits.
    fn sun_cycle(&self, t1: f64) -> SunCycle {
        SunCycle {
            torque_bits: t1.to_bits(),
            pitting: self.sun.cycle_damage(t1),
            bending: self.sun_root.map_or(0.0, |r| r.cycle_damage(t1)),
            over: self.over_bits(
                self.sun,
                self.sun_root,
                t1,
                [Stage::SUN_FLANK, Stage::SUN_ROOT],
            ),
        }
    }

    /// The fatigue of a sun torque `t1` at EM1 speed `w1` over `dt_s`: pitting and bending
    /// increments and the static-limit bits (half of [`StageBuilder::assess`]'s per-control work;
    /// it depends on EM1's torque and speed only).
    #[inline]
    fn sun_side(&self, t1: f64, w1: f64, dt_s: f64) -> Side {
        self.side(
            self.sun,
            self.sun_root,
            t1,
            w1,
            dt_s,
            [Stage::SUN_FLANK, Stage::SUN_ROOT],
        )
    }

    /// The load cycles of the pinion's flank and root at EM2 speed `w2` over `dt_s`: what of
    /// [`StageBuilder::pinion_side`] does not depend on EM2's torque.
    fn pinion_cycles(&self, w2: f64, dt_s: f64) -> PinionCycles {
        PinionCycles {
            speed_rad_s: w2,
            flank: self.pinion.cycles(w2, dt_s),
            root: self.pinion_root.map(|r| r.cycles(w2, dt_s)),
        }
    }

    /// [`StageBuilder::pinion_side`] at EM2's torque `t2` and the speed of `cycles` (from
    /// [`StageBuilder::pinion_cycles`]), the same bits: the increments are the cycles times one
    /// cycle's damage ([`StepDamage::increment`]).
    #[inline(always)]
    fn pinion_side_at(&self, t2: f64, cycles: &PinionCycles) -> Side {
        Side {
            torque_nm: t2,
            speed_rad_s: cycles.speed_rad_s,
            pitting: cycles.flank * self.pinion.cycle_damage(t2),
            bending: match (self.pinion_root, cycles.root) {
                (Some(r), Some(n)) => n * r.cycle_damage(t2),
                _ => 0.0,
            },
            over: self.over_bits(
                self.pinion,
                self.pinion_root,
                t2,
                [Stage::PINION_FLANK, Stage::PINION_ROOT],
            ),
        }
    }

    /// The same for the pinion at EM2's torque `t2` and speed `w2`.
    #[inline]
    fn pinion_side(&self, t2: f64, w2: f64, dt_s: f64) -> Side {
        self.side(
            self.pinion,
            self.pinion_root,
            t2,
            w2,
            dt_s,
            [Stage::PINION_FLANK, Stage::PINION_ROOT],
        )
    }

    #[inline(always)]
    fn side(
        &self,
        flank: &StepDamage,
        root: Option<&StepDamage>,
        t: f64,
        w: f64,
        dt_s: f64,
        bits: [u8; 2],
    ) -> Side {
        Side {
            torque_nm: t,
            speed_rad_s: w,
            pitting: flank.increment(t, w, dt_s),
            bending: root.map_or(0.0, |s| s.increment(t, w, dt_s)),
            over: self.over_bits(flank, root, t, bits),
        }
    }

    /// The static-limit bits (`bits`: the flank's, the root's) of a part at torque `t`; none
    /// under [`StaticLimits::Ignore`].
    #[inline(always)]
    fn over_bits(
        &self,
        flank: &StepDamage,
        root: Option<&StepDamage>,
        t: f64,
        bits: [u8; 2],
    ) -> u8 {
        if self.limits == StaticLimits::Ignore {
            return 0;
        }
        let mut over = 0;
        if flank.is_overload(t) {
            over |= bits[0];
        }
        if root.is_some_and(|r| r.is_overload(t)) {
            over |= bits[1];
        }
        over
    }

    /// Writes a feasible entry's fatigue from its two sides; the first non-finite value, if
    /// any.
    #[inline]
    fn assess_entry(
        &self,
        e: &mut Entry,
        sun: Side,
        pinion: Side,
        scale: f64,
    ) -> Option<NonFinite> {
        let (sd, pd, sb, pb) = (sun.pitting, pinion.pitting, sun.bending, pinion.bending);
        let bad = if (sd + pd + sb + pb).is_finite() {
            None
        } else {
            non_finite_damage(
                [self.sun, self.pinion],
                [self.sun_root, self.pinion_root],
                [
                    (sun.torque_nm, sun.speed_rad_s),
                    (pinion.torque_nm, pinion.speed_rad_s),
                ],
                [sd, pd],
                [sb, pb],
            )
        };
        e.sun_damage = sd;
        e.pinion_damage = pd;
        e.sun_bending = sb;
        e.pinion_bending = pb;
        e.fatigue_sq = scale
            * self
                .flanks
                .step_term(sd, sun.torque_nm, pd, pinion.torque_nm);
        e.over_limits = sun.over | pinion.over;
        e.pareto = false;
        bad
    }

    /// The end of [`StageBuilder::assess`] on assessed entries: the static limits and the Pareto
    /// marks; the shortfall of a stage left with no admissible control.
    fn finish(&mut self, out: &mut Stage) -> Option<Shortfall> {
        let n = self.layout.grid_len();
        let check = self.limits != StaticLimits::Ignore;
        out.limit_bound = 0;
        out.overload = 0.0;
        out.forget_front();
        if check && out.entries.iter().any(|e| e.over_limits != 0) {
            // Which limits cut the stage's front: a control some weight might have chosen.
            out.mark_front(n, &mut self.scratch);
            out.limit_bound = 0;
            for &c in &out.front {
                if let Some(e) = out.entries.get(c as usize) {
                    out.limit_bound |= e.over_limits;
                }
            }
            if out.limit_bound == 0 {
                // No limit cut the front: the controls past a limit are all off it (so, if any
                // control is feasible, some is admissible, and `apply_limits` only makes those
                // infeasible), and a front (a strict partial order's maximal elements) does not
                // change when dominated members leave, so the first pass's marks are the
                // second's.
                for e in out.entries.iter_mut().filter(|e| e.over_limits != 0) {
                    e.energy_j = f64::INFINITY;
                }
                debug_assert!(out.entries.iter().all(|e| !e.pareto || e.is_feasible()));
                return None;
            }
            // A limit cut the front: it is marked again once the limits are applied.
            out.forget_front();
            for e in out.entries.iter_mut() {
                e.pareto = false;
            }
            if let Some(shortfall) = self.apply_limits(out) {
                return Some(shortfall);
            }
        }
        out.mark_front(n, &mut self.scratch);
        None
    }

    /// The error of a non-finite value `b` met in stage `out`.
    fn non_finite(&self, out: &Stage, b: NonFinite) -> EmsError {
        let part = self.parts.get(b.part);
        EmsError::NonFinite {
            part: ["ST1 sun", "ST2 pinion", "battery"][b.part.min(2)],
            file: part.and_then(|p| p.source_file()).map(Path::to_path_buf),
            quantity: b.quantity,
            value: b.value,
            step: out.step,
            time_s: out.time_s,
            dt_s: out.dt_s,
            torque_nm: b.torque_nm,
            speed_rad_s: b.speed_rad_s,
        }
    }

    /// Makes the controls past a static limit infeasible. If
    /// none is admissible: the shortfall of the least overload ([`StaticLimits::Enforce`]), or
    /// that control kept ([`StaticLimits::BestAdmissible`]).
    fn apply_limits(&self, out: &mut Stage) -> Option<Shortfall> {
        let admissible = out
            .entries
            .iter()
            .filter(|e| e.is_feasible() && e.over_limits == 0)
            .count();
        if admissible > 0 {
            for e in out.entries.iter_mut().filter(|e| e.over_limits != 0) {
                e.energy_j = f64::INFINITY;
            }
            return None;
        }
        // No admissible control: find the least overload (two passes, no allocation).
        let mut least: Option<(f64, Shortfall)> = None;
        for e in out.entries.iter().filter(|e| e.is_feasible()) {
            let r = self.overload(e.em1_torque_nm, e.em2_torque_nm);
            if least.is_none_or(|l| r.0 < l.0) {
                least = Some(r);
            }
        }
        let (ratio, shortfall) = least?;
        match self.limits {
            StaticLimits::BestAdmissible => {
                for e in out.entries.iter_mut() {
                    if e.is_feasible() && self.overload(e.em1_torque_nm, e.em2_torque_nm).0 > ratio
                    {
                        e.energy_j = f64::INFINITY;
                    }
                }
                out.overload = ratio;
                None
            }
            _ => {
                for e in out.entries.iter_mut() {
                    e.energy_j = f64::INFINITY;
                }
                Some(shortfall)
            }
        }
    }

    /// The highest stress over static strength of a control (EM1 torque `t1`, EM2 torque
    /// `t2`), with the limit it passes most.
    fn overload(&self, t1: f64, t2: f64) -> (f64, Shortfall) {
        overload(
            [self.sun, self.pinion],
            [self.sun_root, self.pinion_root],
            t1,
            t2,
        )
    }

    /// What is missing when no control is feasible: the battery's power if some control failed
    /// only on it (`battery_min_w`, the least such power; `inf` if none), else the torque.
    pub(crate) fn shortfall(
        &self,
        request: &WheelRequest,
        battery_min_w: f64,
    ) -> Result<Shortfall, EmsError> {
        if battery_min_w < f64::INFINITY {
            let available_w = self.model.battery().max_discharge_power_w;
            return Ok(Shortfall::Power {
                required_w: battery_min_w,
                available_w,
                shortfall_w: battery_min_w - available_w,
            });
        }
        self.torque_shortfall(request)
    }

    /// The most torque the motors give at the request's speed, and what is missing.
    fn torque_shortfall(&self, request: &WheelRequest) -> Result<Shortfall, EmsError> {
        let available_nm = available_torque_nm(self.model, &self.slice, request.speed_rad_s, true);
        Ok(Shortfall::Torque {
            required_nm: request.torque_nm,
            available_nm,
            shortfall_nm: request.torque_nm - available_nm,
        })
    }
}

/// The highest stress over static strength of torques `t1` on the sun and `t2` on the pinion
/// (flank steps `flank`, root steps `root`, sun first), with the limit passed most.
pub(crate) fn overload(
    flank: [&StepDamage; 2],
    root: [Option<&StepDamage>; 2],
    t1: f64,
    t2: f64,
) -> (f64, Shortfall) {
    let mut worst = (
        0.0,
        Shortfall::StaticLimit {
            part: 0,
            mode: FailureMode::Pitting,
            stress_mpa: 0.0,
            limit_mpa: f64::INFINITY,
        },
    );
    let modes = [
        (0u8, FailureMode::Pitting, Some(flank[0]), t1),
        (0, FailureMode::Bending, root[0], t1),
        (1, FailureMode::Pitting, Some(flank[1]), t2),
        (1, FailureMode::Bending, root[1], t2),
    ];
    for (part, mode, step, t) in modes {
        let Some(step) = step else { continue };
        let stress_mpa = step.stress_mpa(t);
        let limit_mpa = step.curve().static_limit_mpa();
        let r = stress_mpa / limit_mpa;
        if r > worst.0 {
            worst = (
                r,
                Shortfall::StaticLimit {
                    part,
                    mode,
                    stress_mpa,
                    limit_mpa,
                },
            );
        }
    }
    worst
}

/// Marks the Pareto front of each ST2 position in (energy, squared damage difference).
///
/// First a linear pass drops every control that a neighbour on the EM1 grid dominates (a front
/// member is dominated by nobody, so by no neighbour either); where energy and squared
/// difference are unimodal along the grid, which is the usual case, that already leaves the
/// front. The few survivors are then sorted by energy (then squared difference, then index)
/// and a control stays only if its squared difference is below that of every survivor before
/// it. Every control left out is dominated by a kept one (ties go to the lower index), so the
/// stepwise optimum over the front is the optimum over all controls, for every `beta >= 0` and
/// every state.
///
/// `front` is cleared and receives the marked controls, ascending.
pub(crate) fn mark_pareto(
    entries: &mut [Entry],
    n: usize,
    scratch: &mut Vec<(f64, f64, usize)>,
    front: &mut Vec<u32>,
) {
    front.clear();
    // Room for every control once, so that no later front allocates.
    front.reserve(entries.len());
    if let Some(neutral) = entries.first_mut() {
        neutral.pareto = neutral.is_feasible();
        if neutral.pareto {
            front.push(0);
        }
    }
    let key = |e: &Entry| (e.energy_j, e.fatigue_sq);
    // `a` dominates `b` weakly: no worse in both. An infeasible control (energy `+inf` or NaN)
    // dominates no feasible one, so the neighbours need no feasibility test.
    let dominates = |a: (f64, f64), b: (f64, f64)| a.0 <= b.0 && a.1 <= b.1;
    let none = (f64::INFINITY, f64::INFINITY);
    for base in [1, 1 + n] {
        let Some(block) = entries.get_mut(base..base + n) else {
            continue;
        };
        // The run from the first to the last feasible control (the rest dominates nothing and
        // is never marked).
        let lo = block
            .iter()
            .position(Entry::is_feasible)
            .unwrap_or(block.len());
        let hi = block
            .iter()
            .rposition(Entry::is_feasible)
            .map_or(lo, |k| k + 1);
        let Some(block) = block.get_mut(lo..hi) else {
            continue;
        };
        scratch.clear();
        // The neighbours outside the span are infeasible: they dominate nothing.
        let mut previous = none;
        let mut me = block.first().map_or(none, key);
        for j in 0..block.len() {
            let next = block.get(j + 1).map_or(none, key);
            // An exact tie goes to the left neighbour (the lower index).
            if me.0 < f64::INFINITY
                && !dominates(previous, me)
                && !(dominates(next, me) && next != me)
            {
                scratch.push((me.0, me.1, j));
            }
            previous = me;
            me = next;
        }
        // The survivors are usually in energy order already (unimodal energy along the grid
        // leaves one run); the sort is for the others.
        if !scratch.is_sorted_by(|a, b| survivor_order(a, b).is_le()) {
            scratch.sort_unstable_by(survivor_order);
        }
        let mut best = f64::INFINITY;
        let start = front.len();
        for &(_, dd2, j) in scratch.iter() {
            if dd2 < best {
                best = dd2;
                if let Some(e) = block.get_mut(j) {
                    e.pareto = true;
                    // Control indices fit in u32 (the DP caps the control count).
                    front.push((base + lo + j) as u32);
                }
            }
        }
        if let Some(block_front) = front.get_mut(start..) {
            block_front.sort_unstable();
        }
    }
}

/// The order of [`mark_pareto`]'s survivors: energy, then squared difference, then index.
fn survivor_order(a: &(f64, f64, usize), b: &(f64, f64, usize)) -> std::cmp::Ordering {
    a.0.total_cmp(&b.0)
        .then(a.1.total_cmp(&b.1))
        .then(a.2.cmp(&b.2))
}

/// The highest wheel torque at wheel speed `w` (slice resolved at `w`): EM1 and EM2 at their
/// motoring limits in the better gear, or EM1 alone in neutral (`with_em2 = false`: neutral only).
pub(crate) fn available_torque_nm(
    model: &Speed4e,
    slice: &Speed4eAtSpeed<'_>,
    w: f64,
    with_em2: bool,
) -> f64 {
    let output = |gear: &lifedrive_powertrain::Gear, input_speed: f64, torque: f64| {
        let loss = if input_speed == 0.0 {
            0.0
        } else {
            gear.loss_torque_nm().eval_clamped(input_speed, torque)
        };
        gear.ratio() * (torque - loss)
    };
    let Ok((_, t1)) = slice.em1_torque_limits_nm() else {
        return 0.0;
    };
    let Some(st1) = model.st1().gears().first() else {
        return 0.0;
    };
    let out1 = output(st1, st1.ratio() * w, t1);
    let mut best = out1 - slice.neutral_drag_torque_nm();
    if with_em2 {
        for (gear, g) in [St2Gear::First, St2Gear::Second]
            .into_iter()
            .zip(model.st2().gears())
        {
            if let Ok((_, t2)) = slice.em2_torque_limits_nm(gear) {
                best = best.max(out1 + output(g, g.ratio() * w, t2));
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn entry(energy_j: f64, dd: f64, feasible: bool) -> Entry {
        Entry {
            energy_j: if feasible { energy_j } else { f64::INFINITY },
            sun_damage: dd.max(0.0),
            pinion_damage: (-dd).max(0.0),
            fatigue_sq: dd * dd,
            ..Entry::INFEASIBLE
        }
    }

    proptest! {
        /// The two-pass front equals the brute-force one (ties to the lower index).
        #[test]
        fn pareto_marks_exactly_the_front(
            raw in proptest::collection::vec((0u8..20, -6i8..6, prop::bool::weighted(0.85)), 14)
        ) {
            let n = 7;
            let mut entries = vec![entry(0.0, 0.0, true)];
            entries.extend(raw.iter().map(|&(e, d, f)| entry(f64::from(e), f64::from(d), f)));
            let (mut scratch, mut front) = (Vec::new(), Vec::new());
            mark_pareto(&mut entries, n, &mut scratch, &mut front);
            prop_assert!(entries[0].pareto);
            let marked: Vec<u32> = (0..entries.len() as u32)
                .filter(|&c| entries[c as usize].pareto)
                .collect();
            prop_assert_eq!(&front, &marked);
            for base in [1, 1 + n] {
                for j in base..base + n {
                    let e = &entries[j];
                    let key = |e: &Entry| (e.energy_j, e.damage_difference().powi(2));
                    let dominated = (base..base + n).any(|i| {
                        let o = &entries[i];
                        i != j
                            && o.is_feasible()
                            && key(o).0 <= key(e).0
                            && key(o).1 <= key(e).1
                            && (key(o) != key(e) || i < j)
                    });
                    prop_assert_eq!(e.pareto, e.is_feasible() && !dominated, "entry {}", j);
                }
            }
        }
    }
}
