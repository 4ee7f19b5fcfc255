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
//! many solves) with one of the benchmark's methods
//! (`level_set`, `dpm_level_set`, `dpm_basic`, `dpm_boundary_line_moving`,
//! `boundary_line_reachability_moving`) and runs its forward pass.
//!
//! `digest` solves both problems with every final-constraint method and prints, per method, a
//! hash of the bits of every stored table (values, levels, policy) and of the simulated
//! trajectory: two builds of the engine that print the same lines give the same results, bit
//! for bit.

#[path = "../dpm_hev/model.rs"]
#[allow(dead_code, unreachable_pub)]
mod model;

use std::error::Error;

use lifedrive_dp::benchmarks::TwoTanks;
use lifedrive_dp::{
    BoundaryLine, FinalConstraint, ForwardMode, Infeasibility, InfiniteCorners, LineGrid,
    LineMethod, Model, NoTerminalCost, Problem, Settings, Solution, Solver, TerminalCost,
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
            let repeats: usize = arg(2).unwrap_or("1").parse()?;
            let mut solver = Solver::<Hev>::new(p, cycle.len())?;
            for _ in 1..repeats {
                let mut sol = solver.solve(&Hev, &cycle, &NoTerminalCost)?;
                sol.simulate(&[SOC0], mode)?;
            }
            let mut sol = solver.solve(&Hev, &cycle, &NoTerminalCost)?;
            let t = sol.simulate(&[SOC0], mode)?;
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
    let tt = TwoTanks::default();
    let tt_target = TwoTanks::target();
    let gn = |x: &[f64]| (0.5 - x[0]).max(0.0) + (0.5 - x[1]).max(0.0);
    let none = NoTerminalCost;
    let renormalise = Settings {
        infinite_corners: InfiniteCorners::Renormalise,
        ..Settings::default()
    };
    let finite = Settings {
        infeasibility: Infeasibility::Finite { penalty: 1e4 },
        ..Settings::default()
    };
    let inputs = [(); 200];
    let (vb, ip) = (ForwardMode::ValueBased, ForwardMode::InterpolatedPolicy);
    let tt_cases: [(
        &str,
        FinalConstraint,
        Settings,
        &dyn TerminalCost,
        ForwardMode,
    ); 7] = [
        (
            "two_tank level set",
            FinalConstraint::LevelSet(tt_target.clone()),
            Settings::default(),
            &none,
            vb,
        ),
        (
            "two_tank level set, renormalised",
            FinalConstraint::LevelSet(tt_target.clone()),
            renormalise.clone(),
            &none,
            vb,
        ),
        (
            "two_tank DPM level set, gN",
            FinalConstraint::LevelSet(tt_target.clone()),
            Settings::dpm(2.0),
            &gn,
            vb,
        ),
        (
            "two_tank DPM basic",
            FinalConstraint::Hard(tt_target.clone()),
            Settings::dpm(2.0),
            &none,
            ip,
        ),
        (
            "two_tank hard, finite 1e4",
            FinalConstraint::Hard(tt_target.clone()),
            finite,
            &none,
            vb,
        ),
        (
            "two_tank hard, renormalised",
            FinalConstraint::Hard(tt_target.clone()),
            renormalise.clone(),
            &none,
            vb,
        ),
        (
            "two_tank penalty 10",
            FinalConstraint::Penalty {
                target: tt_target.clone(),
                weights: vec![10.0, 10.0],
            },
            Settings::default(),
            &none,
            ForwardMode::PolicyBased,
        ),
    ];
    for (name, constraint, settings, terminal, mode) in tt_cases {
        let p = TwoTanks::problem(51, 21)?;
        digest_case(
            name,
            p,
            constraint,
            settings,
            &tt,
            &inputs,
            terminal,
            &[0.0, 0.0],
            mode,
        )?;
    }
    let cycle = jn1015();
    let reach = LineMethod::Reachability {
        tolerance: 1e-8,
        max_iterations: 40,
    };
    let fixed = BoundaryLine {
        grid: LineGrid::Fixed,
        ..BoundaryLine::dpm(target())
    };
    let hev_cases = [
        (
            "hev level set",
            FinalConstraint::LevelSet(target()),
            Settings::default(),
            vb,
        ),
        (
            "hev level set, renormalised",
            FinalConstraint::LevelSet(target()),
            renormalise,
            vb,
        ),
        (
            "hev DPM level set",
            FinalConstraint::LevelSet(target()),
            Settings::dpm(1000.0),
            vb,
        ),
        (
            "hev DPM basic",
            FinalConstraint::Hard(target()),
            Settings::dpm(1000.0),
            ip,
        ),
        (
            "hev DPM basic, value-based",
            FinalConstraint::Hard(target()),
            Settings::dpm(1000.0),
            vb,
        ),
        (
            "hev DPM boundary line moving",
            FinalConstraint::BoundaryLine(BoundaryLine::dpm(target())),
            Settings::dpm(1000.0),
            ip,
        ),
        (
            "hev DPM boundary line fixed",
            FinalConstraint::BoundaryLine(fixed.clone()),
            Settings::dpm(1000.0),
            ip,
        ),
        (
            "hev boundary line reachability moving",
            FinalConstraint::BoundaryLine(BoundaryLine {
                lines: reach,
                ..BoundaryLine::dpm(target())
            }),
            Settings::default(),
            vb,
        ),
        (
            "hev boundary line fixed",
            FinalConstraint::BoundaryLine(fixed),
            Settings::default(),
            vb,
        ),
        (
            "hev hard, true infinity",
            FinalConstraint::Hard(target()),
            Settings::default(),
            vb,
        ),
    ];
    for (name, constraint, settings, mode) in hev_cases {
        let p = problem(61, 21)?;
        digest_case(
            name,
            p,
            constraint,
            settings,
            &Hev,
            &cycle,
            &NoTerminalCost,
            &[SOC0],
            mode,
        )?;
    }
    Ok(())
}
