//! The Speed4E model built from the committed maps in `maps/speed4e`: the
//! energy balance on real maps and the drivability of the standard cycles.

mod common;

use std::sync::OnceLock;

use lifedrive_powertrain::{DriveCycle, Speed4e, St2Gear};
use proptest::prelude::*;

fn model() -> &'static Speed4e {
    static MODEL: OnceLock<Speed4e> = OnceLock::new();
    MODEL.get_or_init(|| Speed4e::from_dir(common::root().join("maps/speed4e")).unwrap())
}

#[test]
fn the_committed_maps_fit_table_1() {
    let m = model();
    let rpm = common::RPM;
    assert!((m.em1().max_speed_rad_s() - 30000.0 * rpm).abs() < 1e-6);
    assert!((m.em2().max_speed_rad_s() - 50000.0 * rpm).abs() < 1e-6);
    assert_eq!(m.st1().gears()[0].ratio(), 26.4);
    assert_eq!(m.st2_ratio(St2Gear::First), Some(36.0));
    assert_eq!(m.st2_ratio(St2Gear::Second), Some(20.0));
    // EM1's limit is above WLTC's top speed: 30000 rpm / 26.4 at r = 0.317 m.
    let top_kmh = m.max_wheel_speed_rad_s() * m.vehicle().wheel_radius_m * 3.6;
    assert!(top_kmh > 131.3 && top_kmh < 140.0, "{top_kmh}");
}

#[test]
fn every_step_of_the_standard_cycles_has_a_feasible_control() {
    let m = model();
    for name in ["wltc_class3b", "nedc", "udds", "hwfet"] {
        let cycle =
            DriveCycle::from_csv_file(common::root().join(format!("cycles/{name}.csv"))).unwrap();
        let load = m.vehicle().road_load(&cycle).unwrap();
        let mut slice = m.at_wheel_speed(0.0).unwrap();
        for (k, r) in load.requests().iter().enumerate() {
            slice.set_wheel_speed(r.speed_rad_s).unwrap();
            let (min, max) = slice.em1_torque_limits_nm().unwrap();
            let feasible = St2Gear::ALL.iter().any(|&g| {
                (0..=60).any(|i| {
                    let t1 = min + (max - min) * f64::from(i) / 60.0;
                    slice.operating_point(r.torque_nm, t1, g).is_ok()
                })
            });
            assert!(feasible, "{name} step {k}: no feasible control for {r:?}");
        }
    }
}

proptest! {
    #[test]
    fn energy_balances_on_the_committed_maps(
        wheel_speed in 0.0f64..118.0,
        wheel_torque in -3000.0f64..3000.0,
        em1_fraction in 0.0f64..1.0,
        gear in prop::sample::select(St2Gear::ALL.to_vec()),
    ) {
        let m = model();
        let slice = m.at_wheel_speed(wheel_speed).unwrap();
        let (min, max) = slice.em1_torque_limits_nm().unwrap();
        let t1 = min + em1_fraction * (max - min);
        if let Ok(p) = slice.operating_point(wheel_torque, t1, gear) {
            let rhs = p.wheel_power_w() + p.total_loss_w() + p.auxiliary_power_w;
            let scale = p.wheel_power_w().abs() + p.total_loss_w() + p.auxiliary_power_w
                + p.em1.shaft_power_w().abs() + p.em2.shaft_power_w().abs();
            prop_assert!((p.battery_power_w() - rhs).abs() <= 1e-9 * scale);
            let sum = p.st1_output_torque_nm + p.st2_output_torque_nm - p.neutral_drag_torque_nm + p.brake_torque_nm;
            prop_assert!((sum - wheel_torque).abs() <= 1e-9 * (1.0 + wheel_torque.abs() + p.st1_output_torque_nm.abs()));
            prop_assert!(p.total_loss_w() >= 0.0 && p.brake_torque_nm <= 0.0);
            let pel1 = m.em1().electric_power_w(p.em1.speed_rad_s, t1).unwrap();
            prop_assert!((pel1 - p.em1.electric_power_w).abs() <= 1e-9 * pel1.abs().max(1.0));
        }
    }
}

/// The screen's verdicts are `complete`'s: past the motoring limit it refuses the point, below
/// the generating limit it gives the clamped point's battery power, bit for bit; the screen
/// decides most needed torques (it is not always `Solve`); and `complete_draw` gives
/// `complete`'s EM2 torque, speed and battery power (or error), bit for bit.
#[test]
fn the_em2_screen_agrees_with_complete() {
    use lifedrive_powertrain::{Em2Range, Infeasible};
    let m = model();
    let mut slice = m.at_wheel_speed(0.0).unwrap();
    let mut decided = [0usize; 3];
    for k in 0..=24 {
        let w = 118.0 * f64::from(k) / 24.0;
        slice.set_wheel_speed(w).unwrap();
        let Ok((t1_min, t1_max)) = slice.em1_torque_limits_nm() else {
            continue;
        };
        for gear in [St2Gear::First, St2Gear::Second] {
            let Some(screen) = slice.em2_screen(gear) else {
                assert!(slice.em2_torque_limits_nm(gear).is_err());
                continue;
            };
            for i in 0..=8 {
                let t1 = t1_min + (t1_max - t1_min) * f64::from(i) / 8.0;
                let em1 = slice.em1_side(t1).unwrap();
                for q in -400..=400 {
                    let wheel_torque_nm = 12.5 * f64::from(q);
                    let point = slice.complete(wheel_torque_nm, &em1, gear);
                    // The lean sibling reads the same values off the same arithmetic.
                    let lean = slice.complete_draw(wheel_torque_nm, &em1, &screen);
                    let full = point.map(|p| {
                        [p.em2.torque_nm, p.em2.speed_rad_s, p.battery_power_w()].map(f64::to_bits)
                    });
                    let lean = lean.map(|d| {
                        [d.em2_torque_nm, d.em2_speed_rad_s, d.battery_power_w].map(f64::to_bits)
                    });
                    assert_eq!(format!("{full:?}"), format!("{lean:?}"));
                    match screen.range(em1.st2_needed_nm(wheel_torque_nm)) {
                        Em2Range::PastMax => {
                            decided[0] += 1;
                            assert!(
                                matches!(point, Err(Infeasible::Em2TorqueAboveMax { .. })),
                                "{w} {gear:?} {t1} {wheel_torque_nm}: {point:?}"
                            );
                        }
                        Em2Range::AtMin => {
                            decided[1] += 1;
                            let lean = slice.complete_at_em2_min(&em1, &screen);
                            let point = point.map(|p| {
                                assert_eq!(p.em2, *screen.at_min());
                                p.battery_power_w().to_bits()
                            });
                            assert_eq!(
                                format!("{point:?}"),
                                format!("{:?}", lean.map(f64::to_bits))
                            );
                        }
                        Em2Range::Solve => decided[2] += 1,
                    }
                }
            }
        }
    }
    assert!(
        decided[0] > decided[2] && decided[1] > decided[2],
        "{decided:?}"
    );
}
