//! `speed4e sweep-beta` (DP at the 20 weights of eq. 20) and `speed4e sweep-horizon` (MPC over a
//! range of prediction horizons).

use anyhow::{Result, bail};
use lifedrive_ems::{DpSweep, MpcOptions, PAPER_BETA_COUNT, Weights, paper_beta};
use serde::Serialize;

use crate::study::{
    BetaArgs, MpcSummary, PredictorArg, ProblemArgs, Summary, print_json, progress,
};

/// Arguments of `sweep-beta`.
#[derive(Debug, clap::Args)]
pub(crate) struct BetaSweepArgs {
    #[command(flatten)]
    pub(crate) problem: ProblemArgs,
    /// Print a JSON array instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
    /// No progress bar.
    #[arg(long)]
    pub(crate) quiet: bool,
}

/// Arguments of `sweep-horizon`.
#[derive(Debug, clap::Args)]
pub(crate) struct HorizonSweepArgs {
    #[command(flatten)]
    pub(crate) problem: ProblemArgs,
    #[command(flatten)]
    pub(crate) beta: BetaArgs,
    /// First prediction horizon `m_p`.
    #[arg(long, default_value_t = 5)]
    pub(crate) from: usize,
    /// Last prediction horizon `m_p` (included).
    #[arg(long, default_value_t = 15)]
    pub(crate) to: usize,
    /// Control horizon `m_c`.
    #[arg(long, default_value_t = 1)]
    pub(crate) control_horizon: usize,
    /// How the wheel request over the horizon is predicted.
    #[arg(long, value_enum, default_value_t = PredictorArg::ExpDecay)]
    pub(crate) predictor: PredictorArg,
    /// Print a JSON array instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
    /// No progress bar.
    #[arg(long)]
    pub(crate) quiet: bool,
}

/// One element of a sweep's array: the run and the index `p` of its weight in eq. (20).
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Swept<T> {
    /// `null` for a weight that is not one of eq. (20).
    pub(crate) p: Option<usize>,
    #[serde(flatten)]
    pub(crate) run: T,
}

/// DP at every weight of eq. (20) on one set of tables and one solver workspace.
pub(crate) fn beta_sweep(
    loaded: &crate::study::Loaded,
    quiet: bool,
) -> Result<Vec<(lifedrive_ems::EmsResult, Swept<Summary>)>> {
    let bar = progress(PAPER_BETA_COUNT, quiet, "DP beta sweep");
    let mut sweep = DpSweep::with_threads(&loaded.tables, loaded.ems.settings().threads)?;
    let mut out = Vec::with_capacity(PAPER_BETA_COUNT);
    for p in 0..PAPER_BETA_COUNT {
        let r = sweep.solve(&loaded.ems, &Weights::beta(paper_beta(p)?))?;
        let s = Summary::of(&r);
        out.push((r, Swept { p: Some(p), run: s }));
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(out)
}

pub(crate) fn run_beta(args: &BetaSweepArgs) -> Result<()> {
    let loaded = args.problem.load(lifedrive_ems::PAPER_BETA_COUNT)?;
    let sweep = beta_sweep(&loaded, args.quiet)?;
    let rows: Vec<&Swept<Summary>> = sweep.iter().map(|(_, s)| s).collect();
    if args.json {
        return print_json(&rows);
    }
    out!(
        "| p | beta | kWh/100 km | D_sun | D_pinion | sum dD^2 | service life km | limiting | shifts | runtime ms |"
    );
    out!("|---|---|---|---|---|---|---|---|---|---|");
    for row in rows {
        let s = &row.run;
        out!(
            "| {} | {:.1e} | {:.3} | {:.3e} | {:.3e} | {:.3e} | {:.4e} | {} | {} | {:.1} |",
            row.p.unwrap_or(0),
            s.beta,
            s.energy_kwh_per_100km,
            s.damage_per_cycle.st1_sun,
            s.damage_per_cycle.st2_pinion,
            s.fatigue_deviation_sq,
            s.service_life_km,
            s.limiting_part,
            s.shifts,
            s.runtime_s * 1e3
        );
    }
    Ok(())
}

/// MPC for every `m_p` in `horizons` at one weight.
pub(crate) fn horizon_sweep(
    loaded: &crate::study::Loaded,
    beta: f64,
    horizons: &[usize],
    control_horizon: usize,
    predictor: PredictorArg,
    quiet: bool,
) -> Result<Vec<(lifedrive_ems::EmsResult, MpcSummary)>> {
    let bar = progress(
        horizons.len(),
        quiet,
        &format!("MPC horizon sweep ({})", predictor.name()),
    );
    let mut out = Vec::with_capacity(horizons.len());
    for &m_p in horizons {
        let options =
            MpcOptions::new(m_p, control_horizon).with_prediction(predictor.prediction()?);
        options.validate()?;
        let r = loaded
            .ems
            .mpc(&loaded.tables, &Weights::beta(beta), &options)?;
        let s = MpcSummary::of(&r, &options, predictor, loaded.cycle.duration_s());
        out.push((r, s));
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(out)
}

pub(crate) fn run_horizon(args: &HorizonSweepArgs) -> Result<()> {
    if args.from == 0 || args.from > args.to {
        bail!(
            "`--from` = {} and `--to` = {} are invalid: expected 1 <= from <= to",
            args.from,
            args.to
        );
    }
    let beta = args.beta.beta()?;
    let p = match (args.beta.beta, args.beta.p) {
        (Some(_), _) => None,
        (None, p) => Some(p.unwrap_or(14)),
    };
    let horizons: Vec<usize> = (args.from..=args.to).collect();
    let loaded = args.problem.load(horizons.len() + 1)?;
    let sweep = horizon_sweep(
        &loaded,
        beta,
        &horizons,
        args.control_horizon,
        args.predictor,
        args.quiet,
    )?;
    let rows: Vec<Swept<&MpcSummary>> = sweep.iter().map(|(_, s)| Swept { p, run: s }).collect();
    if args.json {
        return print_json(&rows);
    }
    out!(
        "| m_p | kWh/100 km | D_sun | D_pinion | service life km | limiting | shifts | runtime ms | real-time factor |"
    );
    out!("|---|---|---|---|---|---|---|---|---|");
    for row in rows {
        let s = row.run;
        out!(
            "| {} | {:.3} | {:.3e} | {:.3e} | {:.4e} | {} | {} | {:.1} | {:.2e} |",
            s.horizon,
            s.base.energy_kwh_per_100km,
            s.base.damage_per_cycle.st1_sun,
            s.base.damage_per_cycle.st2_pinion,
            s.base.service_life_km,
            s.base.limiting_part,
            s.base.shifts,
            s.base.runtime_s * 1e3,
            s.real_time_factor
        );
    }
    Ok(())
}
