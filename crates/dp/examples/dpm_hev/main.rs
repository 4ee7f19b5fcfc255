//! DPM's own HEV example (`hev.m`, `hev_main.m` of DPM v1.1.2) ported to lifedrive-dp: a
//! parallel hybrid on the JN1015 cycle, 61 SOC nodes × 21 torque splits × 661 stages, SOC
//! from 0.55 into [0.55, 0.56], solved with every final-constraint method of the crate.
//!
//! Run with `cargo run --release -p lifedrive-dp-examples --example dpm_hev`.

#[allow(
    dead_code,
    reason = "the keys and the benchmark's marks are for the other users of the list"
)]
mod methods;
mod model;

use std::error::Error;
use std::time::Instant;

use lifedrive_dp::{NoTerminalCost, Settings, Solver};
use methods::methods;
use model::{Hev, SOC0, jn1015, problem};

fn main() -> Result<(), Box<dyn Error>> {
    let cycle = jn1015();
    let n = cycle.len();
    println!("JN1015, {n} stages, 61 SOC nodes x 21 splits, SOC {SOC0} -> [0.55, 0.56]");
    for method in methods() {
        let p = problem(61, 21)?
            .with_final_constraint(method.constraint)?
            .with_settings(Settings {
                threads: Some(1),
                ..method.settings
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
        let t = sol.simulate(&[SOC0], method.forward)?;
        let fuel = t.total_cost();
        println!(
            "{:<56} {:?}: fuel {:.2} g (J_0 {:.2} g), final SOC {:.5}; {solve_ms:.1} ms per solve",
            method.label,
            t.status(),
            fuel * 1e3,
            v0 * 1e3,
            t.final_state().map_or(f64::NAN, |x| x[0]),
        );
    }
    Ok(())
}
