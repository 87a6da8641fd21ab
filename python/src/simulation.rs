//! `Simulation`: a bed filled, settled and shaken from Python, in pieces with the GIL released.

use crate::{columns, gas_arrays, particle_arrays, runtime_error, value_error, PyScenario};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::cell::Cell;
use std::sync::Mutex;
use vibrobed::sim::backend::{Backend, GpuStepArg};
use vibrobed::base::model::Model;
use vibrobed::sim::{SettleError, Settling, Simulation};

/// What a simulation holds besides its engine.
struct State {
    sim: Simulation,
    /// Where settling stands; None once settled (or for a fill with nothing to settle).
    settling: Option<Settling>,
    settle_time: Option<f64>,
    series_every: u64,
    columns: Vec<String>,
    rows: Vec<Vec<f64>>,
}

/// A bed on the CPU or a GPU: `settle()`, `advance(seconds)`, and its state as arrays.
#[pyclass(name = "Simulation", module = "vibrobed._native")]
pub struct PySimulation {
    state: Mutex<State>,
}

fn settle_error(e: SettleError) -> PyErr {
    runtime_error(anyhow::anyhow!("{e}"))
}

impl PySimulation {
    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        // a panic while the lock was held left the state as it was at the panic
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Settles in pieces, the GIL released for each; Ok(settling time).
    fn settle_pieces(&self, py: Python<'_>) -> PyResult<f64> {
        loop {
            let done = py.detach(|| -> Result<Option<f64>, SettleError> {
                let mut g = self.lock();
                let st = &mut *g;
                if let Some(t) = st.settle_time {
                    return Ok(Some(t));
                }
                let Some(settling) = st.settling.as_mut() else {
                    st.settle_time = Some(0.0);
                    return Ok(Some(0.0));
                };
                let piece = vibrobed::base::stop::piece(st.sim.model.scenario.particles.count as u64);
                // one piece, then back to Python
                let asked = Cell::new(0u32);
                let stop = || {
                    asked.set(asked.get() + 1);
                    asked.get() > 1
                };
                let r = st.sim.settle_from(settling, piece, &stop)?;
                if let Some(t) = r {
                    st.settle_time = Some(t);
                    st.settling = None;
                }
                Ok(r)
            });
            match done.map_err(settle_error)? {
                Some(t) => return Ok(t),
                None => py.check_signals()?,
            }
        }
    }

    /// Takes a series row now (and checks the bed's health).
    fn record(st: &mut State) -> anyhow::Result<()> {
        let particles = st.sim.engine.particles();
        let gas = st.sim.engine.gas();
        if let Some(fault) = vibrobed::app::run::health_fault(&st.sim, &particles, gas.as_ref()) {
            anyhow::bail!(fault);
        }
        let row = st.sim.series_row_now(&particles, gas.as_ref());
        st.rows.push(row.values());
        Ok(())
    }
}

#[pymethods]
impl PySimulation {
    /// Fills the scenario's container (as `vibrobed run` does) and puts the bed on `backend`
    /// ("auto", "gpu" or "cpu"); `adapter` picks a GPU by name, `gpu_step` its executor
    /// ("auto", "fused" or "passes"), `gpu_workgroup` the fused step's workgroup (64 to 1024;
    /// None: 256).
    #[new]
    #[pyo3(signature = (scenario, backend = "auto", adapter = None, gpu_step = "auto", gpu_workgroup = None))]
    fn new(
        py: Python<'_>,
        scenario: &PyScenario,
        backend: &str,
        adapter: Option<String>,
        gpu_step: &str,
        gpu_workgroup: Option<u32>,
    ) -> PyResult<PySimulation> {
        let backend: Backend = backend
            .parse()
            .map_err(|e: String| PyValueError::new_err(e.replace("--backend", "backend")))?;
        let gpu_step = match gpu_step {
            "auto" => GpuStepArg::Auto,
            "fused" => GpuStepArg::Fused,
            "passes" => GpuStepArg::Passes,
            other => {
                return Err(PyValueError::new_err(format!(
                    "gpu_step = {other:?}: use auto, fused or passes"
                )))
            }
        };
        let workgroup = gpu_workgroup
            .map(|w| vibrobed::sim::backend::parse_workgroup(&w.to_string()))
            .transpose()
            .map_err(|e| PyValueError::new_err(e.replace("--gpu-workgroup", "gpu_workgroup")))?;
        let gpu = vibrobed::sim::backend::GpuChoice {
            step: gpu_step,
            workgroup,
        };
        let scenario = scenario.inner.clone();
        scenario.validate().map_err(value_error)?;
        let model = Model::new(&scenario);
        let state = py.detach(move || -> anyhow::Result<State> {
            let particles = vibrobed::sim::fill::fill(&model)?;
            let engine = vibrobed::sim::backend::engine(
                &model,
                particles,
                backend,
                adapter.as_deref(),
                gpu,
            )?;
            let columns = vibrobed::io::output::series_columns(&model);
            let series_every = vibrobed::base::cadence::Cadence::new(&model).series_every;
            let mut sim = Simulation::new(model, engine);
            let settling = Settling::new(&sim.model, &sim.engine.particles());
            Ok(State {
                sim,
                settling,
                settle_time: None,
                series_every,
                columns,
                rows: Vec::new(),
            })
        });
        Ok(PySimulation {
            state: Mutex::new(state.map_err(runtime_error)?),
        })
    }

    /// Settles the fill with the base at rest (as `vibrobed run` does before shaking);
    /// returns the settling time, s. Settling again returns the same time.
    fn settle(&self, py: Python<'_>) -> PyResult<f64> {
        self.settle_pieces(py)
    }

    /// Shakes the bed for `seconds` (or `steps` steps), settling it first if `settle()` has
    /// not; takes a series row every `output.series_interval`. Returns the time since the
    /// shaking began, s.
    #[pyo3(signature = (seconds = None, steps = None))]
    fn advance(&self, py: Python<'_>, seconds: Option<f64>, steps: Option<u64>) -> PyResult<f64> {
        let dt = self.lock().sim.model.delta_t;
        let n = match (seconds, steps) {
            (Some(s), None) if s.is_finite() && s >= 0.0 => (s / dt).round() as u64,
            (Some(s), None) => {
                return Err(PyValueError::new_err(format!(
                    "seconds = {s}: give a duration of 0 s or more"
                )))
            }
            (None, Some(n)) => n,
            _ => return Err(PyValueError::new_err("give seconds or steps (one of them)")),
        };
        self.settle_pieces(py)?;
        let target = self.lock().sim.step + n;
        loop {
            let more = py.detach(|| -> anyhow::Result<bool> {
                let mut g = self.lock();
                let st = &mut *g;
                if st.rows.is_empty() {
                    Self::record(st)?;
                }
                let step = st.sim.step;
                if step >= target {
                    return Ok(false);
                }
                let piece = vibrobed::base::stop::piece(st.sim.model.scenario.particles.count as u64);
                let next_row = (step / st.series_every + 1) * st.series_every;
                let k = (target - step).min(piece).min(next_row - step);
                st.sim.advance(k).map_err(|e| anyhow::anyhow!("{e}"))?;
                if st.sim.step.is_multiple_of(st.series_every) {
                    Self::record(st)?;
                }
                Ok(st.sim.step < target)
            });
            if !more.map_err(runtime_error)? {
                break;
            }
            py.check_signals()?;
        }
        Ok(self.lock().sim.time())
    }

    /// Time since the shaking began, s.
    #[getter]
    fn time(&self) -> f64 {
        self.lock().sim.time()
    }

    /// Steps since the shaking began.
    #[getter]
    fn step(&self) -> u64 {
        self.lock().sim.step
    }

    /// The time step, s.
    #[getter]
    fn delta_t(&self) -> f64 {
        self.lock().sim.model.delta_t
    }

    /// The settling time, s (None before settling).
    #[getter]
    fn settle_time(&self) -> Option<f64> {
        self.lock().settle_time
    }

    /// Where the bed runs: "cpu" or "gpu", the device in words, and the GPU executor.
    #[getter]
    fn device(&self) -> (String, String, Option<String>) {
        let mut g = self.lock();
        let e = &mut g.sim.engine;
        (
            e.backend().to_string(),
            e.device(),
            e.executor().map(String::from),
        )
    }

    /// The particles now: a dict of arrays (x, z in m in the lab frame; vx, vz in m/s;
    /// angle in rad; omega in rad/s; radius in m; species), with t (s) and base_z (m).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (particles, t, base_z) = py.detach(|| {
            let mut g = self.lock();
            let base_z = g.sim.frame_at(g.sim.step).base_z as f64;
            (g.sim.engine.particles(), g.sim.time(), base_z)
        });
        let d = particle_arrays(py, &particles)?;
        d.set_item("t", t)?;
        d.set_item("base_z", base_z)?;
        Ok(d)
    }

    /// The gas grid now: a dict of (nz, nx) arrays (eps; p in Pa; ux, uz in m/s in the
    /// container's frame), row 0 at the base, with the cell size h (m, m); None in vacuum.
    fn gas<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let (gas, params) = py.detach(|| {
            let mut g = self.lock();
            (g.sim.engine.gas(), g.sim.model.gas)
        });
        let (Some((cells, _)), Some(p)) = (gas, params) else {
            return Ok(None);
        };
        let d = gas_arrays(py, p.nx as usize, p.nz as usize, |c| {
            let cell = &cells[c];
            [
                cell.eps as f64,
                cell.p as f64,
                cell.u[0] as f64,
                cell.u[1] as f64,
            ]
        })?;
        d.set_item("h", (p.h[0] as f64, p.h[1] as f64))?;
        Ok(Some(d))
    }

    /// The series rows taken so far, as a dict of arrays named as series.csv's columns.
    fn series<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let g = self.lock();
        columns(py, &g.columns, &g.rows)
    }
}
