//! How robust the study's conclusions are to the fatigue conventions: for each convention set,
//! recalibrate the three knobs, then sweep `beta` and compare MPC with DP.

use serde::{Deserialize, Serialize};

use lifedrive_fatigue::{MinerRule, StaticConvention};
use lifedrive_powertrain::DriveCycle;

use crate::calibration::{Brackets, CalibrationTargets, KnobRuns, Knobs, calibrate_with, knobs_of};
use crate::settings::{Conventions, FlankAccounting, MpcOptions, Weights, paper_betas};
use crate::{Ems, EmsError, EmsResult};

/// The paper's best weight index and its gains over `beta_1` (life, energy), %.
pub const PAPER_BETA14_GAIN_PCT: (f64, f64) = (13.6, 1.7);

/// The convention sets of the study: the 4 Miner variants x the 2 static conventions x the 2
/// consistent flank accountings (worse flank throughout, summed flanks throughout), `beta` raw.
pub fn convention_sets() -> Vec<Conventions> {
    let mut out = Vec::with_capacity(16);
    for miner in [
        MinerRule::Original,
        MinerRule::Elementary,
        MinerRule::Haibach,
        MinerRule::IsoLongLife,
    ] {
        for static_convention in [
            StaticConvention::ProportionalToEndurance,
            StaticConvention::UnityInfluenceFactors,
        ] {
            for flanks in [FlankAccounting::WorseFlank, FlankAccounting::SummedFlanks] {
                out.push(Conventions {
                    miner,
                    static_convention,
                    flanks,
                    ..Conventions::default()
                });
            }
        }
    }
    out
}

/// Options of the sensitivity study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SensitivityOptions {
    /// What the recalibration aims at (the paper's figures at `beta_1`).
    pub targets: CalibrationTargets,
    /// Where each knob is searched.
    pub brackets: Brackets,
    /// The shift cost of every run (its `beta` is replaced).
    pub weights: Weights,
    /// The receding-horizon controller compared with DP (default `m_p = 5`, `m_c = 1`,
    /// exp-decay).
    pub mpc: MpcOptions,
    /// The onset of the sweep is the first `p` whose life differs from `beta_1`'s by more than
    /// this fraction (default 0.01).
    pub onset_tolerance: f64,
}

impl Default for SensitivityOptions {
    fn default() -> Self {
        Self {
            targets: CalibrationTargets::default(),
            brackets: Brackets::default(),
            weights: Weights::default(),
            mpc: MpcOptions::new(5, 1),
            onset_tolerance: 0.01,
        }
    }
}

/// Life gain and energy cost of a weight against `beta_1`, %.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gain {
    /// The index `p` of eq. (20).
    pub p: usize,
    /// Service life against `beta_1`'s, %.
    pub life_gain_pct: f64,
    /// Energy against `beta_1`'s, %.
    pub energy_cost_pct: f64,
}

/// The Cauchy-Schwarz bound at one DP result: `sum_k (dD_sun,k - dD_pinion,k)^2 >= (D_sun -
/// D_pinion)^2 / n` over the `n` steps where the car moves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CauchySchwarz {
    /// `sum_k (dD_sun,k - dD_pinion,k)^2`.
    pub sum_sq: f64,
    /// `D_sun - D_pinion` (both flanks).
    pub difference: f64,
    /// Steps with a nonzero speed.
    pub moving_steps: usize,
    /// `difference^2 / moving_steps`.
    pub bound: f64,
}

impl CauchySchwarz {
    /// The bound of a result.
    pub fn of(r: &EmsResult) -> Self {
        let moving_steps = r.steps.iter().filter(|s| s.speed_m_s > 0.0).count();
        let difference = r.damage_difference;
        Self {
            sum_sq: r.fatigue_deviation_sq,
            difference,
            moving_steps,
            bound: if moving_steps > 0 {
                difference * difference / moving_steps as f64
            } else {
                0.0
            },
        }
    }

    /// Whether the bound holds (with a relative rounding allowance of 1e-9).
    pub fn holds(&self) -> bool {
        self.sum_sq >= self.bound * (1.0 - 1e-9)
    }
}

/// The recalibration of one convention set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recalibration {
    /// The knobs used afterwards (the calibrated ones, or the starting ones if it failed).
    pub knobs: Knobs,
    /// Whether every target was reached within the tolerance.
    pub reached: bool,
    /// For every target missed: which, and why (a bracket end, a non-monotone response).
    pub misses: Vec<String>,
    /// DP at `beta_1` with the knobs: kWh/100 km, service life km, `D_sun / D_pinion`.
    pub energy_kwh_per_100km: f64,
    /// Service life at `beta_1`, km.
    pub service_life_km: f64,
    /// `D_sun / D_pinion` at `beta_1`.
    pub damage_ratio: f64,
    /// DP runs the calibration took.
    pub runs: usize,
}

/// What one convention set gives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SetOutcome {
    /// The conventions.
    pub conventions: Conventions,
    /// The recalibration.
    pub calibration: Recalibration,
    /// Service life of each `p` of eq. (20), km.
    pub lives_km: Vec<f64>,
    /// Energy of each `p`, kWh/100 km.
    pub energies_kwh_per_100km: Vec<f64>,
    /// The first `p` whose life differs from `beta_1`'s by more than the tolerance (`None`: no
    /// weight moves it).
    pub onset_p: Option<usize>,
    /// `beta_14` against `beta_1`.
    pub beta14: Gain,
    /// The weight of longest life against `beta_1`.
    pub best: Gain,
    /// MPC against DP at `beta_14`: energy, %.
    pub mpc_energy_gap_pct: f64,
    /// MPC against DP at `beta_14`: service life, %.
    pub mpc_life_gap_pct: f64,
    /// The Cauchy-Schwarz bound at `beta_1`.
    pub cauchy_schwarz_beta1: CauchySchwarz,
    /// Whether the bound held at every `p`.
    pub cauchy_schwarz_holds: bool,
    /// Distance of the `beta_14` point from the paper's +13.6 % / +1.7 %, relative to each:
    /// `sqrt(((L - 13.6)/13.6)^2 + ((E - 1.7)/1.7)^2)`.
    pub distance_to_paper: f64,
}

fn pct(a: f64, b: f64) -> f64 {
    100.0 * (a / b - 1.0)
}

/// The study for one convention set: `ems` (its knobs the starting point) is given
/// `conventions`, recalibrated on `cycle`, swept over eq. (20) and run with MPC at `beta_14`.
///
/// # Errors
/// As [`Ems::stage_tables`], [`Ems::dp_sweep`] and [`Ems::mpc`]; a target the calibration
/// cannot reach is reported in [`Recalibration::misses`], not as an error.
pub fn sensitivity_set(
    ems: &Ems,
    cycle: &DriveCycle,
    conventions: Conventions,
    options: &SensitivityOptions,
) -> Result<SetOutcome, EmsError> {
    let settings = crate::EmsSettings {
        conventions,
        ..ems.settings().clone()
    };
    let base = ems.with_settings(settings)?;
    let targets = &options.targets;
    let clamped_names = [
        "mass_kg",
        "st1_sun.face_width_mm",
        "st2_pinion.face_width_mm",
    ];
    let mut knob_runs = KnobRuns::new(&base, cycle);
    let (knobs, misses, runs) =
        match calibrate_with(&mut knob_runs, &options.weights, targets, &options.brackets) {
            Ok(report) => {
                let misses = report
                    .clamped
                    .iter()
                    .filter(|k| {
                        // The mass sits at the top of its physical range with the energy within
                        // 2 % of the paper's (docs/calibration.md): accepted.
                        *k != "mass_kg"
                            || (report.result.energy_kwh_per_100km / targets.energy_kwh_per_100km
                                - 1.0)
                                .abs()
                                > 0.02
                    })
                    .map(|k| format!("{k}: the target lies beyond the bracket"))
                    .collect();
                (report.knobs, misses, report.history.len() + 1)
            }
            Err(EmsError::Calibration { knob, reason }) => {
                (knobs_of(&base), vec![format!("{knob}: {reason}")], 0)
            }
            Err(e) => return Err(e),
        };
    let (calibrated, tables) = knob_runs.tables(&knobs)?;
    let betas = paper_betas();
    let sweep = calibrated.dp_sweep(&tables, &betas, &options.weights)?;
    let b1 = &sweep[1];
    let tol = targets.relative_tolerance;
    let mut misses: Vec<String> = misses;
    for (name, got, want) in [
        (
            "energy",
            b1.energy_kwh_per_100km,
            targets.energy_kwh_per_100km,
        ),
        ("service life", b1.service_life_km, targets.service_life_km),
        ("damage ratio", b1.damage_ratio, targets.damage_ratio),
    ] {
        // The energy may sit at the mass bracket's end (2 % allowed, docs/calibration.md).
        let allowed = if name == "energy" { 0.02 } else { 10.0 * tol };
        let within = ((got - want) / want).abs() <= allowed;
        if !within {
            let knob = clamped_names[match name {
                "energy" => 0,
                "service life" => 1,
                _ => 2,
            }];
            let why = if misses.iter().any(|m| m.starts_with(knob)) {
                "at the bracket's end"
            } else {
                "the response jumps across the target: it is not continuous in the knob (the \
                 damage comes from a few steps above the knee)"
            };
            misses.push(format!(
                "{name}: {got:.4e} against the target {want:.4e} ({:+.2} %), {why}",
                pct(got, want)
            ));
        }
    }
    let reached = misses.is_empty();
    let gain = |p: usize| Gain {
        p,
        life_gain_pct: pct(sweep[p].service_life_km, b1.service_life_km),
        energy_cost_pct: pct(sweep[p].energy_kwh_per_100km, b1.energy_kwh_per_100km),
    };
    let onset_p = (2..sweep.len()).find(|&p| {
        ((sweep[p].service_life_km / b1.service_life_km) - 1.0).abs() > options.onset_tolerance
    });
    let best_p = (0..sweep.len())
        .max_by(|&a, &b| {
            sweep[a]
                .service_life_km
                .total_cmp(&sweep[b].service_life_km)
        })
        .unwrap_or(14);
    let beta14 = gain(14);
    let dp14 = &sweep[14];
    let mpc = calibrated.mpc(
        &tables,
        &Weights {
            beta: betas[14],
            ..options.weights
        },
        &options.mpc,
    )?;
    let (pl, pe) = PAPER_BETA14_GAIN_PCT;
    Ok(SetOutcome {
        conventions,
        calibration: Recalibration {
            knobs,
            reached,
            misses,
            energy_kwh_per_100km: b1.energy_kwh_per_100km,
            service_life_km: b1.service_life_km,
            damage_ratio: b1.damage_ratio,
            runs,
        },
        lives_km: sweep.iter().map(|r| r.service_life_km).collect(),
        energies_kwh_per_100km: sweep.iter().map(|r| r.energy_kwh_per_100km).collect(),
        onset_p,
        beta14,
        best: gain(best_p),
        mpc_energy_gap_pct: pct(mpc.energy_kwh_per_100km, dp14.energy_kwh_per_100km),
        mpc_life_gap_pct: pct(mpc.service_life_km, dp14.service_life_km),
        cauchy_schwarz_beta1: CauchySchwarz::of(b1),
        cauchy_schwarz_holds: sweep.iter().all(|r| CauchySchwarz::of(r).holds()),
        distance_to_paper: (((beta14.life_gain_pct - pl) / pl).powi(2)
            + ((beta14.energy_cost_pct - pe) / pe).powi(2))
        .sqrt(),
    })
}

/// The threads [`sensitivity`] spreads `sets` convention sets over: the EMS settings' thread
/// count ([`crate::EmsSettings::resolved_threads`]), at most one per set.
pub fn sensitivity_threads(ems: &Ems, sets: usize) -> usize {
    ems.settings().resolved_threads().clamp(1, sets.max(1))
}

/// [`sensitivity_set`] for every set of `sets`, in order, on [`sensitivity_threads`] threads:
/// the sets are independent, each thread takes every `threads`-th set and the order is kept.
/// On more than one thread each set's DP solves run serially, so the study uses the threads
/// it was given and no more (a stepwise DP stage has too little work to pay for a split:
/// `docs/benchmarks.md`). The outcomes do not depend on the thread count.
///
/// # Errors
/// As [`sensitivity_set`] (the first set's error, in order).
pub fn sensitivity(
    ems: &Ems,
    cycle: &DriveCycle,
    sets: &[Conventions],
    options: &SensitivityOptions,
) -> Result<Vec<SetOutcome>, EmsError> {
    let threads = sensitivity_threads(ems, sets.len());
    if threads == 1 {
        return sets
            .iter()
            .map(|&c| sensitivity_set(ems, cycle, c, options))
            .collect();
    }
    let serial = ems.with_settings(crate::EmsSettings {
        threads: Some(1),
        ..ems.settings().clone()
    })?;
    let run = |c: Conventions| sensitivity_set(&serial, cycle, c, options);
    let mut done: Vec<(usize, Result<SetOutcome, EmsError>)> = Vec::with_capacity(sets.len());
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let run = &run;
                scope.spawn(move || {
                    (t..sets.len())
                        .step_by(threads)
                        .map(|i| (i, run(sets[i])))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        for h in handles {
            match h.join() {
                Ok(part) => done.extend(part),
                // A panic is a bug, not an outcome: it goes on unwinding in the caller.
                Err(payload) => std::panic::resume_unwind(payload),
            }
        }
    });
    // Every index is exactly one thread's: sorted, they are the sets in order.
    done.sort_by_key(|(i, _)| *i);
    done.into_iter().map(|(_, r)| r).collect()
}

/// The index of the outcome closest to the paper's `beta_14` point.
pub fn closest_to_paper(outcomes: &[SetOutcome]) -> Option<usize> {
    (0..outcomes.len()).min_by(|&a, &b| {
        outcomes[a]
            .distance_to_paper
            .total_cmp(&outcomes[b].distance_to_paper)
    })
}
