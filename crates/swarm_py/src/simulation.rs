//! `swarm.Simulation`: one world, stepped from Python.

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use swarm_core::{Precision, Real};

use crate::arrays::{drive_rows, floats};
use crate::scenario::Scenario;
use crate::{bad, message};

/// Sizes the compute pool the first time (later calls cannot change it; results do not
/// depend on it), and returns the threads it has.
pub(crate) fn compute_pool(threads: Option<usize>) -> PyResult<usize> {
    let threads = match threads {
        Some(0) => return Err(bad("threads must be at least 1")),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    Ok(swarm_core::init_compute_pool(threads))
}

/// The simulation of a scenario, from its step 0, on the same engine as `swarm run`: the
/// same scenario stepped here gives the same bits.
#[pyclass(module = "swarm._swarm", subclass)]
pub struct Simulation {
    sim: swarm_core::Simulation,
    n_sensors: usize,
    precision: Precision,
    /// What placement found: group vehicles that found no spot clear of the others.
    placement: swarm_scenario::PlacementReport,
}

#[pymethods]
impl Simulation {
    /// Builds the world of `scenario`. `threads` sizes the compute pool the first time any
    /// simulation is built in this process (all cores by default); results do not depend on
    /// it.
    #[new]
    #[pyo3(signature = (scenario, threads = None))]
    fn new(py: Python<'_>, scenario: &Scenario, threads: Option<usize>) -> PyResult<Self> {
        compute_pool(threads)?;
        let inner = &scenario.inner;
        let built = py.detach(|| {
            let (state, report) = inner.initial_state_with_report();
            let mut sim = swarm_core::Simulation::try_new(inner.config.clone(), state)?;
            sim.keep_signals();
            Ok::<_, swarm_core::SimBuildError>((sim, report))
        });
        let (sim, report) = built.map_err(|e| bad(message(&e)))?;
        Ok(Simulation {
            sim,
            n_sensors: scenario.n_sensors(),
            precision: inner.config.precision,
            placement: report,
        })
    }

    /// How many group vehicles found no spot clear of the bodies placed before them in
    /// `MAX_PLACEMENT_DRAWS` draws and started overlapping, for the contacts to part (0
    /// unless contacts start bodies apart); constructing the simulation warns of them.
    #[getter]
    fn overlapping_start(&self) -> u64 {
        self.placement.overlapping
    }

    /// The warning of `overlapping_start`, worded as `swarm run` words it; `None` when every
    /// vehicle found room.
    #[getter]
    fn start_warning(&self) -> Option<String> {
        self.placement.warning()
    }

    /// Runs `n` updates, with the GIL released.
    #[pyo3(signature = (n = 1))]
    fn step(&mut self, py: Python<'_>, n: u64) {
        let sim = &mut self.sim;
        py.detach(|| sim.run(n));
    }

    /// Updates completed so far.
    #[getter]
    fn step_count(&self) -> u64 {
        self.sim.step()
    }

    /// The number of living agents.
    #[getter]
    fn n_agents(&mut self) -> usize {
        self.sim.n_agents()
    }

    /// `"f64"` or `"f32"`: the dtype of positions, headings, readings and drives.
    #[getter]
    fn precision(&self) -> &'static str {
        self.precision.name()
    }

    /// The readings' width: the most sensors any kind has.
    #[getter]
    fn n_sensors(&self) -> usize {
        self.n_sensors
    }

    /// Every living agent in id order, as a dict of arrays: `id` (uint32), `kind` (int32, an
    /// index into the scenario's `kinds`, -1 for point agents), and `x`, `y`, `theta` in the
    /// scenario's precision. Given `out`, a dict of such arrays from an earlier call with
    /// as many agents, it writes into them and returns `out`, allocating nothing.
    #[pyo3(signature = (out = None))]
    fn state<'py>(
        &mut self,
        py: Python<'py>,
        out: Option<Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let sim = &mut self.sim;
        swarm_core::with_precision!(self.precision, F => {
            if let Some(out) = out {
                let column = |name: &str| -> PyResult<Bound<'py, PyAny>> {
                    out.get_item(name)?
                        .ok_or_else(|| bad(format!("out has no {name:?} array")))
                };
                let (id, kind, x, y, theta) =
                    (column("id")?, column("kind")?, column("x")?, column("y")?, column("theta")?);
                let wrong = |name: &str, dtype: &str| {
                    bad(format!("out[{name:?}] must be a one-dimensional {dtype} array"))
                };
                let id = id.cast::<PyArray1<u32>>().map_err(|_| wrong("id", "uint32"))?;
                let kind = kind.cast::<PyArray1<i32>>().map_err(|_| wrong("kind", "int32"))?;
                let float = if F::NAME == "f32" { "float32" } else { "float64" };
                let x = x.cast::<PyArray1<F>>().map_err(|_| wrong("x", float))?;
                let y = y.cast::<PyArray1<F>>().map_err(|_| wrong("y", float))?;
                let theta = theta.cast::<PyArray1<F>>().map_err(|_| wrong("theta", float))?;
                let (mut id, mut kind) = (id.try_readwrite()?, kind.try_readwrite()?);
                let (mut x, mut y, mut theta) =
                    (x.try_readwrite()?, y.try_readwrite()?, theta.try_readwrite()?);
                let slices = (
                    id.as_slice_mut()?,
                    kind.as_slice_mut()?,
                    x.as_slice_mut()?,
                    y.as_slice_mut()?,
                    theta.as_slice_mut()?,
                );
                let (id, kind, x, y, theta) = slices;
                let n = sim.n_agents();
                if !py.detach(|| sim.columns_into::<F>(id, kind, x, y, theta)) {
                    return Err(bad(format!(
                        "out's arrays must each hold {n} rows, one per agent, contiguous"
                    )));
                }
                return Ok(out);
            }
            let columns = py
                .detach(|| sim.columns::<F>())
                .ok_or_else(|| bad("the simulation's precision changed"))?;
            let dict = PyDict::new(py);
            // The vectors become the arrays' memory: nothing is copied again.
            dict.set_item("id", PyArray1::from_vec(py, columns.id))?;
            dict.set_item("kind", PyArray1::from_vec(py, columns.kind))?;
            dict.set_item("x", PyArray1::from_vec(py, columns.x))?;
            dict.set_item("y", PyArray1::from_vec(py, columns.y))?;
            dict.set_item("theta", PyArray1::from_vec(py, columns.theta))?;
            Ok(dict)
        })
    }

    /// What every agent's sensors read now, (agents, n_sensors) in id order: the readings
    /// the next step acts on (zero past a kind's sensor count and for point agents).
    fn readings<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let width = self.n_sensors;
        let rows = self.sim.readings();
        let n = rows.len();
        floats(
            py,
            self.precision,
            rows.iter().flat_map(|r| r[..width].iter().copied()),
            &[n, width],
        )
    }

    /// The wheel drives of the last step, (agents, 2) as (left, right) in id order.
    fn drive<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let rows = self.sim.drives();
        let n = rows.len();
        floats(py, self.precision, rows.iter().flatten().copied(), &[n, 2])
    }

    /// Sets the drives of the vehicles under `controller: External` for the next steps:
    /// `drive` is (agents, 2), one (left, right) row per agent in id order; rows of other
    /// agents are not used. Returns how many vehicles took a drive.
    fn set_drive(&mut self, drive: PyReadonlyArray2<'_, f64>) -> PyResult<usize> {
        let n = self.sim.n_agents();
        let rows = drive_rows(&drive, n)?;
        self.sim.set_drives(&rows).map_err(|e| bad(e.to_string()))
    }

    fn __repr__(&mut self) -> String {
        format!(
            "Simulation({} agents at step {})",
            self.sim.n_agents(),
            self.sim.step()
        )
    }
}
