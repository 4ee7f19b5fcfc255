//! The measurements of docs/calibration.md and docs/formulation.md on WLTC class 3b: grid
//! convergence, the beta sweep of eq. (20), the baselines, MPC against DP, the accumulated
//! formulation and the shift cost. Prints Markdown tables.
//!
//! `cargo run --release -p lifedrive-ems --example study`

use std::time::Instant;

use lifedrive_ems::{
    AccumulatedSettings, DamageMeasure, DecayTable, Ems, EmsResult, EmsSettings, MpcOptions,
    Prediction, ShiftCost, SpeedPrediction, Weights, paper_beta, paper_betas,
};
use lifedrive_powertrain::DriveCycle;

fn row(label: &str, r: &EmsResult, reference: Option<&EmsResult>) {
    let (de, dl) = reference.map_or((String::new(), String::new()), |b| {
        (
            format!(
                " ({:+.2} %)",
                100.0 * (r.energy_kwh_per_100km / b.energy_kwh_per_100km - 1.0)
            ),
            format!(
                " ({:+.1} %)",
                100.0 * (r.service_life_km / b.service_life_km - 1.0)
            ),
        )
    });
    println!(
        "| {label} | {:.3}{de} | {:.3e} | {:.3e} | {:.2} | {:.4e}{dl} | {} | {} | {:.1} |",
        r.energy_kwh_per_100km,
        r.sun.damage.worst(),
        r.pinion.damage.worst(),
        r.damage_ratio,
        r.service_life_km,
        r.limiting_part,
        r.shift_count,
        r.runtime_s * 1e3,
    );
}

fn header(first: &str) {
    println!(
        "| {first} | kWh/100 km | D_sun | D_pinion | D_sun/D_pinion | service life km | limiting | shifts | runtime ms |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let cycle = DriveCycle::from_csv_file(format!("{root}/cycles/wltc_class3b.csv"))?;
    let dir = format!("{root}/maps/speed4e");
    let ems = Ems::from_dir(&dir, EmsSettings::default())?;
    let b1 = paper_beta(1)?;
    let b14 = paper_beta(14)?;

    println!("## Grid convergence\n");
    println!(
        "| EM1 step N m | controls | beta | kWh/100 km | change vs next finer | service life km | tables ms | DP ms |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for beta in [b1, b14] {
        let mut rows = Vec::new();
        for step in [8.0, 4.0, 2.0, 1.0, 0.5] {
            let e = ems.with_settings(EmsSettings::with_em1_step(step))?;
            let tables = e.stage_tables(&cycle)?;
            let r = e.dp(&tables, &Weights::beta(beta))?;
            rows.push((step, tables.layout().count(), r, tables.build_s()));
        }
        for (i, (step, count, r, ts)) in rows.iter().enumerate() {
            let change = rows.get(i + 1).map_or("".to_owned(), |n| {
                format!(
                    "{:+.4} %",
                    100.0 * (r.energy_kwh_per_100km / n.2.energy_kwh_per_100km - 1.0)
                )
            });
            println!(
                "| {step} | {count} | {beta:.0e} | {:.5} | {change} | {:.4e} | {:.1} | {:.1} |",
                r.energy_kwh_per_100km,
                r.service_life_km,
                ts * 1e3,
                r.runtime_s * 1e3
            );
        }
    }

    let tables = ems.stage_tables(&cycle)?;
    println!(
        "\nTables: {} stages x {} controls, {} operating points, {:.1} ms; Pareto controls per stage {:.2}\n",
        tables.len(),
        tables.layout().count(),
        tables.operating_points(),
        tables.build_s() * 1e3,
        tables
            .stages()
            .iter()
            .map(|s| s.entries.iter().filter(|e| e.pareto).count())
            .sum::<usize>() as f64
            / tables.len() as f64
    );

    println!("## Beta sweep (DP, default shift cost)\n");
    let started = Instant::now();
    let sweep = ems.dp_sweep(&tables, &paper_betas(), &Weights::default())?;
    let sweep_s = started.elapsed().as_secs_f64();
    header("p (beta)");
    for (p, r) in sweep.iter().enumerate() {
        row(&format!("{p} ({:.1e})", r.beta), r, Some(&sweep[1]));
    }
    println!("\nSweep of 20 betas: {:.1} ms", sweep_s * 1e3);
    let (best_p, best) = sweep
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.service_life_km.total_cmp(&b.1.service_life_km))
        .ok_or("empty")?;
    println!(
        "Best beta: p = {best_p} ({:.1e}): life {:+.1} %, energy {:+.2} % against beta_1; sum dd^2 at beta_1 {:.3e}",
        best.beta,
        100.0 * (best.service_life_km / sweep[1].service_life_km - 1.0),
        100.0 * (best.energy_kwh_per_100km / sweep[1].energy_kwh_per_100km - 1.0),
        sweep[1].fatigue_deviation_sq
    );

    println!("\n## Flanks at beta_1 and beta_14 (DP)\n");
    println!("| beta | sun drive | sun coast | pinion drive | pinion coast |");
    println!("|---|---|---|---|---|");
    for p in [1, 14] {
        let r = &sweep[p];
        println!(
            "| {:.0e} | {:.3e} | {:.3e} | {:.3e} | {:.3e} |",
            r.beta,
            r.sun.damage.drive,
            r.sun.damage.coast,
            r.pinion.damage.drive,
            r.pinion.damage.coast
        );
    }

    println!("\n## Baselines and MPC against DP\n");
    for (name, beta) in [("beta_1", b1), ("beta_14", b14)] {
        println!("\n### {name}\n");
        let w = Weights::beta(beta);
        let dp = ems.dp(&tables, &w)?;
        header("strategy");
        row("DP", &dp, None);
        row("greedy", &ems.greedy(&tables, &w)?, Some(&dp));
        row("EM1 only", &ems.em1_only(&tables, &w)?, Some(&dp));
        for m_p in [1, 5, 9, 15, 30] {
            let r = ems.mpc(&tables, &w, &MpcOptions::new(m_p, 1))?;
            row(
                &format!("MPC m_p = {m_p}, exp-decay, speed held"),
                &r,
                Some(&dp),
            );
        }
        for m_p in [5, 9, 15] {
            let o = MpcOptions::new(m_p, 1).with_prediction(Prediction::ExpDecay {
                table: DecayTable::paper(),
                speed: SpeedPrediction::Dynamics,
            });
            row(
                &format!("MPC m_p = {m_p}, exp-decay, speed by dynamics"),
                &ems.mpc(&tables, &w, &o)?,
                Some(&dp),
            );
            let o = MpcOptions::new(m_p, 1).with_prediction(Prediction::HoldLast);
            row(
                &format!("MPC m_p = {m_p}, hold-last"),
                &ems.mpc(&tables, &w, &o)?,
                Some(&dp),
            );
            let o = MpcOptions::new(m_p, 1).with_prediction(Prediction::PerfectPreview);
            row(
                &format!("MPC m_p = {m_p}, perfect preview"),
                &ems.mpc(&tables, &w, &o)?,
                Some(&dp),
            );
        }
    }

    println!("\n## Shift cost\n");
    header("beta, shift cost");
    for (name, beta) in [("beta_1", b1), ("beta_14", b14)] {
        for (sname, shift) in [
            ("none", ShiftCost::NONE),
            ("default", ShiftCost::default()),
            (
                "constant 500 J",
                ShiftCost {
                    constant_j: 500.0,
                    rotor_factor: 1.0,
                },
            ),
        ] {
            let r = ems.dp(&tables, &Weights { beta, shift })?;
            row(&format!("{name}, {sname}"), &r, None);
            let g = ems.greedy(&tables, &Weights { beta, shift })?;
            row(&format!("{name}, {sname}, greedy"), &g, None);
        }
    }

    println!("\n## Accumulated formulation against stepwise\n");
    println!(
        "| beta | formulation | kWh/100 km | D_sun | D_pinion | Delta_N | service life km | shifts | runtime ms |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for measure in [DamageMeasure::BothFlanks, DamageMeasure::DriveFlanks] {
        let settings = AccumulatedSettings {
            measure,
            ..AccumulatedSettings::default()
        };
        for beta in [0.0, 1e9, 1e10, 2e10, 5e10, 1e11, 1e12, 1e14] {
            let r = ems.dp_accumulated(&tables, &Weights::beta(beta), &settings)?;
            println!(
                "| {beta:.0e} | accumulated, {measure:?} | {:.3} | {:.3e} | {:.3e} | {:.2e} | {:.4e} | {} | {:.0} |",
                r.energy_kwh_per_100km,
                r.sun.damage.worst(),
                r.pinion.damage.worst(),
                r.damage_difference,
                r.service_life_km,
                r.shift_count,
                r.runtime_s * 1e3
            );
        }
    }
    for p in [1, 10, 14, 17] {
        let r = &sweep[p];
        println!(
            "| {:.0e} | stepwise | {:.3} | {:.3e} | {:.3e} | {:.2e} | {:.4e} | {} | {:.1} |",
            r.beta,
            r.energy_kwh_per_100km,
            r.sun.damage.worst(),
            r.pinion.damage.worst(),
            r.damage_difference,
            r.service_life_km,
            r.shift_count,
            r.runtime_s * 1e3
        );
    }
    Ok(())
}
