//! Benchmarks of the strategies on WLTC class 3b (release, one core): stage tables, DP with
//! and without them, the 20-beta sweep on shared tables, tables and sweep on 1 and 2 threads,
//! and MPC by prediction horizon.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use lifedrive_ems::{DpSweep, Ems, EmsSettings, MpcOptions, Weights, paper_beta, paper_betas};
use lifedrive_powertrain::DriveCycle;

fn setup() -> (Ems, DriveCycle) {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let ems = Ems::from_dir(format!("{root}/maps/speed4e"), EmsSettings::default()).unwrap();
    let cycle = DriveCycle::from_csv_file(format!("{root}/cycles/wltc_class3b.csv")).unwrap();
    (ems, cycle)
}

fn bench(c: &mut Criterion) {
    let (ems, cycle) = setup();
    let tables = ems.stage_tables(&cycle).unwrap();
    let weights = Weights::beta(paper_beta(1).unwrap());

    let mut g = c.benchmark_group("wltc");
    g.sample_size(20);
    g.bench_function(BenchmarkId::new("tables", "default"), |b| {
        b.iter(|| black_box(ems.stage_tables(black_box(&cycle)).unwrap()))
    });
    g.bench_function(BenchmarkId::new("dp_with_tables", "beta_1"), |b| {
        b.iter(|| {
            let t = ems.stage_tables(black_box(&cycle)).unwrap();
            black_box(ems.dp(&t, &weights).unwrap())
        })
    });
    g.bench_function(BenchmarkId::new("dp_controls", "beta_1"), |b| {
        let mut sweep = DpSweep::new(&tables).unwrap();
        b.iter(|| black_box(sweep.controls(black_box(&weights)).unwrap()))
    });
    g.bench_function(BenchmarkId::new("beta_sweep", 20), |b| {
        b.iter(|| {
            black_box(
                ems.dp_sweep(&tables, black_box(&paper_betas()), &Weights::default())
                    .unwrap(),
            )
        })
    });
    g.finish();

    // What the threads buy where the work is independent (docs/benchmarks.md, "Threads"):
    // the stages of the tables and the weights of a sweep, on 1 and 2 threads.
    let mut g = c.benchmark_group("wltc_threads");
    g.sample_size(20);
    for threads in [1, 2] {
        let e = ems
            .with_settings(EmsSettings {
                threads: Some(threads),
                ..EmsSettings::default()
            })
            .unwrap();
        g.bench_with_input(BenchmarkId::new("tables", threads), &e, |b, e| {
            b.iter(|| black_box(e.stage_tables(black_box(&cycle)).unwrap()))
        });
        g.bench_with_input(BenchmarkId::new("beta_sweep_20", threads), &e, |b, e| {
            b.iter(|| {
                black_box(
                    e.dp_sweep(&tables, black_box(&paper_betas()), &Weights::default())
                        .unwrap(),
                )
            })
        });
    }
    g.finish();

    let mut g = c.benchmark_group("mpc_wltc");
    g.sample_size(10);
    let weights = Weights::beta(paper_beta(14).unwrap());
    for m_p in [5, 9, 15] {
        g.bench_with_input(BenchmarkId::from_parameter(m_p), &m_p, |b, &m_p| {
            b.iter(|| {
                black_box(
                    ems.mpc(&tables, &weights, &MpcOptions::new(m_p, 1))
                        .unwrap(),
                )
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
