//! The two-tank benchmark of Elbert, Ebbesen & Guzzella (2013) on its 51 × 51 state and 21 × 21
//! control grid over 200 stages (229 million evaluations per solve): the level-set method
//! against the penalty methods, with the analytic optimum 2 ln 2.
//!
//! Run with `cargo run --release -p lifedrive-dp-examples --example two_tank`.

use std::error::Error;
use std::time::Instant;

#[allow(dead_code, reason = "the keys are for `profile digest`")]
mod cases;

use cases::cases;
use lifedrive_dp::Solver;
use lifedrive_dp::benchmarks::TwoTanks;

const STAGES: usize = 200;

fn main() -> Result<(), Box<dyn Error>> {
    let model = TwoTanks::default();
    let optimum = TwoTanks::OPTIMUM;
    println!("analytic optimum 2 ln 2 = {optimum:.4}");
    for case in cases() {
        let problem = TwoTanks::problem(51, 21)?
            .with_final_constraint(case.constraint.clone())?
            .with_settings(case.settings.clone())?;
        let mut solver = Solver::<TwoTanks>::new(problem, STAGES)?;
        let start = Instant::now();
        let mut sol = solver.solve(&model, &[(); STAGES], case.terminal())?;
        let seconds = start.elapsed().as_secs_f64();
        let evaluations = sol.report().evaluations;
        let t = sol.simulate(&[0.0, 0.0], case.forward)?;
        let last = t.final_state().unwrap_or(&[f64::NAN, f64::NAN]);
        // DPM reports the sum of the stage costs (its gN is only a device of the level set).
        let cost = t.stage_costs().iter().fold(0.0, |a, c| a + c);
        println!(
            "{:<42} {:?}: cost {cost:.4} ({:+.2} %), final state ({:.3}, {:.3}); {:.2} s, {:.0} M evaluations/s",
            case.label,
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
