//! The crate's one error type.

use std::path::{Path, PathBuf};

use lifedrive_load::{PlausibleRange, locate};

/// Everything that can be wrong with the input of this crate.
///
/// Each variant carries what a user needs to fix the input: the file and
/// line, the field (as a dotted path such as `mesh.face_width_mm`), the step
/// index, the bad value and the allowed range. Outcomes are not errors: a
/// stress above the static limit is flagged as overload in the results, and a
/// damage of zero gives an infinite life.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A numeric field is NaN, infinite or outside its allowed range.
    #[error("`{field}` = {value} is invalid: expected {expected}")]
    InvalidField {
        /// Field (dotted path) holding the value.
        field: String,
        /// The offending value.
        value: f64,
        /// The allowed range, in words.
        expected: &'static str,
    },
    /// A combination of otherwise valid fields describes no working gear set.
    #[error("`{field}`: {reason}")]
    Infeasible {
        /// Field (dotted path) most directly responsible.
        field: String,
        /// What is wrong, with the values involved.
        reason: String,
    },
    /// A calculation method was asked for outside its range of validity.
    #[error("{method}: {reason}")]
    OutOfValidity {
        /// The method, named by its standard and clause.
        method: &'static str,
        /// Why the inputs are outside its range, with the values.
        reason: String,
    },
    /// One step of a load history is not usable.
    #[error("step {step}: `{field}` = {value} is invalid: expected {expected}")]
    InvalidStep {
        /// 0-based index of the step in the history.
        step: usize,
        /// The input (`torque_nm`, `speed_rad_s` or `dt_s`).
        field: &'static str,
        /// The offending value.
        value: f64,
        /// The allowed range, in words.
        expected: &'static str,
    },
    /// A class of a load collective (or the one stress or cycle count of a damage or life
    /// function) is NaN, infinite or negative.
    #[error("{}`{field}` = {value} is invalid: expected {expected}", class_prefix(*.index))]
    InvalidClass {
        /// 0-based index of the class in the collective (`None` for a single value).
        index: Option<usize>,
        /// The quantity (`stress_mpa`, `cycles`; for bearings `load_n`, `revolutions`).
        field: &'static str,
        /// The offending value.
        value: f64,
        /// The allowed range, in words.
        expected: &'static str,
    },
    /// Two spectra or accumulators cannot be merged.
    #[error("cannot merge: {reason}")]
    Incompatible {
        /// What differs, with both values.
        reason: String,
    },
    /// A set of parts for the service life is empty.
    #[error("the service life of an empty set of parts is undefined: give at least one part")]
    EmptySet,
    /// A file could not be read.
    #[error("{}: cannot read: {source}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// A RON file does not parse or does not match the expected structure.
    #[error("{}:{line}:{column}: {message}", file.display())]
    Parse {
        /// The file.
        file: PathBuf,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// The parser's message (names the unknown or missing field).
        message: String,
    },
    /// A value in a RON file is invalid or implausible; the line and column are the value's own.
    #[error("{}:{line}:{column}: {source}", file.display())]
    InFileAt {
        /// The file.
        file: PathBuf,
        /// 1-based line of the bad value.
        line: usize,
        /// 1-based column of the bad value.
        column: usize,
        /// What is wrong (names the field).
        source: Box<Error>,
    },
    /// A parameter is valid but outside the range of any real gear (documented in
    /// docs/fatigue.md, "Plausible ranges"): almost surely a typo or a wrong unit. An error by
    /// default, a warning under [`lifedrive_load::Plausibility::Warn`].
    #[error(
        "`{field}` = {} is implausible: expected within {range} (docs/fatigue.md, \
         \"Plausible ranges\"; a load option allows it)",
        lifedrive_load::Number(*.value)
    )]
    Implausible {
        /// Field (dotted path).
        field: String,
        /// The offending value.
        value: f64,
        /// The plausible range.
        range: PlausibleRange,
    },
    /// A file parsed but its content failed validation.
    #[error("{}: {source}", file.display())]
    InFile {
        /// The file.
        file: PathBuf,
        /// The validation error.
        source: Box<Error>,
    },
}

impl Error {
    /// The dotted path of the field at fault (`mesh.face_width_mm`), for the errors that
    /// name one.
    pub fn field_path(&self) -> Option<&str> {
        match self {
            Self::InvalidField { field, .. }
            | Self::Infeasible { field, .. }
            | Self::Implausible { field, .. } => Some(field),
            _ => None,
        }
    }

    /// This error of the content of `file`, at the position in `text` of the field it names
    /// ([`Error::InFileAt`]), or without a position if the field is not found ([`Error::InFile`]).
    pub fn in_text(self, text: &str, file: &Path) -> Self {
        match self.field_path().and_then(|field| locate(text, field)) {
            Some(at) => Self::InFileAt {
                file: file.to_path_buf(),
                line: at.line,
                column: at.column,
                source: Box::new(self),
            },
            None => Self::InFile {
                file: file.to_path_buf(),
                source: Box::new(self),
            },
        }
    }
}

/// `class 3: ` for an indexed class, nothing for a single value.
fn class_prefix(index: Option<usize>) -> String {
    index.map_or_else(String::new, |i| format!("class {i}: "))
}

/// Records an [`Error::Implausible`] for `field` if `value` is outside `range`.
pub(crate) fn plausible(out: &mut Vec<Error>, field: &str, value: f64, range: PlausibleRange) {
    if !range.contains(value) {
        out.push(Error::Implausible {
            field: field.to_owned(),
            value,
            range,
        });
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(field: impl Into<String>, value: f64) -> Result<f64, Error> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidField {
            field: field.into(),
            value,
            expected: "a finite number > 0",
        })
    }
}

/// Checks that `value` is finite and not negative.
pub(crate) fn non_negative(field: impl Into<String>, value: f64) -> Result<f64, Error> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidField {
            field: field.into(),
            value,
            expected: "a finite number >= 0",
        })
    }
}

/// Checks that `value` is finite and lies in `[lo, hi]`.
pub(crate) fn in_range(
    field: impl Into<String>,
    value: f64,
    lo: f64,
    hi: f64,
    expected: &'static str,
) -> Result<f64, Error> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(value)
    } else {
        Err(Error::InvalidField {
            field: field.into(),
            value,
            expected,
        })
    }
}

/// Checks that a load factor is finite and at least 1.
pub(crate) fn factor_at_least_one(field: impl Into<String>, value: f64) -> Result<f64, Error> {
    in_range(field, value, 1.0, f64::MAX, "a finite load factor >= 1")
}
