//! Replays every file of the fuzz corpora (`fuzz/corpus/<target>/`) through the loader its
//! target fuzzes, on stable: a crash once found and added to a corpus stays fixed. Each
//! input must give `Ok` or `Err`, never a panic; the shipped seeds must load.

use std::path::{Path, PathBuf};

use lifedrive_ems::EmsSettings;
use lifedrive_fatigue::GearPart;
use lifedrive_powertrain::{DriveCycle, ElectricMachine, LoadOptions, Transmission, Vehicle};

fn corpus(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "{} is empty", dir.display());
    files
}

/// What the target `fuzz/fuzz_targets/<target>.rs` does with one input; `Ok` if it loaded.
fn run(target: &str, text: &str) -> Result<(), String> {
    let source = Path::new("fuzz");
    let warn = LoadOptions::allowing_implausible();
    let shown = |e: &dyn std::fmt::Display| e.to_string();
    match target {
        "cycle_csv" => DriveCycle::from_csv_str("fuzz", text, source)
            .map(drop)
            .map_err(|e| shown(&e)),
        "vehicle" => Vehicle::from_ron_str_with(text, source, warn)
            .map(drop)
            .map_err(|e| shown(&e)),
        "machine" => ElectricMachine::from_ron_str_with(text, source, warn)
            .map(drop)
            .map_err(|e| shown(&e)),
        "transmission" => Transmission::from_ron_str_with(text, source, warn)
            .map(drop)
            .map_err(|e| shown(&e)),
        "gear_part" => GearPart::from_ron_str_with(text, source, warn)
            .map(drop)
            .map_err(|e| shown(&e)),
        "ems_settings" => EmsSettings::from_ron_str(text, source)
            .map(drop)
            .map_err(|e| shown(&e)),
        other => Err(format!("no loader for target `{other}`")),
    }
}

/// Seeds that are meant to load (the shipped files and valid fixtures); all others may fail,
/// but not panic.
const MUST_LOAD: &[&str] = &[
    "wltc_class3b.csv",
    "us06.csv",
    "speed4e_vehicle.ron",
    "em1.ron",
    "em2.ron",
    "st1.ron",
    "st2.ron",
    "st1_sun.ron",
    "st2_pinion.ron",
    "default.ron",
];

#[test]
fn every_corpus_file_replays_without_a_panic() {
    let targets = [
        "cycle_csv",
        "vehicle",
        "machine",
        "transmission",
        "gear_part",
        "ems_settings",
    ];
    for target in targets {
        for file in corpus(target) {
            let bytes = std::fs::read(&file).unwrap();
            // The targets skip input that is not UTF-8, as the loaders take text.
            let Ok(text) = std::str::from_utf8(&bytes) else {
                continue;
            };
            let result = std::panic::catch_unwind(|| run(target, text));
            let name = file.file_name().unwrap().to_string_lossy().into_owned();
            match result {
                Err(_) => panic!("{target}: {} panics", file.display()),
                Ok(Err(e)) if MUST_LOAD.contains(&name.as_str()) => {
                    panic!("{target}: {} should load: {e}", file.display())
                }
                Ok(_) => {}
            }
        }
    }
}
