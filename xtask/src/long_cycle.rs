//! `cargo xtask long-cycle`: a long synthetic drive cycle on standard output, a base cycle
//! repeated, for the memory and runtime benchmarks of long drives (never committed: a 10^6-sample
//! cycle is 25 MB of CSV).

use std::io::Write;
use std::path::Path;

use lifedrive_powertrain::DriveCycle;

/// Writes `samples` samples of `base` repeated (1 s apart when the base is on 1 s steps) as
/// FASTSim CSV to standard output.
pub(crate) fn run(root: &Path, samples: usize, base: &Path) -> anyhow::Result<()> {
    let path = if base.is_absolute() {
        base.to_owned()
    } else {
        root.join(base)
    };
    let cycle = DriveCycle::from_csv_file(&path)?;
    let (speed, grade, step) = (cycle.speed_m_s(), cycle.grade(), cycle.step_s());
    let n = speed.len();
    let stdout = std::io::stdout().lock();
    let mut out = std::io::BufWriter::new(stdout);
    let mut write = || -> std::io::Result<()> {
        writeln!(out, "time_seconds,speed_meters_per_second,grade")?;
        for k in 0..samples {
            let i = k % n;
            writeln!(out, "{},{:.6},{}", k as f64 * step, speed[i], grade[i])?;
        }
        out.flush()
    };
    match write() {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}
