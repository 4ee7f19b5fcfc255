//! `speed4e dp`: the offline optimum of the whole cycle (eqs. 11-16), of one cycle or of several
//! (each trip and the mix in aggregate).

use std::path::PathBuf;

use anyhow::Result;
use lifedrive_ems::{EmsResult, Strategy, TripMix, Weights};
use serde::Serialize;

use crate::study::{BetaArgs, ProblemArgs, Summary, print_json};
use crate::trips::{Skipped, display, ems_for, over_trips, print_skipped};

/// Arguments of `dp`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    #[command(flatten)]
    pub(crate) problem: ProblemArgs,
    #[command(flatten)]
    pub(crate) beta: BetaArgs,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
    /// Write the per-step trajectory to this CSV file (one cycle only).
    #[arg(long, value_name = "F.csv")]
    pub(crate) trajectory: Option<PathBuf>,
}

/// The JSON object of a command over several cycles.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct TripsReport<T> {
    /// Cycles asked for.
    pub(crate) cycles: usize,
    /// Each trip run, in the order given.
    pub(crate) trips: Vec<T>,
    /// Trips left out as unfollowable (`--on-unfollowable skip`).
    pub(crate) skipped: Vec<Skipped>,
    /// The trips run as one mix of driving.
    pub(crate) aggregate: TripMix,
    /// Threads the trips ran on (one trip per thread; each trip's DP serial).
    pub(crate) threads: usize,
}

pub(crate) fn run(args: &Args) -> Result<()> {
    let beta = args.beta.beta()?;
    let paths = args.problem.cycle_paths()?;
    if paths.len() > 1 {
        if args.trajectory.is_some() {
            anyhow::bail!("`--trajectory` writes one cycle's steps: give one `--cycle`");
        }
        return run_trips(args, beta, &paths);
    }
    let problem = args.problem.load_problem()?;
    let (r, plan) = args.problem.run(
        &problem,
        &Weights::beta(beta),
        &Strategy::Dp,
        args.trajectory.as_deref(),
    )?;
    let mut summary = Summary::of(&r);
    summary.memory = Some(plan);
    if args.json {
        print_json(&summary)
    } else {
        print_summary(&summary);
        Ok(())
    }
}

/// A result without its per-step records (what a report over many trips keeps).
pub(crate) fn without_steps(mut r: EmsResult) -> EmsResult {
    r.steps = Vec::new();
    r
}

fn run_trips(args: &Args, beta: f64, paths: &[PathBuf]) -> Result<()> {
    let (ems, threads) = ems_for(&args.problem, paths.len())?;
    let weights = Weights::beta(beta);
    let outcomes = over_trips(&args.problem, &ems, paths, threads, |trip| {
        Ok(without_steps(ems.dp(&trip.tables, &weights)?))
    })?;
    let results: Vec<&EmsResult> = outcomes.done.iter().map(|(_, r)| r).collect();
    let report = TripsReport {
        cycles: paths.len(),
        trips: results.iter().map(|r| Summary::of(r)).collect(),
        skipped: outcomes.skipped.clone(),
        aggregate: TripMix::of(results.iter().copied())?,
        threads: outcomes.threads,
    };
    if args.json {
        return print_json(&report);
    }
    out!(
        "DP, beta {:.3e}, {} of {} cycles",
        beta,
        report.trips.len(),
        report.cycles
    );
    out!(
        "| trip | km | kWh/100 km | J (MJ) | D_sun | D_pinion | service life km | limiting | shifts |"
    );
    out!("|---|---:|---:|---:|---:|---:|---:|---|---:|");
    for ((path, r), s) in outcomes.done.iter().zip(&report.trips) {
        out!(
            "| {} | {:.3} | {:.3} | {:.4} | {:.3e} | {:.3e} | {:.4e} | {} | {} |",
            trip_name(path),
            s.distance_km,
            s.energy_kwh_per_100km,
            r.objective_j / 1e6,
            s.damage_per_cycle.st1_sun,
            s.damage_per_cycle.st2_pinion,
            s.service_life_km,
            s.limiting_part,
            s.shifts
        );
    }
    print_mix_row(&report.aggregate);
    crate::trips::print_undelivered(&report.aggregate.undelivered);
    print_skipped(&report.skipped);
    Ok(())
}

/// A trip's short name: its file name.
pub(crate) fn trip_name(path: &std::path::Path) -> String {
    path.file_name()
        .map_or_else(|| display(path), |n| n.to_string_lossy().into_owned())
}

/// The aggregate row of a trips table.
fn print_mix_row(m: &TripMix) {
    let flanks = m.conventions.flanks;
    out!(
        "| **all {} trips** | {:.3} | {:.3} | {:.4} | {:.3e} | {:.3e} | {:.4e} | {} | {} |",
        m.trips,
        m.distance_km,
        m.energy_kwh_per_100km,
        m.objective_j / 1e6,
        m.sun.pitting.accounted(flanks),
        m.pinion.pitting.accounted(flanks),
        m.service_life_km,
        m.limiting_part,
        m.shift_count
    );
}

/// The human-readable form of a summary.
pub(crate) fn print_summary(s: &Summary) {
    out!("strategy           {} on {}", s.strategy, s.cycle);
    out!("beta               {:.3e}", s.beta);
    out!("distance           {:.3} km", s.distance_km);
    out!(
        "energy             {:.4} kWh ({:.3} kWh/100 km)",
        s.energy_kwh,
        s.energy_kwh_per_100km
    );
    out!(
        "damage per cycle   ST1 sun {:.4e}, ST2 pinion {:.4e}",
        s.damage_per_cycle.st1_sun,
        s.damage_per_cycle.st2_pinion
    );
    out!(
        "fatigue life       ST1 sun {:.4e} km, ST2 pinion {:.4e} km",
        s.fatigue_life_km.st1_sun,
        s.fatigue_life_km.st2_pinion
    );
    out!(
        "service life       {:.4e} km ({} limits)",
        s.service_life_km,
        s.limiting_part
    );
    out!("shifts             {}", s.shifts);
    crate::trips::print_undelivered(&s.undelivered);
    if let Some(m) = &s.memory {
        out!(
            "storage            {} (estimate {:.0} MB, budget {:.0} MB)",
            s.storage.name(),
            m.estimate_bytes as f64 / 1e6,
            m.budget_bytes as f64 / 1e6
        );
    }
    out!(
        "runtime            {:.1} ms (+ {:.1} ms stage tables)",
        s.runtime_s * 1e3,
        s.tables_s * 1e3
    );
}
