//! `cargo xtask fuzz [--seconds N]`: run every cargo-fuzz target of `fuzz/` in turn.
//!
//! Each target starts from its seed corpus `fuzz/corpus/<target>/` (never written: what
//! libFuzzer finds goes to `$CARGO_TARGET_DIR/fuzz-corpus/<target>/`, else
//! `target/fuzz-corpus/<target>/`) with its dictionary, for `N` seconds (default 60). A crash
//! is written to `fuzz/artifacts/<target>/`; copy it into the seed corpus once fixed, and the
//! stable replay test (`crates/ems/tests/fuzz_corpus.rs`) keeps it fixed.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};

/// The targets and their dictionaries (`fuzz/dict/<dict>.dict`).
pub(crate) const TARGETS: [(&str, &str); 6] = [
    ("cycle_csv", "cycle"),
    ("vehicle", "ron"),
    ("machine", "ron"),
    ("transmission", "ron"),
    ("gear_part", "ron"),
    ("ems_settings", "ron"),
];

/// Whether `cargo +nightly fuzz` works here.
pub(crate) fn available() -> bool {
    Command::new("cargo")
        .args(["+nightly", "fuzz", "--version"])
        .output()
        .is_ok_and(|o| o.status.success())
}

fn work_dir(root: &Path) -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map_or_else(|| root.join("target"), PathBuf::from)
        .join("fuzz-corpus")
}

pub(crate) fn run(root: &Path, seconds: u64) -> Result<()> {
    if !available() {
        bail!(
            "`cargo +nightly fuzz` is not available: install a nightly toolchain \
             (`rustup toolchain install nightly`) and cargo-fuzz (`cargo install cargo-fuzz`)"
        );
    }
    let fuzz = root.join("fuzz");
    for (target, dict) in TARGETS {
        let work = work_dir(root).join(target);
        let artifacts = fuzz.join("artifacts").join(target);
        for dir in [&work, &artifacts] {
            std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
        }
        println!("==> fuzz {target} for {seconds} s");
        let status = Command::new("cargo")
            .current_dir(&fuzz)
            .args(["+nightly", "fuzz", "run", target])
            .arg(&work)
            .arg(fuzz.join("corpus").join(target))
            .arg("--")
            .arg(format!("-max_total_time={seconds}"))
            .arg(format!(
                "-dict={}",
                fuzz.join("dict").join(format!("{dict}.dict")).display()
            ))
            .arg(format!("-artifact_prefix={}/", artifacts.display()))
            .status()
            .context("cannot run `cargo +nightly fuzz`")?;
        if !status.success() {
            bail!(
                "fuzz target `{target}` failed ({status}): the input is in {}",
                artifacts.display()
            );
        }
    }
    Ok(())
}
