//! Every class of bad value in a shipped file is reported at its own line and column, naming
//! the field and what is allowed; implausible values are errors unless the load option makes
//! them warnings; CSV headers after comments and duplicate columns.

use std::path::{Path, PathBuf};

use lifedrive_powertrain::{
    DriveCycle, ElectricMachine, Error, LoadOptions, Transmission, Vehicle,
};

fn shipped(file: &str) -> (PathBuf, String) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../maps/speed4e")
        .join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    (path, text)
}

/// `text` with the first `from` on 1-based `line` replaced by `to`, and the 1-based column
/// of the replacement.
fn edit_line(text: &str, line: usize, from: &str, to: &str) -> (String, usize) {
    let mut column = 0;
    let lines: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(k, l)| {
            if k + 1 == line {
                column = l.find(from).unwrap_or_else(|| panic!("no `{from}` on {l}")) + 1;
                l.replacen(from, to, 1)
            } else {
                l.to_owned()
            }
        })
        .collect();
    (lines.join("\n"), column)
}

/// The 1-based line of the first line containing `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

type Loader = fn(&str, &Path) -> Result<(), Error>;

fn vehicle(text: &str, path: &Path) -> Result<(), Error> {
    Vehicle::from_ron_str(text, path).map(drop)
}
fn machine(text: &str, path: &Path) -> Result<(), Error> {
    ElectricMachine::from_ron_str(text, path).map(drop)
}
fn transmission(text: &str, path: &Path) -> Result<(), Error> {
    Transmission::from_ron_str(text, path).map(drop)
}

/// Edits `file` at `line` (`from` -> `to`), loads it, and checks the error is at that line and
/// column and that its message has every one of `words`.
fn check(load: Loader, file: &str, line: usize, from: &str, to: &str, words: &[&str]) -> Error {
    let (path, text) = shipped(file);
    let (bad, column) = edit_line(&text, line, from, to);
    let e = load(&bad, &path).unwrap_err();
    let message = e.to_string();
    let prefix = format!("{}:{line}:{column}: ", path.display());
    assert!(message.starts_with(&prefix), "{message}\nexpected {prefix}");
    for w in words {
        assert!(message.contains(w), "`{w}` not in: {message}");
    }
    e
}

#[test]
fn a_nan_deep_in_a_machine_map_is_at_its_own_line() {
    // Reported at the end of the file (10694:1) before.
    let e = check(
        machine,
        "em1.ron",
        658,
        "4053.2227",
        "NaN",
        &["`machine_loss_w.z`[", "NaN is not finite"],
    );
    assert!(matches!(e, Error::InFileAt { line: 658, .. }), "{e:?}");
}

#[test]
fn an_axis_that_does_not_increase_is_at_the_node() {
    check(
        machine,
        "em1.ron",
        11,
        "26.179938779914945",
        "-5.0",
        &[
            "`max_torque_nm.x`[1]",
            "axis must be strictly increasing, but -5 follows 0",
        ],
    );
}

#[test]
fn a_bad_ratio_is_at_its_line_with_the_allowed_range() {
    // Reported at st1.ron:5103:1 before.
    check(
        transmission,
        "st1.ron",
        7,
        "26.4",
        "-26.4",
        &["`gears[0].ratio`: -26.4 is not allowed, must be finite and > 0"],
    );
}

#[test]
fn a_map_of_the_wrong_shape_points_at_its_values() {
    let (_, text) = shipped("em1.ron");
    // Drop one value of the map that holds line 658: the error points at its `z: [`.
    let z_line = text
        .lines()
        .take(658)
        .enumerate()
        .filter(|(_, l)| l.trim() == "z: [")
        .last()
        .unwrap()
        .0
        + 1;
    let (path, text) = shipped("em1.ron");
    let bad: String = text
        .lines()
        .enumerate()
        .filter(|&(k, _)| k + 1 != 658)
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    let e = machine(&bad, &path).unwrap_err();
    assert!(
        matches!(&e, Error::InFileAt { line, error, .. }
            if *line == z_line && matches!(**error, Error::GridShape { .. })),
        "{e:?} (z at {z_line})"
    );
}

#[test]
fn a_negative_drag_inside_some_is_found() {
    let (_, text) = shipped("st2.ron");
    let drag = line_of(&text, "neutral_drag_torque_nm");
    let y = drag
        + 1
        + text
            .lines()
            .skip(drag)
            .position(|l| l.trim() == "y: [")
            .unwrap()
        + 1;
    let value = text
        .lines()
        .nth(y - 1)
        .unwrap()
        .trim()
        .trim_end_matches(',');
    check(
        transmission,
        "st2.ron",
        y,
        value,
        "-1.0",
        &["`neutral_drag_torque_nm.y[0]`: -1 is not allowed"],
    );
}

#[test]
fn implausible_vehicle_values_are_errors_at_their_line() {
    let (_, text) = shipped("vehicle.ron");
    for (field, from, to) in [
        ("air_density_kg_m3", "1.2041", "1e308"),
        ("mass_factor", "1.05", "1e308"),
        ("wheel_radius_m", "0.317", "1e-300"),
        ("mass_kg", "2100.0", "1e-300"),
        ("c0", "0.0062", "6.2"),
    ] {
        let line = line_of(&text, &format!("{field}:"));
        let e = check(
            vehicle,
            "vehicle.ron",
            line,
            from,
            to,
            &[
                field,
                "is implausible, expected within",
                "docs/powertrain.md",
            ],
        );
        assert!(
            matches!(&e, Error::InFileAt { error, .. } if matches!(**error, Error::Implausible { .. })),
            "{e:?}"
        );
    }
}

#[test]
fn the_load_option_makes_implausible_values_warnings() {
    let (path, text) = shipped("vehicle.ron");
    let line = line_of(&text, "air_density_kg_m3:");
    let (bad, column) = edit_line(&text, line, "1.2041", "1e308");
    let (v, warnings) =
        Vehicle::from_ron_str_with(&bad, &path, LoadOptions::allowing_implausible()).unwrap();
    assert_eq!(v.air_density_kg_m3, 1e308);
    assert_eq!(warnings.len(), 1);
    assert!(
        matches!(&warnings[0], Error::InFileAt { line: l, column: c, .. } if *l == line && *c == column),
        "{:?}",
        warnings[0]
    );
    // A shipped file is plausible: no warnings.
    let (_, warnings) =
        Vehicle::from_ron_str_with(&text, &path, LoadOptions::allowing_implausible()).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    // A ratio of 2640 is valid arithmetic, and implausible.
    let e = check(
        transmission,
        "st1.ron",
        7,
        "26.4",
        "2640.0",
        &["`gears[0].ratio`: 2640 is implausible"],
    );
    assert!(matches!(e, Error::InFileAt { .. }));
}

fn cycle_error(text: &str) -> String {
    DriveCycle::from_csv_str("c", text, Path::new("c.csv"))
        .unwrap_err()
        .to_string()
}

#[test]
fn a_header_after_comments_is_reported_at_its_line() {
    let text =
        "# recorded 2024-05-01\n# by hand\n\ntime,speed_meters_per_second,grade\n0,0,0\n1,1,0\n";
    let m = cycle_error(text);
    assert!(
        m.starts_with("c.csv:4: missing column `time_seconds`"),
        "{m}"
    );
    // And the data lines after comments keep their own numbers.
    let text = "# a comment\ntime_seconds,speed_meters_per_second,grade\n0,0,0\n1,NaN,0\n";
    let m = cycle_error(text);
    assert!(m.starts_with("c.csv:4: `speed_meters_per_second`"), "{m}");
}

#[test]
fn a_duplicate_column_is_an_error() {
    let text =
        "time_seconds,speed_meters_per_second,grade,speed_meters_per_second\n0,0,0,5\n1,1,0,5\n";
    let m = cycle_error(text);
    assert_eq!(
        m,
        "c.csv:1: column `speed_meters_per_second` appears twice in the header, as field 2 and \
         field 4; which one is meant is ambiguous"
    );
    // A column and its FASTSim-3 alias are as ambiguous.
    let text = "# c\ncycSecs,time_seconds,speed_meters_per_second,grade\n0,0,0,0\n1,1,1,0\n";
    let m = cycle_error(text);
    assert!(
        m.starts_with("c.csv:2: column `time_seconds` appears twice"),
        "{m}"
    );
    // Another column twice is no business of the loader.
    let text = "time_seconds,speed_meters_per_second,grade,note,note\n0,0,0,a,b\n1,1,0,c,d\n";
    assert!(DriveCycle::from_csv_str("c", text, Path::new("c.csv")).is_ok());
}

#[test]
fn a_cycle_reads_from_any_reader() {
    let text = "time_seconds,speed_meters_per_second,grade\n0,0,0\n1,2,0\n";
    let c = DriveCycle::from_csv_reader("stdin", text.as_bytes(), Path::new("<stdin>")).unwrap();
    assert_eq!(c.step_count(), 1);
    let m = DriveCycle::from_csv_reader("stdin", &b"\xff\xfe"[..], Path::new("<stdin>"))
        .unwrap_err()
        .to_string();
    assert!(m.starts_with("<stdin>: cannot read"), "{m}");
}

/// The shipped vehicle with its rolling-resistance polynomial replaced by a table (one value a
/// line), and the 1-based line of `y[2]`.
fn vehicle_with_table(y2: &str) -> (PathBuf, String, usize) {
    let (path, text) = shipped("vehicle.ron");
    let start = line_of(&text, "rolling_resistance: Polynomial(");
    let lines: Vec<&str> = text.lines().collect();
    let end = start
        + lines[start..]
            .iter()
            .position(|l| l.trim() == "),")
            .unwrap()
        + 1;
    let table = format!(
        "    rolling_resistance: Table((\n        x: [0.0, 10.0, 20.0, 40.0, 70.0],\n        y: [\n            \
         0.0062,\n            0.0063,\n            {y2},\n            0.0069,\n            0.0078,\n        ],\n    )),"
    );
    let mut out: Vec<String> = lines[..start - 1].iter().map(|l| (*l).to_owned()).collect();
    out.push(table);
    out.extend(lines[end..].iter().map(|l| (*l).to_owned()));
    (path, out.join("\n"), start + 5)
}

#[test]
fn a_bad_value_in_the_rolling_resistance_table_is_at_its_own_line() {
    // A good table loads.
    let (path, text, _) = vehicle_with_table("0.0065");
    Vehicle::from_ron_str(&text, &path).unwrap();
    for (value, words) in [
        (
            "NaN",
            &["`rolling_resistance.y`[2]", "NaN is not finite"][..],
        ),
        ("-0.1", &["`rolling_resistance.y[2]`", "-0.1"][..]),
        ("0.9", &["`rolling_resistance.y[2]`", "is implausible"][..]),
    ] {
        let (path, text, line) = vehicle_with_table(value);
        let e = Vehicle::from_ron_str(&text, &path).unwrap_err();
        let m = e.to_string();
        let prefix = format!("{}:{line}:13: ", path.display());
        assert!(m.starts_with(&prefix), "{value}: {m}\nexpected {prefix}");
        for w in words {
            assert!(m.contains(w), "`{w}` not in: {m}");
        }
    }
}
