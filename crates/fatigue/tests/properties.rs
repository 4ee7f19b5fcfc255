//! Property tests: additivity, monotonicity, linearity, Miner ordering,
//! square-root scaling of contact stress, the minimum of a set.

use lifedrive_fatigue::{ClassValue, GearPair, GearPart, MinerRule, ServiceLife, WoehlerCurve};
use proptest::prelude::*;

fn sun() -> GearPart {
    GearPart::load_ron(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/st1_sun.ron"
    ))
    .unwrap()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs()) || a == b
}

/// A step: torque (both flanks), speed (either direction), duration.
fn step() -> impl Strategy<Value = (f64, f64, f64)> {
    (-70.0..70.0f64, -3200.0..3200.0f64, 0.0..2.0f64)
}

fn curve(miner: MinerRule) -> WoehlerCurve {
    WoehlerCurve::new(13.22, 5e7, 1400.0)
        .unwrap()
        .with_long_life_slope(32.6)
        .unwrap()
        .with_miner(miner)
        .unwrap()
}

proptest! {
    #[test]
    fn damage_is_additive_over_concatenated_histories(
        a in prop::collection::vec(step(), 0..40),
        b in prop::collection::vec(step(), 0..40),
    ) {
        let part = sun();
        let mut whole = part.recorder();
        whole.record_series(a.iter().chain(&b).copied()).unwrap();
        let mut first = part.recorder();
        first.record_series(a.iter().copied()).unwrap();
        let mut second = part.recorder();
        second.record_series(b.iter().copied()).unwrap();
        first.merge(&second).unwrap();
        let (dw, dm) = (whole.damage(), first.damage());
        prop_assert!(close(dw.pitting.drive, dm.pitting.drive, 1e-12));
        prop_assert!(close(dw.pitting.coast, dm.pitting.coast, 1e-12));
        let (bw, bm) = (dw.bending.unwrap(), dm.bending.unwrap());
        prop_assert!(close(bw.drive, bm.drive, 1e-12) && close(bw.coast, bm.coast, 1e-12));
        prop_assert_eq!(whole.steps(), first.steps());
        let (hw, hm) = (&whole.pitting().spectrum, &first.pitting().spectrum);
        prop_assert_eq!(hw.drive.cycles().len(), hm.drive.cycles().len());
        for (x, y) in hw.drive.cycles().iter().zip(hm.drive.cycles()) {
            prop_assert!(close(*x, *y, 1e-12));
        }
        for (x, y) in hw.coast.cycles().iter().zip(hm.coast.cycles()) {
            prop_assert!(close(*x, *y, 1e-12));
        }
        // Merged spectra give the summed spectrum damage.
        let c = part.pitting_curve();
        prop_assert!(close(
            hw.drive.damage(c),
            hm.drive.damage(c),
            1e-12
        ));
    }

    #[test]
    fn spectrum_and_step_sums_agree_with_the_recorded_damage(
        steps in prop::collection::vec(step(), 1..60),
    ) {
        let part = sun();
        let mut rec = part.recorder();
        rec.record_series(steps.iter().copied()).unwrap();
        let d = rec.damage().pitting;
        // The fast per-step increments sum to the recorded (exact) damage.
        let fast: f64 = steps.iter().map(|&(t, w, dt)| part.pitting_step().increment(t, w, dt)).sum();
        let bound = part.pitting_step().relative_error_bound();
        prop_assert!(close(fast, d.drive + d.coast, bound + 1e-12));
        // The spectrum brackets it: class lower limits below, upper limits above.
        let c = part.pitting_curve();
        let s = &rec.pitting().spectrum;
        let at = |v: ClassValue| {
            s.drive.with_class_value(v).damage(c) + s.coast.with_class_value(v).damage(c)
        };
        let (lo, hi) = (at(ClassValue::Lower), at(ClassValue::Upper));
        let exact = d.drive + d.coast;
        prop_assert!(lo <= exact * (1.0 + 1e-12) && exact <= hi * (1.0 + 1e-12));
    }

    #[test]
    fn damage_is_monotone_in_stress_and_linear_in_cycles(
        s1 in 1.0..3000.0f64,
        ds in 0.0..1000.0f64,
        n in 0.0..1e9f64,
        a in 0.0..100.0f64,
    ) {
        for miner in [MinerRule::Original, MinerRule::Elementary, MinerRule::Haibach, MinerRule::IsoLongLife] {
            let c = curve(miner);
            prop_assert!(c.damage_per_cycle(s1).unwrap() <= c.damage_per_cycle(s1 + ds).unwrap());
            prop_assert!(close(c.damage(s1, a * n).unwrap(), a * c.damage(s1, n).unwrap(), 1e-14));
        }
        // The fast increment is monotone in |T| too.
        let part = sun();
        let step = part.pitting_step();
        let t = s1 / 50.0;
        let t2 = t * (1.001 + ds / 1000.0);
        prop_assert!(step.increment(t, 1000.0, 1.0) <= step.increment(t2, 1000.0, 1.0));
        prop_assert!(step.increment(-t, 1000.0, 1.0) <= step.increment(-t2, 1000.0, 1.0));
    }

    #[test]
    fn haibach_lies_between_original_and_elementary(s in 1.0..4000.0f64, n in 0.0..1e10f64) {
        let o = curve(MinerRule::Original).damage(s, n).unwrap();
        let h = curve(MinerRule::Haibach).damage(s, n).unwrap();
        let e = curve(MinerRule::Elementary).damage(s, n).unwrap();
        prop_assert!(o <= h && h <= e, "{o} {h} {e}");
        // And so does the ISO long-life line (k_2 = 32.6 > 2 k_1 - 1).
        let l = curve(MinerRule::IsoLongLife).damage(s, n).unwrap();
        prop_assert!(o <= l && l <= h);
    }

    #[test]
    fn contact_stress_grows_as_the_square_root_of_torque(
        m in 0.8..4.0f64,
        z1 in 17u32..40,
        extra in 1u32..80,
        b in 4.0..60.0f64,
        beta in 0.0..30.0f64,
        t in 0.01..5000.0f64,
        a in 0.1..10.0f64,
    ) {
        let g = GearPair {
            normal_module_mm: m,
            teeth_pinion: z1,
            teeth_wheel: z1 + extra,
            face_width_mm: b,
            normal_pressure_angle_deg: 20.0,
            helix_angle_deg: beta,
            profile_shift_pinion: 0.0,
            profile_shift_wheel: 0.0,
            center_distance_mm: None,
            rack: Default::default(),
        };
        let mut spec = sun().spec().clone();
        spec.mesh = g;
        spec.arrangement = lifedrive_fatigue::Arrangement::Parallel { partners: 1 };
        let part = GearPart::from_spec(&spec).unwrap();
        let s = part.contact_stress_mpa(t);
        prop_assert!(close(part.contact_stress_mpa(a * a * t), a * s, 1e-13));
        prop_assert!(close(part.contact_stress_mpa(-t), s, 0.0));
        // Root stress is linear in torque.
        let r = part.root_stress_mpa(t).unwrap();
        prop_assert!(close(part.root_stress_mpa(a * t).unwrap(), a * r, 1e-13));
    }

    #[test]
    fn the_life_of_a_set_is_the_minimum_of_its_parts(
        lives in prop::collection::vec(prop_oneof![1e-3..1e9f64, Just(f64::INFINITY)], 1..12),
    ) {
        let named: Vec<(String, f64)> = lives.iter().enumerate().map(|(i, &l)| (format!("p{i}"), l)).collect();
        let set = ServiceLife::of(named.clone()).unwrap();
        let min = lives.iter().copied().fold(f64::INFINITY, f64::min);
        prop_assert_eq!(set.life, min);
        prop_assert_eq!(lives[set.limiting_index], min);
        prop_assert_eq!(&set.limiting_part, &named[set.limiting_index].0);
        // The first of equal minima is named.
        prop_assert!(lives[..set.limiting_index].iter().all(|&l| l > min));
    }
}
