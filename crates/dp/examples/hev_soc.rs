//! Fuel-optimal energy management of a small parallel hybrid car: the battery state of charge
//! (continuous) and the engine on/off state (categorical, with a start cost) over a synthetic
//! drive cycle, charge-sustaining through the level-set final constraint.
//!
//! Shows the engine outside lifedrive's own powertrain: the (stage, control) split, per-stage
//! control bounds, a categorical state with switching cost, named signals, and a comparison of
//! final-constraint methods. Run with
//! `cargo run --release -p lifedrive-dp-examples --example hev_soc`.

use std::error::Error;

use lifedrive_dp::{
    Axis, FinalConstraint, ForwardMode, Infeasibility, InfiniteCorners, Model, NoTerminalCost,
    Problem, Settings, Solver, TargetBox, Trajectory,
};

const DT_S: f64 = 1.0;
const MASS_KG: f64 = 1500.0;
const ENGINE_MAX_W: f64 = 60e3;
const MOTOR_MAX_W: f64 = 25e3;
const CAPACITY_AH: f64 = 6.5;
const RESISTANCE_OHM: f64 = 0.12;
/// Fuel lower heating value over a constant 33 % engine efficiency, in g per J of shaft work.
const FUEL_G_PER_J: f64 = 1.0 / (0.33 * 42.6e3);
const IDLE_FUEL_G_S: f64 = 0.15;
const START_FUEL_G: f64 = 1.0;

/// One stage of the drive cycle: the power the wheels ask for.
#[derive(Debug, Clone, Copy)]
struct Demand {
    wheel_power_w: f64,
}

/// What depends only on (stage, control): engine fuel and the electrical power at the battery.
#[derive(Debug, Default, Clone, Copy)]
struct Split {
    fuel_g: f64,
    battery_power_w: f64,
    brake_power_w: f64,
    engine_power_w: f64,
}

struct Hybrid;

impl Hybrid {
    /// Open-circuit voltage, rising with the state of charge.
    fn ocv_v(soc: f64) -> f64 {
        320.0 + 60.0 * soc
    }
}

impl Model for Hybrid {
    type Input = Demand;
    type StageData = Split;

    fn prepare(&self, _k: usize, u: &[f64], w: &Demand, d: &mut Split) -> bool {
        let (engine_w, on) = (u[0], u[1] == 1.0);
        if !on && engine_w > 0.0 {
            return false;
        }
        // The motor covers the rest (motoring positive), within its rating; braking beyond
        // its regenerative limit goes to the friction brake.
        let motor_w = w.wheel_power_w - engine_w;
        if motor_w > MOTOR_MAX_W {
            return false;
        }
        let regen_w = motor_w.max(-MOTOR_MAX_W);
        d.brake_power_w = regen_w - motor_w;
        // 90 % motor/inverter efficiency both ways.
        d.battery_power_w = if regen_w >= 0.0 {
            regen_w / 0.9
        } else {
            regen_w * 0.9
        };
        d.engine_power_w = engine_w;
        d.fuel_g = if on {
            (IDLE_FUEL_G_S + engine_w * FUEL_G_PER_J) * DT_S
        } else {
            0.0
        };
        true
    }

    fn step(
        &self,
        _k: usize,
        x: &[f64],
        u: &[f64],
        _w: &Demand,
        d: &Split,
        xn: &mut [f64],
    ) -> Option<f64> {
        let (soc, was_on, on) = (x[0], x[1], u[1]);
        // Battery current from P = (Voc - R I) I: the state-dependent part of the model.
        let voc = Self::ocv_v(soc);
        let disc = voc * voc - 4.0 * RESISTANCE_OHM * d.battery_power_w;
        if disc < 0.0 {
            return None;
        }
        let current_a = (voc - disc.sqrt()) / (2.0 * RESISTANCE_OHM);
        xn[0] = soc - current_a * DT_S / (CAPACITY_AH * 3600.0);
        xn[1] = on;
        let start = if on == 1.0 && was_on == 0.0 {
            START_FUEL_G
        } else {
            0.0
        };
        Some(d.fuel_g + start)
    }

    fn control_bounds(&self, _k: usize, w: &Demand, lo: &mut [f64], hi: &mut [f64]) {
        // The engine never needs more than the demand plus what the battery can absorb.
        lo[0] = 0.0;
        hi[0] = (w.wheel_power_w.max(0.0) + MOTOR_MAX_W).min(ENGINE_MAX_W);
    }

    fn signal_names(&self) -> &[&str] {
        &[
            "fuel_g",
            "engine_power_w",
            "battery_power_w",
            "brake_power_w",
        ]
    }

    fn record(&self, _k: usize, _x: &[f64], _u: &[f64], _w: &Demand, d: &Split, s: &mut [f64]) {
        s.copy_from_slice(&[
            d.fuel_g,
            d.engine_power_w,
            d.battery_power_w,
            d.brake_power_w,
        ]);
    }
}

/// A synthetic urban-plus-road cycle: repeated accelerate, cruise, brake, stand.
fn cycle() -> Vec<Demand> {
    let mut speeds = Vec::new();
    for (v_top, accel_s, cruise_s) in [
        (14.0, 10, 30),
        (22.0, 15, 60),
        (9.0, 6, 20),
        (30.0, 20, 90),
        (14.0, 10, 30),
    ] {
        for i in 0..accel_s {
            speeds.push(v_top * f64::from(i + 1) / f64::from(accel_s));
        }
        speeds.extend(std::iter::repeat_n(v_top, cruise_s));
        for i in 0..accel_s {
            speeds.push(v_top * f64::from(accel_s - i - 1) / f64::from(accel_s));
        }
        speeds.extend(std::iter::repeat_n(0.0, 10));
    }
    let mut prev = 0.0;
    speeds
        .iter()
        .map(|&v| {
            let a = (v - prev) / DT_S;
            prev = v;
            let mean = v - 0.5 * a * DT_S;
            let force = MASS_KG * a + 0.5 * 1.2 * 0.65 * mean * mean + MASS_KG * 9.81 * 0.01;
            Demand {
                wheel_power_w: if mean > 0.0 { force * mean } else { 0.0 },
            }
        })
        .collect()
}

fn problem(constraint: FinalConstraint, settings: Settings) -> Result<Problem, Box<dyn Error>> {
    Ok(Problem::new(
        vec![
            Axis::uniform("soc", 0.4, 0.8, 81)?,
            Axis::categorical("engine_on", vec![0.0, 1.0])?,
        ],
        vec![
            Axis::uniform("engine_power_w", 0.0, ENGINE_MAX_W, 41)?,
            Axis::categorical("engine_cmd", vec![0.0, 1.0])?,
        ],
    )?
    .with_final_constraint(constraint)?
    .with_settings(settings)?)
}

fn summary(name: &str, t: &Trajectory) {
    // `+ 0.0` turns the empty sum's -0 into 0 for printing.
    let fuel: f64 = t.signal("fuel_g").unwrap_or_default().iter().sum::<f64>() + 0.0;
    let on = t.state_series("engine_on").unwrap_or_default();
    let starts = on.windows(2).filter(|w| w[0] == 0.0 && w[1] == 1.0).count();
    let soc = t.state_series("soc").unwrap_or_default();
    let brake_j: f64 = t
        .signal("brake_power_w")
        .unwrap_or_default()
        .iter()
        .sum::<f64>()
        * DT_S
        + 0.0;
    println!(
        "{name:<28} {:?}: cost {:8.2} g, fuel {fuel:8.2} g, {starts:3} starts, SOC {:.4} -> {:.4}, friction braking {:.0} kJ",
        t.status(),
        t.total_cost(),
        soc.first().copied().unwrap_or(f64::NAN),
        soc.last().copied().unwrap_or(f64::NAN),
        brake_j / 1e3,
    );
}

fn main() -> Result<(), Box<dyn Error>> {
    let inputs = cycle();
    let n = inputs.len();
    let wheel_kj: f64 = inputs.iter().map(|d| d.wheel_power_w.max(0.0)).sum::<f64>() * DT_S / 1e3;
    println!("cycle: {n} s, positive wheel energy {wheel_kj:.0} kJ");
    let x0 = [0.6, 0.0];
    let sustain = TargetBox::new(vec![0.6, f64::NEG_INFINITY], vec![0.8, f64::INFINITY]);
    // What to expect (see the crate docs, "Infeasibility and interpolation"):
    // - the level set with renormalised interpolation sustains the charge at the lowest fuel;
    // - DPM's finite penalty also gets there, a little dearer (its blend pushes the final charge
    //   up, away from the target's edge);
    // - a hard target with renormalised interpolation loses the target: the optimism of
    //   renormalising leaks through the target's edge one cell per stage, so the forward pass
    //   runs into the real constraint late and gets stuck;
    // - the strict rule (the default) erodes the reachable set at the state-of-charge bounds by a
    //   cell per stage, because the charge moves less than a cell per second: nothing is feasible.
    let renormalise = Settings {
        infinite_corners: InfiniteCorners::Renormalise,
        ..Settings::default()
    };
    let cases = [
        (
            "level set, renormalised",
            FinalConstraint::LevelSet(sustain.clone()),
            renormalise.clone(),
        ),
        (
            "hard target, renormalised",
            FinalConstraint::Hard(sustain.clone()),
            renormalise.clone(),
        ),
        (
            "hard target, penalty 1e4",
            FinalConstraint::Hard(sustain.clone()),
            Settings {
                infeasibility: Infeasibility::Finite { penalty: 1e4 },
                ..Settings::default()
            },
        ),
        (
            "level set, strict",
            FinalConstraint::LevelSet(sustain.clone()),
            Settings::default(),
        ),
        (
            "unconstrained, renormalised",
            FinalConstraint::None,
            renormalise,
        ),
    ];
    for (name, constraint, settings) in cases {
        let mut solver = Solver::<Hybrid>::new(problem(constraint, settings)?, n)?;
        let start = std::time::Instant::now();
        let mut sol = solver.solve(&Hybrid, &inputs, &NoTerminalCost)?;
        let solve_ms = start.elapsed().as_secs_f64() * 1e3;
        let evaluations = sol.report().evaluations;
        let renormalised = sol.report().renormalised;
        let t = sol.simulate(&x0, ForwardMode::ValueBased)?;
        summary(name, &t);
        println!(
            "{:<28} backward pass {solve_ms:.1} ms, {evaluations} evaluations, {renormalised} renormalised",
            ""
        );
    }
    Ok(())
}
