//! Resolving the data paths of the command line.

use std::path::{Path, PathBuf};

use lifedrive_powertrain::{DriveCycle, LoadOptions};

/// The workspace root this binary was built in.
fn workspace_root() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    std::fs::canonicalize(&root).unwrap_or(root)
}

/// A relative path that does not exist from the current directory is looked up
/// in the workspace root, so the defaults work from any directory. If neither
/// exists the path is returned unchanged, for the error to name what was asked.
pub(crate) fn resolve(path: &Path) -> PathBuf {
    if path.is_absolute() || path.exists() {
        return path.to_owned();
    }
    let in_root = workspace_root().join(path);
    if in_root.exists() {
        in_root
    } else {
        path.to_owned()
    }
}

/// Reads the drive cycle at `path` (resolved as [`resolve`] does), or from standard input
/// when `path` is `-`.
pub(crate) fn load_cycle(path: &Path) -> anyhow::Result<DriveCycle> {
    if path == Path::new("-") {
        let stdin = std::io::stdin().lock();
        Ok(DriveCycle::from_csv_reader(
            "stdin",
            stdin,
            Path::new("<stdin>"),
        )?)
    } else {
        Ok(DriveCycle::from_csv_file(resolve(path))?)
    }
}

/// The load options of `--allow-implausible`.
pub(crate) fn load_options(allow_implausible: bool) -> LoadOptions {
    if allow_implausible {
        LoadOptions::allowing_implausible()
    } else {
        LoadOptions::default()
    }
}

/// Prints each warning of a load on stderr, one line each.
pub(crate) fn warn(warnings: &[impl std::fmt::Display]) {
    for w in warnings {
        eprintln!("warning: {w}");
    }
}
