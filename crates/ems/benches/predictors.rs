//! Controller runtime per step for every predictor against the prediction horizon `m_p`, on
//! WLTC class 3b and on the test trips of `cycles/real/SPLIT.tsv` (the trained predictors are
//! fitted on its train trips only).
//!
//! Not a criterion benchmark: one point is a whole closed loop over a set of cycles (up to
//! seconds), so each point on WLTC is run `REPEATS` times and the least on-CPU time is kept (the least is
//! what a loaded machine disturbs least). Per point it writes the on-CPU and wall time per step
//! and the pooled per-solve statistics of [`lifedrive_ems::SolveTimes`] (mean, the largest
//! median, p99 and max among the cycles) to `$BENCH_OUT` (default
//! `$CARGO_TARGET_DIR/bench-predictors/runtime.csv`, else `target/...`), one row per set,
//! predictor and `m_p`. `cargo xtask bench-horizon` runs it and turns the CSV into
//! `docs/benchmarks.md`'s predictor section and `docs/figures/horizon-predictors.svg`.
//!
//! By default the horizons are a subset (`1, 3, 5, 9, 15, 30`), so the whole run takes a few
//! minutes on a loaded machine; `--full` (after `--`) sweeps `m_p = 1..=30`.
//!
//! Setup: Speed4E maps of `maps/speed4e`, `EmsSettings::default()` with one thread, weights
//! `beta_14`, `m_c = 1`; the stage tables of each cycle are built once, outside the timing.

use std::path::{Path, PathBuf};
use std::time::Instant;

use lifedrive_ems::{
    Bounds, DecayTable, Ems, EmsSettings, MpcOptions, Prediction, PredictorSpec, SpeedPrediction,
    StageTables, TrainedSpeed, TripSet, Weights, fit_speed_predictor, paper_beta, trip_speeds,
    trip_split,
};
use lifedrive_powertrain::DriveCycle;

/// The default horizons (a subset of 1..=30).
const SUBSET: [usize; 6] = [1, 3, 5, 9, 15, 30];
/// Runs per point on WLTC; the least on-CPU time is kept. The test trips (eleven times
/// WLTC's steps) are run once per point, which keeps the whole benchmark to a few minutes.
const REPEATS: usize = 3;

/// On-CPU time of this thread, ns (`/proc/thread-self/schedstat`, Linux).
fn on_cpu_ns() -> u64 {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat")
        .expect("on-CPU time needs Linux's /proc/thread-self/schedstat");
    text.split_whitespace()
        .next()
        .and_then(|ns| ns.parse().ok())
        .expect("/proc/thread-self/schedstat starts with the on-CPU time in ns")
}

/// The predictors, by their command-line names (`speed4e --predictor`).
fn predictors(root: &Path) -> Vec<(&'static str, Prediction)> {
    let bounds = Bounds::new(0.0, f64::INFINITY);
    let train = trip_speeds(root.join("cycles/real"), TripSet::Train).unwrap();
    let trained = |kind| Prediction::Speed(fit_speed_predictor(kind, &train).unwrap());
    vec![
        (
            "exp-decay",
            Prediction::ExpDecay {
                table: DecayTable::paper(),
                speed: SpeedPrediction::Hold,
            },
        ),
        ("hold", Prediction::HoldLast),
        (
            "constant-acceleration",
            Prediction::Speed(PredictorSpec::ConstantAcceleration { bounds }),
        ),
        (
            "decaying-acceleration",
            Prediction::Speed(PredictorSpec::DecayingAcceleration {
                time_constant_s: 3.0,
                step_s: 1.0,
                bounds,
            }),
        ),
        ("markov", trained(TrainedSpeed::Markov)),
        ("arx", trained(TrainedSpeed::Arx)),
        ("perfect", Prediction::PerfectPreview),
    ]
}

/// The stage tables of each cycle of a set; trips the car cannot follow are left out (named on
/// stderr), as `speed4e --on-unfollowable skip` does.
fn tables(ems: &Ems, cycles: &[PathBuf]) -> Vec<StageTables> {
    cycles
        .iter()
        .filter_map(|path| {
            let cycle = DriveCycle::from_csv_file(path).unwrap();
            match ems.stage_tables(&cycle) {
                Ok(t) => Some(t),
                Err(e) => {
                    eprintln!("skipping {}: {e}", path.display());
                    None
                }
            }
        })
        .collect()
}

fn main() {
    let full = std::env::args().any(|a| a == "--full");
    let horizons: Vec<usize> = if full {
        (1..=30).collect()
    } else {
        SUBSET.to_vec()
    };
    let root = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    let settings = EmsSettings {
        threads: Some(1),
        ..EmsSettings::default()
    };
    let ems = Ems::from_dir(root.join("maps/speed4e"), settings).unwrap();
    let weights = Weights::beta(paper_beta(14).unwrap());
    let test: Vec<PathBuf> = trip_split(root.join("cycles/real"))
        .unwrap()
        .into_iter()
        .filter(|(_, set)| *set == TripSet::Test)
        .map(|(path, _)| path)
        .collect();
    let sets = [
        (
            "wltc",
            tables(&ems, &[root.join("cycles/wltc_class3b.csv")]),
        ),
        ("test-trips", tables(&ems, &test)),
    ];
    let mut csv = String::from(
        "set,cycles,steps,predictor,m_p,on_cpu_us_per_step,wall_us_per_step,\
         solve_mean_us,solve_median_us,solve_p99_us,solve_max_us\n",
    );
    for (set, tables) in &sets {
        let steps: usize = tables.iter().map(StageTables::len).sum();
        for (name, prediction) in predictors(&root) {
            for &m_p in &horizons {
                let options = MpcOptions {
                    prediction: prediction.clone(),
                    ..MpcOptions::new(m_p, 1)
                };
                let (mut cpu_ns, mut wall_s) = (u64::MAX, f64::INFINITY);
                let mut solve = [0.0f64; 4];
                let repeats = if *set == "wltc" { REPEATS } else { 1 };
                for _ in 0..repeats {
                    let (cpu, wall) = (on_cpu_ns(), Instant::now());
                    let results: Vec<_> = tables
                        .iter()
                        .map(|t| ems.mpc(t, &weights, &options).unwrap())
                        .collect();
                    let (cpu, wall) = (on_cpu_ns() - cpu, wall.elapsed().as_secs_f64());
                    if cpu < cpu_ns {
                        cpu_ns = cpu;
                        wall_s = wall;
                        let times: Vec<_> = results.iter().filter_map(|r| r.solve_times).collect();
                        let solves: usize = times.iter().map(|t| t.solves).sum();
                        let worst = |f: fn(&lifedrive_ems::SolveTimes) -> f64| {
                            times.iter().map(f).fold(0.0, f64::max) * 1e6
                        };
                        solve = [
                            times
                                .iter()
                                .map(|t| t.mean_s * t.solves as f64)
                                .sum::<f64>()
                                * 1e6
                                / solves.max(1) as f64,
                            worst(|t| t.median_s),
                            worst(|t| t.p99_s),
                            worst(|t| t.max_s),
                        ];
                    }
                }
                let per_step = |total: f64| total / steps as f64;
                let line = format!(
                    "{set},{},{steps},{name},{m_p},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3}\n",
                    tables.len(),
                    per_step(cpu_ns as f64 * 1e-3),
                    per_step(wall_s * 1e6),
                    solve[0],
                    solve[1],
                    solve[2],
                    solve[3],
                );
                eprint!("{line}");
                csv.push_str(&line);
            }
        }
    }
    let out = std::env::var_os("BENCH_OUT").map_or_else(
        || {
            std::env::var_os("CARGO_TARGET_DIR")
                .map_or_else(|| root.join("target"), PathBuf::from)
                .join("bench-predictors/runtime.csv")
        },
        PathBuf::from,
    );
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).unwrap();
    }
    std::fs::write(&out, csv).unwrap();
    println!("wrote {}", out.display());
}
