//! DPM's HEV example (`hev.m` on JN1015: 61 SOC nodes × 21 splits × 661 stages), one solve
//! per final-constraint method on one thread: issue 12's "under 10 ms per solve, every method"
//! and the DPM preset against the default.

use std::hint::black_box;

#[path = "../examples/dpm_hev/methods.rs"]
#[allow(
    dead_code,
    reason = "the benchmark solves; it neither prints nor simulates"
)]
mod methods;
#[path = "../examples/dpm_hev/model.rs"]
#[allow(dead_code, unreachable_pub)]
mod model;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use lifedrive_dp::{NoTerminalCost, Settings, Solver};
use methods::methods;
use model::{Hev, jn1015, problem};

fn bench_methods(c: &mut Criterion) {
    let cycle = jn1015();
    let mut g = c.benchmark_group("dpm_hev_61x21x661");
    g.sample_size(30);
    for method in methods().into_iter().filter(|m| m.benched) {
        let p = problem(61, 21)
            .unwrap()
            .with_final_constraint(method.constraint)
            .unwrap()
            .with_settings(Settings {
                threads: Some(1),
                ..method.settings
            })
            .unwrap();
        let mut solver = Solver::<Hev>::new(p, cycle.len()).unwrap();
        g.bench_function(BenchmarkId::from_parameter(method.key), |b| {
            b.iter(|| {
                let sol = solver
                    .solve(&Hev, black_box(&cycle), &NoTerminalCost)
                    .unwrap();
                black_box(sol.report().evaluations)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_methods);
criterion_main!(benches);
