//! Closed-loop runtime against the prediction horizon `m_p` (ids `mpc_horizon/<m_p>`), and the
//! same DP solves driven by a bare hand-written loop (ids `bare_dp/<m_p>`) to measure the
//! wrapper's overhead; `mpc_overhead/<m_p>` pairs the two in every iteration and prints the
//! fastest of each, which stays meaningful on a loaded machine. `mpc_step/<predictor>/<m_p>`
//! measures one `Mpc::step` (the controller's latency per step, the caller owning the plant)
//! and prints its median and 99th percentile.
//!
//! The synthetic problem has the shape of the EMS horizon problem: an engaged gear (categorical,
//! 3) and a continuous state (51 points) as states, a torque split (21 points) and a gear command
//! (3) as controls, a scalar request as input. 153 nodes x 63 controls = 9 639 evaluations per
//! stage; 60 closed-loop steps per iteration; serial DP.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use lifedrive_mpc::dp::{Axis, Model, NoTerminalCost, Problem, Settings, Solver, Storage};
use lifedrive_mpc::{
    Arx, ArxSignal, Bounds, ChannelPredictor, Classes, DecayingRequest, MarkovChain, MarkovPath,
    Mpc, MpcSettings, PerfectPreview, Predictor, Scalar,
};

struct Gearbox;

#[derive(Default)]
struct Loss {
    loss: f64,
}

impl Model for Gearbox {
    type Input = f64;
    type StageData = Loss;

    fn prepare(&self, _k: usize, u: &[f64], w: &f64, d: &mut Loss) -> bool {
        let (split, gear) = (u[0], u[1]);
        let a = split * w;
        let b = (1.0 - split) * w;
        d.loss = 0.01 * (1.0 + 0.3 * gear) * a * a + 0.02 * b * b + 0.05 * gear;
        gear != 0.0 || split > 0.2
    }

    fn step(
        &self,
        _k: usize,
        x: &[f64],
        u: &[f64],
        _w: &f64,
        d: &Loss,
        xn: &mut [f64],
    ) -> Option<f64> {
        let shift = if u[1] == x[0] { 0.0 } else { 0.5 };
        xn[0] = u[1];
        xn[1] = 0.98 * x[1] + 0.02 * (u[0] - 0.5);
        Some(d.loss + shift + 0.1 * x[1] * x[1])
    }
}

fn problem(storage: Storage) -> Problem {
    Problem::new(
        vec![
            Axis::categorical("gear", vec![0.0, 1.0, 2.0]).unwrap(),
            Axis::uniform("s", -0.5, 0.5, 51).unwrap(),
        ],
        vec![
            Axis::uniform("split", 0.0, 1.0, 21).unwrap(),
            Axis::categorical("command", vec![0.0, 1.0, 2.0]).unwrap(),
        ],
    )
    .unwrap()
    .with_settings(Settings {
        storage,
        threads: Some(1),
        ..Settings::default()
    })
    .unwrap()
}

const STEPS: usize = 60;
const HORIZONS: [usize; 6] = [1, 3, 5, 9, 12, 15];
const X0: [f64; 2] = [1.0, 0.1];

fn inputs() -> Vec<f64> {
    (0..STEPS)
        .map(|k| 40.0 + 30.0 * (k as f64 * 0.37).sin() + 10.0 * (k as f64 * 1.3).cos())
        .collect()
}

/// The wrapper: a full closed-loop run with the decaying-request forecast.
fn mpc_horizon(c: &mut Criterion) {
    let inputs = inputs();
    let mut group = c.benchmark_group("mpc_horizon");
    for m_p in HORIZONS {
        let mut mpc = Mpc::new(problem(Storage::PolicyOnly), MpcSettings::new(m_p, 1)).unwrap();
        let mut forecast = DecayingRequest::paper(Scalar);
        let mut out = lifedrive_mpc::ClosedLoop::new();
        group.bench_with_input(BenchmarkId::from_parameter(m_p), &m_p, |b, _| {
            b.iter(|| {
                mpc.run(&Gearbox, black_box(&inputs), &X0, &mut forecast)
                    .execute_into(&mut out)
                    .unwrap();
                black_box(out.total_cost())
            })
        });
    }
    group.finish();
}

/// The same solves without the wrapper: perfect preview by slicing (no prediction buffer), the
/// first control, the model stepped by hand; no statuses, timing or recording.
fn bare_loop(solver: &mut Solver<Gearbox>, inputs: &[f64], m_p: usize) -> f64 {
    let mut x = X0;
    let mut xn = [0.0; 2];
    let mut u = [0.0; 2];
    let mut data = Loss::default();
    let mut cost = 0.0;
    for j in 0..inputs.len() {
        let h = m_p.min(inputs.len() - j);
        let mut solution = solver
            .solve(&Gearbox, &inputs[j..j + h], &NoTerminalCost)
            .unwrap();
        solution.first_control(&x, &mut u).unwrap();
        Gearbox.prepare(j, &u, &inputs[j], &mut data);
        cost += Gearbox.step(j, &x, &u, &inputs[j], &data, &mut xn).unwrap();
        x = xn;
    }
    cost
}

fn bare_dp(c: &mut Criterion) {
    let inputs = inputs();
    let mut group = c.benchmark_group("bare_dp");
    for m_p in HORIZONS {
        let mut solver = Solver::<Gearbox>::new(problem(Storage::PolicyOnly), m_p).unwrap();
        group.bench_with_input(BenchmarkId::from_parameter(m_p), &m_p, |b, &m_p| {
            b.iter(|| black_box(bare_loop(&mut solver, black_box(&inputs), m_p)))
        });
    }
    group.finish();
}

/// The wrapper with the same perfect-preview inputs as `bare_dp`, for a like-for-like overhead.
fn mpc_preview(c: &mut Criterion) {
    let inputs = inputs();
    let mut group = c.benchmark_group("mpc_preview");
    for m_p in HORIZONS {
        let mut mpc = Mpc::new(problem(Storage::PolicyOnly), MpcSettings::new(m_p, 1)).unwrap();
        let mut out = lifedrive_mpc::ClosedLoop::new();
        group.bench_with_input(BenchmarkId::from_parameter(m_p), &m_p, |b, _| {
            b.iter(|| {
                mpc.run(&Gearbox, black_box(&inputs), &X0, &mut PerfectPreview)
                    .execute_into(&mut out)
                    .unwrap();
                black_box(out.total_cost())
            })
        });
    }
    group.finish();
}

/// Paired measurement of the overhead, robust to a loaded machine: every iteration runs the bare
/// loop and the wrapper (in alternating order) on the same inputs, and the fastest run of each (over all
/// iterations) is compared. Reports the wrapper's time to criterion and prints the pair.
fn mpc_overhead(c: &mut Criterion) {
    let inputs = inputs();
    let mut group = c.benchmark_group("mpc_overhead");
    for m_p in HORIZONS {
        let mut solver = Solver::<Gearbox>::new(problem(Storage::PolicyOnly), m_p).unwrap();
        let mut mpc = Mpc::new(problem(Storage::PolicyOnly), MpcSettings::new(m_p, 1)).unwrap();
        let mut out = lifedrive_mpc::ClosedLoop::new();
        let mut best = (Duration::MAX, Duration::MAX);
        group.bench_with_input(BenchmarkId::from_parameter(m_p), &m_p, |b, &m_p| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for i in 0..iters {
                    // Alternate the order so that neither run always follows the other.
                    let mut run_bare = |best: &mut Duration| {
                        let t = Instant::now();
                        black_box(bare_loop(&mut solver, black_box(&inputs), m_p));
                        *best = (*best).min(t.elapsed());
                    };
                    if i % 2 == 0 {
                        run_bare(&mut best.0);
                    }
                    let t = Instant::now();
                    mpc.run(&Gearbox, black_box(&inputs), &X0, &mut PerfectPreview)
                        .execute_into(&mut out)
                        .unwrap();
                    black_box(out.total_cost());
                    let wrapped = t.elapsed();
                    best.1 = best.1.min(wrapped);
                    total += wrapped;
                    if i % 2 == 1 {
                        run_bare(&mut best.0);
                    }
                }
                total
            })
        });
        let (bare, wrapped) = (best.0.as_secs_f64(), best.1.as_secs_f64());
        // Stages solved per run: the horizon shrinks over the last m_p - 1 steps.
        let stages: usize = (0..STEPS).map(|j| m_p.min(STEPS - j)).sum();
        eprintln!(
            "mpc_overhead/{m_p}: fastest bare loop {:.3} ms, fastest wrapper run {:.3} ms \
             ({:.2} ms per step, {:.1} us per solved stage), overhead {:+.2} %",
            bare * 1e3,
            wrapped * 1e3,
            wrapped * 1e3 / STEPS as f64,
            wrapped * 1e6 / stages as f64,
            100.0 * (wrapped / bare - 1.0)
        );
    }
    group.finish();
}

/// The predictors of `mpc_step`, fitted on a longer series of the same kind as the inputs.
fn step_predictors() -> Vec<(&'static str, Box<dyn Predictor<f64>>)> {
    let train: Vec<f64> = (0..2000)
        .map(|k| 40.0 + 30.0 * (k as f64 * 0.31).sin() + 10.0 * (k as f64 * 1.1).cos())
        .collect();
    let markov = MarkovChain::fit(
        Classes::new(0.0, 80.0, 16),
        Classes::new(-20.0, 20.0, 10),
        MarkovPath::Expected,
        Bounds::default(),
        &[&train],
    )
    .unwrap();
    let arx = Arx::fit(ArxSignal::Level, 3, Bounds::default(), &[&train]).unwrap();
    vec![
        ("exp-decay", Box::new(DecayingRequest::paper(Scalar))),
        ("markov", Box::new(ChannelPredictor::new(markov, Scalar))),
        ("arx", Box::new(ChannelPredictor::new(arx, Scalar))),
    ]
}

/// One controller step at a time (the plant stepped by hand between them), cycling through the
/// inputs; prints the median and 99th percentile of the per-step latency.
fn mpc_step(c: &mut Criterion) {
    let inputs = inputs();
    let mut group = c.benchmark_group("mpc_step");
    for (name, mut predictor) in step_predictors() {
        for m_p in [5, 9, 15] {
            let mut mpc = Mpc::new(problem(Storage::PolicyOnly), MpcSettings::new(m_p, 1)).unwrap();
            mpc.start(None).unwrap();
            let mut x = X0;
            let mut xn = [0.0; 2];
            let mut data = Loss::default();
            let mut j = 0usize;
            let mut latencies: Vec<f64> = Vec::with_capacity(1 << 16);
            let id = BenchmarkId::new(name, m_p);
            group.bench_function(id, |b| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        let w = inputs[j % STEPS];
                        let t = Instant::now();
                        let d = mpc.step(&Gearbox, &x, &w, predictor.as_mut()).unwrap();
                        let elapsed = t.elapsed();
                        let u = d.controls().unwrap();
                        Gearbox.prepare(j, u, &w, &mut data);
                        Gearbox.step(j, &x, u, &w, &data, &mut xn).unwrap();
                        x = xn;
                        j += 1;
                        total += elapsed;
                        if latencies.len() < latencies.capacity() {
                            latencies.push(elapsed.as_secs_f64());
                        }
                    }
                    total
                })
            });
            latencies.sort_unstable_by(f64::total_cmp);
            let n = latencies.len();
            if n > 0 {
                let rank = |q: usize| latencies[((q * n).div_ceil(100)).clamp(1, n) - 1];
                eprintln!(
                    "mpc_step/{name}/{m_p}: {n} steps, median {:.1} us, p99 {:.1} us, max {:.1} us",
                    rank(50) * 1e6,
                    rank(99) * 1e6,
                    latencies[n - 1] * 1e6
                );
            }
        }
    }
    group.finish();
}

criterion_group!(
    benches,
    mpc_horizon,
    mpc_preview,
    bare_dp,
    mpc_overhead,
    mpc_step
);
criterion_main!(benches);
