//! A bad or implausible value of a gear-part file is reported at its own line and column,
//! naming the field and the admissible range.

use std::path::Path;

use lifedrive_fatigue::{Error, GearPart};
use lifedrive_load::LoadOptions;

fn sun() -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/st1_sun.ron"),
    )
    .unwrap()
}

/// Replaces `from` by `to` in the fixture, loads it and checks the error is at the line and
/// column of the replacement and has each of `words`.
fn check(from: &str, to: &str, words: &[&str]) -> Error {
    let text = sun();
    let at = text.find(from).unwrap();
    let line = text[..at].matches('\n').count() + 1;
    let column = at - text[..at].rfind('\n').map_or(0, |k| k + 1) + 1;
    let file = Path::new("st1_sun.ron");
    let e = GearPart::from_ron_str(&text.replacen(from, to, 1), file).unwrap_err();
    let m = e.to_string();
    assert!(
        m.starts_with(&format!("st1_sun.ron:{line}:{column}: ")),
        "{m} (expected {line}:{column})"
    );
    for w in words {
        assert!(m.contains(w), "`{w}` not in {m}");
    }
    e
}

#[test]
fn an_invalid_value_is_at_its_line() {
    check(
        "9.0",
        "-2.0",
        &["`mesh.face_width_mm` = -2 is invalid: expected a finite number > 0"],
    );
    check(
        "88, load",
        "90, load",
        &["`arrangement.ring_teeth`", "coaxiality"],
    );
}

#[test]
fn an_implausible_face_width_or_design_torque_is_an_error_at_its_line() {
    // A face width of 1e-50 mm used to load and give a NaN stage cost in the optimiser.
    let e = check(
        "9.0",
        "1e-50",
        &[
            "`mesh.face_width_mm` = 1e-50 is implausible",
            "[0.5, 1000] mm",
        ],
    );
    assert!(matches!(e, Error::InFileAt { .. }));
    check(
        "28.0)",
        "1e308)",
        &["`design_point.torque_nm`", "implausible"],
    );
}

#[test]
fn the_load_option_makes_them_warnings() {
    let text = sun().replacen("9.0", "1e-50", 1);
    let result = GearPart::from_ron_str_with(
        &text,
        Path::new("s.ron"),
        LoadOptions::allowing_implausible(),
    );
    // Allowed through plausibility, the part is built, and the warning keeps its position.
    let (_, warnings) = result.unwrap();
    assert_eq!(warnings.len(), 1);
    assert!(
        matches!(warnings[0], Error::InFileAt { .. }),
        "{:?}",
        warnings[0]
    );
}
