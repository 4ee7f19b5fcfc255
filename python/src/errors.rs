//! Rust errors as Python exceptions of the `lifedrive.errors` hierarchy.
//!
//! The classes live in Python (`lifedrive/errors.py`) so that they can inherit from both
//! `LifedriveError` and the matching built-in (`ValueError`, `FileNotFoundError`, `OSError`);
//! the message is the Rust error's, with its causes.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// The kind of a Rust error, which picks its Python class.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// Bad input: a value, a shape, a setting (`InputError`, a `ValueError`).
    Input,
    /// A file whose content is wrong (`ParseError`, an `InputError`).
    Parse,
    /// A model callback that failed or returned NaN (`ModelError`, an `InputError`).
    Model,
}

/// The Rust message with its causes (`a: b: c`), each cause only if not already quoted.
pub(crate) fn message(err: &(dyn std::error::Error + 'static)) -> String {
    let mut text = err.to_string();
    let mut source = err.source();
    while let Some(cause) = source {
        let c = cause.to_string();
        if !text.contains(&c) {
            text.push_str(": ");
            text.push_str(&c);
        }
        source = cause.source();
    }
    text
}

/// The I/O error somewhere in the causes of `err`, if any.
fn io_cause<'a>(err: &'a (dyn std::error::Error + 'static)) -> Option<&'a std::io::Error> {
    let mut cur: Option<&(dyn std::error::Error + 'static)> = Some(err);
    while let Some(e) = cur {
        if let Some(io) = e.downcast_ref::<std::io::Error>() {
            return Some(io);
        }
        cur = e.source();
    }
    None
}

/// A Python exception of class `name` in `lifedrive.errors` with message `msg`.
pub(crate) fn raise(py: Python<'_>, name: &str, msg: String) -> PyErr {
    let class = py.import("lifedrive.errors").and_then(|m| m.getattr(name));
    match class {
        Ok(class) => match class.call1((msg.clone(),)) {
            Ok(value) => PyErr::from_value(value),
            Err(e) => e,
        },
        // The package is not importable (the extension loaded on its own): a plain ValueError.
        Err(_) => PyValueError::new_err(msg),
    }
}

/// Converts a Rust error into the matching `lifedrive.errors` exception: a missing file is a
/// `MissingFileError` (a `FileNotFoundError`), another I/O failure a `LifedriveIOError` (an
/// `OSError`), anything else the class of `kind`.
pub(crate) fn to_py<E: std::error::Error + 'static>(err: &E, kind: Kind) -> PyErr {
    to_py_with_io(err, io_cause(err), kind)
}

/// As [`to_py`], with the I/O cause given (for errors that quote it rather than chain it).
fn to_py_with_io(
    err: &(dyn std::error::Error + 'static),
    io: Option<&std::io::Error>,
    kind: Kind,
) -> PyErr {
    let msg = message(err);
    let name = match io {
        Some(io) if io.kind() == std::io::ErrorKind::NotFound => "MissingFileError",
        Some(_) => "LifedriveIOError",
        None => match kind {
            Kind::Input => "InputError",
            Kind::Parse => "ParseError",
            Kind::Model => "ModelError",
        },
    };
    Python::attach(|py| raise(py, name, msg))
}

/// An `InputError` with a message of the binding's own.
pub(crate) fn input(msg: impl Into<String>) -> PyErr {
    Python::attach(|py| raise(py, "InputError", msg.into()))
}

/// Maps a powertrain error (cycle files, maps).
pub(crate) fn powertrain(err: lifedrive_powertrain::Error) -> PyErr {
    use lifedrive_powertrain::Error as E;
    let kind = match &err {
        E::InFile { .. }
        | E::Ron { .. }
        | E::CycleMissingColumn { .. }
        | E::CycleUnreadable { .. }
        | E::CycleValue { .. }
        | E::CycleTimeNotIncreasing { .. }
        | E::CycleTimeNotUniform { .. }
        | E::CycleTooShort { .. } => Kind::Parse,
        E::Io { cause, .. } => return to_py_with_io(&err, Some(cause), Kind::Input),
        _ => Kind::Input,
    };
    to_py(&err, kind)
}

/// Maps a fatigue error.
pub(crate) fn fatigue(err: lifedrive_fatigue::Error) -> PyErr {
    use lifedrive_fatigue::Error as E;
    let kind = match &err {
        E::Parse { .. } => Kind::Parse,
        _ => Kind::Input,
    };
    to_py(&err, kind)
}

/// Maps a DP error.
pub(crate) fn dp(err: lifedrive_dp::DpError) -> PyErr {
    use lifedrive_dp::DpError as E;
    let kind = match &err {
        E::ModelNan { .. } | E::ForwardNan { .. } | E::TerminalNan { .. } => Kind::Model,
        _ => Kind::Input,
    };
    to_py(&err, kind)
}

/// Maps an EMS error (which wraps the others).
pub(crate) fn ems(err: lifedrive_ems::EmsError) -> PyErr {
    use lifedrive_ems::EmsError as E;
    match err {
        E::Powertrain(e) => powertrain(e),
        E::Fatigue(e) => fatigue(e),
        E::Dp(e) => dp(e),
        other => to_py(&other, Kind::Input),
    }
}
