//! `Simulation`: a bed filled, settled and shaken from Python, in pieces with the GIL released,
//! by the driver every run uses (vibrobed::sim::driver, hosted by vibrobed::app::drive::run):
//! the same settling, records and health checks as `vibrobed run`.

use crate::{columns, gas_arrays, particle_arrays, runtime_error, value_error, PyScenario};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use vibrobed::app::drive::{self, Bed, Failure, Now, Records, WallTimes};
use vibrobed::common::model::Model;
use vibrobed::host::threads::Threads;
use vibrobed::sim::backend::{Backend, GpuStepArg};
use vibrobed::sim::driver::Driver;
use vibrobed::sim::Simulation;

/// The most steps one `advance` takes (about 3·10⁹ simulated seconds of Mixture A).
const MOST_STEPS: u64 = 1 << 50;

/// The series rows a simulation takes: the driver's records for Python.
struct Rows {
    columns: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Records for Rows {
    fn row(&mut self, bed: &mut dyn Bed, now: &Now) -> anyhow::Result<()> {
        self.rows.push(now.series_row(bed).values());
        Ok(())
    }
    fn snapshot(&mut self, _bed: &mut dyn Bed, _now: &Now) -> anyhow::Result<()> {
        Ok(())
    }
}

/// What a simulation holds besides its engine.
struct State {
    sim: Simulation,
    drive: Driver,
    rows: Rows,
}

/// A bed on the CPU or a GPU: `settle()`, `advance(seconds)`, and its state as arrays.
#[pyclass(name = "Simulation", module = "vibrobed._native")]
pub struct PySimulation {
    state: Mutex<State>,
    /// Held by the call that settles or advances the bed: a second thread's call waits for it,
    /// so that two calls never interleave their pieces.
    busy: AtomicBool,
    /// The CPU threads it runs on.
    threads: Threads,
}

/// Holds [`PySimulation::busy`] until dropped.
struct Busy<'a>(&'a AtomicBool);

impl Drop for Busy<'_> {
    fn drop(&mut self) {
        self.0.store(false, Ordering::Release);
    }
}

fn failure(e: Failure) -> PyErr {
    runtime_error(anyhow::anyhow!("{e}"))
}

impl PySimulation {
    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        // a panic while the lock was held left the state as it was at the panic
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Waits (the GIL released) until no other call settles or advances the bed.
    fn hold(&self, py: Python<'_>) -> Busy<'_> {
        py.detach(|| {
            while self
                .busy
                .compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed)
                .is_err()
            {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        });
        Busy(&self.busy)
    }

    /// Drives the bed on to step `until` after settling (settling first), a piece at a time
    /// with the GIL released for each, Python's signals looked at between pieces. The caller
    /// holds [`PySimulation::busy`] (`_busy`) for the whole of its call.
    /// `progress(step)` is called with the GIL after each piece (a bar's update).
    fn drive_to(
        &self,
        py: Python<'_>,
        _busy: &Busy<'_>,
        until: Option<u64>,
        progress: &dyn Fn(u64) -> PyResult<()>,
    ) -> PyResult<()> {
        loop {
            let more = py.detach(|| -> Result<bool, Failure> {
                let mut g = self.lock();
                let st = &mut *g;
                // one piece, then back to Python
                let mut first = true;
                let mut pause = || !std::mem::take(&mut first);
                let until = until.unwrap_or(st.sim.step);
                st.drive.pause_at = Some(until);
                let walls = &mut WallTimes::default();
                self.threads.run(|| {
                    let (sim, rows) = (&mut st.sim, &mut st.rows);
                    drive::run(&mut st.drive, sim, rows, &|| false, &mut pause, walls)
                })?;
                Ok(st.drive.settles() || st.sim.step < until)
            });
            let more = more.map_err(failure)?;
            progress(self.lock().sim.step)?;
            if !more {
                return Ok(());
            }
            py.check_signals()?;
        }
    }
}

#[pymethods]
impl PySimulation {
    /// Fills the scenario's container (as `vibrobed run` does) and puts the bed on `backend`
    /// ("auto", "gpu" or "cpu"); `adapter` picks a GPU by name, `gpu_step` its executor
    /// ("auto", "fused" or "passes"), `gpu_workgroup` the fused step's workgroup (64 to 1024;
    /// None: 256), `threads` the CPU threads it runs on (None: one per logical CPU, or
    /// RAYON_NUM_THREADS; the results do not depend on it).
    #[new]
    #[pyo3(signature = (scenario, backend = "auto", adapter = None, gpu_step = "auto", gpu_workgroup = None, threads = None))]
    fn new(
        py: Python<'_>,
        scenario: &PyScenario,
        backend: &str,
        adapter: Option<String>,
        gpu_step: &str,
        gpu_workgroup: Option<u32>,
        threads: Option<i64>,
    ) -> PyResult<PySimulation> {
        let threads = match threads {
            Some(t) if t < 1 => {
                return Err(PyValueError::new_err(format!(
                    "threads = {t}: give a whole number from 1 to {}",
                    vibrobed::host::threads::MOST_THREADS
                )))
            }
            t => Threads::new(t.map(|t| t as usize), "threads").map_err(value_error)?,
        };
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
        let state = py.detach(|| {
            threads.run(move || -> anyhow::Result<State> {
                let particles = vibrobed::sim::fill::fill(&model)?;
                let engine = vibrobed::host::engine::engine(
                    &model,
                    particles,
                    backend,
                    adapter.as_deref(),
                    gpu,
                )?;
                let columns = vibrobed::io::output::series_columns(&model);
                let mut sim = Simulation::new(model, engine);
                let mut drive = Driver::new(&sim.model, &sim.engine.particles());
                // a bed shaken from Python goes on as long as it is asked to
                drive.cadence.total = u64::MAX;
                Ok(State {
                    sim,
                    drive,
                    rows: Rows {
                        columns,
                        rows: Vec::new(),
                    },
                })
            })
        });
        Ok(PySimulation {
            state: Mutex::new(state.map_err(runtime_error)?),
            busy: AtomicBool::new(false),
            threads,
        })
    }

    /// Settles the fill with the base at rest (as `vibrobed run` does before shaking);
    /// returns the settling time, s. Settling again returns the same time.
    fn settle(&self, py: Python<'_>) -> PyResult<f64> {
        let busy = self.hold(py);
        self.drive_to(py, &busy, None, &|_| Ok(()))?;
        Ok(self.lock().drive.settle_time)
    }

    /// Shakes the bed for `seconds` (rounded up to whole steps, as `vibrobed run --duration`
    /// does) or `steps` steps, settling it first if `settle()` has not; takes a series row every
    /// `output.series_interval`. Returns the time since the shaking began, s. Calls from two
    /// threads take their turns: neither loses a step. `progress(done, total)`, when given, is
    /// called with the steps shaken of this call's as the bed advances (a progress bar).
    #[pyo3(signature = (seconds = None, steps = None, progress = None))]
    fn advance(
        &self,
        py: Python<'_>,
        seconds: Option<f64>,
        steps: Option<&Bound<'_, PyAny>>,
        progress: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<f64> {
        let dt = self.lock().sim.model.delta_t;
        let n = match (seconds, steps) {
            (Some(s), None) if s.is_finite() && s >= 0.0 && s / dt <= MOST_STEPS as f64 => {
                (s / dt).ceil() as u64
            }
            (Some(s), None) => {
                return Err(PyValueError::new_err(format!(
                    "seconds = {s}: give a duration from 0 s to {:.3e} s ({MOST_STEPS} steps of {dt:.4e} s)",
                    MOST_STEPS as f64 * dt
                )))
            }
            (None, Some(k)) => match k.extract::<i128>() {
                Ok(k) if (0..=MOST_STEPS as i128).contains(&k) => k as u64,
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "steps = {}: give a whole number of steps from 0 to {MOST_STEPS}",
                        k.repr()?
                    )))
                }
            },
            _ => return Err(PyValueError::new_err("give seconds or steps (one of them)")),
        };
        // one hold for the whole call: a second thread's advance starts where this one ends
        let busy = self.hold(py);
        self.drive_to(py, &busy, None, &|_| Ok(()))?;
        let start = self.lock().sim.step;
        let target = start + n;
        let tell = |step: u64| crate::tell(progress, step.saturating_sub(start).min(n), n);
        tell(start)?;
        self.drive_to(py, &busy, Some(target), &tell)?;
        Ok(self.lock().sim.time())
    }

    /// Time since the shaking began, s.
    #[getter]
    fn time(&self) -> f64 {
        self.lock().sim.time()
    }

    /// The CPU threads the simulation runs on.
    #[getter]
    fn threads(&self) -> usize {
        self.threads.count()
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
        let g = self.lock();
        (!g.drive.settles()).then_some(g.drive.settle_time)
    }

    /// Where the bed runs: "cpu" or "gpu", the device in words, and the GPU executor.
    #[getter]
    fn device(&self) -> (String, String, Option<String>) {
        let mut g = self.lock();
        let device = {
            let e = &mut g.sim.engine;
            self.threads.run(move || e.device())
        };
        let e = &g.sim.engine;
        (
            e.backend().to_string(),
            device,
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
        let (Some(gas), Some(p)) = (gas, params) else {
            return Ok(None);
        };
        let d = gas_arrays(py, p.nx as usize, p.nz as usize, |c| {
            let cell = &gas.cells[c];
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
        columns(py, &g.rows.columns, &g.rows.rows)
    }
}
