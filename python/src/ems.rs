//! `lifedrive.ems`: the Speed4E study (maps, stage tables, DP, the beta sweep, MPC).

use std::path::PathBuf;
use std::sync::Arc;

use lifedrive_ems::{
    DecayTable, Ems, EmsResult, EmsSettings, MpcOptions, Prediction, SpeedPrediction, StageTables,
    Weights, paper_beta, paper_betas,
};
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

fn weights(beta: f64) -> PyResult<Weights> {
    let w = Weights::beta(beta);
    w.validate().map_err(errors::ems)?;
    Ok(w)
}

#[pymethods]
impl PyEms {
    /// Loads the powertrain and gear parts of a directory with the default settings.
    #[staticmethod]
    fn load(dir: PathBuf) -> PyResult<Self> {
        Ems::from_dir(&dir, EmsSettings::default())
            .map(|inner| Self { inner })
            .map_err(errors::ems)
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

    /// The summary with the keys of `speed4e dp --json` (and, for MPC, `solve_time_ms`
    /// omitted), plus `trajectory` (numpy arrays). Infinite lives are `None`, as in the JSON.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.inner;
        let finite = |x: f64| if x.is_finite() { Some(x) } else { None };
        let d = PyDict::new(py);
        d.set_item("strategy", r.strategy.name())?;
        d.set_item("cycle", &r.cycle)?;
        d.set_item("beta", r.beta)?;
        d.set_item("distance_km", r.distance_km)?;
        d.set_item("energy_kwh", r.energy_kwh)?;
        d.set_item("energy_kwh_per_100km", r.energy_kwh_per_100km)?;
        let per_part = |a: f64, b: f64| -> PyResult<Bound<'py, PyDict>> {
            let p = PyDict::new(py);
            p.set_item("st1_sun", finite(a))?;
            p.set_item("st2_pinion", finite(b))?;
            Ok(p)
        };
        d.set_item(
            "damage_per_cycle",
            per_part(r.sun.damage.worst(), r.pinion.damage.worst())?,
        )?;
        d.set_item(
            "fatigue_life_km",
            per_part(r.sun.life_km, r.pinion.life_km)?,
        )?;
        d.set_item("service_life_km", finite(r.service_life_km))?;
        d.set_item("limiting_part", &r.limiting_part)?;
        d.set_item("shifts", r.shift_count)?;
        d.set_item("runtime_s", r.runtime_s)?;
        d.set_item("tables_s", r.tables_s)?;
        d.set_item("fatigue_deviation_sq", r.fatigue_deviation_sq)?;
        d.set_item("damage_ratio", finite(r.damage_ratio))?;
        d.set_item("objective_j", r.objective_j)?;
        d.set_item("evaluations", r.evaluations)?;
        d.set_item("fallbacks", r.fallbacks)?;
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
