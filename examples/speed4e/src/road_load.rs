//! `speed4e road-load`: the wheel-side energy of a drive cycle (eqs. (1)-(2)).

use std::path::PathBuf;

use anyhow::Result;
use lifedrive_powertrain::Vehicle;
use serde::Serialize;

use crate::paths::{load_cycle, load_options, resolve, warn};

/// Arguments of `road-load`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Drive cycle, FASTSim CSV (`time_seconds,speed_meters_per_second,grade`); `-` reads it
    /// from standard input.
    #[arg(long, default_value = "cycles/wltc_class3b.csv")]
    pub(crate) cycle: PathBuf,
    /// Vehicle description (RON).
    #[arg(long, default_value = "maps/speed4e/vehicle.ron")]
    pub(crate) vehicle: PathBuf,
    /// Load values outside the plausible ranges (docs/powertrain.md) with a warning instead
    /// of an error.
    #[arg(long)]
    pub(crate) allow_implausible: bool,
    /// Resample the cycle to this step, s, before computing.
    #[arg(long)]
    pub(crate) step_s: Option<f64>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
    /// The memory budget (`--storage` has no effect here: there are no stage tables).
    #[command(flatten)]
    pub(crate) memory: crate::study::MemoryArgs,
}

/// The report, also the JSON object.
#[derive(Debug, Serialize)]
struct Report {
    cycle: String,
    cycle_path: String,
    vehicle_path: String,
    mass_kg: f64,
    step_s: f64,
    duration_s: f64,
    distance_km: f64,
    max_speed_kmh: f64,
    tractive_positive_kwh: f64,
    tractive_negative_kwh: f64,
    tractive_positive_kwh_per_100km: f64,
    tractive_negative_kwh_per_100km: f64,
}

const J_PER_KWH: f64 = 3.6e6;

pub(crate) fn run(args: &Args) -> Result<()> {
    let cycle_path = resolve(&args.cycle);
    let vehicle_path = resolve(&args.vehicle);
    let mut cycle = load_cycle(&args.cycle)?;
    if let Some(step_s) = args.step_s {
        cycle = cycle.resample(step_s)?;
    }
    let (vehicle, warnings) =
        Vehicle::from_ron_file_with(&vehicle_path, load_options(args.allow_implausible))?;
    warn(&warnings);
    let (estimate_bytes, budget_bytes) = (
        lifedrive_ems::cycle_bytes(cycle.step_count()),
        args.memory.budget(),
    );
    if estimate_bytes > budget_bytes {
        return Err(lifedrive_ems::EmsError::MemoryBudget {
            what: format!("the road load of {} steps", cycle.step_count()),
            storage: "cycle",
            estimate_bytes,
            budget_bytes,
        }
        .into());
    }
    let load = vehicle.road_load(&cycle)?;
    let distance_km = cycle.distance_m() / 1000.0;
    let positive = load.positive_energy_j() / J_PER_KWH;
    let negative = load.negative_energy_j() / J_PER_KWH;
    let per_100km = |kwh: f64| {
        if distance_km > 0.0 {
            kwh / distance_km * 100.0
        } else {
            0.0
        }
    };
    let report = Report {
        cycle: cycle.name().to_owned(),
        cycle_path: cycle_path.display().to_string(),
        vehicle_path: vehicle_path.display().to_string(),
        mass_kg: vehicle.mass_kg,
        step_s: cycle.step_s(),
        duration_s: cycle.duration_s(),
        distance_km,
        max_speed_kmh: cycle.max_speed_m_s() * 3.6,
        tractive_positive_kwh: positive,
        tractive_negative_kwh: negative,
        tractive_positive_kwh_per_100km: per_100km(positive),
        tractive_negative_kwh_per_100km: per_100km(negative),
    };
    if args.json {
        out!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(&report);
    }
    Ok(())
}

fn print_table(r: &Report) {
    out!("cycle              {} ({})", r.cycle, r.cycle_path);
    out!("vehicle            {} ({} kg)", r.vehicle_path, r.mass_kg);
    out!(
        "duration           {} s (step {} s)",
        r.duration_s,
        r.step_s
    );
    out!("distance           {:.3} km", r.distance_km);
    out!("max speed          {:.1} km/h", r.max_speed_kmh);
    out!(
        "traction energy    {:.3} kWh  ({:.2} kWh/100 km at the wheels)",
        r.tractive_positive_kwh,
        r.tractive_positive_kwh_per_100km
    );
    out!(
        "braking energy     {:.3} kWh  ({:.2} kWh/100 km at the wheels)",
        r.tractive_negative_kwh,
        r.tractive_negative_kwh_per_100km
    );
}
