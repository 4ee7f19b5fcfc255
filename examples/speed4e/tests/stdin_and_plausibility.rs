//! `--cycle -` reads the cycle from standard input; `--allow-implausible` turns an implausible
//! vehicle value from an error into a warning.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn speed4e(args: &[&str], stdin: &[u8]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_speed4e"))
        .args(args)
        .current_dir(root())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(stdin).unwrap();
    child.wait_with_output().unwrap()
}

#[test]
fn road_load_and_dp_read_the_cycle_from_stdin() {
    let nedc = std::fs::read(root().join("cycles/nedc.csv")).unwrap();
    let from_file = speed4e(&["road-load", "--cycle", "cycles/nedc.csv", "--json"], b"");
    let from_stdin = speed4e(&["road-load", "--cycle", "-", "--json"], &nedc);
    assert!(
        from_stdin.status.success(),
        "{}",
        String::from_utf8_lossy(&from_stdin.stderr)
    );
    let a: serde_json::Value = serde_json::from_slice(&from_file.stdout).unwrap();
    let b: serde_json::Value = serde_json::from_slice(&from_stdin.stdout).unwrap();
    assert_eq!(a["tractive_positive_kwh"], b["tractive_positive_kwh"]);
    assert_eq!(b["cycle"], "stdin");
    // A short cycle through the optimiser.
    let short = b"time_seconds,speed_meters_per_second,grade\n0,0,0\n1,2,0\n2,4,0\n3,5,0\n4,5,0\n";
    let out = speed4e(&["dp", "--cycle", "-", "--json"], short);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A bad line is named as a line of standard input.
    let out = speed4e(
        &["road-load", "--cycle", "-"],
        b"# c\ntime_seconds,speed_meters_per_second,grade\n0,0,0\n1,x,0\n",
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("<stdin>:4: `speed_meters_per_second`: `x` is not a number"),
        "{err}"
    );
}

#[test]
fn allow_implausible_turns_the_error_into_a_warning() {
    let dir = std::env::temp_dir().join(format!("speed4e-implausible-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(root().join("maps/speed4e/vehicle.ron")).unwrap();
    let vehicle = dir.join("vehicle.ron");
    std::fs::write(
        &vehicle,
        text.replacen("air_density_kg_m3: 1.2041", "air_density_kg_m3: 1.9", 1),
    )
    .unwrap();
    let v = vehicle.to_str().unwrap();
    let out = speed4e(&["road-load", "--vehicle", v], b"");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success());
    assert!(
        err.contains("vehicle.ron:15:24: `air_density_kg_m3`: 1.9 is implausible"),
        "{err}"
    );
    let out = speed4e(&["road-load", "--vehicle", v, "--allow-implausible"], b"");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{err}");
    assert!(
        err.starts_with("warning: ") && err.contains("air_density_kg_m3"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
