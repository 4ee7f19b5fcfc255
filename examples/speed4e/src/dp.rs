//! `speed4e dp`: the offline optimum of the whole cycle (eqs. 11-16).

use std::path::PathBuf;

use anyhow::Result;
use lifedrive_ems::{Strategy, Weights};

use crate::study::{BetaArgs, ProblemArgs, Summary, print_json};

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
    /// Write the per-step trajectory to this CSV file.
    #[arg(long, value_name = "F.csv")]
    pub(crate) trajectory: Option<PathBuf>,
}

pub(crate) fn run(args: &Args) -> Result<()> {
    let beta = args.beta.beta()?;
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
