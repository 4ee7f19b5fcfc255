//! `speed4e sensitivity`: for each fatigue convention set, recalibrate the three knobs, sweep
//! beta and compare MPC (`m_p = 5`) with DP.

use std::fmt::Write as _;
use std::time::Instant;

use anyhow::Result;
use lifedrive_ems::{
    SensitivityOptions, SetOutcome, closest_to_paper, convention_sets, miner_name, sensitivity,
    sensitivity_threads, static_name,
};

use crate::study::{Loaded, ProblemArgs, print_json};

/// Arguments of `sensitivity`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    #[command(flatten)]
    pub(crate) problem: ProblemArgs,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
}

/// The study over every convention set, with its wall-clock time.
pub(crate) struct Sensitivity {
    pub(crate) outcomes: Vec<SetOutcome>,
    pub(crate) closest: Option<usize>,
    pub(crate) seconds: f64,
    pub(crate) threads: usize,
}

/// Runs every convention set of [`convention_sets`] on the EMS settings' threads (`--threads`,
/// default all cores) with [`sensitivity`], which spreads the independent sets over them and
/// keeps their order.
pub(crate) fn compute(loaded: &Loaded) -> Result<Sensitivity> {
    let started = Instant::now();
    let sets = convention_sets();
    let options = SensitivityOptions::default();
    let threads = sensitivity_threads(&loaded.ems, sets.len());
    let outcomes = sensitivity(&loaded.ems, &loaded.cycle, &sets, &options)?;
    let closest = closest_to_paper(&outcomes);
    Ok(Sensitivity {
        outcomes,
        closest,
        seconds: started.elapsed().as_secs_f64(),
        threads,
    })
}

pub(crate) fn run(args: &Args) -> Result<()> {
    let loaded = args.problem.load(2 * lifedrive_ems::PAPER_BETA_COUNT)?;
    let s = compute(&loaded)?;
    if args.json {
        #[derive(serde::Serialize)]
        struct Json<'a> {
            sets: &'a [SetOutcome],
            closest_to_paper: Option<usize>,
            seconds: f64,
            threads: usize,
        }
        return print_json(&Json {
            sets: &s.outcomes,
            closest_to_paper: s.closest,
            seconds: s.seconds,
            threads: s.threads,
        });
    }
    out!("{}", table(&s));
    Ok(())
}

/// A percentage with its sign, `infinite` (a life that becomes infinite) or `n/a`.
fn pc(v: f64, digits: usize) -> String {
    if v.is_nan() {
        "n/a".to_owned()
    } else if v.is_infinite() {
        "infinite".to_owned()
    } else {
        format!("{v:+.digits$} %")
    }
}

fn opt_p(p: Option<usize>) -> String {
    p.map_or_else(|| "none".to_owned(), |p| p.to_string())
}

/// The markdown table of the study, with the closest set named.
pub(crate) fn table(s: &Sensitivity) -> String {
    let mut r = String::new();
    let _ = writeln!(
        r,
        "| # | Miner | static | flanks | calibrated (sun / pinion mm, kg) | beta_1 life km | onset p | best p | beta_14 life / energy | best life / energy | MPC m_p = 5 vs DP at beta_14 (energy / life) | sum dD^2 at beta_1 | C-S bound |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (i, o) in s.outcomes.iter().enumerate() {
        let c = &o.conventions;
        let k = &o.calibration.knobs;
        let cal = if o.calibration.reached {
            format!(
                "{:.3} / {:.3}, {:.0}",
                k.sun_face_width_mm, k.pinion_face_width_mm, k.mass_kg
            )
        } else {
            format!(
                "{:.3} / {:.3}, {:.0}; missed: {}",
                k.sun_face_width_mm,
                k.pinion_face_width_mm,
                k.mass_kg,
                o.calibration.misses.join("; ")
            )
        };
        let bold = if Some(i) == s.closest { "**" } else { "" };
        let cs = &o.cauchy_schwarz_beta1;
        let _ = writeln!(
            r,
            "| {bold}{i}{bold} | {} | {} | {} | {cal} | {:.3e} | {} | {} | {} / {} | {} / {} | {} / {} | {:.2e} | {:.2e} ({}) |",
            miner_name(c.miner),
            static_name(c.static_convention),
            c.flanks.name(),
            o.calibration.service_life_km,
            opt_p(o.onset_p),
            o.best.p,
            pc(o.beta14.life_gain_pct, 1),
            pc(o.beta14.energy_cost_pct, 2),
            pc(o.best.life_gain_pct, 1),
            pc(o.best.energy_cost_pct, 2),
            pc(o.mpc_energy_gap_pct, 2),
            pc(o.mpc_life_gap_pct, 1),
            cs.sum_sq,
            cs.bound,
            if o.cauchy_schwarz_holds {
                "holds at every p"
            } else {
                "BROKEN"
            },
        );
    }
    if let Some(o) = s.closest.and_then(|i| s.outcomes.get(i).map(|o| (i, o))) {
        let (i, o) = o;
        let _ = writeln!(
            r,
            "\nClosest to the paper's beta_14 point (+13.6 % life, +1.7 % energy): set {i} ({}), \
             {:+.1} % life for {:+.2} % energy (relative distance {:.2}).",
            o.conventions.label(),
            o.beta14.life_gain_pct,
            o.beta14.energy_cost_pct,
            o.distance_to_paper
        );
    }
    let _ = writeln!(
        r,
        "\n{} sets in {:.2} s on {} thread(s).",
        s.outcomes.len(),
        s.seconds,
        s.threads
    );
    r
}
