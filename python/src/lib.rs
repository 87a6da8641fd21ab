//! `vibrobed._native`: the simulator's scenarios, simulations, runs and sweeps for Python.
//! The package `vibrobed` (python/vibrobed/__init__.py) wraps it; see its docstrings.
//!
//! Errors: a scenario or an argument that the CLI would refuse raises `ValueError` with the
//! CLI's message; a run that fails (an overflow, a health check) raises `RuntimeError`.
//! The engine steps with the GIL released; between pieces of about 10⁶ particle-steps the
//! call takes the GIL back to let Python's signal handlers run, so Ctrl-C raises
//! `KeyboardInterrupt` with the state kept at the end of the last piece.

use numpy::{IntoPyArray, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;
use vibrobed::common::scenario::Scenario;

mod simulation;
mod sweep;

/// A `ValueError` with an error's whole message (its causes joined as the CLI prints them).
pub(crate) fn value_error(e: impl Into<anyhow::Error>) -> PyErr {
    PyValueError::new_err(format!("{:#}", e.into()))
}

/// A `RuntimeError` likewise.
pub(crate) fn runtime_error(e: impl Into<anyhow::Error>) -> PyErr {
    PyRuntimeError::new_err(format!("{:#}", e.into()))
}

/// A scenario: a TOML file's fields, validated as `vibrobed check` does.
#[pyclass(name = "Scenario", module = "vibrobed._native")]
#[derive(Clone)]
pub struct PyScenario {
    pub(crate) inner: Scenario,
}

/// A Python value (float, int, bool, str, or a list of them) as a TOML value.
fn to_toml(value: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if let Ok(b) = value.extract::<bool>() {
        return Ok(toml::Value::Boolean(b));
    }
    if let Ok(i) = value.extract::<i64>() {
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(f) = value.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    if let Ok(s) = value.extract::<String>() {
        return Ok(toml::Value::String(s));
    }
    if let Ok(list) = value.cast::<PyList>() {
        let items: PyResult<Vec<_>> = list.iter().map(|v| to_toml(&v, key)).collect();
        return Ok(toml::Value::Array(items?));
    }
    if let Ok(dict) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in dict.iter() {
            if v.is_none() {
                continue; // a field left unset, as get() gives it
            }
            let name: String = k.extract().map_err(|_| {
                PyValueError::new_err(format!(
                    "{key}: the key {} is not a string",
                    k.repr().map(|r| r.to_string()).unwrap_or_default()
                ))
            })?;
            let item = to_toml(&v, &format!("{key}.{name}"))?;
            table.insert(name, item);
        }
        return Ok(toml::Value::Table(table));
    }
    Err(PyValueError::new_err(format!(
        "{key}: {} is not a scenario value (give a number, true/false, a string, a list or a dict)",
        value.repr()?
    )))
}

#[pymethods]
impl PyScenario {
    /// Reads and validates a scenario file (TOML).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<PyScenario> {
        let text = std::fs::read_to_string(&path).map_err(|e| {
            PyValueError::new_err(format!("cannot read scenario {}: {e}", path.display()))
        })?;
        Self::from_toml(&text)
    }

    /// Reads and validates a scenario from TOML text.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<PyScenario> {
        let inner = Scenario::from_toml(text).map_err(value_error)?;
        inner.validate().map_err(value_error)?;
        Ok(PyScenario { inner })
    }

    /// Sets the field `key` (dotted, as in the file: "vibration.frequency") to `value`; the
    /// changed scenario is validated, and refused with a ValueError naming the field.
    fn set(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = to_toml(value, key)?;
        self.inner = vibrobed::app::run::with_fields(&self.inner, &[(key.to_string(), v)], "")
            .map_err(value_error)?;
        Ok(())
    }

    /// The field `key` (dotted) as JSON text; KeyError where the scenario has no such field.
    fn get_json(&self, key: &str) -> PyResult<String> {
        let mut v = serde_json::to_value(&self.inner).map_err(runtime_error)?;
        for part in key.split('.') {
            let item = match &v {
                serde_json::Value::Array(items) => {
                    part.parse::<usize>().ok().and_then(|k| items.get(k))
                }
                _ => v.get(part),
            };
            v = item
                .cloned()
                .ok_or_else(|| pyo3::exceptions::PyKeyError::new_err(key.to_string()))?;
        }
        Ok(v.to_string())
    }

    /// The derived quantities (as run.json's "derived") as JSON text.
    fn check_json(&self) -> String {
        vibrobed::common::model::Model::new(&self.inner)
            .derived_json()
            .to_string()
    }

    /// `vibrobed check`'s report of the derived quantities, as text.
    fn report(&self) -> String {
        vibrobed::common::model::Model::new(&self.inner).report()
    }

    /// The scenario as TOML text (what `load` reads back).
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// The whole scenario as JSON text.
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner).map_err(runtime_error)
    }
}

/// Columns of numbers as a dict of 1-D float arrays.
pub(crate) fn columns<'py>(
    py: Python<'py>,
    names: &[String],
    rows: &[Vec<f64>],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, name) in names.iter().enumerate() {
        let col: Vec<f64> = rows
            .iter()
            .map(|r| r.get(k).copied().unwrap_or(f64::NAN))
            .collect();
        d.set_item(name, col.into_pyarray(py))?;
    }
    Ok(d)
}

/// The particles as a dict of arrays: x, z (centres, m, lab frame), vx, vz (m/s), angle
/// (rad), omega (rad/s), radius (m), species (index).
pub(crate) fn particle_arrays<'py>(
    py: Python<'py>,
    particles: &[vibrobed::common::layout::Particle],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let col = |f: &dyn Fn(&vibrobed::common::layout::Particle) -> f64| -> Vec<f64> {
        particles.iter().map(f).collect()
    };
    d.set_item("x", col(&|p| p.centre()[0]).into_pyarray(py))?;
    d.set_item("z", col(&|p| p.centre()[1]).into_pyarray(py))?;
    d.set_item("vx", col(&|p| p.vel[0] as f64).into_pyarray(py))?;
    d.set_item("vz", col(&|p| p.vel[1] as f64).into_pyarray(py))?;
    d.set_item("angle", col(&|p| p.angle as f64).into_pyarray(py))?;
    d.set_item("omega", col(&|p| p.omega as f64).into_pyarray(py))?;
    d.set_item("radius", col(&|p| p.radius as f64).into_pyarray(py))?;
    let species: Vec<i64> = particles.iter().map(|p| p.species as i64).collect();
    d.set_item("species", species.into_pyarray(py))?;
    Ok(d)
}

/// The gas grid as a dict of (nz, nx) arrays, row 0 at the base: eps (void fraction), p
/// (gauge pressure, Pa), ux, uz (gas velocity in the container's frame, m/s).
pub(crate) fn gas_arrays<'py>(
    py: Python<'py>,
    nx: usize,
    nz: usize,
    cells: impl Fn(usize) -> [f64; 4],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, name) in ["eps", "p", "ux", "uz"].iter().enumerate() {
        let v: Vec<f64> = (0..nx * nz).map(|c| cells(c)[k]).collect();
        d.set_item(*name, v.into_pyarray(py).reshape([nz, nx])?)?;
    }
    Ok(d)
}

/// `DIR/series.csv` as (column names, dict of arrays).
#[pyfunction]
fn read_series<'py>(py: Python<'py>, dir: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let table = vibrobed::io::output::SeriesTable::read(&dir)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    columns(py, &table.header, &table.rows)
}

/// One snapshot file: (t, step, base_z, dict of particle arrays). With `counts` (the run's
/// particle and species counts, [`run_counts`]) the snapshot must be whole: a row for every
/// particle, each of one of the species, with a finite positive radius.
#[pyfunction]
#[pyo3(signature = (path, counts=None))]
fn read_snapshot<'py>(
    py: Python<'py>,
    path: PathBuf,
    counts: Option<(usize, usize)>,
) -> PyResult<(f64, u64, f64, Bound<'py, PyDict>)> {
    let s = vibrobed::io::output::Snapshot::read(&path).map_err(PyValueError::new_err)?;
    if let Some((particles, species)) = counts {
        s.check(particles, species)
            .map_err(|e| PyValueError::new_err(format!("{}: {e}", path.display())))?;
    }
    Ok((s.t, s.step, s.base_z, particle_arrays(py, &s.particles)?))
}

/// A run folder's (particle count, species count), from its run.json (a run.json that cannot
/// be read is an error naming it), else its checkpoint; None when it has neither.
#[pyfunction]
fn run_counts(dir: PathBuf) -> PyResult<Option<(usize, usize)>> {
    if !dir.join("run.json").exists() && !vibrobed::io::checkpoint::path(&dir).exists() {
        return Ok(None);
    }
    let model = vibrobed::io::export::run_model(&dir).map_err(value_error)?;
    Ok(Some((
        model.params.n_particles as usize,
        model.scenario.species.len(),
    )))
}

/// A run folder's snapshot files in order, each with its gas grid where there is one (none
/// when the run kept no snapshots).
#[pyfunction]
fn snapshot_files(dir: PathBuf) -> PyResult<Vec<(PathBuf, Option<PathBuf>)>> {
    if !dir.join("snapshots").is_dir() {
        return Ok(Vec::new());
    }
    vibrobed::io::export::snapshot_files(&dir).map_err(value_error)
}

/// A run folder's gas grid shape (nx, nz), None in vacuum.
#[pyfunction]
fn run_gas_shape(dir: PathBuf) -> PyResult<Option<(usize, usize)>> {
    let model = vibrobed::io::export::run_model(&dir).map_err(value_error)?;
    Ok(model.gas.map(|g| (g.nx as usize, g.nz as usize)))
}

/// One gas grid file of a run as a dict of (nz, nx) arrays.
#[pyfunction]
fn read_gas<'py>(
    py: Python<'py>,
    path: PathBuf,
    nx: usize,
    nz: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let cells = vibrobed::io::export::read_gas_grid(&path).map_err(value_error)?;
    if cells.len() != nx * nz {
        return Err(PyValueError::new_err(format!(
            "{}: {} cells, the run's grid has {nx} × {nz}",
            path.display(),
            cells.len()
        )));
    }
    gas_arrays(py, nx, nz, |c| cells[c].map(|v| v as f64))
}

/// The scenario of a run folder (from its run.json, else its checkpoint).
#[pyfunction]
fn run_scenario(dir: PathBuf) -> PyResult<PyScenario> {
    let model = vibrobed::io::export::run_model(&dir).map_err(value_error)?;
    Ok(PyScenario {
        inner: model.scenario,
    })
}

/// `vibrobed analyze DIR`: the run's analysis, written to DIR/analysis.json and DIR/analysis/
/// as the CLI writes them, returned as that JSON's text; a missing record raises
/// `ValueError` naming it.
#[pyfunction]
fn analyze(py: Python<'_>, dir: PathBuf) -> PyResult<String> {
    let json = py
        .detach(|| vibrobed::io::analyze::analyze(&dir))
        .map_err(value_error)?;
    serde_json::to_string(&json).map_err(value_error)
}

/// A range as the CLI's `--frequency`/`--gamma` take it ("START:STOP:STEP"), refused with the
/// CLI's message (naming `flag`).
#[pyfunction]
fn parse_range(flag: &str, text: &str) -> PyResult<Vec<f64>> {
    vibrobed::app::sweep::parse_range(flag, text).map_err(value_error)
}

/// Tells `progress(done, total)`, when given (a progress bar's callback), what is done.
pub(crate) fn tell(progress: Option<&Bound<'_, PyAny>>, done: u64, total: u64) -> PyResult<()> {
    match progress {
        Some(f) => f.call1((done, total)).map(|_| ()),
        None => Ok(()),
    }
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    vibrobed::host::gpu::give_loader_a_runtime_dir();
    m.add_class::<PyScenario>()?;
    m.add_class::<simulation::PySimulation>()?;
    m.add_function(wrap_pyfunction!(read_series, m)?)?;
    m.add_function(wrap_pyfunction!(read_snapshot, m)?)?;
    m.add_function(wrap_pyfunction!(read_gas, m)?)?;
    m.add_function(wrap_pyfunction!(run_gas_shape, m)?)?;
    m.add_function(wrap_pyfunction!(snapshot_files, m)?)?;
    m.add_function(wrap_pyfunction!(run_counts, m)?)?;
    m.add_function(wrap_pyfunction!(run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_plan, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::run_member, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_table, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::cache_name, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::report_jobs, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::run_report_job, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::members_at_once, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::stop_runs, m)?)?;
    m.add_function(wrap_pyfunction!(parse_range, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
