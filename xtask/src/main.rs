//! Project chores, run as `cargo xtask <task>` (an alias in `.cargo/config.toml`).
//!
//! Without a task it lists the tasks. The workspace root is found from this
//! crate's `CARGO_MANIFEST_DIR`, so the tasks work from any directory.

mod figures;
mod fuzz;
mod horizon;
mod long_cycle;
mod maps;
mod predictors;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The tasks: name, arguments, what it does.
const TASKS: &[(&str, &str, &str)] = &[
    (
        "maps",
        "[--check]",
        "generate maps/speed4e/{em1,em2,st1,st2}.ron from maps/speed4e/loss-model.ron and the \
         efficiency figures docs/figures/maps_*.svg; with --check, regenerate in memory and fail \
         if a committed file differs",
    ),
    (
        "bench-horizon",
        "[--no-run] [--full] [--predictors-only]",
        "run `cargo bench -p lifedrive-ems --bench horizon` (closed-loop MPC over WLTC class 3b \
         for m_p = 1..30), fit runtime = a + b m_p, then `--bench predictors` (runtime per step \
         of every predictor against m_p on WLTC and the test trips; a subset of m_p, every one \
         with --full), and write docs/benchmarks.md, docs/figures/horizon-runtime.svg, \
         horizon-predictors.svg and .csv; with --no-run, only re-read the existing output \
         ($CRITERION_HOME, else $CARGO_TARGET_DIR/criterion, else target/criterion, and \
         bench-predictors/ beside it); --predictors-only runs only the second benchmark",
    ),
    (
        "long-cycle",
        "--samples N [--base F.csv]",
        "write a synthetic cycle of N samples to stdout, the base cycle (default \
         cycles/wltc_class3b.csv) repeated: the long drives of docs/benchmarks.md, e.g. \
         `cargo xtask long-cycle --samples 1000000 | speed4e dp --cycle -`",
    ),
    (
        "fuzz",
        "[--seconds N] [--if-available]",
        "run every cargo-fuzz target of fuzz/ (cycle CSV, vehicle, machine, transmission, gear \
         part, EMS settings) for N seconds each (default 60) from its seed corpus and \
         dictionary; needs nightly and cargo-fuzz; with --if-available, skip cleanly without them",
    ),
];

fn usage() -> String {
    let mut text = String::from("usage: cargo xtask <task> [options]\n\ntasks:\n");
    for (name, args, what) in TASKS {
        text.push_str(&format!("  {name} {args}\n      {what}\n"));
    }
    text
}

/// The workspace root: the parent of this crate's directory.
fn workspace_root() -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    manifest.parent().unwrap_or(manifest).to_path_buf()
}

/// The options of `fuzz`: seconds per target and `--if-available`.
fn fuzz_args(args: &[String]) -> anyhow::Result<(u64, bool)> {
    let (mut seconds, mut if_available) = (60, false);
    let mut rest = args.iter();
    while let Some(arg) = rest.next() {
        match arg.as_str() {
            "--seconds" => {
                let value = rest.next().map(String::as_str).unwrap_or("");
                seconds = value.parse().ok().filter(|&s| s > 0).ok_or_else(|| {
                    anyhow::anyhow!("`--seconds` needs a whole number > 0, got `{value}`")
                })?;
            }
            "--if-available" => if_available = true,
            other => anyhow::bail!("`fuzz` does not take `{other}`\n\n{}", usage()),
        }
    }
    Ok((seconds, if_available))
}

/// The options of `bench-horizon`.
fn bench_horizon_args(args: &[String]) -> anyhow::Result<(horizon::Mode, horizon::Options)> {
    let (mut mode, mut options) = (horizon::Mode::Run, horizon::Options::default());
    for arg in args {
        match arg.as_str() {
            "--no-run" => mode = horizon::Mode::NoRun,
            "--full" => options.full = true,
            "--predictors-only" => options.predictors_only = true,
            other => anyhow::bail!("`bench-horizon` does not take `{other}`\n\n{}", usage()),
        }
    }
    Ok((mode, options))
}

/// The options of `long-cycle`: samples and the base cycle.
fn long_cycle_args(args: &[String]) -> anyhow::Result<(usize, String)> {
    let (mut samples, mut base) = (None, "cycles/wltc_class3b.csv".to_owned());
    let mut rest = args.iter();
    while let Some(arg) = rest.next() {
        let value = rest.next().map(String::as_str).unwrap_or("");
        match arg.as_str() {
            "--samples" => {
                samples = Some(value.parse().ok().filter(|&n| n >= 2).ok_or_else(|| {
                    anyhow::anyhow!("`--samples` needs a whole number >= 2, got `{value}`")
                })?);
            }
            "--base" => base = value.to_owned(),
            other => anyhow::bail!("`long-cycle` does not take `{other}`\n\n{}", usage()),
        }
    }
    let samples = samples.ok_or_else(|| anyhow::anyhow!("`long-cycle` needs `--samples N`"))?;
    Ok((samples, base))
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        None | Some("help" | "--help" | "-h") => {
            print!("{}", usage());
            return ExitCode::SUCCESS;
        }
        Some("maps") => match &args[1..] {
            [] => maps::run(&workspace_root(), maps::Mode::Write),
            [flag] if flag == "--check" => maps::run(&workspace_root(), maps::Mode::Check),
            other => Err(anyhow::anyhow!(
                "`maps` takes only `--check`, got {other:?}\n\n{}",
                usage()
            )),
        },
        Some("bench-horizon") => bench_horizon_args(&args[1..])
            .and_then(|(mode, options)| horizon::run(&workspace_root(), mode, options)),
        Some("long-cycle") => long_cycle_args(&args[1..]).and_then(|(samples, base)| {
            long_cycle::run(&workspace_root(), samples, Path::new(&base))
        }),
        Some("fuzz") => fuzz_args(&args[1..]).and_then(|(seconds, if_available)| {
            if if_available && !fuzz::available() {
                println!("fuzz: skipped (no nightly toolchain with cargo-fuzz)");
                Ok(())
            } else {
                fuzz::run(&workspace_root(), seconds)
            }
        }),
        Some(task) => Err(anyhow::anyhow!("unknown task `{task}`\n\n{}", usage())),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
