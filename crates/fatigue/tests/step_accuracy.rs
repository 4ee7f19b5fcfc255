//! The table-driven per-step damage against the exact formula `n / N(sigma)`.
//!
//! Stated tolerance: `StepDamage::relative_error_bound()`, which is
//! `2 |p (p-1) (p-2)| h^3 / (72 sqrt 3) + 1e-12` for the torque exponent `p`
//! (`p = k/2` for contact, `p = k` for the root) and `h = 1/1024`: 2.6e-9 for
//! elementary pitting (p = 6.61), 3e-8 for Haibach (p = 12.7), 6e-8 for the
//! long-life line (p = 16.3), 1.7e-7 for Haibach on the root (p = 16.5) and
//! 1.75e-6 for the root's long-life line (p = 49.9). The test asserts each
//! bound is below 2e-6 and holds on a dense torque sweep.

use std::f64::consts::TAU;

use lifedrive_fatigue::{GearPart, MinerRule};

fn parts() -> Vec<GearPart> {
    let mut out = Vec::new();
    for name in ["st1_sun", "st2_pinion"] {
        let base = GearPart::load_ron(format!(
            "{}/tests/fixtures/{name}.ron",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap();
        for miner in [
            MinerRule::Original,
            MinerRule::Elementary,
            MinerRule::Haibach,
            MinerRule::IsoLongLife,
        ] {
            let mut spec = base.spec().clone();
            spec.pitting.curve.miner = miner;
            if let Some(b) = spec.bending.as_mut() {
                b.curve.miner = miner;
            }
            out.push(GearPart::from_spec(&spec).unwrap());
        }
    }
    out
}

#[test]
fn table_matches_exact_within_the_stated_bound() {
    let w = 18_000.0 * TAU / 60.0;
    for part in parts() {
        let mut steps = vec![part.pitting_step().clone()];
        steps.extend(part.bending().map(|b| b.step().clone()));
        for step in steps {
            let bound = step.relative_error_bound();
            assert!(bound < 2e-6, "bound {bound:e}");
            let mut worst = 0.0_f64;
            let mut t = 1e-3;
            while t < 80.0 {
                for torque in [t, -t] {
                    let fast = step.increment(torque, w, 1.0);
                    let exact = step.exact_increment(torque, w, 1.0);
                    if exact == 0.0 {
                        assert_eq!(fast, 0.0, "original Miner below the knee is exactly zero");
                    } else {
                        worst = worst.max((fast / exact - 1.0).abs());
                    }
                }
                t *= 1.000_9;
            }
            assert!(
                worst <= bound,
                "{}: worst {worst:e} > bound {bound:e}",
                part.name()
            );
        }
    }
}

#[test]
fn elementary_pitting_bound_is_a_few_parts_per_billion() {
    let sun = &parts()[1];
    let b = sun.pitting_step().relative_error_bound();
    assert!(b < 3e-9 && b > 1e-9, "{b:e}");
}

#[test]
fn batch_and_flank_forms_agree_with_single_increments() {
    let sun = &parts()[1];
    let step = sun.pitting_step();
    let torques: Vec<f64> = (0..200).map(|i| -60.0 + 0.6 * i as f64).collect();
    let speeds: Vec<f64> = (0..200).map(|i| 10.0 * i as f64).collect();
    let mut out = vec![0.0; 200];
    step.increments(&torques, &speeds, 0.5, &mut out);
    for i in 0..200 {
        let d = step.increment(torques[i], speeds[i], 0.5);
        assert_eq!(out[i], d);
        let f = step.flank_increment(torques[i], speeds[i], 0.5);
        assert_eq!(f.drive + f.coast, d);
        if torques[i] > 0.0 {
            assert_eq!(f.coast, 0.0);
        }
        if torques[i] < 0.0 {
            assert_eq!(f.drive, 0.0);
        }
        assert_eq!(sun.step_damage(torques[i], speeds[i], 0.5), f);
    }
}

#[test]
fn increment_is_cycles_over_cycles_to_failure() {
    let sun = &parts()[1];
    let step = sun.pitting_step();
    let w = 2000.0;
    let n = sun.load_cycles().cycles(w, 1.0);
    let s = sun.contact_stress_mpa(25.0);
    let exact = n / sun.pitting_curve().cycles(s).unwrap();
    assert!((step.increment(25.0, w, 1.0) / exact - 1.0).abs() < 1e-8);
    assert_eq!(step.stress_mpa(25.0), s);
    assert!((step.knee_torque_nm() - sun.knee_torque_nm()).abs() < 1e-12);
    // At the knee torque the stress is S_D.
    let sd = sun.pitting_curve().sd_mpa();
    assert!((sun.contact_stress_mpa(step.knee_torque_nm()) / sd - 1.0).abs() < 1e-12);
    assert!(step.is_overload(1.01 * step.static_torque_nm()));
    assert!(!step.is_overload(0.99 * step.static_torque_nm()));
}
