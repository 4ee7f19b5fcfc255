//! `speed4e reproduce`: the paper's study on one cycle (Tables 2-3, the beta sweep, baselines,
//! the calibration, Figs. 4-9) written as `report.md`, `summary.json`, CSVs and SVGs.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use lifedrive_ems::{CalibrationTargets, EmsResult, Knobs, MpcOptions, Weights, knobs_of};
use serde::Serialize;

use crate::figures;
use crate::fit::{LineFit, fit_line};
use crate::study::{Loaded, MpcSummary, PredictorArg, ProblemArgs, Summary};
use crate::sweep::{Swept, beta_sweep, horizon_sweep};

/// Arguments of `reproduce`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    #[command(flatten)]
    pub(crate) problem: ProblemArgs,
    /// Directory to write the report, the figures and their data into (created if missing).
    #[arg(long, default_value = "results")]
    pub(crate) out: PathBuf,
    /// No progress bars.
    #[arg(long)]
    pub(crate) quiet: bool,
}

/// The paper's figures (Tao et al., Tables 2 and 3; WLTC, `m_c = 1`).
pub(crate) mod paper {
    /// Table 2: (DP, MPC `m_p = 5`) energy kWh/100 km and service life km at `beta_1`.
    pub(crate) const BETA1: [(f64, f64); 2] = [(13.36, 1.87e5), (13.40, 1.88e5)];
    /// Table 2 at `beta_14`.
    pub(crate) const BETA14: [(f64, f64); 2] = [(13.59, 2.15e5), (13.65, 2.12e5)];
    /// Table 3 at `beta_14`: DP, then MPC at `m_p` = 5, 9, 15.
    pub(crate) const TABLE3: [(&str, f64, f64); 4] = [
        ("DP", 13.587, 2.148e5),
        ("MPC, m_p = 5", 13.652, 2.119e5),
        ("MPC, m_p = 9", 13.603, 2.129e5),
        ("MPC, m_p = 15", 13.596, 2.133e5),
    ];
    /// The best weight's index and its gains over `beta_1` (life, energy), %.
    pub(crate) const BEST: (usize, f64, f64) = (14, 13.6, 1.7);
    /// MPC `m_p = 9` over WLTC on an i5-8600K, times the cycle's duration.
    pub(crate) const REAL_TIME_FACTOR_MP9: f64 = 0.7;
}

/// Prediction horizons of the MPC study (Figs. 8 and 9).
pub(crate) const HORIZONS: [usize; 15] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15];
/// The predictors compared in Fig. 8.
pub(crate) const PREDICTORS: [PredictorArg; 3] = [
    PredictorArg::ExpDecay,
    PredictorArg::Hold,
    PredictorArg::Perfect,
];

/// Everything the study computes.
pub(crate) struct Study {
    pub(crate) loaded: Loaded,
    pub(crate) sweep: Vec<(EmsResult, Swept<Summary>)>,
    pub(crate) best_p: usize,
    pub(crate) mpc_beta1: (EmsResult, MpcSummary),
    pub(crate) mpc_beta14: (EmsResult, MpcSummary),
    pub(crate) baselines: Vec<Baseline>,
    pub(crate) horizons: Vec<(PredictorArg, Vec<(EmsResult, MpcSummary)>)>,
    pub(crate) fit: LineFit,
    pub(crate) sensitivity: crate::sensitivity::Sensitivity,
    pub(crate) timings: Timings,
}

/// Greedy and EM1-only at one weight.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Baseline {
    pub(crate) p: usize,
    pub(crate) greedy: Summary,
    pub(crate) em1_only: Summary,
}

/// Wall-clock time of each phase, s.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub(crate) struct Timings {
    pub(crate) load_and_tables_s: f64,
    pub(crate) beta_sweep_s: f64,
    pub(crate) table2_s: f64,
    pub(crate) baselines_s: f64,
    pub(crate) horizon_sweeps_s: f64,
    pub(crate) sensitivity_s: f64,
    pub(crate) figures_and_files_s: f64,
    pub(crate) total_s: f64,
}

impl Study {
    pub(crate) fn dp(&self, p: usize) -> &EmsResult {
        &self.sweep[p].0
    }
}

fn mpc5(loaded: &Loaded, beta: f64) -> Result<(EmsResult, MpcSummary)> {
    let options = MpcOptions::new(5, 1).with_prediction(PredictorArg::ExpDecay.prediction()?);
    let r = loaded
        .ems
        .mpc(&loaded.tables, &Weights::beta(beta), &options)?;
    let s = MpcSummary::of(
        &r,
        &options,
        PredictorArg::ExpDecay,
        loaded.cycle.duration_s(),
    );
    Ok((r, s))
}

/// Runs every computation of the study.
pub(crate) fn compute(problem: &ProblemArgs, quiet: bool) -> Result<Study> {
    let started = Instant::now();
    let mut t = Timings::default();
    let mut lap = {
        let mut last = Instant::now();
        move || {
            let now = Instant::now();
            let s = (now - last).as_secs_f64();
            last = now;
            s
        }
    };
    // The beta sweep, the baselines, the horizon sweep and the figures: a few dozen results.
    let loaded = problem.load(64)?;
    t.load_and_tables_s = lap();
    let sweep = beta_sweep(&loaded, quiet)?;
    let best_p = sweep
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.0.service_life_km.total_cmp(&b.1.0.service_life_km))
        .map_or(14, |(p, _)| p);
    t.beta_sweep_s = lap();
    let beta = |p: usize| sweep[p].0.beta;
    let mpc_beta1 = mpc5(&loaded, beta(1))?;
    let mpc_beta14 = mpc5(&loaded, beta(14))?;
    t.table2_s = lap();
    let mut baselines = Vec::new();
    for p in [1, 14] {
        let w = Weights::beta(beta(p));
        baselines.push(Baseline {
            p,
            greedy: Summary::of(&loaded.ems.greedy(&loaded.tables, &w)?),
            em1_only: Summary::of(&loaded.ems.em1_only(&loaded.tables, &w)?),
        });
    }
    t.baselines_s = lap();
    let mut horizons = Vec::new();
    for predictor in PREDICTORS {
        horizons.push((
            predictor,
            horizon_sweep(&loaded, beta(14), &HORIZONS, 1, predictor, quiet)?,
        ));
    }
    t.horizon_sweeps_s = lap();
    let exp = horizons
        .first()
        .map(|(_, runs)| runs.as_slice())
        .unwrap_or(&[]);
    let (x, y): (Vec<f64>, Vec<f64>) = exp
        .iter()
        .map(|(_, s)| (s.horizon as f64, s.base.runtime_s))
        .unzip();
    let fit = fit_line(&x, &y).context("fitting runtime = a + b m_p")?;
    let sensitivity = crate::sensitivity::compute(&loaded)?;
    t.sensitivity_s = lap();
    t.total_s = started.elapsed().as_secs_f64();
    Ok(Study {
        loaded,
        sweep,
        best_p,
        mpc_beta1,
        mpc_beta14,
        baselines,
        horizons,
        fit,
        sensitivity,
        timings: t,
    })
}

/// The machine the figures came from.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Machine {
    pub(crate) cpu: String,
    pub(crate) logical_cores: usize,
    pub(crate) os: String,
    pub(crate) profile: String,
    /// `/proc/loadavg` at the start of the run (other work on the machine slows the runtimes).
    pub(crate) load_average: String,
}

fn machine() -> Machine {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_owned())
        })
        .unwrap_or_else(|| "unknown".to_owned());
    Machine {
        cpu,
        logical_cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
        os: std::env::consts::OS.to_owned(),
        load_average: std::fs::read_to_string("/proc/loadavg")
            .map(|t| t.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
            .unwrap_or_else(|_| "unknown".to_owned()),
        profile: if cfg!(debug_assertions) {
            "dev".to_owned()
        } else {
            "release".to_owned()
        },
    }
}

/// One row of Table 2 or 3: the paper's figure, ours, and ours relative to the paper's.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Compared {
    pub(crate) case: String,
    pub(crate) paper_energy_kwh_per_100km: f64,
    pub(crate) energy_kwh_per_100km: f64,
    pub(crate) paper_service_life_km: f64,
    pub(crate) service_life_km: f64,
}

fn compared(case: &str, paper: (f64, f64), ours: &EmsResult) -> Compared {
    Compared {
        case: case.to_owned(),
        paper_energy_kwh_per_100km: paper.0,
        energy_kwh_per_100km: ours.energy_kwh_per_100km,
        paper_service_life_km: paper.1,
        service_life_km: ours.service_life_km,
    }
}

/// The calibration: the knobs as loaded, the targets, what DP at `beta_1` gives.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Calibration {
    pub(crate) knobs: Knobs,
    pub(crate) targets: CalibrationTargets,
    pub(crate) energy_kwh_per_100km: f64,
    pub(crate) service_life_km: f64,
    pub(crate) damage_ratio: f64,
}

/// `summary.json`: every figure of the report.
#[derive(Debug, Serialize)]
struct SummaryJson<'a> {
    cycle: String,
    cycle_path: String,
    vehicle_path: String,
    duration_s: f64,
    machine: Machine,
    calibration: Calibration,
    table2: Vec<Compared>,
    table3: Vec<Compared>,
    best_p: usize,
    beta_sweep: Vec<&'a Swept<Summary>>,
    mpc_table2: [&'a MpcSummary; 2],
    baselines: &'a [Baseline],
    horizon_sweeps: Vec<HorizonSweep<'a>>,
    runtime_fit: LineFit,
    sensitivity: &'a [lifedrive_ems::SetOutcome],
    sensitivity_closest: Option<usize>,
    timings: Timings,
    files: Vec<String>,
}

#[derive(Debug, Serialize)]
struct HorizonSweep<'a> {
    predictor: PredictorArg,
    p: usize,
    runs: Vec<&'a MpcSummary>,
}

pub(crate) fn run(args: &Args) -> Result<()> {
    let started = Instant::now();
    let m = machine();
    let out = &args.out;
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    let mut study = compute(&args.problem, args.quiet)?;
    let written = figures::all(&study, out)?;
    let cal = calibration(&study);
    let table2 = table2(&study);
    let table3 = table3(&study);
    study.timings.figures_and_files_s = started.elapsed().as_secs_f64() - study.timings.total_s;
    study.timings.total_s = started.elapsed().as_secs_f64();
    let mut files: Vec<String> = vec!["report.md".to_owned(), "summary.json".to_owned()];
    files.extend(written.iter().flat_map(|f| [f.svg.clone(), f.csv.clone()]));
    let report = report(&study, &m, &cal, &table2, &table3, &written);
    write(&out.join("report.md"), &report)?;
    let summary = SummaryJson {
        cycle: study.loaded.cycle.name().to_owned(),
        cycle_path: args
            .problem
            .cycle
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        vehicle_path: args.problem.vehicle.display().to_string(),
        duration_s: study.loaded.cycle.duration_s(),
        machine: m,
        calibration: cal,
        table2,
        table3,
        best_p: study.best_p,
        beta_sweep: study.sweep.iter().map(|(_, s)| s).collect(),
        mpc_table2: [&study.mpc_beta1.1, &study.mpc_beta14.1],
        baselines: &study.baselines,
        horizon_sweeps: study
            .horizons
            .iter()
            .map(|(predictor, runs)| HorizonSweep {
                predictor: *predictor,
                p: 14,
                runs: runs.iter().map(|(_, s)| s).collect(),
            })
            .collect(),
        runtime_fit: study.fit,
        sensitivity: &study.sensitivity.outcomes,
        sensitivity_closest: study.sensitivity.closest,
        timings: study.timings,
        files,
    };
    write(
        &out.join("summary.json"),
        &serde_json::to_string_pretty(&summary)?,
    )?;
    let dir = out.display();
    out!(
        "wrote {dir}/report.md (Tables 2 and 3 against the paper, the beta sweep, baselines, MPC by horizon, calibration, machine and runtimes)"
    );
    out!("wrote {dir}/summary.json (every figure of the report)");
    for f in &written {
        out!("wrote {dir}/{} and {dir}/{} ({})", f.svg, f.csv, f.what);
    }
    let t = &study.timings;
    out!(
        "in {:.2} s ({:.2} s computing, {:.2} s figures and files)",
        t.total_s,
        t.total_s - t.figures_and_files_s,
        t.figures_and_files_s
    );
    Ok(())
}

pub(crate) fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("{}: cannot write", path.display()))
}

fn calibration(s: &Study) -> Calibration {
    let dp1 = s.dp(1);
    Calibration {
        knobs: knobs_of(&s.loaded.ems),
        targets: CalibrationTargets::default(),
        energy_kwh_per_100km: dp1.energy_kwh_per_100km,
        service_life_km: dp1.service_life_km,
        damage_ratio: dp1.damage_ratio,
    }
}

fn table2(s: &Study) -> Vec<Compared> {
    vec![
        compared("beta_1, DP", paper::BETA1[0], s.dp(1)),
        compared("beta_1, MPC m_p = 5", paper::BETA1[1], &s.mpc_beta1.0),
        compared("beta_14, DP", paper::BETA14[0], s.dp(14)),
        compared("beta_14, MPC m_p = 5", paper::BETA14[1], &s.mpc_beta14.0),
    ]
}

fn table3(s: &Study) -> Vec<Compared> {
    let exp = s.horizons.first().map(|(_, r)| r.as_slice()).unwrap_or(&[]);
    let at = |m_p: usize| exp.iter().find(|(_, m)| m.horizon == m_p).map(|(r, _)| r);
    let mut rows = vec![compared(
        paper::TABLE3[0].0,
        (paper::TABLE3[0].1, paper::TABLE3[0].2),
        s.dp(14),
    )];
    for (row, m_p) in paper::TABLE3[1..].iter().zip([5, 9, 15]) {
        if let Some(r) = at(m_p) {
            rows.push(compared(row.0, (row.1, row.2), r));
        }
    }
    rows
}

fn pct(a: f64, b: f64) -> String {
    format!("{:+.2} %", 100.0 * (a / b - 1.0))
}

fn report(
    s: &Study,
    m: &Machine,
    cal: &Calibration,
    t2: &[Compared],
    t3: &[Compared],
    files: &[figures::Written],
) -> String {
    let mut r = String::new();
    let cycle = s.loaded.cycle.name();
    let _ = writeln!(
        r,
        "# The Speed4E study reproduced\n\nCycle `{cycle}` ({:.3} km, {:.0} s), the Speed4E vehicle and maps, DP with the default \
         EM1 grid and shift cost, MPC with `m_c = 1` and the paper's exp-decay predictor (speed held) unless stated. \
         Written by `speed4e reproduce`; every figure is also in `summary.json`, every plotted series in a CSV beside \
         its SVG. The paper's figures are for WLTC class 3b.\n",
        s.loaded.cycle.distance_m() / 1000.0,
        s.loaded.cycle.duration_s()
    );
    let _ = writeln!(r, "## Table 2: MPC (`m_p = 5`) against DP\n");
    let _ = writeln!(
        r,
        "| case | paper kWh/100 km | ours kWh/100 km | ours vs paper | paper life km | ours life km | ours vs paper |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|");
    for c in t2 {
        row_compared(&mut r, c);
    }
    let _ = writeln!(r, "\nMPC relative to DP at the same weight:\n");
    let _ = writeln!(
        r,
        "| beta | paper energy | ours energy | paper life | ours life |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|");
    for (name, pair) in [("beta_1", &t2[0..2]), ("beta_14", &t2[2..4])] {
        let (d, mp) = (&pair[0], &pair[1]);
        let _ = writeln!(
            r,
            "| {name} | {} | {} | {} | {} |",
            pct(mp.paper_energy_kwh_per_100km, d.paper_energy_kwh_per_100km),
            pct(mp.energy_kwh_per_100km, d.energy_kwh_per_100km),
            pct(mp.paper_service_life_km, d.paper_service_life_km),
            pct(mp.service_life_km, d.service_life_km),
        );
    }
    let _ = writeln!(
        r,
        "\n## Table 3: MPC with a longer prediction horizon (`beta_14`)\n"
    );
    let _ = writeln!(
        r,
        "| case | paper kWh/100 km | ours kWh/100 km | ours vs paper | paper life km | ours life km | ours vs paper |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|");
    for c in t3 {
        row_compared(&mut r, c);
    }
    let _ = writeln!(r, "\nRelative to DP: paper / ours\n");
    let _ = writeln!(
        r,
        "| case | energy paper | energy ours | life paper | life ours |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|");
    if let Some(d) = t3.first() {
        for c in &t3[1..] {
            let _ = writeln!(
                r,
                "| {} | {} | {} | {} | {} |",
                c.case,
                pct(c.paper_energy_kwh_per_100km, d.paper_energy_kwh_per_100km),
                pct(c.energy_kwh_per_100km, d.energy_kwh_per_100km),
                pct(c.paper_service_life_km, d.paper_service_life_km),
                pct(c.service_life_km, d.service_life_km),
            );
        }
    }
    let _ = writeln!(r, "\n## The beta sweep of eq. (20) (DP)\n");
    let _ = writeln!(
        r,
        "| p | beta | kWh/100 km | vs beta_1 | sum dD^2 | D_sun | D_pinion | service life km | vs beta_1 | limiting | shifts | runtime ms |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    let b1 = s.dp(1);
    for (p, (res, _)) in s.sweep.iter().enumerate() {
        let bold = if p == s.best_p { "**" } else { "" };
        let _ = writeln!(
            r,
            "| {bold}{p}{bold} | {:.1e} | {:.3} | {} | {:.3e} | {:.3e} | {:.3e} | {bold}{:.4e}{bold} | {} | {} | {} | {:.1} |",
            res.beta,
            res.energy_kwh_per_100km,
            pct(res.energy_kwh_per_100km, b1.energy_kwh_per_100km),
            res.fatigue_deviation_sq,
            res.sun.damage.accounted(res.conventions.flanks),
            res.pinion.damage.accounted(res.conventions.flanks),
            res.service_life_km,
            pct(res.service_life_km, b1.service_life_km),
            res.limiting_part,
            res.shift_count,
            res.runtime_s * 1e3
        );
    }
    let best = s.dp(s.best_p);
    let b14 = s.dp(14);
    let _ = writeln!(
        r,
        "\nBest weight: `p = {}` (beta = {:.1e}): service life {} for {} energy against `beta_1`. At `beta_14`: life {}, energy {}. \
         The paper: best at `beta_{}`, life +{:.1} % for +{:.1} % energy.\n",
        s.best_p,
        best.beta,
        pct(best.service_life_km, b1.service_life_km),
        pct(best.energy_kwh_per_100km, b1.energy_kwh_per_100km),
        pct(b14.service_life_km, b1.service_life_km),
        pct(b14.energy_kwh_per_100km, b1.energy_kwh_per_100km),
        paper::BEST.0,
        paper::BEST.1,
        paper::BEST.2,
    );
    let _ = writeln!(r, "## Baselines\n");
    let _ = writeln!(
        r,
        "| beta | strategy | kWh/100 km | vs DP | service life km | vs DP | limiting | shifts |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|");
    for b in &s.baselines {
        let dp = Summary::of(s.dp(b.p));
        for (name, x) in [
            ("DP", &dp),
            ("greedy", &b.greedy),
            ("EM1 only", &b.em1_only),
        ] {
            let _ = writeln!(
                r,
                "| beta_{} | {name} | {:.3} | {} | {:.4e} | {} | {} | {} |",
                b.p,
                x.energy_kwh_per_100km,
                pct(x.energy_kwh_per_100km, dp.energy_kwh_per_100km),
                x.service_life_km,
                pct(x.service_life_km, dp.service_life_km),
                x.limiting_part,
                x.shifts
            );
        }
    }
    let _ = writeln!(
        r,
        "\n## MPC by prediction horizon and predictor (`beta_14`, `m_c = 1`)\n"
    );
    let _ = writeln!(
        r,
        "DP at `beta_14`: {:.3} kWh/100 km, service life {:.4e} km.\n",
        b14.energy_kwh_per_100km, b14.service_life_km
    );
    let mut head = "| m_p |".to_owned();
    let mut rule = "|---|".to_owned();
    for (p, _) in &s.horizons {
        let _ = write!(
            head,
            " {0} kWh/100 km | {0} life km | {0} runtime ms |",
            p.name()
        );
        rule.push_str("---|---|---|");
    }
    let _ = writeln!(r, "{head}\n{rule}");
    for (i, m_p) in HORIZONS.iter().enumerate() {
        let mut line = format!("| {m_p} |");
        for (_, runs) in &s.horizons {
            if let Some((_, x)) = runs.get(i) {
                let _ = write!(
                    line,
                    " {:.3} | {:.4e} | {:.1} |",
                    x.base.energy_kwh_per_100km,
                    x.base.service_life_km,
                    x.base.runtime_s * 1e3
                );
            }
        }
        let _ = writeln!(r, "{line}");
    }
    let mp9 = s
        .horizons
        .first()
        .and_then(|(_, runs)| runs.iter().find(|(_, x)| x.horizon == 9))
        .map(|(_, x)| x.real_time_factor);
    let _ = writeln!(
        r,
        "\nComputation time of the exp-decay MPC over the cycle (Fig. 9), least squares with faer: \
         runtime = {:.4e} s + {:.4e} s x m_p, R^2 = {:.4}.",
        s.fit.intercept, s.fit.slope, s.fit.r2
    );
    if let Some(f) = mp9 {
        let _ = writeln!(
            r,
            "At `m_p = 9` the controller takes {f:.2e} x the cycle's duration (the paper: {} x on an i5-8600K), \
             {:.0} times faster.",
            paper::REAL_TIME_FACTOR_MP9,
            paper::REAL_TIME_FACTOR_MP9 / f
        );
    }
    let _ = writeln!(
        r,
        "\nRuntimes are wall-clock over the whole cycle, the predicted stages' tables included; \
         `speed4e mpc --json` gives the per-solve mean, median, p99 and maximum (`solve_time_ms`)."
    );
    parts_section(&mut r, s);
    let _ = writeln!(
        r,
        "\n## Sensitivity to the fatigue conventions\n\nFor each set: the three knobs recalibrated \
         (`crates/ems/src/sensitivity.rs`), the first `p` whose life differs from `beta_1`'s by more \
         than 1 % (onset), the best `p`, life and energy at `beta_14` and the best `p` against \
         `beta_1`, MPC (`m_p = 5`, exp-decay) against DP at `beta_14`, and the Cauchy-Schwarz \
         bound `(D_sun - D_pinion)^2 / n` over the moving steps at `beta_1` \
         (`docs/calibration.md`). Figure: `sensitivity.svg`.\n"
    );
    r.push_str(&crate::sensitivity::table(&s.sensitivity));
    let _ = writeln!(r, "\n## Calibration\n");
    let _ = writeln!(
        r,
        "The three knobs as loaded (see `docs/calibration.md`), and what DP at `beta_1` gives with them:\n"
    );
    let _ = writeln!(r, "| knob | value | target | ours |");
    let _ = writeln!(r, "|---|---|---|---|");
    let _ = writeln!(
        r,
        "| vehicle mass | {:.1} kg | {:.2} kWh/100 km | {:.3} kWh/100 km ({}) |",
        cal.knobs.mass_kg,
        cal.targets.energy_kwh_per_100km,
        cal.energy_kwh_per_100km,
        pct(cal.energy_kwh_per_100km, cal.targets.energy_kwh_per_100km)
    );
    let _ = writeln!(
        r,
        "| ST1 sun face width | {:.3} mm | service life {:.3e} km | {:.4e} km ({}) |",
        cal.knobs.sun_face_width_mm,
        cal.targets.service_life_km,
        cal.service_life_km,
        pct(cal.service_life_km, cal.targets.service_life_km)
    );
    let _ = writeln!(
        r,
        "| ST2 pinion face width | {:.3} mm | D_sun / D_pinion {:.2} | {:.3} |",
        cal.knobs.pinion_face_width_mm, cal.targets.damage_ratio, cal.damage_ratio
    );
    let _ = writeln!(r, "\n## Machine and runtimes\n");
    let _ = writeln!(
        r,
        "{} ({} logical cores), {}, {} build; load average (1, 5, 15 min) {} at the start \
         (other work on the machine slows the runtimes).\n",
        m.cpu, m.logical_cores, m.os, m.profile, m.load_average
    );
    let t = &s.timings;
    let _ = writeln!(r, "| phase | wall-clock s |");
    let _ = writeln!(r, "|---|---|");
    for (name, v) in [
        ("loading and stage tables", t.load_and_tables_s),
        ("beta sweep (20 DP runs)", t.beta_sweep_s),
        ("Table 2 MPC runs", t.table2_s),
        ("baselines", t.baselines_s),
        (
            "horizon sweeps (3 predictors x 15 horizons)",
            t.horizon_sweeps_s,
        ),
        ("sensitivity (16 convention sets)", t.sensitivity_s),
        ("figures and files", t.figures_and_files_s),
        ("total", t.total_s),
    ] {
        let _ = writeln!(r, "| {name} | {v:.3} |");
    }
    let _ = writeln!(r, "\n## Figures\n");
    for f in files {
        let _ = writeln!(
            r,
            "- [`{}`]({}) ({}; data `{}`)",
            f.svg, f.svg, f.what, f.csv
        );
    }
    r
}

/// Per part at `beta_1`, `beta_14` and the best `p`: damage below the knee, peak stress
/// against `S_D` and the static limit, steps at each limit, pitting and bending lives.
fn parts_section(r: &mut String, s: &Study) {
    let dp1 = s.dp(1);
    let _ = writeln!(
        r,
        "\n## The parts: modes, limits and where the damage comes from\n\nConventions: `{}`, \
         static limits `{}`.\n",
        dp1.conventions.label(),
        dp1.static_limits.name()
    );
    let _ = writeln!(
        r,
        "| p | part | mode | life km | damage below S_D | peak stress / S_D / static N/mm^2 | steps >= S_D | steps the static limit bound |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|");
    let mut ps = vec![1, 14];
    if !ps.contains(&s.best_p) {
        ps.push(s.best_p);
    }
    for p in ps {
        let res = s.dp(p);
        for part in [&res.sun, &res.pinion] {
            let modes = [("pitting", Some(part.pitting)), ("bending", part.bending)];
            for (name, m) in modes {
                let Some(m) = m else { continue };
                let bold = if part.limiting_mode
                    == if name == "pitting" {
                        lifedrive_ems::FailureMode::Pitting
                    } else {
                        lifedrive_ems::FailureMode::Bending
                    } {
                    "**"
                } else {
                    ""
                };
                let _ = writeln!(
                    r,
                    "| {p} | {} | {bold}{name}{bold} | {:.4e} | {:.1} % | {:.1} / {:.1} / {:.1} | {} | {} |",
                    part.name,
                    m.life_km,
                    100.0 * m.below_knee_share,
                    m.max_stress_mpa,
                    m.endurance_mpa,
                    m.static_limit_mpa,
                    m.steps_above_knee,
                    m.steps_limit_bound
                );
            }
        }
    }
    let _ = writeln!(
        r,
        "\nA part's life is the shorter of its modes (bold); the service life is the shorter part's. \
         Under elementary Miner most damage comes from stresses below `S_D`; under Miner original \
         that share is zero (`speed4e dp --miner original`)."
    );
}

fn row_compared(r: &mut String, c: &Compared) {
    let _ = writeln!(
        r,
        "| {} | {:.3} | {:.3} | {} | {:.4e} | {:.4e} | {} |",
        c.case,
        c.paper_energy_kwh_per_100km,
        c.energy_kwh_per_100km,
        pct(c.energy_kwh_per_100km, c.paper_energy_kwh_per_100km),
        c.paper_service_life_km,
        c.service_life_km,
        pct(c.service_life_km, c.paper_service_life_km),
    );
}
