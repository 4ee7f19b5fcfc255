//! The Speed4E operating point: energy balance, exact eq. (3) solve, limits of eq. (10).

mod common;

use common::{RPM, em1, em2, em2_with_max_speed, model, st1, st2, vehicle};
use lifedrive_powertrain::{
    Battery, Error, Infeasible, OperatingPoint, Speed4e, St2Gear, Transmission,
};
use proptest::prelude::*;

/// Checks every invariant of a feasible point and returns it.
fn check_point(m: &Speed4e, p: &OperatingPoint) {
    let w = p.wheel_speed_rad_s;
    // Speeds follow the ratios.
    assert!((p.em1.speed_rad_s - 26.4 * w).abs() <= 1e-12 * w.max(1.0));
    match p.gear {
        St2Gear::Neutral => {
            assert_eq!(
                (p.em2.speed_rad_s, p.em2.torque_nm, p.em2.electric_power_w),
                (0.0, 0.0, 0.0)
            );
            assert_eq!(p.st2_output_torque_nm, 0.0);
        }
        g => {
            let ratio = m.st2_ratio(g).unwrap();
            assert!((p.em2.speed_rad_s - ratio * w).abs() <= 1e-12 * w.max(1.0));
            assert_eq!(p.neutral_drag_torque_nm, 0.0);
        }
    }
    // Signs: losses >= 0, brake <= 0.
    for loss in [
        p.em1.machine_loss_w,
        p.em1.inverter_loss_w,
        p.em2.machine_loss_w,
        p.em2.inverter_loss_w,
        p.st1_loss_w,
        p.st2_loss_w,
        p.neutral_drag_loss_w,
        p.brake_loss_w,
    ] {
        assert!(loss >= 0.0, "{p:?}");
    }
    assert!(p.brake_torque_nm <= 0.0);
    // Eq. (3) closes at the wheel.
    let torque_sum = p.st1_output_torque_nm + p.st2_output_torque_nm - p.neutral_drag_torque_nm
        + p.brake_torque_nm;
    let torque_scale =
        p.wheel_torque_nm.abs() + p.st1_output_torque_nm.abs() + p.st2_output_torque_nm.abs() + 1.0;
    assert!(
        (torque_sum - p.wheel_torque_nm).abs() <= 1e-9 * torque_scale,
        "{torque_sum} vs {p:?}"
    );
    // Energy balance: P_batt = wheel power + every loss + aux.
    let rhs = p.wheel_power_w() + p.total_loss_w() + p.auxiliary_power_w;
    let scale = p.wheel_power_w().abs()
        + p.total_loss_w()
        + p.auxiliary_power_w
        + p.em1.shaft_power_w().abs()
        + p.em2.shaft_power_w().abs();
    assert!(
        (p.battery_power_w() - rhs).abs() <= 1e-9 * scale,
        "{} vs {rhs}: {p:?}",
        p.battery_power_w()
    );
    // The component APIs agree with the slice's rows.
    let pel1 = m
        .em1()
        .electric_power_w(p.em1.speed_rad_s, p.em1.torque_nm)
        .unwrap();
    assert!((pel1 - p.em1.electric_power_w).abs() <= 1e-9 * pel1.abs().max(1.0));
    if p.gear != St2Gear::Neutral {
        let pel2 = m
            .em2()
            .electric_power_w(p.em2.speed_rad_s, p.em2.torque_nm)
            .unwrap();
        assert!((pel2 - p.em2.electric_power_w).abs() <= 1e-9 * pel2.abs().max(1.0));
        let gear = &m.st2().gears()[usize::from(p.gear.index()) - 1];
        let out = gear
            .output_torque_nm(p.em2.speed_rad_s, p.em2.torque_nm)
            .unwrap();
        assert!((out - p.st2_output_torque_nm).abs() <= 1e-9 * out.abs().max(1.0));
    }
}

fn gear_strategy() -> impl Strategy<Value = St2Gear> {
    prop::sample::select(St2Gear::ALL.to_vec())
}

proptest! {
    #[test]
    fn feasible_points_balance_energy_and_torque(
        wheel_speed in 0.0f64..119.0,
        wheel_torque in -2500.0f64..3000.0,
        em1_torque in -60.0f64..60.0,
        gear in gear_strategy(),
    ) {
        let m = model();
        let slice = m.at_wheel_speed(wheel_speed).unwrap();
        match slice.operating_point(wheel_torque, em1_torque, gear) {
            Ok(p) => check_point(&m, &p),
            Err(why) => {
                // Only these limits can bind in this range.
                let expected = matches!(why,
                    Infeasible::Em1TorqueAboveMax { .. }
                        | Infeasible::Em1TorqueBelowMin { .. }
                        | Infeasible::Em2TorqueAboveMax { .. }
                        | Infeasible::NeutralShortfall { .. });
                prop_assert!(expected, "{why}");
            }
        }
        // The convenient API and a reused slice give the same result.
        prop_assert_eq!(
            m.operating_point(wheel_speed, wheel_torque, em1_torque, gear).unwrap(),
            slice.operating_point(wheel_torque, em1_torque, gear)
        );
        let mut reused = m.at_wheel_speed(60.0).unwrap();
        reused.set_wheel_speed(wheel_speed).unwrap();
        prop_assert_eq!(
            reused.operating_point(wheel_torque, em1_torque, gear),
            slice.operating_point(wheel_torque, em1_torque, gear)
        );
    }

    #[test]
    fn a_placed_em1_torque_gives_em1_side_bit_for_bit(
        first_speed in 0.0f64..119.0,
        wheel_speed in 0.0f64..119.0,
        em1_torque in -70.0f64..70.0,
    ) {
        let m = model();
        let mut slice = m.at_wheel_speed(first_speed).unwrap();
        let place = slice.em1_place(em1_torque);
        slice.set_wheel_speed(wheel_speed).unwrap();
        prop_assert_eq!(place.torque_nm().to_bits(), em1_torque.to_bits());
        let (at, direct) = (slice.em1_side_at(&place), slice.em1_side(em1_torque));
        prop_assert_eq!(at, direct);
        if let (Ok(at), Ok(direct)) = (at, direct) {
            prop_assert_eq!(at.point.electric_power_w.to_bits(), direct.point.electric_power_w.to_bits());
            prop_assert_eq!(at.st1_output_torque_nm.to_bits(), direct.st1_output_torque_nm.to_bits());
        }
    }

    #[test]
    fn a_slices_limits_are_the_curves_bit_for_bit(wheel_speed in 0.0f64..119.0) {
        let m = model();
        let mut slice = m.at_wheel_speed(0.0).unwrap();
        slice.set_wheel_speed(wheel_speed).unwrap();
        let bits = |(lo, hi): (f64, f64)| (lo.to_bits(), hi.to_bits());
        let w1 = wheel_speed * m.st1().gears()[0].ratio();
        let curves = |speed: f64, em: &lifedrive_powertrain::ElectricMachine| {
            (em.min_torque_nm().eval_clamped(speed), em.max_torque_nm().eval_clamped(speed))
        };
        if let Ok(limits) = slice.em1_torque_limits_nm() {
            prop_assert_eq!(bits(limits), bits(curves(w1, m.em1())));
        }
        for gear in [St2Gear::First, St2Gear::Second] {
            let w2 = wheel_speed * m.st2_ratio(gear).unwrap();
            if let Ok(limits) = slice.em2_torque_limits_nm(gear) {
                prop_assert_eq!(bits(limits), bits(curves(w2, m.em2())));
            }
        }
    }

    #[test]
    fn eq3_inverse_round_trips(
        wheel_speed in 0.0f64..119.0,
        em2_torque in -43.0f64..43.0,
        gear in prop::sample::select(vec![St2Gear::First, St2Gear::Second]),
    ) {
        let m = model();
        let slice = m.at_wheel_speed(wheel_speed).unwrap();
        let g = &m.st2().gears()[usize::from(gear.index()) - 1];
        let w2 = wheel_speed * g.ratio();
        let out = g.output_torque_nm(w2, em2_torque).unwrap();
        let back = slice.em2_torque_for_wheel_torque(gear, out).unwrap();
        prop_assert!((back - em2_torque).abs() <= 1e-9 * (1.0 + em2_torque.abs()), "{back} vs {em2_torque}");
        let back = g.input_torque_nm(w2, out).unwrap();
        prop_assert!((back - em2_torque).abs() <= 1e-9 * (1.0 + em2_torque.abs()));
        // ST1 likewise.
        let st1 = &m.st1().gears()[0];
        let t1 = em2_torque * 60.0 / 43.0;
        let out1 = st1.output_torque_nm(wheel_speed * 26.4, t1).unwrap();
        let back1 = slice.em1_torque_for_wheel_torque(out1);
        prop_assert!((back1 - t1).abs() <= 1e-9 * (1.0 + t1.abs()));
    }

    #[test]
    fn the_solved_em2_torque_meets_the_request_exactly(
        wheel_speed in 1.0f64..110.0,
        wheel_torque in -800.0f64..1500.0,
        em1_torque in -20.0f64..20.0,
    ) {
        let m = model();
        let slice = m.at_wheel_speed(wheel_speed).unwrap();
        if let Ok(p) = slice.operating_point(wheel_torque, em1_torque, St2Gear::Second) {
            if p.brake_torque_nm == 0.0 {
                prop_assert!((p.st1_output_torque_nm + p.st2_output_torque_nm - wheel_torque).abs() < 1e-9 * (1.0 + wheel_torque.abs()));
            } else {
                // Only where EM2 sits at its generating limit.
                let (min, _) = slice.em2_torque_limits_nm(St2Gear::Second).unwrap();
                prop_assert_eq!(p.em2.torque_nm, min);
            }
        }
    }
}

#[test]
fn neutral_uses_em1_alone_and_the_brake_takes_the_rest() {
    let m = model();
    let w = 50.0;
    let s = m.at_wheel_speed(w).unwrap();
    // Exactly what EM1 can give through ST1 (plus drag): feasible, no brake.
    let drag = 0.5 + 1.5 * w / 130.0;
    let t1 = s.em1_torque_for_wheel_torque(400.0 + drag);
    let p = s.operating_point(400.0, t1, St2Gear::Neutral).unwrap();
    assert!(p.brake_torque_nm.abs() < 1e-9);
    assert!((p.neutral_drag_torque_nm - drag).abs() < 1e-12);
    check_point(&m, &p);
    // Slightly less EM1 torque is a shortfall, naming both torques.
    let e = s
        .operating_point(400.0, t1 - 0.01, St2Gear::Neutral)
        .unwrap_err();
    assert!(
        matches!(e, Infeasible::NeutralShortfall { required_nm, available_nm }
        if (required_nm - 400.0 - drag).abs() < 1e-9 && available_nm < required_nm)
    );
    // Braking in neutral with EM1 at its generating limit: the brake takes the rest.
    let (min1, _) = s.em1_torque_limits_nm().unwrap();
    let p = s.operating_point(-2000.0, min1, St2Gear::Neutral).unwrap();
    assert!(p.brake_torque_nm < 0.0 && p.brake_loss_w > 0.0);
    check_point(&m, &p);
}

#[test]
fn em2_saturates_at_its_generating_limit() {
    let m = model();
    let s = m.at_wheel_speed(30.0).unwrap();
    let (min1, _) = s.em1_torque_limits_nm().unwrap();
    let (min2, _) = s.em2_torque_limits_nm(St2Gear::First).unwrap();
    let p = s.operating_point(-4000.0, min1, St2Gear::First).unwrap();
    assert_eq!(p.em2.torque_nm, min2);
    assert!(p.brake_torque_nm < 0.0);
    assert!(
        p.battery_power_w() < 0.0,
        "recuperating: {}",
        p.battery_power_w()
    );
    check_point(&m, &p);
}

#[test]
fn every_limit_is_named_with_value_and_bound() {
    let m = model();
    let s = m.at_wheel_speed(50.0).unwrap();
    let (min1, max1) = s.em1_torque_limits_nm().unwrap();
    assert_eq!(
        s.operating_point(0.0, max1 + 1.0, St2Gear::First),
        Err(Infeasible::Em1TorqueAboveMax {
            torque_nm: max1 + 1.0,
            max_nm: max1
        })
    );
    assert_eq!(
        s.operating_point(0.0, min1 - 1.0, St2Gear::First),
        Err(Infeasible::Em1TorqueBelowMin {
            torque_nm: min1 - 1.0,
            min_nm: min1
        })
    );
    assert!(matches!(
        s.operating_point(0.0, f64::NAN, St2Gear::First),
        Err(Infeasible::Em1TorqueAboveMax { .. })
    ));
    let e = s.operating_point(5000.0, 0.0, St2Gear::First).unwrap_err();
    let Infeasible::Em2TorqueAboveMax { torque_nm, max_nm } = e else {
        panic!("{e:?}")
    };
    assert!(torque_nm > max_nm && max_nm > 0.0);
    assert!(e.to_string().starts_with("EM2 would need "), "{e}");

    // Exactly at EM1's top speed everything still evaluates.
    let top = m.at_wheel_speed(m.max_wheel_speed_rad_s()).unwrap();
    assert!(top.operating_point(100.0, 5.0, St2Gear::Second).is_ok());
    // EM1 over-speed: above 30000 rpm / 26.4.
    let fast = m.at_wheel_speed(m.max_wheel_speed_rad_s() * 1.01).unwrap();
    assert!(matches!(
        fast.operating_point(0.0, 0.0, St2Gear::Neutral),
        Err(Infeasible::Em1OverSpeed { .. })
    ));
    assert!(fast.em1_torque_limits_nm().is_err());
    // EM2 over-speed with a slower EM2: first gear fails, second does not.
    let slow = Speed4e::new(vehicle(), em1(), em2_with_max_speed(3000.0), st1(), st2()).unwrap();
    let s = slow.at_wheel_speed(100.0).unwrap();
    assert_eq!(
        s.operating_point(0.0, 0.0, St2Gear::First),
        Err(Infeasible::Em2OverSpeed {
            speed_rad_s: 3600.0,
            max_rad_s: 3000.0
        })
    );
    assert!(s.operating_point(0.0, 0.0, St2Gear::Second).is_ok());
    assert!(s.em2_torque_limits_nm(St2Gear::First).is_err());
    // Battery limits.
    let mut small = vehicle();
    small.battery = Battery {
        max_discharge_power_w: 20e3,
        max_charge_power_w: 5e3,
        internal_resistance: None,
    };
    let weak = Speed4e::new(small, em1(), em2(), st1(), st2()).unwrap();
    let s = weak.at_wheel_speed(80.0).unwrap();
    assert!(
        matches!(s.operating_point(600.0, 20.0, St2Gear::Second), Err(Infeasible::BatteryDischargeAboveMax { max_w, .. }) if max_w == 20e3)
    );
    assert!(
        matches!(s.operating_point(-600.0, -20.0, St2Gear::Second), Err(Infeasible::BatteryChargeAboveMax { max_w, .. }) if max_w == 5e3)
    );
}

#[test]
fn cell_model_adds_its_loss_on_top() {
    let mut v = vehicle();
    v.battery.internal_resistance = Some(lifedrive_powertrain::InternalResistance {
        open_circuit_voltage_v: 400.0,
        resistance_ohm: 0.1,
    });
    let m = Speed4e::new(v, em1(), em2(), st1(), st2()).unwrap();
    let p = m
        .operating_point(80.0, 800.0, 20.0, St2Gear::Second)
        .unwrap()
        .unwrap();
    check_point(&m, &p);
    let b = p.battery;
    assert!(b.resistive_loss_w > 0.0);
    assert!((b.chemical_power_w - b.terminal_power_w - b.resistive_loss_w).abs() < 1e-9);
}

#[test]
fn standstill_costs_only_auxiliaries_in_neutral() {
    let m = model();
    let p = m
        .operating_point(0.0, 0.0, 0.0, St2Gear::Neutral)
        .unwrap()
        .unwrap();
    // EM1 at zero speed and torque still has its map's idle losses (5 + 10 W here).
    assert!(
        (p.battery_power_w() - (300.0 + 15.0)).abs() < 1e-9,
        "{}",
        p.battery_power_w()
    );
    assert_eq!(
        (
            p.st1_output_torque_nm,
            p.neutral_drag_torque_nm,
            p.brake_torque_nm
        ),
        (0.0, 0.0, 0.0)
    );
    // In gear at rest, ST2 passes torque without loss: EM2 gives what EM1 does not.
    let p = m
        .operating_point(0.0, 100.0, 1.0, St2Gear::First)
        .unwrap()
        .unwrap();
    assert!((p.em2.torque_nm - (100.0 - 26.4) / 36.0).abs() < 1e-12);
    check_point(&m, &p);
}

#[test]
fn bad_inputs_are_errors() {
    let m = model();
    let e = m.at_wheel_speed(-1.0).unwrap_err();
    assert_eq!(
        e.to_string(),
        "`wheel_speed_rad_s`: -1 is not allowed, must be finite and >= 0"
    );
    assert!(
        m.operating_point(f64::NAN, 0.0, 0.0, St2Gear::First)
            .is_err()
    );

    let one_gear = Transmission::new("st2".into(), vec![st2().gears()[0].clone()], None).unwrap();
    let e = Speed4e::new(vehicle(), em1(), em2(), st1(), one_gear).unwrap_err();
    assert_eq!(
        e.to_string(),
        "`st2.gears`: Speed4E needs 2 gear(s) here, found 1"
    );
    let two_gears = Transmission::new("st1".into(), st2().gears().to_vec(), None).unwrap();
    let e = Speed4e::new(vehicle(), em1(), em2(), two_gears, st2()).unwrap_err();
    assert!(e.to_string().starts_with("`st1.gears`"), "{e}");
    // A gear map that does not span the machine's torques.
    let narrow = Transmission::new(
        "st1".into(),
        vec![common::gear(26.4, 30000.0 * RPM, 40.0, [0.05, 0.015, 5e-5])],
        None,
    )
    .unwrap();
    let e = Speed4e::new(vehicle(), em1(), em2(), narrow, st2()).unwrap_err();
    assert!(matches!(e, Error::InvalidComponent { .. }));
    assert_eq!(
        e.to_string(),
        "`st1.gears[0].loss_torque_nm.y`: axis [-40, 40] does not cover the machine torques [-60, 60] and `out_of_grid` is `Error`"
    );
    let mut bad = vehicle();
    bad.wheel_radius_m = 0.0;
    assert!(Speed4e::new(bad, em1(), em2(), st1(), st2()).is_err());
}
