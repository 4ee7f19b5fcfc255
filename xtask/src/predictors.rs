//! The predictor part of `cargo xtask bench-horizon`: run `cargo bench -p lifedrive-ems --bench
//! predictors` (the controller's runtime per step for every predictor against `m_p`, on WLTC
//! class 3b and on the test trips), copy its CSV to `docs/figures/horizon-predictors.csv`, draw
//! `docs/figures/horizon-predictors.svg` (one line per predictor, one panel per set of cycles)
//! and write the section of `docs/benchmarks.md`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, bail, ensure};
use plotters::prelude::*;

use crate::horizon::{git_state, load_average, seconds_since_epoch, utc};

/// A load average as `a / b / c`, or `unknown`.
fn loads(l: Option<[f64; 3]>) -> String {
    l.map_or_else(
        || "unknown".to_owned(),
        |[a, b, c]| format!("{a:.2} / {b:.2} / {c:.2}"),
    )
}

/// The CSV in the docs, relative to the workspace root.
pub(crate) const CSV: &str = "docs/figures/horizon-predictors.csv";
/// The figure, relative to the workspace root.
pub(crate) const FIGURE: &str = "docs/figures/horizon-predictors.svg";
/// The benchmark's output below the build directory.
const OUT: &str = "bench-predictors/runtime.csv";
/// The CSV's header (the benchmark's columns, in order).
const HEADER: &str = "set,cycles,steps,predictor,m_p,on_cpu_us_per_step,wall_us_per_step,\
                      solve_mean_us,solve_median_us,solve_p99_us,solve_max_us";
const FONT: &str = "sans-serif";

/// One row of the benchmark's CSV.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Row {
    pub(crate) set: String,
    pub(crate) cycles: usize,
    pub(crate) steps: usize,
    pub(crate) predictor: String,
    pub(crate) m_p: usize,
    /// On-CPU time per step, us (the least of the runs).
    pub(crate) on_cpu_us: f64,
    /// Wall time per step, us (of the same run).
    pub(crate) wall_us: f64,
    /// Per-solve mean, largest median, p99 and max among the set's cycles, us.
    pub(crate) solve_us: [f64; 4],
}

/// Parses the benchmark's CSV; errors name the line and column.
pub(crate) fn parse(text: &str, source: &Path) -> anyhow::Result<Vec<Row>> {
    let mut lines = text.lines().enumerate();
    let header = lines.next().map(|(_, l)| l.trim()).unwrap_or("");
    ensure!(
        header == HEADER,
        "{}: line 1 is `{header}`, expected `{HEADER}`",
        source.display()
    );
    let mut rows = Vec::new();
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        ensure!(
            f.len() == 11,
            "{}: line {} has {} fields, expected 11",
            source.display(),
            i + 1,
            f.len()
        );
        let num = |k: usize| -> anyhow::Result<f64> {
            f[k].trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v >= 0.0)
                .with_context(|| {
                    format!(
                        "{}: line {}, column `{}`: `{}` is not a number >= 0",
                        source.display(),
                        i + 1,
                        HEADER.split(',').nth(k).unwrap_or("?"),
                        f[k]
                    )
                })
        };
        rows.push(Row {
            set: f[0].to_owned(),
            cycles: num(1)? as usize,
            steps: num(2)? as usize,
            predictor: f[3].to_owned(),
            m_p: num(4)? as usize,
            on_cpu_us: num(5)?,
            wall_us: num(6)?,
            solve_us: [num(7)?, num(8)?, num(9)?, num(10)?],
        });
    }
    if rows.is_empty() {
        bail!("{}: no rows", source.display());
    }
    Ok(rows)
}

/// Runs the benchmark (unless `no_run`), then reads its CSV from `home`, with the note of the
/// run's time and load; `None` if there is no output and it was not run.
pub(crate) fn run(
    root: &Path,
    home: &Path,
    no_run: bool,
    full: bool,
) -> anyhow::Result<Option<(Vec<Row>, String)>> {
    let out = home.join(OUT);
    if !no_run {
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let mut args = vec!["bench", "-p", "lifedrive-ems", "--bench", "predictors"];
        if full {
            args.extend(["--", "--full"]);
        }
        println!(
            "running `cargo {}` (output {})",
            args.join(" "),
            out.display()
        );
        let (before, started) = (load_average(), seconds_since_epoch());
        let status = Command::new(&cargo)
            .args(&args)
            .current_dir(root)
            .env("BENCH_OUT", &out)
            .status()
            .with_context(|| format!("starting {}", cargo.to_string_lossy()))?;
        ensure!(
            status.success(),
            "the predictor benchmark failed ({status})"
        );
        let note = format!(
            "Run {} (source {}), load average (1 / 5 / 15 min) {} before, {} after, on {} \
             logical cores shared with other work.",
            utc(started),
            git_state(root),
            loads(before),
            loads(load_average()),
            std::thread::available_parallelism().map_or(0, usize::from),
        );
        std::fs::write(out.with_extension("note"), note)
            .with_context(|| format!("writing {}", out.with_extension("note").display()))?;
    }
    let text = match std::fs::read_to_string(&out) {
        Ok(t) => t,
        Err(_) if no_run => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("reading {}", out.display())),
    };
    let rows = parse(&text, &out)?;
    let note = std::fs::read_to_string(out.with_extension("note"))
        .unwrap_or_else(|_| "Time and load of the run not recorded.".to_owned());
    let csv = root.join(CSV);
    if let Some(dir) = csv.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    std::fs::write(&csv, text).with_context(|| format!("writing {CSV}"))?;
    let svg = figure(&rows).context("drawing the predictor figure")?;
    std::fs::write(root.join(FIGURE), svg).with_context(|| format!("writing {FIGURE}"))?;
    println!("wrote {CSV} and {FIGURE}");
    Ok(Some((rows, note)))
}

/// The rows of one set, by predictor (in the benchmark's order) then `m_p`.
fn by_predictor<'a>(rows: &'a [Row], set: &str) -> Vec<(&'a str, Vec<&'a Row>)> {
    let mut out: Vec<(&str, Vec<&Row>)> = Vec::new();
    for r in rows.iter().filter(|r| r.set == set) {
        match out.iter_mut().find(|(p, _)| *p == r.predictor) {
            Some((_, v)) => v.push(r),
            None => out.push((&r.predictor, vec![r])),
        }
    }
    out
}

/// The sets in the CSV's order.
fn sets(rows: &[Row]) -> Vec<&str> {
    let mut out: Vec<&str> = Vec::new();
    for r in rows {
        if !out.contains(&r.set.as_str()) {
            out.push(&r.set);
        }
    }
    out
}

/// The markdown section of `docs/benchmarks.md`.
pub(crate) fn section(rows: &[Row], load: &str) -> String {
    let mut t = String::new();
    let _ = writeln!(t, "## Controller runtime per step for every predictor\n");
    let _ = writeln!(
        t,
        "`cargo bench -p lifedrive-ems --bench predictors` (run by `cargo xtask bench-horizon`; \
         `-- --full` or `cargo xtask bench-horizon --full` sweeps every m_p in 1..30, the default \
         a subset): closed-loop MPC (`Ems::mpc`, m_c = 1, `beta_14`, `EmsSettings::default()` on \
         one thread) per predictor and m_p on WLTC class 3b and on the test trips of \
         `cycles/real/SPLIT.tsv` (the trained predictors fitted on its train trips only). On-CPU \
         time of the benchmarking thread (`/proc/thread-self/schedstat`) per step of the set, the \
         least of 3 runs on WLTC and of 1 run on the trips; beside it the wall time of that run \
         and the per-solve statistics of its `SolveTimes` (the p99 and max are the largest among \
         the set's cycles). The stage tables of the cycles are built outside the timing. The on-CPU \
         clock may advance in scheduler ticks (4 ms on the machine of these figures): a run of \
         under about 10 ms, such as hold or perfect preview over WLTC, is then a multiple of a \
         tick (2.2 us per WLTC step). Data: `{CSV}`. {load}\n"
    );
    for set in sets(rows) {
        let groups = by_predictor(rows, set);
        let Some(first) = groups.first().and_then(|(_, v)| v.first()) else {
            continue;
        };
        let _ = writeln!(
            t,
            "### {set} ({} cycles, {} steps): on-CPU us per step\n",
            first.cycles, first.steps
        );
        let horizons: Vec<usize> = {
            let mut h: Vec<usize> = groups
                .iter()
                .flat_map(|(_, v)| v.iter().map(|r| r.m_p))
                .collect();
            h.sort_unstable();
            h.dedup();
            h
        };
        let _ = write!(t, "| predictor |");
        for m in &horizons {
            let _ = write!(t, " m_p = {m} |");
        }
        let _ = write!(t, "\n|---|");
        for _ in &horizons {
            let _ = write!(t, "---:|");
        }
        t.push('\n');
        for (p, v) in &groups {
            let _ = write!(t, "| {p} |");
            for m in &horizons {
                match v.iter().find(|r| r.m_p == *m) {
                    Some(r) => {
                        let _ = write!(t, " {:.1} |", r.on_cpu_us);
                    }
                    None => t.push_str(" |"),
                }
            }
            t.push('\n');
        }
        t.push('\n');
        let at9: Vec<&Row> = groups
            .iter()
            .filter_map(|(_, v)| v.iter().copied().find(|r| r.m_p == 9))
            .collect();
        if !at9.is_empty() {
            let _ = writeln!(
                t,
                "At m_p = 9, per run and per solve (wall clock of the kept run, us):\n\n\
                 | predictor | on-CPU per run (ms) | wall per step | solve mean | solve median | \
                 solve p99 | solve max |\n|---|---:|---:|---:|---:|---:|---:|"
            );
            for r in at9 {
                let _ = writeln!(
                    t,
                    "| {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.0} |",
                    r.predictor,
                    r.on_cpu_us * r.steps as f64 * 1e-3 / r.cycles.max(1) as f64,
                    r.wall_us,
                    r.solve_us[0],
                    r.solve_us[1],
                    r.solve_us[2],
                    r.solve_us[3]
                );
            }
            let _ = writeln!(
                t,
                "\n(on-CPU per run: the set's on-CPU time over its cycles, i.e. per cycle on \
                 average.)\n"
            );
        }
    }
    let _ = writeln!(
        t,
        "![Runtime per step for every predictor]({})\n",
        &FIGURE[5..]
    );
    t
}

/// Runtime per step against `m_p`, one line per predictor, one panel per set.
pub(crate) fn figure(rows: &[Row]) -> anyhow::Result<String> {
    let sets = sets(rows);
    let colours = [
        RGBColor(30, 80, 160),
        RGBColor(200, 90, 20),
        RGBColor(40, 150, 60),
        RGBColor(170, 40, 40),
        RGBColor(120, 70, 170),
        RGBColor(130, 90, 60),
        RGBColor(90, 90, 90),
    ];
    let mut colour_of: BTreeMap<&str, RGBColor> = BTreeMap::new();
    let mut svg = String::new();
    {
        let width = 560 * sets.len().max(1) as u32;
        let root = SVGBackend::with_string(&mut svg, (width, 460)).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((1, sets.len().max(1)));
        for (panel, set) in panels.iter().zip(&sets) {
            let groups = by_predictor(rows, set);
            let x_max = rows.iter().map(|r| r.m_p).max().unwrap_or(1) as f64 + 1.0;
            let y_max = groups
                .iter()
                .flat_map(|(_, v)| v.iter().map(|r| r.on_cpu_us))
                .fold(0.0, f64::max)
                * 1.1;
            let mut chart = ChartBuilder::on(panel)
                .caption(format!("{set}: controller time per step"), (FONT, 18))
                .margin(12)
                .x_label_area_size(44)
                .y_label_area_size(56)
                .build_cartesian_2d(0.0..x_max, 0.0..y_max.max(1.0))?;
            chart
                .configure_mesh()
                .x_desc("prediction horizon m_p (stages of 1 s)")
                .y_desc("on-CPU time per step (us)")
                .axis_desc_style((FONT, 14))
                .label_style((FONT, 12))
                .x_label_formatter(&|v| format!("{v:.0}"))
                .y_label_formatter(&|v| format!("{v:.0}"))
                .max_light_lines(0)
                .bold_line_style(RGBColor(225, 225, 225))
                .draw()?;
            for (p, v) in &groups {
                let next = colours[colour_of.len() % colours.len()];
                let colour = *colour_of.entry(p).or_insert(next);
                let points: Vec<(f64, f64)> =
                    v.iter().map(|r| (r.m_p as f64, r.on_cpu_us)).collect();
                chart
                    .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))?
                    .label(p.to_string())
                    .legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2))
                    });
                chart.draw_series(
                    points
                        .iter()
                        .map(|&(x, y)| Circle::new((x, y), 3, colour.filled())),
                )?;
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .label_font((FONT, 12))
                .background_style(WHITE.mix(0.9))
                .border_style(RGBColor(180, 180, 180))
                .draw()?;
        }
        root.present()?;
    }
    Ok(svg)
}

/// Where the benchmark writes below a criterion home (`<target>/criterion`): its build
/// directory.
pub(crate) fn home_of(criterion_home: &Path) -> PathBuf {
    criterion_home
        .parent()
        .map_or_else(|| criterion_home.to_path_buf(), Path::to_path_buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csv(rows: &[&str]) -> String {
        let mut t = format!("{HEADER}\n");
        for r in rows {
            t.push_str(r);
            t.push('\n');
        }
        t
    }

    #[test]
    fn rows_parse_and_make_a_section_and_a_figure() {
        let text = csv(&[
            "wltc,1,1800,exp-decay,1,2.5,3.0,2.0,1.9,4.0,30.0",
            "wltc,1,1800,exp-decay,9,20.0,25.0,18.0,17.0,40.0,900.0",
            "wltc,1,1800,arx,9,30.0,35.0,28.0,27.0,60.0,800.0",
            "test-trips,20,19858,exp-decay,9,22.0,27.0,19.0,18.0,45.0,700.0",
        ]);
        let rows = parse(&text, Path::new("r.csv")).unwrap();
        assert_eq!(rows.len(), 4);
        assert_eq!(rows[1].solve_us, [18.0, 17.0, 40.0, 900.0]);
        assert_eq!(sets(&rows), ["wltc", "test-trips"]);
        let s = section(&rows, "");
        assert!(s.contains("| exp-decay | 2.5 | 20.0 |"), "{s}");
        assert!(s.contains("| arx | | 30.0 |"), "{s}");
        // 20 us x 1800 steps = 36 ms per run.
        assert!(s.contains("| exp-decay | 36.0 | 25.0 |"), "{s}");
        let svg = figure(&rows).unwrap();
        assert!(svg.contains("arx") && svg.contains("test-trips"));
    }

    #[test]
    fn bad_rows_name_the_line_and_column() {
        let e = parse(&csv(&["wltc,1,1800,arx,9,x,1,1,1,1,1"]), Path::new("r.csv")).unwrap_err();
        assert!(
            e.to_string()
                .contains("line 2, column `on_cpu_us_per_step`"),
            "{e}"
        );
        let e = parse("set,steps\n", Path::new("r.csv")).unwrap_err();
        assert!(e.to_string().contains("line 1"), "{e}");
        let e = parse(&csv(&["wltc,1"]), Path::new("r.csv")).unwrap_err();
        assert!(e.to_string().contains("2 fields"), "{e}");
        assert!(parse(&csv(&[]), Path::new("r.csv")).is_err());
    }
}
