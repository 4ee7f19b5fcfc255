//! A plant loop that owns the clock and the plant, with the Speed4E MPC controller inside: it
//! reads a cycle, and at every sample asks the controller for a command from what it measured
//! over the step (speed, acceleration, grade), applies the EM1 torque and ST2 position to its
//! own evaluation of the powertrain (operating point, battery power, gear-flank damage) and
//! prints energy and life at the end, beside [`Ems::mpc`]'s replay of the same cycle.
//!
//! `cargo run --release -p lifedrive-ems --example plant_loop [-- cycle.csv [m_p]]`

use lifedrive_ems::{Ems, EmsSettings, MpcOptions, Speed4eController, Weights, paper_beta};
use lifedrive_powertrain::DriveCycle;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .unwrap_or_else(|| format!("{root}/cycles/wltc_class3b.csv"));
    let m_p: usize = args.next().map_or(Ok(9), |s| s.parse())?;
    let cycle = DriveCycle::from_csv_file(&path)?;
    let ems = Ems::from_dir(format!("{root}/maps/speed4e"), EmsSettings::default())?;
    let weights = Weights::beta(paper_beta(14)?);
    let options = MpcOptions::new(m_p, 1);

    // The controller is built once; the loop below is the plant's, not the controller's.
    let mut controller = Speed4eController::new(&ems, &weights, &options, cycle.step_s())?;
    controller.start(None)?;
    let powertrain = ems.powertrain();
    let vehicle = powertrain.vehicle();
    let (sun, pinion) = (ems.sun().pitting_step(), ems.pinion().pitting_step());
    let (mut battery_j, mut sun_damage, mut pinion_damage) = (0.0, 0.0, 0.0);
    let (mut fallbacks, mut shifts, mut slowest_s) = (0, 0, 0.0_f64);
    let mut gear = controller.gear();
    for k in 0..cycle.step_count() {
        // What the plant measured over this step; the controller sees nothing else.
        let Some(measured) = cycle.step(k) else {
            break;
        };
        let command = controller.step(&measured)?;
        fallbacks += usize::from(command.fallback().is_some());
        slowest_s = slowest_s.max(command.solve_s);
        if command.gear != gear {
            shifts += 1;
            gear = command.gear;
        }
        // The plant: the wheel request of the step, then the command applied to the powertrain.
        let request = vehicle.wheel_request(
            measured.speed_m_s,
            measured.acceleration_m_s2,
            measured.grade,
        )?;
        let point = powertrain
            .operating_point(
                request.speed_rad_s,
                request.torque_nm,
                command.em1_torque_nm,
                command.gear,
            )?
            .map_err(|why| format!("step {k}: the plant refuses the command: {why}"))?;
        let dt = measured.duration_s;
        battery_j += point.battery_power_w() * dt;
        sun_damage += sun.increment(point.em1.torque_nm, point.em1.speed_rad_s, dt);
        pinion_damage += pinion.increment(point.em2.torque_nm, point.em2.speed_rad_s, dt);
    }
    let km = cycle.distance_m() / 1e3;
    let life = |d: f64| if d > 0.0 { km / d } else { f64::INFINITY };
    println!(
        "{}: {:.2} km, {} steps, m_p = {m_p}, beta_14",
        cycle.name(),
        km,
        cycle.step_count()
    );
    println!(
        "plant loop: {:.3} kWh/100 km (shift energy not modelled), {shifts} shifts, \
         {fallbacks} fallbacks, slowest step {:.2} ms",
        battery_j / 3.6e6 / km * 100.0,
        slowest_s * 1e3
    );
    println!(
        "            flank life (both flanks counted): sun {:.4e} km, pinion {:.4e} km",
        life(sun_damage),
        life(pinion_damage)
    );
    let replay = ems.mpc(&ems.stage_tables(&cycle)?, &weights, &options)?;
    println!(
        "Ems::mpc:   {:.3} kWh/100 km (shift energy included), service life {:.4e} km ({})",
        replay.energy_kwh_per_100km, replay.service_life_km, replay.limiting_part
    );
    Ok(())
}
