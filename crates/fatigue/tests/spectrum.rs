//! Load spectra: classes, merging, normalised stress, class values.

use lifedrive_fatigue::{
    ClassValue, Error, Flank, FlankSpectrum, LoadClass, NormalisedClass, StressHistogram,
    WoehlerCurve,
};

#[test]
fn classes_and_totals() {
    let mut h = StressHistogram::new(50.0, ClassValue::Upper).unwrap();
    h.add(10.0, 2.0).unwrap();
    h.add(49.999, 1.0).unwrap();
    h.add(50.0, 4.0).unwrap();
    h.add(1234.0, 0.5).unwrap();
    assert_eq!(h.class_of(1234.0), 24);
    assert_eq!(h.cycles()[0], 3.0);
    assert_eq!(h.cycles()[1], 4.0);
    assert_eq!(h.total_cycles(), 7.5);
    assert_eq!(h.class_value(), ClassValue::Upper);
    let upper: Vec<_> = h.classes().collect();
    let class = LoadClass::new;
    assert_eq!(
        upper,
        vec![class(50.0, 3.0), class(100.0, 4.0), class(1250.0, 0.5)]
    );
    let mid: Vec<_> = h.with_class_value(ClassValue::Middle).classes().collect();
    assert_eq!(mid[0], class(25.0, 3.0));
    let lower: Vec<_> = h.with_class_value(ClassValue::Lower).classes().collect();
    assert_eq!(lower[2], class(1200.0, 0.5));
    let norm: Vec<_> = h.normalised(1250.0).collect();
    let ratio = |stress_ratio, cycles| NormalisedClass {
        stress_ratio,
        cycles,
    };
    assert_eq!(norm[2], ratio(1.0, 0.5));
    assert_eq!(norm[0], ratio(0.04, 3.0));
}

#[test]
fn merge_adds_class_by_class() {
    let mut a = StressHistogram::new(10.0, ClassValue::Middle).unwrap();
    let mut b = StressHistogram::new(10.0, ClassValue::Middle).unwrap();
    a.add(5.0, 1.0).unwrap();
    b.add(5.0, 2.0).unwrap();
    b.add(95.0, 7.0).unwrap();
    a.merge(&b).unwrap();
    assert_eq!(a.cycles()[0], 3.0);
    assert_eq!(a.cycles()[9], 7.0);
    let c = StressHistogram::new(20.0, ClassValue::Middle).unwrap();
    match a.merge(&c) {
        Err(Error::Incompatible { reason }) => {
            assert!(reason.contains("10") && reason.contains("20"))
        }
        other => panic!("{other:?}"),
    }
    // Counts read at other class values do not merge either.
    match a.merge(&b.with_class_value(ClassValue::Upper)) {
        Err(Error::Incompatible { reason }) => {
            assert!(
                reason.contains("Middle") && reason.contains("Upper"),
                "{reason}"
            )
        }
        other => panic!("{other:?}"),
    }
    let mut f = FlankSpectrum::new(10.0, ClassValue::Upper).unwrap();
    f.add(Flank::Coast, 15.0, 1.0).unwrap();
    assert_eq!(f.flank(Flank::Coast).total_cycles(), 1.0);
    assert_eq!(f.flank(Flank::Drive).total_cycles(), 0.0);
    let g = f.clone();
    f.merge(&g).unwrap();
    assert_eq!(f.coast.cycles()[1], 2.0);
}

#[test]
fn class_values_bracket_the_damage_and_equivalent_stress() {
    let c = WoehlerCurve::new(13.2, 5e7, 1400.0)
        .unwrap()
        .with_k_2(13.2)
        .unwrap();
    let mut h = StressHistogram::new(25.0, ClassValue::Lower).unwrap();
    let mut exact = 0.0;
    for i in 0..400 {
        let s = 600.0 + 3.7 * i as f64;
        h.add(s, 1e3).unwrap();
        exact += c.damage(s, 1e3).unwrap();
    }
    let lo = h.damage(&c);
    let mid = h.with_class_value(ClassValue::Middle).damage(&c);
    let hi = h.with_class_value(ClassValue::Upper).damage(&c);
    assert!(lo < mid && mid < hi, "{lo} {mid} {hi}");
    assert!(lo <= exact && exact <= hi, "{lo} {exact} {hi}");
    // A single class: the equivalent stress is the class stress.
    let mut one = StressHistogram::new(25.0, ClassValue::Upper).unwrap();
    one.add(1010.0, 5.0).unwrap();
    assert!((one.equivalent_stress_mpa(6.6) - 1025.0).abs() < 1e-9);
    assert_eq!(
        StressHistogram::new(1.0, ClassValue::Upper)
            .unwrap()
            .equivalent_stress_mpa(6.6),
        0.0
    );
}

#[test]
fn spectrum_damage_equals_the_summed_damage_of_its_entries_on_class_values() {
    let c = WoehlerCurve::new(13.2, 5e7, 1400.0)
        .unwrap()
        .with_k_2(25.4)
        .unwrap();
    let mut h = StressHistogram::new(20.0, ClassValue::Lower).unwrap();
    let mut sum = 0.0;
    for i in 30..160 {
        // Entries on class lower limits: the Lower class value is exact.
        let s = 20.0 * i as f64;
        let n = 1e4 / (1.0 + i as f64);
        h.add(s, n).unwrap();
        sum += c.damage(s, n).unwrap();
    }
    let d = h.damage(&c);
    assert!((d / sum - 1.0).abs() < 1e-13, "{d} vs {sum}");
}
