//! `lifedrive.ems`: the Speed4E study (maps, stage tables, DP, the beta sweep, MPC).

use std::path::PathBuf;
use std::sync::Arc;

use lifedrive_ems::{
    BetaScaling, Conventions, DecayTable, Ems, EmsResult, EmsSettings, FlankAccounting, MinerRule,
    MpcOptions, Prediction, SpeedPrediction, StageTables, StaticConvention, StaticLimits, Weights,
    paper_beta, paper_betas,
};
use lifedrive_powertrain::LoadOptions;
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
    inner: Ems,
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

fn prediction(predictor: &str, speed: &str) -> PyResult<Prediction> {
    let speed = match speed {
        "hold" => SpeedPrediction::Hold,
        "dynamics" => SpeedPrediction::Dynamics,
        other => {
            return Err(errors::input(format!(
                "`speed` is {other:?}: expected \"hold\" or \"dynamics\""
            )));
        }
    };
    match predictor {
        "exp-decay" | "exp_decay" => Ok(Prediction::ExpDecay {
            table: DecayTable::paper(),
            speed,
        }),
        "hold" => Ok(Prediction::HoldLast),
        "perfect" => Ok(Prediction::PerfectPreview),
        other => Err(errors::input(format!(
            "`predictor` is {other:?}: expected \"exp-decay\", \"hold\" or \"perfect\""
        ))),
    }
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
fn settings(
    em1_step_nm: f64,
    miner: &str,
    static_convention: &str,
    flanks: &str,
    beta_scaling: &str,
    static_limits: &str,
) -> PyResult<EmsSettings> {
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
        // The engine's thread count: all cores, as the CLI's default.
        ..EmsSettings::default()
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
    /// `allow_implausible` (implausible file values become Python warnings, not errors) and
    /// `em1_step_nm` (EM1's torque grid step).
    #[staticmethod]
    #[pyo3(signature = (dir, *, miner = "elementary", r#static = "proportional",
        flanks = "worse-flank-life", beta_scaling = "raw", static_limits = "enforce",
        allow_implausible = false, em1_step_nm = 4.0))]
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
    ) -> PyResult<Self> {
        let settings = settings(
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
        Ok(Self { inner })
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
    /// `control_horizon` (`m_c`), `predictor` `"exp-decay"` (the paper's), `"hold"` or
    /// `"perfect"`, and for exp-decay how the speed follows (`"hold"` or `"dynamics"`).
    #[pyo3(signature = (tables, beta, prediction_horizon = 9, control_horizon = 1,
        predictor = "exp-decay", speed = "hold"))]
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
    ) -> PyResult<PyEmsResult> {
        let w = weights(beta)?;
        let options = MpcOptions::new(prediction_horizon, control_horizon)
            .with_prediction(prediction(predictor, speed)?);
        options.validate().map_err(errors::ems)?;
        py.detach(|| self.inner.mpc(&tables.inner, &w, &options))
            .map(PyEmsResult::from)
            .map_err(errors::ems)
    }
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
    /// settings and solve times), plus `objective_j`, `evaluations`, `fallbacks` and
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

/// Adds the EMS classes and functions.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyEms>()?;
    m.add_class::<PyStageTables>()?;
    m.add_class::<PyEmsResult>()?;
    m.add_function(wrap_pyfunction!(py_paper_beta, m)?)?;
    m.add_function(wrap_pyfunction!(py_paper_betas, m)?)?;
    Ok(())
}
