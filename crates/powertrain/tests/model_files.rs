//! Loading the Speed4E model from a directory of RON files, and every kind of bad file.
//!
//! `tests/fixtures/speed4e/` holds the analytic test model of `tests/common`
//! as RON (machines and transmissions; regenerate them with
//! `LIFEDRIVE_BLESS=1 cargo test -p lifedrive-powertrain --test model_files`)
//! and a frozen copy of the Speed4E vehicle.

mod common;

use std::fs;
use std::path::{Path, PathBuf};

use lifedrive_powertrain::{Error, Speed4e};

fn fixture_dir() -> PathBuf {
    common::fixtures().join("speed4e")
}

fn pretty<T: serde::Serialize>(value: &T) -> String {
    let config = ron::ser::PrettyConfig::new().depth_limit(3);
    ron::ser::to_string_pretty(value, config).unwrap() + "\n"
}

fn expected_files() -> Vec<(&'static str, String)> {
    vec![
        ("em1.ron", pretty(&common::em1())),
        ("em2.ron", pretty(&common::em2())),
        ("st1.ron", pretty(&common::st1())),
        ("st2.ron", pretty(&common::st2())),
    ]
}

#[test]
fn fixture_directory_is_the_analytic_model() {
    let dir = fixture_dir();
    if std::env::var_os("LIFEDRIVE_BLESS").is_some() {
        fs::create_dir_all(&dir).unwrap();
        for (name, text) in expected_files() {
            fs::write(dir.join(name), text).unwrap();
        }
    }
    for (name, text) in expected_files() {
        let committed = fs::read_to_string(dir.join(name)).unwrap();
        assert!(
            committed == text,
            "{name} is stale: run LIFEDRIVE_BLESS=1 cargo test -p lifedrive-powertrain --test model_files"
        );
    }
    assert_eq!(Speed4e::from_dir(&dir).unwrap(), common::model());
}

/// A scratch copy of the fixture directory with one file replaced.
fn corrupted(case: &str, file: &str, edit: impl Fn(&str) -> String) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lifedrive-p1-{}-{case}", std::process::id()));
    fs::create_dir_all(&dir).unwrap();
    let vehicle = fs::read_to_string(fixture_dir().join("vehicle.ron")).unwrap();
    for (name, text) in expected_files()
        .into_iter()
        .chain([("vehicle.ron", vehicle)])
    {
        let text = if name == file { edit(&text) } else { text };
        fs::write(dir.join(name), text).unwrap();
    }
    dir
}

fn load_error(dir: &Path) -> (Error, String) {
    let e = Speed4e::from_dir(dir).unwrap_err();
    let message = e.to_string();
    fs::remove_dir_all(dir).unwrap();
    (e, message)
}

#[test]
fn a_missing_file_is_named() {
    let dir = corrupted("missing", "", |t| t.to_owned());
    fs::remove_file(dir.join("st2.ron")).unwrap();
    let (e, message) = load_error(&dir);
    assert!(matches!(e, Error::Io { .. }));
    assert!(message.contains("st2.ron: cannot read"), "{message}");
}

#[test]
fn an_unknown_field_is_named_with_file_and_line() {
    let dir = corrupted("unknown", "em2.ron", |t| {
        t.replacen(
            "rotor_inertia_kg_m2:",
            "rotor_colour: 1,\n    rotor_inertia_kg_m2:",
            1,
        )
    });
    let (e, message) = load_error(&dir);
    let Error::Ron { path, line, .. } = &e else {
        panic!("{e:?}")
    };
    assert!(path.ends_with("em2.ron") && *line > 1, "{message}");
    assert!(message.contains("rotor_colour"), "{message}");
}

#[test]
fn a_non_monotonic_map_axis_is_named_with_its_field() {
    // Swap two torque nodes of EM1's loss map: `y: [-60.0, -45.0, ...]`.
    let dir = corrupted("axis", "em1.ron", |t| {
        let at = t.find("machine_loss_w").unwrap();
        let (head, tail) = t.split_at(at);
        format!("{head}{}", tail.replacen("-45.0", "-75.0", 1))
    });
    let (e, message) = load_error(&dir);
    // At the bad node itself: the first -75.0 after `machine_loss_w`.
    let text = pretty(&common::em1());
    let at = text.find("machine_loss_w").unwrap();
    let line = text[..at].lines().count()
        + text[at..]
            .lines()
            .position(|l| l.contains("-45.0"))
            .unwrap();
    assert!(
        matches!(e, Error::InFileAt { line: l, .. } if l == line),
        "{e:?} {line}"
    );
    assert!(message.contains("em1.ron:"), "{message}");
    assert!(
        message.contains(
            "`machine_loss_w.y`[1]: axis must be strictly increasing, but -75 follows -60"
        ),
        "{message}"
    );
}

#[test]
fn a_nan_in_a_map_is_named() {
    let dir = corrupted("nan", "st1.ron", |t| {
        t.replacen("ratio: 26.4", "ratio: NaN", 1)
    });
    let (_, message) = load_error(&dir);
    assert!(
        message.contains("st1.ron:") && message.contains("`gears[0].ratio`: NaN is not allowed"),
        "{message}"
    );
}

#[test]
fn a_misfit_between_files_names_the_file() {
    // ST2 with its second gear removed.
    let dir = corrupted("gears", "st2.ron", |_| {
        let mut st2 = common::st2();
        let one = lifedrive_powertrain::Transmission::new(
            st2.name().to_owned(),
            vec![st2.gears()[0].clone()],
            st2.neutral_drag_torque_nm().cloned(),
        )
        .unwrap();
        st2 = one;
        pretty(&st2)
    });
    let (e, message) = load_error(&dir);
    assert!(matches!(e, Error::InFile { .. }));
    assert!(
        message.contains("st2.ron: `st2.gears`: Speed4E needs 2 gear(s) here, found 1"),
        "{message}"
    );
}
