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

mod accuracy;
mod arx;
mod controller;
mod direct;
mod error;
mod forecast;
mod history;
mod markov;
mod plant;
mod predictor;
mod result;
mod run;
mod scenarios;
mod settings;
mod terminal;

/// The DP engine this crate drives, re-exported so that users name the same version.
pub use lifedrive_dp as dp;

pub use accuracy::{ChannelReader, ForecastError, forecast_error};
pub use arx::{Arx, ArxSignal};
pub use controller::{Decision, Mpc, Verdict};
pub use direct::DirectArx;
pub use error::MpcError;
pub use forecast::{
    Bounds, ChannelPredictor, ConstantAcceleration, DecayingAcceleration, ExpDecay, Forecaster,
    Hold, PredictorSpec, Preview,
};
pub use markov::{Classes, MarkovChain, MarkovPath};
pub use plant::{ModelPlant, Plant};
pub use predictor::{
    Channel, Component, DecayTable, DecayingRequest, Field, HoldLast, InfeasibleScenario,
    PerfectPreview, Predictor, Scalar, ThresholdBasis,
};
pub use result::{ClosedLoop, FallbackReason, RunStatus, StepStatus, TimingStats};
pub use run::{MpcObserver, Run, StepProgress};
pub use scenarios::{WeightedPath, cluster_paths};
pub use settings::{Fallback, MpcSettings, PlanFollowing};
pub use terminal::{Fixed, PerEndStep, TerminalSchedule};
