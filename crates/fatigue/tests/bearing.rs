//! ISO 281 basic rating life and Palmgren-Miner damage of bearings.

use std::f64::consts::TAU;

use lifedrive_fatigue::bearing::{equivalent_load_n, mesh_force_components_n};
use lifedrive_fatigue::{Bearing, BearingKind, BearingLoadSpectrum};

fn rel(name: &str, value: f64, reference: f64, tol: f64) {
    let r = (value / reference - 1.0).abs();
    assert!(r <= tol, "{name}: {value} vs {reference}: {r:e} > {tol:e}");
}

#[test]
fn basic_rating_life() {
    let ball = Bearing::new(BearingKind::Ball, 20_000.0).unwrap();
    let roller = Bearing::new(BearingKind::Roller, 20_000.0).unwrap();
    assert_eq!(BearingKind::Ball.exponent(), 3.0);
    assert_eq!(BearingKind::Roller.exponent(), 10.0 / 3.0);
    rel("L10 ball", ball.l10_mrev(2000.0).unwrap(), 1000.0, 1e-12);
    rel(
        "L10 roller",
        roller.l10_mrev(2000.0).unwrap(),
        10f64.powf(10.0 / 3.0),
        1e-12,
    );
    assert_eq!(ball.l10_mrev(0.0).unwrap(), f64::INFINITY);
    // 1000 million revolutions at 1000 rpm: 1e9/(1000*60) = 16 667 h.
    let w = 1000.0 * TAU / 60.0;
    rel(
        "L10h",
        ball.l10_hours(2000.0, w).unwrap(),
        1e9 / 60_000.0,
        1e-12,
    );
    // The damage reaches 1 at L10.
    rel("D at L10", ball.damage(2000.0, 1e9).unwrap(), 1.0, 1e-12);
    rel(
        "P = X Fr + Y Fa",
        equivalent_load_n(0.56, 1.5, 1000.0, -200.0),
        860.0,
        1e-15,
    );
    let (fr, fa) = mesh_force_components_n(1000.0, 20f64.to_radians(), 20f64.to_radians());
    rel(
        "F_r",
        fr,
        1000.0 * 20f64.to_radians().tan() / 20f64.to_radians().cos(),
        1e-15,
    );
    rel("F_a", fa, 1000.0 * 20f64.to_radians().tan(), 1e-15);
}

#[test]
fn equivalent_load_of_a_varying_spectrum() {
    let b = Bearing::new(BearingKind::Roller, 30_000.0).unwrap();
    let mut s = BearingLoadSpectrum::new(b);
    // Constant load: P_m is the load.
    s.add(3000.0, 500.0, 10.0).unwrap();
    s.add(3000.0, 250.0, 20.0).unwrap();
    rel("constant", s.equivalent_load_n(), 3000.0, 1e-12);
    rel(
        "mean speed",
        s.mean_speed_rad_s(),
        (5000.0 + 5000.0) / 30.0,
        1e-12,
    );
    // Two levels: P_m = (sum P^p N / sum N)^(1/p), and D = N/L10 at P_m.
    let mut s = BearingLoadSpectrum::new(b);
    s.add(1000.0, 100.0, 3.0).unwrap();
    s.add(4000.0, 300.0, 1.0).unwrap();
    let p = 10.0 / 3.0;
    let (n1, n2) = (300.0 / TAU, 300.0 / TAU);
    let pm = ((1000f64.powf(p) * n1 + 4000f64.powf(p) * n2) / (n1 + n2)).powf(1.0 / p);
    rel("P_m", s.equivalent_load_n(), pm, 1e-12);
    rel("damage", s.damage(), b.damage(pm, n1 + n2).unwrap(), 1e-12);
    rel("revolutions", s.revolutions(), n1 + n2, 1e-12);
    assert_eq!(BearingLoadSpectrum::new(b).equivalent_load_n(), 0.0);
}

#[test]
fn bearing_step_damage_matches_the_exact_law() {
    let b = Bearing::new(BearingKind::Ball, 12_000.0).unwrap();
    // Load 150 N per N m of input torque, bearing turning at 0.8 of the input.
    let step = b.step_damage(150.0, 0.8).unwrap();
    let (t, w, dt) = (25.0, 2000.0, 1.0);
    let revs = 0.8 * w * dt / TAU;
    let exact = b.damage(150.0 * t, revs).unwrap();
    rel("step", step.increment(t, w, dt), exact, 1e-12);
    rel("step coast", step.increment(-t, w, dt), exact, 1e-12);
    assert!(step.relative_error_bound() < 1e-10);
}
