//! `lifedrive.cycles`: drive cycles from FASTSim CSV files or numpy arrays.

use std::fmt::Write as _;
use std::path::PathBuf;

use lifedrive_powertrain::DriveCycle;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::{arrays, errors};

/// A validated drive cycle: uniform time from 0, speeds in m/s, grades (rise over run).
#[pyclass(module = "lifedrive.cycles", name = "Cycle", frozen)]
#[derive(Clone)]
pub(crate) struct PyCycle {
    pub(crate) inner: DriveCycle,
}

#[pymethods]
impl PyCycle {
    /// Reads a FASTSim CSV cycle (`time_seconds, speed_meters_per_second, grade` or
    /// `cycSecs, cycMps, cycGrade`); the name is the file stem.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        DriveCycle::from_csv_file(&path)
            .map(|inner| Self { inner })
            .map_err(errors::powertrain)
    }

    /// Builds a cycle sampled every `step_s` seconds from t = 0; `grade` defaults to zeros.
    #[staticmethod]
    #[pyo3(signature = (speed_m_s, grade = None, step_s = 1.0, name = "cycle"))]
    fn from_arrays(
        speed_m_s: &Bound<'_, PyAny>,
        grade: Option<&Bound<'_, PyAny>>,
        step_s: f64,
        name: &str,
    ) -> PyResult<Self> {
        let speed = arrays::vec_f64(speed_m_s, "speed_m_s")?;
        let grade = match grade {
            Some(g) => arrays::vec_f64(g, "grade")?,
            None => vec![0.0; speed.len()],
        };
        DriveCycle::from_samples(name, step_s, speed, grade)
            .map(|inner| Self { inner })
            .map_err(errors::powertrain)
    }

    /// Writes the cycle as FASTSim CSV (`time_seconds,speed_meters_per_second,grade`), every
    /// value in its shortest exact decimal form, so `load` gives the same numbers back.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        let c = &self.inner;
        let mut text = String::from("time_seconds,speed_meters_per_second,grade\n");
        for ((t, v), g) in c.time_s().iter().zip(c.speed_m_s()).zip(c.grade()) {
            let _ = writeln!(text, "{t:?},{v:?},{g:?}");
        }
        std::fs::write(&path, text).map_err(|e| {
            let msg = format!("{}: cannot write: {e}", path.display());
            Python::attach(|py| {
                let name = if e.kind() == std::io::ErrorKind::NotFound {
                    "MissingFileError"
                } else {
                    "LifedriveIOError"
                };
                errors::raise(py, name, msg)
            })
        })
    }

    /// The cycle's name.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// Sample times, s.
    #[getter]
    fn time_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::to_np(py, self.inner.time_s())
    }

    /// Speeds, m/s.
    #[getter]
    fn speed_m_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::to_np(py, self.inner.speed_m_s())
    }

    /// Grades (rise over run).
    #[getter]
    fn grade<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::to_np(py, self.inner.grade())
    }

    /// Sample step, s.
    #[getter]
    fn step_s(&self) -> f64 {
        self.inner.step_s()
    }

    /// Duration, s.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.inner.duration_s()
    }

    /// Distance, m.
    #[getter]
    fn distance_m(&self) -> f64 {
        self.inner.distance_m()
    }

    /// The steps between samples as the controller measures them: a dict of numpy arrays
    /// `duration_s`, `speed_m_s` (mean over the step), `acceleration_m_s2`, `distance_m` and
    /// `grade` (mean), one entry per step (`len(cycle) - 1`).
    fn steps<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let steps: Vec<_> = self.inner.steps().collect();
        macro_rules! col {
            ($($f:ident),*) => {
                $(d.set_item(stringify!($f), PyArray1::from_vec(py, steps.iter().map(|s| s.$f).collect()))?;)*
            };
        }
        col!(duration_s, speed_m_s, acceleration_m_s2, distance_m, grade);
        Ok(d)
    }

    /// Number of samples.
    fn __len__(&self) -> usize {
        self.inner.sample_count()
    }

    fn __repr__(&self) -> String {
        format!(
            "Cycle(name={:?}, samples={}, step_s={}, distance_m={:.1})",
            self.inner.name(),
            self.inner.sample_count(),
            self.inner.step_s(),
            self.inner.distance_m()
        )
    }
}

/// Adds the cycle classes.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyCycle>()
}
