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
//! `hev METHOD [REPEATS]` solves DPM's HEV example once (or `REPEATS` times, for CPU times of
//! many solves) with one of its methods (a key of `dpm_hev/methods.rs`: `level_set`,
//! `dpm_level_set`, `dpm_basic`, `dpm_boundary_line_moving`,
//! `boundary_line_reachability_moving`, ...) and runs its forward pass.
//!
//! `digest` solves both problems with every method of their lists (`two_tank/cases.rs`,
//! `dpm_hev/methods.rs`) and prints, per method, a
//! hash of the bits of every stored table (values, levels, policy) and of the simulated
//! trajectory: two builds of the engine that print the same lines give the same results, bit
//! for bit.

#[path = "../two_tank/cases.rs"]
#[allow(dead_code, reason = "the labels are the two_tank example's")]
mod cases;
#[path = "../dpm_hev/methods.rs"]
#[allow(dead_code, reason = "the labels are the dpm_hev example's")]
mod methods;
#[path = "../dpm_hev/model.rs"]
#[allow(dead_code, unreachable_pub)]
mod model;

use std::error::Error;

use cases::cases;
use lifedrive_dp::benchmarks::TwoTanks;
use lifedrive_dp::{
    FinalConstraint, ForwardMode, Model, NoTerminalCost, Problem, Settings, Solution, Solver,
    TerminalCost,
};
use methods::methods;
use model::{Hev, SOC0, jn1015, problem};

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
            let key = arg(1).unwrap_or("level_set");
            let method = methods()
                .into_iter()
                .find(|m| m.key == key)
                .ok_or_else(|| format!("unknown HEV method {key}"))?;
            let cycle = jn1015();
            let p = problem(61, 21)?
                .with_final_constraint(method.constraint)?
                .with_settings(Settings {
                    threads: Some(1),
                    ..method.settings
                })?;
            let repeats: usize = arg(2).unwrap_or("1").parse()?;
            let mut solver = Solver::<Hev>::new(p, cycle.len())?;
            for _ in 1..repeats {
                let mut sol = solver.solve(&Hev, &cycle, &NoTerminalCost)?;
                sol.simulate(&[SOC0], method.forward)?;
            }
            let mut sol = solver.solve(&Hev, &cycle, &NoTerminalCost)?;
            let t = sol.simulate(&[SOC0], method.forward)?;
            println!("{:?}, cost {}", t.status(), t.total_cost());
        }
        Some("digest") => digest()?,
        _ => {
            return Err(
                "usage: profile two_tank [STAGES THREADS] | profile hev [METHOD [REPEATS]] | profile digest"
                    .into(),
            );
        }
    }
    Ok(())
}

/// FNV-1a over 64-bit words.
struct Fnv(u64);

impl Fnv {
    fn add(&mut self, word: u64) {
        for byte in word.to_le_bytes() {
            self.0 = (self.0 ^ u64::from(byte)).wrapping_mul(0x100_0000_01b3);
        }
    }

    fn floats(&mut self, xs: &[f64]) {
        for x in xs {
            self.add(x.to_bits());
        }
    }
}

/// Every stored table of `sol` and its simulation from `x0`, hashed.
fn hash_solution<M: Model>(
    sol: &mut Solution<'_, M>,
    x0: &[f64],
    mode: ForwardMode,
) -> Result<(u64, f64), Box<dyn Error>> {
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    for k in 0..=sol.horizon() {
        if let Ok(v) = sol.values(k) {
            h.floats(v);
            let n = v.len();
            for node in 0..n {
                if let Ok(p) = sol.policy(k, node) {
                    h.add(p.map_or(u64::MAX, |p| p as u64));
                }
            }
        }
        if let Ok(l) = sol.levels(k) {
            h.floats(l);
        }
    }
    h.add(sol.report().renormalised);
    let t = sol.simulate(x0, mode)?;
    for k in 0..=t.stages() {
        h.floats(t.state(k).unwrap_or_default());
        h.floats(t.control(k).unwrap_or_default());
    }
    h.floats(t.stage_costs());
    h.add(t.total_cost().to_bits());
    h.add(t.final_level().to_bits());
    Ok((h.0, t.total_cost()))
}

/// Solves one case and prints its hash.
#[allow(clippy::too_many_arguments)]
fn digest_case<M: Model>(
    name: &str,
    problem: Problem,
    constraint: FinalConstraint,
    settings: Settings,
    model: &M,
    inputs: &[M::Input],
    terminal: &dyn TerminalCost,
    x0: &[f64],
    mode: ForwardMode,
) -> Result<(), Box<dyn Error>> {
    let p = problem
        .with_final_constraint(constraint)?
        .with_settings(Settings {
            threads: Some(1),
            ..settings
        })?;
    let mut solver = Solver::<M>::new(p, inputs.len())?;
    let mut sol = solver.solve(model, inputs, terminal)?;
    let (hash, cost) = hash_solution(&mut sol, x0, mode)?;
    println!("{name:<40} {hash:016x} cost {cost:?}");
    Ok(())
}

/// Every method on the two-tank benchmark and on DPM's HEV example.
fn digest() -> Result<(), Box<dyn Error>> {
    let inputs = [(); 200];
    for case in cases() {
        digest_case(
            &format!("two_tank {}", case.key),
            TwoTanks::problem(51, 21)?,
            case.constraint.clone(),
            case.settings.clone(),
            &TwoTanks::default(),
            &inputs,
            case.terminal(),
            &[0.0, 0.0],
            case.forward,
        )?;
    }
    let cycle = jn1015();
    for method in methods() {
        digest_case(
            &format!("hev {}", method.key),
            problem(61, 21)?,
            method.constraint,
            method.settings,
            &Hev,
            &cycle,
            &NoTerminalCost,
            &[SOC0],
            method.forward,
        )?;
    }
    Ok(())
}
