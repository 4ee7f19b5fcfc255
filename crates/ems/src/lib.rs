#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::todo,
        clippy::unimplemented,
        clippy::dbg_macro
    )
)]

mod calibration;
mod controller;
mod dp;
mod dp_accumulated;
mod em1_only;
mod ems;
mod error;
mod evaluate;
mod greedy;
mod memory;
mod mix;
mod model;
mod mpc;
mod parallel;
mod predicted;
mod result;
mod sensitivity;
mod settings;
mod strategy;
mod streaming;
mod tables;
mod trips;

pub use calibration::{
    Brackets, CalibrationReport, CalibrationStep, CalibrationTargets, Knobs, calibrate, dp_on,
    knobs_of, with_knobs,
};
pub use controller::{Command, Speed4eController};
pub use dp::DpSweep;
pub use ems::Ems;
pub use error::{EmsError, Shortfall};
pub use memory::{
    MemoryPlan, STREAMING_BLOCK, StorageChoice, TableStorage, cycle_bytes,
    default_memory_budget_bytes, parse_bytes,
};
pub use mix::{Gap, MixPart, TripMix};
pub use predicted::{
    StageForecastError, sample_forecast_residuals, sample_forecast_spread, sample_increment_spread,
    stage_forecast_error,
};
pub use result::{
    EmsResult, FlankDamages, ModeResult, PartResult, SolveTimes, StepRecord, StrategyKind,
    Undelivered,
};
pub use sensitivity::{
    CauchySchwarz, Gain, PAPER_BETA14_GAIN_PCT, Recalibration, SensitivityOptions, SetOutcome,
    closest_to_paper, convention_sets, sensitivity, sensitivity_set, sensitivity_threads,
};
pub use settings::{
    AccumulatedSettings, BetaScaling, Conventions, DamageMeasure, EmpiricalPaths, EmsSettings,
    FlankAccounting, MpcOptions, OnUnfollowable, PAPER_BETA_COUNT, Prediction, ScenarioGap,
    ShiftCost, SpeedPaths, SpeedPrediction, StageScenarios, StaticLimits, Weights, miner_name,
    paper_beta, paper_betas, static_name,
};
pub use strategy::Strategy;
pub use streaming::StepSink;

/// The fatigue crate's conventions and failure modes, as the settings and results name them.
pub use lifedrive_fatigue::{FailureMode, MinerRule, StaticConvention};
pub use tables::{ControlLayout, Entry, OperatingTables, Stage, StageTables};
pub use trips::{
    TrainedSpeed, TripSet, fit_speed_predictor, speed_forecast_rmse, step_speeds,
    trip_sample_speeds, trip_speeds, trip_split,
};

/// The time-constant table of eq. (19), from `lifedrive-mpc` (used by [`Prediction::ExpDecay`]).
pub use lifedrive_mpc::DecayTable;

/// The speed forecasters of [`Prediction::Speed`] and their range, from `lifedrive-mpc`.
pub use lifedrive_mpc::{ArxSignal, Bounds, DirectArx, PredictorSpec};

/// The clustering of forecast-error paths into the scenarios of
/// [`Prediction::SampleSpeedEmpiricalPaths`], from `lifedrive-mpc`.
pub use lifedrive_mpc::{InfeasibleScenario, WeightedPath, cluster_paths};
