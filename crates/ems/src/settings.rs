//! Settings of the problem and of the strategies: plain structs with defaults and `validate()`.

use lifedrive_fatigue::{CurveOptions, MinerRule, StaticConvention};
use serde::{Deserialize, Serialize};

use crate::EmsError;
use crate::error::setting;
use crate::memory::StorageChoice;

/// Number of weight factors of eq. (20), `p = 0..=19`.
pub const PAPER_BETA_COUNT: usize = 20;

/// The fatigue weight `beta_p = 10^q` of eq. (20): `q = 2p` for `p <= 7`, `q = 0.5 p + 11` for
/// `7 < p <= 19` (so `beta_1 = 1e2`, `beta_14 = 1e18`, `beta_19 = 10^20.5`), on the paper's raw
/// scale (battery energy in J per step against squared damage increments per step).
///
/// # Errors
/// [`EmsError::Setting`] for `p > 19`.
pub fn paper_beta(p: usize) -> Result<f64, EmsError> {
    let q = match p {
        0..=7 => 2.0 * p as f64,
        8..=19 => 0.5 * p as f64 + 11.0,
        _ => return Err(setting("p", p, "an index of eq. (20) in 0..=19")),
    };
    Ok(10f64.powf(q))
}

/// All twenty weights of eq. (20), `beta_0 ..= beta_19`.
pub fn paper_betas() -> [f64; PAPER_BETA_COUNT] {
    let mut out = [0.0; PAPER_BETA_COUNT];
    for (p, b) in out.iter_mut().enumerate() {
        // p <= 19 by construction of the array.
        *b = paper_beta(p).unwrap_or(f64::NAN);
    }
    out
}

/// The cost of changing the ST2 position, charged at the start of the stage in which the new
/// position is engaged.
///
/// `E = constant_j + rotor_factor * max(0, 0.5 J_EM2 (w_new^2 - w_old^2))` for every change,
/// where `w_old` and `w_new` are EM2's speeds in the old and the new position at the stage's
/// wheel speed (0 in neutral) and `J_EM2` is EM2's rotor inertia from its map. Spinning EM2 up to
/// synchronise costs its kinetic energy; spinning it down is not credited (in neutral EM2 is off
/// and coasts down, and a downward synchronisation in gear is taken as dissipated), so a shift
/// and its reversal never pay for themselves. Both parts are energy drawn from the battery.
/// [`ShiftCost::NONE`] gives the paper's stateless problem.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ShiftCost {
    /// Energy per change of position, J (the shift actuator). Default 50 J.
    pub constant_j: f64,
    /// Multiplier of EM2's synchronisation energy: 1 counts it fully (default), 0 ignores it.
    pub rotor_factor: f64,
}

impl Default for ShiftCost {
    fn default() -> Self {
        Self {
            constant_j: 50.0,
            rotor_factor: 1.0,
        }
    }
}

impl ShiftCost {
    /// No shift cost: the paper's stateless problem.
    pub const NONE: Self = Self {
        constant_j: 0.0,
        rotor_factor: 0.0,
    };

    /// Whether both parts are zero.
    pub fn is_zero(&self) -> bool {
        self.constant_j == 0.0 && self.rotor_factor == 0.0
    }

    /// Checks both fields.
    ///
    /// # Errors
    /// [`EmsError::Setting`] for a negative or non-finite field.
    pub fn validate(&self) -> Result<(), EmsError> {
        for (field, v) in [
            ("shift.constant_j", self.constant_j),
            ("shift.rotor_factor", self.rotor_factor),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(setting(field, v, "finite and >= 0"));
            }
        }
        Ok(())
    }

    /// The cost of changing from a position whose EM2 kinetic energy is `old_j` to one with
    /// `new_j` (0 if the position does not change).
    #[inline(always)]
    pub(crate) fn cost_j(&self, same: bool, old_j: f64, new_j: f64) -> f64 {
        if same {
            0.0
        } else {
            self.constant_j + self.rotor_factor * (new_j - old_j).max(0.0)
        }
    }
}

/// How the damage of a part's two flanks is accounted for, in its life and in the fatigue term
/// of the stepwise cost.
///
/// Motoring loads the drive flanks, recuperation the coast flanks: different surfaces, each
/// with its own damage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum FlankAccounting {
    /// The life of a part is set by its worse flank; the cost's fatigue term is eq. (14) with
    /// each part's increment on whichever flank it loads. The default (the behaviour before
    /// the conventions were settings); it mixes the two views.
    #[default]
    WorseFlankLife,
    /// The worse flank throughout: the life as [`FlankAccounting::WorseFlankLife`], and the cost
    /// balances flank by flank, `sum_f (dD_sun,f - dD_pinion,f)^2` (a step loading the sun's
    /// drive flank and the pinion's coast flank costs `dD_sun^2 + dD_pinion^2`).
    WorseFlank,
    /// The paper's eqs. (8) and (14) as written: a part's damage is the sum over its flanks, in
    /// the life and in the cost.
    SummedFlanks,
}

impl FlankAccounting {
    /// A short name (`worse-flank-life`, `worse-flank`, `summed-flanks`).
    pub fn name(self) -> &'static str {
        match self {
            Self::WorseFlankLife => "worse-flank-life",
            Self::WorseFlank => "worse-flank",
            Self::SummedFlanks => "summed-flanks",
        }
    }

    /// Whether a part's life uses the sum of its flanks (otherwise the worse flank).
    pub fn life_sums_flanks(self) -> bool {
        matches!(self, Self::SummedFlanks)
    }

    /// The fatigue term of one step for increments `sun` on the flank of `sun_torque_nm`'s sign
    /// and `pinion` on the flank of `pinion_torque_nm`'s sign.
    #[inline]
    pub fn step_term(
        self,
        sun: f64,
        sun_torque_nm: f64,
        pinion: f64,
        pinion_torque_nm: f64,
    ) -> f64 {
        // The flanks' signs matter only to the worse-flank rule: the default never reads them.
        let opposite = || {
            (sun_torque_nm > 0.0 && pinion_torque_nm < 0.0)
                || (sun_torque_nm < 0.0 && pinion_torque_nm > 0.0)
        };
        match self {
            Self::WorseFlank if opposite() => sun * sun + pinion * pinion,
            _ => (sun - pinion) * (sun - pinion),
        }
    }
}

/// How `beta` relates to the length of a step.
///
/// Per step the battery energy and a damage increment both grow with the step length `dt`, so
/// the squared increment grows as `dt^2`: summed over a cycle, the raw fatigue term scales with
/// `dt` while the energy does not.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum BetaScaling {
    /// `beta` multiplies the squared increments as they are (the paper, on 1 s steps). The
    /// default.
    #[default]
    Raw,
    /// `beta (1 s / dt)` multiplies them, so that `beta` keeps its meaning on other steps (the
    /// same as [`BetaScaling::Raw`] on 1 s steps).
    PerSecond,
}

impl BetaScaling {
    /// A short name (`raw`, `per-second`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Raw => "raw",
            Self::PerSecond => "per-second",
        }
    }

    /// The factor applied to a step's squared increments.
    #[inline]
    pub fn factor(self, dt_s: f64) -> f64 {
        match self {
            Self::Raw => 1.0,
            Self::PerSecond => 1.0 / dt_s,
        }
    }
}

/// The modelling conventions of the fatigue results: each a setting, each reported with every
/// result.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Conventions {
    /// Miner's rule below the knee, for both parts and both failure modes. Default elementary
    /// (cycles below the knee still damage, which the optimiser must see: `docs/fatigue.md`).
    pub miner: MinerRule,
    /// Where the static limit of each S-N curve sits (and so the finite-life slope). Default
    /// [`StaticConvention::ProportionalToEndurance`].
    pub static_convention: StaticConvention,
    /// Worse flank or summed flanks, in the life and the cost.
    pub flanks: FlankAccounting,
    /// Time-step scaling of `beta`.
    pub beta_scaling: BetaScaling,
}

impl Conventions {
    /// The S-N curve options of the fatigue crate.
    pub fn curve_options(&self) -> CurveOptions {
        CurveOptions {
            miner: self.miner,
            static_convention: self.static_convention,
        }
    }

    /// A short label, `miner/static/flanks/beta` (e.g. `elementary/proportional/worse-flank-life/raw`).
    pub fn label(&self) -> String {
        format!(
            "{}/{}/{}/{}",
            miner_name(self.miner),
            static_name(self.static_convention),
            self.flanks.name(),
            self.beta_scaling.name()
        )
    }
}

/// A short name of a Miner variant (`original`, `elementary`, `haibach`, `iso-long-life`).
pub fn miner_name(rule: MinerRule) -> &'static str {
    match rule {
        MinerRule::Original => "original",
        MinerRule::Elementary => "elementary",
        MinerRule::Haibach => "haibach",
        MinerRule::IsoLongLife => "iso-long-life",
    }
}

/// A short name of a static convention (`proportional`, `iso-method-b`).
pub fn static_name(convention: StaticConvention) -> &'static str {
    match convention {
        StaticConvention::ProportionalToEndurance => "proportional",
        StaticConvention::UnityInfluenceFactors => "iso-method-b",
    }
}

/// What happens to controls whose stress passes a part's static strength (flank: the pitting
/// curve's static limit; root: the bending curve's, ISO 6336-3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum StaticLimits {
    /// Such controls are infeasible in every strategy; a step with no admissible control is an
    /// error naming the step (the default).
    #[default]
    Enforce,
    /// As [`StaticLimits::Enforce`], but a step with no admissible control keeps the controls
    /// of least overload (stress over limit) and the result reports the shortfall.
    BestAdmissible,
    /// No limit: stresses past the static strength still damage along the finite-life line
    /// (the behaviour before the limits were part of the problem).
    Ignore,
}

impl StaticLimits {
    /// A short name (`enforce`, `best-admissible`, `ignore`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Enforce => "enforce",
            Self::BestAdmissible => "best-admissible",
            Self::Ignore => "ignore",
        }
    }
}

/// What the strategies do at a step the vehicle cannot follow (the wheels ask more torque than
/// the motors give, the battery more power than its limit, or every control passes a static
/// limit): a setting of the problem, [`crate::Ems::with_on_unfollowable`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum OnUnfollowable {
    /// The step is an error naming it and the shortfall (the default).
    #[default]
    Error,
    /// The step is driven with the largest wheel torque the powertrain can deliver in the
    /// requested direction (at the step's speed, every admissible control of that torque
    /// kept), and the result counts the shortfall: the steps, the largest torque and the wheel
    /// energy not delivered ([`crate::EmsResult::undelivered`]). The cycle's speed trace is
    /// kept as recorded (the vehicle is taken to catch up), so the other steps are unchanged.
    /// Chosen over "the admissible control nearest the request" because it needs no metric
    /// between controls of different motors and gears, and it is what a driver gets with the
    /// pedal down. An EM1 over-speed stays an error: no torque makes the wheels turn slower.
    Drive,
}

impl OnUnfollowable {
    /// A short name (`error`, `drive`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Error => "error",
            Self::Drive => "drive",
        }
    }
}

/// How the problem is discretised and which conventions it follows: what the stage tables
/// depend on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EmsSettings {
    /// Step of EM1's torque grid, N m (default 4). At each stage the grid is every multiple of
    /// the step strictly inside EM1's torque limits at that speed, plus both limits.
    pub em1_step_nm: f64,
    /// The fatigue conventions (Miner, static limit, flanks, `beta` scaling).
    pub conventions: Conventions,
    /// The parts' static strengths as bounds of the problem.
    pub static_limits: StaticLimits,
    /// Threads of every DP solve (DP, accumulated DP, the beta sweep, the MPC's horizon
    /// problems). `None` (default): the ambient rayon pool, all cores unless
    /// `RAYON_NUM_THREADS` says otherwise; `Some(1)`: strictly serial. Results are
    /// bit-identical for any count; each records the count it ran with
    /// ([`crate::EmsResult::threads`]).
    pub threads: Option<usize>,
    /// Bytes a run over a whole cycle may hold; the strategies choose their storage from it
    /// ([`crate::Ems::memory_plan`]). `None` (default):
    /// [`crate::default_memory_budget_bytes`], a quarter of the machine's memory.
    pub memory_budget_bytes: Option<u64>,
    /// Which storage the strategies may choose: [`StorageChoice::Auto`] (default) keeps the
    /// stage tables when they fit the budget and streams them otherwise.
    pub storage: StorageChoice,
    /// Steps per block of the streaming storage: the tables of one block are held at a time
    /// (default [`crate::STREAMING_BLOCK`], about 14 MB on the default grid). Results do not
    /// depend on it.
    pub streaming_block_steps: usize,
}

impl Default for EmsSettings {
    fn default() -> Self {
        Self {
            em1_step_nm: 4.0,
            conventions: Conventions::default(),
            static_limits: StaticLimits::default(),
            threads: None,
            memory_budget_bytes: None,
            storage: StorageChoice::Auto,
            streaming_block_steps: crate::memory::STREAMING_BLOCK,
        }
    }
}

impl EmsSettings {
    /// Parses and validates settings from RON text (fields left out take their defaults);
    /// `source` names the origin in errors.
    ///
    /// # Errors
    /// [`EmsError::SettingsFile`] with the line and column of a syntax error, an unknown
    /// field, or an invalid setting (then the setting's own position).
    pub fn from_ron_str(text: &str, source: &std::path::Path) -> Result<Self, EmsError> {
        let at = |line: usize, column: usize, message: String| EmsError::SettingsFile {
            path: source.to_owned(),
            line,
            column,
            message,
        };
        let settings: Self = ron::from_str(text)
            .map_err(|e| at(e.span.start.line, e.span.start.col, e.code.to_string()))?;
        settings.validate().map_err(|e| {
            let position = match &e {
                EmsError::Setting { field, .. } => lifedrive_load::locate(text, field),
                _ => None,
            }
            .unwrap_or(lifedrive_load::Position { line: 1, column: 1 });
            at(position.line, position.column, e.to_string())
        })?;
        Ok(settings)
    }

    /// The default settings with another EM1 grid step.
    pub fn with_em1_step(em1_step_nm: f64) -> Self {
        Self {
            em1_step_nm,
            ..Self::default()
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`EmsError::Setting`] naming the field.
    pub fn validate(&self) -> Result<(), EmsError> {
        if !(self.em1_step_nm.is_finite() && self.em1_step_nm > 0.0) {
            return Err(setting("em1_step_nm", self.em1_step_nm, "finite and > 0"));
        }
        if self.threads == Some(0) {
            return Err(setting("threads", 0, "at least 1 (or left out: all cores)"));
        }
        if self.streaming_block_steps == 0 {
            return Err(setting("streaming_block_steps", 0, "at least 1"));
        }
        if self.memory_budget_bytes == Some(0) {
            return Err(setting(
                "memory_budget_bytes",
                0,
                "a positive number of bytes (or left out: a quarter of the machine's memory)",
            ));
        }
        Ok(())
    }

    /// The thread count the DP solves run with: `threads`, or for `None` the ambient rayon
    /// pool's size (`RAYON_NUM_THREADS` if set, else the machine's cores).
    pub fn resolved_threads(&self) -> usize {
        self.threads.unwrap_or_else(ambient_threads)
    }

    /// The memory budget in bytes: `memory_budget_bytes`, or for `None`
    /// [`crate::default_memory_budget_bytes`].
    pub fn resolved_memory_budget(&self) -> u64 {
        self.memory_budget_bytes
            .unwrap_or_else(crate::memory::default_memory_budget_bytes)
    }
}

/// The size rayon gives its global pool: `RAYON_NUM_THREADS` if it is a positive number, else
/// the available parallelism (1 if unknown).
fn ambient_threads() -> usize {
    std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .filter(|&n| n > 0)
        .or_else(|| std::thread::available_parallelism().ok().map(usize::from))
        .unwrap_or(1)
}

/// The weights of one optimisation: the fatigue weight and the shift cost.
///
/// Neither enters the stage tables, so one set of tables serves any number of weights.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Weights {
    /// `beta` of eq. (11) on the paper's raw scale (see [`paper_beta`]). Default `beta_1 = 1e2`.
    pub beta: f64,
    /// The cost of a change of ST2 position.
    pub shift: ShiftCost,
}

impl Default for Weights {
    fn default() -> Self {
        Self {
            beta: 1e2,
            shift: ShiftCost::default(),
        }
    }
}

impl Weights {
    /// The weight `beta` with the default shift cost.
    pub fn beta(beta: f64) -> Self {
        Self {
            beta,
            ..Self::default()
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`EmsError::Setting`] for a negative or non-finite `beta` or a bad shift cost.
    pub fn validate(&self) -> Result<(), EmsError> {
        if !(self.beta.is_finite() && self.beta >= 0.0) {
            return Err(setting("beta", self.beta, "finite and >= 0"));
        }
        self.shift.validate()
    }
}

/// Which damage the accumulated formulation balances.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum DamageMeasure {
    /// Both flanks together (the default), as eq. (14) counts each step's increment.
    #[default]
    BothFlanks,
    /// The drive flanks only (motoring torque).
    DriveFlanks,
}

/// The second formulation: the accumulated damage difference as a continuous state.
///
/// The state is `s = Delta / scale` with `Delta_k = sum_{i<k} (dD_sun,i - dD_pinion,i)` (of the
/// drive flanks or of both, [`DamageMeasure`]), on a
/// uniform grid of `grid_points` over `[-1, 1]`; the terminal cost is `beta Delta_N^2` and the
/// stage cost the battery energy plus the shift cost. `scale` is `band_factor` times the largest
/// `|Delta_k|` along the energy-optimal trajectory (`beta = 0`), so the grid covers every
/// trajectory that is no more unbalanced than `band_factor` times the energy optimum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AccumulatedSettings {
    /// Points of the state grid (odd, so that 0 is a node). Default 121.
    pub grid_points: usize,
    /// Width of the grid relative to the energy optimum's imbalance (> 1). Default 1.5.
    pub band_factor: f64,
    /// Which damage is balanced. Default: both flanks, as eq. (14).
    pub measure: DamageMeasure,
}

impl Default for AccumulatedSettings {
    fn default() -> Self {
        Self {
            grid_points: 121,
            band_factor: 1.5,
            measure: DamageMeasure::BothFlanks,
        }
    }
}

impl AccumulatedSettings {
    /// Checks every field.
    ///
    /// # Errors
    /// [`EmsError::Setting`] naming the field.
    pub fn validate(&self) -> Result<(), EmsError> {
        if self.grid_points < 3 || self.grid_points.is_multiple_of(2) {
            return Err(setting(
                "accumulated.grid_points",
                self.grid_points,
                "an odd number >= 3 (0 must be a node)",
            ));
        }
        if !(self.band_factor.is_finite() && self.band_factor > 1.0) {
            return Err(setting(
                "accumulated.band_factor",
                self.band_factor,
                "finite and > 1",
            ));
        }
        Ok(())
    }
}

/// How the receding-horizon controller predicts the wheel request over its horizon.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Prediction {
    /// Eqs. (18)-(19): the wheel torque decays exponentially from the current request with the
    /// time constant of the table (the paper's by default).
    ExpDecay {
        /// `T_d` against `|M_req|` (thresholds in N m at the wheel).
        table: lifedrive_mpc::DecayTable,
        /// How the speed over the horizon follows.
        speed: SpeedPrediction,
    },
    /// The true future requests (an oracle, for studies).
    PerfectPreview,
    /// The current request held over the horizon.
    HoldLast,
    /// A forecast of the vehicle speed (constant or decaying acceleration, a fitted Markov chain
    /// or ARX model, ...: any [`lifedrive_mpc::PredictorSpec`]) over the measured mean speeds of
    /// the steps, from which each predicted stage's wheel request follows through the vehicle's
    /// road load (eqs. 1-2) at the current grade, with the acceleration
    /// `(v_{i+1} - v_{i-1}) / (2 dt)` of the predicted speeds (centred difference of the steps'
    /// mean speeds; `v_{-1}` is the last measured step before the current one). Fit the trained
    /// ones on trips that are not evaluated ([`crate::fit_speed_predictor`] on the training
    /// trips of [`crate::trip_speeds`]).
    Speed(lifedrive_mpc::PredictorSpec),
    /// A forecast of the cycle's sampled speeds (the points where its steps join, the speeds
    /// of the cycle file) rather than the steps' mean speeds: each predicted stage is the step
    /// between two consecutive predicted samples, its mean speed `(v_i + v_{i+1}) / 2` and
    /// acceleration `(v_{i+1} - v_i) / dt` exactly as a recorded cycle's steps are formed, so a
    /// forecast that is right gives the true requests. The measured samples are recovered from
    /// the measured stages (the acceleration from their wheel force through eq. 1). Fit the
    /// trained ones on the sampled speeds of trips that are not evaluated
    /// ([`crate::fit_speed_predictor`] on the training trips of [`crate::trip_sample_speeds`]).
    SampleSpeed(lifedrive_mpc::PredictorSpec),
    /// [`Prediction::SampleSpeed`] whose first predicted stages are built for the expected
    /// cost under the forecast's uncertainty rather than for the forecast alone: the stage's
    /// table is the weighted mean, per control, of the tables of a few speed scenarios around
    /// the forecast (the stage cost is nonlinear in the request, so the table of the mean
    /// speed is not the mean of the tables). See [`StageScenarios`] for the scenarios and the
    /// conventions.
    SampleSpeedScenarios {
        /// The sampled-speed forecaster (the scenarios' centre).
        spec: lifedrive_mpc::PredictorSpec,
        /// The scenarios of the first predicted stages.
        scenarios: StageScenarios,
    },
    /// [`Prediction::SampleSpeed`] over weighted scenarios of the whole speed path: the
    /// controller solves the horizon once per scenario and takes the first control of the
    /// least expected cost (the mean of the scenarios' cost-to-go after the first step, which
    /// is the measured one in all; [`lifedrive_mpc::Predictor::scenario_weights`]). See
    /// [`SpeedPaths`] for the scenarios.
    SampleSpeedPaths {
        /// The sampled-speed forecaster (the scenarios' centre).
        spec: lifedrive_mpc::PredictorSpec,
        /// The scenarios around its forecast.
        paths: SpeedPaths,
    },
    /// [`Prediction::SampleSpeedPaths`] whose scenarios are recorded forecast-error paths
    /// rather than Gaussian points along one direction: each scenario moves the forecast by
    /// one representative path with its own weight (e.g. the train trips' errors clustered
    /// with [`lifedrive_mpc::cluster_paths`]), so a skewed error (braking sharper than
    /// accelerating) keeps its skew. See [`EmpiricalPaths`].
    SampleSpeedEmpiricalPaths {
        /// The sampled-speed forecaster (the scenarios' centre).
        spec: lifedrive_mpc::PredictorSpec,
        /// The weighted paths added to its forecast.
        paths: EmpiricalPaths,
    },
}

/// The speed scenarios of a [`Prediction::SampleSpeedEmpiricalPaths`] horizon.
///
/// Scenario `k` moves every forecast sample `i = 1, 2, ...` steps ahead to
/// `max(0, max(0, v_i) + scale x path_k[i - 1])` (beyond the path's length its last value
/// holds), with probability `weight_k`. Convention: a path is the recorded speed less the
/// forecast clipped at 0 (what [`crate::sample_forecast_residuals`] returns), so the scenario
/// with `scale` = 1 replays a recorded error; a `scale` below 1 tempers every scenario toward
/// the forecast. Each scenario costs a horizon solve and its tables.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct EmpiricalPaths {
    /// The paths (m/s, entry `i` the offset `i + 1` steps ahead) and their weights: at least
    /// two, weights positive and summing to 1.
    pub scenarios: Vec<lifedrive_mpc::WeightedPath>,
    /// The factor on every path, in [0, 1] usually. Default 1 (the paths as recorded).
    pub scale: f64,
    /// A scenario the vehicle cannot follow from a state (a recorded error added to another
    /// forecast may ask more than the motors give): left out there, the others renormalised
    /// ([`lifedrive_mpc::InfeasibleScenario::Skip`], the default), or the state infeasible.
    pub infeasible: lifedrive_mpc::InfeasibleScenario,
}

impl Default for EmpiricalPaths {
    fn default() -> Self {
        Self {
            scenarios: Vec::new(),
            scale: 1.0,
            infeasible: lifedrive_mpc::InfeasibleScenario::Skip,
        }
    }
}

impl EmpiricalPaths {
    /// Checks that there are at least two scenarios, each path not empty and finite, the
    /// weights positive and summing to 1 (within 1e-9), and the scale finite and not negative.
    ///
    /// # Errors
    /// [`EmsError::Setting`] naming the field.
    pub fn validate(&self) -> Result<(), EmsError> {
        if self.scenarios.len() < 2 {
            return Err(setting(
                "paths.scenarios",
                format!("{} scenarios", self.scenarios.len()),
                "at least 2 weighted paths (one is a point forecast)",
            ));
        }
        for (k, s) in self.scenarios.iter().enumerate() {
            if !(s.weight.is_finite() && s.weight > 0.0) {
                return Err(setting(
                    format!("paths.scenarios[{k}].weight"),
                    s.weight,
                    "a finite weight > 0",
                ));
            }
            if s.path.is_empty() {
                return Err(setting(
                    format!("paths.scenarios[{k}].path"),
                    "[]",
                    "the offset of at least the first step ahead",
                ));
            }
            if let Some(i) = s.path.iter().position(|x| !x.is_finite()) {
                return Err(setting(
                    format!("paths.scenarios[{k}].path[{i}]"),
                    s.path[i],
                    "a finite offset, m/s",
                ));
            }
        }
        let sum: f64 = self.scenarios.iter().map(|s| s.weight).sum();
        if (sum - 1.0).abs() > 1e-9 {
            return Err(setting(
                "paths.scenarios[..].weight",
                format!("{sum} in sum"),
                "weights summing to 1",
            ));
        }
        if !(self.scale.is_finite() && self.scale >= 0.0) {
            return Err(setting("paths.scale", self.scale, "a finite scale >= 0"));
        }

        Ok(())
    }
}

/// The speed scenarios of a [`Prediction::SampleSpeedPaths`] horizon.
///
/// Scenario `k` moves every forecast sample `i = 1, 2, ...` steps ahead to
/// `max(0, v_i + z_k offset_m_s[i - 1])` (beyond the offsets' length the last one holds), where
/// `(z_k, w_k)` are the Gauss-Hermite points and weights of the standard normal ([`points`] of
/// them): one direction of error, fully correlated over the horizon, whose spread at step `i`
/// is `offset_m_s[i - 1]`. Estimate it on training trips with
/// [`crate::sample_forecast_spread`] (the root-mean-square forecast error of each step ahead),
/// times a scale. Each scenario costs a horizon solve and its tables.
///
/// [`points`]: SpeedPaths::points
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SpeedPaths {
    /// The offset of the forecast sample 1, 2, ... steps ahead at `z = 1`, m/s.
    pub offset_m_s: Vec<f64>,
    /// Gauss-Hermite points: 3 or 5. Default 3.
    pub points: usize,
}

impl Default for SpeedPaths {
    fn default() -> Self {
        Self {
            offset_m_s: Vec::new(),
            points: 3,
        }
    }
}

impl SpeedPaths {
    /// Checks the point count (3 or 5) and that the offsets are finite, not negative and not
    /// empty.
    ///
    /// # Errors
    /// [`EmsError::Setting`] naming the field.
    pub fn validate(&self) -> Result<(), EmsError> {
        if !matches!(self.points, 3 | 5) {
            return Err(setting(
                "paths.points",
                self.points,
                "3 or 5 Gauss-Hermite points",
            ));
        }
        if self.offset_m_s.is_empty() {
            return Err(setting(
                "paths.offset_m_s",
                "[]",
                "the offset of at least the first step ahead",
            ));
        }
        if let Some(i) = self
            .offset_m_s
            .iter()
            .position(|s| !(s.is_finite() && *s >= 0.0))
        {
            return Err(setting(
                format!("paths.offset_m_s[{i}]"),
                self.offset_m_s[i],
                "a finite offset >= 0 m/s",
            ));
        }
        Ok(())
    }
}

/// The speed scenarios of the first predicted stages of a
/// [`Prediction::SampleSpeedScenarios`] horizon.
///
/// Predicted stage `i` (`1..=spread_m_s.len()`) runs from the forecast sample `v_{i-1}` (for
/// `i = 1` the measured one) to `v_i`; scenario `k` moves its end sample to
/// `max(0, v_i + z_k spread_m_s[i - 1])` with the start held, where `(z_k, w_k)` are the
/// Gauss-Hermite points and weights of the standard normal (`points` of them), so the spread is
/// that of the forecast error of the stage's increment `v_i - v_{i-1}` (for the first stage,
/// exactly the error of the first predicted sample; estimate it on training trips with
/// [`crate::sample_increment_spread`]). Conventions: a control infeasible at the forecast
/// (the `z = 0` scenario, or the scenario closest to it) stays infeasible; a control
/// feasible at the forecast takes, in a scenario where it is infeasible or has another EM1
/// torque (the grid moves with the speed's torque limits), what [`ScenarioGap`] says;
/// energy, damage increments and the fatigue term are averaged,
/// the torques, limits and rotor energies are the forecast's, and the Pareto marks are
/// recomputed on the means. Later stages are built from the forecast alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StageScenarios {
    /// The standard deviation of the forecast error of each of the first stages' increment,
    /// m/s, the first predicted stage's first. Its length is the number of stages so built.
    pub spread_m_s: Vec<f64>,
    /// Gauss-Hermite points per stage: 1 (the forecast alone), 3 or 5. Default 3.
    pub points: usize,
    /// A scenario in which a control feasible at the forecast is not (default
    /// [`ScenarioGap::Forecast`]).
    pub gap: ScenarioGap,
}

/// What a control feasible at the forecast takes in a scenario of [`StageScenarios`] where it
/// is infeasible (or its EM1 grid point has another torque).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ScenarioGap {
    /// The forecast's values stand in for that scenario (the default: the weights stay those
    /// of the normal, and the controller re-plans that stage once its speed is measured).
    #[default]
    Forecast,
    /// That scenario is left out and the other weights renormalised (a control that fails
    /// at high demand looks as cheap as at low demand).
    Skip,
    /// The control is infeasible in the expected stage (a control must serve every scenario).
    Infeasible,
}

impl Default for StageScenarios {
    fn default() -> Self {
        Self {
            spread_m_s: Vec::new(),
            points: 3,
            gap: ScenarioGap::default(),
        }
    }
}

impl StageScenarios {
    /// The Gauss-Hermite points `z_k` and weights `w_k` (summing to 1) of the standard
    /// normal for `points` = 1, 3 or 5.
    ///
    /// # Errors
    /// [`EmsError::Setting`] naming `scenarios.points` for another count.
    pub fn nodes(points: usize) -> Result<&'static [(f64, f64)], EmsError> {
        const ONE: [(f64, f64); 1] = [(0.0, 1.0)];
        // sqrt(3); weights 1/6, 2/3, 1/6.
        const THREE: [(f64, f64); 3] = [
            (-1.732_050_807_568_877_2, 1.0 / 6.0),
            (0.0, 2.0 / 3.0),
            (1.732_050_807_568_877_2, 1.0 / 6.0),
        ];
        const FIVE: [(f64, f64); 5] = [
            (-2.856_970_013_872_805_6, 0.011_257_411_327_720_69),
            (-1.355_626_179_974_265_7, 0.222_075_922_005_612_6),
            (0.0, 8.0 / 15.0),
            (1.355_626_179_974_265_7, 0.222_075_922_005_612_6),
            (2.856_970_013_872_805_6, 0.011_257_411_327_720_69),
        ];
        match points {
            1 => Ok(&ONE),
            3 => Ok(&THREE),
            5 => Ok(&FIVE),
            other => Err(setting(
                "scenarios.points",
                other,
                "1, 3 or 5 Gauss-Hermite points",
            )),
        }
    }

    /// Checks the point count and that every spread is finite and not negative.
    ///
    /// # Errors
    /// [`EmsError::Setting`] naming the field.
    pub fn validate(&self) -> Result<(), EmsError> {
        Self::nodes(self.points)?;
        if let Some(i) = self
            .spread_m_s
            .iter()
            .position(|s| !(s.is_finite() && *s >= 0.0))
        {
            return Err(setting(
                format!("scenarios.spread_m_s[{i}]"),
                self.spread_m_s[i],
                "a finite spread >= 0 m/s",
            ));
        }
        Ok(())
    }
}

impl Default for Prediction {
    fn default() -> Self {
        Self::ExpDecay {
            table: lifedrive_mpc::DecayTable::paper(),
            speed: SpeedPrediction::Hold,
        }
    }
}

/// The speed of the predicted stages of an [`Prediction::ExpDecay`] horizon.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum SpeedPrediction {
    /// The current stage's speed is held over the horizon (the default: the maps are resolved
    /// once per receding-horizon step).
    #[default]
    Hold,
    /// The speed follows from the predicted torque through the vehicle dynamics of eq. (1):
    /// `v_{i+1} = v_i + dt (M_i / r - F_roll(v_i) - F_aero(v_i) - F_grade) / (e_i m)`, held at
    /// 0 once the vehicle would stop (a stopped stage requests nothing).
    Dynamics,
}

/// Settings of the receding-horizon strategy (the paper's section 3.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MpcOptions {
    /// `m_p`: stages of every horizon problem. Default 9 (the paper's choice).
    pub prediction_horizon: usize,
    /// `m_c`: controls applied per solve. Default 1.
    pub control_horizon: usize,
    /// The predictor.
    pub prediction: Prediction,
}

impl Default for MpcOptions {
    fn default() -> Self {
        Self {
            prediction_horizon: 9,
            control_horizon: 1,
            prediction: Prediction::default(),
        }
    }
}

impl MpcOptions {
    /// `m_p` and `m_c` with the default (exp-decay) predictor.
    pub fn new(prediction_horizon: usize, control_horizon: usize) -> Self {
        Self {
            prediction_horizon,
            control_horizon,
            ..Self::default()
        }
    }

    /// The same horizons with another predictor.
    pub fn with_prediction(mut self, prediction: Prediction) -> Self {
        self.prediction = prediction;
        self
    }

    /// The same options for a run of `steps` steps: `m_p` (and `m_c`) no longer than the run.
    /// The horizon shrinks at the end of a run anyway, so the controls are the same, and a
    /// horizon far longer than the cycle costs no memory.
    pub fn clamped(&self, steps: usize) -> Self {
        let m_p = self.prediction_horizon.min(steps.max(1));
        Self {
            prediction_horizon: m_p,
            control_horizon: self.control_horizon.min(m_p),
            prediction: self.prediction.clone(),
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`EmsError::Setting`] naming the field.
    pub fn validate(&self) -> Result<(), EmsError> {
        let mpc = lifedrive_mpc::MpcSettings::new(self.prediction_horizon, self.control_horizon);
        mpc.validate()?;
        match &self.prediction {
            Prediction::ExpDecay { table, .. } => table.validate()?,
            Prediction::Speed(spec) | Prediction::SampleSpeed(spec) => {
                spec.build()?;
            }
            Prediction::SampleSpeedScenarios { spec, scenarios } => {
                spec.build()?;
                scenarios.validate()?;
            }
            Prediction::SampleSpeedPaths { spec, paths } => {
                spec.build()?;
                paths.validate()?;
            }
            Prediction::SampleSpeedEmpiricalPaths { spec, paths } => {
                spec.build()?;
                paths.validate()?;
            }
            _ => {}
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq_20_weights() {
        let b = paper_betas();
        assert_eq!(b[0], 1.0);
        assert_eq!(b[1], 1e2);
        assert_eq!(b[7], 1e14);
        assert!((b[8] / 1e15 - 1.0).abs() < 1e-12);
        assert!((b[14] / 1e18 - 1.0).abs() < 1e-12);
        assert!((b[19] / 10f64.powf(20.5) - 1.0).abs() < 1e-12);
        assert!(b.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(
            paper_beta(20).map_err(|e| e.to_string()).err().as_deref(),
            Some("`p` = 20 is invalid: expected an index of eq. (20) in 0..=19")
        );
    }

    #[test]
    fn scenario_weights_sum_to_one_and_match_the_normal_moments() -> Result<(), EmsError> {
        for points in [1, 3, 5] {
            let nodes = StageScenarios::nodes(points)?;
            assert_eq!(nodes.len(), points);
            let moment = |k: i32| nodes.iter().map(|(z, w)| w * z.powi(k)).sum::<f64>();
            assert!((moment(0) - 1.0).abs() < 1e-12, "{points}: {}", moment(0));
            assert!(moment(1).abs() < 1e-12, "{points}");
            if points > 1 {
                // E z^2 = 1 and E z^4 = 3 of the standard normal (exact from 3 points on).
                assert!((moment(2) - 1.0).abs() < 1e-12, "{points}: {}", moment(2));
                assert!((moment(4) - 3.0).abs() < 1e-9, "{points}: {}", moment(4));
            }
        }
        assert_eq!(
            StageScenarios::nodes(2)
                .map(|_| ())
                .map_err(|e| e.to_string())
                .err()
                .as_deref(),
            Some("`scenarios.points` = 2 is invalid: expected 1, 3 or 5 Gauss-Hermite points")
        );
        let bad = StageScenarios {
            spread_m_s: vec![0.1, -1.0],
            points: 3,
            gap: ScenarioGap::Skip,
        };
        assert!(bad.validate().is_err());
        Ok(())
    }

    #[test]
    fn expected_stage_predictions_come_from_ron() -> Result<(), Box<dyn std::error::Error>> {
        let text = "(prediction_horizon: 5, prediction: SampleSpeedScenarios(spec: \
                    DirectArx((signal: Increment, coefficients: [[0.5], [0.75]], \
                    intercepts: [0.0, 0.0])), scenarios: (spread_m_s: [0.06], gap: Skip)))";
        let options: MpcOptions = ron::from_str(text)?;
        options.validate()?;
        let Prediction::SampleSpeedScenarios { spec, scenarios } = &options.prediction else {
            return Err(format!("{:?}", options.prediction).into());
        };
        assert_eq!(spec.name(), "direct-arx");
        assert_eq!(
            scenarios,
            &StageScenarios {
                spread_m_s: vec![0.06],
                points: 3,
                gap: ScenarioGap::Skip,
            }
        );
        let bad: MpcOptions = ron::from_str(&text.replace("gap: Skip", "points: 4"))?;
        assert!(bad.validate().is_err());
        Ok(())
    }

    #[test]
    fn empirical_path_predictions_come_from_ron() -> Result<(), Box<dyn std::error::Error>> {
        let text = "(prediction_horizon: 5, prediction: SampleSpeedEmpiricalPaths(spec: \
                    DirectArx((signal: Increment, coefficients: [[0.5], [0.75]], \
                    intercepts: [0.0, 0.0])), paths: (scenarios: [(weight: 0.25, path: \
                    [-0.1, -0.3]), (weight: 0.75, path: [0.05])], scale: 0.7)))";
        let options: MpcOptions = ron::from_str(text)?;
        options.validate()?;
        let Prediction::SampleSpeedEmpiricalPaths { paths, .. } = &options.prediction else {
            return Err(format!("{:?}", options.prediction).into());
        };
        assert_eq!(paths.scenarios.len(), 2);
        assert_eq!(paths.scale, 0.7);
        assert_eq!(paths.infeasible, lifedrive_mpc::InfeasibleScenario::Skip);
        let bad: MpcOptions = ron::from_str(&text.replace("weight: 0.75", "weight: 0.8"))?;
        assert_eq!(
            bad.validate().map_err(|e| e.to_string()).err().as_deref(),
            Some(
                "`paths.scenarios[..].weight` = 1.05 in sum is invalid: expected weights summing to 1"
            )
        );
        Ok(())
    }

    #[test]
    fn shift_cost_is_never_negative() {
        let s = ShiftCost::default();
        assert_eq!(s.cost_j(true, 10.0, 99.0), 0.0);
        assert_eq!(s.cost_j(false, 10.0, 99.0), 50.0 + 89.0);
        assert_eq!(s.cost_j(false, 99.0, 10.0), 50.0);
        assert_eq!(ShiftCost::NONE.cost_j(false, 0.0, 99.0), 0.0);
        assert!(ShiftCost::NONE.is_zero());
    }
}
