//! `speed4e sweep-beta` (DP at the 20 weights of eq. 20), and the MPC horizon sweep of one
//! predictor that `reproduce` runs.

use anyhow::Result;
use lifedrive_ems::{MpcOptions, PAPER_BETA_COUNT, Weights, paper_beta};
use serde::Serialize;

use crate::study::{MpcSummary, PredictorArg, ProblemArgs, Summary, print_json, progress};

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

/// One element of a sweep's array: the run and the index `p` of its weight in eq. (20).
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Swept<T> {
    /// `null` for a weight that is not one of eq. (20).
    pub(crate) p: Option<usize>,
    #[serde(flatten)]
    pub(crate) run: T,
}

/// DP at every weight of eq. (20) on one set of tables, spread over the threads.
pub(crate) fn beta_sweep(
    loaded: &crate::study::Loaded,
    quiet: bool,
) -> Result<Vec<(lifedrive_ems::EmsResult, Swept<Summary>)>> {
    let bar = progress(PAPER_BETA_COUNT, quiet, "DP beta sweep");
    let betas = (0..PAPER_BETA_COUNT)
        .map(paper_beta)
        .collect::<Result<Vec<f64>, _>>()?;
    // The weights are spread over `--threads` (`Ems::dp_sweep`), so the bar moves once.
    let results = loaded
        .ems
        .dp_sweep(&loaded.tables, &betas, &Weights::default())?;
    bar.inc(PAPER_BETA_COUNT as u64);
    bar.finish_and_clear();
    Ok(results
        .into_iter()
        .enumerate()
        .map(|(p, r)| {
            let s = Summary::of(&r);
            (r, Swept { p: Some(p), run: s })
        })
        .collect())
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
