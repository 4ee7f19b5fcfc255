//! Python bindings of lifedrive: the native module `lifedrive._lifedrive` behind the `lifedrive`
//! package (python/lifedrive). The layer is thin: it converts numpy arrays and Python values to
//! the Rust types, calls the crates, and turns every Rust error into a Python exception of the
//! `lifedrive.errors` hierarchy. Nothing here panics across the boundary.
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::todo,
        clippy::unimplemented,
        clippy::dbg_macro
    )
)]
// pyo3's generated glue needs `unsafe` and public items that Rust sees as unreachable.
#![allow(unsafe_code, unreachable_pub)]

use pyo3::prelude::*;

mod arrays;
mod cycles;
mod dp;
mod ems;
mod errors;
mod fatigue;

/// The native module: every class and function, re-exported by the package's submodules.
#[pymodule]
fn _lifedrive(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    cycles::register(m)?;
    fatigue::register(m)?;
    dp::register(m)?;
    ems::register(m)?;
    Ok(())
}
