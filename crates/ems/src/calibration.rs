//! Calibration against the paper: exactly three knobs, each by a bracketing search on a monotone
//! response of the DP optimum.
//!
//! 1. the vehicle mass, for the energy consumption (it rises with the mass);
//! 2. the face width of the ST1 sun, for the service life (the sun limits it, and its life rises
//!    with its face width: `sigma_H ~ b^-1/2`);
//! 3. the face width of the ST2 pinion, for the damage ratio `D_sun / D_pinion` (it rises with
//!    the pinion's face width).
//!
//! At the calibration weight `beta_1 = 1e2` the fatigue term is negligible next to the energy
//! (the paper: "no obvious change ... before beta_11"), so the optimum barely depends on the
//! face widths: the energy is set by the mass alone, the sun's damage by its face width and the
//! pinion's by its own. The knobs are therefore set one after the other in this order, and the
//! round is repeated until none moves (the interactions are small, a second round confirms).

use serde::{Deserialize, Serialize};

use lifedrive_powertrain::{DriveCycle, Speed4e};

use crate::{Ems, EmsError, EmsResult, OperatingTables, StageTables, Weights};

/// What the calibration aims at (the paper's figures at `beta_1`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CalibrationTargets {
    /// The weight of the calibration runs (`beta_1 = 1e2`).
    pub beta: f64,
    /// DP energy consumption, kWh/100 km (13.36, Table 2).
    pub energy_kwh_per_100km: f64,
    /// Service life, km (1.87e5, Table 2).
    pub service_life_km: f64,
    /// `D_sun / D_pinion` (2.3: the middle of 2.0..2.6, the paper's "more than two times").
    pub damage_ratio: f64,
    /// Each knob stops when its response is within this relative distance of its target.
    pub relative_tolerance: f64,
}

impl Default for CalibrationTargets {
    fn default() -> Self {
        Self {
            beta: 1e2,
            energy_kwh_per_100km: 13.36,
            service_life_km: 1.87e5,
            damage_ratio: 2.3,
            relative_tolerance: 1e-3,
        }
    }
}

/// The three knobs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Knobs {
    /// Vehicle test mass, kg.
    pub mass_kg: f64,
    /// Face width of the ST1 sun, mm.
    pub sun_face_width_mm: f64,
    /// Face width of the ST2 pinion, mm.
    pub pinion_face_width_mm: f64,
}

/// Where each knob is searched.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Brackets {
    /// Mass, kg.
    pub mass_kg: (f64, f64),
    /// Sun face width, mm.
    pub sun_face_width_mm: (f64, f64),
    /// Pinion face width, mm.
    pub pinion_face_width_mm: (f64, f64),
}

impl Default for Brackets {
    fn default() -> Self {
        Self {
            // Issue 2's range for a plausible Speed4E test mass.
            mass_kg: (1400.0, 2100.0),
            sun_face_width_mm: (3.0, 30.0),
            pinion_face_width_mm: (1.0, 30.0),
        }
    }
}

/// One evaluation of the search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CalibrationStep {
    /// 0 mass, 1 sun face width, 2 pinion face width.
    pub knob: usize,
    /// The value tried.
    pub value: f64,
    /// The response: kWh/100 km, km or the ratio.
    pub response: f64,
}

/// The calibrated knobs and what they give.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationReport {
    /// The knobs found.
    pub knobs: Knobs,
    /// The DP result with them at the target weight.
    pub result: EmsResult,
    /// Rounds over the three knobs (the last one moved none beyond the tolerance).
    pub rounds: usize,
    /// Every DP run of the search, in order (a knob set is run once; the final result's run
    /// is not included).
    pub history: Vec<CalibrationStep>,
    /// Knobs whose target lies beyond their bracket: each was set to the bracket end nearer the
    /// target, and its response misses the target by what the bracket allows.
    pub clamped: Vec<String>,
}

/// The problem with the three knobs set.
///
/// # Errors
/// [`EmsError::Powertrain`] / [`EmsError::Fatigue`] for values the components reject.
pub fn with_knobs(ems: &Ems, knobs: &Knobs) -> Result<Ems, EmsError> {
    let p = ems.powertrain();
    let mut vehicle = p.vehicle().clone();
    vehicle.mass_kg = knobs.mass_kg;
    let powertrain = Speed4e::new(
        vehicle,
        p.em1().clone(),
        p.em2().clone(),
        p.st1().clone(),
        p.st2().clone(),
    )?;
    let sun = ems.sun().with_face_width(knobs.sun_face_width_mm)?;
    let pinion = ems.pinion().with_face_width(knobs.pinion_face_width_mm)?;
    ems.with_powertrain(powertrain).with_parts(sun, pinion)
}

/// The knobs of a problem as it stands.
pub fn knobs_of(ems: &Ems) -> Knobs {
    Knobs {
        mass_kg: ems.powertrain().vehicle().mass_kg,
        sun_face_width_mm: ems.sun().spec().mesh.face_width_mm,
        pinion_face_width_mm: ems.pinion().spec().mesh.face_width_mm,
    }
}

/// The DP optimum of `ems` on `cycle` at `weights`.
///
/// # Errors
/// As [`Ems::stage_tables`] and [`Ems::dp`].
pub fn dp_on(ems: &Ems, cycle: &DriveCycle, weights: &Weights) -> Result<EmsResult, EmsError> {
    let tables = ems.stage_tables(cycle)?;
    ems.dp(&tables, weights)
}

/// The DP runs of a search over knobs: the operating points of the last mass are kept, so a
/// run that moves only face widths evaluates no map ([`Ems::assess`]).
pub(crate) struct KnobRuns<'a> {
    ems: &'a Ems,
    cycle: &'a DriveCycle,
    points: Option<OperatingTables>,
}

impl<'a> KnobRuns<'a> {
    pub(crate) fn new(ems: &'a Ems, cycle: &'a DriveCycle) -> Self {
        Self {
            ems,
            cycle,
            points: None,
        }
    }

    /// The problem with `knobs` and its stage tables.
    pub(crate) fn tables(&mut self, knobs: &Knobs) -> Result<(Ems, StageTables), EmsError> {
        let ems = with_knobs(self.ems, knobs)?;
        let points = match self.points.take() {
            Some(p) if p.powertrain() == ems.powertrain() => p,
            _ => ems.operating_tables(self.cycle)?,
        };
        let tables = ems.assess(&points);
        self.points = Some(points);
        Ok((ems, tables?))
    }

    /// The DP optimum with `knobs` at `weights`.
    fn dp(&mut self, knobs: &Knobs, weights: &Weights) -> Result<EmsResult, EmsError> {
        let (ems, tables) = self.tables(knobs)?;
        ems.dp(&tables, weights)
    }
}

/// Calibrates the three knobs of `ems` on `cycle` (the paper's WLTC class 3b), starting from
/// its current values, in the order mass, sun face width, pinion face width, each by a
/// bracketing search (regula falsi in log-log, Illinois-weighted) within its bracket; rounds repeat until no knob needs to move (at most 4).
///
/// A bracket is a physical range (the mass must stay a plausible test mass), so a target it
/// cannot reach does not widen it: the knob goes to the bracket end nearer the target and is
/// listed in [`CalibrationReport::clamped`]; whether the remaining miss is acceptable is the
/// caller's judgement (docs/calibration.md states ours).
///
/// `weights` gives the shift cost; its `beta` is replaced by the target's.
///
/// # Errors
/// [`EmsError::Calibration`] naming the knob when its response does not move monotonically
/// across the bracket; the errors of the runs.
pub fn calibrate(
    ems: &Ems,
    cycle: &DriveCycle,
    weights: &Weights,
    targets: &CalibrationTargets,
    brackets: &Brackets,
) -> Result<CalibrationReport, EmsError> {
    calibrate_with(&mut KnobRuns::new(ems, cycle), weights, targets, brackets)
}

/// [`calibrate`] with the runs' operating points kept in `runs` (for a caller that goes on
/// with the calibrated knobs).
pub(crate) fn calibrate_with(
    runs: &mut KnobRuns<'_>,
    weights: &Weights,
    targets: &CalibrationTargets,
    brackets: &Brackets,
) -> Result<CalibrationReport, EmsError> {
    let ems = runs.ems;
    let weights = Weights {
        beta: targets.beta,
        ..*weights
    };
    weights.validate()?;
    let mut knobs = knobs_of(ems);
    let mut history = Vec::new();
    let responses: [(&'static str, f64, (f64, f64)); 3] = [
        ("mass_kg", targets.energy_kwh_per_100km, brackets.mass_kg),
        (
            "st1_sun.face_width_mm",
            targets.service_life_km,
            brackets.sun_face_width_mm,
        ),
        (
            "st2_pinion.face_width_mm",
            targets.damage_ratio,
            brackets.pinion_face_width_mm,
        ),
    ];
    let tol = targets.relative_tolerance;
    let mut rounds = 0;
    let mut clamped = Vec::new();
    // The three responses of every knob set run so far: a knob set is never run twice.
    let mut seen: Vec<(Knobs, [f64; 3])> = Vec::new();
    loop {
        rounds += 1;
        let mut moved = false;
        for (knob, &(name, target, (lo, hi))) in responses.iter().enumerate() {
            let mut eval = |value: f64, history: &mut Vec<CalibrationStep>| {
                let mut k = knobs;
                set(&mut k, knob, value);
                let all = match seen.iter().find(|(s, _)| *s == k) {
                    Some((_, all)) => *all,
                    None => {
                        let r = runs.dp(&k, &weights)?;
                        let all = [response(&r, 0), response(&r, 1), response(&r, 2)];
                        seen.push((k, all));
                        history.push(CalibrationStep {
                            knob,
                            value,
                            response: all[knob],
                        });
                        all
                    }
                };
                Ok::<f64, EmsError>(all[knob])
            };
            let at = get(&knobs, knob);
            let current = eval(at, &mut history)?;
            if ((current - target) / target).abs() <= tol {
                continue;
            }
            // At a bracket end with the target beyond it: clamped (the response rises).
            if (at == hi && current < target) || (at == lo && current > target) {
                if !clamped.iter().any(|c| c == name) {
                    clamped.push(name.to_owned());
                }
                continue;
            }
            let (f_lo, f_hi) = (eval(lo, &mut history)?, eval(hi, &mut history)?);
            if f_lo > f_hi {
                return Err(EmsError::Calibration {
                    knob: name,
                    reason: format!(
                        "the response falls across the bracket [{lo}, {hi}] ({f_lo} to {f_hi}); \
                         bisection needs it to rise"
                    ),
                });
            }
            if target < f_lo || target > f_hi {
                let end = if target < f_lo { lo } else { hi };
                if !clamped.iter().any(|c| c == name) {
                    clamped.push(name.to_owned());
                }
                moved |= get(&knobs, knob) != end;
                set(&mut knobs, knob, end);
                continue;
            }
            // Regula falsi in log-log (the responses are close to power laws of the knobs:
            // life ~ b^6.6, energy ~ m^0.4), Illinois-weighted so that neither end sticks;
            // bisection where a logarithm is not defined.
            let (mut a, mut b) = ((lo, f_lo), (hi, f_hi));
            let mut best = (get(&knobs, knob), current);
            let mut side = 0i8;
            for _ in 0..60 {
                let m = log_interpolate(a, b, target);
                let f = eval(m, &mut history)?;
                if (f - target).abs() < (best.1 - target).abs() {
                    best = (m, f);
                }
                if ((f - target) / target).abs() <= tol || (b.0 - a.0) <= 1e-6 * b.0.abs() {
                    break;
                }
                if f < target {
                    a = (m, f);
                    if side == -1 {
                        b.1 = illinois(b.1, target);
                    }
                    side = -1;
                } else {
                    b = (m, f);
                    if side == 1 {
                        a.1 = illinois(a.1, target);
                    }
                    side = 1;
                }
            }
            set(&mut knobs, knob, best.0);
            moved = true;
        }
        if !moved || rounds >= 4 {
            break;
        }
    }
    let result = runs.dp(&knobs, &weights)?;
    Ok(CalibrationReport {
        knobs,
        result,
        rounds,
        history,
        clamped,
    })
}

/// The knob at which the line through `a` and `b` (knob, response) in log-log meets `target`,
/// kept inside the bracket's middle 98 %; the midpoint where a logarithm is not defined.
fn log_interpolate(a: (f64, f64), b: (f64, f64), target: f64) -> f64 {
    let mid = 0.5 * (a.0 + b.0);
    let ok = |v: f64| v.is_finite() && v > 0.0;
    if !(ok(a.0) && ok(b.0) && ok(a.1) && ok(b.1) && ok(target)) || a.1 == b.1 {
        return mid;
    }
    let t = (target.ln() - a.1.ln()) / (b.1.ln() - a.1.ln());
    if !t.is_finite() {
        return mid;
    }
    let t = t.clamp(0.01, 0.99);
    (a.0.ln() + t * (b.0.ln() - a.0.ln())).exp()
}

/// Illinois step: moves a stuck end's response halfway (in log) towards the target.
fn illinois(f: f64, target: f64) -> f64 {
    if f > 0.0 && target > 0.0 && f.is_finite() {
        (0.5 * (f.ln() + target.ln())).exp()
    } else {
        f
    }
}

fn get(k: &Knobs, knob: usize) -> f64 {
    match knob {
        0 => k.mass_kg,
        1 => k.sun_face_width_mm,
        _ => k.pinion_face_width_mm,
    }
}

fn set(k: &mut Knobs, knob: usize, value: f64) {
    match knob {
        0 => k.mass_kg = value,
        1 => k.sun_face_width_mm = value,
        _ => k.pinion_face_width_mm = value,
    }
}

fn response(r: &EmsResult, knob: usize) -> f64 {
    match knob {
        0 => r.energy_kwh_per_100km,
        1 => r.sun.life_km,
        _ => r.damage_ratio,
    }
}
