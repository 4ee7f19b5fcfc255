//! `speed4e mpc`: the receding-horizon controller with DP inside (the paper's section 3.3), on
//! one cycle or on several (each trip against its DP optimum, and the mix in aggregate).

use std::path::PathBuf;

use anyhow::Result;
use lifedrive_ems::{
    EmsResult, Gap, MpcOptions, Prediction, StageForecastError, Strategy, TripMix, Weights,
    stage_forecast_error,
};
use serde::Serialize;

use crate::dp::{TripsReport, print_summary, trip_name, without_steps};
use crate::study::{BetaArgs, MpcSummary, PredictorArg, ProblemArgs, Summary, print_json};
use crate::trips::{ems_for, over_trips, print_skipped};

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
    /// With `exp-decay`: a decayed wheel torque request below this, N m, is exactly 0
    /// (`DecayTable::negligible`); 0 keeps eq. (18) to the last bit.
    #[arg(long, value_name = "NM", default_value_t = lifedrive_ems::DecayTable::DEFAULT_NEGLIGIBLE)]
    pub(crate) negligible_torque: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
    /// Write the per-step trajectory to this CSV file (one cycle only).
    #[arg(long, value_name = "F.csv")]
    pub(crate) trajectory: Option<PathBuf>,
}

pub(crate) fn run(args: &Args) -> Result<()> {
    let beta = args.beta.beta()?;
    let mut prediction = args.predictor.prediction()?;
    if let Prediction::ExpDecay { table, .. } = &mut prediction {
        table.negligible = args.negligible_torque;
    }
    let options = MpcOptions::new(args.horizon, args.control_horizon).with_prediction(prediction);
    options.validate()?;
    let paths = args.problem.cycle_paths()?;
    if paths.len() > 1 {
        if args.trajectory.is_some() {
            anyhow::bail!("`--trajectory` writes one cycle's steps: give one `--cycle`");
        }
        return run_trips(args, beta, &options, &paths);
    }
    let loaded = args.problem.load_problem()?;
    let (r, plan) = args.problem.run(
        &loaded,
        &Weights::beta(beta),
        &Strategy::Mpc(options.clone()),
        args.trajectory.as_deref(),
    )?;
    let mut summary = MpcSummary::of(&r, &options, args.predictor, loaded.cycle.duration_s());
    summary.base.memory = Some(plan);
    // The horizon's predicted stages are 1..m_p - 1 steps ahead; the forecast error needs the
    // recorded stages, so a streamed run (a cycle too long for its tables) goes without it.
    if summary.base.memory.as_ref().map(|p| p.storage) == Some(lifedrive_ems::TableStorage::Tables)
    {
        let tables = loaded.ems.stage_tables(&loaded.cycle)?;
        let forecast = stage_forecast_error(
            &loaded.ems,
            &tables,
            &options.prediction,
            // No step ahead lies beyond the cycle (a horizon past it is cut to it).
            args.horizon.saturating_sub(1).clamp(1, tables.len().max(1)),
        )?;
        summary.speed_rmse_m_s = Some(forecast.speed_m_s);
        summary.wheel_torque_rmse_nm = Some(forecast.wheel_torque_nm);
    }
    if args.json {
        print_json(&summary)
    } else {
        print_summary(&summary.base);
        print_mpc_lines(&summary);
        Ok(())
    }
}

/// The receding-horizon lines of a summary.
fn print_mpc_lines(summary: &MpcSummary) {
    let negligible = summary
        .decay_negligible_nm
        .map(|n| format!(" (decayed requests below {n:e} N m are 0)"))
        .unwrap_or_default();
    out!(
        "horizon            m_p = {}, m_c = {}, {} predictor{negligible}, {} fallbacks",
        summary.horizon,
        summary.control_horizon,
        summary.predictor.name(),
        summary.fallbacks
    );
    out!(
        "real time          {:.2e} x the cycle's duration; per solve {:.3} ms mean, {:.3} ms median, {:.3} ms p99, {:.3} ms max",
        summary.real_time_factor,
        summary.solve_time_ms.mean,
        summary.solve_time_ms.median,
        summary.solve_time_ms.p99,
        summary.solve_time_ms.max
    );
    if let Some(rmse) = &summary.speed_rmse_m_s {
        out!(
            "speed forecast     RMSE per step ahead, m/s: {}",
            cells(rmse, 3)
        );
    }
    if let Some(rmse) = &summary.wheel_torque_rmse_nm {
        out!(
            "torque forecast    RMSE of the wheel torque per step ahead, N m: {}",
            cells(rmse, 1)
        );
    }
}

/// One trip of `mpc` over several cycles: the MPC run, the DP optimum of the same trip and the
/// gap between them.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct TripAgainstDp {
    pub(crate) mpc: MpcSummary,
    pub(crate) dp: Summary,
    pub(crate) gap_to_dp: Gap,
}

/// The aggregate of `mpc` over several cycles.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct MpcAggregate {
    pub(crate) mpc: TripMix,
    pub(crate) dp: TripMix,
    /// The mix's MPC against the mix's DP (summed energies and J, lives of the summed damage).
    pub(crate) gap_to_dp: Gap,
    /// The forecast error over every trip, pooled.
    pub(crate) forecast: StageForecastError,
    /// Controller time per solve over every trip, us: the mean, and the worst trip's p99.
    pub(crate) solve_time_us_mean: f64,
    pub(crate) solve_time_us_p99_worst_trip: f64,
}

fn run_trips(args: &Args, beta: f64, options: &MpcOptions, paths: &[PathBuf]) -> Result<()> {
    let (ems, threads) = ems_for(&args.problem, paths.len())?;
    let weights = Weights::beta(beta);
    let ahead = args.horizon.saturating_sub(1).max(1);
    let outcomes = over_trips(&args.problem, &ems, paths, threads, |trip| {
        let mpc = without_steps(ems.mpc(&trip.tables, &weights, options)?);
        let dp = without_steps(ems.dp(&trip.tables, &weights)?);
        let forecast = stage_forecast_error(&ems, &trip.tables, &options.prediction, ahead)?;
        Ok((mpc, dp, forecast, trip.cycle.duration_s()))
    })?;
    let mut trips = Vec::with_capacity(outcomes.done.len());
    for (_, (mpc, dp, forecast, duration_s)) in &outcomes.done {
        let mut m = MpcSummary::of(mpc, options, args.predictor, *duration_s);
        m.speed_rmse_m_s = Some(forecast.speed_m_s.clone());
        m.wheel_torque_rmse_nm = Some(forecast.wheel_torque_nm.clone());
        trips.push(TripAgainstDp {
            mpc: m,
            dp: Summary::of(dp),
            gap_to_dp: Gap::between(mpc, dp),
        });
    }
    let mpc_mix = TripMix::of(outcomes.done.iter().map(|(_, t)| &t.0))?;
    let dp_mix = TripMix::of(outcomes.done.iter().map(|(_, t)| &t.1))?;
    let forecasts: Vec<StageForecastError> =
        outcomes.done.iter().map(|(_, t)| t.2.clone()).collect();
    let runs: Vec<&EmsResult> = outcomes.done.iter().map(|(_, t)| &t.0).collect();
    let solve_us = crate::horizon::solve_us(&runs);
    let aggregate = MpcAggregate {
        gap_to_dp: Gap::between_mixes(&mpc_mix, &dp_mix),
        mpc: mpc_mix,
        dp: dp_mix,
        forecast: StageForecastError::pooled(&forecasts),
        solve_time_us_mean: solve_us.mean,
        solve_time_us_p99_worst_trip: solve_us.p99,
    };
    #[derive(Serialize)]
    struct Report {
        #[serde(flatten)]
        trips: TripsReport<TripAgainstDp>,
        /// The MPC and DP mixes and the gap.
        against_dp: MpcAggregate,
    }
    let report = Report {
        trips: TripsReport {
            cycles: paths.len(),
            trips,
            skipped: outcomes.skipped.clone(),
            aggregate: aggregate.mpc.clone(),
            threads: outcomes.threads,
        },
        against_dp: aggregate,
    };
    if args.json {
        return print_json(&report);
    }
    let a = &report.against_dp;
    out!(
        "MPC m_p = {}, m_c = {}, {} predictor, beta {:.3e}, {} of {} cycles; gaps to each trip's DP",
        args.horizon,
        args.control_horizon,
        args.predictor.name(),
        beta,
        report.trips.trips.len(),
        report.trips.cycles
    );
    out!(
        "| trip | km | kWh/100 km | service life km | J (MJ) | energy gap % | life gap % | J gap % | solve us median | p99 | fallbacks |"
    );
    out!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for ((path, (mpc, ..)), t) in outcomes.done.iter().zip(&report.trips.trips) {
        out!(
            "| {} | {:.3} | {:.3} | {:.4e} | {:.4} | {:+.3} | {:+.2} | {:+.4} | {:.1} | {:.1} | {} |",
            trip_name(path),
            t.mpc.base.distance_km,
            t.mpc.base.energy_kwh_per_100km,
            t.mpc.base.service_life_km,
            mpc.objective_j / 1e6,
            100.0 * t.gap_to_dp.energy,
            100.0 * t.gap_to_dp.service_life,
            100.0 * t.gap_to_dp.objective,
            t.mpc.solve_time_ms.median * 1e3,
            t.mpc.solve_time_ms.p99 * 1e3,
            t.mpc.fallbacks
        );
    }
    out!(
        "| **all {} trips** | {:.3} | {:.3} | {:.4e} | {:.4} | {:+.3} | {:+.2} | {:+.4} | {:.1} (mean) | {:.1} (worst) | |",
        a.mpc.trips,
        a.mpc.distance_km,
        a.mpc.energy_kwh_per_100km,
        a.mpc.service_life_km,
        a.mpc.objective_j / 1e6,
        100.0 * a.gap_to_dp.energy,
        100.0 * a.gap_to_dp.service_life,
        100.0 * a.gap_to_dp.objective,
        a.solve_time_us_mean,
        a.solve_time_us_p99_worst_trip
    );
    crate::trips::print_undelivered(&a.mpc.undelivered);
    out!(
        "DP of the mix      {:.3} kWh/100 km, service life {:.4e} km ({} limits)",
        a.dp.energy_kwh_per_100km,
        a.dp.service_life_km,
        a.dp.limiting_part
    );
    out!(
        "speed forecast     RMSE per step ahead over every trip, m/s: {}",
        cells(&a.forecast.speed_m_s, 3)
    );
    out!(
        "torque forecast    RMSE of the wheel torque per step ahead, N m: {}",
        cells(&a.forecast.wheel_torque_nm, 1)
    );
    print_skipped(&report.trips.skipped);
    Ok(())
}

/// `1: v1, 2: v2, ...` with `digits` decimals: a value per step ahead.
fn cells(v: &[f64], digits: usize) -> String {
    v.iter()
        .enumerate()
        .map(|(i, e)| format!("{}: {e:.digits$}", i + 1))
        .collect::<Vec<_>>()
        .join(", ")
}
