//! Runs the optimisation commands of `speed4e` on a short cycle: JSON keys, trajectories, sweeps,
//! bad arguments and bad files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn speed4e(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_speed4e"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap()
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

const SHORT: &str = "examples/speed4e/tests/fixtures/short.csv";

fn json(args: &[&str]) -> serde_json::Value {
    let out = speed4e(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

const KEYS: [&str; 12] = [
    "strategy",
    "cycle",
    "beta",
    "distance_km",
    "energy_kwh",
    "energy_kwh_per_100km",
    "damage_per_cycle",
    "fatigue_life_km",
    "service_life_km",
    "limiting_part",
    "shifts",
    "runtime_s",
];

fn check_run(v: &serde_json::Value, strategy: &str) {
    for k in KEYS {
        assert!(v.get(k).is_some(), "`{k}` missing in {v}");
    }
    assert_eq!(v["strategy"], strategy);
    assert_eq!(v["cycle"], "short");
    for part in ["st1_sun", "st2_pinion"] {
        assert!(v["damage_per_cycle"][part].as_f64().unwrap() >= 0.0);
        assert!(v["fatigue_life_km"].get(part).is_some());
    }
    let d = v["distance_km"].as_f64().unwrap();
    let e = v["energy_kwh"].as_f64().unwrap();
    assert!(d > 0.5 && d < 1.0, "{d}");
    assert!((v["energy_kwh_per_100km"].as_f64().unwrap() - e / d * 100.0).abs() < 1e-9);
    let life = v["service_life_km"].as_f64().unwrap();
    let part = v["limiting_part"].as_str().unwrap();
    assert_eq!(v["fatigue_life_km"][part].as_f64().unwrap(), life);
}

#[test]
fn dp_json_has_every_key_and_the_trajectory_its_units() {
    let csv = std::env::temp_dir().join(format!("speed4e-dp-{}.csv", std::process::id()));
    let csv_arg = csv.to_str().unwrap();
    let v = json(&[
        "dp",
        "--cycle",
        SHORT,
        "--p",
        "1",
        "--json",
        "--trajectory",
        csv_arg,
    ]);
    check_run(&v, "dp");
    assert_eq!(v["beta"], 100.0);
    let text = std::fs::read_to_string(&csv).unwrap();
    std::fs::remove_file(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("time_s,speed_m_s,wheel_speed_rad_s,wheel_torque_nm,wheel_power_w"),
        "{header}"
    );
    assert!(header.contains("battery_power_w") && header.contains("sun_stress_mpa"));
    assert_eq!(lines.count(), 68, "one row per step of the 69-sample cycle");
}

#[test]
fn mpc_json_adds_the_horizon_and_timing() {
    let v = json(&[
        "mpc",
        "--cycle",
        SHORT,
        "--horizon",
        "4",
        "--predictor",
        "perfect",
        "--beta",
        "1e18",
        "--json",
    ]);
    check_run(&v, "mpc");
    assert_eq!(v["horizon"], 4);
    assert_eq!(v["control_horizon"], 1);
    assert_eq!(v["predictor"], "perfect");
    assert!(v["real_time_factor"].as_f64().unwrap() > 0.0);
    assert!(v["solve_time_ms"]["mean"].as_f64().unwrap() > 0.0);
    let t = &v["solve_time_ms"];
    let (mean, p99, max) = (
        t["mean"].as_f64().unwrap(),
        t["p99"].as_f64().unwrap(),
        t["max"].as_f64().unwrap(),
    );
    assert!(t["median"].as_f64().unwrap() <= max && p99 <= max && mean <= max);
    // The offline optimum is never beaten on its own objective; with a perfect preview of a
    // 4-stage horizon, MPC comes close on energy.
    let dp = json(&["dp", "--cycle", SHORT, "--beta", "1e18", "--json"]);
    let (e_dp, e_mpc) = (
        dp["energy_kwh"].as_f64().unwrap(),
        v["energy_kwh"].as_f64().unwrap(),
    );
    assert!((e_mpc / e_dp - 1.0).abs() < 0.05, "{e_mpc} {e_dp}");
}

#[test]
fn sweeps_print_arrays_with_p() {
    let v = json(&["sweep-beta", "--cycle", SHORT, "--json"]);
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 20);
    for (p, row) in rows.iter().enumerate() {
        assert_eq!(row["p"], p);
        check_run(row, "dp");
    }
    assert_eq!(rows[14]["beta"], 1e18);
    let v = json(&[
        "sweep-horizon",
        "--cycle",
        SHORT,
        "--from",
        "2",
        "--to",
        "4",
        "--quiet",
        "--json",
    ]);
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 3);
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row["horizon"], i + 2);
        assert_eq!(row["p"], 14);
        assert_eq!(row["predictor"], "exp-decay");
        assert_eq!(row["mpc"]["trips"], 1);
        // The DP optimum is never beaten on its own objective.
        assert!(row["gap_to_dp"]["objective"].as_f64().unwrap() >= 0.0);
        assert_eq!(row["speed_rmse_m_s"].as_array().unwrap().len(), i + 1);
        assert_eq!(row["wheel_torque_rmse_nm"].as_array().unwrap().len(), i + 1);
        assert!(row["solve_time_us"]["p99"].as_f64().unwrap() > 0.0);
        assert!(row.get("trips").is_none(), "one cycle has no per-trip list");
    }
}

const TRIPS: &str = "examples/speed4e/tests/fixtures/trips";

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

#[test]
fn several_cycles_are_reported_per_trip_and_as_one_mix() {
    let v = json(&["dp", "--cycle", SHORT, "--cycle", SHORT, "--json"]);
    let trips = v["trips"].as_array().unwrap();
    assert_eq!(trips.len(), 2);
    for t in trips {
        check_run(t, "dp");
    }
    let (t, a) = (&trips[0], &v["aggregate"]);
    assert_eq!(a["trips"], 2);
    assert!(close(f(&a["distance_km"]), 2.0 * f(&t["distance_km"])));
    // The same trip twice: the same energy per km, and damage adds as distance does.
    assert!(close(
        f(&a["energy_kwh_per_100km"]),
        f(&t["energy_kwh_per_100km"])
    ));
    assert!(close(f(&a["service_life_km"]), f(&t["service_life_km"])));
    assert_eq!(v["skipped"].as_array().unwrap().len(), 0);
}

#[test]
fn an_unfollowable_trip_is_an_error_naming_it_or_skipped_and_listed() {
    check_bad(
        &["dp", "--cycles", TRIPS, "--set", "test"],
        &[
            "steep.csv",
            "step 4",
            "cannot follow",
            "--on-unfollowable skip",
        ],
    );
    let v = json(&[
        "dp",
        "--cycles",
        TRIPS,
        "--set",
        "test",
        "--on-unfollowable",
        "skip",
        "--json",
    ]);
    assert_eq!(v["cycles"], 2);
    assert_eq!(v["trips"].as_array().unwrap().len(), 1);
    let skipped = v["skipped"].as_array().unwrap();
    assert_eq!(skipped.len(), 1);
    assert!(skipped[0]["path"].as_str().unwrap().ends_with("steep.csv"));
    assert!(skipped[0]["reason"].as_str().unwrap().contains("step 4"));
    assert_eq!(v["aggregate"]["trips"], 1);
    // Every csv of the directory: the train trip too.
    let all = json(&[
        "dp",
        "--cycles",
        TRIPS,
        "--on-unfollowable",
        "skip",
        "--json",
    ]);
    assert_eq!(all["trips"].as_array().unwrap().len(), 2);
    // `drive`: both trips in the mix, the steep one's step 4 driven short and counted.
    let driven = json(&[
        "dp",
        "--cycles",
        TRIPS,
        "--set",
        "test",
        "--on-unfollowable",
        "drive",
        "--json",
    ]);
    assert_eq!(driven["trips"].as_array().unwrap().len(), 2);
    assert_eq!(driven["skipped"].as_array().unwrap().len(), 0);
    let short = &driven["aggregate"]["undelivered"];
    assert!(short["steps"].as_u64().unwrap() >= 1, "{short}");
    assert!(f(&short["energy_j"]) > 0.0 && f(&short["max_torque_nm"]) > 0.0);
    assert!(f(&driven["aggregate"]["objective_j"]).is_finite());
    let steep = driven["trips"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["cycle"] == "steep")
        .unwrap();
    assert_eq!(steep["undelivered"], *short);
    assert_eq!(steep["on_unfollowable"], "Drive");
    check_bad(
        &["dp", "--cycles", "examples/speed4e/src"],
        &["examples/speed4e/src", "no cycle"],
    );
}

#[test]
fn mpc_over_trips_gives_the_gap_to_dp_and_the_same_bits_on_any_thread_count() {
    let run = |threads: &str| {
        json(&[
            "mpc",
            "--cycles",
            TRIPS,
            "--on-unfollowable",
            "skip",
            "--horizon",
            "3",
            "--threads",
            threads,
            "--json",
        ])
    };
    let (one, two) = (run("1"), run("2"));
    assert_eq!((&one["threads"], &two["threads"]), (&1.into(), &2.into()));
    for key in ["mpc", "dp", "gap_to_dp", "forecast"] {
        assert_eq!(one["against_dp"][key], two["against_dp"][key], "{key}");
    }
    let trips = one["trips"].as_array().unwrap();
    assert_eq!(trips.len(), 2);
    for (t, name) in trips.iter().zip(["a", "b"]) {
        for (run, strategy) in [(&t["mpc"], "mpc"), (&t["dp"], "dp")] {
            for k in KEYS {
                assert!(run.get(k).is_some(), "`{k}` missing in {run}");
            }
            assert_eq!(run["strategy"], strategy);
            assert_eq!(run["cycle"], name);
        }
        assert!(f(&t["gap_to_dp"]["objective"]) >= 0.0);
    }
    assert!(f(&one["against_dp"]["gap_to_dp"]["objective"]) >= 0.0);
    assert_eq!(
        one["against_dp"]["forecast"]["wheel_torque_nm"]
            .as_array()
            .unwrap()
            .len(),
        2
    );
}

#[test]
fn the_horizon_study_writes_its_tables_and_figures() {
    let dir = std::env::temp_dir().join(format!("speed4e-horizon-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let v = json(&[
        "sweep-horizon",
        "--cycles",
        TRIPS,
        "--on-unfollowable",
        "skip",
        "--predictor",
        "hold,perfect",
        "--horizons",
        "2,4",
        "--p",
        "1,14",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
        "--json",
    ]);
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 8, "2 weights x 2 predictors x 2 horizons");
    for row in rows {
        assert_eq!(row["trips"].as_array().unwrap().len(), 2);
        assert!(f(&row["gap_to_dp"]["objective"]) >= 0.0);
        if row["predictor"] == "perfect" {
            assert_eq!(row["speed_rmse_m_s"][0], 0.0);
            assert_eq!(row["wheel_torque_rmse_nm"][0], 0.0);
        }
    }
    let csv = std::fs::read_to_string(dir.join("horizon_study.csv")).unwrap();
    assert_eq!(csv.lines().count(), 9);
    let forecast = std::fs::read_to_string(dir.join("horizon_forecast.csv")).unwrap();
    assert_eq!(forecast.lines().count(), 1 + 2 * 3);
    for fig in ["horizon_gap.svg", "horizon_runtime.svg"] {
        let svg = std::fs::read_to_string(dir.join(fig)).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "{fig}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Exit code 1, nothing on stdout, one line on stderr containing every word.
fn check_bad(args: &[&str], words: &[&str]) {
    let out = speed4e(args);
    assert_eq!(out.status.code(), Some(1), "{args:?}");
    assert!(out.stdout.is_empty());
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for w in words {
        assert!(err.contains(w), "`{w}` not in {err}");
    }
}

#[test]
fn bad_arguments_and_files_give_one_clear_line() {
    check_bad(
        &["mpc", "--cycle", SHORT, "--horizon", "0"],
        &["prediction_horizon", "= 0", "at least 1"],
    );
    check_bad(
        &["dp", "--cycle", SHORT, "--beta", "-1"],
        &["`--beta` = -1", ">= 0"],
    );
    check_bad(&["dp", "--p", "20"], &["`p` = 20", "0..=19"]);
    check_bad(&[], &["a command is required", "reproduce"]);
    check_bad(
        &["mpc", "--predictor", "crystal-ball"],
        &["crystal-ball", "--predictor"],
    );
    check_bad(
        &["sweep-horizon", "--from", "9", "--to", "5"],
        &["`--from` = 9", "`--to` = 5"],
    );
    check_bad(
        &["dp", "--cycle", "no/such.csv"],
        &["no/such.csv: cannot read"],
    );
    check_bad(
        &[
            "dp",
            "--cycle",
            "crates/powertrain/tests/fixtures/cycles/nan_speed.csv",
        ],
        &["nan_speed.csv:3:", "NaN"],
    );
    check_bad(
        &[
            "mpc",
            "--vehicle",
            "crates/powertrain/tests/fixtures/vehicles/unknown_field.ron",
        ],
        &["unknown_field.ron:7:", "colour"],
    );
}

#[test]
fn reproduce_writes_the_report_the_summary_and_every_figure() {
    let dir = std::env::temp_dir().join(format!("speed4e-reproduce-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = speed4e(&[
        "reproduce",
        "--cycle",
        SHORT,
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let printed = String::from_utf8(out.stdout).unwrap();
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for section in [
        "## Table 2",
        "## Table 3",
        "## The beta sweep",
        "## Baselines",
        "## Calibration",
        "## Machine and runtimes",
        "| beta_14, MPC m_p = 5 | 13.650 |",
    ] {
        assert!(report.contains(section), "`{section}` not in the report");
    }
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["cycle"], "short");
    assert_eq!(summary["beta_sweep"].as_array().unwrap().len(), 20);
    assert_eq!(summary["table2"].as_array().unwrap().len(), 4);
    assert_eq!(summary["horizon_sweeps"].as_array().unwrap().len(), 3);
    let r2 = summary["runtime_fit"]["r2"].as_f64().unwrap();
    assert!(r2 <= 1.0 + 1e-12, "{r2}");
    for fig in [
        "fig4_beta_sweep",
        "fig5_gear_selection",
        "fig6_load_spectra",
        "fig7_mpc_vs_dp",
        "fig8_horizon",
        "fig9_runtime",
    ] {
        let svg = std::fs::read_to_string(dir.join(format!("{fig}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "{fig}"
        );
        let csv = std::fs::read_to_string(dir.join(format!("{fig}.csv"))).unwrap();
        assert!(csv.lines().count() > 2, "{fig}.csv");
        assert!(printed.contains(&format!("{fig}.svg")), "{printed}");
        assert!(report.contains(&format!("({fig}.svg)")), "{fig} not linked");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn reproduce_into_a_file_is_one_clear_line() {
    check_bad(
        &["reproduce", "--cycle", SHORT, "--out", "Cargo.toml"],
        &["Cargo.toml: cannot create"],
    );
}

#[test]
fn threads_are_one_flag_and_recorded_in_the_json() {
    let one = json(&["dp", "--cycle", SHORT, "--threads", "1", "--json"]);
    let two = json(&["dp", "--cycle", SHORT, "--threads", "2", "--json"]);
    assert_eq!(one["threads"], 1);
    assert_eq!(two["threads"], 2);
    assert_eq!(one["energy_kwh"], two["energy_kwh"]);
    assert_eq!(one["service_life_km"], two["service_life_km"]);
    let mpc = json(&[
        "mpc",
        "--cycle",
        SHORT,
        "--horizon",
        "3",
        "--threads",
        "2",
        "--json",
    ]);
    assert_eq!(mpc["threads"], 2);
    check_bad(
        &["dp", "--cycle", SHORT, "--threads", "0"],
        &["`threads` = 0", "at least 1"],
    );
}
