//! The one result type of every strategy.

use lifedrive_fatigue::FailureMode;
use serde::{Deserialize, Serialize};

use crate::settings::{Conventions, FlankAccounting, OnUnfollowable, StaticLimits};

/// What the steps driven under [`OnUnfollowable::Drive`] did not deliver of the cycle's request.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Undelivered {
    /// Steps driven with less wheel torque than the cycle asks.
    pub steps: usize,
    /// The largest wheel torque not delivered at one step, N m.
    pub max_torque_nm: f64,
    /// The wheel energy not delivered, `sum (torque short) x (wheel speed) x dt`, J.
    pub energy_j: f64,
}

impl Undelivered {
    /// Adds a stage's shortfall (nothing for a stage that delivers its request).
    pub(crate) fn add(&mut self, stage: &crate::Stage) {
        if stage.undelivered_nm != 0.0 {
            self.steps += 1;
            self.max_torque_nm = self.max_torque_nm.max(stage.undelivered_nm);
            self.energy_j += stage.undelivered_nm * stage.request.speed_rad_s * stage.dt_s;
        }
    }
}

/// Which strategy produced a result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum StrategyKind {
    /// DP over the whole cycle, stepwise fatigue cost (the paper's offline optimum).
    Dp,
    /// DP over the whole cycle with the accumulated damage difference as a state.
    DpAccumulated,
    /// Receding horizon with DP inside.
    Mpc,
    /// The instantaneous optimum of the same stage cost (with shift cost), no look-ahead.
    Greedy,
    /// EM2 always in neutral: EM1 alone drives (a single-motor car).
    Em1Only,
    /// A control sequence given by the caller.
    Given,
}

impl StrategyKind {
    /// A short name (`dp`, `dp_accumulated`, `mpc`, `greedy`, `em1_only`, `given`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Dp => "dp",
            Self::DpAccumulated => "dp_accumulated",
            Self::Mpc => "mpc",
            Self::Greedy => "greedy",
            Self::Em1Only => "em1_only",
            Self::Given => "given",
        }
    }
}

/// One step of a trajectory (all powers in W, positive motoring / discharging).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct StepRecord {
    /// Start time of the step, s.
    pub time_s: f64,
    /// Mean vehicle speed, m/s.
    pub speed_m_s: f64,
    /// Wheel speed, rad/s.
    pub wheel_speed_rad_s: f64,
    /// Requested wheel torque, N m.
    pub wheel_torque_nm: f64,
    /// Requested wheel power `M_req w`, W.
    pub wheel_power_w: f64,
    /// Index into the stage's table of the control applied.
    pub control: usize,
    /// ST2 position: 0 neutral, 1 first, 2 second.
    pub gear: u8,
    /// EM1 shaft torque, N m.
    pub em1_torque_nm: f64,
    /// EM1 speed, rad/s.
    pub em1_speed_rad_s: f64,
    /// EM2 shaft torque, N m (0 in neutral).
    pub em2_torque_nm: f64,
    /// EM2 speed, rad/s (0 in neutral).
    pub em2_speed_rad_s: f64,
    /// Battery terminal power of eq. (4), W.
    pub battery_power_w: f64,
    /// Losses of machines, inverters, gears and neutral drag, W.
    pub loss_power_w: f64,
    /// Friction-brake power (dissipated, `>= 0`), W.
    pub brake_power_w: f64,
    /// Auxiliary power, W.
    pub auxiliary_power_w: f64,
    /// Shift energy charged at the start of this step, J.
    pub shift_energy_j: f64,
    /// Contact stress of the ST1 sun, N/mm^2.
    pub sun_stress_mpa: f64,
    /// Contact stress of the ST2 pinion, N/mm^2.
    pub pinion_stress_mpa: f64,
    /// Pitting damage increment of the ST1 sun.
    pub sun_damage: f64,
    /// Pitting damage increment of the ST2 pinion.
    pub pinion_damage: f64,
    /// Root-bending damage increment of the ST1 sun (0 if not modelled).
    #[serde(default)]
    pub sun_bending_damage: f64,
    /// Root-bending damage increment of the ST2 pinion (0 if not modelled).
    #[serde(default)]
    pub pinion_bending_damage: f64,
}

/// Damage of a part per flank over the cycle.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FlankDamages {
    /// Drive flank (motoring torque).
    pub drive: f64,
    /// Coast flank (recuperating torque).
    pub coast: f64,
}

impl FlankDamages {
    /// The worse flank's damage (what limits the part).
    pub fn worst(&self) -> f64 {
        self.drive.max(self.coast)
    }

    /// Both flanks together (what eq. (14) balances).
    pub fn total(&self) -> f64 {
        self.drive + self.coast
    }

    /// The damage that sets the life under a flank accounting: the sum or the worse flank.
    pub fn accounted(&self, flanks: FlankAccounting) -> f64 {
        if flanks.life_sums_flanks() {
            self.total()
        } else {
            self.worst()
        }
    }

    pub(crate) fn add(&mut self, torque_nm: f64, damage: f64) {
        if torque_nm > 0.0 {
            self.drive += damage;
        } else if torque_nm < 0.0 {
            self.coast += damage;
        }
    }
}

/// One failure mode of a gear part over the cycle: damage, life and where its stresses sat.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModeResult {
    /// Damage per flank per cycle.
    pub damage: FlankDamages,
    /// Fatigue life of eq. (8) from this mode alone (flanks as the settings say), km; infinite
    /// without damage.
    pub life_km: f64,
    /// Highest stress, N/mm^2.
    pub max_stress_mpa: f64,
    /// The knee `S_D` of the mode's S-N curve, N/mm^2.
    pub endurance_mpa: f64,
    /// The static strength (the S-N curve's static limit), N/mm^2.
    pub static_limit_mpa: f64,
    /// Share of the damage (both flanks) from steps whose stress is below `S_D` (0 without
    /// damage).
    pub below_knee_share: f64,
    /// Steps whose stress is at or above `S_D`.
    pub steps_above_knee: usize,
    /// Steps at which this mode's static strength excluded a control of the stage's Pareto
    /// front, one some weight might have chosen without the limit ([`crate::Stage::limit_bound`]).
    pub steps_limit_bound: usize,
}

/// A gear part's damage and life over the cycle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartResult {
    /// The part's name (`st1_sun`, `st2_pinion`).
    pub name: String,
    /// Pitting damage per flank per cycle (the same as `pitting.damage`).
    pub damage: FlankDamages,
    /// The part's fatigue life, km: the shorter of its pitting and bending lives (infinite
    /// without damage).
    pub life_km: f64,
    /// Highest contact stress, N/mm^2 (the same as `pitting.max_stress_mpa`).
    pub max_stress_mpa: f64,
    /// The failure mode that sets `life_km`.
    pub limiting_mode: FailureMode,
    /// Flank pitting (ISO 6336-2).
    pub pitting: ModeResult,
    /// Tooth-root bending (ISO 6336-3), if the part models it.
    pub bending: Option<ModeResult>,
}

/// The outcome of one strategy on one cycle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EmsResult {
    /// The strategy.
    pub strategy: StrategyKind,
    /// The fatigue weight `beta`.
    pub beta: f64,
    /// The cycle's name.
    pub cycle: String,
    /// Cycle distance, km.
    pub distance_km: f64,
    /// One record per step.
    pub steps: Vec<StepRecord>,
    /// Energy drawn from the battery over the cycle (stages plus shifts), kWh.
    pub energy_kwh: f64,
    /// The same per 100 km.
    pub energy_kwh_per_100km: f64,
    /// Battery energy `sum P_batt dt + shift energy`, J.
    pub battery_energy_j: f64,
    /// Wheel energy `sum M_req w dt` (traction minus braking), J.
    pub wheel_energy_j: f64,
    /// Losses of machines, inverters, gears and drag, J.
    pub loss_energy_j: f64,
    /// Friction-brake energy, J.
    pub brake_energy_j: f64,
    /// Auxiliary energy, J.
    pub auxiliary_energy_j: f64,
    /// Shift energy, J.
    pub shift_energy_j: f64,
    /// Changes of ST2 position.
    pub shift_count: usize,
    /// `sum_k (dD_sun,k - dD_pinion,k)^2`: eq. (14) summed over the cycle as written (each
    /// part's increment on whichever flank it loads, no time-step factor).
    pub fatigue_deviation_sq: f64,
    /// The cost's fatigue term summed over the cycle, without `beta`: as
    /// `fatigue_deviation_sq` under the settings' flank accounting and `beta` scaling (equal
    /// to it under the defaults on 1 s steps).
    pub fatigue_term: f64,
    /// `D_sun - D_pinion` over the cycle (both flanks).
    pub damage_difference: f64,
    /// The stepwise objective, eq. (11) plus shift cost: `battery_energy_j + beta
    /// fatigue_term`, J.
    pub objective_j: f64,
    /// The accumulated objective: `battery_energy_j + beta damage_difference^2`, J.
    pub accumulated_objective_j: f64,
    /// The ST1 sun.
    pub sun: PartResult,
    /// The ST2 pinion.
    pub pinion: PartResult,
    /// `D_sun / D_pinion` of pitting, each part's damage accounted as its life (worse flank or
    /// summed flanks; infinite if the pinion takes none).
    pub damage_ratio: f64,
    /// Service life: the shorter of the two lives, km.
    pub service_life_km: f64,
    /// The part that limits it.
    pub limiting_part: String,
    /// The failure mode of the limiting part that sets it.
    pub limiting_mode: FailureMode,
    /// The fatigue conventions the result was computed under.
    pub conventions: Conventions,
    /// How the parts' static strengths bounded the problem.
    pub static_limits: StaticLimits,
    /// Steps with no admissible control, driven with the least overload
    /// ([`StaticLimits::BestAdmissible`]; 0 otherwise).
    pub overload_steps: usize,
    /// The largest stress over static strength among those steps (0 if none).
    pub max_overload: f64,
    /// What was done at a step the vehicle cannot follow (recorded with the result).
    #[serde(default)]
    pub on_unfollowable: OnUnfollowable,
    /// The shortfall of the steps driven with less than the cycle asks
    /// ([`OnUnfollowable::Drive`]; all 0 otherwise).
    #[serde(default)]
    pub undelivered: Undelivered,
    /// Wall-clock time of the strategy (stage tables excluded), s.
    pub runtime_s: f64,
    /// Wall-clock time of building the stage tables, s.
    pub tables_s: f64,
    /// Evaluations: the DP engine's `(state, control)` pairs (DP, accumulated DP including its
    /// energy-optimal reference run, MPC plus the operating points of its predicted stages), or
    /// the controls tried (greedy, EM1 only).
    pub evaluations: u64,
    /// Receding-horizon steps that fell back to a one-step solve (0 for the other strategies).
    pub fallbacks: usize,
    /// Receding-horizon controller time per solve (`None` for the other strategies).
    #[serde(default)]
    pub solve_times: Option<SolveTimes>,
    /// Threads the strategy's DP solves ran with ([`crate::EmsSettings::threads`], `None`
    /// resolved to the ambient pool's size); 1 for the baselines, which have no DP.
    #[serde(default)]
    pub threads: usize,
    /// Where the stage tables lived: kept ([`crate::TableStorage::Tables`], `steps` holds every
    /// step) or built block by block ([`crate::TableStorage::Streaming`], `steps` empty).
    #[serde(default)]
    pub storage: crate::TableStorage,
}

/// Controller time per receding-horizon solve: prediction, the predicted stages' tables and
/// the horizon DP (the plant's step is not included).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolveTimes {
    /// Solves in the run.
    pub solves: usize,
    /// Mean, s.
    pub mean_s: f64,
    /// Median, s.
    pub median_s: f64,
    /// 99th percentile (nearest rank), s.
    pub p99_s: f64,
    /// Slowest solve, s.
    pub max_s: f64,
}

impl SolveTimes {
    /// The statistics of `times_s` (sorted in place): nearest-rank 99th percentile, median the
    /// mean of the two middle values for an even count; all zero for no solve.
    pub(crate) fn of(times_s: &mut [f64]) -> Self {
        times_s.sort_unstable_by(f64::total_cmp);
        let n = times_s.len();
        let (Some(&first), Some(&max_s)) = (times_s.first(), times_s.last()) else {
            return Self {
                solves: 0,
                mean_s: 0.0,
                median_s: 0.0,
                p99_s: 0.0,
                max_s: 0.0,
            };
        };
        let at = |k: usize| times_s.get(k).copied().unwrap_or(first);
        let median_s = if n % 2 == 1 {
            at(n / 2)
        } else {
            0.5 * (at(n / 2 - 1) + at(n / 2))
        };
        let rank = (99 * n).div_ceil(100).max(1);
        Self {
            solves: n,
            mean_s: times_s.iter().sum::<f64>() / n as f64,
            median_s,
            p99_s: at(rank - 1),
            max_s,
        }
    }
}
