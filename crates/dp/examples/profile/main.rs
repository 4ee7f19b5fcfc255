//! A fixed workload for instruction counts of the engine's hot loop, without criterion's
//! repetitions: `valgrind --tool=callgrind` runs it once and counts the same instructions on a
//! loaded machine as on a quiet one.
//!
//! ```sh
//! cargo build --release -p lifedrive-dp-examples --example profile
//! valgrind --tool=callgrind target/release/examples/profile two_tank 10 1  # level set, 10 stages
//! valgrind --tool=callgrind target/release/examples/profile hev level_set  # one HEV solve
//! ```
//!
//! `two_tank STAGES THREADS` solves the two-tank benchmark (51² × 21²) with the level set;
//! `hev METHOD` solves DPM's HEV example once with one of the benchmark's methods
//! (`level_set`, `dpm_level_set`, `dpm_basic`, `dpm_boundary_line_moving`,
//! `boundary_line_reachability_moving`) and runs its forward pass.

#[path = "../dpm_hev/model.rs"]
#[allow(dead_code, unreachable_pub)]
mod model;

use std::error::Error;

use lifedrive_dp::benchmarks::TwoTanks;
use lifedrive_dp::{
    BoundaryLine, FinalConstraint, ForwardMode, LineMethod, NoTerminalCost, Settings, Solver,
};
use model::{Hev, SOC0, jn1015, problem, target};

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize| args.get(i).map(String::as_str);
    match arg(0) {
        Some("two_tank") => {
            let stages: usize = arg(1).unwrap_or("10").parse()?;
            let threads: usize = arg(2).unwrap_or("1").parse()?;
            let p = TwoTanks::problem(51, 21)?
                .with_final_constraint(FinalConstraint::LevelSet(TwoTanks::target()))?
                .with_settings(Settings {
                    threads: Some(threads),
                    ..Settings::default()
                })?;
            let mut solver = Solver::new(p, stages)?;
            let inputs = vec![(); stages];
            let model = TwoTanks::default();
            let sol = solver.solve(&model, &inputs, &NoTerminalCost)?;
            println!("{} evaluations", sol.report().evaluations);
        }
        Some("hev") => {
            let (constraint, settings, mode) = match arg(1).unwrap_or("level_set") {
                "level_set" => (
                    FinalConstraint::LevelSet(target()),
                    Settings::default(),
                    ForwardMode::ValueBased,
                ),
                "dpm_level_set" => (
                    FinalConstraint::LevelSet(target()),
                    Settings::dpm(1000.0),
                    ForwardMode::ValueBased,
                ),
                "dpm_basic" => (
                    FinalConstraint::Hard(target()),
                    Settings::dpm(1000.0),
                    ForwardMode::InterpolatedPolicy,
                ),
                "dpm_boundary_line_moving" => (
                    FinalConstraint::BoundaryLine(BoundaryLine::dpm(target())),
                    Settings::dpm(1000.0),
                    ForwardMode::InterpolatedPolicy,
                ),
                "boundary_line_reachability_moving" => (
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
                other => return Err(format!("unknown HEV method {other}").into()),
            };
            let cycle = jn1015();
            let p = problem(61, 21)?
                .with_final_constraint(constraint)?
                .with_settings(Settings {
                    threads: Some(1),
                    ..settings
                })?;
            let mut solver = Solver::<Hev>::new(p, cycle.len())?;
            let mut sol = solver.solve(&Hev, &cycle, &NoTerminalCost)?;
            let t = sol.simulate(&[SOC0], mode)?;
            println!("{:?}, cost {}", t.status(), t.total_cost());
        }
        _ => return Err("usage: profile two_tank [STAGES THREADS] | profile hev [METHOD]".into()),
    }
    Ok(())
}
