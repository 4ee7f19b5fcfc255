//! Drive cycles: loading FASTSim-layout CSV files, validation, resampling and
//! the per-step quantities the road load is computed from.
//!
//! # Per-step convention
//!
//! A cycle of `n` samples `(t_k, v_k, grade_k)` at a uniform step `dt` has
//! `n - 1` steps; step `k` runs from sample `k` to sample `k + 1` and has
//! - mean speed `(v_k + v_{k+1}) / 2`,
//! - acceleration `(v_{k+1} - v_k) / dt`,
//! - distance `(v_k + v_{k+1}) / 2 * dt` (the trapezoid rule),
//! - mean grade `(grade_k + grade_{k+1}) / 2`.
//!
//! Grade is rise over run (`tan` of the road angle), as in FASTSim.

use std::path::Path;

use crate::Error;
use crate::error::check;

/// Largest accepted `|grade|`: 0.5 is a 50 % (26.6 degree) slope, steeper than
/// any public road (the steepest streets are about 35 %). A larger value is
/// almost surely a grade written in percent instead of as a fraction.
pub const MAX_ABS_GRADE: f64 = 0.5;

/// Relative tolerance on the uniformity of the time step (allows for times
/// written with a few decimals).
const STEP_TOLERANCE: f64 = 1e-6;

/// Accepted column names: FASTSim (first) and FASTSim-3 (second).
const TIME_COLUMNS: [&str; 2] = ["time_seconds", "cycSecs"];
const SPEED_COLUMNS: [&str; 2] = ["speed_meters_per_second", "cycMps"];
const GRADE_COLUMNS: [&str; 2] = ["grade", "cycGrade"];

/// A validated drive cycle: uniform, strictly increasing time, finite
/// non-negative speeds and finite grades within `+-`[`MAX_ABS_GRADE`].
#[derive(Debug, Clone, PartialEq)]
pub struct DriveCycle {
    name: String,
    time_s: Vec<f64>,
    speed_m_s: Vec<f64>,
    grade: Vec<f64>,
    step_s: f64,
}

/// The quantities of one step of a cycle (see the module docs for the convention).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleStep {
    /// Duration of the step, s.
    pub duration_s: f64,
    /// Mean speed over the step, m/s.
    pub speed_m_s: f64,
    /// Acceleration over the step, m/s^2.
    pub acceleration_m_s2: f64,
    /// Distance covered in the step, m.
    pub distance_m: f64,
    /// Mean grade over the step (rise over run).
    pub grade: f64,
}

/// The 1-based line of the header: the first line that is neither empty nor a `#` comment
/// (the lines the CSV reader skips).
fn header_line(text: &str) -> u64 {
    let skipped = text
        .lines()
        .take_while(|l| {
            let l = l.trim_end_matches('\r');
            l.is_empty() || l.starts_with('#')
        })
        .count();
    skipped as u64 + 1
}

fn unreadable(path: &Path, line: u64, problem: String) -> Error {
    Error::CycleUnreadable {
        path: path.to_owned(),
        line,
        problem,
    }
}

fn bad_value(
    path: &Path,
    line: u64,
    column: &'static str,
    value: f64,
    allowed: &'static str,
) -> Error {
    Error::CycleValue {
        path: path.to_owned(),
        line,
        column,
        value,
        allowed,
    }
}

impl DriveCycle {
    /// Reads a cycle from a CSV file with the columns `time_seconds,
    /// speed_meters_per_second, grade` (or FASTSim-3's `cycSecs, cycMps,
    /// cycGrade`); other columns are ignored. The name is the file stem.
    ///
    /// # Errors
    /// [`Error::Io`] if the file cannot be read, a `Cycle*` error naming
    /// the file, the 1-based line and the problem otherwise.
    pub fn from_csv_file(path: impl AsRef<Path>) -> Result<Self, Error> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|cause| Error::Io {
            path: path.to_owned(),
            cause,
        })?;
        let name = path
            .file_stem()
            .map_or_else(|| "cycle".to_owned(), |s| s.to_string_lossy().into_owned());
        Self::from_csv_str(&name, &text, path)
    }

    /// Reads a cycle from any reader (standard input, say) as [`DriveCycle::from_csv_file`]
    /// does; `name` names the cycle and `source` its origin in error messages.
    ///
    /// # Errors
    /// [`Error::Io`] naming `source` if the reader fails or the text is not UTF-8, a
    /// `Cycle*` error naming `source`, the 1-based line and the problem otherwise.
    pub fn from_csv_reader(
        name: &str,
        mut reader: impl std::io::Read,
        source: &Path,
    ) -> Result<Self, Error> {
        let mut text = String::new();
        reader
            .read_to_string(&mut text)
            .map_err(|cause| Error::Io {
                path: source.to_owned(),
                cause,
            })?;
        Self::from_csv_str(name, &text, source)
    }

    /// Parses CSV text as [`DriveCycle::from_csv_file`] does; `source` names
    /// the origin in error messages.
    ///
    /// # Errors
    /// a `Cycle*` error naming `source`, the 1-based line and the problem.
    pub fn from_csv_str(name: &str, text: &str, source: &Path) -> Result<Self, Error> {
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let header_line = header_line(text);
        let header = reader
            .headers()
            .map_err(|e| unreadable(source, header_line, format!("unreadable header: {e}")))?
            .clone();
        let column = |names: [&'static str; 2]| {
            let mut found = header
                .iter()
                .enumerate()
                .filter(|(_, h)| names.contains(h))
                .map(|(k, _)| k);
            let first = found.next().ok_or_else(|| Error::CycleMissingColumn {
                path: source.to_owned(),
                line: header_line,
                column: names[0],
                alias: names[1],
                header: header.iter().collect::<Vec<_>>().join(","),
            })?;
            match found.next() {
                Some(second) => Err(Error::CycleDuplicateColumn {
                    path: source.to_owned(),
                    line: header_line,
                    column: names[0],
                    first: first + 1,
                    second: second + 1,
                }),
                None => Ok(first),
            }
        };
        let columns = [
            (column(TIME_COLUMNS)?, TIME_COLUMNS[0]),
            (column(SPEED_COLUMNS)?, SPEED_COLUMNS[0]),
            (column(GRADE_COLUMNS)?, GRADE_COLUMNS[0]),
        ];
        let (mut time_s, mut speed_m_s, mut grade) = (Vec::new(), Vec::new(), Vec::new());
        let mut lines = Vec::new();
        let mut record = csv::StringRecord::new();
        loop {
            let more = reader.read_record(&mut record).map_err(|e| {
                let line = e.position().map_or(0, csv::Position::line);
                unreadable(source, line, format!("malformed row: {e}"))
            })?;
            if !more {
                break;
            }
            let line = record.position().map_or(0, csv::Position::line);
            let mut values = [0.0; 3];
            for (value, &(index, column)) in values.iter_mut().zip(&columns) {
                let text = record.get(index).unwrap_or("");
                *value = text.parse::<f64>().map_err(|_| {
                    unreadable(
                        source,
                        line,
                        format!("`{column}`: `{text}` is not a number"),
                    )
                })?;
            }
            time_s.push(values[0]);
            speed_m_s.push(values[1]);
            grade.push(values[2]);
            lines.push(line);
        }
        Self::validated(name, time_s, speed_m_s, grade, source, &lines)
    }

    /// Builds a cycle sampled every `step_s` seconds from `t = 0`.
    ///
    /// # Errors
    /// [`Error::InvalidValue`] for a bad step, [`Error::InvalidComponent`] for
    /// lengths that differ, and the errors of a file (with `<memory>` as the
    /// file and the sample's line as if written below a header) for fewer than
    /// two samples, a negative or non-finite speed or a grade out of range.
    pub fn from_samples(
        name: &str,
        step_s: f64,
        speed_m_s: Vec<f64>,
        grade: Vec<f64>,
    ) -> Result<Self, Error> {
        let source = Path::new("<memory>");
        check("step_s", step_s, "finite and > 0", |v| v > 0.0)?;
        if grade.len() != speed_m_s.len() {
            return Err(Error::InvalidComponent {
                field: "grade".to_owned(),
                problem: format!("{} grades for {} speeds", grade.len(), speed_m_s.len()),
            });
        }
        let time_s = (0..speed_m_s.len()).map(|k| k as f64 * step_s).collect();
        let lines: Vec<u64> = (0..speed_m_s.len() as u64).map(|k| k + 2).collect();
        Self::validated(name, time_s, speed_m_s, grade, source, &lines)
    }

    fn validated(
        name: &str,
        time_s: Vec<f64>,
        speed_m_s: Vec<f64>,
        grade: Vec<f64>,
        source: &Path,
        lines: &[u64],
    ) -> Result<Self, Error> {
        let line = |k: usize| lines.get(k).copied().unwrap_or(0);
        if time_s.len() < 2 {
            // Name the last line read (the header, line 1, if there is no sample).
            let last = time_s.len().checked_sub(1).map_or(1, line);
            return Err(Error::CycleTooShort {
                path: source.to_owned(),
                line: last,
                samples: time_s.len(),
            });
        }
        for k in 0..time_s.len() {
            let (t, v, g) = (time_s[k], speed_m_s[k], grade[k]);
            if !t.is_finite() {
                return Err(bad_value(source, line(k), TIME_COLUMNS[0], t, "finite"));
            }
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad_value(
                    source,
                    line(k),
                    SPEED_COLUMNS[0],
                    v,
                    "finite and >= 0",
                ));
            }
            if !(g.is_finite() && g.abs() <= MAX_ABS_GRADE) {
                return Err(bad_value(
                    source,
                    line(k),
                    GRADE_COLUMNS[0],
                    g,
                    "finite and within +-0.5 (a fraction, not percent)",
                ));
            }
        }
        let step_s = time_s[1] - time_s[0];
        for k in 1..time_s.len() {
            let dt = time_s[k] - time_s[k - 1];
            if dt <= 0.0 {
                return Err(Error::CycleTimeNotIncreasing {
                    path: source.to_owned(),
                    line: line(k),
                    previous_s: time_s[k - 1],
                    time_s: time_s[k],
                });
            }
            if (dt - step_s).abs() > STEP_TOLERANCE * step_s {
                return Err(Error::CycleTimeNotUniform {
                    path: source.to_owned(),
                    line: line(k),
                    step_s: dt,
                    first_step_s: step_s,
                });
            }
        }
        Ok(Self {
            name: name.to_owned(),
            time_s,
            speed_m_s,
            grade,
            step_s,
        })
    }

    /// Resamples to a step of `step_s` seconds by linear interpolation, from the
    /// first sample up to the last time that is a whole number of new steps
    /// (a final partial step is dropped).
    ///
    /// # Errors
    /// [`Error::InvalidValue`] naming `step_s` if it is not finite and
    /// positive or is longer than the cycle.
    pub fn resample(&self, step_s: f64) -> Result<Self, Error> {
        let duration = self.duration_s();
        check(
            "step_s",
            step_s,
            "finite, > 0 and at most the cycle's duration",
            |v| v > 0.0 && v <= duration * (1.0 + 1e-12),
        )?;
        // The small slack keeps a whole number of steps despite rounding (e.g. 1800 / 0.1).
        let steps = ((duration / step_s * (1.0 + 1e-12)).floor() as usize).max(1);
        let t0 = self.time_s[0];
        let at = |values: &[f64], t: f64| {
            let u = ((t - t0) / self.step_s).clamp(0.0, (values.len() - 1) as f64);
            let k = (u.floor() as usize).min(values.len() - 2);
            let w = u - k as f64;
            (1.0 - w) * values[k] + w * values[k + 1]
        };
        let times: Vec<f64> = (0..=steps).map(|k| t0 + k as f64 * step_s).collect();
        Ok(Self {
            name: self.name.clone(),
            speed_m_s: times.iter().map(|&t| at(&self.speed_m_s, t)).collect(),
            grade: times.iter().map(|&t| at(&self.grade, t)).collect(),
            time_s: times,
            step_s,
        })
    }

    /// The name (the file stem when loaded from a file).
    #[must_use]
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Sample times, s.
    #[must_use]
    pub fn time_s(&self) -> &[f64] {
        &self.time_s
    }

    /// Sample speeds, m/s.
    #[must_use]
    pub fn speed_m_s(&self) -> &[f64] {
        &self.speed_m_s
    }

    /// Sample grades (rise over run).
    #[must_use]
    pub fn grade(&self) -> &[f64] {
        &self.grade
    }

    /// The uniform time step, s.
    #[must_use]
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// Number of samples (one more than the number of steps).
    #[must_use]
    pub fn sample_count(&self) -> usize {
        self.time_s.len()
    }

    /// Number of steps.
    #[must_use]
    pub fn step_count(&self) -> usize {
        self.time_s.len() - 1
    }

    /// Duration from the first to the last sample, s.
    #[must_use]
    pub fn duration_s(&self) -> f64 {
        self.time_s[self.time_s.len() - 1] - self.time_s[0]
    }

    /// Distance by the trapezoid rule, m.
    #[must_use]
    pub fn distance_m(&self) -> f64 {
        self.steps().map(|s| s.distance_m).sum()
    }

    /// Highest sample speed, m/s.
    #[must_use]
    pub fn max_speed_m_s(&self) -> f64 {
        self.speed_m_s.iter().copied().fold(0.0, f64::max)
    }

    /// Step `k` (from sample `k` to `k + 1`), or `None` past the end.
    #[must_use]
    pub fn step(&self, k: usize) -> Option<CycleStep> {
        (k < self.step_count()).then(|| self.step_at(k))
    }

    /// Step `k` for `k < step_count()`; the three vectors have `step_count() + 1`
    /// entries by construction, so the indexing cannot fail.
    fn step_at(&self, k: usize) -> CycleStep {
        let (v0, v1) = (self.speed_m_s[k], self.speed_m_s[k + 1]);
        let (g0, g1) = (self.grade[k], self.grade[k + 1]);
        let dt = self.step_s;
        CycleStep {
            duration_s: dt,
            speed_m_s: 0.5 * (v0 + v1),
            acceleration_m_s2: (v1 - v0) / dt,
            distance_m: 0.5 * (v0 + v1) * dt,
            grade: 0.5 * (g0 + g1),
        }
    }

    /// All steps in order.
    pub fn steps(&self) -> impl ExactSizeIterator<Item = CycleStep> + '_ {
        (0..self.step_count()).map(|k| self.step_at(k))
    }
}
