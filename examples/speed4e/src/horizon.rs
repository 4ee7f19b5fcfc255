//! `speed4e sweep-horizon`: the horizon study in one command. Predictors x prediction horizons
//! `m_p` x weights, on one cycle or a set of trips (the trained predictors fitted on the train
//! trips of `cycles/real/SPLIT.tsv` only), each against the DP optimum of the same trips: the
//! closed-loop cost J, energy and life and their gaps to DP, the forecast error of speed and
//! wheel torque at each step ahead, and the controller's time per solve; a table or JSON, and
//! with `--out` the CSVs and SVG figures.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use lifedrive_ems::{
    EmsResult, Gap, MpcOptions, Prediction, StageForecastError, TripMix, Weights, paper_beta,
    stage_forecast_error,
};
use plotters::chart::SeriesLabelPosition::{UpperLeft, UpperRight};
use plotters::style::RGBColor;
use rayon::prelude::*;
use serde::Serialize;

use crate::dp::{trip_name, without_steps};
use crate::plot::{Axis, Series, Style, chart, figure};
use crate::study::{PredictorArg, ProblemArgs, print_json, progress};
use crate::trips::{Skipped, over_trips, print_skipped};

/// Arguments of `sweep-horizon`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    #[command(flatten)]
    pub(crate) problem: ProblemArgs,
    /// Fatigue weights by their index `p` of eq. (20), comma-separated (`--p 1,14`); default 14.
    #[arg(long, value_delimiter = ',', conflicts_with = "beta")]
    pub(crate) p: Vec<usize>,
    /// Fatigue weights `beta` on the paper's raw scale, comma-separated, instead of `--p`.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub(crate) beta: Vec<f64>,
    /// First prediction horizon `m_p`.
    #[arg(long, default_value_t = 5)]
    pub(crate) from: usize,
    /// Last prediction horizon `m_p` (included).
    #[arg(long, default_value_t = 15)]
    pub(crate) to: usize,
    /// The horizons `m_p`, comma-separated, instead of `--from`..`--to`.
    #[arg(long, value_delimiter = ',', conflicts_with_all = ["from", "to"])]
    pub(crate) horizons: Vec<usize>,
    /// Control horizon `m_c`.
    #[arg(long, default_value_t = 1)]
    pub(crate) control_horizon: usize,
    /// The predictors, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "exp-decay")]
    pub(crate) predictor: Vec<PredictorArg>,
    /// Every predictor (exp-decay, hold, perfect, constant- and decaying-acceleration, markov,
    /// arx, markov-samples, arx-samples, direct-arx-samples, arx-samples-scenarios,
    /// direct-arx-paths, direct-arx-clusters) instead of `--predictor`.
    #[arg(long)]
    pub(crate) all_predictors: bool,
    /// Print a JSON array instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
    /// No progress bar.
    #[arg(long)]
    pub(crate) quiet: bool,
    /// Write `horizon_study.csv`, `horizon_forecast.csv`, `horizon_gap.svg` and
    /// `horizon_runtime.svg` into this directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub(crate) out: Option<PathBuf>,
}

/// Every predictor, in the order of the tables and figures.
const ALL: [PredictorArg; 13] = [
    PredictorArg::ExpDecay,
    PredictorArg::Hold,
    PredictorArg::ConstantAcceleration,
    PredictorArg::DecayingAcceleration,
    PredictorArg::Markov,
    PredictorArg::Arx,
    PredictorArg::MarkovSamples,
    PredictorArg::ArxSamples,
    PredictorArg::DirectArxSamples,
    PredictorArg::ArxSamplesScenarios,
    PredictorArg::DirectArxPaths,
    PredictorArg::DirectArxClusters,
    PredictorArg::Perfect,
];

/// Controller time per solve, us.
#[derive(Debug, Clone, Copy, Serialize)]
pub(crate) struct SolveUs {
    /// Mean over every solve of every trip.
    pub(crate) mean: f64,
    /// Median (one cycle); over several, the median of the trips' medians.
    pub(crate) median: f64,
    /// 99th percentile (one cycle; nearest rank); over several, the worst trip's.
    pub(crate) p99: f64,
    /// Slowest solve.
    pub(crate) max: f64,
}

/// One trip of a row.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct TripRow {
    pub(crate) cycle: String,
    pub(crate) distance_km: f64,
    pub(crate) energy_kwh_per_100km: f64,
    pub(crate) service_life_km: f64,
    pub(crate) objective_j: f64,
    pub(crate) gap_to_dp: Gap,
    pub(crate) fallbacks: usize,
}

/// One element of the JSON array: a predictor at one horizon and weight over the cycles.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Row {
    /// `null` for a weight that is not one of eq. (20).
    pub(crate) p: Option<usize>,
    pub(crate) beta: f64,
    pub(crate) predictor: PredictorArg,
    pub(crate) horizon: usize,
    pub(crate) control_horizon: usize,
    /// The MPC over the cycles run, as one mix.
    pub(crate) mpc: TripMix,
    /// The DP optimum of the same cycles, as one mix.
    pub(crate) dp: TripMix,
    /// MPC against DP: energy, service life and the objective J (fractions).
    pub(crate) gap_to_dp: Gap,
    /// RMSE of the predicted speed, m/s, at `1..m_p - 1` steps ahead (every cycle pooled).
    pub(crate) speed_rmse_m_s: Vec<f64>,
    /// RMSE of the predicted wheel torque, N m, at `1..m_p - 1` steps ahead.
    pub(crate) wheel_torque_rmse_nm: Vec<f64>,
    pub(crate) solve_time_us: SolveUs,
    /// The controller's whole time over the cycles, s.
    pub(crate) runtime_s: f64,
    /// `runtime_s` per step, us.
    pub(crate) runtime_per_step_us: f64,
    pub(crate) fallbacks: usize,
    /// Each cycle (several cycles only).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub(crate) trips: Vec<TripRow>,
}

/// What one trip gives: DP per weight, forecast per predictor, MPC per (weight, predictor,
/// horizon).
struct TripDone {
    name: String,
    steps: usize,
    dp: Vec<EmsResult>,
    forecast: Vec<StageForecastError>,
    mpc: Vec<EmsResult>,
}

enum Job {
    Dp(usize),
    Forecast(usize),
    Mpc(usize, usize, usize),
}

enum JobDone {
    Run(Box<EmsResult>),
    Forecast(StageForecastError),
}

impl Args {
    fn horizons(&self) -> Result<Vec<usize>> {
        let hs: Vec<usize> = if self.horizons.is_empty() {
            if self.from == 0 || self.from > self.to {
                bail!(
                    "`--from` = {} and `--to` = {} are invalid: expected 1 <= from <= to",
                    self.from,
                    self.to
                );
            }
            (self.from..=self.to).collect()
        } else {
            self.horizons.clone()
        };
        if let Some(&h) = hs.iter().find(|&&h| h == 0) {
            bail!("`--horizons` = {h} is invalid: expected every m_p >= 1");
        }
        Ok(hs)
    }

    /// The weights with their index `p` of eq. (20) where they have one.
    fn weights(&self) -> Result<Vec<(Option<usize>, f64)>> {
        if !self.beta.is_empty() {
            return self
                .beta
                .iter()
                .map(|&b| {
                    if !(b.is_finite() && b >= 0.0) {
                        bail!("`--beta` = {b} is invalid: expected a finite number >= 0");
                    }
                    Ok((None, b))
                })
                .collect();
        }
        let ps = if self.p.is_empty() {
            vec![14]
        } else {
            self.p.clone()
        };
        ps.into_iter()
            .map(|p| Ok((Some(p), paper_beta(p)?)))
            .collect()
    }

    fn predictors(&self) -> Vec<PredictorArg> {
        if self.all_predictors {
            ALL.to_vec()
        } else {
            let mut v = self.predictor.clone();
            v.dedup();
            v
        }
    }
}

pub(crate) fn run(args: &Args) -> Result<()> {
    let horizons = args.horizons()?;
    let weights = args.weights()?;
    let predictors = args.predictors();
    let predictions: Vec<Prediction> = predictors
        .iter()
        .map(|p| p.prediction())
        .collect::<Result<_>>()?;
    for &m_p in &horizons {
        MpcOptions::new(m_p, args.control_horizon).validate()?;
    }
    let paths = args.problem.cycle_paths()?;
    // Every run's DP serial: the parallel work is the trips, or one cycle's runs.
    let ems = args.problem.load_ems(Some(1))?;
    let threads = args
        .problem
        .threads
        .unwrap_or_else(|| {
            std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
        })
        .max(1);
    let max_ahead = horizons
        .iter()
        .copied()
        .max()
        .unwrap_or(1)
        .saturating_sub(1)
        .max(1);
    let (nb, np, nh) = (weights.len(), predictors.len(), horizons.len());
    let bar = progress(paths.len(), args.quiet, "MPC horizon study");
    // Several trips: one per thread. One cycle: its runs spread over the threads instead.
    let inner_threads = if paths.len() > 1 { 1 } else { threads };
    let outcomes = over_trips(&args.problem, &ems, &paths, threads, |trip| {
        let mut jobs: Vec<Job> = (0..nb).map(Job::Dp).collect();
        jobs.extend((0..np).map(Job::Forecast));
        for b in 0..nb {
            for p in 0..np {
                jobs.extend((0..nh).map(|h| Job::Mpc(b, p, h)));
            }
        }
        let one = |job: &Job| -> Result<JobDone> {
            Ok(match *job {
                Job::Dp(b) => JobDone::Run(Box::new(without_steps(
                    ems.dp(&trip.tables, &Weights::beta(weights[b].1))?,
                ))),
                Job::Forecast(p) => JobDone::Forecast(stage_forecast_error(
                    &ems,
                    &trip.tables,
                    &predictions[p],
                    max_ahead,
                )?),
                Job::Mpc(b, p, h) => {
                    let options = MpcOptions::new(horizons[h], args.control_horizon)
                        .with_prediction(predictions[p].clone());
                    JobDone::Run(Box::new(without_steps(ems.mpc(
                        &trip.tables,
                        &Weights::beta(weights[b].1),
                        &options,
                    )?)))
                }
            })
        };
        let done: Vec<Result<JobDone>> = if inner_threads > 1 {
            jobs.par_iter().map(one).collect()
        } else {
            jobs.iter().map(one).collect()
        };
        let mut t = TripDone {
            name: trip.tables.cycle_name().to_owned(),
            steps: trip.tables.len(),
            dp: Vec::with_capacity(nb),
            forecast: Vec::with_capacity(np),
            mpc: Vec::with_capacity(nb * np * nh),
        };
        for (job, d) in jobs.iter().zip(done) {
            match (job, d?) {
                (Job::Dp(_), JobDone::Run(r)) => t.dp.push(*r),
                (Job::Forecast(_), JobDone::Forecast(f)) => t.forecast.push(f),
                (Job::Mpc(..), JobDone::Run(r)) => t.mpc.push(*r),
                _ => bail!("internal: a job's outcome does not match the job"),
            }
        }
        bar.inc(1);
        Ok(t)
    })?;
    bar.finish_and_clear();
    let several = paths.len() > 1;
    let done: Vec<&TripDone> = outcomes.done.iter().map(|(_, t)| t).collect();
    let names: Vec<String> = outcomes
        .done
        .iter()
        .map(|(path, t)| {
            if several {
                trip_name(path)
            } else {
                t.name.clone()
            }
        })
        .collect();
    let steps: usize = done.iter().map(|t| t.steps).sum();
    let mut rows = Vec::with_capacity(nb * np * nh);
    for (b, &(p_index, beta)) in weights.iter().enumerate() {
        let dp = TripMix::of(done.iter().map(|t| &t.dp[b]))?;
        for (p, &predictor) in predictors.iter().enumerate() {
            let forecast = StageForecastError::pooled(
                &done
                    .iter()
                    .map(|t| t.forecast[p].clone())
                    .collect::<Vec<_>>(),
            );
            for (h, &m_p) in horizons.iter().enumerate() {
                let k = (b * np + p) * nh + h;
                let runs: Vec<&EmsResult> = done.iter().map(|t| &t.mpc[k]).collect();
                let mpc = TripMix::of(runs.iter().copied())?;
                let ahead = m_p.saturating_sub(1).min(forecast.speed_m_s.len());
                let runtime_s: f64 = runs.iter().map(|r| r.runtime_s).sum();
                rows.push(Row {
                    p: p_index,
                    beta,
                    predictor,
                    horizon: m_p,
                    control_horizon: args.control_horizon,
                    gap_to_dp: Gap::between_mixes(&mpc, &dp),
                    mpc,
                    dp: dp.clone(),
                    speed_rmse_m_s: forecast.speed_m_s[..ahead].to_vec(),
                    wheel_torque_rmse_nm: forecast.wheel_torque_nm[..ahead].to_vec(),
                    solve_time_us: solve_us(&runs),
                    runtime_s,
                    runtime_per_step_us: runtime_s / steps.max(1) as f64 * 1e6,
                    fallbacks: runs.iter().map(|r| r.fallbacks).sum(),
                    trips: if several {
                        done.iter()
                            .zip(&names)
                            .map(|(t, name)| {
                                let r = &t.mpc[k];
                                TripRow {
                                    cycle: name.clone(),
                                    distance_km: r.distance_km,
                                    energy_kwh_per_100km: r.energy_kwh_per_100km,
                                    service_life_km: r.service_life_km,
                                    objective_j: r.objective_j,
                                    gap_to_dp: Gap::between(r, &t.dp[b]),
                                    fallbacks: r.fallbacks,
                                }
                            })
                            .collect()
                    } else {
                        Vec::new()
                    },
                });
            }
        }
    }
    let forecasts: Vec<(PredictorArg, StageForecastError)> = predictors
        .iter()
        .enumerate()
        .map(|(p, &pred)| {
            (
                pred,
                StageForecastError::pooled(
                    &done
                        .iter()
                        .map(|t| t.forecast[p].clone())
                        .collect::<Vec<_>>(),
                ),
            )
        })
        .collect();
    let scenarios = scenario_csv(&predictors, &predictions);
    if let Some(dir) = &args.out {
        write_outputs(dir, &rows, &forecasts, &names, &outcomes.skipped)?;
        if let Some(csv) = &scenarios {
            write_file(&dir.join("horizon_scenarios.csv"), csv)?;
        }
    }
    if args.json {
        return print_json(&rows);
    }
    print_table(&rows, &names, &outcomes.skipped, threads);
    if let Some(csv) = &scenarios {
        out!("Fitted scenario paths (offset m/s 1, 2, ... steps ahead; the last holds beyond):");
        out!("{}", csv.trim_end());
    }
    Ok(())
}

/// Pooled solve-time statistics of one row's runs, us.
pub(crate) fn solve_us(runs: &[&EmsResult]) -> SolveUs {
    let stats: Vec<_> = runs.iter().filter_map(|r| r.solve_times).collect();
    let solves: usize = stats.iter().map(|s| s.solves).sum();
    let mean = if solves > 0 {
        stats
            .iter()
            .map(|s| s.mean_s * s.solves as f64)
            .sum::<f64>()
            / solves as f64
    } else {
        0.0
    };
    let mut medians: Vec<f64> = stats.iter().map(|s| s.median_s).collect();
    medians.sort_unstable_by(f64::total_cmp);
    let median = match medians.len() {
        0 => 0.0,
        n if n % 2 == 1 => medians[n / 2],
        n => 0.5 * (medians[n / 2 - 1] + medians[n / 2]),
    };
    SolveUs {
        mean: mean * 1e6,
        median: median * 1e6,
        p99: stats.iter().map(|s| s.p99_s).fold(0.0, f64::max) * 1e6,
        max: stats.iter().map(|s| s.max_s).fold(0.0, f64::max) * 1e6,
    }
}

fn print_table(rows: &[Row], names: &[String], skipped: &[Skipped], threads: usize) {
    let cycles = if names.len() == 1 {
        names.join("")
    } else {
        format!("{} trips", names.len())
    };
    out!(
        "MPC horizon study on {cycles} ({threads} threads); gaps to the DP optimum of the same {}",
        if names.len() == 1 { "cycle" } else { "trips" }
    );
    out!(
        "| beta | predictor | m_p | kWh/100 km | service life km | J gap % | energy gap % | life gap % | speed RMSE m/s (m_p-1 ahead) | torque RMSE N m | solve us median | mean | p99 | fallbacks |"
    );
    out!("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let last = |v: &[f64]| v.last().copied().unwrap_or(0.0);
        out!(
            "| {:.0e} | {} | {} | {:.3} | {:.4e} | {:+.4} | {:+.3} | {:+.2} | {:.3} | {:.1} | {:.1} | {:.1} | {:.1} | {} |",
            r.beta,
            r.predictor.name(),
            r.horizon,
            r.mpc.energy_kwh_per_100km,
            r.mpc.service_life_km,
            100.0 * r.gap_to_dp.objective,
            100.0 * r.gap_to_dp.energy,
            100.0 * r.gap_to_dp.service_life,
            last(&r.speed_rmse_m_s),
            last(&r.wheel_torque_rmse_nm),
            r.solve_time_us.median,
            r.solve_time_us.mean,
            r.solve_time_us.p99,
            r.fallbacks
        );
    }
    print_skipped(skipped);
}

/// Line colours, one per predictor of [`ALL`] (the same predictor the same colour everywhere).
fn color(p: PredictorArg) -> RGBColor {
    match p {
        PredictorArg::ExpDecay => RGBColor(214, 39, 40),
        PredictorArg::Hold => RGBColor(110, 110, 110),
        PredictorArg::ConstantAcceleration => RGBColor(255, 127, 14),
        PredictorArg::DecayingAcceleration => RGBColor(148, 103, 189),
        PredictorArg::Markov => RGBColor(44, 160, 44),
        PredictorArg::Arx => RGBColor(31, 119, 180),
        PredictorArg::MarkovSamples => RGBColor(23, 190, 207),
        PredictorArg::ArxSamples => RGBColor(227, 119, 194),
        PredictorArg::DirectArxSamples => RGBColor(140, 86, 75),
        PredictorArg::ArxSamplesScenarios => RGBColor(188, 189, 34),
        PredictorArg::DirectArxPaths => RGBColor(23, 190, 207),
        PredictorArg::DirectArxClusters => RGBColor(255, 187, 120),
        PredictorArg::Perfect => RGBColor(0, 0, 0),
    }
}

/// The fitted scenarios of the predictors with recorded ones (`direct-arx-clusters`) as CSV:
/// predictor, scenario, weight, scale, then the path's offsets 1, 2, ... steps ahead, m/s;
/// none if no predictor has them.
fn scenario_csv(predictors: &[PredictorArg], predictions: &[Prediction]) -> Option<String> {
    let mut csv = String::new();
    for (arg, prediction) in predictors.iter().zip(predictions) {
        if let Prediction::SampleSpeedEmpiricalPaths { paths, .. } = prediction {
            for (k, s) in paths.scenarios.iter().enumerate() {
                let offsets: Vec<String> = s.path.iter().map(|x| format!("{x:.4}")).collect();
                csv.push_str(&format!(
                    "{},{k},{:.5},{},{}\n",
                    arg.name(),
                    s.weight,
                    paths.scale,
                    offsets.join(",")
                ));
            }
        }
    }
    (!csv.is_empty()).then(|| format!("predictor,scenario,weight,scale,offsets_m_s\n{csv}"))
}

fn write_file(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("{}: cannot write", path.display()))
}

fn write_outputs(
    dir: &Path,
    rows: &[Row],
    forecasts: &[(PredictorArg, StageForecastError)],
    names: &[String],
    skipped: &[Skipped],
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let mut w = String::from(
        "p,beta,predictor,m_p,trips,distance_km,energy_kwh_per_100km,service_life_km,objective_j,\
         dp_energy_kwh_per_100km,dp_service_life_km,dp_objective_j,gap_objective_pct,\
         gap_energy_pct,gap_life_pct,speed_rmse_m_s_last,wheel_torque_rmse_nm_last,\
         solve_us_mean,solve_us_median,solve_us_p99,solve_us_max,runtime_per_step_us,fallbacks\n",
    );
    for r in rows {
        let last = |v: &[f64]| v.last().copied().unwrap_or(f64::NAN);
        w.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.p.map_or(String::new(), |p| p.to_string()),
            r.beta,
            r.predictor.name(),
            r.horizon,
            r.mpc.trips,
            r.mpc.distance_km,
            r.mpc.energy_kwh_per_100km,
            r.mpc.service_life_km,
            r.mpc.objective_j,
            r.dp.energy_kwh_per_100km,
            r.dp.service_life_km,
            r.dp.objective_j,
            100.0 * r.gap_to_dp.objective,
            100.0 * r.gap_to_dp.energy,
            100.0 * r.gap_to_dp.service_life,
            last(&r.speed_rmse_m_s),
            last(&r.wheel_torque_rmse_nm),
            r.solve_time_us.mean,
            r.solve_time_us.median,
            r.solve_time_us.p99,
            r.solve_time_us.max,
            r.runtime_per_step_us,
            r.fallbacks
        ));
    }
    write_file(&dir.join("horizon_study.csv"), &w)?;
    let mut f = String::from("predictor,ahead,speed_rmse_m_s,wheel_torque_rmse_nm,samples\n");
    for (p, e) in forecasts {
        for i in 0..e.samples.len() {
            f.push_str(&format!(
                "{},{},{},{},{}\n",
                p.name(),
                i + 1,
                e.speed_m_s[i],
                e.wheel_torque_nm[i],
                e.samples[i]
            ));
        }
    }
    write_file(&dir.join("horizon_forecast.csv"), &f)?;
    let mut t = String::from("cycle\n");
    for n in names {
        t.push_str(n);
        t.push('\n');
    }
    for s in skipped {
        t.push_str(&format!("# skipped {}: {}\n", s.path, s.reason));
    }
    write_file(&dir.join("horizon_cycles.csv"), &t)?;
    write_file(
        &dir.join("horizon_gap.svg"),
        &gap_figure(rows, names.len())?,
    )?;
    write_file(
        &dir.join("horizon_runtime.svg"),
        &runtime_figure(rows, forecasts)?,
    )
}

/// One line per predictor of `value(row)` against `m_p`, for the rows of weight `beta`.
fn lines(rows: &[Row], beta: f64, value: impl Fn(&Row) -> f64) -> Vec<Series> {
    let mut preds: Vec<PredictorArg> = Vec::new();
    for r in rows {
        if !preds.contains(&r.predictor) {
            preds.push(r.predictor);
        }
    }
    preds
        .into_iter()
        .map(|p| {
            let pts = rows
                .iter()
                .filter(|r| r.predictor == p && r.beta.to_bits() == beta.to_bits())
                .map(|r| (r.horizon as f64, value(r)))
                .collect();
            Series::new(p.name(), pts, color(p), Style::Line)
        })
        .collect()
}

/// The gaps to DP against `m_p`: one row of panels per weight (J, energy, life).
fn gap_figure(rows: &[Row], trips: usize) -> Result<String> {
    let mut betas: Vec<(Option<usize>, f64)> = Vec::new();
    for r in rows {
        if !betas.iter().any(|b| b.1.to_bits() == r.beta.to_bits()) {
            betas.push((r.p, r.beta));
        }
    }
    let on = if trips == 1 {
        "the cycle".to_owned()
    } else {
        format!("{trips} trips")
    };
    let n = betas.len().max(1);
    figure((1500, 420 * n as u32), n, 3, |i, area| {
        let (p, beta) = betas[i / 3];
        let w = p.map_or(format!("beta {beta:.0e}"), |p| format!("beta_{p}"));
        let m = Axis::linear("prediction horizon m_p");
        let (title, y, series) = match i % 3 {
            0 => (
                format!("J gap to DP, {w}, {on}"),
                Axis::linear("J gap to DP, %"),
                lines(rows, beta, |r| 100.0 * r.gap_to_dp.objective),
            ),
            1 => (
                format!("Energy gap to DP, {w}"),
                Axis::linear("energy gap to DP, %"),
                lines(rows, beta, |r| 100.0 * r.gap_to_dp.energy),
            ),
            _ => (
                format!("Service-life gap to DP, {w}"),
                Axis::linear("service-life gap to DP, %"),
                lines(rows, beta, |r| 100.0 * r.gap_to_dp.service_life),
            ),
        };
        chart(area, &title, &m, &y, &series, UpperRight)
    })
}

/// The controller time per solve against `m_p` and the forecast errors against the steps ahead.
fn runtime_figure(
    rows: &[Row],
    forecasts: &[(PredictorArg, StageForecastError)],
) -> Result<String> {
    let beta = rows.first().map_or(0.0, |r| r.beta);
    let per_ahead = |value: &dyn Fn(&StageForecastError, usize) -> f64| -> Vec<Series> {
        forecasts
            .iter()
            .map(|(p, e)| {
                let pts = (0..e.samples.len())
                    .map(|i| ((i + 1) as f64, value(e, i)))
                    .collect();
                Series::new(p.name(), pts, color(*p), Style::Line)
            })
            .collect()
    };
    figure((1500, 420), 1, 3, |i, area| match i {
        0 => chart(
            area,
            "Controller time per solve (median)",
            &Axis::linear("prediction horizon m_p"),
            &Axis::linear("median time per solve, us"),
            &lines(rows, beta, |r| r.solve_time_us.median),
            UpperLeft,
        ),
        1 => chart(
            area,
            "Speed forecast error",
            &Axis::linear("steps ahead"),
            &Axis::linear("speed RMSE, m/s"),
            &per_ahead(&|e, i| e.speed_m_s[i]),
            UpperLeft,
        ),
        _ => chart(
            area,
            "Wheel-torque forecast error",
            &Axis::linear("steps ahead"),
            &Axis::linear("wheel-torque RMSE, N m"),
            &per_ahead(&|e, i| e.wheel_torque_nm[i]),
            UpperLeft,
        ),
    })
}
