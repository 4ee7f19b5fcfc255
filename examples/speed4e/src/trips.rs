//! Running a command over several cycles: the trips in parallel (one rayon task per trip, the
//! results in the order of the trips, so any thread count gives the same output), a trip the
//! powertrain cannot follow as an error or skipped, and the per-trip and aggregate report.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use lifedrive_ems::{Ems, EmsError, StageTables};
use lifedrive_powertrain::DriveCycle;
use rayon::prelude::*;
use serde::Serialize;

use crate::study::{ProblemArgs, UnfollowableArg, load_trip};

/// One trip, loaded.
pub(crate) struct Trip {
    pub(crate) cycle: DriveCycle,
    pub(crate) tables: StageTables,
}

/// A trip left out, and why.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Skipped {
    /// The cycle's file.
    pub(crate) path: String,
    /// The error that made it unfollowable (its step and shortfall).
    pub(crate) reason: String,
}

/// The outcome of a command on every trip, in the order of the trips.
pub(crate) struct Outcomes<T> {
    /// The trips run, with what the command made of each.
    pub(crate) done: Vec<(PathBuf, T)>,
    /// The trips skipped (`--on-unfollowable skip`).
    pub(crate) skipped: Vec<Skipped>,
    /// Threads the trips ran on.
    pub(crate) threads: usize,
}

/// Whether `e` says a cycle cannot be followed.
fn is_unfollowable(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        matches!(
            c.downcast_ref::<EmsError>(),
            Some(EmsError::Unfollowable { .. })
        )
    })
}

/// The EMS of `args` and the thread count of the trips: one cycle keeps `--threads` for its
/// own DP solves; several run one trip per thread, each trip's solves serial.
pub(crate) fn ems_for(args: &ProblemArgs, trips: usize) -> Result<(Ems, usize)> {
    if trips <= 1 {
        let ems = args.load_ems(args.threads)?;
        let threads = ems.settings().resolved_threads();
        Ok((ems, threads))
    } else {
        let ems = args.load_ems(Some(1))?;
        let threads = args.threads.unwrap_or_else(|| {
            std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
        });
        Ok((ems, threads.max(1)))
    }
}

/// Runs `run` on every cycle of `args` (loaded, tables built) on `threads` threads: the trip in
/// parallel, the outcomes in the order of `paths`. A trip that cannot be followed (when its
/// tables are built or in `run`) is an error naming the file, step and shortfall, or with
/// `--on-unfollowable skip` skipped and listed; any other error stops the command (the first
/// trip's in order).
pub(crate) fn over_trips<T: Send>(
    args: &ProblemArgs,
    ems: &Ems,
    paths: &[PathBuf],
    threads: usize,
    run: impl Fn(&Trip) -> Result<T> + Sync,
) -> Result<Outcomes<T>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the threads of the trips")?;
    let one = |path: &PathBuf| -> Result<T> {
        let (cycle, tables) = load_trip(ems, path)?;
        let trip = Trip { cycle, tables };
        run(&trip)
    };
    let results: Vec<Result<T>> = pool.install(|| paths.par_iter().map(one).collect());
    let mut done = Vec::with_capacity(results.len());
    let mut skipped = Vec::new();
    for (path, r) in paths.iter().zip(results) {
        match r {
            Ok(t) => done.push((path.clone(), t)),
            Err(e) if args.on_unfollowable == UnfollowableArg::Skip && is_unfollowable(&e) => {
                let line = crate::one_line(&e);
                let prefix = format!("{}: ", crate::paths::resolve(path).display());
                skipped.push(Skipped {
                    path: display(path),
                    reason: line.strip_prefix(&prefix).unwrap_or(&line).to_owned(),
                });
            }
            Err(e) => {
                let hint = if is_unfollowable(&e) && paths.len() > 1 {
                    " (`--on-unfollowable skip` leaves such a trip out)"
                } else {
                    ""
                };
                return Err(e.context(format!("trip {}{hint}", display(path))));
            }
        }
    }
    if done.is_empty() {
        anyhow::bail!(
            "every one of the {} cycles was skipped as unfollowable",
            paths.len()
        );
    }
    Ok(Outcomes {
        done,
        skipped,
        threads,
    })
}

/// A path as the user wrote it, resolved.
pub(crate) fn display(path: &Path) -> String {
    path.display().to_string()
}

/// Prints the skipped trips, one line each.
pub(crate) fn print_skipped(skipped: &[Skipped]) {
    for s in skipped {
        out!("skipped            {}: {}", s.path, s.reason);
    }
}

/// The shortfall of the steps driven with less than the cycle asks
/// (`--on-unfollowable drive`), one line; nothing if every step was followed.
pub(crate) fn print_undelivered(u: &lifedrive_ems::Undelivered) {
    if u.steps > 0 {
        out!(
            "undelivered        {} steps driven short: at most {:.1} N m, {:.1} kJ of wheel energy",
            u.steps,
            u.max_torque_nm,
            u.energy_j / 1e3
        );
    }
}
