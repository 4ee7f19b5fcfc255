//! The API an outside user meets: load classes, refusals of bad numbers with the index of the
//! bad class, monotonicity of the damage, the one default Miner variant, serialisation.

use lifedrive_fatigue::{
    BelowKnee, ClassValue, CurveOptions, Error, LoadClass, MinerRule, StressHistogram, WoehlerCurve,
};
use proptest::prelude::*;

const MINERS: [MinerRule; 4] = [
    MinerRule::Original,
    MinerRule::Elementary,
    MinerRule::Haibach,
    MinerRule::IsoLongLife,
];

fn curve(miner: MinerRule) -> WoehlerCurve {
    WoehlerCurve::new(13.22, 5e7, 1400.0)
        .unwrap()
        .with_long_life_slope(32.6)
        .unwrap()
        .with_miner(miner)
        .unwrap()
}

/// A value a damage function must refuse.
fn bad() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        -1e300..-1e-300f64,
    ]
}

/// The index, field and value an error names.
fn named(e: &Error) -> (Option<usize>, &'static str, f64) {
    match e {
        Error::InvalidClass {
            index,
            field,
            value,
            ..
        } => (*index, *field, *value),
        other => panic!("expected InvalidClass, got {other:?}"),
    }
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits()
}

#[test]
fn one_default_miner_variant() {
    assert_eq!(MinerRule::default(), MinerRule::Elementary);
    assert_eq!(CurveOptions::default().miner, MinerRule::Elementary);
    let c = WoehlerCurve::new(6.6, 5e7, 1500.0).unwrap();
    assert_eq!(c.miner(), Some(MinerRule::default()));
    assert_eq!(c.k_2(), c.k_1());
    // Below the knee the default still damages, as the optimiser must see.
    assert!(c.damage(1000.0, 1.0).unwrap() > 0.0);
}

#[test]
fn refusals_name_the_class_the_field_and_the_value() {
    let c = curve(MinerRule::Elementary);
    let classes = [
        LoadClass::new(1500.0, 10.0),
        LoadClass::new(1600.0, -3.0),
        LoadClass::new(f64::NAN, 1.0),
    ];
    let e = c.damage_of_classes(classes).unwrap_err();
    assert_eq!(named(&e), (Some(1), "cycles", -3.0));
    assert_eq!(
        e.to_string(),
        "class 1: `cycles` = -3 is invalid: expected a finite number of cycles >= 0"
    );
    let e = c.damage_of_classes(&classes[2..]).unwrap_err();
    assert!(
        e.to_string().starts_with("class 0: `stress_mpa` = NaN"),
        "{e}"
    );
    let e = c.cycles(-1.0).unwrap_err();
    assert_eq!(
        e.to_string(),
        "`stress_mpa` = -1 is invalid: expected a finite stress amplitude >= 0"
    );
    let e = c.life_of_classes(&classes[..1], 0.0).unwrap_err();
    assert!(e.to_string().contains("history_length"), "{e}");
    assert_eq!(
        c.life_of_classes(&classes[..1], 2.0).unwrap(),
        2.0 / c.damage(1500.0, 10.0).unwrap()
    );
}

#[test]
fn curves_round_trip_through_ron() {
    let iso = curve(MinerRule::IsoLongLife)
        .with_static_limit(2240.0)
        .unwrap()
        .with_scatter(None, Some(1.2), 0.5)
        .unwrap()
        .transform_to_failure_probability(0.01)
        .unwrap();
    let direct = WoehlerCurve::new(5.0, 1e6, 100.0)
        .unwrap()
        .with_k_2(f64::INFINITY)
        .unwrap();
    for c in MINERS.map(curve).into_iter().chain([iso, direct]) {
        let text = ron::to_string(&c).unwrap();
        let back: WoehlerCurve = ron::from_str(&text).unwrap();
        assert_eq!(back, c, "{text}");
        assert!(same(back.k_2(), c.k_2()) && same(back.sd_mpa(), c.sd_mpa()));
    }
    // The variant is written by name, the directly given slope as a slope.
    let text = ron::to_string(&curve(MinerRule::Haibach)).unwrap();
    assert!(text.contains("below_knee:Miner(Haibach)"), "{text}");
    let text = ron::to_string(&direct).unwrap();
    assert!(text.contains("below_knee:Slope(inf)"), "{text}");
    // A hand-written curve: scatter and probability may be left out; it is validated.
    let c: WoehlerCurve =
        ron::from_str("(k_1: 6.6, nd_cycles: 5e7, sd_mpa: 1500.0, below_knee: Miner(Original))")
            .unwrap();
    assert_eq!(c.k_2(), f64::INFINITY);
    let e = ron::from_str::<WoehlerCurve>(
        "(k_1: -6.6, nd_cycles: 5e7, sd_mpa: 1500.0, below_knee: Miner(Original))",
    )
    .unwrap_err();
    assert!(e.to_string().contains("k_1"), "{e}");
    let e = ron::from_str::<WoehlerCurve>(
        "(k_1: 6.6, nd_cycles: 5e7, sd_mpa: 1500.0, below_knee: Miner(IsoLongLife))",
    )
    .unwrap_err();
    assert!(e.to_string().contains("long-life"), "{e}");
    // And the Miner rule alone.
    for m in MINERS {
        let back: MinerRule = ron::from_str(&ron::to_string(&m).unwrap()).unwrap();
        assert_eq!(back, m);
    }
    let b: BelowKnee = ron::from_str("Slope(7.5)").unwrap();
    assert_eq!(b, BelowKnee::Slope(7.5));
}

proptest! {
    /// Every damage and life function refuses NaN, infinities and negative numbers, naming
    /// the index of the class and the value.
    #[test]
    fn bad_numbers_are_refused_with_their_index(
        good in prop::collection::vec((0.0..3000.0f64, 0.0..1e9f64), 0..8),
        at in 0usize..8,
        value in bad(),
        in_stress in any::<bool>(),
        miner in 0usize..4,
    ) {
        let c = curve(MINERS[miner]);
        let mut classes: Vec<LoadClass> =
            good.iter().map(|&(s, n)| LoadClass::new(s, n)).collect();
        let at = at.min(classes.len());
        let (s, n) = if in_stress { (value, 1.0) } else { (1500.0, value) };
        classes.insert(at, LoadClass::new(s, n));
        let field = if in_stress { "stress_mpa" } else { "cycles" };
        let (i, f, v) = named(&c.damage_of_classes(&classes).unwrap_err());
        prop_assert_eq!((i, f), (Some(at), field));
        prop_assert!(same(v, value));
        let (i, f, _) = named(&c.damage(s, n).unwrap_err());
        prop_assert_eq!((i, f), (None, field));
        prop_assert!(c.life_of_classes(&classes, 1.0).is_err());
        if in_stress {
            prop_assert!(c.cycles(value).is_err());
            prop_assert!(c.damage_per_cycle(value).is_err());
        } else {
            prop_assert!(c.stress_mpa(value).is_err());
        }
        let mut h = StressHistogram::new(10.0, ClassValue::Upper).unwrap();
        prop_assert!(h.add(s, n).is_err());
        prop_assert_eq!(h.total_cycles(), 0.0);
    }

    /// Damage never decreases with the stress or the cycles of a class, under every variant.
    #[test]
    fn damage_is_non_decreasing_in_stress_and_cycles(
        s in 0.0..4000.0f64,
        ds in 0.0..2000.0f64,
        n in 0.0..1e10f64,
        dn in 0.0..1e10f64,
        miner in 0usize..4,
    ) {
        let c = curve(MINERS[miner]);
        let d = c.damage(s, n).unwrap();
        prop_assert!(d >= 0.0);
        prop_assert!(d <= c.damage(s + ds, n).unwrap());
        prop_assert!(d <= c.damage(s, n + dn).unwrap());
        // So is the damage of a collective, and its life does not grow.
        let one = [LoadClass::new(s, n), LoadClass::new(0.5 * s, n)];
        let more = [LoadClass::new(s + ds, n + dn), LoadClass::new(0.5 * s, n)];
        let (d1, d2) = (c.damage_of_classes(one).unwrap(), c.damage_of_classes(more).unwrap());
        prop_assert!(d1 <= d2);
        prop_assert!(c.life_of_classes(more, 1.0).unwrap() <= c.life_of_classes(one, 1.0).unwrap());
    }
}
