//! `lifedrive.ems`: placeholder, filled below.
use pyo3::prelude::*;
/// Adds the EMS classes.
pub(crate) fn register(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
