//! The runs a report judges: each from its folder (analysed, and a record of it kept beside the
//! report) or from the record an earlier report kept (`<pictures>/runs/<run>.json`).
//!
//! A run is judged only when it is what its name says: the case's scenario as run (that of
//! `<case>`, all but the seed; in vacuum all but the seed, the description and `gas.enabled`,
//! which is false), with the seed K of `.seedK` (the case's own seed for `<case>`), finished,
//! written by this vibrobed, its figures numbers. Every other run is left out by name, with the
//! reason ([`LeftOut`]). A run folder decides for its run: where it did not finish, the record
//! an earlier report kept of it is not used either.
//!
//! A run the health check stopped while it shook (status "failed", reason "health check
//! failed at t = …") is judged with its figures up to the stop, and marked: leaving it out
//! would keep only the runs that survived, the calmest, and break the pairing with its twin.

use super::faults::{not_finished, run_fault, short, Want};
use super::{analyse_case, Measure};
use crate::io::analyze::analysis_staleness;
use crate::io::export::run_model;
use crate::io::output::SeriesTable;
use crate::say;
use anyhow::{Context, Result};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// A run the report leaves out, by its name (its folder's), and why.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct LeftOut {
    pub(super) run: String,
    pub(super) why: String,
}

/// Why `dir` does not hold a run that ran to its end (None: it does; a run stopped at a
/// checkpoint, a run still going, a run.json without a status are left out).
fn unfinished(dir: &Path) -> Option<String> {
    let p = dir.join("run.json");
    if !p.exists() {
        return Some("no run.json (not a run's folder, or a run that never began)".into());
    }
    match read_json(&p) {
        Err(e) => Some(format!("{e:#}")),
        Ok(j) => not_finished(&j),
    }
}

/// Whether `dir` holds a run that ran to its end ([`unfinished`]).
pub(super) fn finished(dir: &Path) -> bool {
    unfinished(dir).is_none()
}

fn read_json(path: &Path) -> Result<Value> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))
}

/// An error about the run in `dir` with the run's folder left out of its paths (the reason is
/// listed under the run's name): "strobe/strobe-000002.csv: line 9: …", short enough to keep
/// the file's name within [`short`]'s cut.
fn within_run(error: &str, dir: &Path) -> String {
    let d = dir.display().to_string();
    error
        .strip_prefix(&format!("analysing the case in {d}: "))
        .unwrap_or(error)
        .replace(&format!("{d}/"), "")
}

/// Where a run of a case is: its folder in the cases folder (finished), else the record a
/// previous report kept of it.
enum Source {
    Folder(PathBuf),
    Kept(PathBuf),
}

/// The record a report keeps of run `run` in `kept`.
fn kept_path(kept: &Path, run: &str) -> PathBuf {
    kept.join(format!("{run}.json"))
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

/// The folders of the cases folder that hold no finished run, each with why.
pub(super) fn unfinished_folders(cases: &Path) -> Vec<LeftOut> {
    let mut v: Vec<LeftOut> = std::fs::read_dir(cases)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .filter_map(|e| {
            Some(LeftOut {
                why: format!("did not finish: {}", unfinished(&e.path())?),
                run: e.file_name().to_string_lossy().to_string(),
            })
        })
        .collect();
    v.sort_by(|a, b| a.run.cmp(&b.run));
    v
}

/// The scenario as run of `case` (its folder's run.json, else the record an earlier report
/// kept of it, whatever its status): what every run of the case is compared with.
pub(super) fn case_scenario(cases: &Path, kept: &Path, case: &str) -> Option<Value> {
    let from_folder = read_json(&cases.join(case).join("run.json")).ok();
    let from_record = || Some(read_json(&kept_path(kept, case)).ok()?["run"].clone());
    let run = from_folder.or_else(from_record)?;
    run["scenario"].is_object().then(|| run["scenario"].clone())
}

/// One run of a case, analysed (or as a previous report kept it), judged.
pub(super) struct Analysed {
    /// Its name (its folder's).
    pub(super) name: String,
    /// The run's folder, where its records are in the cases folder.
    pub(super) dir: Option<PathBuf>,
    pub(super) run: Value,
    /// Its analysis (docs/analysis.md), or the part of it a report keeps.
    pub(super) analysis: Value,
    pub(super) a_omega: f64,
    /// The last series row's chamber counts ("333 n_glass_chamber1, …"), if any.
    pub(super) chambers: Option<String>,
}

/// The runs of one side of a case, in order: `<name>` (the case's seed; `name` is `<case>` or
/// `<case>-vacuum`) and each `<name>.seedK` among `all` in order of K, each with the seed its
/// name states; a `<name>.seed…` whose K is not a number is left out.
fn seed_names(all: &[String], name: &str, left: &mut Vec<LeftOut>) -> Vec<(String, Option<u64>)> {
    let prefix = format!("{name}.seed");
    let mut extra: Vec<(u64, String)> = Vec::new();
    for n in all {
        if let Some(k) = n.strip_prefix(&prefix) {
            match k.parse::<u64>() {
                Ok(k) => extra.push((k, n.clone())),
                _ => left.push(LeftOut {
                    run: n.clone(),
                    why: format!(
                        "not a seed of `{name}`: its name is not `{name}.seedK`, K a whole number"
                    ),
                }),
            }
        }
    }
    extra.sort();
    std::iter::once((name.to_string(), None))
        .chain(extra.into_iter().map(|(k, n)| (n, Some(k))))
        .collect()
}

/// A case's runs with or without air (`name`: `<case>` or `<case>-vacuum`), each from its
/// folder (analysed unless its analysis.json is current, the analysis written into the folder
/// and what the report reads of it kept in `kept`) or from its kept record where the folder is
/// absent. Only the runs [`Want`] describes are returned; every other is pushed onto `left` by
/// name. `seen` receives every run name taken up (judged or left out).
pub(super) fn judged_runs(
    cases: &Path,
    kept: &Path,
    all: &[String],
    name: &str,
    want: &Want,
    left: &mut Vec<LeftOut>,
    seen: &mut Vec<String>,
) -> Result<Vec<Analysed>> {
    let mut out = Vec::new();
    for (run, seed) in seed_names(all, name, left) {
        let dir = cases.join(&run);
        let record = kept_path(kept, &run);
        let mut leave = |why: String| {
            left.push(LeftOut {
                run: run.clone(),
                why,
            })
        };
        let (source, json) = if dir.is_dir() {
            if let Some(why) = unfinished(&dir) {
                seen.push(run.clone());
                let old = if record.is_file() {
                    "; the record an earlier report kept of it is not used in its place"
                } else {
                    ""
                };
                leave(format!("did not finish: {why}{old}"));
                continue;
            }
            match read_json(&dir.join("run.json")) {
                Ok(j) => (Source::Folder(dir), j),
                Err(e) => {
                    seen.push(run.clone());
                    leave(format!("{e:#}"));
                    continue;
                }
            }
        } else if record.is_file() {
            match read_json(&record) {
                Ok(r) if r["run"].is_object() => {
                    let run = r["run"].clone();
                    (Source::Kept(record), run)
                }
                Ok(_) => {
                    seen.push(run.clone());
                    leave(format!(
                        "its kept record {} holds no run.json (\"run\")",
                        record.display()
                    ));
                    continue;
                }
                Err(e) => {
                    seen.push(run.clone());
                    leave(format!("{e:#}"));
                    continue;
                }
            }
        } else {
            continue;
        };
        seen.push(run.clone());
        let whence = match &source {
            Source::Folder(_) => String::new(),
            Source::Kept(p) => format!(" (its record kept by an earlier report, {})", p.display()),
        };
        if let Some(why) = run_fault(&json, seed, want) {
            leave(format!("{why}{whence}"));
            continue;
        }
        let a = match source {
            Source::Folder(dir) => match from_folder(&dir, json, &run, kept)? {
                Ok(a) => a,
                Err(why) => {
                    leave(why);
                    continue;
                }
            },
            Source::Kept(path) => match from_record(&path, json, &run) {
                Ok(a) => a,
                Err(why) => {
                    leave(format!("{why}{whence}"));
                    continue;
                }
            },
        };
        let faults = Measure::faults(&a.analysis);
        if !faults.is_empty() {
            leave(format!(
                "a figure of its analysis is not a number: {}{whence}",
                faults.join("; ")
            ));
            continue;
        }
        out.push(a);
    }
    Ok(out)
}

/// Run `run` from its folder: its analysis.json where current, else analysed anew, and the
/// record of it kept in `kept`. Err inside: why the run is left out.
fn from_folder(
    dir: &Path,
    run_json: Value,
    run: &str,
    kept: &Path,
) -> Result<Result<Analysed, String>> {
    let m = match run_model(dir) {
        Ok(m) => m,
        Err(e) => {
            return Ok(Err(format!(
                "cannot read its model: {}",
                short(&within_run(&format!("{e:#}"), dir))
            )))
        }
    };
    let analysis = match analysis_staleness(dir) {
        None => {
            say!("{}: its analysis.json is current", dir.display());
            read_json(&dir.join("analysis.json")).map_err(|e| format!("{e:#}"))
        }
        Some(why) => {
            say!("analysing {} ({why})", dir.display());
            analyse_case(dir).map_err(|e| within_run(&format!("{e:#}"), dir))
        }
    };
    let a_omega = m.amplitude * m.omega;
    let chambers = chamber_counts(dir);
    let record = serde_json::json!({
        "run": run_json,
        "a_omega_m_per_s": a_omega,
        "figures": analysis.as_ref().map(Measure::kept).ok(),
        "error": analysis.as_ref().err(),
        "chambers_at_end": chambers,
    });
    let path = kept_path(kept, run);
    std::fs::create_dir_all(kept).with_context(|| format!("cannot create {}", kept.display()))?;
    std::fs::write(&path, serde_json::to_string_pretty(&record)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(match analysis {
        Ok(analysis) => Ok(Analysed {
            name: run.to_string(),
            dir: Some(dir.to_path_buf()),
            run: run_json_of(record),
            analysis,
            a_omega,
            chambers,
        }),
        Err(e) => Err(format!("could not be analysed: {}", short(&e))),
    })
}

/// The run.json a kept record holds.
fn run_json_of(mut record: Value) -> Value {
    record["run"].take()
}

/// Run `run` from the record an earlier report kept (`path`). Err: why it is left out.
fn from_record(path: &Path, run_json: Value, run: &str) -> Result<Analysed, String> {
    let j = read_json(path).map_err(|e| format!("{e:#}"))?;
    let figures = j["figures"].clone();
    if !figures.is_object() {
        return Err(match j["error"].as_str() {
            Some(e) => format!("could not be analysed: {}", short(e)),
            None => "its record keeps no figures".into(),
        });
    }
    let a_omega = j["a_omega_m_per_s"]
        .as_f64()
        .filter(|a| a.is_finite() && *a >= 0.0)
        .ok_or_else(|| {
            format!(
                "its record's a_omega_m_per_s is {}, not a number",
                short(&j["a_omega_m_per_s"].to_string())
            )
        })?;
    Ok(Analysed {
        name: run.to_string(),
        dir: None,
        run: run_json,
        analysis: figures,
        a_omega,
        chambers: j["chambers_at_end"].as_str().map(str::to_string),
    })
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
