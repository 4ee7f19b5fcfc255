//! A step the vehicle cannot follow: an error naming it, or (`OnUnfollowable::Drive`) driven
//! with the most the powertrain delivers and its shortfall counted, equal to the error's.

mod common;

use common::ems;
use lifedrive_ems::{
    Ems, EmsError, MpcOptions, OnUnfollowable, Prediction, Shortfall, Speed4eController, Weights,
};
use lifedrive_powertrain::DriveCycle;

/// A launch whose step 4 goes from 6 m/s to `v5` (at 14 m/s no powertrain follows it).
fn launch_to(v5: f64) -> DriveCycle {
    let v = vec![0.0, 0.0, 2.0, 4.0, 6.0, v5, v5, v5, v5];
    let grade = vec![0.0; v.len()];
    DriveCycle::from_samples("launch", 1.0, v, grade).unwrap()
}

fn launch() -> DriveCycle {
    launch_to(14.0)
}

fn driving() -> Ems {
    let e = ems().with_on_unfollowable(OnUnfollowable::Drive);
    assert_eq!(e.on_unfollowable(), OnUnfollowable::Drive);
    // The other problem builders keep it.
    let settings = e.with_settings(e.settings().clone()).unwrap();
    assert_eq!(settings.on_unfollowable(), OnUnfollowable::Drive);
    e
}

/// Step 4's wheel torque by hand (eqs. 1-2 at its mean speed and acceleration), N m.
fn step_4_torque(v5: f64) -> f64 {
    ems()
        .powertrain()
        .vehicle()
        .wheel_request(0.5 * (6.0 + v5), v5 - 6.0, 0.0)
        .unwrap()
        .torque_nm
}

/// The end speed of a step 4 that asks `torque_nm` at the wheel (bisection on `step_4_torque`).
fn v5_for(torque_nm: f64) -> f64 {
    let (mut lo, mut hi) = (6.0, 14.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if step_4_torque(mid) < torque_nm {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[test]
fn a_driven_step_lacks_what_the_test_computes_in_dp_and_mpc() {
    let required = step_4_torque(14.0);
    // Without the option: the error names the step and the torque missing.
    match ems().stage_tables(&launch()) {
        Err(EmsError::Unfollowable {
            step: 4,
            shortfall: Shortfall::Torque { required_nm, .. },
            ..
        }) => assert!((required_nm - required).abs() <= 1e-9 * required),
        other => panic!("expected a torque shortfall at step 4, got {other:?}"),
    }
    let ems = driving();
    let tables = ems.stage_tables(&launch()).unwrap();
    let stage = &tables.stages()[4];
    let delivered = stage.request.torque_nm;
    assert!(stage.feasible_count() > 0);
    assert!(delivered > 0.0 && delivered < required);
    assert_eq!(stage.undelivered_nm, required - delivered);
    let short_steps = tables
        .stages()
        .iter()
        .filter(|s| s.undelivered_nm != 0.0)
        .count();
    assert_eq!(short_steps, 1);
    // The delivered torque is the most: 1 % more is not followed, 1 % less is.
    assert!(
        common::ems()
            .stage_tables(&launch_to(v5_for(1.01 * delivered)))
            .is_err()
    );
    assert!(
        common::ems()
            .stage_tables(&launch_to(v5_for(0.99 * delivered)))
            .is_ok()
    );
    // The energy not delivered: the torque short at the wheel speed (mean 10 m/s) for 1 s.
    let w = 10.0 / ems.powertrain().vehicle().wheel_radius_m;
    let short = required - delivered;
    let energy = short * w * 1.0;
    let weights = Weights::default();
    let dp = ems.dp(&tables, &weights).unwrap();
    let mpc = ems
        .mpc(
            &tables,
            &weights,
            &MpcOptions::new(3, 1).with_prediction(Prediction::HoldLast),
        )
        .unwrap();
    for r in [&dp, &mpc] {
        assert!(r.objective_j.is_finite() && r.energy_kwh > 0.0);
        assert_eq!(r.on_unfollowable, OnUnfollowable::Drive);
        assert_eq!(r.undelivered.steps, 1);
        assert!((r.undelivered.max_torque_nm - short).abs() <= 1e-9 * required);
        assert!((r.undelivered.energy_j - energy).abs() <= 1e-9 * energy);
    }
    assert!(mpc.objective_j >= dp.objective_j);
    // Followed steps are untouched.
    let followable = ems.stage_tables(&common::short_cycle()).unwrap();
    let strict = common::ems().stage_tables(&common::short_cycle()).unwrap();
    assert_eq!(followable.stages(), strict.stages());
}

#[test]
fn the_controller_drives_the_step_and_reports_the_shortfall() {
    let cycle = launch();
    let options = MpcOptions::new(3, 1).with_prediction(Prediction::HoldLast);
    let run = |ems: &Ems| {
        let mut c = Speed4eController::new(ems, &Weights::default(), &options, 1.0).unwrap();
        c.start(None).unwrap();
        (0..cycle.step_count())
            .map(|k| c.step(&cycle.step(k).unwrap()))
            .collect::<Vec<_>>()
    };
    let strict = run(ems());
    let message = strict[4].as_ref().unwrap_err().to_string();
    assert!(message.starts_with("step 4 "), "{message}");
    let driven: Vec<_> = run(&driving()).into_iter().map(Result::unwrap).collect();
    let tables = driving().stage_tables(&cycle).unwrap();
    for (k, c) in driven.iter().enumerate() {
        assert_eq!(
            c.undelivered_nm,
            tables.stages()[k].undelivered_nm,
            "step {k}"
        );
    }
    assert!(driven[4].undelivered_nm > 0.0);
}

#[test]
fn an_over_speed_stays_an_error_when_driving() {
    let v = vec![90.0; 4];
    let cycle = DriveCycle::from_samples("fast", 1.0, v.clone(), vec![0.0; v.len()]).unwrap();
    assert!(matches!(
        driving().stage_tables(&cycle),
        Err(EmsError::Unfollowable {
            step: 0,
            shortfall: Shortfall::Speed { .. },
            ..
        })
    ));
}
