//! `lifedrive.ems`: the Speed4E study (maps, stage tables, DP, the beta sweep, MPC).

use std::path::PathBuf;
use std::sync::Arc;

use lifedrive_ems::{
    BetaScaling, Bounds, Command, Conventions, DecayTable, Ems, EmsResult, EmsSettings,
    FlankAccounting, Knobs, MinerRule, MpcOptions, OnUnfollowable, Prediction, PredictorSpec,
    SensitivityOptions, Speed4eController, SpeedPrediction, StageTables, StaticConvention,
    StaticLimits, TrainedSpeed, TripSet, Weights, closest_to_paper, convention_sets,
    fit_speed_predictor, knobs_of, paper_beta, paper_betas, sensitivity, sensitivity_threads,
    trip_speeds, with_knobs,
};
use lifedrive_mpc::{FallbackReason, StepStatus};
use lifedrive_powertrain::{CycleStep, LoadOptions};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::cycles::PyCycle;
use crate::errors;

/// The Speed4E powertrain with its maps and gear parts, loaded from a directory
/// (`maps/speed4e`: `vehicle.ron`, `em1.ron`, `em2.ron`, `st1.ron`, `st2.ron`, `st1_sun.ron`,
/// `st2_pinion.ron`).
#[pyclass(module = "lifedrive.ems", name = "Ems", frozen)]
pub(crate) struct PyEms {
    /// Shared with the controllers built on it (they borrow it).
    inner: Arc<Ems>,
}

/// The stage tables of one cycle: every strategy and weight reuses them.
#[pyclass(module = "lifedrive.ems", name = "StageTables", frozen)]
pub(crate) struct PyStageTables {
    inner: Arc<StageTables>,
}

#[pymethods]
impl PyStageTables {
    /// The cycle's name.
    #[getter]
    fn cycle_name(&self) -> &str {
        self.inner.cycle_name()
    }

    /// Number of stages (cycle steps).
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Step, s.
    #[getter]
    fn step_s(&self) -> f64 {
        self.inner.step_s()
    }

    /// Distance, m.
    #[getter]
    fn distance_m(&self) -> f64 {
        self.inner.distance_m()
    }
}

/// The predictor named as the CLI's `--predictor` (`speed4e mpc`), with the same parameters;
/// the trained ones (`markov`, `arx`) are fitted on the train trips of `trips_dir/SPLIT.tsv`.
fn prediction(predictor: &str, speed: &str, trips_dir: Option<&PathBuf>) -> PyResult<Prediction> {
    let speed = match speed {
        "hold" => SpeedPrediction::Hold,
        "dynamics" => SpeedPrediction::Dynamics,
        other => {
            return Err(errors::input(format!(
                "`speed` is {other:?}: expected \"hold\" or \"dynamics\""
            )));
        }
    };
    let bounds = Bounds::new(0.0, f64::INFINITY);
    let trained = |kind: TrainedSpeed| -> PyResult<Prediction> {
        let Some(dir) = trips_dir else {
            return Err(errors::input(format!(
                "`predictor` {predictor:?} is fitted on the train trips of a SPLIT.tsv: give \
                 `trips_dir` (the repository's cycles/real)"
            )));
        };
        let train = trip_speeds(dir, TripSet::Train).map_err(errors::ems)?;
        fit_speed_predictor(kind, &train)
            .map(Prediction::Speed)
            .map_err(errors::ems)
    };
    match predictor {
        "exp-decay" | "exp_decay" => Ok(Prediction::ExpDecay {
            table: DecayTable::paper(),
            speed,
        }),
        "hold" => Ok(Prediction::HoldLast),
        "perfect" => Ok(Prediction::PerfectPreview),
        "constant-acceleration" => Ok(Prediction::Speed(PredictorSpec::ConstantAcceleration {
            bounds,
        })),
        "decaying-acceleration" => Ok(Prediction::Speed(PredictorSpec::DecayingAcceleration {
            time_constant_s: 3.0,
            step_s: 1.0,
            bounds,
        })),
        "markov" => trained(TrainedSpeed::Markov),
        "arx" => trained(TrainedSpeed::Arx),
        other => Err(errors::input(format!(
            "`predictor` is {other:?}: expected one of {}",
            PREDICTORS.map(|p| format!("{p:?}")).join(", ")
        ))),
    }
}

/// The predictor names of [`prediction`] (the CLI's `--predictor` values).
const PREDICTORS: [&str; 7] = [
    "exp-decay",
    "hold",
    "perfect",
    "constant-acceleration",
    "decaying-acceleration",
    "markov",
    "arx",
];

/// Horizons and predictor of a receding-horizon run, checked.
fn mpc_options(
    prediction_horizon: usize,
    control_horizon: usize,
    predictor: &str,
    speed: &str,
    trips_dir: Option<&PathBuf>,
) -> PyResult<MpcOptions> {
    let options = MpcOptions::new(prediction_horizon, control_horizon)
        .with_prediction(prediction(predictor, speed, trips_dir)?);
    options.validate().map_err(errors::ems)?;
    Ok(options)
}

/// A setting named as its CLI flag, with the values the CLI accepts.
fn choice<T: Copy>(flag: &str, value: &str, options: &[(&str, T)]) -> PyResult<T> {
    options
        .iter()
        .find(|(name, _)| *name == value)
        .map(|(_, v)| *v)
        .ok_or_else(|| {
            let names: Vec<String> = options.iter().map(|(n, _)| format!("{n:?}")).collect();
            errors::input(format!(
                "`{flag}` is {value:?}: expected one of {}",
                names.join(", ")
            ))
        })
}

/// The settings of `Ems.load`'s keywords (the CLI's `--miner`, `--static`, `--flanks`,
/// `--beta-scaling`, `--static-limits`).
#[allow(clippy::too_many_arguments)]
fn settings(
    threads: Option<usize>,
    em1_step_nm: f64,
    miner: &str,
    static_convention: &str,
    flanks: &str,
    beta_scaling: &str,
    static_limits: &str,
) -> PyResult<EmsSettings> {
    let defaults = EmsSettings::default();
    let s = EmsSettings {
        em1_step_nm,
        conventions: Conventions {
            miner: choice(
                "miner",
                miner,
                &[
                    ("original", MinerRule::Original),
                    ("elementary", MinerRule::Elementary),
                    ("haibach", MinerRule::Haibach),
                    ("iso-long-life", MinerRule::IsoLongLife),
                ],
            )?,
            static_convention: choice(
                "static",
                static_convention,
                &[
                    ("proportional", StaticConvention::ProportionalToEndurance),
                    ("iso-method-b", StaticConvention::UnityInfluenceFactors),
                ],
            )?,
            flanks: choice(
                "flanks",
                flanks,
                &[
                    ("worse-flank-life", FlankAccounting::WorseFlankLife),
                    ("worse-flank", FlankAccounting::WorseFlank),
                    ("summed-flanks", FlankAccounting::SummedFlanks),
                ],
            )?,
            beta_scaling: choice(
                "beta_scaling",
                beta_scaling,
                &[
                    ("raw", BetaScaling::Raw),
                    ("per-second", BetaScaling::PerSecond),
                ],
            )?,
        },
        static_limits: choice(
            "static_limits",
            static_limits,
            &[
                ("enforce", StaticLimits::Enforce),
                ("best-admissible", StaticLimits::BestAdmissible),
                ("ignore", StaticLimits::Ignore),
            ],
        )?,
        // `None`: all cores, as the CLI's default.
        threads,
        // The budget, storage and block of the CLI's defaults.
        memory_budget_bytes: defaults.memory_budget_bytes,
        storage: defaults.storage,
        streaming_block_steps: defaults.streaming_block_steps,
    };
    s.validate().map_err(errors::ems)?;
    Ok(s)
}

/// A serde value as the Python object `json.loads` makes of its JSON (non-finite numbers are
/// `None`, as in the CLI's JSON).
pub(crate) fn json_value<'py, T: serde::Serialize>(
    py: Python<'py>,
    value: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| errors::input(format!("cannot represent a result as JSON: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}

fn weights(beta: f64) -> PyResult<Weights> {
    let w = Weights::beta(beta);
    w.validate().map_err(errors::ems)?;
    Ok(w)
}

#[pymethods]
impl PyEms {
    /// Loads the powertrain and gear parts of a directory. The keywords are the CLI's flags
    /// with their values: `miner` (`"original"`, `"elementary"`, `"haibach"`,
    /// `"iso-long-life"`), `static` (`"proportional"`, `"iso-method-b"`), `flanks`
    /// (`"worse-flank-life"`, `"worse-flank"`, `"summed-flanks"`), `beta_scaling` (`"raw"`,
    /// `"per-second"`), `static_limits` (`"enforce"`, `"best-admissible"`, `"ignore"`),
    /// `allow_implausible` (implausible file values become Python warnings, not errors),
    /// `em1_step_nm` (EM1's torque grid step) and `threads` (of every DP solve and of the
    /// sensitivity study; `None`: all cores, the CLI's `--threads`; results do not depend on
    /// it), `on_unfollowable` (`"error"`: a step the car cannot follow is an error naming it;
    /// `"drive"`: it is driven with the most the powertrain delivers and the result counts
    /// the shortfall, the CLI's `--on-unfollowable`).
    #[staticmethod]
    #[pyo3(signature = (dir, *, miner = "elementary", r#static = "proportional",
        flanks = "worse-flank-life", beta_scaling = "raw", static_limits = "enforce",
        allow_implausible = false, em1_step_nm = 4.0, threads = None,
        on_unfollowable = "error"))]
    #[allow(clippy::too_many_arguments)]
    fn load(
        py: Python<'_>,
        dir: PathBuf,
        miner: &str,
        r#static: &str,
        flanks: &str,
        beta_scaling: &str,
        static_limits: &str,
        allow_implausible: bool,
        em1_step_nm: f64,
        threads: Option<usize>,
        on_unfollowable: &str,
    ) -> PyResult<Self> {
        let on_unfollowable = choice(
            "on_unfollowable",
            on_unfollowable,
            &[
                (OnUnfollowable::Error.name(), OnUnfollowable::Error),
                (OnUnfollowable::Drive.name(), OnUnfollowable::Drive),
            ],
        )?;
        let settings = settings(
            threads,
            em1_step_nm,
            miner,
            r#static,
            flanks,
            beta_scaling,
            static_limits,
        )?;
        let options = if allow_implausible {
            LoadOptions::allowing_implausible()
        } else {
            LoadOptions::default()
        };
        let (inner, warnings) = py
            .detach(|| Ems::from_dir_with(&dir, settings, options))
            .map_err(errors::ems)?;
        for w in &warnings {
            let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
            let message = std::ffi::CString::new(w.to_string().replace('\0', " "))
                .map_err(|e| errors::input(e.to_string()))?;
            PyErr::warn(py, &category, &message, 1)?;
        }
        Ok(Self {
            inner: Arc::new(inner.with_on_unfollowable(on_unfollowable)),
        })
    }

    /// The three calibration knobs as they stand: `mass_kg` (vehicle test mass),
    /// `sun_face_width_mm` (ST1 sun) and `pinion_face_width_mm` (ST2 pinion).
    #[getter]
    fn knobs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_value(py, &knobs_of(&self.inner))
    }

    /// The same study with some of the three knobs changed (the others kept): a design of a
    /// sweep.
    #[pyo3(signature = (*, mass_kg = None, sun_face_width_mm = None, pinion_face_width_mm = None))]
    fn with_knobs(
        &self,
        mass_kg: Option<f64>,
        sun_face_width_mm: Option<f64>,
        pinion_face_width_mm: Option<f64>,
    ) -> PyResult<Self> {
        let now = knobs_of(&self.inner);
        let knobs = Knobs {
            mass_kg: mass_kg.unwrap_or(now.mass_kg),
            sun_face_width_mm: sun_face_width_mm.unwrap_or(now.sun_face_width_mm),
            pinion_face_width_mm: pinion_face_width_mm.unwrap_or(now.pinion_face_width_mm),
        };
        with_knobs(&self.inner, &knobs)
            .map(|inner| Self {
                inner: Arc::new(inner),
            })
            .map_err(errors::ems)
    }

    /// The settings the study was loaded with: `em1_step_nm`, `conventions` (as in the
    /// results) and `static_limits`.
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_value(py, self.inner.settings())
    }

    /// The stage tables of `cycle` (built once per cycle).
    fn stage_tables(&self, py: Python<'_>, cycle: &PyCycle) -> PyResult<PyStageTables> {
        let c = cycle.inner.clone();
        py.detach(|| self.inner.stage_tables(&c))
            .map(|t| PyStageTables { inner: Arc::new(t) })
            .map_err(errors::ems)
    }

    /// The offline optimum (DP) over the whole cycle for fatigue weight `beta`.
    fn dp(&self, py: Python<'_>, tables: &PyStageTables, beta: f64) -> PyResult<PyEmsResult> {
        let w = weights(beta)?;
        py.detach(|| self.inner.dp(&tables.inner, &w))
            .map(PyEmsResult::from)
            .map_err(errors::ems)
    }

    /// Wall-clock seconds of `repeats` calls of the Rust `Ems::dp` timed inside Rust (no Python
    /// in the loop): the reference for the binding's overhead (docs/benchmarks.md).
    fn time_dp(
        &self,
        py: Python<'_>,
        tables: &PyStageTables,
        beta: f64,
        repeats: usize,
    ) -> PyResult<Vec<f64>> {
        let w = weights(beta)?;
        py.detach(|| {
            let mut times = Vec::with_capacity(repeats);
            for _ in 0..repeats {
                let started = std::time::Instant::now();
                let r = self.inner.dp(&tables.inner, &w)?;
                times.push(started.elapsed().as_secs_f64());
                std::hint::black_box(r);
            }
            Ok(times)
        })
        .map_err(errors::ems)
    }

    /// DP for every `beta` of `betas` on one reused solver workspace.
    fn dp_sweep(
        &self,
        py: Python<'_>,
        tables: &PyStageTables,
        betas: Vec<f64>,
    ) -> PyResult<Vec<PyEmsResult>> {
        let w = weights(0.0)?;
        py.detach(|| self.inner.dp_sweep(&tables.inner, &betas, &w))
            .map(|v| v.into_iter().map(PyEmsResult::from).collect())
            .map_err(errors::ems)
    }

    /// The receding-horizon controller over the cycle: `prediction_horizon` (`m_p`),
    /// `control_horizon` (`m_c`), `predictor` as the CLI's `--predictor`: `"exp-decay"` (the
    /// paper's), `"hold"`, `"perfect"`, `"constant-acceleration"`, `"decaying-acceleration"`,
    /// `"markov"` or `"arx"` (the last two fitted on the train trips of
    /// `trips_dir/SPLIT.tsv`), and for exp-decay how the speed follows (`"hold"` or
    /// `"dynamics"`).
    #[pyo3(signature = (tables, beta, prediction_horizon = 9, control_horizon = 1,
        predictor = "exp-decay", speed = "hold", trips_dir = None))]
    #[allow(clippy::too_many_arguments)]
    fn mpc(
        &self,
        py: Python<'_>,
        tables: &PyStageTables,
        beta: f64,
        prediction_horizon: usize,
        control_horizon: usize,
        predictor: &str,
        speed: &str,
        trips_dir: Option<PathBuf>,
    ) -> PyResult<PyEmsResult> {
        let w = weights(beta)?;
        let options = mpc_options(
            prediction_horizon,
            control_horizon,
            predictor,
            speed,
            trips_dir.as_ref(),
        )?;
        py.detach(|| self.inner.mpc(&tables.inner, &w, &options))
            .map(PyEmsResult::from)
            .map_err(errors::ems)
    }

    /// The sensitivity study (`speed4e sensitivity --json`) on `cycle`: for each of the 16
    /// fatigue convention sets, the three knobs recalibrated, the beta sweep of eq. (20) and
    /// MPC (`m_p = 5`) against DP at `beta_14`. The sets run on the study's `threads` (each
    /// set's solves then serial; the outcomes do not depend on it). Returns the CLI's JSON as
    /// a dict: `sets` (one dict per set), `closest_to_paper`, `seconds`, `threads`;
    /// non-finite numbers are `None`, as in the JSON.
    fn sensitivity<'py>(&self, py: Python<'py>, cycle: &PyCycle) -> PyResult<Bound<'py, PyAny>> {
        let sets = convention_sets();
        let options = SensitivityOptions::default();
        let threads = sensitivity_threads(&self.inner, sets.len());
        let started = std::time::Instant::now();
        let c = cycle.inner.clone();
        let outcomes = py
            .detach(|| sensitivity(&self.inner, &c, &sets, &options))
            .map_err(errors::ems)?;
        let summary = serde_json::json!({
            "sets": outcomes,
            "closest_to_paper": closest_to_paper(&outcomes),
            "seconds": started.elapsed().as_secs_f64(),
            "threads": threads,
        });
        json_value(py, &summary)
    }
}

/// The trips of `dir/SPLIT.tsv`: a list of `(path, set)` with `set` `"train"` or `"test"`
/// (the trip sets of a sweep; the trained predictors are fitted on `"train"` only).
#[pyfunction(name = "trip_split")]
fn py_trip_split(dir: PathBuf) -> PyResult<Vec<(PathBuf, &'static str)>> {
    lifedrive_ems::trip_split(&dir)
        .map(|v| {
            v.into_iter()
                .map(|(p, s)| {
                    let set = match s {
                        TripSet::Train => "train",
                        TripSet::Test => "test",
                    };
                    (p, set)
                })
                .collect()
        })
        .map_err(errors::ems)
}

/// `beta_p` of the paper's eq. (20) (`p` in 0..=19).
#[pyfunction(name = "paper_beta")]
fn py_paper_beta(p: usize) -> PyResult<f64> {
    paper_beta(p).map_err(errors::ems)
}

/// The 20 weights of eq. (20).
#[pyfunction(name = "paper_betas")]
fn py_paper_betas() -> Vec<f64> {
    paper_betas().to_vec()
}

/// The outcome of one strategy on one cycle, with numpy trajectories.
#[pyclass(module = "lifedrive.ems", name = "EmsResult", frozen)]
pub(crate) struct PyEmsResult {
    inner: EmsResult,
}

impl From<EmsResult> for PyEmsResult {
    fn from(inner: EmsResult) -> Self {
        Self { inner }
    }
}

#[pymethods]
impl PyEmsResult {
    /// The fatigue weight.
    #[getter]
    fn beta(&self) -> f64 {
        self.inner.beta
    }

    /// The cycle's name.
    #[getter]
    fn cycle(&self) -> &str {
        self.inner.cycle.as_str()
    }

    /// Distance, km.
    #[getter]
    fn distance_km(&self) -> f64 {
        self.inner.distance_km
    }

    /// Battery energy over the cycle, kWh.
    #[getter]
    fn energy_kwh(&self) -> f64 {
        self.inner.energy_kwh
    }

    /// The same per 100 km.
    #[getter]
    fn energy_kwh_per_100km(&self) -> f64 {
        self.inner.energy_kwh_per_100km
    }

    /// Battery energy including shifts, J.
    #[getter]
    fn battery_energy_j(&self) -> f64 {
        self.inner.battery_energy_j
    }

    /// Changes of ST2 position.
    #[getter]
    fn shift_count(&self) -> usize {
        self.inner.shift_count
    }

    /// `sum_k (dD_sun,k - dD_pinion,k)^2`.
    #[getter]
    fn fatigue_deviation_sq(&self) -> f64 {
        self.inner.fatigue_deviation_sq
    }

    /// `D_sun - D_pinion` (both flanks).
    #[getter]
    fn damage_difference(&self) -> f64 {
        self.inner.damage_difference
    }

    /// The stepwise objective, J.
    #[getter]
    fn objective_j(&self) -> f64 {
        self.inner.objective_j
    }

    /// `D_sun / D_pinion`, worse flanks.
    #[getter]
    fn damage_ratio(&self) -> f64 {
        self.inner.damage_ratio
    }

    /// The shorter of the two parts' lives, km.
    #[getter]
    fn service_life_km(&self) -> f64 {
        self.inner.service_life_km
    }

    /// The part that limits the service life.
    #[getter]
    fn limiting_part(&self) -> &str {
        self.inner.limiting_part.as_str()
    }

    /// Wall-clock time of the strategy, s.
    #[getter]
    fn runtime_s(&self) -> f64 {
        self.inner.runtime_s
    }

    /// Wall-clock time of the stage tables, s.
    #[getter]
    fn tables_s(&self) -> f64 {
        self.inner.tables_s
    }

    /// The engine's evaluations.
    #[getter]
    fn evaluations(&self) -> u64 {
        self.inner.evaluations
    }

    /// Receding-horizon steps that fell back to a one-step solve.
    #[getter]
    fn fallbacks(&self) -> usize {
        self.inner.fallbacks
    }

    /// The strategy's name (`dp`, `mpc`, ...).
    #[getter]
    fn strategy(&self) -> &'static str {
        self.inner.strategy.name()
    }

    /// The per-step trajectory: a dict of numpy arrays, one per `StepRecord` field.
    fn trajectory<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let s = &self.inner.steps;
        macro_rules! col {
            ($($f:ident),*) => {
                $(d.set_item(stringify!($f), PyArray1::from_vec(py, s.iter().map(|r| r.$f as f64).collect()))?;)*
            };
        }
        col!(
            time_s,
            speed_m_s,
            wheel_speed_rad_s,
            wheel_torque_nm,
            wheel_power_w,
            control,
            gear,
            em1_torque_nm,
            em1_speed_rad_s,
            em2_torque_nm,
            em2_speed_rad_s,
            battery_power_w,
            loss_power_w,
            brake_power_w,
            auxiliary_power_w,
            shift_energy_j,
            sun_stress_mpa,
            pinion_stress_mpa,
            sun_damage,
            pinion_damage
        );
        Ok(d)
    }

    /// The summary with the keys of `speed4e dp --json` (for MPC, without the CLI's run
    /// settings and solve times; `threads` the count the DP solves ran with), plus `objective_j`, `evaluations`, `fallbacks` and
    /// `trajectory` (numpy arrays). Non-finite numbers (an infinite life) are `None`, as in the
    /// JSON; `conventions`, `static_limits`, `limiting_mode` and the per-part `parts` (pitting
    /// and bending) are spelled as there.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.inner;
        let flanks = r.conventions.flanks;
        let summary = serde_json::json!({
            "strategy": r.strategy.name(),
            "cycle": r.cycle,
            "beta": r.beta,
            "distance_km": r.distance_km,
            "energy_kwh": r.energy_kwh,
            "energy_kwh_per_100km": r.energy_kwh_per_100km,
            "damage_per_cycle": {
                "st1_sun": r.sun.damage.accounted(flanks),
                "st2_pinion": r.pinion.damage.accounted(flanks),
            },
            "fatigue_life_km": { "st1_sun": r.sun.life_km, "st2_pinion": r.pinion.life_km },
            "service_life_km": r.service_life_km,
            "limiting_part": r.limiting_part,
            "limiting_mode": r.limiting_mode,
            "conventions": r.conventions,
            "static_limits": r.static_limits,
            "overload_steps": r.overload_steps,
            "max_overload": r.max_overload,
            "on_unfollowable": r.on_unfollowable,
            "undelivered": r.undelivered,
            "parts": { "st1_sun": r.sun, "st2_pinion": r.pinion },
            "shifts": r.shift_count,
            "runtime_s": r.runtime_s,
            "tables_s": r.tables_s,
            "fatigue_deviation_sq": r.fatigue_deviation_sq,
            "fatigue_term": r.fatigue_term,
            "damage_ratio": r.damage_ratio,
            "objective_j": r.objective_j,
            "evaluations": r.evaluations,
            "fallbacks": r.fallbacks,
            "threads": r.threads,
            "storage": r.storage,
        });
        let d = json_value(py, &summary)?.cast_into::<PyDict>()?;
        d.set_item("trajectory", self.trajectory(py)?)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "EmsResult(strategy={:?}, cycle={:?}, beta={:e}, energy_kwh_per_100km={:.4}, \
             service_life_km={:.4e})",
            self.inner.strategy.name(),
            self.inner.cycle,
            self.inner.beta,
            self.inner.energy_kwh_per_100km,
            self.inner.service_life_km
        )
    }
}

// ---------------------------------------------------------------------------------------------
// The controller stepped from Python

self_cell::self_cell!(
    /// A controller with the study it borrows (kept alive by the `Arc`).
    struct ControllerCell {
        owner: Arc<Ems>,
        #[not_covariant]
        dependent: Speed4eController,
    }
);

/// The Speed4E MPC strategy as a controller a Python plant loop steps: built once, then one
/// `step` per step with what the plant measured over it (its mean speed, acceleration and
/// grade), returning a `Command` (EM1 torque, ST2 position, status, solve time). `Ems.mpc`
/// replays a cycle through the same Rust controller, so a Python loop over a cycle's steps
/// (`Cycle.steps()`) started with `steps=len(cycle) - 1` gives the same commands.
#[pyclass(module = "lifedrive.ems", name = "Speed4eController")]
pub(crate) struct PyController {
    cell: std::sync::Mutex<ControllerCell>,
    step_s: f64,
}

fn locked(
    c: &std::sync::Mutex<ControllerCell>,
) -> PyResult<std::sync::MutexGuard<'_, ControllerCell>> {
    c.lock()
        .map_err(|_| errors::input("the controller failed in another call and cannot go on"))
}

#[pymethods]
impl PyController {
    /// A controller on `study` for fatigue weight `beta`, with the options of `Ems.mpc`
    /// (`prediction_horizon`, `control_horizon`, `predictor`, `speed`, `trips_dir`), for steps
    /// of `step_s` seconds, started (as `start(steps)`). `"perfect"` needs the future and
    /// cannot be stepped: its `step` raises the engine's error.
    #[new]
    #[pyo3(signature = (study, beta, *, prediction_horizon = 9, control_horizon = 1,
        predictor = "exp-decay", speed = "hold", trips_dir = None, step_s = 1.0, steps = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        study: &PyEms,
        beta: f64,
        prediction_horizon: usize,
        control_horizon: usize,
        predictor: &str,
        speed: &str,
        trips_dir: Option<PathBuf>,
        step_s: f64,
        steps: Option<usize>,
    ) -> PyResult<Self> {
        let w = weights(beta)?;
        let options = mpc_options(
            prediction_horizon,
            control_horizon,
            predictor,
            speed,
            trips_dir.as_ref(),
        )?;
        let cell = ControllerCell::try_new(study.inner.clone(), |ems| {
            let mut c = Speed4eController::new(ems, &w, &options, step_s)?;
            c.start(steps)?;
            Ok::<_, lifedrive_ems::EmsError>(c)
        })
        .map_err(errors::ems)?;
        Ok(Self {
            cell: std::sync::Mutex::new(cell),
            step_s,
        })
    }

    /// Starts a new run at step 0 in neutral, forgetting the history. With `steps` the run has
    /// that many steps and the horizon shrinks at its end (as `Ems.mpc` does); with `None` every
    /// horizon has `m_p` stages.
    #[pyo3(signature = (steps = None))]
    fn start(&self, steps: Option<usize>) -> PyResult<()> {
        locked(&self.cell)?
            .with_dependent_mut(|_, c| c.start(steps))
            .map_err(errors::ems)
    }

    /// Decides the next step from what the plant measured over it: mean speed (m/s),
    /// acceleration (m/s^2, the driver's request), grade (rise over run) and duration (s;
    /// default the controller's `step_s`).
    #[pyo3(signature = (speed_m_s, acceleration_m_s2, grade = 0.0, duration_s = None))]
    fn step(
        &self,
        py: Python<'_>,
        speed_m_s: f64,
        acceleration_m_s2: f64,
        grade: f64,
        duration_s: Option<f64>,
    ) -> PyResult<PyCommand> {
        let duration_s = duration_s.unwrap_or(self.step_s);
        let measured = CycleStep {
            duration_s,
            speed_m_s,
            acceleration_m_s2,
            distance_m: speed_m_s * duration_s,
            grade,
        };
        // The lock is taken without the GIL, so that a thread waiting for it never blocks one
        // that holds it and needs the GIL.
        py.detach(|| {
            self.cell
                .lock()
                .map(|mut cell| cell.with_dependent_mut(|_, c| c.step(&measured)))
                .map_err(|_| ())
        })
        .map_err(|_| errors::input("the controller failed in another call and cannot go on"))?
        .map(PyCommand::from)
        .map_err(errors::ems)
    }

    /// The engaged ST2 position (0 neutral, 1 first, 2 second; neutral at the start).
    #[getter]
    fn gear(&self) -> PyResult<u8> {
        Ok(locked(&self.cell)?.with_dependent(|_, c| c.gear().index()))
    }

    /// The step the next call decides.
    #[getter]
    fn next_step(&self) -> PyResult<usize> {
        Ok(locked(&self.cell)?.with_dependent(|_, c| c.next_step()))
    }

    /// Step duration the controller was built for, s.
    #[getter]
    fn step_s(&self) -> f64 {
        self.step_s
    }
}

/// What the controller commands for one step.
#[pyclass(module = "lifedrive.ems", name = "Command", frozen)]
pub(crate) struct PyCommand {
    inner: Command,
}

impl From<Command> for PyCommand {
    fn from(inner: Command) -> Self {
        Self { inner }
    }
}

/// A step status as a name: `solved`, `planned`, `target_missed` or `fallback`.
fn status_name(s: StepStatus) -> &'static str {
    match s {
        StepStatus::Solved => "solved",
        StepStatus::Planned { .. } => "planned",
        StepStatus::TargetMissed { .. } => "target_missed",
        StepStatus::Fallback { .. } => "fallback",
        _ => "unknown",
    }
}

#[pymethods]
impl PyCommand {
    /// The step decided (0, 1, ... since the start).
    #[getter]
    fn step(&self) -> usize {
        self.inner.step
    }

    /// The control's index in the step's table (`EmsResult.trajectory()["control"]`).
    #[getter]
    fn control(&self) -> usize {
        self.inner.control
    }

    /// EM1 torque command, N m (EM2 covers the rest of the wheel request).
    #[getter]
    fn em1_torque_nm(&self) -> f64 {
        self.inner.em1_torque_nm
    }

    /// ST2 position command: 0 neutral, 1 first, 2 second.
    #[getter]
    fn gear(&self) -> u8 {
        self.inner.gear.index()
    }

    /// How the control was obtained: `"solved"` (a horizon solve), `"planned"` (from an earlier
    /// plan, `m_c > 1`), `"target_missed"` or `"fallback"` (a one-step solve).
    #[getter]
    fn status(&self) -> &'static str {
        status_name(self.inner.status)
    }

    /// Why the step fell back: `"horizon"` (the horizon problem had no feasible control),
    /// `"plant_rejected"` (the true step refused the planned control), or `None`.
    #[getter]
    fn fallback_reason(&self) -> Option<&'static str> {
        self.inner.fallback().map(|r| match r {
            FallbackReason::Horizon(_) => "horizon",
            FallbackReason::PlantRejected => "plant_rejected",
            _ => "other",
        })
    }

    /// Stages of the horizon solved for this command (1 for a fallback, 0 for a planned step).
    #[getter]
    fn horizon(&self) -> usize {
        self.inner.horizon
    }

    /// The controller's computing time for this command, s.
    #[getter]
    fn solve_s(&self) -> f64 {
        self.inner.solve_s
    }

    /// `(state, control)` evaluations of the backward passes run for it.
    #[getter]
    fn evaluations(&self) -> u64 {
        self.inner.evaluations
    }

    /// Everything as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("step", self.step())?;
        d.set_item("control", self.control())?;
        d.set_item("em1_torque_nm", self.em1_torque_nm())?;
        d.set_item("gear", self.gear())?;
        d.set_item("status", self.status())?;
        d.set_item("fallback_reason", self.fallback_reason())?;
        d.set_item("horizon", self.horizon())?;
        d.set_item("solve_s", self.solve_s())?;
        d.set_item("evaluations", self.evaluations())?;
        d.set_item("undelivered_nm", self.inner.undelivered_nm)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "Command(step={}, em1_torque_nm={}, gear={}, status={:?})",
            self.inner.step,
            self.inner.em1_torque_nm,
            self.gear(),
            self.status()
        )
    }
}

/// Adds the EMS classes and functions.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyEms>()?;
    m.add_class::<PyController>()?;
    m.add_class::<PyCommand>()?;
    m.add_function(wrap_pyfunction!(py_trip_split, m)?)?;
    m.add_class::<PyStageTables>()?;
    m.add_class::<PyEmsResult>()?;
    m.add_function(wrap_pyfunction!(py_paper_beta, m)?)?;
    m.add_function(wrap_pyfunction!(py_paper_betas, m)?)?;
    Ok(())
}
