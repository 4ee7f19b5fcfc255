//! DPM's HEV example (`hev.m` on JN1015: 61 SOC nodes × 21 splits × 661 stages), one solve
//! per final-constraint method on one thread: issue 12's "under 10 ms per solve, every method"
//! and the DPM preset against the default.

use std::hint::black_box;

#[path = "../examples/dpm_hev/model.rs"]
#[allow(dead_code, unreachable_pub)]
mod model;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use lifedrive_dp::{
    BoundaryLine, FinalConstraint, LineGrid, LineMethod, NoTerminalCost, Settings, Solver,
};
use model::{Hev, jn1015, problem, target};

fn bench_methods(c: &mut Criterion) {
    let cycle = jn1015();
    let moving_reach = BoundaryLine {
        lines: LineMethod::Reachability {
            tolerance: 1e-8,
            max_iterations: 40,
        },
        ..BoundaryLine::dpm(target())
    };
    let fixed = BoundaryLine {
        grid: LineGrid::Fixed,
        ..BoundaryLine::dpm(target())
    };
    let cases = [
        (
            "level_set",
            FinalConstraint::LevelSet(target()),
            Settings::default(),
        ),
        (
            "dpm_level_set",
            FinalConstraint::LevelSet(target()),
            Settings::dpm(1000.0),
        ),
        (
            "dpm_basic",
            FinalConstraint::Hard(target()),
            Settings::dpm(1000.0),
        ),
        (
            "dpm_boundary_line_moving",
            FinalConstraint::BoundaryLine(BoundaryLine::dpm(target())),
            Settings::dpm(1000.0),
        ),
        (
            "dpm_boundary_line_fixed",
            FinalConstraint::BoundaryLine(fixed.clone()),
            Settings::dpm(1000.0),
        ),
        (
            "boundary_line_reachability_moving",
            FinalConstraint::BoundaryLine(moving_reach),
            Settings::default(),
        ),
        (
            "boundary_line_fixed",
            FinalConstraint::BoundaryLine(fixed),
            Settings::default(),
        ),
    ];
    let mut g = c.benchmark_group("dpm_hev_61x21x661");
    g.sample_size(30);
    for (name, constraint, settings) in cases {
        let p = problem(61, 21)
            .unwrap()
            .with_final_constraint(constraint)
            .unwrap()
            .with_settings(Settings {
                threads: Some(1),
                ..settings
            })
            .unwrap();
        let mut solver = Solver::<Hev>::new(p, cycle.len()).unwrap();
        g.bench_function(BenchmarkId::from_parameter(name), |b| {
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
