//! Woehler curves and Miner's rule: identities of pyLife's `WoehlerCurve`
//! and of the gear curve constructors.

use lifedrive_fatigue::contact::PittingStrength;
use lifedrive_fatigue::sn::normal_quantile;
use lifedrive_fatigue::{
    BendingLifeLine, BendingSpec, BendingStrength, CurveOptions, GearPart, LoadClass, MinerRule,
    PittingLifeLine, StaticConvention, WoehlerCurve,
};

fn rel(name: &str, value: f64, reference: f64, tol: f64) {
    let r = (value / reference - 1.0).abs();
    assert!(r <= tol, "{name}: {value} vs {reference}: {r:e} > {tol:e}");
}

fn sun() -> GearPart {
    GearPart::load_ron(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/st1_sun.ron"
    ))
    .unwrap()
}

#[test]
fn basquin_identities() {
    // The crate's one default is elementary Miner (pyLife's is original: no damage below
    // the knee); the identities below are those of the original variant.
    let d = WoehlerCurve::new(13.22, 5e7, 1400.0).unwrap();
    assert_eq!(d.miner(), Some(MinerRule::Elementary));
    assert_eq!(d.k_2(), 13.22);
    let c = d.with_miner(MinerRule::Original).unwrap();
    assert_eq!(c.miner(), Some(MinerRule::Original));
    assert_eq!(c.k_2(), f64::INFINITY);
    assert_eq!(c.with_k_2(20.0).unwrap().miner(), None);
    assert_eq!(c.cycles(1400.0).unwrap(), 5e7);
    assert_eq!(c.cycles(1399.0).unwrap(), f64::INFINITY);
    assert_eq!(c.damage(1000.0, 1e9).unwrap(), 0.0);
    rel(
        "N(2 S_D)",
        c.cycles(2800.0).unwrap(),
        5e7 * 2f64.powf(-13.22),
        1e-14,
    );
    rel(
        "damage(n)",
        c.damage(2000.0, 123.0).unwrap(),
        123.0 / c.cycles(2000.0).unwrap(),
        1e-15,
    );
    // The inverse.
    for s in [1400.0, 1700.0, 2600.0] {
        rel(
            "S(N(S))",
            c.stress_mpa(c.cycles(s).unwrap()).unwrap(),
            s,
            1e-12,
        );
    }
    assert_eq!(c.stress_mpa(1e12).unwrap(), 1400.0);
    assert_eq!(c.cycles(0.0).unwrap(), f64::INFINITY);
    assert_eq!(c.damage_per_cycle(0.0).unwrap(), 0.0);
    let classes = [
        LoadClass::new(1500.0, 10.0),
        LoadClass::new(2000.0, 3.0),
        LoadClass::new(900.0, 1e6),
    ];
    rel(
        "damage of classes",
        c.damage_of_classes(classes).unwrap(),
        10.0 / c.cycles(1500.0).unwrap() + 3.0 / c.cycles(2000.0).unwrap(),
        1e-15,
    );
}

#[test]
fn miner_variants_set_k_2() {
    let c = WoehlerCurve::new(13.22, 5e7, 1400.0).unwrap();
    assert_eq!(
        c.with_miner(MinerRule::Original).unwrap().k_2(),
        f64::INFINITY
    );
    assert_eq!(c.with_miner(MinerRule::Elementary).unwrap().k_2(), 13.22);
    rel(
        "Haibach",
        c.with_miner(MinerRule::Haibach).unwrap().k_2(),
        25.44,
        1e-12,
    );
    assert_eq!(MinerRule::default(), MinerRule::Elementary);
    let e = c.with_miner(MinerRule::Elementary).unwrap();
    rel(
        "elementary below",
        e.cycles(700.0).unwrap(),
        5e7 * 2f64.powf(13.22),
        1e-14,
    );
    let h = c.with_miner(MinerRule::Haibach).unwrap();
    rel(
        "Haibach below",
        h.cycles(700.0).unwrap(),
        5e7 * 2f64.powf(25.44),
        1e-14,
    );
    // Above the knee every variant is the same line.
    for rule in [
        MinerRule::Original,
        MinerRule::Elementary,
        MinerRule::Haibach,
    ] {
        assert_eq!(
            c.with_miner(rule).unwrap().cycles(1800.0).unwrap(),
            c.cycles(1800.0).unwrap()
        );
    }
}

#[test]
fn flank_pitting_curve_of_the_sun() {
    let p = sun();
    let c = p.pitting_curve();
    // k_1 = ln 500 / ln 1.6 = 13.22 in stress, knee at 5e7, static 1.6 S_D at 1e5.
    rel("k_1", c.k_1(), 500f64.ln() / 1.6f64.ln(), 1e-14);
    assert_eq!(c.nd_cycles(), 5e7);
    rel("static", c.static_limit_mpa(), 1.6 * c.sd_mpa(), 1e-14);
    rel("static cycles", c.static_cycles(), 1e5, 1e-12);
    rel(
        "S_D",
        c.sd_mpa(),
        p.pitting_strength().endurance_mpa(),
        1e-15,
    );
    assert_eq!(c.k_2(), c.k_1(), "RON says Elementary");
    // The ISO long-life slope: 0.85 at 1e10 from the knee at 5e7.
    rel(
        "long-life k",
        c.long_life_slope().unwrap(),
        200f64.ln() / (1.0 / 0.85f64).ln(),
        1e-14,
    );
    rel(
        "long-life k ~ 32.6",
        c.long_life_slope().unwrap(),
        32.6,
        1e-3,
    );
    let iso = c.with_miner(MinerRule::IsoLongLife).unwrap();
    rel(
        "Z_NT at 1e10",
        iso.stress_mpa(1e10).unwrap() / iso.sd_mpa(),
        0.85,
        1e-12,
    );
    assert!(c.is_overload(1.61 * c.sd_mpa()));
    assert!(!c.is_overload(1.59 * c.sd_mpa()));
}

#[test]
fn static_convention_with_unity_influence_factors() {
    let p = sun();
    let s: &PittingStrength = p.pitting_strength();
    let c = WoehlerCurve::flank_pitting(
        s,
        PittingLifeLine::CaseHardened,
        CurveOptions {
            miner: MinerRule::Elementary,
            static_convention: StaticConvention::UnityInfluenceFactors,
        },
    )
    .unwrap();
    rel(
        "static",
        c.static_limit_mpa(),
        1.6 * s.sigma_hlim_mpa,
        1e-14,
    );
    rel("k_1", c.k_1(), 500f64.ln() / (1.6 / s.z_lvr()).ln(), 1e-12);
    // With Z_LvR = 0.94 this is the 11.7 of ISO 6336-2 Method B.
    rel(
        "11.7 at Z_LvR 0.94",
        500f64.ln() / (1.6f64 / 0.94).ln(),
        11.68,
        1e-3,
    );
}

#[test]
fn bending_curve() {
    let spec = BendingSpec::default();
    let s = BendingStrength::new(500.0, &spec, "bending").unwrap();
    assert_eq!(s.sigma_fe_mpa(), 1000.0);
    let c = WoehlerCurve::root_bending(&s, BendingLifeLine::CaseHardened, CurveOptions::default())
        .unwrap();
    assert_eq!(c.nd_cycles(), 3e6);
    rel("k_F", c.k_1(), 3000f64.ln() / 2.5f64.ln(), 1e-14);
    rel("k_F ~ 8.74", c.k_1(), 8.738, 1e-4);
    rel("static", c.static_limit_mpa(), 2500.0, 1e-14);
    rel("long-life k", c.long_life_slope().unwrap(), 49.91, 1e-3);
}

#[test]
fn failure_probability_transform() {
    // With no scatter the transform is the identity.
    let c = WoehlerCurve::new(8.0, 1e6, 500.0).unwrap();
    let t = c.transform_to_failure_probability(0.01).unwrap();
    assert_eq!(t.sd_mpa(), 500.0);
    assert_eq!(t.nd_cycles(), 1e6);
    // With TS: S_D(10 %) = S_D(50 %) / sqrt(TS) since s_T = log10(T)/(2 z_0.9).
    let c = c.with_scatter(None, Some(1.25), 0.5).unwrap();
    rel("TN = TS^k", c.tn(), 1.25f64.powf(8.0), 1e-14);
    let t = c.transform_to_failure_probability(0.1).unwrap();
    rel("S_D 10 %", t.sd_mpa(), 500.0 / 1.25f64.sqrt(), 1e-9);
    let t9 = c.transform_to_failure_probability(0.9).unwrap();
    rel("S_D 90 %", t9.sd_mpa(), 500.0 * 1.25f64.sqrt(), 1e-9);
    // Consistent scatter (TN = TS^k) leaves N_D in place, as in pyLife.
    rel("N_D", t.nd_cycles(), 1e6, 1e-9);
    assert_eq!(t.failure_probability(), 0.1);
    // And back.
    let back = t.transform_to_failure_probability(0.5).unwrap();
    rel("round trip", back.sd_mpa(), 500.0, 1e-12);
    rel(
        "z(0.1)",
        normal_quantile(0.1),
        -1.281_551_565_544_600_4,
        1e-8,
    );
}
