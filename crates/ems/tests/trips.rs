//! Several trips as one mix of driving, the gap to DP, and the forecast error of the predicted
//! stages (speed and wheel torque).

mod common;

use common::{ems, short_tables, wltc_head};
use lifedrive_ems::{
    FailureMode, Gap, MpcOptions, Prediction, StageForecastError, TripMix, Weights, paper_beta,
    stage_forecast_error,
};
use lifedrive_mpc::{Bounds, PredictorSpec};
use lifedrive_powertrain::DriveCycle;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
}

#[test]
fn a_trip_twice_is_the_trip_at_twice_the_distance() {
    let w = Weights::beta(paper_beta(14).unwrap());
    let r = ems().dp(short_tables(), &w).unwrap();
    let one = TripMix::of([&r]).unwrap();
    let two = TripMix::of([&r, &r]).unwrap();
    assert_eq!(two.trips, 2);
    assert!(close(two.distance_km, 2.0 * r.distance_km));
    assert!(close(two.objective_j, 2.0 * r.objective_j));
    assert!(close(two.energy_kwh_per_100km, r.energy_kwh_per_100km));
    // Damage adds as distance does: the life of the mix is the trip's.
    assert!(close(one.service_life_km, r.service_life_km));
    assert!(close(two.service_life_km, r.service_life_km));
    assert!(close(two.sun.life_km, r.sun.life_km));
    assert!(close(two.pinion.life_km, r.pinion.life_km));
    assert_eq!(two.limiting_part, r.limiting_part);
}

#[test]
fn the_life_of_a_mix_comes_from_summed_damage_not_a_mean_of_lives() {
    let w = Weights::beta(paper_beta(14).unwrap());
    let a = ems().dp(short_tables(), &w).unwrap();
    let head = ems().stage_tables(&wltc_head(300)).unwrap();
    let b = ems().dp(&head, &w).unwrap();
    let mix = TripMix::of([&a, &b]).unwrap();
    let flanks = a.conventions.flanks;
    let (sa, sb) = (a.sun.pitting.damage, b.sun.pitting.damage);
    assert!(close(mix.sun.pitting.drive, sa.drive + sb.drive));
    assert!(close(mix.sun.pitting.coast, sa.coast + sb.coast));
    let pitting_life = mix.distance_km / mix.sun.pitting.accounted(flanks);
    assert!(mix.sun.life_km <= pitting_life * (1.0 + 1e-12));
    if mix.sun.limiting_mode == FailureMode::Pitting {
        assert!(close(mix.sun.life_km, pitting_life));
    }
    assert!(close(
        mix.service_life_km,
        mix.sun.life_km.min(mix.pinion.life_km)
    ));
    assert!(close(
        mix.energy_kwh_per_100km,
        (a.energy_kwh + b.energy_kwh) / (a.distance_km + b.distance_km) * 100.0
    ));
    // Mixing different weights is refused, naming the trip.
    let c = ems()
        .dp(short_tables(), &Weights::beta(paper_beta(1).unwrap()))
        .unwrap();
    let e = TripMix::of([&a, &c]).unwrap_err().to_string();
    assert!(e.contains("results[1]") && e.contains("beta"), "{e}");
    assert!(TripMix::of([]).is_err());
}

#[test]
fn dp_has_no_gap_to_itself_and_mpc_never_beats_it_on_j() {
    let w = Weights::beta(paper_beta(14).unwrap());
    let dp = ems().dp(short_tables(), &w).unwrap();
    let mpc = ems()
        .mpc(short_tables(), &w, &MpcOptions::new(3, 1))
        .unwrap();
    let g = Gap::between(&dp, &dp);
    assert_eq!((g.energy, g.service_life, g.objective), (0.0, 0.0, 0.0));
    assert!(Gap::between(&mpc, &dp).objective >= 0.0);
    let (m, d) = (TripMix::of([&mpc]).unwrap(), TripMix::of([&dp]).unwrap());
    assert_eq!(Gap::between_mixes(&m, &d), Gap::between(&mpc, &dp));
}

#[test]
fn forecast_error_of_speed_and_wheel_torque() {
    let tables = short_tables();
    // The oracle is exact at every step ahead.
    let perfect = stage_forecast_error(ems(), tables, &Prediction::PerfectPreview, 4).unwrap();
    assert_eq!(perfect.speed_m_s, vec![0.0; 4]);
    assert_eq!(perfect.wheel_torque_nm, vec![0.0; 4]);
    let n = tables.len();
    assert_eq!(perfect.samples, (1..=4).map(|i| n - i).collect::<Vec<_>>());
    // Holding the request misses more the further it looks on a cycle that accelerates.
    let hold = stage_forecast_error(ems(), tables, &Prediction::HoldLast, 4).unwrap();
    assert!(hold.speed_m_s[0] > 0.0 && hold.wheel_torque_nm[0] > 0.0);
    assert!(hold.speed_m_s[3] > hold.speed_m_s[0]);
    // The wheel torque of a speed forecast is the road load of the predicted speeds.
    let ca = Prediction::Speed(PredictorSpec::ConstantAcceleration {
        bounds: Bounds::new(0.0, f64::INFINITY),
    });
    let e = stage_forecast_error(ems(), tables, &ca, 3).unwrap();
    assert!(e.wheel_torque_nm.iter().all(|t| t.is_finite() && *t > 0.0));
    // On a constant-speed cruise every causal predictor is exact after its history fills.
    let cruise = DriveCycle::from_samples("cruise", 1.0, vec![15.0; 40], vec![0.0; 40]).unwrap();
    let t = ems().stage_tables(&cruise).unwrap();
    for p in [Prediction::HoldLast, ca, Prediction::default()] {
        let e = stage_forecast_error(ems(), &t, &p, 3).unwrap();
        assert!(e.speed_m_s.iter().all(|v| *v < 1e-9), "{p:?}: {e:?}");
    }
    assert!(stage_forecast_error(ems(), tables, &Prediction::HoldLast, 0).is_err());
}

#[test]
fn pooled_forecast_error_weights_by_samples() {
    let a = StageForecastError {
        speed_m_s: vec![1.0, 2.0],
        wheel_torque_nm: vec![10.0, 20.0],
        samples: vec![1, 1],
    };
    let b = StageForecastError {
        speed_m_s: vec![3.0],
        wheel_torque_nm: vec![30.0],
        samples: vec![3],
    };
    let p = StageForecastError::pooled(&[a, b]);
    assert_eq!(p.samples, vec![4]);
    assert!(close(p.speed_m_s[0], ((1.0 + 27.0) / 4.0f64).sqrt()));
    assert!(close(
        p.wheel_torque_nm[0],
        ((100.0 + 2700.0) / 4.0f64).sqrt()
    ));
}
