//! swarm in Python: the `swarm._swarm` extension module, under the pure-Python `swarm`
//! package (`python/swarm`).
//!
//! Everything here is a thin layer over the library crates, so no model code is restated:
//! scenarios load and validate through `swarm_scenario`, worlds step through
//! `swarm_core::Simulation`, and `swarm.run` runs the `swarm run` command itself
//! ([`swarm::try_main`]), so it writes exactly what the command writes. Arrays cross as
//! numpy arrays; stepping releases the GIL.
//!
//! | module | what it holds |
//! |---|---|
//! | `lib` | the module, its exception, `main` (the command line) and `read_run` |
//! | `scenario` | `Scenario`: a validated scenario |
//! | `simulation` | `Simulation`: one world stepped from Python |
//! | `vec_env` | `VecEnv`: many copies of a world stepped in one call |
//! | `arrays` | arrays in a simulation's precision, and checked inputs |

#![forbid(unsafe_code)]

mod arrays;
mod scenario;
mod simulation;
mod vec_env;

use std::path::PathBuf;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;

pyo3::create_exception!(
    _swarm,
    SwarmError,
    pyo3::exceptions::PyValueError,
    "Bad input of any kind (a scenario, an override, a path, an array): the message is what \
     the swarm command prints after `error: `, naming the file, line:column and field path."
);

/// The message of `error` and of every error under it, joined by `: `, as the command line
/// prints it.
pub(crate) fn message(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        text.push_str(": ");
        text.push_str(&cause.to_string());
        source = cause.source();
    }
    text
}

/// A [`SwarmError`] with `text`.
pub(crate) fn bad(text: impl Into<String>) -> PyErr {
    SwarmError::new_err(text.into())
}

/// Runs the command line `args` (without the program's name) as `swarm` does, with the GIL
/// released, and raises [`SwarmError`] with the command's message when it refuses its
/// input. Returns the exit code of a command that ran (0, or 128 + the signal that stopped
/// it part way).
#[pyfunction]
fn main(py: Python<'_>, args: Vec<String>) -> PyResult<i32> {
    let mut argv = vec!["swarm".to_string()];
    argv.extend(args);
    let outcome = py.detach(|| swarm::try_main(argv));
    outcome.map(i32::from).map_err(bad)
}

/// The manifest (`run.json`, as JSON text) and the trajectory of the run in `dir`, read from
/// CSV or NPY: float64 of shape (records, vehicles recorded, 5), holding step, id, x, y and
/// theta.
#[pyfunction]
fn read_run<'py>(
    py: Python<'py>,
    dir: PathBuf,
) -> PyResult<(String, Bound<'py, numpy::PyArray3<f64>>)> {
    let run = swarm_study::RunDir::new(&dir);
    let manifest = run.manifest().map_err(|e| bad(message(&e)))?;
    let n_agents = usize::try_from(manifest.agents).map_err(|_| bad("too many agents"))?;
    let json = serde_json::to_string(&manifest).map_err(|e| bad(e.to_string()))?;
    let (rows, per_record) = py
        .detach(|| {
            let mut rows: Vec<f64> = Vec::new();
            let (mut first, mut per_record) = (None, 0usize);
            swarm_study::read_trajectory(&run, n_agents, |r| {
                let first = *first.get_or_insert(r.step);
                per_record += usize::from(r.step == first);
                rows.extend([
                    r.step as f64,
                    r.id as f64,
                    r.position.x,
                    r.position.y,
                    r.theta,
                ]);
            })
            .map(|()| (rows, per_record))
            .map_err(|e| message(&e))
        })
        .map_err(bad)?;
    let n_rows = rows.len() / 5;
    if per_record == 0 || n_rows % per_record != 0 {
        return Err(bad(format!(
            "{}: {n_rows} rows are not whole records of {per_record} vehicles",
            dir.display()
        )));
    }
    let array = PyArray1::from_vec(py, rows).reshape([n_rows / per_record, per_record, 5])?;
    Ok((json, array))
}

/// The Rust half of the `swarm` package.
#[pymodule]
fn _swarm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SwarmError", m.py().get_type::<SwarmError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<scenario::Scenario>()?;
    m.add_class::<simulation::Simulation>()?;
    m.add_class::<vec_env::VecEnv>()?;
    m.add_function(wrap_pyfunction!(main, m)?)?;
    m.add_function(wrap_pyfunction!(read_run, m)?)?;
    Ok(())
}
