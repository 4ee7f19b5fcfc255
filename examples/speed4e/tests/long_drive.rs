//! A long drive under a memory limit the kept stage tables would exceed: `dp` and `mpc` stream
//! their tables and finish, a run that cannot fit is refused before it starts, and nothing
//! aborts. The limit is the child's address space (`RLIMIT_AS`), set between fork and exec.
#![cfg(unix)]
// `pre_exec` is unsafe: the closure only calls `setrlimit`, which is async-signal-safe.
#![allow(unsafe_code)]

use std::io::Write;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Samples of the long cycle: WLTC class 3b repeated (its tables would take about 0.7 GB).
const SAMPLES: usize = 200_000;

/// The child's address-space limit: far below what the kept tables need, with room for the
/// binary, its libraries and the streamed blocks.
const LIMIT_BYTES: u64 = 384 << 20;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// WLTC class 3b repeated to `samples` samples, 1 s apart, written once per test process.
fn long_cycle(samples: usize) -> PathBuf {
    let base = std::fs::read_to_string(root().join("cycles/wltc_class3b.csv")).unwrap();
    let rows: Vec<(&str, &str)> = base
        .lines()
        .skip(1)
        .filter_map(|l| {
            let mut f = l.split(',').skip(1);
            Some((f.next()?, f.next()?))
        })
        .collect();
    let path = std::env::temp_dir().join(format!(
        "lifedrive-long-{samples}-{}.csv",
        std::process::id()
    ));
    let mut out = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    writeln!(out, "time_seconds,speed_meters_per_second,grade").unwrap();
    for k in 0..samples {
        let (v, g) = rows[k % rows.len()];
        writeln!(out, "{k},{v},{g}").unwrap();
    }
    out.flush().unwrap();
    path
}

/// `speed4e args...` with the address space limited to `limit` bytes.
fn limited(args: &[&str], limit: u64) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_speed4e"));
    cmd.args(args).current_dir(root());
    // SAFETY: between fork and exec the closure only calls setrlimit (async-signal-safe) on a
    // value on its own stack.
    unsafe {
        cmd.pre_exec(move || {
            let lim = libc::rlimit {
                rlim_cur: limit as libc::rlim_t,
                rlim_max: limit as libc::rlim_t,
            };
            if libc::setrlimit(libc::RLIMIT_AS, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    cmd.output().unwrap()
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// The JSON summary of a successful run (a signal or an abort fails here, with its stderr).
fn summary(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "status {:?}, stderr: {}",
        out.status,
        text(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// One line on stderr, exit code 1: refused, not aborted.
fn refused(out: &Output) -> String {
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "status {:?}: {err}", out.status);
    assert_eq!(err.lines().count(), 1, "{err}");
    err
}

#[test]
fn long_drives_stream_within_the_limit_or_are_refused_before_they_start() {
    let cycle = long_cycle(SAMPLES);
    let c = cycle.to_str().unwrap();
    let base = ["--cycle", c, "--threads", "1", "--json"];

    // The default budget follows the address-space limit: DP streams and finishes.
    let dp = summary(&limited(&[&["dp"][..], &base].concat(), LIMIT_BYTES));
    assert_eq!(dp["storage"], "streaming");
    let memory = &dp["memory"];
    assert!(memory["tables_bytes"].as_u64().unwrap() > LIMIT_BYTES);
    assert!(memory["estimate_bytes"].as_u64().unwrap() <= memory["budget_bytes"].as_u64().unwrap());
    let energy = dp["energy_kwh_per_100km"].as_f64().unwrap();
    assert!(energy > 5.0 && energy < 30.0, "{energy}");

    // So does the receding-horizon controller.
    let mpc = summary(&limited(
        &[&["mpc", "--horizon", "5"][..], &base].concat(),
        LIMIT_BYTES,
    ));
    assert_eq!(mpc["storage"], "streaming");
    let mpc_energy = mpc["energy_kwh_per_100km"].as_f64().unwrap();
    assert!(
        (mpc_energy - energy).abs() < 0.05 * energy,
        "{mpc_energy} {energy}"
    );

    // Kept tables cannot fit: refused with the estimate and the budget, before any table.
    let err = refused(&limited(
        &[&["dp", "--storage", "tables"][..], &base].concat(),
        LIMIT_BYTES,
    ));
    assert!(err.contains("dp on 199999 steps needs about"), "{err}");
    assert!(err.contains("above the memory budget of"), "{err}");

    // A budget nothing fits: refused, naming it.
    let err = refused(&limited(
        &[&["dp", "--memory-budget", "1M"][..], &base].concat(),
        LIMIT_BYTES,
    ));
    assert!(err.contains("memory budget of 1 MB"), "{err}");
    std::fs::remove_file(&cycle).ok();
}

#[test]
fn an_mpc_horizon_far_beyond_the_cycle_costs_nothing() {
    let out = limited(
        &[
            "mpc",
            "--cycle",
            "examples/speed4e/tests/fixtures/short.csv",
            "--horizon",
            "1000000",
            "--threads",
            "1",
            "--json",
        ],
        LIMIT_BYTES,
    );
    let s = summary(&out);
    assert_eq!(s["horizon"], 1_000_000);
    assert_eq!(s["storage"], "tables");
}
