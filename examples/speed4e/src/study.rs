//! What the optimisation commands share: loading the problem, the JSON summary of a run, the
//! trajectory CSV and the progress bar.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lifedrive_ems::{
    ArxSignal, BetaScaling, Bounds, Conventions, DecayTable, DirectArx, EmpiricalPaths, Ems,
    EmsError, EmsResult, EmsSettings, FailureMode, FlankAccounting, InfeasibleScenario, MemoryPlan,
    MinerRule, MpcOptions, OnUnfollowable, PartResult, Prediction, PredictorSpec, ScenarioGap,
    SpeedPaths, SpeedPrediction, StageScenarios, StageTables, StaticConvention, StaticLimits,
    StepRecord, StorageChoice, Strategy, TableStorage, TrainedSpeed, TripSet, Undelivered, Weights,
    cluster_paths, fit_speed_predictor, paper_beta, sample_forecast_residuals,
    sample_forecast_spread, sample_increment_spread, trip_sample_speeds, trip_speeds, trip_split,
};
use lifedrive_powertrain::{DriveCycle, LoadOptions, Speed4e, Vehicle};
use serde::Serialize;

use crate::paths::{load_cycle, load_options, resolve, warn};

/// The cycle and the vehicle, as every optimisation command takes them.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct ProblemArgs {
    /// Drive cycle, FASTSim CSV (`time_seconds,speed_meters_per_second,grade`); `-` reads it
    /// from standard input. Repeat it for several cycles: each is reported and the mix in
    /// aggregate.
    #[arg(long, default_value = "cycles/wltc_class3b.csv", action = clap::ArgAction::Append)]
    pub(crate) cycle: Vec<PathBuf>,
    /// A directory of cycles instead of `--cycle`: every `*.csv` in it (by name), or with
    /// `--set` the trips of that set in its `SPLIT.tsv` (e.g. `--cycles cycles/real --set test`).
    #[arg(long, value_name = "DIR", conflicts_with = "cycle")]
    pub(crate) cycles: Option<PathBuf>,
    /// The trips of `--cycles` to take: all, or the train or test set of its `SPLIT.tsv`.
    #[arg(long, value_enum, default_value_t = SetArg::All, requires = "cycles")]
    pub(crate) set: SetArg,
    /// A cycle the powertrain cannot follow at some step: an error naming the cycle, the step
    /// and the shortfall, (`skip`) left out of the aggregate and listed with that reason, or
    /// (`drive`) such steps driven with the most wheel torque the powertrain delivers and the
    /// shortfall counted (steps, largest torque, wheel energy not delivered).
    #[arg(long, value_enum, default_value_t = UnfollowableArg::Error)]
    pub(crate) on_unfollowable: UnfollowableArg,
    /// Vehicle description (RON); the machines, transmissions and gear parts are read from the
    /// same directory (`em1.ron`, `em2.ron`, `st1.ron`, `st2.ron`, `st1_sun.ron`,
    /// `st2_pinion.ron`).
    #[arg(long, default_value = "maps/speed4e/vehicle.ron")]
    pub(crate) vehicle: PathBuf,
    /// Load values outside the plausible ranges (docs/powertrain.md, docs/fatigue.md) with a
    /// warning instead of an error.
    #[arg(long)]
    pub(crate) allow_implausible: bool,
    /// The fatigue conventions and the static limits.
    #[command(flatten)]
    pub(crate) conventions: ConventionArgs,
    /// Threads the command may use (default: all cores). One DP solves on them
    /// (`EmsSettings::threads`); the sensitivity study spreads its convention sets over them,
    /// each set's solves then serial.
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// The memory budget and the storage of the stage tables.
    #[command(flatten)]
    pub(crate) memory: MemoryArgs,
}

/// `--memory-budget` and `--storage` (`EmsSettings::memory_budget_bytes`, `storage`).
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct MemoryArgs {
    /// Memory the run may hold: `300M`, `1.5G`, `512MiB` or bytes (default: a quarter of the
    /// machine's memory, less under a `ulimit -v` or a cgroup limit). A run that cannot fit is
    /// refused before it starts, with the estimate.
    #[arg(long, value_name = "SIZE", value_parser = parse_size)]
    pub(crate) memory_budget: Option<u64>,
    /// Where the stage tables live: `auto` keeps them if they fit the budget and streams them
    /// block by block otherwise (dp, mpc); `tables` or `streaming` forces one.
    #[arg(long, value_enum, default_value_t = StorageArg::Auto)]
    pub(crate) storage: StorageArg,
}

/// `--storage`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum StorageArg {
    /// Tables if they fit the budget, else streaming.
    Auto,
    /// Keep every stage table.
    Tables,
    /// Build the stage tables block by block.
    Streaming,
}

impl MemoryArgs {
    /// The budget, bytes (the default's when not given).
    pub(crate) fn budget(&self) -> u64 {
        self.memory_budget
            .unwrap_or_else(lifedrive_ems::default_memory_budget_bytes)
    }

    /// The settings' storage choice.
    pub(crate) fn choice(&self) -> StorageChoice {
        match self.storage {
            StorageArg::Auto => StorageChoice::Auto,
            StorageArg::Tables => StorageChoice::Tables,
            StorageArg::Streaming => StorageChoice::Streaming,
        }
    }
}

/// A `--memory-budget` value.
fn parse_size(text: &str) -> Result<u64, String> {
    lifedrive_ems::parse_bytes(text).map_err(|e| e.to_string())
}

/// `--set`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum SetArg {
    /// Every `*.csv` of the directory.
    All,
    /// The `train` trips of `SPLIT.tsv` (the ones predictors are fitted on).
    Train,
    /// The `test` trips of `SPLIT.tsv` (never fitted on).
    Test,
}

/// `--on-unfollowable`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum UnfollowableArg {
    /// Stop with an error naming the cycle, the step and the shortfall.
    Error,
    /// Leave the cycle out of the aggregate and report it as skipped, with the reason.
    Skip,
    /// Drive such a step with the largest wheel torque the powertrain delivers and count the
    /// shortfall (`OnUnfollowable::Drive`).
    Drive,
}

/// The fatigue conventions of a study (`EmsSettings::conventions`, `static_limits`).
#[derive(Debug, Clone, Copy, clap::Args)]
pub(crate) struct ConventionArgs {
    /// Miner's rule below the knee S_D (both parts, pitting and bending).
    #[arg(long, value_enum, default_value_t = MinerArg::Elementary)]
    pub(crate) miner: MinerArg,
    /// Where the static limit of the S-N curves sits: proportional to S_D, or ISO 6336-2/-3
    /// method B (influence factors 1 at the static point).
    #[arg(long = "static", value_enum, default_value_t = StaticArg::Proportional)]
    pub(crate) static_convention: StaticArg,
    /// Flank accounting in the life and the cost's fatigue term.
    #[arg(long, value_enum, default_value_t = FlanksArg::WorseFlankLife)]
    pub(crate) flanks: FlanksArg,
    /// Time-step scaling of beta: raw (the paper, on 1 s steps) or per second.
    #[arg(long, value_enum, default_value_t = BetaScalingArg::Raw)]
    pub(crate) beta_scaling: BetaScalingArg,
    /// Controls past a part's static strength: infeasible (a step with none left is an
    /// error), infeasible but the least overload kept where nothing else is left, or allowed.
    #[arg(long, value_enum, default_value_t = LimitsArg::Enforce)]
    pub(crate) static_limits: LimitsArg,
}

/// `--miner`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum MinerArg {
    /// No damage below S_D.
    Original,
    /// The finite-life slope continues below S_D.
    Elementary,
    /// Slope 2 k - 1 below S_D.
    Haibach,
    /// The standard's declining long-life line (0.85 at 1e10 cycles).
    IsoLongLife,
}

/// `--static`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum StaticArg {
    /// Static limit = life factor times S_D.
    Proportional,
    /// ISO 6336 method B: influence factors 1 at the static point.
    IsoMethodB,
}

/// `--flanks`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum FlanksArg {
    /// Life from the worse flank, cost as eq. (14).
    WorseFlankLife,
    /// Worse flank in the life, flank by flank in the cost.
    WorseFlank,
    /// Summed flanks as eqs. (8) and (14).
    SummedFlanks,
}

/// `--beta-scaling`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum BetaScalingArg {
    /// beta as given (the paper, 1 s steps).
    Raw,
    /// beta per second of step.
    PerSecond,
}

/// `--static-limits`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum LimitsArg {
    /// Infeasible; a step with no admissible control is an error.
    Enforce,
    /// Infeasible; a step with none admissible keeps the least overload.
    BestAdmissible,
    /// No limit.
    Ignore,
}

impl ConventionArgs {
    /// The settings these flags ask for (the default EM1 grid).
    pub(crate) fn settings(&self) -> EmsSettings {
        EmsSettings {
            conventions: Conventions {
                miner: match self.miner {
                    MinerArg::Original => MinerRule::Original,
                    MinerArg::Elementary => MinerRule::Elementary,
                    MinerArg::Haibach => MinerRule::Haibach,
                    MinerArg::IsoLongLife => MinerRule::IsoLongLife,
                },
                static_convention: match self.static_convention {
                    StaticArg::Proportional => StaticConvention::ProportionalToEndurance,
                    StaticArg::IsoMethodB => StaticConvention::UnityInfluenceFactors,
                },
                flanks: match self.flanks {
                    FlanksArg::WorseFlankLife => FlankAccounting::WorseFlankLife,
                    FlanksArg::WorseFlank => FlankAccounting::WorseFlank,
                    FlanksArg::SummedFlanks => FlankAccounting::SummedFlanks,
                },
                beta_scaling: match self.beta_scaling {
                    BetaScalingArg::Raw => BetaScaling::Raw,
                    BetaScalingArg::PerSecond => BetaScaling::PerSecond,
                },
            },
            static_limits: match self.static_limits {
                LimitsArg::Enforce => StaticLimits::Enforce,
                LimitsArg::BestAdmissible => StaticLimits::BestAdmissible,
                LimitsArg::Ignore => StaticLimits::Ignore,
            },
            ..EmsSettings::default()
        }
    }
}

/// The fatigue weight: raw `beta` or the index `p` of eq. (20).
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct BetaArgs {
    /// Fatigue weight `beta` on the paper's raw scale (J per squared damage increment).
    #[arg(long, conflicts_with = "p", allow_negative_numbers = true)]
    pub(crate) beta: Option<f64>,
    /// Index `p` of eq. (20) in 0..=19 (`beta_1 = 1e2`, `beta_14 = 1e18`); default 14.
    #[arg(long)]
    pub(crate) p: Option<usize>,
}

impl BetaArgs {
    /// The weight asked for, checked.
    pub(crate) fn beta(&self) -> Result<f64> {
        let beta = match (self.beta, self.p) {
            (Some(b), _) => b,
            (None, p) => paper_beta(p.unwrap_or(14))?,
        };
        if !(beta.is_finite() && beta >= 0.0) {
            anyhow::bail!("`--beta` = {beta} is invalid: expected a finite number >= 0");
        }
        Ok(beta)
    }
}

/// A loaded problem: the EMS, the cycle and its stage tables.
pub(crate) struct Loaded {
    pub(crate) ems: Ems,
    pub(crate) cycle: DriveCycle,
    pub(crate) tables: StageTables,
}

/// A loaded problem without its tables: the EMS and the cycle.
pub(crate) struct Problem {
    pub(crate) ems: Ems,
    pub(crate) cycle: DriveCycle,
    /// The cycle's file, for errors.
    pub(crate) path: PathBuf,
}

impl ProblemArgs {
    /// The one cycle of a command that takes one.
    ///
    /// # Errors
    /// For several cycles: the command takes one.
    pub(crate) fn single_cycle(&self) -> Result<PathBuf> {
        let paths = self.cycle_paths()?;
        match <[PathBuf; 1]>::try_from(paths) {
            Ok([path]) => Ok(path),
            Err(paths) => anyhow::bail!(
                "{} cycles given: this command takes one `--cycle` (dp, mpc and sweep-horizon \
                 take several)",
                paths.len()
            ),
        }
    }

    /// Loads the vehicle (with the maps of its directory) and the one cycle and builds the
    /// tables, for `runs` results (each keeps its per-step records); refused before the tables
    /// are built if they would not fit the memory budget.
    ///
    /// # Errors
    /// For several cycles (the command takes one), a bad file, or tables beyond the budget.
    pub(crate) fn load(&self, runs: usize) -> Result<Loaded> {
        let Problem { ems, cycle, path } = self.load_problem()?;
        ems.tables_plan(&cycle, runs)?;
        let tables = ems
            .stage_tables(&cycle)
            .with_context(|| format!("{}", resolve(&path).display()))?;
        Ok(Loaded { ems, cycle, tables })
    }

    /// Loads the vehicle (with the maps of its directory) and the one cycle.
    pub(crate) fn load_problem(&self) -> Result<Problem> {
        let path = self.single_cycle()?;
        let ems = self.load_ems(self.threads)?;
        let cycle = load_cycle(&path)?;
        Ok(Problem { ems, cycle, path })
    }

    /// Runs `strategy` over the cycle in the storage the budget allows
    /// ([`Ems::run_cycle`]), writing the trajectory CSV to `trajectory` as it goes.
    pub(crate) fn run(
        &self,
        problem: &Problem,
        weights: &Weights,
        strategy: &Strategy,
        trajectory: Option<&Path>,
    ) -> Result<(EmsResult, MemoryPlan)> {
        let plan = problem.ems.memory_plan(&problem.cycle, strategy)?;
        let mut writer = match trajectory {
            Some(path) => Some((
                csv::Writer::from_path(path)
                    .with_context(|| format!("{}: cannot create", path.display()))?,
                path,
            )),
            None => None,
        };
        let mut write = |step: &StepRecord| -> Result<(), EmsError> {
            if let Some((w, path)) = writer.as_mut() {
                w.serialize(step).map_err(|e| EmsError::Sink {
                    reason: format!("{}: cannot write: {e}", path.display()),
                })?;
            }
            Ok(())
        };
        let result = problem
            .ems
            .run_cycle(&problem.cycle, weights, strategy, Some(&mut write))
            .with_context(|| format!("{}", resolve(&problem.path).display()))?;
        if let Some((w, path)) = writer.as_mut() {
            w.flush()
                .with_context(|| format!("{}: cannot write", path.display()))?;
        }
        Ok((result, plan))
    }

    /// The EMS of `--vehicle` under the conventions, its DP solves on `threads`.
    pub(crate) fn load_ems(&self, threads: Option<usize>) -> Result<Ems> {
        let settings = EmsSettings {
            threads,
            memory_budget_bytes: self.memory.memory_budget,
            storage: self.memory.choice(),
            ..self.conventions.settings()
        };
        let on_unfollowable = match self.on_unfollowable {
            UnfollowableArg::Drive => OnUnfollowable::Drive,
            UnfollowableArg::Error | UnfollowableArg::Skip => OnUnfollowable::Error,
        };
        Ok(load_ems(
            &resolve(&self.vehicle),
            settings,
            load_options(self.allow_implausible),
        )?
        .with_on_unfollowable(on_unfollowable))
    }

    /// The cycles asked for: the `--cycle`s as given, or the trips of `--cycles` and `--set`.
    ///
    /// # Errors
    /// An unreadable directory or `SPLIT.tsv`, or a directory with no cycle in it.
    pub(crate) fn cycle_paths(&self) -> Result<Vec<PathBuf>> {
        let Some(dir) = &self.cycles else {
            return Ok(self.cycle.clone());
        };
        let dir = resolve(dir);
        let paths: Vec<PathBuf> = match self.set {
            SetArg::All => {
                let mut paths = Vec::new();
                for entry in std::fs::read_dir(&dir)
                    .with_context(|| format!("{}: cannot read the directory", dir.display()))?
                {
                    let path = entry
                        .with_context(|| format!("{}: cannot read the directory", dir.display()))?
                        .path();
                    if path.extension().is_some_and(|e| e == "csv") {
                        paths.push(path);
                    }
                }
                paths.sort();
                paths
            }
            SetArg::Train | SetArg::Test => {
                let set = if self.set == SetArg::Train {
                    TripSet::Train
                } else {
                    TripSet::Test
                };
                trip_split(&dir)?
                    .into_iter()
                    .filter(|(_, s)| *s == set)
                    .map(|(p, _)| p)
                    .collect()
            }
        };
        if paths.is_empty() {
            anyhow::bail!(
                "{}: no cycle (`*.csv`) in the directory{}",
                dir.display(),
                match self.set {
                    SetArg::All => "",
                    SetArg::Train => " of the train set",
                    SetArg::Test => " of the test set",
                }
            );
        }
        Ok(paths)
    }
}

/// Reads the cycle at `path` (`-`: standard input) and builds its stage tables; an error names
/// the file.
pub(crate) fn load_trip(ems: &Ems, path: &Path) -> Result<(DriveCycle, StageTables)> {
    let cycle = load_cycle(path)?;
    let tables = ems
        .stage_tables(&cycle)
        .with_context(|| format!("{}", resolve(path).display()))?;
    Ok((cycle, tables))
}

/// The EMS of a vehicle file, with the other components from its directory.
pub(crate) fn load_ems(
    vehicle_path: &Path,
    settings: EmsSettings,
    options: LoadOptions,
) -> Result<Ems> {
    let dir = vehicle_path.parent().unwrap_or(Path::new("."));
    let (vehicle, warnings) = Vehicle::from_ron_file_with(vehicle_path, options)?;
    let mut lines: Vec<String> = warnings.iter().map(ToString::to_string).collect();
    let (ems, warnings) = Ems::from_dir_with(dir, settings, options)?;
    for w in warnings.iter().map(ToString::to_string) {
        // The directory's vehicle.ron is often `vehicle_path` itself: say each thing once.
        if !lines.contains(&w) {
            lines.push(w);
        }
    }
    warn(&lines);
    let p = ems.powertrain();
    let powertrain = Speed4e::new(
        vehicle,
        p.em1().clone(),
        p.em2().clone(),
        p.st1().clone(),
        p.st2().clone(),
    )
    .with_context(|| format!("{}", vehicle_path.display()))?;
    Ok(ems.with_powertrain(powertrain))
}

/// The order of `arx-samples`, chosen on the train trips: their J gap at beta_14 is least at
/// orders 4-6 and grows beyond 6, and at beta_1 most of its fall comes by 6
/// (docs/results/horizon-study.md, "Choosing the AR order on the train trips").
const ARX_SAMPLES_ORDER: usize = 6;

/// The lags of `direct-arx-samples`: those of `arx-samples`, so that the two differ only in
/// iterating one one-step model or fitting one model per step ahead.
const DIRECT_ARX_ORDER: usize = ARX_SAMPLES_ORDER;

/// How many steps ahead `direct-arx-samples` is fitted for: the longest horizon of the study
/// (`m_p = 30` forecasts 29 samples past the measured one); beyond it the forecast holds.
const DIRECT_ARX_STEPS_AHEAD: usize = 30;

/// The predicted stages of `arx-samples-scenarios` built for the expected cost (the first
/// ones): chosen before any run; 2 stages, 5 points or a narrower spread were tried on the train
/// trips and none beats `arx-samples` (docs/results/horizon-study.md).
const SCENARIO_STAGES: usize = 1;

/// The Gauss-Hermite points of each of them.
const SCENARIO_POINTS: usize = 3;

/// The scale of `direct-arx-paths`' scenarios on the train trips' RMS forecast error: chosen on
/// the train trips alone (J gap at `m_p` = 3, 5, 9 and beta_1, beta_14 for 0.25-1 with 3 and
/// 5 points; docs/results/horizon-study.md, "Scenarios of the speed path").
const PATHS_SCALE: f64 = 0.5;

/// The Gauss-Hermite points of `direct-arx-paths` (chosen with [`PATHS_SCALE`]).
const PATHS_POINTS: usize = 5;

/// The scenarios of `direct-arx-clusters`: the train trips' forecast-error paths clustered into
/// this many (k-means).
const CLUSTER_PATHS: usize = 5;

/// The steps ahead the error paths of `direct-arx-clusters` are clustered over: those of
/// `m_p` = 9 (8 predicted samples); beyond them the last offset holds.
const CLUSTER_STEPS: usize = 8;

/// The factor on `direct-arx-clusters`' paths (1: as recorded): chosen on the train trips alone
/// (0.35-1; docs/results/horizon-study.md, "Scenarios of the speed path").
const CLUSTER_SCALE: f64 = 0.7;

/// The predictor of the receding-horizon controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum PredictorArg {
    /// Eqs. (18)-(19): the request decays exponentially (the paper's), speed held.
    ExpDecay,
    /// The current request held over the horizon.
    Hold,
    /// The true future requests (an oracle).
    Perfect,
    /// The speed's current acceleration continues (requests through the road load).
    ConstantAcceleration,
    /// The speed's current acceleration decays with a 3-s time constant.
    DecayingAcceleration,
    /// A Markov chain over (speed, acceleration) classes, fitted on the train trips of
    /// `cycles/real/SPLIT.tsv`.
    Markov,
    /// An AR(3) model of the speed increments, fitted on the train trips of
    /// `cycles/real/SPLIT.tsv`.
    Arx,
    /// The Markov chain on the trips' sampled speeds, each predicted stage the step between two
    /// predicted samples (fitted on the train trips).
    MarkovSamples,
    /// An AR(6) model of the sampled speeds' increments, each predicted stage the step between
    /// two predicted samples (fitted on the train trips).
    ArxSamples,
    /// A direct multi-step regression of the sampled speeds: one least-squares model of the
    /// speed change `h` steps ahead on the last 6 increments per step ahead (fitted on the
    /// train trips), each predicted stage the step between two predicted samples.
    DirectArxSamples,
    /// `arx-samples` whose first predicted stage is the expected table over 3 speed scenarios
    /// (Gauss-Hermite points of the train trips' forecast error spread) instead of the table of
    /// the forecast.
    ArxSamplesScenarios,
    /// `direct-arx-samples` over 5 scenarios of the speed path (Gauss-Hermite points along
    /// half the train trips' RMS forecast error of each step ahead): the first control of the
    /// least expected cost over them, at 5 horizon solves per step.
    DirectArxPaths,
    /// `direct-arx-samples` over 5 recorded scenarios of the speed path: the train trips'
    /// forecast-error paths (1-8 steps ahead) clustered by k-means, each centre at 0.7 x added
    /// to the forecast with its cluster's share as its weight (a skewed error keeps its skew),
    /// a scenario the car cannot follow left out; 5 horizon solves per step.
    DirectArxClusters,
}

impl PredictorArg {
    /// The library's predictor (the trained ones fitted on the train trips of
    /// `cycles/real/SPLIT.tsv`, never the test trips).
    pub(crate) fn prediction(self) -> Result<Prediction> {
        let bounds = Bounds::new(0.0, f64::INFINITY);
        let trained = |kind| -> Result<Prediction> {
            let dir = resolve(Path::new("cycles/real"));
            let train = trip_speeds(&dir, TripSet::Train)
                .with_context(|| format!("the train trips of {}", dir.display()))?;
            Ok(Prediction::Speed(fit_speed_predictor(kind, &train)?))
        };
        let sampled = |kind| -> Result<Prediction> {
            let dir = resolve(Path::new("cycles/real"));
            let train = trip_sample_speeds(&dir, TripSet::Train)
                .with_context(|| format!("the train trips of {}", dir.display()))?;
            Ok(Prediction::SampleSpeed(fit_speed_predictor(kind, &train)?))
        };
        Ok(match self {
            Self::ExpDecay => Prediction::ExpDecay {
                table: DecayTable::paper(),
                speed: SpeedPrediction::Hold,
            },
            Self::Hold => Prediction::HoldLast,
            Self::Perfect => Prediction::PerfectPreview,
            Self::ConstantAcceleration => {
                Prediction::Speed(PredictorSpec::ConstantAcceleration { bounds })
            }
            Self::DecayingAcceleration => Prediction::Speed(PredictorSpec::DecayingAcceleration {
                time_constant_s: 3.0,
                step_s: 1.0,
                bounds,
            }),
            Self::Markov => trained(TrainedSpeed::Markov)?,
            Self::Arx => trained(TrainedSpeed::Arx)?,
            Self::MarkovSamples => sampled(TrainedSpeed::Markov)?,
            Self::ArxSamples => sampled(TrainedSpeed::ArxOrder(ARX_SAMPLES_ORDER))?,
            Self::ArxSamplesScenarios => {
                let dir = resolve(Path::new("cycles/real"));
                let train = trip_sample_speeds(&dir, TripSet::Train)
                    .with_context(|| format!("the train trips of {}", dir.display()))?;
                let spec = fit_speed_predictor(TrainedSpeed::ArxOrder(ARX_SAMPLES_ORDER), &train)?;
                let spread_m_s = sample_increment_spread(&spec, &train, SCENARIO_STAGES)?;
                Prediction::SampleSpeedScenarios {
                    spec,
                    scenarios: StageScenarios {
                        spread_m_s,
                        points: SCENARIO_POINTS,
                        gap: ScenarioGap::Forecast,
                    },
                }
            }
            Self::DirectArxSamples | Self::DirectArxPaths | Self::DirectArxClusters => {
                let dir = resolve(Path::new("cycles/real"));
                let train = trip_sample_speeds(&dir, TripSet::Train)
                    .with_context(|| format!("the train trips of {}", dir.display()))?;
                let series: Vec<&[f64]> = train.iter().map(Vec::as_slice).collect();
                let spec = PredictorSpec::DirectArx(DirectArx::fit(
                    ArxSignal::Increment,
                    DIRECT_ARX_ORDER,
                    DIRECT_ARX_STEPS_AHEAD,
                    bounds,
                    &series,
                )?);
                if self == Self::DirectArxSamples {
                    Prediction::SampleSpeed(spec)
                } else if self == Self::DirectArxClusters {
                    let residuals = sample_forecast_residuals(&spec, &train, CLUSTER_STEPS)?;
                    Prediction::SampleSpeedEmpiricalPaths {
                        spec,
                        paths: EmpiricalPaths {
                            scenarios: cluster_paths(&residuals, CLUSTER_PATHS)?,
                            scale: CLUSTER_SCALE,
                            infeasible: InfeasibleScenario::Skip,
                        },
                    }
                } else {
                    let spread = sample_forecast_spread(&spec, &train, DIRECT_ARX_STEPS_AHEAD)?;
                    Prediction::SampleSpeedPaths {
                        spec,
                        paths: SpeedPaths {
                            offset_m_s: spread.iter().map(|s| PATHS_SCALE * s).collect(),
                            points: PATHS_POINTS,
                        },
                    }
                }
            }
        })
    }

    /// The name on the command line.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Self::ExpDecay => "exp-decay",
            Self::Hold => "hold",
            Self::Perfect => "perfect",
            Self::ConstantAcceleration => "constant-acceleration",
            Self::DecayingAcceleration => "decaying-acceleration",
            Self::Markov => "markov",
            Self::Arx => "arx",
            Self::MarkovSamples => "markov-samples",
            Self::ArxSamples => "arx-samples",
            Self::DirectArxSamples => "direct-arx-samples",
            Self::ArxSamplesScenarios => "arx-samples-scenarios",
            Self::DirectArxPaths => "direct-arx-paths",
            Self::DirectArxClusters => "direct-arx-clusters",
        }
    }
}

/// A value per gear part.
#[derive(Debug, Clone, Copy, Serialize)]
pub(crate) struct PerPart {
    pub(crate) st1_sun: f64,
    pub(crate) st2_pinion: f64,
}

/// The JSON object of one run (the keys of issue 7).
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Summary {
    pub(crate) strategy: String,
    pub(crate) cycle: String,
    pub(crate) beta: f64,
    pub(crate) distance_km: f64,
    pub(crate) energy_kwh: f64,
    pub(crate) energy_kwh_per_100km: f64,
    /// Pitting damage per cycle of each part, accounted as its life (worse or summed flanks).
    pub(crate) damage_per_cycle: PerPart,
    /// `null` for a part that takes no damage (infinite life).
    pub(crate) fatigue_life_km: PerPart,
    pub(crate) service_life_km: f64,
    pub(crate) limiting_part: String,
    /// The failure mode (`Pitting`, `Bending`) of the limiting part that sets the life.
    pub(crate) limiting_mode: FailureMode,
    /// The fatigue conventions of the run.
    pub(crate) conventions: Conventions,
    /// How the static strengths bounded the problem.
    pub(crate) static_limits: StaticLimits,
    /// Steps with no admissible control driven with the least overload, and its worst ratio.
    pub(crate) overload_steps: usize,
    pub(crate) max_overload: f64,
    /// What was done at a step the vehicle cannot follow (`error`, `drive`).
    pub(crate) on_unfollowable: OnUnfollowable,
    /// Steps driven with less than the cycle asks (`--on-unfollowable drive`), the largest wheel
    /// torque and the wheel energy not delivered.
    pub(crate) undelivered: Undelivered,
    /// Per part: pitting and bending damage, lives, peak stress against S_D and the static
    /// strength, the share of damage from below S_D and the steps at each limit.
    pub(crate) parts: Parts,
    pub(crate) shifts: usize,
    /// Wall-clock time of the strategy, stage tables excluded, s.
    pub(crate) runtime_s: f64,
    /// Wall-clock time of the stage tables, s.
    pub(crate) tables_s: f64,
    /// `sum_k (dD_sun,k - dD_pinion,k)^2` (eq. 14 over the cycle).
    pub(crate) fatigue_deviation_sq: f64,
    /// The cost's fatigue term over the cycle (flank accounting and beta scaling applied).
    pub(crate) fatigue_term: f64,
    /// `D_sun / D_pinion`, accounted as the lives.
    pub(crate) damage_ratio: f64,
    /// Threads the strategy's DP solves ran with (1 for the baselines).
    pub(crate) threads: usize,
    /// Where the stage tables lived (`tables`: kept; `streaming`: built block by block).
    pub(crate) storage: TableStorage,
    /// The memory estimate and budget the storage was chosen from (dp and mpc).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) memory: Option<MemoryPlan>,
}

/// The two parts' details.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Parts {
    pub(crate) st1_sun: PartResult,
    pub(crate) st2_pinion: PartResult,
}

impl Summary {
    pub(crate) fn of(r: &EmsResult) -> Self {
        Self {
            strategy: r.strategy.name().to_owned(),
            cycle: r.cycle.clone(),
            beta: r.beta,
            distance_km: r.distance_km,
            energy_kwh: r.energy_kwh,
            energy_kwh_per_100km: r.energy_kwh_per_100km,
            damage_per_cycle: PerPart {
                st1_sun: r.sun.damage.accounted(r.conventions.flanks),
                st2_pinion: r.pinion.damage.accounted(r.conventions.flanks),
            },
            fatigue_life_km: PerPart {
                st1_sun: r.sun.life_km,
                st2_pinion: r.pinion.life_km,
            },
            service_life_km: r.service_life_km,
            limiting_part: r.limiting_part.clone(),
            limiting_mode: r.limiting_mode,
            conventions: r.conventions,
            static_limits: r.static_limits,
            overload_steps: r.overload_steps,
            max_overload: r.max_overload,
            on_unfollowable: r.on_unfollowable,
            undelivered: r.undelivered,
            parts: Parts {
                st1_sun: r.sun.clone(),
                st2_pinion: r.pinion.clone(),
            },
            shifts: r.shift_count,
            runtime_s: r.runtime_s,
            tables_s: r.tables_s,
            fatigue_deviation_sq: r.fatigue_deviation_sq,
            fatigue_term: r.fatigue_term,
            damage_ratio: r.damage_ratio,
            threads: r.threads,
            storage: r.storage,
            memory: None,
        }
    }
}

/// Controller time per solve, ms.
#[derive(Debug, Clone, Copy, Serialize)]
pub(crate) struct SolveTimes {
    /// Mean controller time per solve (prediction, predicted stages' tables, horizon DP).
    pub(crate) mean: f64,
    /// Median.
    pub(crate) median: f64,
    /// 99th percentile (nearest rank).
    pub(crate) p99: f64,
    /// Slowest solve.
    pub(crate) max: f64,
}

/// The JSON object of a receding-horizon run.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct MpcSummary {
    #[serde(flatten)]
    pub(crate) base: Summary,
    pub(crate) horizon: usize,
    pub(crate) control_horizon: usize,
    pub(crate) predictor: PredictorArg,
    /// With exp-decay, the table's `negligible`: decayed requests below it, N m, were 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) decay_negligible_nm: Option<f64>,
    /// Runtime over the cycle's duration (below 1: faster than real time).
    pub(crate) real_time_factor: f64,
    pub(crate) solve_time_ms: SolveTimes,
    /// Steps that fell back to a one-step solve.
    pub(crate) fallbacks: usize,
    /// RMSE of the predicted speed on this cycle per step ahead (1, 2, ...), m/s, where the
    /// command computed it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) speed_rmse_m_s: Option<Vec<f64>>,
    /// RMSE of the predicted stages' wheel torque on this cycle per step ahead, N m (the road
    /// load of the predicted speed, or the predictor's own torque), where computed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) wheel_torque_rmse_nm: Option<Vec<f64>>,
}

impl MpcSummary {
    pub(crate) fn of(
        r: &EmsResult,
        options: &MpcOptions,
        predictor: PredictorArg,
        duration_s: f64,
    ) -> Self {
        let times = r.solve_times.unwrap_or(lifedrive_ems::SolveTimes {
            solves: 0,
            mean_s: 0.0,
            median_s: 0.0,
            p99_s: 0.0,
            max_s: 0.0,
        });
        Self {
            base: Summary::of(r),
            horizon: options.prediction_horizon,
            control_horizon: options.control_horizon,
            predictor,
            decay_negligible_nm: match &options.prediction {
                Prediction::ExpDecay { table, .. } => Some(table.negligible),
                _ => None,
            },
            speed_rmse_m_s: None,
            wheel_torque_rmse_nm: None,
            real_time_factor: if duration_s > 0.0 {
                r.runtime_s / duration_s
            } else {
                0.0
            },
            solve_time_ms: SolveTimes {
                mean: times.mean_s * 1e3,
                median: times.median_s * 1e3,
                p99: times.p99_s * 1e3,
                max: times.max_s * 1e3,
            },
            fallbacks: r.fallbacks,
        }
    }
}

/// A progress bar on stderr, hidden with `quiet` or when stderr is not a terminal.
pub(crate) fn progress(len: usize, quiet: bool, what: &str) -> ProgressBar {
    let target = if quiet || !std::io::stderr().is_terminal() {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    };
    let bar = ProgressBar::with_draw_target(Some(len as u64), target);
    if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {elapsed}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_owned());
    bar
}

/// Prints JSON to stdout.
pub(crate) fn print_json<T: Serialize>(value: &T) -> Result<()> {
    out!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}
