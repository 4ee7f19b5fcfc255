//! Every kind of bad input gives its error, naming what is wrong.

mod common;

use common::{ems, short_tables};
use lifedrive_ems::{
    AccumulatedSettings, Brackets, CalibrationTargets, Ems, EmsError, EmsSettings, MpcOptions,
    ShiftCost, Shortfall, StrategyKind, Weights, calibrate, paper_beta,
};
use lifedrive_powertrain::DriveCycle;

fn message<T: std::fmt::Debug>(r: Result<T, EmsError>) -> String {
    r.unwrap_err().to_string()
}

/// A cycle that is fine except for one step with an acceleration no powertrain gives.
fn launch(accel_m_s2: f64) -> DriveCycle {
    let mut v = vec![0.0, 0.0, 2.0, 4.0, 6.0];
    let last = *v.last().unwrap();
    v.push(last + accel_m_s2);
    v.extend([last + accel_m_s2; 3]);
    let grade = vec![0.0; v.len()];
    DriveCycle::from_samples("launch", 1.0, v, grade).unwrap()
}

#[test]
fn an_unfollowable_cycle_names_its_step_and_shortfall() {
    let err = ems().stage_tables(&launch(8.0)).unwrap_err();
    match &err {
        EmsError::Unfollowable {
            step,
            time_s,
            shortfall:
                Shortfall::Torque {
                    required_nm,
                    available_nm,
                    shortfall_nm,
                },
            ..
        } => {
            assert_eq!(*step, 4);
            assert_eq!(*time_s, 4.0);
            assert!(*required_nm > *available_nm);
            assert!((shortfall_nm - (required_nm - available_nm)).abs() < 1e-9);
        }
        other => panic!("{other:?}"),
    }
    let m = err.to_string();
    assert!(
        m.starts_with(
            "step 4 (t = 4 s to 5 s): the vehicle cannot follow the cycle: the wheels need "
        ),
        "{m}"
    );
    assert!(
        m.contains("N m but the motors give at most") && m.contains("(short by"),
        "{m}"
    );
}

#[test]
fn a_cycle_too_fast_for_em1_names_the_speed() {
    // 40 m/s = 144 km/h turns EM1 beyond 30 000 rpm.
    let v = vec![39.0, 40.0, 40.0];
    let cycle = DriveCycle::from_samples("fast", 1.0, v, vec![0.0; 3]).unwrap();
    let err = ems().stage_tables(&cycle).unwrap_err();
    assert!(
        matches!(
            err,
            EmsError::Unfollowable {
                step: 0,
                shortfall: Shortfall::Speed { .. },
                ..
            }
        ),
        "{err:?}"
    );
    let m = err.to_string();
    assert!(
        m.contains("EM1 would turn at") && m.contains("above its maximum 3141.6 rad/s"),
        "{m}"
    );
}

#[test]
fn em1_alone_names_the_step_it_cannot_drive() {
    // Both motors together manage 3 m/s^2 from 6 m/s; EM1 alone does not.
    let tables = ems().stage_tables(&launch(3.0)).unwrap();
    let err = ems().em1_only(&tables, &Weights::default()).unwrap_err();
    assert!(
        matches!(
            err,
            EmsError::Unfollowable {
                step: 4,
                shortfall: Shortfall::Torque { .. },
                ..
            }
        ),
        "{err:?}"
    );
    // The two-motor strategies follow it.
    assert!(ems().dp(&tables, &Weights::default()).is_ok());
}

#[test]
fn bad_settings_and_weights() {
    let root = common::root();
    let dir = format!("{root}/maps/speed4e");
    assert_eq!(
        message(Ems::from_dir(&dir, EmsSettings::with_em1_step(0.0))),
        "`em1_step_nm` = 0 is invalid: expected finite and > 0"
    );
    assert_eq!(
        message(ems().with_settings(EmsSettings::with_em1_step(f64::NAN))),
        "`em1_step_nm` = NaN is invalid: expected finite and > 0"
    );
    let t = short_tables();
    assert_eq!(
        message(ems().dp(t, &Weights::beta(-1.0))),
        "`beta` = -1 is invalid: expected finite and >= 0"
    );
    assert_eq!(
        message(ems().greedy(t, &Weights::beta(f64::INFINITY))),
        "`beta` = inf is invalid: expected finite and >= 0"
    );
    let shift = Weights {
        beta: 1.0,
        shift: ShiftCost {
            constant_j: -5.0,
            rotor_factor: 1.0,
        },
    };
    assert_eq!(
        message(ems().mpc(t, &shift, &MpcOptions::default())),
        "`shift.constant_j` = -5 is invalid: expected finite and >= 0"
    );
    let shift = Weights {
        beta: 1.0,
        shift: ShiftCost {
            constant_j: 0.0,
            rotor_factor: f64::NAN,
        },
    };
    assert_eq!(
        message(ems().em1_only(t, &shift)),
        "`shift.rotor_factor` = NaN is invalid: expected finite and >= 0"
    );
    assert_eq!(
        message(ems().dp_accumulated(
            t,
            &Weights::default(),
            &AccumulatedSettings {
                grid_points: 100,
                ..AccumulatedSettings::default()
            }
        )),
        "`accumulated.grid_points` = 100 is invalid: expected an odd number >= 3 (0 must be a node)"
    );
    assert_eq!(
        message(ems().dp_accumulated(
            t,
            &Weights::default(),
            &AccumulatedSettings {
                grid_points: 11,
                band_factor: 1.0,
                ..AccumulatedSettings::default()
            }
        )),
        "`accumulated.band_factor` = 1 is invalid: expected finite and > 1"
    );
    assert_eq!(
        message(ems().mpc(t, &Weights::default(), &MpcOptions::new(3, 4))),
        "model predictive control: setting `control_horizon` = 4: m_c must not exceed m_p = \
         prediction_horizon = 3"
    );
    assert_eq!(
        message(ems().mpc(t, &Weights::default(), &MpcOptions::new(0, 1))),
        "model predictive control: setting `prediction_horizon` = 0: m_p must be at least 1"
    );
    assert_eq!(
        message(paper_beta(25)),
        "`p` = 25 is invalid: expected an index of eq. (20) in 0..=19"
    );
}

#[test]
fn bad_control_sequences() {
    let t = short_tables();
    let w = Weights::default();
    assert_eq!(
        message(ems().evaluate(t, &[0; 3], &w, StrategyKind::Given, 0.0, 0)),
        format!(
            "`controls` = 3 values is invalid: expected one control per step: {}",
            t.len()
        )
    );
    let mut controls = vec![0; t.len()];
    controls[7] = t.layout().count();
    assert_eq!(
        message(ems().evaluate(t, &controls, &w, StrategyKind::Given, 0.0, 0)),
        format!(
            "`controls[7]` = {} is invalid: expected a feasible control of the step's table: \
             index out of the table",
            t.layout().count()
        )
    );
    // A traction step: first gear with EM1 at its lowest torque cannot be closed by EM2.
    let k = t
        .stages()
        .iter()
        .position(|s| !s.entries[1].is_feasible())
        .unwrap();
    let mut controls = vec![0; t.len()];
    controls[k] = 1;
    assert_eq!(
        message(ems().evaluate(t, &controls, &w, StrategyKind::Given, 0.0, 0)),
        format!(
            "`controls[{k}]` = 1 is invalid: expected a feasible control of the step's table: \
             this one is infeasible"
        )
    );
}

#[test]
fn missing_part_file_is_named_and_unreachable_calibration_target_clamps() {
    let dir = std::env::temp_dir().join("lifedrive-ems-missing-part");
    std::fs::create_dir_all(&dir).unwrap();
    let maps = format!("{}/maps/speed4e", common::root());
    for f in [
        "vehicle.ron",
        "em1.ron",
        "em2.ron",
        "st1.ron",
        "st2.ron",
        "st1_sun.ron",
    ] {
        std::fs::copy(format!("{maps}/{f}"), dir.join(f)).unwrap();
    }
    let _ = std::fs::remove_file(dir.join("st2_pinion.ron"));
    let m = message(Ems::from_dir(&dir, EmsSettings::default()));
    assert!(
        m.contains("st2_pinion.ron: ") && m.contains("cannot read"),
        "{m}"
    );

    // A target beyond its bracket is not an error: the knob stops at the bracket end nearer the
    // target and is reported as clamped (the bracket is a physical range).
    let targets = CalibrationTargets {
        energy_kwh_per_100km: 1000.0,
        ..CalibrationTargets::default()
    };
    let cycle = common::short_cycle();
    let report = calibrate(
        ems(),
        &cycle,
        &Weights::default(),
        &targets,
        &Brackets::default(),
    )
    .unwrap();
    assert_eq!(report.clamped, vec!["mass_kg".to_owned()]);
    assert_eq!(report.knobs.mass_kg, Brackets::default().mass_kg.1);
    assert!(report.result.energy_kwh_per_100km < 1000.0);
}

#[test]
fn a_non_finite_model_value_names_the_part_its_file_the_quantity_and_the_input() {
    // A face width of 1e-50 mm (what `--allow-implausible` lets through, and what
    // `with_face_width` does not check) overflows the pinion's damage; the error must name
    // the pinion, its file, the quantity and the input, not only a stage of the DP.
    let pinion = ems().pinion().with_face_width(1e-50).unwrap();
    let bad = ems().with_parts(ems().sun().clone(), pinion).unwrap();
    let err = bad.stage_tables(&common::short_cycle()).unwrap_err();
    let EmsError::NonFinite {
        part,
        file,
        quantity,
        value,
        step,
        torque_nm,
        speed_rad_s,
        ..
    } = &err
    else {
        panic!("{err:?}")
    };
    assert_eq!(*part, "ST2 pinion");
    assert!(
        file.as_ref()
            .is_some_and(|f| f.ends_with("maps/speed4e/st2_pinion.ron")),
        "{file:?}"
    );
    assert!(
        ["contact stress", "pitting damage"].contains(quantity),
        "{quantity}"
    );
    assert!(!value.is_finite());
    // The first step that loads the pinion (the launch: a torque at standstill, where the
    // overflowing damage per cycle times zero cycles is NaN).
    assert_eq!((*step, *speed_rad_s), (0, 0.0), "{err}");
    assert!(*torque_nm > 0.0, "{err}");
    let m = err.to_string();
    assert!(
        m.contains("st2_pinion.ron: ST2 pinion: ")
            && m.contains(&format!("at step {step} "))
            && m.contains(quantity),
        "{m}"
    );
    // The same for the sun, whose torque is EM1's.
    let sun = ems().sun().with_face_width(1e-50).unwrap();
    let bad = ems().with_parts(sun, ems().pinion().clone()).unwrap();
    let err = bad.stage_tables(&common::short_cycle()).unwrap_err();
    assert!(
        matches!(&err, EmsError::NonFinite { part: "ST1 sun", file: Some(f), .. }
            if f.ends_with("st1_sun.ron")),
        "{err:?}"
    );
}
