//! Vehicle loading and the road load of eqs. (1)-(2).

use std::path::{Path, PathBuf};

use lifedrive_powertrain::vehicle::mass_factor_from_inertia;
use lifedrive_powertrain::{DriveCycle, Error, RollingResistance, Vehicle};
use proptest::prelude::*;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The committed Speed4E vehicle (its parameters are checked below).
fn committed_vehicle() -> Vehicle {
    Vehicle::from_ron_file(root().join("maps/speed4e/vehicle.ron")).unwrap()
}

/// A frozen copy at 1600 kg for the physics tests, so they do not move when
/// the committed vehicle is recalibrated.
fn speed4e_vehicle() -> Vehicle {
    Vehicle::from_ron_file(fixture("../speed4e/vehicle.ron")).unwrap()
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/vehicles")
        .join(name)
}

#[test]
fn speed4e_vehicle_has_table_1_values() {
    let v = committed_vehicle();
    assert_eq!(v.drag_coefficient, 0.294);
    assert_eq!(v.frontal_area_m2, 2.38);
    // The mass is calibrated (docs/calibration.md); check only that it is a car's.
    assert!((1000.0..=2500.0).contains(&v.mass_kg), "{}", v.mass_kg);
    assert!((v.wheel_radius_m - 0.317).abs() < 0.01);
    // The tyre sits in EU label class B (6.6..=7.7 N/kN) at ISO 28580's 80 km/h.
    let c80 = v.rolling_resistance.coefficient(80.0 / 3.6).unwrap();
    assert!((0.0066..=0.0077).contains(&c80), "{c80}");
}

#[test]
fn constant_speed_force_is_rolling_plus_aero() {
    let v = speed4e_vehicle();
    let speed = 20.0;
    let r = v.wheel_request(speed, 0.0, 0.0).unwrap();
    let c = v.rolling_resistance.coefficient(speed).unwrap();
    let expected =
        c * v.mass_kg * v.gravity_m_s2 + 0.5 * 0.294 * v.air_density_kg_m3 * 2.38 * speed * speed;
    assert!((r.force_n - expected).abs() < 1e-9);
    assert!((r.speed_rad_s - speed / v.wheel_radius_m).abs() < 1e-12);
    assert!((r.torque_nm - expected * v.wheel_radius_m).abs() < 1e-9);
    // On a 10 % climb the grade term is m g sin(atan(0.1)).
    let up = v.wheel_request(speed, 0.0, 0.1).unwrap();
    let theta = 0.1f64.atan();
    let expected_up = c * v.mass_kg * v.gravity_m_s2 * theta.cos()
        + 0.5 * 0.294 * v.air_density_kg_m3 * 2.38 * speed * speed
        + v.mass_kg * v.gravity_m_s2 * theta.sin();
    assert!((up.force_n - expected_up).abs() < 1e-9);
    // At rest the vehicle is held and requests nothing.
    assert_eq!(v.wheel_request(0.0, 0.0, 0.2).unwrap().force_n, 0.0);
}

#[test]
fn wltc_tractive_energies() {
    let v = speed4e_vehicle();
    let wltc = DriveCycle::from_csv_file(root().join("cycles/wltc_class3b.csv")).unwrap();
    let load = v.road_load(&wltc).unwrap();
    assert_eq!(load.requests().len(), 1800);
    let pos_kwh = load.positive_energy_j() / 3.6e6;
    let neg_kwh = load.negative_energy_j() / 3.6e6;
    // At 1600 kg; the figures are in docs/powertrain.md.
    assert!((2.5..4.0).contains(&pos_kwh), "{pos_kwh}");
    assert!((-1.5..-0.7).contains(&neg_kwh), "{neg_kwh}");
    let sum: f64 = load.requests().iter().map(|r| r.power_w).sum();
    assert!(((pos_kwh + neg_kwh) * 3.6e6 - sum).abs() < 1e-6 * sum.abs());
}

#[test]
fn mass_factor_from_inertia_is_one_plus_j_over_m_r2() {
    assert!(
        (mass_factor_from_inertia(1600.0, 0.317, 8.0) - (1.0 + 8.0 / (1600.0 * 0.317 * 0.317)))
            .abs()
            < 1e-15
    );
}

#[test]
fn rolling_table_is_accepted_and_validated() {
    let v = Vehicle::from_ron_file(fixture("table_rolling.ron")).unwrap();
    assert!(matches!(v.rolling_resistance, RollingResistance::Table(_)));
    assert!((v.rolling_resistance.coefficient(10.0).unwrap() - 0.0065).abs() < 1e-12);
    assert_eq!(v.rolling_resistance.coefficient(60.0).unwrap(), 0.0082);
}

fn check_bad(file: &str, words: &[&str]) -> Error {
    let err = Vehicle::from_ron_file(fixture(file)).unwrap_err();
    let message = err.to_string();
    assert!(
        message.starts_with(&fixture(file).display().to_string()),
        "{message}"
    );
    for w in words {
        assert!(message.contains(w), "{file}: `{w}` not in: {message}");
    }
    err
}

#[test]
fn every_kind_of_bad_vehicle_names_file_and_field() {
    let e = check_bad("unknown_field.ron", &["colour", ":7:5: "]);
    assert!(matches!(e, Error::Ron { line: 7, .. }), "{e:?}");
    let e = check_bad(
        "negative_mass.ron",
        &["`mass_kg`: -1600 is not allowed, must be finite and > 0"],
    );
    assert!(
        matches!(
            e,
            Error::InFileAt {
                line: 6,
                column: 14,
                ..
            }
        ),
        "{e:?}"
    );
    check_bad(
        "bad_battery.ron",
        &["`battery.max_discharge_power_w`: 0 is not allowed"],
    );
    let e = check_bad(
        "bad_table_axis.ron",
        &[
            // At the bad node itself, with the field's whole path.
            "bad_table_axis.ron:16:",
            "`rolling_resistance.x`[2]: axis must be strictly increasing, but 20 follows 40",
        ],
    );
    assert!(matches!(e, Error::InFileAt { line: 16, .. }), "{e:?}");
    let e = Vehicle::from_ron_file(fixture("missing.ron")).unwrap_err();
    assert!(matches!(e, Error::Io { .. }));
}

#[test]
fn bad_request_inputs_are_errors() {
    let v = speed4e_vehicle();
    let e = v.wheel_request(-1.0, 0.0, 0.0).unwrap_err();
    assert_eq!(
        e.to_string(),
        "`speed_m_s`: -1 is not allowed, must be finite and >= 0"
    );
    assert!(v.wheel_request(1.0, f64::NAN, 0.0).is_err());
}

proptest! {
    #[test]
    fn road_load_power_is_force_times_speed(
        speed in 0.0f64..60.0,
        accel in -4.0f64..4.0,
        grade in -0.3f64..0.3,
    ) {
        let v = speed4e_vehicle();
        let r = v.wheel_request(speed, accel, grade).unwrap();
        prop_assert_eq!(r.power_w, r.force_n * speed);
        prop_assert!((r.torque_nm * r.speed_rad_s - r.power_w).abs() <= 1e-12 * r.power_w.abs().max(1.0));
        // Power rises with acceleration (the inertial term e_i m a).
        let harder = v.wheel_request(speed, accel + 0.1, grade).unwrap();
        prop_assert!(speed == 0.0 || harder.force_n > r.force_n);
    }
}
