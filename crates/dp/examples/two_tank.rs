//! The two-tank benchmark of Elbert, Ebbesen & Guzzella (2013) on its 51 × 51 state and 21 × 21
//! control grid over 200 stages (229 million evaluations per solve): the level-set method
//! against the penalty methods, with the analytic optimum 2 ln 2.
//!
//! Run with `cargo run --release -p lifedrive-dp-examples --example two_tank`.

use std::error::Error;
use std::time::Instant;

use lifedrive_dp::benchmarks::TwoTanks;
use lifedrive_dp::{
    FinalConstraint, ForwardMode, Infeasibility, InfiniteCorners, NoTerminalCost, Settings, Solver,
    TerminalCost,
};

const STAGES: usize = 200;

fn main() -> Result<(), Box<dyn Error>> {
    let model = TwoTanks::default();
    let optimum = TwoTanks::OPTIMUM;
    let target = TwoTanks::target();
    println!("analytic optimum 2 ln 2 = {optimum:.4}");
    // DPM's level set carries the final cost gN = sum_i max(0.5 - x_i, 0) on the grid.
    let gn = |x: &[f64]| (0.5 - x[0]).max(0.0) + (0.5 - x[1]).max(0.0);
    let none = NoTerminalCost;
    let cases: [(
        &str,
        FinalConstraint,
        Settings,
        &dyn TerminalCost,
        ForwardMode,
    ); 7] = [
        (
            "level set (ours)",
            FinalConstraint::LevelSet(target.clone()),
            Settings::default(),
            &none,
            ForwardMode::ValueBased,
        ),
        (
            "DPM preset, level set, gN (DPM: 1.39)",
            FinalConstraint::LevelSet(target.clone()),
            Settings::dpm(2.0),
            &gn,
            ForwardMode::ValueBased,
        ),
        (
            "DPM preset, basic, MyInf 2 (DPM: 1.5708)",
            FinalConstraint::Hard(target.clone()),
            Settings::dpm(2.0),
            &none,
            ForwardMode::InterpolatedPolicy,
        ),
        (
            "hard, finite penalty 1e4, value-based",
            FinalConstraint::Hard(target.clone()),
            Settings {
                infeasibility: Infeasibility::Finite { penalty: 1e4 },
                ..Settings::default()
            },
            &none,
            ForwardMode::ValueBased,
        ),
        (
            "hard, infinite, strict",
            FinalConstraint::Hard(target.clone()),
            Settings::default(),
            &none,
            ForwardMode::ValueBased,
        ),
        (
            "linear penalty 10 per unit",
            FinalConstraint::Penalty {
                target: target.clone(),
                weights: vec![10.0, 10.0],
            },
            Settings::default(),
            &none,
            ForwardMode::ValueBased,
        ),
        (
            "level set, renormalised",
            FinalConstraint::LevelSet(target),
            Settings {
                infinite_corners: InfiniteCorners::Renormalise,
                ..Settings::default()
            },
            &none,
            ForwardMode::ValueBased,
        ),
    ];
    for (name, constraint, settings, terminal, mode) in cases {
        let problem = TwoTanks::problem(51, 21)?
            .with_final_constraint(constraint)?
            .with_settings(settings)?;
        let mut solver = Solver::<TwoTanks>::new(problem, STAGES)?;
        let start = Instant::now();
        let mut sol = solver.solve(&model, &[(); STAGES], terminal)?;
        let seconds = start.elapsed().as_secs_f64();
        let evaluations = sol.report().evaluations;
        let t = sol.simulate(&[0.0, 0.0], mode)?;
        let last = t.final_state().unwrap_or(&[f64::NAN, f64::NAN]);
        // DPM reports the sum of the stage costs (its gN is only a device of the level set).
        let cost = t.stage_costs().iter().fold(0.0, |a, c| a + c);
        println!(
            "{name:<42} {:?}: cost {cost:.4} ({:+.2} %), final state ({:.3}, {:.3}); {:.2} s, {:.0} M evaluations/s",
            t.status(),
            100.0 * (cost - optimum) / optimum,
            last[0],
            last[1],
            seconds,
            evaluations as f64 / seconds / 1e6,
        );
    }
    Ok(())
}
