//! The two Speed4E parts as designed (`tests/fixtures/`, the design face widths of
//! docs/fatigue.md) satisfy its design rules (rated torque just below the pitting knee, peak
//! torque in the finite-life range below the static limit), and the figures quoted there are
//! asserted here so the page stays true. The committed parts of `maps/speed4e/` are the same
//! parts with calibrated face widths (docs/calibration.md): they load, and differ from the
//! design only in that one knob.

use std::f64::consts::TAU;

use lifedrive_fatigue::{GearPart, MinerRule, ZBetaConvention};

fn part(name: &str) -> GearPart {
    GearPart::load_ron(format!(
        "{}/tests/fixtures/{name}.ron",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

fn near(name: &str, value: f64, reference: f64, tol: f64) {
    assert!(
        (value - reference).abs() <= tol,
        "{name}: {value} vs {reference}"
    );
}

#[test]
fn st1_sun_design_rules_and_documented_figures() {
    let p = part("st1_sun");
    let c = p.pitting_curve();
    let (rated, max) = (28.0, 60.0);
    let s_rated = p.contact_stress_mpa(rated);
    let s_max = p.contact_stress_mpa(max);
    assert!(s_rated <= c.sd_mpa() && s_rated >= 0.95 * c.sd_mpa());
    assert!(s_max > c.sd_mpa() && s_max < c.static_limit_mpa());
    assert_eq!(
        p.contact_factors().z_beta_convention,
        ZBetaConvention::Din3990
    );
    assert_eq!(c.k_2(), c.k_1(), "elementary Miner");
    let f = p.contact_factors();
    let g = p.geometry();
    near("d_1", g.reference_diameter_mm[0], 20.706, 5e-4);
    near("eps_alpha", g.transverse_contact_ratio, 1.546, 5e-4);
    near("eps_beta", g.overlap_ratio, 0.741, 5e-4);
    near("Z_H", f.z_h, 2.4247, 5e-5);
    near("Z_E", f.z_e, 189.81, 5e-3);
    near("Z_eps", f.z_eps, 0.831, 5e-4);
    near("Z_beta", f.z_beta, 0.983, 5e-4);
    near("Z_B", f.z_b, 1.016, 5e-4);
    near("Z_L", p.pitting_strength().z_l, 0.921, 5e-4);
    near("Z_v", p.pitting_strength().z_v, 1.017, 5e-4);
    near("Z_R", p.pitting_strength().z_r, 0.993, 5e-4);
    near("S_D", c.sd_mpa(), 1395.3, 0.05);
    near("static", c.static_limit_mpa(), 2232.5, 0.05);
    near("sigma_H(28)", s_rated, 1360.4, 0.05);
    near("sigma_H(60)", s_max, 1991.4, 0.05);
    near("knee torque", p.knee_torque_nm(), 29.46, 5e-3);
    near("static torque", p.static_torque_nm(), 75.41, 5e-3);
    near("N(60)", c.cycles(s_max).unwrap(), 4.53e5, 5e3);
    near(
        "cycles per rev",
        p.load_cycles().per_input_revolution(),
        2.4444,
        5e-5,
    );
    let root = p.bending().unwrap();
    near("Y_F", root.factors().form.y_f, 1.536, 5e-4);
    near("Y_S", root.factors().form.y_s, 1.846, 5e-4);
    near("Y_beta", root.factors().y_beta, 0.907, 5e-4);
    near(
        "sigma_F(28)",
        p.root_stress_mpa(rated).unwrap(),
        403.1,
        0.05,
    );
    near("sigma_F(60)", p.root_stress_mpa(max).unwrap(), 863.7, 0.05);
    assert!(p.root_stress_mpa(max).unwrap() < root.curve().sd_mpa());
}

#[test]
fn st2_pinion_design_rules_and_documented_figures() {
    let p = part("st2_pinion");
    let c = p.pitting_curve();
    let (rated, max) = (27.0, 43.0);
    let s_rated = p.contact_stress_mpa(rated);
    let s_max = p.contact_stress_mpa(max);
    assert!(s_rated <= c.sd_mpa() && s_rated >= 0.95 * c.sd_mpa());
    assert!(s_max > c.sd_mpa() && s_max < c.static_limit_mpa());
    let f = p.contact_factors();
    let g = p.geometry();
    near("d_1", g.reference_diameter_mm[0], 24.476, 5e-4);
    near("eps_alpha", g.transverse_contact_ratio, 1.557, 5e-4);
    near("eps_beta", g.overlap_ratio, 1.198, 5e-4);
    near("Z_H", f.z_h, 2.3713, 5e-5);
    near("Z_eps", f.z_eps, 0.801, 5e-4);
    near("Z_beta", f.z_beta, 0.969, 5e-4);
    near("Z_B", f.z_b, 1.0, 1e-12);
    near("Z_v", p.pitting_strength().z_v, 1.036, 5e-4);
    near("Z_R", p.pitting_strength().z_r, 1.003, 5e-4);
    near("S_D", c.sd_mpa(), 1435.5, 0.05);
    near("static", c.static_limit_mpa(), 2296.7, 0.05);
    near("sigma_H(27)", s_rated, 1410.7, 0.05);
    near("sigma_H(43)", s_max, 1780.2, 0.05);
    near("knee torque", p.knee_torque_nm(), 27.96, 5e-3);
    near("N(43)", c.cycles(s_max).unwrap(), 2.90e6, 1e4);
    assert_eq!(p.load_cycles().per_input_revolution(), 1.0);
    let root = p.bending().unwrap();
    near("Y_F", root.factors().form.y_f, 1.328, 5e-4);
    near("Y_S", root.factors().form.y_s, 1.959, 5e-4);
    near(
        "sigma_F(27)",
        p.root_stress_mpa(rated).unwrap(),
        623.9,
        0.05,
    );
    near("sigma_F(43)", p.root_stress_mpa(max).unwrap(), 993.7, 0.05);
}

#[test]
fn zbeta_convention_changes_stress_by_the_expected_ratio() {
    let base = part("st2_pinion");
    let mut spec = base.spec().clone();
    spec.z_beta = ZBetaConvention::Iso2006;
    let iso = GearPart::from_spec(&spec).unwrap();
    let ratio = iso.contact_stress_mpa(27.0) / base.contact_stress_mpa(27.0);
    // 1/sqrt(cos) over sqrt(cos) = 1/cos 20 deg = 1.064.
    assert!((ratio - 1.0 / 20f64.to_radians().cos()).abs() < 1e-12);
}

#[test]
fn part_load_increments_have_the_paper_s_order() {
    // Not a calibration, only a scale check of the per-second increments at
    // 8000 rpm and part load: between 1e-13 and 1e-6, the order the paper's
    // life (1.87e5 km) and weights imply (docs/fatigue.md).
    let p = part("st1_sun");
    let w = 8000.0 * TAU / 60.0;
    for t in [5.0, 10.0, 20.0] {
        let d = p.pitting_step().increment(t, w, 1.0);
        assert!(d > 1e-13 && d < 1e-5, "{t} N m: {d:e}");
    }
    // The figures of docs/fatigue.md §9 (one second at 8000 rpm).
    for (t, d) in [
        (5.0, 5.27e-11),
        (10.0, 5.16e-9),
        (20.0, 5.04e-7),
        (28.0, 4.66e-6),
    ] {
        let got = p.pitting_step().increment(t, w, 1.0);
        assert!((got / d - 1.0).abs() < 5e-3, "{t} N m: {got:e} vs {d:e}");
    }
    // And of §3: the Miner variants at 10 N m.
    for (miner, d) in [
        (MinerRule::Haibach, 7.0e-12),
        (MinerRule::IsoLongLife, 1.47e-13),
    ] {
        let mut spec = p.spec().clone();
        spec.pitting.curve.miner = miner;
        let q = GearPart::from_spec(&spec).unwrap();
        let got = q.pitting_step().increment(10.0, w, 1.0);
        assert!((got / d - 1.0).abs() < 1e-2, "{miner:?}: {got:e} vs {d:e}");
    }
    let st2 = part("st2_pinion");
    let (ph, rb) = (
        st2.pitting_step().increment(20.0, w, 1.0),
        st2.bending().unwrap().step().increment(20.0, w, 1.0),
    );
    assert!(
        (ph / 2.91e-7 - 1.0).abs() < 5e-3 && (rb / 5.24e-8 - 1.0).abs() < 5e-3,
        "{ph:e} {rb:e}"
    );
    // Original Miner gives nothing below the knee: no signal for an optimiser.
    let mut spec = p.spec().clone();
    spec.pitting.curve.miner = MinerRule::Original;
    let orig = GearPart::from_spec(&spec).unwrap();
    assert_eq!(orig.pitting_step().increment(20.0, w, 1.0), 0.0);
    assert!(orig.pitting_step().increment(40.0, w, 1.0) > 0.0);
}

#[test]
fn committed_parts_are_the_designs_with_calibrated_face_widths() {
    for name in ["st1_sun", "st2_pinion"] {
        let committed = GearPart::load_ron(format!(
            "{}/../../maps/speed4e/{name}.ron",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap();
        let design = part(name);
        let width = committed.spec().mesh.face_width_mm;
        assert!(width > 0.0 && width != design.spec().mesh.face_width_mm);
        let recalibrated = design.with_face_width(width).unwrap();
        assert_eq!(recalibrated.spec(), committed.spec(), "{name}");
    }
}
