//! DPM's own HEV example (`hev.m`, `hev_main.m` of DPM v1.1.2) ported to lifedrive-dp: a
//! parallel hybrid on the JN1015 cycle, 61 SOC nodes × 21 torque splits × 661 stages, SOC
//! from 0.55 into [0.55, 0.56], solved with every final-constraint method of the crate.
//!
//! Run with `cargo run --release -p lifedrive-dp-examples --example dpm_hev`.

mod model;

use std::error::Error;
use std::time::Instant;

use lifedrive_dp::{
    BoundaryLine, FinalConstraint, ForwardMode, InfiniteCorners, LineGrid, LineMethod,
    NoTerminalCost, Settings, Solver,
};
use model::{Hev, SOC0, jn1015, problem, target};

fn main() -> Result<(), Box<dyn Error>> {
    let cycle = jn1015();
    let n = cycle.len();
    let cases = [
        (
            "level set, ours (U^R), value-based",
            FinalConstraint::LevelSet(target()),
            Settings::default(),
            ForwardMode::ValueBased,
        ),
        (
            "level set, ours, renormalised corners",
            FinalConstraint::LevelSet(target()),
            Settings {
                infinite_corners: InfiniteCorners::Renormalise,
                ..Settings::default()
            },
            ForwardMode::ValueBased,
        ),
        (
            "DPM preset, level set (DPM's variant)",
            FinalConstraint::LevelSet(target()),
            Settings::dpm(1000.0),
            ForwardMode::ValueBased,
        ),
        (
            "DPM preset, basic (MyInf 1000), interpolated map",
            FinalConstraint::Hard(target()),
            Settings::dpm(1000.0),
            ForwardMode::InterpolatedPolicy,
        ),
        (
            "DPM preset, basic, value-based",
            FinalConstraint::Hard(target()),
            Settings::dpm(1000.0),
            ForwardMode::ValueBased,
        ),
        (
            "DPM preset, boundary line (DPM's: inverted, moving grid)",
            FinalConstraint::BoundaryLine(BoundaryLine::dpm(target())),
            Settings::dpm(1000.0),
            ForwardMode::InterpolatedPolicy,
        ),
        (
            "DPM preset, boundary line, fixed grid",
            FinalConstraint::BoundaryLine(BoundaryLine {
                grid: LineGrid::Fixed,
                ..BoundaryLine::dpm(target())
            }),
            Settings::dpm(1000.0),
            ForwardMode::InterpolatedPolicy,
        ),
        (
            "boundary line, reachability, moving grid, true inf",
            FinalConstraint::BoundaryLine(BoundaryLine {
                lines: LineMethod::Reachability {
                    tolerance: 1e-8,
                    max_iterations: 40,
                },
                ..BoundaryLine::dpm(target())
            }),
            Settings::default(),
            ForwardMode::ValueBased,
        ),
        (
            "boundary line, inverted, fixed grid, true inf",
            FinalConstraint::BoundaryLine(BoundaryLine {
                grid: LineGrid::Fixed,
                ..BoundaryLine::dpm(target())
            }),
            Settings::default(),
            ForwardMode::ValueBased,
        ),
        (
            "hard target, true infinity",
            FinalConstraint::Hard(target()),
            Settings::default(),
            ForwardMode::ValueBased,
        ),
    ];
    println!("JN1015, {n} stages, 61 SOC nodes x 21 splits, SOC {SOC0} -> [0.55, 0.56]");
    for (name, constraint, settings, mode) in cases {
        let p = problem(61, 21)?
            .with_final_constraint(constraint)?
            .with_settings(Settings {
                threads: Some(1),
                ..settings
            })?;
        let mut solver = Solver::<Hev>::new(p, n)?;
        let repeats = 20;
        let start = Instant::now();
        for _ in 1..repeats {
            solver.solve(&Hev, &cycle, &NoTerminalCost)?;
        }
        let mut sol = solver.solve(&Hev, &cycle, &NoTerminalCost)?;
        let solve_ms = start.elapsed().as_secs_f64() * 1e3 / f64::from(repeats);
        let v0 = sol.value(0, &[SOC0])?;
        let t = sol.simulate(&[SOC0], mode)?;
        let fuel = t.total_cost();
        println!(
            "{name:<56} {:?}: fuel {:.2} g (J_0 {:.2} g), final SOC {:.5}; {solve_ms:.1} ms per solve",
            t.status(),
            fuel * 1e3,
            v0 * 1e3,
            t.final_state().map_or(f64::NAN, |x| x[0]),
        );
    }
    Ok(())
}
