//! `vibrobed analyze`: the seed's phenomena measured from a run's records (the library of
//! core/src/measure/analysis on the files a run wrote), into `RUN_DIR/analysis.json` and the
//! pictures in `RUN_DIR/analysis/` (docs/analysis.md gives every figure's definition).
//!
//! It reads `series.csv` (Δ(t), flight, chambers), `strobe/` (profiles, intensity,
//! convection, surface: `output.strobe = true`), `snapshots/` (void layers) and their gas
//! grids (with air). A record it needs and cannot find is named in the error; a figure that
//! cannot be formed is null, never NaN.

mod bed;
mod figures;
mod pictures;

use crate::common::model::Model;
use crate::common::stop::{interrupted, Interrupted};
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

/// A figure: a finite number, else null.
pub fn num(x: Option<f64>) -> Value {
    x.filter(|v| v.is_finite()).map_or(Value::Null, Value::from)
}

/// Figures, each a finite number or null.
pub(super) fn nums(v: impl IntoIterator<Item = Option<f64>>) -> Value {
    Value::Array(v.into_iter().map(num).collect())
}

/// Bins of the profiles: this many mean diameters.
pub const PROFILE_BIN_D: f64 = 1.0;

/// A column of the run's series.csv, by name.
pub(super) fn column(rec: &RunRecords, name: &str) -> Result<Vec<f64>> {
    rec.series.column(name).ok_or_else(|| {
        anyhow!("series.csv has no column {name:?} (a series from another vibrobed?)")
    })
}

/// The strobe snapshots a run needs for the analysis.
pub const MIN_STROBES: usize = 3;

/// The analysis's own version, in analysis.json `analysis_version`: raised whenever a figure
/// a verdict reads changes its definition, so that figures of two definitions are never set
/// side by side (the report judges a case from one version; an analysis of an older one is
/// stale). 3: the strobe's transient left out and one snapshot a period, rolls by cycle blocks
/// with the bed's drift and the splash layer taken out, local concentrates of the time-mean
/// field against a particle-by-particle relabelling, the tracer's path, the air's inflow, layer
/// separation's second reading (2 was the same with the concentrates relabelled snapshot by
/// snapshot, and without the last three). An analysis.json without it is of version 1.
pub const ANALYSIS_VERSION: u64 = 3;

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
    let missing = |found: String| {
        anyhow!(
            "{}: {found}; the analysis needs at least {MIN_STROBES} (run with \
             output.strobe = true in the scenario's [output], and at least {MIN_STROBES} base cycles)",
            d.display()
        )
    };
    let list = std::fs::read_dir(&d).map_err(|_| missing("no strobe snapshots".into()))?;
    let mut files: Vec<(u64, PathBuf)> = Vec::new();
    for e in list.filter_map(|e| e.ok()) {
        let p = e.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with("strobe-") && name.ends_with(".csv") {
            files.push((Snapshot::read_step(&p).map_err(anyhow::Error::msg)?, p));
        }
    }
    files.sort();
    // one strobe snapshot a cycle: two of one step are a copy (a damaged folder)
    if let Some(w) = files.windows(2).find(|w| w[0].0 == w[1].0) {
        bail!(
            "{} and {} are both of step {}: one strobe snapshot a base cycle (a copied file?)",
            w[0].1.display(),
            w[1].1.display(),
            w[0].0
        );
    }
    if files.len() < MIN_STROBES {
        let found = match files.len() {
            0 => "no strobe snapshots (strobe-NNNNNN.csv) in it".to_string(),
            1 => "1 strobe snapshot found".to_string(),
            n => format!("{n} strobe snapshots found"),
        };
        return Err(missing(found));
    }
    Ok(files.into_iter().map(|(_, p)| p).collect())
}

/// An [`Interrupted`](crate::common::stop::Interrupted) error once SIGINT or SIGTERM has
/// arrived: the analysis looks between its files and its figures, so it stops within a
/// moment, writing no analysis.json.
pub(crate) fn stop_if_asked() -> Result<()> {
    if interrupted() {
        bail!(Interrupted);
    }
    Ok(())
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
    check_whole(dir, &series, strobes.len(), snaps.len())?;
    let grids = snaps.iter().filter(|s| s.1.is_some()).count();
    let bar = progress(strobes.len() + snaps.len() + grids, "records");
    let read = |p: &Path| -> Result<Frame> {
        stop_if_asked()?;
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
        .map(|g| {
            stop_if_asked()?;
            bar.inc(1);
            read_gas_grid(g)
        })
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

/// A finished run's records are whole: its series reaches the end run.json states (its last
/// row is the run's last step), and its folders hold the strobe snapshots and snapshots
/// run.json counts. A run still writing, stopped or failed is not held to it (its records
/// may run ahead of run.json); a folder without run.json neither.
fn check_whole(dir: &Path, series: &SeriesTable, strobes: usize, snaps: usize) -> Result<()> {
    let Some(run) = std::fs::read_to_string(dir.join("run.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
    else {
        return Ok(());
    };
    if run["status"].as_str() != Some("finished") {
        return Ok(());
    }
    let j = dir.join("run.json");
    if series.rows.is_empty() {
        bail!(
            "{}: no rows, and {} says the run finished: the series is cut short (the file is \
             damaged)",
            dir.join("series.csv").display(),
            j.display()
        );
    }
    if let (Some(end), Some(last)) = (
        run["simulated_seconds"].as_f64(),
        series.column("t").and_then(|t| t.last().copied()),
    ) {
        // rows are written with 8 digits: the last row's t is the end's within that
        if last < end * (1.0 - 1e-6) - 1e-12 {
            bail!(
                "{}: its last row (line {}) is at t = {last:e} s, and {} says the run finished at                  t = {end:e} s: the series is cut short (the file is damaged)",
                dir.join("series.csv").display(),
                series.rows.len() + 1,
                j.display()
            );
        }
    }
    for (key, found, sub) in [
        ("strobes", strobes, "strobe"),
        ("snapshots", snaps, "snapshots"),
    ] {
        match run[key].as_u64() {
            Some(n) if n != found as u64 && !(sub == "snapshots" && found == 0) => bail!(
                "{}: holds {found} {}, and {} counts {n}: files are missing or copied (the \
                 folder is damaged)",
                dir.join(sub).display(),
                if sub == "strobe" {
                    "strobe snapshots"
                } else {
                    "snapshots"
                },
                j.display()
            ),
            _ => {}
        }
    }
    Ok(())
}

/// The analysis of a run's records: the JSON object of `analysis.json`, and the pictures
/// into `pictures` when given (their names go into the JSON, relative to the run).
pub fn analysis(mut rec: RunRecords, pictures: Option<&Path>) -> Result<Value> {
    let mut out = Map::new();
    out.insert("vibrobed_version".into(), env!("CARGO_PKG_VERSION").into());
    out.insert("analysis_version".into(), ANALYSIS_VERSION.into());
    // what was analysed: the records' counts (`analyze` adds the run's steps, t and status),
    // so that an analysis of a shorter run, or of a run still writing, is known for stale
    out.insert(
        "analysed".into(),
        serde_json::json!({
            "series_rows": rec.series.rows.len(),
            "strobe_snapshots": rec.strobe.len(),
            "snapshots": rec.snapshots.len(),
        }),
    );
    // one state of the bed: the start-up transient left out, one snapshot a period of the
    // bed's motion (docs/analysis.md, the strobe)
    let (choice, strobe_json) = bed::strobe_choice(&rec)?;
    out.insert("strobe".into(), strobe_json);
    if choice.applied {
        let mut all = std::mem::take(&mut rec.strobe);
        let keep: std::collections::BTreeSet<usize> = choice.used.iter().copied().collect();
        rec.strobe = all
            .drain(..)
            .enumerate()
            .filter(|(i, _)| keep.contains(i))
            .map(|(_, f)| f)
            .collect();
    }
    let rec = &rec;
    let parts = figures::all(rec)?;
    for (key, value) in parts.fields {
        out.insert(key.into(), value);
    }
    if let Some(dir) = pictures {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let name = |n: &str| format!("analysis/{n}");
        if let Some(d) = &parts.drift {
            pictures::convection(d, dir)?;
            out["convection"]["picture"] = name("convection.png").into();
        }
        if let Some(g) = &parts.gas {
            pictures::gas(rec, g, dir)?;
            out["gas"]["picture"] = name("gas.png").into();
        }
        stop_if_asked()?;
        pictures::surface(rec, &parts.surface_mean, &parts.surface_sd, dir)?;
        out["surface"]["picture"] = name("surface.png").into();
    }
    Ok(Value::Object(out))
}

/// `vibrobed analyze RUN_DIR`: reads the run's records, writes `RUN_DIR/analysis.json` and
/// the pictures in `RUN_DIR/analysis/`. Returns the JSON.
pub fn analyze(dir: &Path) -> Result<Value> {
    // run.json before the records: a run still writing has then written at least what it says
    let run = run_stamp(dir);
    let rec = read_run(dir)?;
    let mut json = analysis(rec, Some(&dir.join("analysis")))?;
    if let Some(a) = json["analysed"].as_object_mut() {
        for (key, value) in run {
            a.insert(key.into(), value);
        }
    }
    // the last moment to stop: past it the analysis is written whole
    stop_if_asked()?;
    let p = dir.join("analysis.json");
    write_atomic(&p, &serde_json::to_string_pretty(&json)?)
        .with_context(|| format!("cannot write {}", p.display()))?;
    Ok(json)
}

/// What of `dir/run.json` an analysis records in its "analysed": the run's steps, simulated
/// seconds and status (null where run.json lacks them, or is not there or not JSON).
fn run_stamp(dir: &Path) -> [(&'static str, Value); 3] {
    let run: Value = std::fs::read_to_string(dir.join("run.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null);
    ["steps", "simulated_seconds", "status"]
        .map(|k| (k, run.get(k).cloned().unwrap_or(Value::Null)))
}

/// The records in `dir` as an analysis counts them: series rows (whole lines after the
/// header; a last line cut short is not a row), strobe snapshots and snapshots (their files).
fn record_counts(dir: &Path) -> [(&'static str, Value); 3] {
    let rows = std::fs::read(dir.join("series.csv")).map_or(0, |b| {
        b.iter().filter(|&&c| c == b'\n').count().saturating_sub(1)
    });
    let files = |sub: &str, prefix: &str| {
        std::fs::read_dir(dir.join(sub)).map_or(0, |list| {
            list.filter_map(|e| e.ok())
                .filter(|e| {
                    let n = e.file_name();
                    let n = n.to_string_lossy();
                    n.starts_with(prefix) && n.ends_with(".csv")
                })
                .count()
        })
    };
    [
        ("series_rows", rows.into()),
        ("strobe_snapshots", files("strobe", "strobe-").into()),
        ("snapshots", files("snapshots", "snapshot-").into()),
    ]
}

/// Why `dir/analysis.json` does not describe the run as it is now (None: it does): it is
/// missing or not JSON, was written by another vibrobed or another analysis version
/// ([`ANALYSIS_VERSION`]), records no "analysed", or its steps,
/// simulated seconds or status differ from run.json's (the run was resumed, or was still
/// writing), or its counts of series rows, strobe snapshots or snapshots from the folder's, or
/// a picture it names is gone.
pub fn analysis_staleness(dir: &Path) -> Option<String> {
    let p = dir.join("analysis.json");
    let Ok(text) = std::fs::read_to_string(&p) else {
        return Some(format!("no {}", p.display()));
    };
    let Ok(a) = serde_json::from_str::<Value>(&text) else {
        return Some(format!("{} is not JSON", p.display()));
    };
    let version = env!("CARGO_PKG_VERSION");
    if a["vibrobed_version"].as_str() != Some(version) {
        return Some(format!(
            "{} was written by vibrobed {}, not {version}",
            p.display(),
            a["vibrobed_version"]
        ));
    }
    let of = a["analysis_version"].as_u64().unwrap_or(1);
    if of != ANALYSIS_VERSION {
        return Some(format!(
            "{} is of analysis version {of}, this vibrobed's is {ANALYSIS_VERSION}",
            p.display()
        ));
    }
    let Some(analysed) = a["analysed"].as_object() else {
        return Some(format!(
            "{} does not record what it analysed (no \"analysed\")",
            p.display()
        ));
    };
    for (key, now) in run_stamp(dir).into_iter().chain(record_counts(dir)) {
        let then = analysed.get(key).unwrap_or(&Value::Null);
        if *then != now {
            return Some(format!(
                "{} analysed {key} = {then}, the run has {now} now",
                p.display()
            ));
        }
    }
    for part in ["convection", "gas", "surface"] {
        if let Some(pic) = a[part]["picture"].as_str() {
            if !dir.join(pic).is_file() {
                return Some(format!("{} names {pic}, which is gone", p.display()));
            }
        }
    }
    None
}

/// Whether `dir/analysis.json` describes the run as it is now ([`analysis_staleness`]): a
/// report, and Python, re-analyse a run whose analysis is not current.
pub fn analysis_is_current(dir: &Path) -> bool {
    analysis_staleness(dir).is_none()
}
