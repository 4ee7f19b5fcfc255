//! `speed4e mpc`: the receding-horizon controller with DP inside (the paper's section 3.3).

use std::path::PathBuf;

use anyhow::Result;
use lifedrive_ems::{MpcOptions, Strategy, Weights, speed_forecast_rmse};

use crate::dp::print_summary;
use crate::study::{BetaArgs, MpcSummary, PredictorArg, ProblemArgs, print_json};

/// Arguments of `mpc`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    #[command(flatten)]
    pub(crate) problem: ProblemArgs,
    #[command(flatten)]
    pub(crate) beta: BetaArgs,
    /// Prediction horizon `m_p`, stages.
    #[arg(long, default_value_t = 9)]
    pub(crate) horizon: usize,
    /// Control horizon `m_c`: controls applied per solve.
    #[arg(long, default_value_t = 1)]
    pub(crate) control_horizon: usize,
    /// How the wheel request over the horizon is predicted.
    #[arg(long, value_enum, default_value_t = PredictorArg::ExpDecay)]
    pub(crate) predictor: PredictorArg,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
    /// Write the per-step trajectory to this CSV file.
    #[arg(long, value_name = "F.csv")]
    pub(crate) trajectory: Option<PathBuf>,
}

pub(crate) fn run(args: &Args) -> Result<()> {
    let beta = args.beta.beta()?;
    let options = MpcOptions::new(args.horizon, args.control_horizon)
        .with_prediction(args.predictor.prediction()?);
    options.validate()?;
    let loaded = args.problem.load_problem()?;
    let (r, plan) = args.problem.run(
        &loaded,
        &Weights::beta(beta),
        &Strategy::Mpc(options.clone()),
        args.trajectory.as_deref(),
    )?;
    let mut summary = MpcSummary::of(&r, &options, args.predictor, loaded.cycle.duration_s());
    summary.base.memory = Some(plan);
    // The horizon's predicted stages are 1..m_p - 1 steps ahead.
    summary.speed_rmse_m_s = speed_forecast_rmse(
        &options.prediction,
        &loaded.cycle,
        args.horizon.saturating_sub(1).max(1),
    )?;
    if args.json {
        print_json(&summary)
    } else {
        print_summary(&summary.base);
        out!(
            "horizon            m_p = {}, m_c = {}, {} predictor, {} fallbacks",
            summary.horizon,
            summary.control_horizon,
            summary.predictor.name(),
            summary.fallbacks
        );
        out!(
            "real time          {:.2e} x the cycle's duration; per solve {:.3} ms mean, {:.3} ms p99, {:.3} ms max",
            summary.real_time_factor,
            summary.solve_time_ms.mean,
            summary.solve_time_ms.p99,
            summary.solve_time_ms.max
        );
        if let Some(rmse) = &summary.speed_rmse_m_s {
            let cells: Vec<String> = rmse
                .iter()
                .enumerate()
                .map(|(i, e)| format!("{}: {e:.3}", i + 1))
                .collect();
            out!(
                "speed forecast     RMSE per step ahead, m/s: {}",
                cells.join(", ")
            );
        }
        Ok(())
    }
}
