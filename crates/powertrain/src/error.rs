//! The crate's one error type.

use std::path::{Path, PathBuf};

use lifedrive_load::{LoadOptions, Plausibility, PlausibleRange, locate};

/// Everything that can be wrong with the input of this crate.
///
/// Each variant carries what a user needs to fix the input: the file and line,
/// the field (as a dotted path such as `machine_loss_w.y`), the index, the bad
/// value and the allowed range. Physical infeasibility of an operating point is
/// not an error: it is reported as an outcome by the Speed4E model.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An axis or a value vector of a grid has fewer than two points.
    #[error("`{field}`: needs at least 2 points, found {len}")]
    GridTooShort {
        /// Field (dotted path) of the axis.
        field: String,
        /// Number of points found.
        len: usize,
    },
    /// A grid value is NaN or infinite.
    #[error("`{field}`[{index}]: value {value} is not finite")]
    GridNotFinite {
        /// Field (dotted path) holding the value.
        field: String,
        /// 0-based index of the value.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A grid axis is not strictly increasing.
    #[error("`{field}`[{index}]: axis must be strictly increasing, but {value} follows {previous}")]
    GridNotIncreasing {
        /// Field (dotted path) of the axis.
        field: String,
        /// 0-based index of the first value that does not increase.
        index: usize,
        /// The value before it.
        previous: f64,
        /// The offending value.
        value: f64,
    },
    /// The values of a grid do not match its axes.
    #[error("`{field}`: has {found} values, expected {expected} ({reason})")]
    GridShape {
        /// Field (dotted path) of the value vector.
        field: String,
        /// Expected number of values.
        expected: usize,
        /// Number of values found.
        found: usize,
        /// How the expected number follows from the axes.
        reason: &'static str,
    },
    /// A grid was evaluated outside its axis range under [`crate::OutOfGrid::Error`].
    #[error("{axis} = {value} is outside the grid range [{min}, {max}]")]
    OutOfGrid {
        /// The axis: `x` or `y` of a bare grid, or the quantity it stands for in a
        /// component (`speed_rad_s`, `torque_nm`, `input_torque_nm`, ...).
        axis: &'static str,
        /// The requested coordinate.
        value: f64,
        /// Lower end of the axis.
        min: f64,
        /// Upper end of the axis.
        max: f64,
    },
    /// A scalar or tabulated parameter has a value outside its allowed range.
    #[error("`{field}`: {value} is not allowed, must be {allowed}")]
    InvalidValue {
        /// Field (dotted path, with an index where it applies).
        field: String,
        /// The offending value.
        value: f64,
        /// The allowed range in words, e.g. `finite and > 0`.
        allowed: &'static str,
    },
    /// A structural problem with a component description (a wrong number of gears, ...).
    #[error("`{field}`: {problem}")]
    InvalidComponent {
        /// Field (dotted path).
        field: String,
        /// What is wrong.
        problem: String,
    },
    /// A file could not be read. (The cause is part of the message, so it is
    /// not also returned by `source()`: one-line reports stay free of repeats.)
    #[error("{}: cannot read: {cause}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
    /// A file parsed but describes an invalid component (the inner error names the field).
    #[error("{}: {error}", path.display())]
    InFile {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        error: Box<Error>,
    },
    /// A value in a RON file is invalid or implausible; the line and column are the value's own.
    #[error("{}:{line}:{column}: {error}", path.display())]
    InFileAt {
        /// The file.
        path: PathBuf,
        /// 1-based line of the bad value.
        line: usize,
        /// 1-based column of the bad value.
        column: usize,
        /// What is wrong (names the field).
        error: Box<Error>,
    },
    /// A parameter is valid but outside the range any real vehicle has (documented in
    /// docs/powertrain.md, "Plausible ranges"): almost surely a typo or a wrong unit. An
    /// error by default, a warning under [`Plausibility::Warn`].
    #[error(
        "`{field}`: {} is implausible, expected within {range} (docs/powertrain.md, \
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
    /// A RON file does not parse or does not describe a valid component.
    #[error("{}:{line}:{column}: {message}", path.display())]
    Ron {
        /// The file.
        path: PathBuf,
        /// 1-based line of the problem (where the parser noticed it).
        line: usize,
        /// 1-based column of the problem.
        column: usize,
        /// What is wrong, including the field where known.
        message: String,
    },
    /// A drive-cycle file lacks a required column.
    #[error("{}:{line}: missing column `{column}` (or `{alias}`) in header `{header}`", path.display())]
    CycleMissingColumn {
        /// The file.
        path: PathBuf,
        /// 1-based line of the header (after any comment lines).
        line: u64,
        /// The FASTSim column name.
        column: &'static str,
        /// The accepted FASTSim-3 alias.
        alias: &'static str,
        /// The header found.
        header: String,
    },
    /// A drive-cycle file names a column twice (or a column and its FASTSim-3 alias).
    #[error(
        "{}:{line}: column `{column}` appears twice in the header, as field {first} and field \
         {second}; which one is meant is ambiguous",
        path.display()
    )]
    CycleDuplicateColumn {
        /// The file.
        path: PathBuf,
        /// 1-based line of the header.
        line: u64,
        /// The FASTSim column name.
        column: &'static str,
        /// 1-based field number of the first occurrence.
        first: usize,
        /// 1-based field number of the second occurrence.
        second: usize,
    },
    /// A drive-cycle line cannot be read: a ragged row, a field that is not a number.
    #[error("{}:{line}: {problem}", path.display())]
    CycleUnreadable {
        /// The file.
        path: PathBuf,
        /// 1-based line (line 1 is the header).
        line: u64,
        /// What is wrong, naming the column and the text where known.
        problem: String,
    },
    /// A drive-cycle value is outside its allowed range (NaN, negative speed,
    /// grade in percent, ...).
    #[error("{}:{line}: `{column}`: {value} must be {allowed}", path.display())]
    CycleValue {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// The column.
        column: &'static str,
        /// The offending value.
        value: f64,
        /// The allowed range in words.
        allowed: &'static str,
    },
    /// Drive-cycle time does not strictly increase.
    #[error("{}:{line}: `time_seconds`: {time_s} does not increase after {previous_s}", path.display())]
    CycleTimeNotIncreasing {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// The time on the line before, s.
        previous_s: f64,
        /// The time on this line, s.
        time_s: f64,
    },
    /// Drive-cycle time is not uniform.
    #[error(
        "{}:{line}: `time_seconds`: step {step_s} s differs from the first step {first_step_s} s; time must be uniform",
        path.display()
    )]
    CycleTimeNotUniform {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// The step ending on this line, s.
        step_s: f64,
        /// The first step of the file, s.
        first_step_s: f64,
    },
    /// A drive cycle has fewer than two samples.
    #[error("{}:{line}: needs at least 2 samples, found {samples}", path.display())]
    CycleTooShort {
        /// The file.
        path: PathBuf,
        /// The last line read (1, the header, with no sample).
        line: u64,
        /// Number of samples found.
        samples: usize,
    },
}

impl Error {
    /// Prefixes the field path of a grid or parameter error with `parent`,
    /// so an error inside a nested map names where the map sits
    /// (`x` becomes `machine_loss_w.x`).
    #[must_use]
    pub fn within(self, parent: &str) -> Self {
        let join = |field: String| {
            if field.is_empty() {
                parent.to_owned()
            } else {
                format!("{parent}.{field}")
            }
        };
        match self {
            Self::GridTooShort { field, len } => Self::GridTooShort {
                field: join(field),
                len,
            },
            Self::GridNotFinite {
                field,
                index,
                value,
            } => Self::GridNotFinite {
                field: join(field),
                index,
                value,
            },
            Self::GridNotIncreasing {
                field,
                index,
                previous,
                value,
            } => Self::GridNotIncreasing {
                field: join(field),
                index,
                previous,
                value,
            },
            Self::GridShape {
                field,
                expected,
                found,
                reason,
            } => Self::GridShape {
                field: join(field),
                expected,
                found,
                reason,
            },
            Self::InvalidValue {
                field,
                value,
                allowed,
            } => Self::InvalidValue {
                field: join(field),
                value,
                allowed,
            },
            Self::InvalidComponent { field, problem } => Self::InvalidComponent {
                field: join(field),
                problem,
            },
            Self::Implausible {
                field,
                value,
                range,
            } => Self::Implausible {
                field: join(field),
                value,
                range,
            },
            other => other,
        }
    }

    /// The dotted path of the field at fault, with its index where one applies
    /// (`machine_loss_w.z[657]`), for the errors that name one.
    #[must_use]
    pub fn field_path(&self) -> Option<String> {
        match self {
            Self::GridNotFinite { field, index, .. }
            | Self::GridNotIncreasing { field, index, .. } => Some(format!("{field}[{index}]")),
            Self::GridTooShort { field, .. }
            | Self::GridShape { field, .. }
            | Self::InvalidValue { field, .. }
            | Self::InvalidComponent { field, .. }
            | Self::Implausible { field, .. } => Some(field.clone()),
            _ => None,
        }
    }

    /// This error of the content of `path`, at the position in `text` of the field it names
    /// ([`Error::InFileAt`]), or without a position if the field is not found ([`Error::InFile`]).
    #[must_use]
    pub fn in_text(self, text: &str, path: &Path) -> Self {
        match self.field_path().and_then(|field| locate(text, &field)) {
            Some(at) => Self::InFileAt {
                path: path.to_owned(),
                line: at.line,
                column: at.column,
                error: Box::new(self),
            },
            None => Self::InFile {
                path: path.to_owned(),
                error: Box::new(self),
            },
        }
    }
}

/// Renames the `x`/`y` axis of an [`Error::OutOfGrid`] to the quantity it
/// stands for (e.g. `speed_rad_s`), leaving other errors unchanged.
pub(crate) fn name_axes(error: Error, x: &'static str, y: &'static str) -> Error {
    match error {
        Error::OutOfGrid {
            axis,
            value,
            min,
            max,
        } => Error::OutOfGrid {
            axis: if axis == "y" { y } else { x },
            value,
            min,
            max,
        },
        other => other,
    }
}

/// The four RON loaders of a component: `from_ron_file`, `from_ron_file_with`,
/// `from_ron_str` and `from_ron_str_with`, over the file form `$file` (built into `Self`
/// by `TryFrom`, which validates) and `Self::implausible`.
macro_rules! ron_loaders {
    ($what:literal, $file:ty) => {
        #[doc = concat!("Loads and validates ", $what, " from a RON file; implausible values are errors.")]
        ///
        /// # Errors
        /// [`Error::Io`], [`Error::Ron`] (syntax, unknown or missing fields, with line and
        /// column) or [`Error::InFileAt`] with the line and column of the bad or implausible
        /// value ([`Error::InFile`] for a problem that names no field); all name the file.
        pub fn from_ron_file(path: impl AsRef<std::path::Path>) -> Result<Self, Error> {
            Self::from_ron_file_with(path, lifedrive_load::LoadOptions::default()).map(|(v, _)| v)
        }

        /// As `from_ron_file`, with load options; returns the warnings (implausible values
        /// under [`lifedrive_load::Plausibility::Warn`]).
        ///
        /// # Errors
        /// As `from_ron_file`.
        pub fn from_ron_file_with(
            path: impl AsRef<std::path::Path>,
            options: lifedrive_load::LoadOptions,
        ) -> Result<(Self, Vec<Error>), Error> {
            let path = path.as_ref();
            Self::from_ron_str_with(&crate::error::read_text(path)?, path, options)
        }

        #[doc = concat!("Parses and validates ", $what, " from RON text; `source` names the origin in errors.")]
        ///
        /// # Errors
        /// As `from_ron_file`, without [`Error::Io`].
        pub fn from_ron_str(text: &str, source: &std::path::Path) -> Result<Self, Error> {
            Self::from_ron_str_with(text, source, lifedrive_load::LoadOptions::default())
                .map(|(v, _)| v)
        }

        /// As `from_ron_str`, with load options; returns the warnings.
        ///
        /// # Errors
        /// As `from_ron_str`.
        pub fn from_ron_str_with(
            text: &str,
            source: &std::path::Path,
            options: lifedrive_load::LoadOptions,
        ) -> Result<(Self, Vec<Error>), Error> {
            crate::error::load_ron(
                text,
                source,
                options,
                <Self as TryFrom<$file>>::try_from,
                Self::implausible,
            )
        }
    };
}
pub(crate) use ron_loaders;

/// Reads a whole file, naming it in the error.
pub(crate) fn read_text(path: &Path) -> Result<String, Error> {
    std::fs::read_to_string(path).map_err(|cause| Error::Io {
        path: path.to_owned(),
        cause,
    })
}

/// Parses RON text into `T`, mapping parse errors (and errors of validation inside
/// deserialisation) to [`Error::Ron`] with the file, line and column.
pub(crate) fn parse_ron<T: serde::de::DeserializeOwned>(
    text: &str,
    path: &Path,
) -> Result<T, Error> {
    ron::from_str(text).map_err(|e| Error::Ron {
        path: path.to_owned(),
        line: e.span.start.line,
        column: e.span.start.col,
        message: e.code.to_string(),
    })
}

/// Reads a RON file into `T` as [`parse_ron`] does.
pub(crate) fn read_ron<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, Error> {
    parse_ron(&read_text(path)?, path)
}

/// The loader every component shares: parses the file form `F`, builds and validates `T`
/// from it (`build`), then checks plausibility (`implausible`). A validation error is
/// reported at the position of the field it names; implausible values are errors or, under
/// [`Plausibility::Warn`], returned as warnings (also with their positions).
pub(crate) fn load_ron<F, T>(
    text: &str,
    path: &Path,
    options: LoadOptions,
    build: impl FnOnce(F) -> Result<T, Error>,
    implausible: impl FnOnce(&T) -> Vec<Error>,
) -> Result<(T, Vec<Error>), Error>
where
    F: serde::de::DeserializeOwned,
{
    let file: F = parse_ron(text, path)?;
    let value = build(file).map_err(|e| e.in_text(text, path))?;
    let mut warnings = implausible(&value)
        .into_iter()
        .map(|e| e.in_text(text, path));
    match options.plausibility {
        Plausibility::Enforce => match warnings.next() {
            Some(first) => Err(first),
            None => Ok((value, Vec::new())),
        },
        Plausibility::Warn => Ok((value, warnings.collect())),
    }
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

/// Checks that `value` is finite and satisfies `ok`, else names `field`.
pub(crate) fn check(
    field: &str,
    value: f64,
    allowed: &'static str,
    ok: impl Fn(f64) -> bool,
) -> Result<(), Error> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(Error::InvalidValue {
            field: field.to_owned(),
            value,
            allowed,
        })
    }
}
