//! Every kind of bad input is an error naming the field (and the file, the
//! step, the value), never a panic.

use std::path::Path;

use lifedrive_fatigue::contact::{DynamicFactor, InfluenceFactors, dynamic_factor_din3990};
use lifedrive_fatigue::{
    Arrangement, Bearing, BearingKind, BearingLoadSpectrum, ClassValue, Error, GearPart,
    GearPartSpec, MinerRule, ServiceLife, StepDamage, StressHistogram, StressLaw, WoehlerCurve,
    fatigue_life,
};

fn sun_text() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/st1_sun.ron"
    ))
    .unwrap()
}

fn sun_spec() -> GearPartSpec {
    GearPart::from_ron_str(&sun_text(), Path::new("st1_sun.ron"))
        .unwrap()
        .spec()
        .clone()
}

/// An edit of a specification.
type Edit = fn(&mut GearPartSpec);

/// Builds a part and returns the error message, which must name `field`.
fn spec_error(spec: &GearPartSpec, field: &str) -> Error {
    let err = GearPart::from_spec(spec).expect_err("must be rejected");
    let msg = err.to_string();
    assert!(msg.contains(field), "`{msg}` does not name `{field}`");
    err
}

#[test]
fn negative_face_width() {
    let mut s = sun_spec();
    s.mesh.face_width_mm = -9.0;
    match spec_error(&s, "mesh.face_width_mm") {
        Error::InvalidField { value, .. } => assert_eq!(value, -9.0),
        e => panic!("{e:?}"),
    }
    s.mesh.face_width_mm = f64::NAN;
    spec_error(&s, "mesh.face_width_mm");
}

#[test]
fn helix_angle_of_ninety_degrees() {
    let mut s = sun_spec();
    s.mesh.helix_angle_deg = 90.0;
    let e = spec_error(&s, "mesh.helix_angle_deg");
    assert!(e.to_string().contains("90"), "{e}");
    s.mesh.helix_angle_deg = -5.0;
    spec_error(&s, "mesh.helix_angle_deg");
}

#[test]
fn other_bad_mesh_fields() {
    let cases: Vec<(Edit, &str)> = vec![
        (|s| s.mesh.normal_module_mm = 0.0, "mesh.normal_module_mm"),
        (
            |s| s.mesh.normal_pressure_angle_deg = 45.0,
            "mesh.normal_pressure_angle_deg",
        ),
        (|s| s.mesh.teeth_pinion = 3, "mesh.teeth_pinion"),
        (
            |s| s.mesh.profile_shift_wheel = 5.0,
            "mesh.profile_shift_wheel",
        ),
        (|s| s.mesh.rack.root_radius = -0.1, "mesh.rack.root_radius"),
        (
            |s| s.mesh.center_distance_mm = Some(20.0),
            "mesh.center_distance_mm",
        ),
        (
            |s| s.materials.pinion.poisson_ratio = 0.7,
            "materials.pinion.poisson_ratio",
        ),
        (
            |s| s.materials.wheel.sigma_hlim_mpa = -1.0,
            "materials.wheel.sigma_hlim_mpa",
        ),
        (
            |s| s.load_factors.dynamic_k_v = DynamicFactor::Given(0.9),
            "load_factors.dynamic_k_v",
        ),
        (
            |s| s.load_factors.application_k_a = f64::NAN,
            "load_factors.application_k_a",
        ),
        (
            |s| s.spectrum_class_width_mpa = 0.0,
            "spectrum_class_width_mpa",
        ),
        (|s| s.name = " ".to_string(), "name"),
        (|s| s.design_point = None, "design_point"),
    ];
    for (edit, field) in cases {
        let mut s = sun_spec();
        edit(&mut s);
        spec_error(&s, field);
    }
}

#[test]
fn infeasible_meshes_and_arrangements() {
    // Too short teeth: contact ratio below 1.
    let mut s = sun_spec();
    s.mesh.rack.addendum = 0.5;
    s.mesh.helix_angle_deg = 0.0;
    let e = spec_error(&s, "epsilon_alpha");
    assert!(matches!(e, Error::Infeasible { .. }), "{e:?}");
    // Ring teeth that break coaxiality, planets that cannot be spaced.
    let mut s = sun_spec();
    s.arrangement = Arrangement::PlanetarySun {
        planets: 3,
        ring_teeth: 90,
        load_sharing_k_gamma: 1.1,
    };
    spec_error(&s, "arrangement.ring_teeth");
    let mut s = sun_spec();
    s.arrangement = Arrangement::PlanetarySun {
        planets: 5,
        ring_teeth: 88,
        load_sharing_k_gamma: 1.1,
    };
    spec_error(&s, "arrangement.planets");
    let mut s = sun_spec();
    s.arrangement = Arrangement::PlanetarySun {
        planets: 3,
        ring_teeth: 88,
        load_sharing_k_gamma: 0.8,
    };
    spec_error(&s, "arrangement.load_sharing_k_gamma");
    let mut s = sun_spec();
    s.member = lifedrive_fatigue::Member::Wheel;
    spec_error(&s, "member");
    let mut s = sun_spec();
    s.arrangement = Arrangement::Parallel { partners: 0 };
    spec_error(&s, "arrangement.partners");
}

#[test]
fn methods_outside_their_validity() {
    // DIN 3990 simplified K_v at EM2's top speed (50 000 rpm): z1 v/100 > 10 m/s.
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/st2_pinion.ron"
    ))
    .unwrap();
    let mut s = GearPart::from_ron_str(&text, Path::new("st2_pinion.ron"))
        .unwrap()
        .spec()
        .clone();
    s.load_factors.dynamic_k_v = DynamicFactor::Din3990Simplified { quality: 6 };
    s.design_point = Some(lifedrive_fatigue::DesignPoint {
        speed_rad_s: 50_000.0 * std::f64::consts::TAU / 60.0,
        torque_nm: 20.0,
    });
    match GearPart::from_spec(&s) {
        Err(Error::OutOfValidity { method, reason }) => {
            assert!(method.contains("DIN 3990"));
            assert!(reason.contains("10 m/s"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    s.load_factors.dynamic_k_v = DynamicFactor::Din3990Simplified { quality: 4 };
    spec_error(&s, "load_factors.dynamic_k_v.quality");
    let g = s.mesh.derive("").unwrap();
    assert!(matches!(
        dynamic_factor_din3990(&g, 6, f64::NAN, 100.0),
        Err(Error::OutOfValidity { .. })
    ));
    // Bad oil data.
    let mut s = sun_spec();
    s.pitting.influence = InfluenceFactors::Iso6336 {
        nu40_mm2_s: -3.0,
        roughness_rz_um: 2.0,
    };
    spec_error(&s, "pitting.influence.nu40_mm2_s");
    let mut s = sun_spec();
    s.pitting.influence = InfluenceFactors::Given {
        z_l: 2.0,
        z_v: 1.0,
        z_r: 1.0,
        z_w: 1.0,
        z_x: 1.0,
    };
    spec_error(&s, "pitting.influence.z_l");
    // A three-segment life line is no two-slope curve.
    let mut s = sun_spec();
    s.pitting.line = lifedrive_fatigue::PittingLifeLine::LimitedPitting;
    assert!(matches!(
        GearPart::from_spec(&s),
        Err(Error::OutOfValidity { .. })
    ));
}

#[test]
fn non_positive_slopes_and_bad_curves() {
    for (k, field) in [(0.0, "k_1"), (-2.0, "k_1"), (f64::NAN, "k_1")] {
        let e = WoehlerCurve::new(k, 5e7, 1400.0).unwrap_err();
        assert!(e.to_string().contains(field), "{e}");
    }
    assert!(
        WoehlerCurve::new(13.0, 0.0, 1400.0)
            .unwrap_err()
            .to_string()
            .contains("nd_cycles")
    );
    assert!(
        WoehlerCurve::new(13.0, 5e7, -1.0)
            .unwrap_err()
            .to_string()
            .contains("sd_mpa")
    );
    let c = WoehlerCurve::new(13.0, 5e7, 1400.0).unwrap();
    for k in [0.0, -1.0, f64::NAN] {
        assert!(c.with_k_2(k).unwrap_err().to_string().contains("k_2"));
    }
    assert!(c.with_k_2(f64::INFINITY).is_ok());
    let e = c.with_miner(MinerRule::IsoLongLife).unwrap_err();
    assert!(e.to_string().contains("long-life"), "{e}");
    assert!(
        c.with_static_limit(1000.0)
            .unwrap_err()
            .to_string()
            .contains("static_mpa")
    );
    assert!(
        c.with_scatter(Some(0.5), None, 0.5)
            .unwrap_err()
            .to_string()
            .contains("tn")
    );
    assert!(
        c.with_scatter(None, None, 1.0)
            .unwrap_err()
            .to_string()
            .contains("failure_probability")
    );
    assert!(c.transform_to_failure_probability(0.0).is_err());
    assert!(
        StepDamage::new(&c, StressLaw::Sqrt { coefficient: 0.0 }, 1.0)
            .unwrap_err()
            .to_string()
            .contains("stress_coefficient")
    );
    assert!(
        StepDamage::new(&c, StressLaw::Linear { coefficient: 1.0 }, f64::NAN)
            .unwrap_err()
            .to_string()
            .contains("cycles_per_rad")
    );
}

#[test]
fn nan_torque_speed_and_bad_durations() {
    let sun = GearPart::from_spec(&sun_spec()).unwrap();
    let mut rec = sun.recorder();
    rec.record(10.0, 100.0, 1.0).unwrap();
    match rec.record(f64::NAN, 100.0, 1.0) {
        Err(Error::InvalidStep {
            step, field, value, ..
        }) => {
            assert_eq!(step, 1);
            assert_eq!(field, "torque_nm");
            assert!(value.is_nan());
        }
        other => panic!("{other:?}"),
    }
    let e = rec.record(5.0, f64::INFINITY, 1.0).unwrap_err();
    assert!(
        e.to_string().contains("step 1") && e.to_string().contains("speed_rad_s"),
        "{e}"
    );
    let e = rec.record(5.0, 10.0, -1.0).unwrap_err();
    assert!(e.to_string().contains("dt_s"), "{e}");
    // Nothing bad was recorded.
    assert_eq!(rec.steps(), 1);
    let e = rec
        .record_series([(1.0, 1.0, 1.0), (f64::NAN, 1.0, 1.0)])
        .unwrap_err();
    assert!(e.to_string().contains("step 2"), "{e}");
    let e = sun
        .pitting_step()
        .checked_increment(7, f64::NAN, 1.0, 1.0)
        .unwrap_err();
    assert!(
        e.to_string().contains("step 7") && e.to_string().contains("torque_nm"),
        "{e}"
    );
    assert!(
        sun.pitting_step()
            .checked_increment(7, -3.0, 1.0, 1.0)
            .is_ok()
    );
    // The unchecked hot path propagates NaN instead of failing.
    assert!(sun.pitting_step().increment(f64::NAN, 1.0, 1.0).is_nan());
}

#[test]
fn ron_errors_name_file_line_and_field() {
    let file = Path::new("maps/speed4e/broken.ron");
    // Missing field.
    let text = sun_text().replace("    name: \"st1_sun\",\n", "");
    match GearPart::from_ron_str(&text, file) {
        Err(e @ Error::Parse { .. }) => {
            let m = e.to_string();
            assert!(m.starts_with("maps/speed4e/broken.ron:"), "{m}");
            assert!(m.contains("name"), "{m}");
        }
        other => panic!("{other:?}"),
    }
    // Unknown field, with its line.
    let text = sun_text().replace("teeth_pinion: 20,", "teeth_pinion: 20, teeth_sun: 3,");
    match GearPart::from_ron_str(&text, file) {
        Err(Error::Parse { line, message, .. }) => {
            assert!(message.contains("teeth_sun"), "{message}");
            let expected = sun_text()
                .lines()
                .position(|l| l.contains("teeth_pinion"))
                .unwrap()
                + 1;
            assert_eq!(line, expected);
        }
        other => panic!("{other:?}"),
    }
    // Wrong type.
    let text = sun_text().replace("planets: 3", "planets: \"three\"");
    assert!(matches!(
        GearPart::from_ron_str(&text, file),
        Err(Error::Parse { .. })
    ));
    // Parses, but fails validation: the file and the field are named.
    let text = sun_text().replace("face_width_mm: 9.0", "face_width_mm: -2.0");
    let e = GearPart::from_ron_str(&text, file).unwrap_err();
    let m = e.to_string();
    assert!(
        m.starts_with("maps/speed4e/broken.ron:12:24: `mesh.face_width_mm` = -2"),
        "{m}"
    );
    // A file that is not there.
    let e = GearPart::load_ron("/nonexistent/st9.ron").unwrap_err();
    assert!(matches!(e, Error::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/st9.ron"));
}

#[test]
fn sets_lives_spectra_and_bearings() {
    assert!(matches!(
        ServiceLife::of(Vec::<(String, f64)>::new()),
        Err(Error::EmptySet)
    ));
    let e = ServiceLife::of([("a", 1.0), ("b", f64::NAN)]).unwrap_err();
    assert!(e.to_string().contains("parts[1].life (b)"), "{e}");
    assert!(
        fatigue_life(0.0, 1.0)
            .unwrap_err()
            .to_string()
            .contains("history_length")
    );
    assert!(
        fatigue_life(1.0, -1.0)
            .unwrap_err()
            .to_string()
            .contains("damage")
    );
    assert_eq!(fatigue_life(1.0, 0.0).unwrap(), f64::INFINITY);
    assert!(
        StressHistogram::new(-1.0, ClassValue::Upper)
            .unwrap_err()
            .to_string()
            .contains("class_width_mpa")
    );
    let mut h = StressHistogram::new(1.0, ClassValue::Upper).unwrap();
    assert!(
        h.add(f64::NAN, 1.0)
            .unwrap_err()
            .to_string()
            .contains("stress_mpa")
    );
    assert!(h.add(1.0, -1.0).unwrap_err().to_string().contains("cycles"));
    assert!(h.add(1e9, 1.0).is_err());
    assert!(
        Bearing::new(BearingKind::Ball, 0.0)
            .unwrap_err()
            .to_string()
            .contains("dynamic_load_rating_n")
    );
    let b = Bearing::new(BearingKind::Ball, 10_000.0).unwrap();
    let mut s = BearingLoadSpectrum::new(b);
    assert!(
        s.add(-5.0, 10.0, 1.0)
            .unwrap_err()
            .to_string()
            .contains("load_n")
    );
    assert!(
        s.add(5.0, f64::NAN, 1.0)
            .unwrap_err()
            .to_string()
            .contains("speed_rad_s")
    );
    assert!(
        s.add(f64::NAN, 1.0, 1.0)
            .unwrap_err()
            .to_string()
            .contains("load_n")
    );
    // A design point at standstill cannot give Z_v.
    let mut spec = sun_spec();
    spec.design_point = Some(lifedrive_fatigue::DesignPoint {
        speed_rad_s: 0.0,
        torque_nm: 28.0,
    });
    spec_error(&spec, "design_point.speed_rad_s");
    assert!(
        b.step_damage(0.0, 1.0)
            .unwrap_err()
            .to_string()
            .contains("load_per_torque_n_per_nm")
    );
    // Recorders of different parts do not merge.
    let sun = GearPart::from_spec(&sun_spec()).unwrap();
    let mut other = sun_spec();
    other.name = "other".to_string();
    let other = GearPart::from_spec(&other).unwrap();
    let mut a = sun.recorder();
    let e = a.merge(&other.recorder()).unwrap_err();
    assert!(
        e.to_string().contains("st1_sun") && e.to_string().contains("other"),
        "{e}"
    );
}
