//! # zfd-py: Python bindings of zfd
//!
//! The extension module `zfd._zfd` (built by maturin; the Python package
//! `zfd` in `python/zfd` re-exports it). Everything here only converts:
//! numpy arrays in, the pure-Rust functions of `zfd`, `zfd-core` and
//! `zfd-pmsm` (and this crate's [`batch`] and [`motor`] modules, which
//! know nothing of Python; the CLI's option mapping is `zfd::SimOptions`),
//! numpy arrays out.
//!
//! * Inputs: one state (shape `(dof,)`) or a batch (`(N, dof)`) of float64;
//!   other float arrays and lists are converted; anything else is a
//!   `ValueError` naming the shape expected and the shape given.
//! * Batch calls and whole simulations release the GIL, after copying the
//!   inputs into owned buffers.
//! * Errors map to an exception tree under `zfd.ZfdError`; nothing panics on
//!   bad input (and a panic would surface as `pyo3_runtime.PanicException`,
//!   the profile keeps `panic = "unwind"`).
#![deny(missing_docs)]
// The doc comments of the #[pyfunction]s and #[pymethods] are the Python
// docstrings (pyo3 makes them `__doc__`), written for Python readers with
// units in brackets (`q [rad]`) and tags as text (`<dynamics>`): rustdoc
// would read those as links and HTML.
#![allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]

pub mod batch;
pub mod motor;

mod py;
