//! The memory budget and the storage the strategies choose from it.
//!
//! A strategy over a whole cycle can keep the stage tables of every step (about 3.4 kB a step
//! on the default grid: the fast path, and one set of tables serves every weight), or build
//! each step's table when a pass reaches it and keep only what is small: the compact policy of
//! the backward pass (one control index per step and gear) and the running sums of the forward
//! pass ([`TableStorage::Streaming`]). [`Ems::memory_plan`](crate::Ems::memory_plan) estimates
//! both before anything is allocated and picks one within
//! [`EmsSettings::memory_budget_bytes`](crate::EmsSettings::memory_budget_bytes); a run that
//! fits neither is refused with the estimate ([`EmsError::MemoryBudget`]).

use serde::{Deserialize, Serialize};

use crate::EmsError;
use crate::result::StepRecord;
use crate::tables::{ControlLayout, Entry, Stage};

/// Where the stage tables of a run live: the storage a result was computed with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum TableStorage {
    /// The tables of every step are built once and kept ([`Ems::stage_tables`](crate::Ems::stage_tables)):
    /// the fastest, and the result keeps its per-step records.
    #[default]
    Tables,
    /// Each step's table is built when a pass reaches it, in blocks of
    /// [`STREAMING_BLOCK`] steps, and dropped after: the DP's backward pass keeps only the
    /// policy (a control index per step and gear), the forward pass rebuilds the tables it
    /// applies; the MPC keeps a window of the block and its horizon. The result has the same
    /// numbers, but no per-step records (a sink receives them instead).
    Streaming,
}

impl TableStorage {
    /// A short name (`tables`, `streaming`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Tables => "tables",
            Self::Streaming => "streaming",
        }
    }
}

/// Which storage the strategies may use ([`crate::EmsSettings::storage`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub enum StorageChoice {
    /// Keep the tables if the estimate fits the budget, else stream if that fits (the default).
    #[default]
    Auto,
    /// Always keep the tables (refused if they do not fit the budget).
    Tables,
    /// Always stream (refused if even that does not fit the budget).
    Streaming,
}

/// Steps per block of the streaming passes: the tables of one block (about 14 MB on the
/// default grid) are held at a time.
pub const STREAMING_BLOCK: usize = 4096;

/// What a run needs and which storage it gets, estimated before it starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct MemoryPlan {
    /// The storage chosen.
    pub storage: TableStorage,
    /// The estimate of the storage chosen, bytes.
    pub estimate_bytes: u64,
    /// The estimate with every table kept, bytes.
    pub tables_bytes: u64,
    /// The estimate when streaming, bytes.
    pub streaming_bytes: u64,
    /// The budget, bytes.
    pub budget_bytes: u64,
}

/// Bytes of one stage with its table.
pub(crate) fn stage_bytes(layout: ControlLayout) -> u64 {
    (std::mem::size_of::<Stage>() + layout.count() * std::mem::size_of::<Entry>()) as u64
}

/// Bytes of what every run over `steps` holds beside the tables: the cycle's samples (time,
/// speed, grade) and the road load's requests.
pub fn cycle_bytes(steps: usize) -> u64 {
    (steps as u64).saturating_mul(3 * 8 + 32)
}

/// Bytes per step of a result's per-step record.
pub(crate) const RECORD_BYTES: u64 = std::mem::size_of::<StepRecord>() as u64;

/// The default budget, bytes: a quarter of the machine's physical memory (`MemTotal` of
/// `/proc/meminfo`), no more than a cgroup's `memory.max` and half of the address space left
/// under the process's `RLIMIT_AS` (`/proc/self/limits`); 2 GiB where none of them can be read.
pub fn default_memory_budget_bytes() -> u64 {
    let physical = read_kib("/proc/meminfo", "MemTotal:").map(|kib| kib * 1024 / 4);
    let cgroup = std::fs::read_to_string("/sys/fs/cgroup/memory.max")
        .ok()
        .and_then(|s| s.trim().parse::<u64>().ok())
        .map(|b| b / 2);
    let address = address_space_limit().map(|limit| {
        let used = read_kib("/proc/self/status", "VmSize:").map_or(0, |kib| kib * 1024);
        limit.saturating_sub(used) / 2
    });
    [physical, cgroup, address]
        .into_iter()
        .flatten()
        .min()
        .unwrap_or(2 << 30)
}

/// A `Name:   1234 kB` line's value of a `/proc` file.
fn read_kib(path: &str, key: &str) -> Option<u64> {
    let text = std::fs::read_to_string(path).ok()?;
    let line = text.lines().find(|l| l.starts_with(key))?;
    line[key.len()..].split_whitespace().next()?.parse().ok()
}

/// The soft `RLIMIT_AS` of this process (`Max address space` of `/proc/self/limits`), if any.
fn address_space_limit() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = text.lines().find(|l| l.starts_with("Max address space"))?;
    line["Max address space".len()..]
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// Bytes in words: `1.2 GB`, `340 MB`, `12 kB`.
pub(crate) fn human(bytes: u64) -> String {
    let b = bytes as f64;
    if b >= 1e9 {
        format!("{:.2} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.0} MB", b / 1e6)
    } else if b >= 1e3 {
        format!("{:.0} kB", b / 1e3)
    } else {
        format!("{bytes} B")
    }
}

/// Parses a byte count with an optional unit: `300000000`, `300M`, `300MB`, `1.5G`, `512MiB`
/// (k, M, G, T are powers of 1000, Ki, Mi, Gi, Ti of 1024; `B` optional).
///
/// # Errors
/// [`EmsError::Setting`] for anything else, or zero.
pub fn parse_bytes(text: &str) -> Result<u64, EmsError> {
    let bad = || {
        crate::error::setting(
            "memory_budget",
            format!("`{text}`"),
            "a positive size such as 300M, 1.5G, 512MiB or a byte count",
        )
    };
    let t = text.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let value: f64 = number.parse().map_err(|_| bad())?;
    let unit = unit.trim();
    let unit = unit.strip_suffix(['B', 'b']).unwrap_or(unit);
    let factor = match unit {
        "" => 1.0,
        "k" | "K" => 1e3,
        "M" | "m" => 1e6,
        "G" | "g" => 1e9,
        "T" | "t" => 1e12,
        "Ki" => 1024.0,
        "Mi" => 1024.0 * 1024.0,
        "Gi" => 1024.0 * 1024.0 * 1024.0,
        "Ti" => 1024.0 * 1024.0 * 1024.0 * 1024.0,
        _ => return Err(bad()),
    };
    let bytes = value * factor;
    if !(bytes.is_finite() && bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(bad());
    }
    Ok(bytes as u64)
}

/// Picks the storage for estimates `tables` and `streaming` under `choice` and `budget`.
///
/// # Errors
/// [`EmsError::MemoryBudget`] naming `what`, the estimate and the budget.
pub(crate) fn choose(
    what: &str,
    choice: StorageChoice,
    tables: u64,
    streaming: u64,
    budget: u64,
) -> Result<MemoryPlan, EmsError> {
    let plan = |storage, estimate_bytes| MemoryPlan {
        storage,
        estimate_bytes,
        tables_bytes: tables,
        streaming_bytes: streaming,
        budget_bytes: budget,
    };
    let refuse = |storage: TableStorage, estimate_bytes| EmsError::MemoryBudget {
        what: what.to_owned(),
        storage: storage.name(),
        estimate_bytes,
        budget_bytes: budget,
    };
    match choice {
        StorageChoice::Tables if tables <= budget => Ok(plan(TableStorage::Tables, tables)),
        StorageChoice::Tables => Err(refuse(TableStorage::Tables, tables)),
        StorageChoice::Streaming if streaming <= budget => {
            Ok(plan(TableStorage::Streaming, streaming))
        }
        StorageChoice::Streaming => Err(refuse(TableStorage::Streaming, streaming)),
        StorageChoice::Auto if tables <= budget => Ok(plan(TableStorage::Tables, tables)),
        StorageChoice::Auto if streaming <= budget => Ok(plan(TableStorage::Streaming, streaming)),
        StorageChoice::Auto => Err(refuse(TableStorage::Streaming, streaming.min(tables))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_units() {
        assert_eq!(parse_bytes("300M").unwrap(), 300_000_000);
        assert_eq!(parse_bytes("300MB").unwrap(), 300_000_000);
        assert_eq!(parse_bytes("1.5G").unwrap(), 1_500_000_000);
        assert_eq!(parse_bytes("512MiB").unwrap(), 512 << 20);
        assert_eq!(parse_bytes("1000").unwrap(), 1000);
        for bad in ["", "0", "-1", "12X", "M", "1e9"] {
            assert!(parse_bytes(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_choice_follows_the_budget() {
        let c = |choice, budget| choose("dp", choice, 1000, 100, budget);
        assert_eq!(
            c(StorageChoice::Auto, 1000).unwrap().storage,
            TableStorage::Tables
        );
        assert_eq!(
            c(StorageChoice::Auto, 999).unwrap().storage,
            TableStorage::Streaming
        );
        assert_eq!(
            c(StorageChoice::Streaming, 5000).unwrap().storage,
            TableStorage::Streaming
        );
        assert!(c(StorageChoice::Tables, 999).is_err());
        let e = c(StorageChoice::Auto, 99).unwrap_err().to_string();
        assert!(e.contains("100 B") && e.contains("99 B"), "{e}");
        assert!(default_memory_budget_bytes() > 0);
    }
}
