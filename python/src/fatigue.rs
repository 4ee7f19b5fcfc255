//! `lifedrive.fatigue`: Woehler curves, Miner's rule variants, damage and life, gear parts.

use std::path::PathBuf;

use lifedrive_fatigue::{GearPart, LoadClass, MinerRule, ServiceLife, WoehlerCurve, fatigue_life};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::{arrays, errors};

/// Miner's rule by name: `original`, `elementary`, `haibach` or `iso_long_life`.
fn miner_rule(name: &str) -> PyResult<MinerRule> {
    match name {
        "original" => Ok(MinerRule::Original),
        "elementary" => Ok(MinerRule::Elementary),
        "haibach" => Ok(MinerRule::Haibach),
        "iso_long_life" => Ok(MinerRule::IsoLongLife),
        other => Err(errors::input(format!(
            "`miner` is {other:?}: expected one of \"original\", \"elementary\", \"haibach\", \
             \"iso_long_life\""
        ))),
    }
}

/// A two-slope Woehler (S-N) curve `N(S)`: slope `k_1` above the knee `(nd_cycles, sd_mpa)`,
/// `k_2` below it (set directly or by Miner's rule).
#[pyclass(module = "lifedrive.fatigue", name = "WoehlerCurve", frozen)]
#[derive(Clone)]
pub(crate) struct PyWoehlerCurve {
    inner: WoehlerCurve,
}

#[pymethods]
impl PyWoehlerCurve {
    /// The curve; `miner` picks `k_2` unless `k_2` is given; `long_life_slope` is needed by
    /// `iso_long_life`; `static_limit_mpa` marks overloads.
    #[new]
    #[pyo3(signature = (k_1, nd_cycles, sd_mpa, miner = "elementary", k_2 = None,
        long_life_slope = None, static_limit_mpa = None))]
    fn new(
        k_1: f64,
        nd_cycles: f64,
        sd_mpa: f64,
        miner: &str,
        k_2: Option<f64>,
        long_life_slope: Option<f64>,
        static_limit_mpa: Option<f64>,
    ) -> PyResult<Self> {
        let rule = miner_rule(miner)?;
        let mut c = WoehlerCurve::new(k_1, nd_cycles, sd_mpa).map_err(errors::fatigue)?;
        if let Some(k) = long_life_slope {
            c = c.with_long_life_slope(k).map_err(errors::fatigue)?;
        }
        c = match k_2 {
            Some(k) => c.with_k_2(k),
            None => c.with_miner(rule),
        }
        .map_err(errors::fatigue)?;
        if let Some(s) = static_limit_mpa {
            c = c.with_static_limit(s).map_err(errors::fatigue)?;
        }
        Ok(Self { inner: c })
    }

    /// Slope above the knee.
    #[getter]
    fn k_1(&self) -> f64 {
        self.inner.k_1()
    }

    /// Slope below the knee (infinity: no damage below it).
    #[getter]
    fn k_2(&self) -> f64 {
        self.inner.k_2()
    }

    /// Cycles at the knee.
    #[getter]
    fn nd_cycles(&self) -> f64 {
        self.inner.nd_cycles()
    }

    /// Stress at the knee, N/mm^2.
    #[getter]
    fn sd_mpa(&self) -> f64 {
        self.inner.sd_mpa()
    }

    /// Static limit, N/mm^2 (infinity if none).
    #[getter]
    fn static_limit_mpa(&self) -> f64 {
        self.inner.static_limit_mpa()
    }

    /// Cycles to failure `N(S)` at `stress_mpa` (a float or an array).
    fn cycles<'py>(&self, stress_mpa: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        arrays::try_map_f64(stress_mpa, "stress_mpa", |s| self.inner.cycles(s))
    }

    /// Stress `S(N)` at `n_cycles` (a float or an array).
    fn stress_mpa<'py>(&self, n_cycles: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        arrays::try_map_f64(n_cycles, "n_cycles", |n| self.inner.stress_mpa(n))
    }

    /// Damage `1 / N(S)` of one cycle at `stress_mpa` (a float or an array).
    fn damage_per_cycle<'py>(&self, stress_mpa: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        arrays::try_map_f64(stress_mpa, "stress_mpa", |s| self.inner.damage_per_cycle(s))
    }

    /// Miner damage `sum n_i / N(S_i)` of a collective of stress classes and their cycles.
    fn damage(&self, stress_mpa: &Bound<'_, PyAny>, cycles: &Bound<'_, PyAny>) -> PyResult<f64> {
        let s = arrays::finite_vec(stress_mpa, "stress_mpa")?;
        let n = arrays::finite_vec(cycles, "cycles")?;
        if s.len() != n.len() {
            return Err(errors::input(format!(
                "`cycles` has {} classes for {} stresses",
                n.len(),
                s.len()
            )));
        }
        let classes = s.into_iter().zip(n).map(|(s, n)| LoadClass::new(s, n));
        self.inner
            .damage_of_classes(classes)
            .map_err(errors::fatigue)
    }

    /// Fatigue life `history_length / D` of a collective that takes `history_length` (km,
    /// hours, repetitions: the life comes in the same unit).
    fn life(
        &self,
        stress_mpa: &Bound<'_, PyAny>,
        cycles: &Bound<'_, PyAny>,
        history_length: f64,
    ) -> PyResult<f64> {
        let d = self.damage(stress_mpa, cycles)?;
        fatigue_life(history_length, d).map_err(errors::fatigue)
    }

    /// Whether `stress_mpa` exceeds the static limit.
    fn is_overload(&self, stress_mpa: f64) -> bool {
        self.inner.is_overload(stress_mpa)
    }

    fn __repr__(&self) -> String {
        format!(
            "WoehlerCurve(k_1={}, k_2={}, nd_cycles={}, sd_mpa={})",
            self.inner.k_1(),
            self.inner.k_2(),
            self.inner.nd_cycles(),
            self.inner.sd_mpa()
        )
    }
}

/// `history_length / damage` (infinite for no damage).
#[pyfunction(name = "fatigue_life")]
fn py_fatigue_life(history_length: f64, damage: f64) -> PyResult<f64> {
    fatigue_life(history_length, damage).map_err(errors::fatigue)
}

/// The service life of named parts: `(limiting_part, life)`, the minimum over `lives`
/// (a mapping of part name to life).
#[pyfunction]
fn service_life(lives: &Bound<'_, PyDict>) -> PyResult<(String, f64)> {
    let mut parts = Vec::with_capacity(lives.len());
    for (k, v) in lives.iter() {
        parts.push((k.extract::<String>()?, v.extract::<f64>()?));
    }
    let s = ServiceLife::of(parts).map_err(errors::fatigue)?;
    Ok((s.limiting_part, s.life))
}

/// One gear of a mesh from its RON specification: contact (and root) stress for a torque,
/// its pitting curve, damage of a load history.
#[pyclass(module = "lifedrive.fatigue", name = "GearPart", frozen)]
#[derive(Clone)]
pub(crate) struct PyGearPart {
    pub(crate) inner: GearPart,
}

#[pymethods]
impl PyGearPart {
    /// Reads and validates a gear part from a RON file.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        GearPart::load_ron(&path)
            .map(|inner| Self { inner })
            .map_err(errors::fatigue)
    }

    /// Parses a gear part from RON text; `source` names it in errors.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<string>"))]
    fn from_ron(text: &str, source: &str) -> PyResult<Self> {
        GearPart::from_ron_str(text, std::path::Path::new(source))
            .map(|inner| Self { inner })
            .map_err(errors::fatigue)
    }

    /// The same part with another face width, mm.
    fn with_face_width(&self, face_width_mm: f64) -> PyResult<Self> {
        self.inner
            .with_face_width(face_width_mm)
            .map(|inner| Self { inner })
            .map_err(errors::fatigue)
    }

    /// The part's name.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// Whether tooth-root bending is modelled.
    #[getter]
    fn has_bending(&self) -> bool {
        self.inner.bending().is_some()
    }

    /// Input torque at the pitting knee, N m.
    #[getter]
    fn knee_torque_nm(&self) -> f64 {
        self.inner.knee_torque_nm()
    }

    /// Input torque at the pitting static limit, N m.
    #[getter]
    fn static_torque_nm(&self) -> f64 {
        self.inner.static_torque_nm()
    }

    /// The pitting Woehler curve.
    #[getter]
    fn pitting_curve(&self) -> PyWoehlerCurve {
        PyWoehlerCurve {
            inner: *self.inner.pitting_curve(),
        }
    }

    /// Flank contact stress `sigma_H`, N/mm^2, at input torque `torque_nm` (float or array).
    fn contact_stress_mpa<'py>(
        &self,
        torque_nm: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        arrays::map_f64(torque_nm, "torque_nm", |t| self.inner.contact_stress_mpa(t))
    }

    /// Tooth-root stress `sigma_F`, N/mm^2, at `torque_nm` (float or array); `None` if the part
    /// has no bending model.
    fn root_stress_mpa<'py>(
        &self,
        torque_nm: &Bound<'py, PyAny>,
    ) -> PyResult<Option<Bound<'py, PyAny>>> {
        if self.inner.bending().is_none() {
            return Ok(None);
        }
        arrays::map_f64(torque_nm, "torque_nm", |t| {
            self.inner.root_stress_mpa(t).unwrap_or(f64::NAN)
        })
        .map(Some)
    }

    /// Damage of a load history (torque N m, speed rad/s, step durations s, arrays of one
    /// length) per mode and flank: `{"pitting": {"drive", "coast"}, "bending": {...} | None}`.
    fn damage<'py>(
        &self,
        py: Python<'py>,
        torque_nm: &Bound<'py, PyAny>,
        speed_rad_s: &Bound<'py, PyAny>,
        dt_s: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let t = arrays::finite_vec(torque_nm, "torque_nm")?;
        let w = arrays::finite_vec(speed_rad_s, "speed_rad_s")?;
        let dt = arrays::finite_vec(dt_s, "dt_s")?;
        if w.len() != t.len() || dt.len() != t.len() {
            return Err(errors::input(format!(
                "`speed_rad_s` and `dt_s` must have the length of `torque_nm` ({}): got {} and {}",
                t.len(),
                w.len(),
                dt.len()
            )));
        }
        let mut rec = self.inner.recorder();
        for (i, ((&t, &w), &dt)) in t.iter().zip(&w).zip(&dt).enumerate() {
            rec.record(t, w, dt)
                .map_err(|e| errors::input(format!("step {i}: {}", errors::message(&e))))?;
        }
        let d = rec.damage();
        let out = PyDict::new(py);
        let flank = |f: lifedrive_fatigue::FlankDamage| -> PyResult<Bound<'py, PyDict>> {
            let x = PyDict::new(py);
            x.set_item("drive", f.drive)?;
            x.set_item("coast", f.coast)?;
            Ok(x)
        };
        out.set_item("pitting", flank(d.pitting)?)?;
        match d.bending {
            Some(b) => out.set_item("bending", flank(b)?)?,
            None => out.set_item("bending", py.None())?,
        }
        out.set_item("governing", d.governing().2)?;
        Ok(out)
    }

    fn __repr__(&self) -> String {
        format!("GearPart(name={:?})", self.inner.name())
    }
}

/// Adds the fatigue classes and functions.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyWoehlerCurve>()?;
    m.add_class::<PyGearPart>()?;
    m.add_function(wrap_pyfunction!(py_fatigue_life, m)?)?;
    m.add_function(wrap_pyfunction!(service_life, m)?)?;
    Ok(())
}
