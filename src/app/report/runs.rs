//! The runs a report judges: each from its folder (analysed, and a record of it kept beside the
//! report) or from the record an earlier report kept (`<pictures>/runs/<run>.json`).

use super::{analyse_case, Measure};
use crate::io::export::run_model;
use crate::io::output::SeriesTable;
use crate::say;
use anyhow::{Context, Result};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Whether `dir` holds a run that ran to its end (a run stopped at a checkpoint is left out).
pub(super) fn finished(dir: &Path) -> bool {
    read_json(&dir.join("run.json"))
        .is_ok_and(|j| j["status"].as_str().is_none_or(|s| s == "finished"))
}

fn read_json(path: &Path) -> Result<Value> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))
}

/// Where a run of a case is: its folder in the cases folder (finished), else the record a
/// previous report kept of it.
pub(super) enum Source {
    Folder(PathBuf),
    Kept(PathBuf),
}

/// The record a report keeps of run `run` in `kept`.
fn kept_path(kept: &Path, run: &str) -> PathBuf {
    kept.join(format!("{run}.json"))
}

/// The run `run` (a folder name): its folder where it finished, else its kept record.
fn source(cases: &Path, kept: &Path, run: &str) -> Option<Source> {
    let dir = cases.join(run);
    if finished(&dir) {
        Some(Source::Folder(dir))
    } else {
        let k = kept_path(kept, run);
        k.is_file().then_some(Source::Kept(k))
    }
}

/// The run names (folder names) of the cases folder's finished runs and of the kept records.
pub(super) fn run_names(cases: &Path, kept: &Path) -> Vec<String> {
    let folders = std::fs::read_dir(cases)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok())
        .filter(|e| finished(&e.path()))
        .map(|e| e.file_name().to_string_lossy().to_string());
    let records = std::fs::read_dir(kept)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let n = e.file_name().to_string_lossy().to_string();
            n.strip_suffix(".json").map(str::to_string)
        });
    let mut names: Vec<String> = folders.chain(records).collect();
    names.sort();
    names.dedup();
    names
}

/// A case's runs: `<name>` (its scenario's seed) and any `<name>.seedK` (the same scenario with
/// seed K), from their folders or their kept records, in order of K.
pub(super) fn seed_runs(cases: &Path, kept: &Path, all: &[String], name: &str) -> Vec<Source> {
    let mut extra: Vec<(u64, &String)> = all
        .iter()
        .filter_map(|n| Some((n.strip_prefix(&format!("{name}.seed"))?.parse().ok()?, n)))
        .collect();
    extra.sort();
    std::iter::once(name)
        .chain(extra.into_iter().map(|(_, n)| n.as_str()))
        .filter_map(|run| source(cases, kept, run))
        .collect()
}

/// One run of a case, analysed (or as a previous report kept it).
pub(super) struct Analysed {
    /// The run's folder, where its records are in the cases folder.
    pub(super) dir: Option<PathBuf>,
    pub(super) run: Value,
    pub(super) analysis: Result<Value, String>,
    pub(super) a_omega: f64,
    /// The last series row's chamber counts ("333 n_glass_chamber1, …"), if any.
    pub(super) chambers: Option<String>,
}

/// A case's runs with or without air, analysed (each analysis also written into its folder,
/// and what the report reads of it kept in `kept`), or read from their kept records.
pub(super) fn analyse_all(runs: &[Source], kept: &Path) -> Result<Vec<Analysed>> {
    runs.iter()
        .map(|src| match src {
            Source::Folder(dir) => {
                say!("analysing {}", dir.display());
                let m = run_model(dir)?;
                let a = Analysed {
                    dir: Some(dir.clone()),
                    run: read_json(&dir.join("run.json"))?,
                    analysis: analyse_case(dir).map_err(|e| format!("{e:#}")),
                    a_omega: m.amplitude * m.omega,
                    chambers: chamber_counts(dir),
                };
                let record = serde_json::json!({
                    "run": a.run,
                    "a_omega_m_per_s": a.a_omega,
                    "figures": a.analysis.as_ref().map(Measure::kept).ok(),
                    "error": a.analysis.as_ref().err(),
                    "chambers_at_end": a.chambers,
                });
                let name = dir.file_name().unwrap().to_string_lossy();
                let path = kept_path(kept, &name);
                std::fs::create_dir_all(kept)?;
                std::fs::write(&path, serde_json::to_string_pretty(&record)? + "\n")
                    .with_context(|| format!("cannot write {}", path.display()))?;
                Ok(a)
            }
            Source::Kept(path) => {
                let j = read_json(path)?;
                let figures = j["figures"].clone();
                Ok(Analysed {
                    dir: None,
                    run: j["run"].clone(),
                    analysis: if figures.is_object() {
                        Ok(figures)
                    } else {
                        Err(j["error"].as_str().unwrap_or("no figures kept").to_string())
                    },
                    a_omega: j["a_omega_m_per_s"]
                        .as_f64()
                        .with_context(|| format!("{}: no a_omega_m_per_s", path.display()))?,
                    chambers: j["chambers_at_end"].as_str().map(str::to_string),
                })
            }
        })
        .collect()
}

/// The last row's chamber counts ("333 n_glass_chamber1, …"), if any.
fn chamber_counts(dir: &Path) -> Option<String> {
    let series = SeriesTable::read(dir).ok()?;
    let last = series.last();
    let cols: Vec<String> = series
        .header
        .iter()
        .enumerate()
        .filter(|(_, h)| h.starts_with("n_"))
        .map(|(k, h)| format!("{} {}", last.get(k).copied().unwrap_or(f64::NAN), &h[2..]))
        .collect();
    (!cols.is_empty()).then(|| cols.join(", "))
}
