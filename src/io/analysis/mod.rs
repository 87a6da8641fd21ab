//! `vibrobed analyze`: the seed's phenomena measured from a run's records (the library of
//! src/measure/analysis on the files a run wrote), into `RUN_DIR/analysis.json` and the
//! pictures in `RUN_DIR/analysis/` (docs/analysis.md gives every figure's definition).
//!
//! It reads `series.csv` (Δ(t), flight, chambers), `strobe/` (profiles, intensity,
//! convection, surface: `output.strobe = true`), `snapshots/` (void layers) and their gas
//! grids (with air). A record it needs and cannot find is named in the error; a figure that
//! cannot be formed is null, never NaN.

mod figures;
mod pictures;

use crate::base::model::Model;
use crate::io::export::{progress, read_gas_grid, run_model, snapshot_files};
use crate::io::output::{write_atomic, SeriesTable, Snapshot};
use crate::measure::analysis::{Frame, Grain};
use anyhow::{anyhow, bail, Context, Result};
use serde_json::{Map, Value};
use std::path::{Path, PathBuf};

/// A run's records as the analysis reads them.
pub struct RunRecords {
    pub model: Model,
    pub series: SeriesTable,
    /// The strobe snapshots, one a base cycle, in step order.
    pub strobe: Vec<Frame>,
    /// The snapshots, in step order.
    pub snapshots: Vec<Frame>,
    /// The snapshots' gas grids (eps, p, ux, uz per cell), with air.
    pub gas: Vec<Vec<[f32; 4]>>,
}

/// The strobe snapshots a run needs for the analysis.
pub const MIN_STROBES: usize = 3;

/// A snapshot as the analysis reads it: heights above the base.
pub fn frame_of(s: &Snapshot) -> Frame {
    Frame {
        t: s.t,
        grains: s
            .particles
            .iter()
            .map(|p| {
                let c = p.centre();
                Grain {
                    x: c[0],
                    z: c[1] - s.base_z,
                    r: p.radius as f64,
                    species: p.species,
                }
            })
            .collect(),
    }
}

/// The files of `dir/strobe/` in step order.
fn strobe_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let d = dir.join("strobe");
    let missing = || {
        anyhow!(
            "{}: no strobe snapshots; the analysis needs at least {MIN_STROBES} (run with \
             output.strobe = true in the scenario's [output], and at least {MIN_STROBES} base cycles)",
            d.display()
        )
    };
    let list = std::fs::read_dir(&d).map_err(|_| missing())?;
    let mut files: Vec<(u64, PathBuf)> = Vec::new();
    for e in list.filter_map(|e| e.ok()) {
        let p = e.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with("strobe-") && name.ends_with(".csv") {
            files.push((Snapshot::read_step(&p).map_err(anyhow::Error::msg)?, p));
        }
    }
    files.sort();
    if files.len() < MIN_STROBES {
        return Err(missing().context(format!("{} strobe snapshots found", files.len())));
    }
    Ok(files.into_iter().map(|(_, p)| p).collect())
}

/// Reads a run's records ([`RunRecords`]), with a progress bar over the files.
pub fn read_run(dir: &Path) -> Result<RunRecords> {
    let model = run_model(dir)?;
    let series_path = dir.join("series.csv");
    if !series_path.exists() {
        bail!(
            "{}: no series (the analysis needs series.csv: output.series = true)",
            series_path.display()
        );
    }
    let series = SeriesTable::read(dir)?;
    let strobes = strobe_files(dir)?;
    let snaps = if dir.join("snapshots").is_dir() {
        snapshot_files(dir)?
    } else {
        Vec::new()
    };
    if model.gas.is_some() && !snaps.iter().any(|s| s.1.is_some()) {
        bail!(
            "{}: no gas grids (gas-NNNNNN.csv); a run with air writes them beside its snapshots \
             (output.snapshots = true)",
            dir.join("snapshots").display()
        );
    }
    let bar = progress(strobes.len() + snaps.len(), "records");
    let read = |p: &Path| -> Result<Frame> {
        bar.inc(1);
        let s = Snapshot::read_for(p, &model).map_err(anyhow::Error::msg)?;
        Ok(frame_of(&s))
    };
    let strobe = strobes
        .iter()
        .map(|p| read(p))
        .collect::<Result<Vec<_>>>()?;
    let snapshots = snaps
        .iter()
        .map(|(p, _)| read(p))
        .collect::<Result<Vec<_>>>()?;
    let gas = snaps
        .iter()
        .filter_map(|(_, g)| g.as_ref())
        .map(|g| read_gas_grid(g))
        .collect::<Result<Vec<_>>>()?;
    bar.finish_and_clear();
    Ok(RunRecords {
        model,
        series,
        strobe,
        snapshots,
        gas,
    })
}

/// The analysis of a run's records: the JSON object of `analysis.json`, and the pictures
/// into `pictures` when given (their names go into the JSON, relative to the run).
pub fn analysis(rec: &RunRecords, pictures: Option<&Path>) -> Result<Value> {
    let mut out = Map::new();
    out.insert("vibrobed_version".into(), env!("CARGO_PKG_VERSION").into());
    let parts = figures::all(rec)?;
    for (key, value) in parts.fields {
        out.insert(key.into(), value);
    }
    if let Some(dir) = pictures {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let name = |n: &str| format!("analysis/{n}");
        if let Some(d) = &parts.drift {
            pictures::convection(rec, d, dir)?;
            out["convection"]["picture"] = name("convection.png").into();
        }
        if let Some(g) = &parts.gas {
            pictures::gas(rec, g, dir)?;
            out["gas"]["picture"] = name("gas.png").into();
        }
        pictures::surface(rec, &parts.surface_mean, dir)?;
        out["surface"]["picture"] = name("surface.png").into();
    }
    Ok(Value::Object(out))
}

/// `vibrobed analyze RUN_DIR`: reads the run's records, writes `RUN_DIR/analysis.json` and
/// the pictures in `RUN_DIR/analysis/`. Returns the JSON.
pub fn analyze(dir: &Path) -> Result<Value> {
    let rec = read_run(dir)?;
    let json = analysis(&rec, Some(&dir.join("analysis")))?;
    let p = dir.join("analysis.json");
    write_atomic(&p, &serde_json::to_string_pretty(&json)?)
        .with_context(|| format!("cannot write {}", p.display()))?;
    Ok(json)
}
