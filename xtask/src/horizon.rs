//! `cargo xtask bench-horizon`: run the horizon benchmark of `lifedrive-ems`, fit
//! runtime = a + b m_p, and write `docs/benchmarks.md` and `docs/figures/horizon-runtime.svg`.
//!
//! The figures come from criterion's `<criterion home>/mpc_horizon/<m_p>/new/estimates.json`:
//! the typical value is the `slope` estimate (criterion's linear regression of time against
//! iterations) when present, else the `mean`, in nanoseconds per iteration, i.e. per closed-loop
//! run over the whole cycle.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, bail, ensure};
use faer::Mat;
use faer::linalg::solvers::SolveLstsq;
use lifedrive_powertrain::DriveCycle;
use plotters::prelude::*;

/// The horizons of `crates/ems/benches/horizon.rs`, in its order.
pub(crate) const HORIZONS: [usize; 11] = [1, 3, 5, 7, 9, 11, 13, 15, 20, 25, 30];
/// The criterion group of the benchmark (wall time).
const GROUP: &str = "mpc_horizon";
/// The same runs timed by the thread's on-CPU time.
const CPU_GROUP: &str = "mpc_horizon_cpu";
/// The cycle the benchmark runs, relative to the workspace root.
const CYCLE: &str = "cycles/wltc_class3b.csv";
/// The paper's computation time of one WLTC at m_p = 9: 0.7 x real time over 1800 s.
const PAPER_RUNTIME_S: f64 = 0.7 * 1800.0;
/// The horizon the paper reports its runtime for.
const PAPER_HORIZON: usize = 9;
/// Where the report and figure go, relative to the workspace root.
const REPORT: &str = "docs/benchmarks.md";
/// The first heading of the part of [`REPORT`] that other studies write (kept on rewrite).
const KEPT_FROM: &str = "\n## Sensitivity study";
const FIGURE: &str = "docs/figures/horizon-runtime.svg";
/// What the run recorded about the machine's load, in the criterion group's directory.
const RUN_NOTE: &str = "xtask-run.json";
const FONT: &str = "sans-serif";

/// Run the benchmark first, or only re-read criterion's existing output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Mode {
    /// `cargo bench -p lifedrive-ems --bench horizon`, then the report.
    Run,
    /// The report from the estimates already on disk (`--no-run`).
    NoRun,
}

/// What else `bench-horizon` does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct Options {
    /// Every `m_p` in 1..=30 for the predictor benchmark (`--full`), not the subset.
    pub(crate) full: bool,
    /// Run only the predictor benchmark (`--predictors-only`); the criterion horizon section is
    /// regenerated from its existing output.
    pub(crate) predictors_only: bool,
}

/// One criterion estimate of the time per iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Estimate {
    /// The point estimate, ns per iteration.
    pub(crate) typical_ns: f64,
    /// The lower bound of its confidence interval, ns.
    pub(crate) lower_ns: f64,
    /// The upper bound of its confidence interval, ns.
    pub(crate) upper_ns: f64,
    /// Which statistic it is: `slope` or `mean`.
    pub(crate) statistic: &'static str,
}

/// The least-squares line y = intercept + slope x and its coefficient of determination.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LinearFit {
    /// a, in the unit of y.
    pub(crate) intercept: f64,
    /// b, in the unit of y per unit of x.
    pub(crate) slope: f64,
    /// R^2 = 1 - SS_res / SS_tot.
    pub(crate) r_squared: f64,
}

impl LinearFit {
    /// The fitted value at `x`.
    pub(crate) fn at(&self, x: f64) -> f64 {
        self.intercept + self.slope * x
    }
}

/// Reads the typical value of one `estimates.json` (`source` names it in errors).
pub(crate) fn parse_estimates(text: &str, source: &Path) -> anyhow::Result<Estimate> {
    let value: serde_json::Value = serde_json::from_str(text)
        .with_context(|| format!("{}: not valid JSON", source.display()))?;
    let (statistic, node) = match value.get("slope") {
        Some(slope) if !slope.is_null() => ("slope", slope),
        _ => match value.get("mean") {
            Some(mean) if !mean.is_null() => ("mean", mean),
            _ => bail!(
                "{}: neither `slope` nor `mean` is present (not a criterion estimates.json?)",
                source.display()
            ),
        },
    };
    let number = |field: &str, value: Option<&serde_json::Value>| -> anyhow::Result<f64> {
        let x = value.and_then(serde_json::Value::as_f64).with_context(|| {
            format!(
                "{}: `{statistic}.{field}` is missing or not a number",
                source.display()
            )
        })?;
        ensure!(
            x.is_finite() && x > 0.0,
            "{}: `{statistic}.{field}` = {x} ns, expected a finite time > 0",
            source.display()
        );
        Ok(x)
    };
    let interval = node.get("confidence_interval");
    Ok(Estimate {
        typical_ns: number("point_estimate", node.get("point_estimate"))?,
        lower_ns: number(
            "confidence_interval.lower_bound",
            interval.and_then(|i| i.get("lower_bound")),
        )?,
        upper_ns: number(
            "confidence_interval.upper_bound",
            interval.and_then(|i| i.get("upper_bound")),
        )?,
        statistic,
    })
}

/// Least squares of y = a + b x with faer's QR, and R^2.
///
/// # Errors
/// Fewer than two points, lengths that differ, a value that is not finite, or all x equal.
pub(crate) fn fit_line(x: &[f64], y: &[f64]) -> anyhow::Result<LinearFit> {
    ensure!(
        x.len() == y.len(),
        "fit: {} x values but {} y values",
        x.len(),
        y.len()
    );
    ensure!(
        x.len() >= 2,
        "fit: {} point(s), a line needs at least 2",
        x.len()
    );
    if let Some((i, (xi, yi))) = x
        .iter()
        .zip(y)
        .enumerate()
        .find(|(_, (xi, yi))| !xi.is_finite() || !yi.is_finite())
    {
        bail!("fit: point {i} = ({xi}, {yi}) is not finite");
    }
    let first = x[0];
    ensure!(
        x.iter().any(|&xi| xi != first),
        "fit: every x is {first}, the slope is undetermined"
    );
    let a = Mat::from_fn(x.len(), 2, |i, j| if j == 0 { 1.0 } else { x[i] });
    let rhs = Mat::from_fn(y.len(), 1, |i, _| y[i]);
    let coef = a.qr().solve_lstsq(&rhs);
    let (intercept, slope) = (coef[(0, 0)], coef[(1, 0)]);
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let ss_tot: f64 = y.iter().map(|yi| (yi - mean).powi(2)).sum();
    let ss_res: f64 = x
        .iter()
        .zip(y)
        .map(|(xi, yi)| (yi - intercept - slope * xi).powi(2))
        .sum();
    // All y equal: the line through them is exact.
    let r_squared = if ss_tot > 0.0 {
        1.0 - ss_res / ss_tot
    } else {
        1.0
    };
    Ok(LinearFit {
        intercept,
        slope,
        r_squared,
    })
}

/// An absolute path: `path` itself, or relative to the current directory.
fn absolute(path: PathBuf) -> PathBuf {
    if path.is_absolute() {
        path
    } else {
        std::env::current_dir()
            .map(|d| d.join(&path))
            .unwrap_or(path)
    }
}

/// Where criterion writes: `$CRITERION_HOME`, else `$CARGO_TARGET_DIR/criterion`, else
/// `<root>/target/criterion` (as criterion 0.8 chooses; relative paths from the current
/// directory).
pub(crate) fn criterion_home(
    root: &Path,
    criterion_home: Option<PathBuf>,
    target_dir: Option<PathBuf>,
) -> PathBuf {
    match (criterion_home, target_dir) {
        (Some(home), _) => absolute(home),
        (None, Some(target)) => absolute(target).join("criterion"),
        (None, None) => root.join("target/criterion"),
    }
}

/// The machine, as the report states it.
struct Machine {
    cpu: String,
    cores: usize,
}

fn machine() -> Machine {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let cpu = info
        .lines()
        .find_map(|l| l.strip_prefix("model name"))
        .and_then(|l| l.split_once(':'))
        .map(|(_, name)| name.trim().to_owned())
        .unwrap_or_else(|| "unknown (no model name in /proc/cpuinfo)".to_owned());
    let listed = info.lines().filter(|l| l.starts_with("processor")).count();
    let cores = if listed > 0 {
        listed
    } else {
        std::thread::available_parallelism().map_or(0, usize::from)
    };
    Machine { cpu, cores }
}

/// The 1, 5 and 15 minute load averages from `/proc/loadavg`.
pub(crate) fn load_average() -> Option<[f64; 3]> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    let mut it = text.split_whitespace().map(|s| s.parse::<f64>().ok());
    Some([it.next()??, it.next()??, it.next()??])
}

/// The commit the benchmark was built from, and whether the sources it reads differed from it.
pub(crate) fn git_state(root: &Path) -> String {
    let git = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .current_dir(root)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
    };
    let Some(commit) = git(&["rev-parse", "--short", "HEAD"]) else {
        return "unknown (no git)".to_owned();
    };
    match git(&["status", "--porcelain", "--", "crates", "maps", "cycles"]) {
        Some(s) if s.is_empty() => format!("commit {commit}"),
        Some(_) => format!("commit {commit} with uncommitted changes in crates/, maps/ or cycles/"),
        None => format!("commit {commit}"),
    }
}

pub(crate) fn seconds_since_epoch() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// Civil date (UTC) of a Unix time, `YYYY-MM-DD HH:MM UTC` (Howard Hinnant's algorithm).
pub(crate) fn utc(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02} UTC",
        rem / 3600,
        rem % 3600 / 60
    )
}

pub(crate) fn run(root: &Path, mode: Mode, options: Options) -> anyhow::Result<()> {
    let home = criterion_home(
        root,
        std::env::var_os("CRITERION_HOME").map(PathBuf::from),
        std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from),
    );
    let group_dir = home.join(GROUP);
    if mode == Mode::Run && !options.predictors_only {
        let before = load_average();
        let started = seconds_since_epoch();
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        println!(
            "running `cargo bench -p lifedrive-ems --bench horizon` (criterion output in {})",
            home.display()
        );
        // CRITERION_HOME is passed explicitly so the estimates land where this task reads them.
        let status = Command::new(&cargo)
            .args(["bench", "-p", "lifedrive-ems", "--bench", "horizon"])
            .current_dir(root)
            .env("CRITERION_HOME", &home)
            .status()
            .with_context(|| format!("starting {}", cargo.to_string_lossy()))?;
        ensure!(status.success(), "the horizon benchmark failed ({status})");
        let note = serde_json::json!({
            "started_unix_s": started,
            "finished_unix_s": seconds_since_epoch(),
            "load_before": before,
            "load_after": load_average(),
            "git": git_state(root),
        });
        std::fs::write(group_dir.join(RUN_NOTE), note.to_string())
            .with_context(|| format!("writing {}", group_dir.join(RUN_NOTE).display()))?;
    }

    let wall = Series::read(&home, GROUP, "wall")?.with_context(|| {
        format!(
            "no criterion output in {} (run `cargo xtask bench-horizon` without --no-run first)",
            group_dir.display()
        )
    })?;
    let on_cpu = Series::read(&home, CPU_GROUP, "on-CPU")?;
    let cycle = DriveCycle::from_csv_file(root.join(CYCLE))?;
    let note: Option<serde_json::Value> = std::fs::read_to_string(group_dir.join(RUN_NOTE))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());

    let predictors = crate::predictors::run(
        root,
        &crate::predictors::home_of(&home),
        mode == Mode::NoRun,
        options.full,
    )?;
    let mut report = report(&wall, on_cpu.as_ref(), &cycle, &machine(), note.as_ref());
    if let Some((rows, note)) = &predictors {
        report.push('\n');
        report.push_str(&crate::predictors::section(rows, note));
    }
    // The sections written by other studies (from `## Sensitivity study` on) are kept.
    if let Ok(old) = std::fs::read_to_string(root.join(REPORT))
        && let Some(at) = old.find(KEPT_FROM)
    {
        report.push('\n');
        report.push_str(&old[at + 1..]);
    }
    let svg = figure(&wall, on_cpu.as_ref()).context("drawing the horizon figure")?;
    for (file, text) in [(REPORT, report), (FIGURE, svg)] {
        let path = root.join(file);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        std::fs::write(&path, text).with_context(|| format!("writing {file}"))?;
        println!("wrote {file}");
    }
    for series in std::iter::once(&wall).chain(&on_cpu) {
        println!(
            "{} fit: runtime = {:.3} ms + {:.3} ms x m_p, R^2 = {:.4}",
            series.clock, series.fit.intercept, series.fit.slope, series.fit.r_squared
        );
    }
    Ok(())
}

/// One clock's estimates for every horizon and their fits.
struct Series {
    /// `wall` or `on-CPU`.
    clock: &'static str,
    /// `(m_p, estimate)` in the order of [`HORIZONS`].
    estimates: Vec<(usize, Estimate)>,
    /// Fit over every horizon, ms.
    fit: LinearFit,
    /// Fit without m_p = 1 (which builds no predicted tables), ms.
    rest: Option<LinearFit>,
}

impl Series {
    /// `None` if criterion wrote nothing for `group`; an error if it wrote some horizons only
    /// or a file is unreadable.
    fn read(home: &Path, group: &str, clock: &'static str) -> anyhow::Result<Option<Self>> {
        let dir = home.join(group);
        if !dir.is_dir() {
            return Ok(None);
        }
        let mut estimates = Vec::new();
        for m_p in HORIZONS {
            let path = dir.join(m_p.to_string()).join("new/estimates.json");
            let text = std::fs::read_to_string(&path).with_context(|| {
                format!(
                    "reading {} (rerun `cargo xtask bench-horizon` without --no-run)",
                    path.display()
                )
            })?;
            estimates.push((m_p, parse_estimates(&text, &path)?));
        }
        let x: Vec<f64> = estimates.iter().map(|(m, _)| *m as f64).collect();
        let y_ms: Vec<f64> = estimates.iter().map(|(_, e)| e.typical_ns * 1e-6).collect();
        let fit = fit_line(&x, &y_ms).with_context(|| format!("fitting {group}"))?;
        let rest = fit_line(&x[1..], &y_ms[1..]).ok();
        Ok(Some(Self {
            clock,
            estimates,
            fit,
            rest,
        }))
    }

    fn at(&self, m_p: usize) -> Option<&Estimate> {
        self.estimates
            .iter()
            .find(|(m, _)| *m == m_p)
            .map(|(_, e)| e)
    }

    /// The statistics used, e.g. `mean` or `slope/mean`.
    fn statistics(&self) -> String {
        let mut s: Vec<&str> = self.estimates.iter().map(|(_, e)| e.statistic).collect();
        s.sort_unstable();
        s.dedup();
        s.join("/")
    }
}

fn report(
    wall: &Series,
    on_cpu: Option<&Series>,
    cycle: &DriveCycle,
    machine: &Machine,
    note: Option<&serde_json::Value>,
) -> String {
    let steps = cycle.step_count();
    let duration_s = cycle.duration_s();
    let ms = |e: &Estimate| e.typical_ns * 1e-6;
    let interval = |e: &Estimate| format!("{:.1} - {:.1}", e.lower_ns * 1e-6, e.upper_ns * 1e-6);
    let mut t = String::new();
    let _ = writeln!(t, "# Benchmarks\n");
    let _ = writeln!(
        t,
        "Generated by `cargo xtask bench-horizon` (which runs `cargo bench -p lifedrive-ems --bench \
         horizon` and `--bench predictors`; `cargo xtask bench-horizon --no-run` regenerates this \
         page and the figures from their existing output) up to the sensitivity study, which \
         `speed4e sensitivity` measures and it keeps with the sections after it. Do not edit \
         those above by hand.\n"
    );
    let _ = writeln!(t, "## MPC runtime against the prediction horizon\n");
    let _ = writeln!(
        t,
        "One iteration is one closed-loop MPC run (`Ems::mpc`, including the evaluation of its \
         trajectory) over the whole WLTC class 3b (`{CYCLE}`, `{}`: {steps} steps of {} s, \
         {duration_s:.0} s): Speed4E maps of `maps/speed4e`, `EmsSettings::default()`, weights \
         `beta_14`, control horizon m_c = 1, the paper's exponential-decay predictor (eqs. \
         18-19) with the speed held over the horizon. The stage tables of the cycle are built \
         once, outside the timed loop. criterion: flat sampling, 10 samples, 1 s warm-up, 4 s \
         measurement per horizon and clock; each time is criterion's `{}` estimate per \
         iteration with its 95 % confidence interval.\n",
        cycle.name(),
        cycle.step_s(),
        wall.statistics(),
    );
    let _ = writeln!(
        t,
        "Two clocks: **wall** time (`mpc_horizon/<m_p>`, criterion's default) and the \
         benchmarking thread's **on-CPU** time (`mpc_horizon_cpu/<m_p>`, from \
         `/proc/thread-self/schedstat`; the MPC's DP is serial, so the thread does all the \
         work). On this shared machine the wall time includes waiting for a core; on-CPU time \
         does not (it still includes slowdowns from sharing caches and memory).\n"
    );
    let _ = writeln!(
        t,
        "| m_p | wall per run (ms) | 95 % (ms) | on-CPU per run (ms) | 95 % (ms) | wall per step (us) | real-time factor (wall) | wall fit (ms) |"
    );
    let _ = writeln!(t, "|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (m_p, e) in &wall.estimates {
        let (cpu, cpu_interval) = match on_cpu.and_then(|s| s.at(*m_p)) {
            Some(c) => (format!("{:.2}", ms(c)), interval(c)),
            None => ("-".to_owned(), "-".to_owned()),
        };
        let _ = writeln!(
            t,
            "| {m_p} | {:.2} | {} | {cpu} | {cpu_interval} | {:.1} | {:.2e} | {:.2} |",
            ms(e),
            interval(e),
            e.typical_ns * 1e-3 / steps as f64,
            ms(e) * 1e-3 / duration_s,
            wall.fit.at(*m_p as f64),
        );
    }
    let _ = writeln!(
        t,
        "\nThe real-time factor is the computation time over the cycle's duration ({duration_s:.0} s).\n"
    );
    let _ = writeln!(t, "### Fit: runtime = a + b m_p (least squares, faer QR)\n");
    let _ = writeln!(
        t,
        "| clock | horizons | a (ms) | b (ms per stage) | R^2 | per step: a, b (us) |"
    );
    let _ = writeln!(t, "|---|---|---:|---:|---:|---|");
    for series in std::iter::once(wall).chain(on_cpu) {
        let mut row = |which: &str, f: &LinearFit| {
            let _ = writeln!(
                t,
                "| {} | {which} | {:.3} | {:.3} | {:.4} | {:.2}, {:.2} |",
                series.clock,
                f.intercept,
                f.slope,
                f.r_squared,
                f.intercept * 1e3 / steps as f64,
                f.slope * 1e3 / steps as f64
            );
        };
        row("all 11", &series.fit);
        if let Some(rest) = &series.rest {
            row("m_p >= 3", rest);
        }
    }
    let _ = writeln!(
        t,
        "\nm_p = 1 predicts no stage (the horizon is the measured current step, whose table is \
         built offline), so it builds no tables and solves a one-stage DP: a different kind of \
         run from the others. The second fit of each clock leaves it out.\n"
    );
    if let Some(e) = wall.at(PAPER_HORIZON) {
        let ours_s = e.typical_ns * 1e-9;
        let cpu = on_cpu
            .and_then(|s| s.at(PAPER_HORIZON))
            .map(|c| {
                format!(
                    " ({:.1} ms on-CPU: {:.0} times)",
                    c.typical_ns * 1e-6,
                    PAPER_RUNTIME_S / (c.typical_ns * 1e-9)
                )
            })
            .unwrap_or_default();
        let _ = writeln!(
            t,
            "**Against the paper.** Tao et al. report 0.7 x real time at m_p = {PAPER_HORIZON}, \
             i.e. about {PAPER_RUNTIME_S:.0} s per WLTC. Here m_p = {PAPER_HORIZON} takes \
             {:.1} ms of wall time (real-time factor {:.1e}): **{:.0} times faster**{cpu}. The \
             paper's figure is from another machine and an implementation it does not describe, \
             so this compares orders of magnitude, not like with like.\n",
            ours_s * 1e3,
            ours_s / duration_s,
            PAPER_RUNTIME_S / ours_s,
        );
    }
    let _ = writeln!(
        t,
        "![MPC runtime against m_p](figures/horizon-runtime.svg)\n"
    );
    let _ = writeln!(t, "## Machine\n");
    let _ = writeln!(
        t,
        "- CPU: {} ({} logical cores in /proc/cpuinfo)",
        machine.cpu, machine.cores
    );
    let _ = writeln!(
        t,
        "- Profile: `bench` (release: opt-level 3, `debug = \"line-tables-only\"`), one thread \
         (the benchmark runs on one core)"
    );
    match note {
        Some(n) => {
            let load = |key: &str| {
                n.get(key)
                    .and_then(serde_json::Value::as_array)
                    .map(|a| {
                        a.iter()
                            .filter_map(serde_json::Value::as_f64)
                            .map(|v| format!("{v:.2}"))
                            .collect::<Vec<_>>()
                            .join(" / ")
                    })
                    .unwrap_or_else(|| "unknown".to_owned())
            };
            let when = n
                .get("started_unix_s")
                .and_then(serde_json::Value::as_u64)
                .map_or_else(|| "unknown".to_owned(), utc);
            let git = n
                .get("git")
                .and_then(serde_json::Value::as_str)
                .unwrap_or("unknown");
            let _ = writeln!(
                t,
                "- Run: {when}, source {git}; load average (1 / 5 / 15 min) {} before, {} after",
                load("load_before"),
                load("load_after")
            );
        }
        None => {
            let _ = writeln!(
                t,
                "- Run: time and load not recorded (criterion output from another run)"
            );
        }
    }
    let _ = writeln!(
        t,
        "- The machine is shared: other builds and benchmarks ran at the same time. A load \
         above the core count makes the wall times slower and noisier than on an idle machine \
         (the on-CPU times much less so). Compare runs by their load."
    );
    t
}

fn figure(wall: &Series, on_cpu: Option<&Series>) -> anyhow::Result<String> {
    let all = || std::iter::once(wall).chain(on_cpu);
    let x_max = HORIZONS.iter().copied().max().unwrap_or(1) as f64 + 1.0;
    let y_max = all()
        .flat_map(|s| s.estimates.iter().map(|(_, e)| e.upper_ns * 1e-6))
        .fold(0.0, f64::max)
        .max(all().map(|s| s.fit.at(x_max)).fold(0.0, f64::max))
        * 1.1;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (760, 500)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "Closed-loop MPC over WLTC class 3b (1800 s): runtime against m_p",
                (FONT, 20),
            )
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)?;
        chart
            .configure_mesh()
            .x_desc("prediction horizon m_p (stages of 1 s)")
            .y_desc("computation time per cycle (ms)")
            .axis_desc_style((FONT, 15))
            .label_style((FONT, 13))
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .max_light_lines(0)
            .bold_line_style(RGBColor(225, 225, 225))
            .draw()?;
        let colours = [RGBColor(30, 80, 160), RGBColor(200, 90, 20)];
        for (series, colour) in all().zip(colours) {
            let fit = series.fit;
            chart
                .draw_series(LineSeries::new(
                    [(0.0, fit.at(0.0)), (x_max, fit.at(x_max))],
                    colour.stroke_width(2),
                ))?
                .label(format!(
                    "{} fit: {:.2} ms + {:.2} ms x m_p, R^2 = {:.4}",
                    series.clock, fit.intercept, fit.slope, fit.r_squared
                ))
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart.draw_series(series.estimates.iter().map(|(m, e)| {
                PathElement::new(
                    [
                        (*m as f64, e.lower_ns * 1e-6),
                        (*m as f64, e.upper_ns * 1e-6),
                    ],
                    colour.stroke_width(1),
                )
            }))?;
            chart
                .draw_series(series.estimates.iter().map(|(m, e)| {
                    Circle::new((*m as f64, e.typical_ns * 1e-6), 4, colour.filled())
                }))?
                .label(format!(
                    "{} time, criterion (bar: 95 % interval)",
                    series.clock
                ))
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, colour.filled()));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font((FONT, 13))
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(180, 180, 180))
            .draw()?;
        root.present()?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    const CRITERION_JSON: &str = r#"{"mean":{"confidence_interval":{"confidence_level":0.95,"lower_bound":5.9e7,"upper_bound":6.1e7},"point_estimate":6.0e7,"standard_error":2.0e5},"median":{"confidence_interval":{"confidence_level":0.95,"lower_bound":5.8e7,"upper_bound":6.2e7},"point_estimate":5.95e7,"standard_error":3.0e5},"median_abs_dev":{"confidence_interval":{"confidence_level":0.95,"lower_bound":1.0e5,"upper_bound":2.0e5},"point_estimate":1.5e5,"standard_error":1.0e4},"slope":{"confidence_interval":{"confidence_level":0.95,"lower_bound":5.7e7,"upper_bound":5.9e7},"point_estimate":5.8e7,"standard_error":1.0e5},"std_dev":{"confidence_interval":{"confidence_level":0.95,"lower_bound":1.0e5,"upper_bound":3.0e5},"point_estimate":2.0e5,"standard_error":5.0e4}}"#;

    fn src() -> &'static Path {
        Path::new("x/mpc_horizon/9/new/estimates.json")
    }

    #[test]
    fn slope_is_preferred() {
        let e = parse_estimates(CRITERION_JSON, src()).unwrap();
        assert_eq!(
            e,
            Estimate {
                typical_ns: 5.8e7,
                lower_ns: 5.7e7,
                upper_ns: 5.9e7,
                statistic: "slope"
            }
        );
    }

    #[test]
    fn mean_when_slope_is_null_or_absent() {
        let null = CRITERION_JSON.replace(
            r#""slope":{"confidence_interval":{"confidence_level":0.95,"lower_bound":5.7e7,"upper_bound":5.9e7},"point_estimate":5.8e7,"standard_error":1.0e5}"#,
            r#""slope":null"#,
        );
        assert!(null.contains(r#""slope":null"#));
        let e = parse_estimates(&null, src()).unwrap();
        assert_eq!(
            (e.statistic, e.typical_ns, e.lower_ns, e.upper_ns),
            ("mean", 6.0e7, 5.9e7, 6.1e7)
        );
        let absent = r#"{"mean":{"confidence_interval":{"lower_bound":1.0,"upper_bound":3.0},"point_estimate":2.0}}"#;
        let e = parse_estimates(absent, src()).unwrap();
        assert_eq!((e.statistic, e.typical_ns), ("mean", 2.0));
    }

    #[test]
    fn bad_estimates_name_the_file_and_field() {
        let err = |text: &str| format!("{:#}", parse_estimates(text, src()).unwrap_err());
        let e = err("{not json");
        assert!(
            e.contains("x/mpc_horizon/9/new/estimates.json: not valid JSON"),
            "{e}"
        );
        let e = err(r#"{"median":{}}"#);
        assert!(e.contains("neither `slope` nor `mean` is present"), "{e}");
        let e = err(r#"{"mean":{"point_estimate":"fast"}}"#);
        assert!(
            e.contains("`mean.point_estimate` is missing or not a number"),
            "{e}"
        );
        let e = err(r#"{"mean":{"point_estimate":2.0,"confidence_interval":{"lower_bound":1.0}}}"#);
        assert!(
            e.contains("`mean.confidence_interval.upper_bound` is missing"),
            "{e}"
        );
        let e = err(
            r#"{"slope":{"point_estimate":-4.0,"confidence_interval":{"lower_bound":1.0,"upper_bound":2.0}}}"#,
        );
        assert!(
            e.contains("`slope.point_estimate` = -4 ns, expected a finite time > 0"),
            "{e}"
        );
    }

    #[test]
    fn exact_line_is_recovered() {
        let x: Vec<f64> = HORIZONS.iter().map(|&m| m as f64).collect();
        let y: Vec<f64> = x.iter().map(|m| 2.5 + 6.25 * m).collect();
        let fit = fit_line(&x, &y).unwrap();
        assert!((fit.intercept - 2.5).abs() < 1e-9, "{fit:?}");
        assert!((fit.slope - 6.25).abs() < 1e-10, "{fit:?}");
        assert!((fit.r_squared - 1.0).abs() < 1e-12, "{fit:?}");
    }

    #[test]
    fn noisy_fit_matches_the_normal_equations() {
        // Closed form for comparison: b = Sxy / Sxx, a = ybar - b xbar.
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        let y = [1.0, 3.0, 2.0, 5.0, 4.0];
        let fit = fit_line(&x, &y).unwrap();
        // xbar = 3, ybar = 3, Sxy = 8, Sxx = 10: b = 0.8, a = 0.6;
        // residuals -0.4, 0.8, -1.0, 1.2, -0.6: SS_res = 3.6, SS_tot = 10, R^2 = 0.64.
        assert!((fit.slope - 0.8).abs() < 1e-12, "{fit:?}");
        assert!((fit.intercept - 0.6).abs() < 1e-12, "{fit:?}");
        let ss_res: f64 = x
            .iter()
            .zip(&y)
            .map(|(xi, yi)| (yi - 0.6 - 0.8 * xi).powi(2))
            .sum();
        assert!(
            (fit.r_squared - (1.0 - ss_res / 10.0)).abs() < 1e-12,
            "{fit:?}"
        );
        assert!((fit.r_squared - 0.64).abs() < 1e-12, "{fit:?}");
        assert!((fit.at(10.0) - 8.6).abs() < 1e-12);
    }

    #[test]
    fn bad_fit_inputs_are_errors() {
        let err = |x: &[f64], y: &[f64]| format!("{:#}", fit_line(x, y).unwrap_err());
        assert_eq!(err(&[1.0, 2.0], &[1.0]), "fit: 2 x values but 1 y values");
        assert_eq!(
            err(&[1.0], &[1.0]),
            "fit: 1 point(s), a line needs at least 2"
        );
        assert_eq!(
            err(&[1.0, f64::NAN], &[1.0, 2.0]),
            "fit: point 1 = (NaN, 2) is not finite"
        );
        assert_eq!(
            err(&[3.0, 3.0, 3.0], &[1.0, 2.0, 3.0]),
            "fit: every x is 3, the slope is undetermined"
        );
    }

    #[test]
    fn criterion_home_follows_criterion() {
        let root = Path::new("/ws");
        assert_eq!(
            criterion_home(root, Some("/h".into()), Some("/t".into())),
            PathBuf::from("/h")
        );
        assert_eq!(
            criterion_home(root, None, Some("/t".into())),
            PathBuf::from("/t/criterion")
        );
        assert_eq!(
            criterion_home(root, None, None),
            PathBuf::from("/ws/target/criterion")
        );
        assert!(criterion_home(root, None, Some("rel".into())).is_absolute());
    }

    #[test]
    fn utc_dates() {
        assert_eq!(utc(0), "1970-01-01 00:00 UTC");
        assert_eq!(utc(951_782_400), "2000-02-29 00:00 UTC");
        assert_eq!(utc(1_796_472_000), "2026-12-05 12:00 UTC");
    }
}
