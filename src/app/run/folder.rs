//! The run's folder: what a run writes there, whether a folder holds a run, a fresh folder
//! when none is given.

use crate::io::checkpoint;
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// The files and folders a run writes into its folder (what `--overwrite` clears): the run's
/// own (run.json, the checkpoint, series.csv, snapshots/ with the gas grids, strobe/), and what
/// `render` (frames/, animation.gif and .mp4, series.png and .svg, averaged/), `export` (vtk/,
/// dump.lammpstrj) and `analyze` (analysis.json, analysis/) write beside them.
pub const OUTPUTS: [&str; 15] = [
    "run.json",
    checkpoint::FILE,
    "series.csv",
    "snapshots",
    "strobe",
    "frames",
    "animation.gif",
    "animation.mp4",
    "series.png",
    "series.svg",
    "averaged",
    "vtk",
    "dump.lammpstrj",
    "analysis.json",
    "analysis",
];

/// What of a run a folder holds, in words; None when it holds none of a run's outputs.
pub fn holds_run(dir: &Path) -> Option<String> {
    let mut what = Vec::new();
    if let Ok(text) = std::fs::read_to_string(dir.join("run.json")) {
        let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
        what.push(format!(
            "run.json ({}, {:.4} s simulated)",
            v["status"].as_str().unwrap_or("unreadable"),
            v["simulated_seconds"].as_f64().unwrap_or(0.0)
        ));
    }
    if dir.join(checkpoint::FILE).exists() {
        what.push(checkpoint::FILE.to_string());
    }
    if dir.join("series.csv").exists() {
        what.push("series.csv".into());
    }
    let snaps = std::fs::read_dir(dir.join("snapshots")).map_or(0, |d| d.count());
    if snaps > 0 {
        what.push(format!("{snaps} files in snapshots/"));
    }
    (!what.is_empty()).then(|| what.join(", "))
}

/// Makes `dir` ready for a fresh run: refuses a folder that holds a run unless `overwrite`,
/// which removes the old run's outputs first (and nothing else).
pub fn prepare_out(dir: &Path, overwrite: bool) -> Result<()> {
    if let Some(what) = holds_run(dir) {
        if !overwrite {
            bail!(
                "{} holds a run ({what}): give --overwrite to replace it, `{} resume {}` to go on \
                 with it, or another --out",
                dir.display(),
                super::command_form(),
                dir.display()
            );
        }
        for name in OUTPUTS {
            let p = dir.join(name);
            let r = if p.is_dir() {
                std::fs::remove_dir_all(&p)
            } else if p.exists() {
                std::fs::remove_file(&p)
            } else {
                Ok(())
            };
            r.with_context(|| format!("--overwrite: cannot remove {}", p.display()))?;
        }
    }
    std::fs::create_dir_all(dir.join("snapshots"))
        .with_context(|| format!("cannot create output folder {}", dir.display()))
}

/// The folder of a run given no --out: `runs/STEM-N` for the first free N, with the link
/// `runs/latest` pointing at it (where the platform has links and `runs/latest` is not a
/// folder of its own). Returns the folder and a note when `latest` could not be made.
pub fn fresh_out(runs: &Path, scenario: &Path) -> Result<(PathBuf, Option<String>)> {
    let stem = scenario
        .file_stem()
        .map_or("run".into(), |s| s.to_string_lossy().to_string());
    std::fs::create_dir_all(runs).with_context(|| format!("cannot create {}", runs.display()))?;
    let mut k = 1;
    let dir = loop {
        let d = runs.join(format!("{stem}-{k}"));
        if !d.exists() {
            break d;
        }
        k += 1;
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let latest = runs.join("latest");
    let name = dir.file_name().expect("a named folder").to_owned();
    let is_link = latest
        .symlink_metadata()
        .is_ok_and(|m| m.file_type().is_symlink());
    let note = if latest.exists() && !is_link {
        Some(format!(
            "{} is a folder, not a link, so it was left as it is",
            latest.display()
        ))
    } else {
        #[cfg(unix)]
        {
            let tmp = runs.join(".latest.tmp");
            let _ = std::fs::remove_file(&tmp);
            std::os::unix::fs::symlink(&name, &tmp)
                .and_then(|()| std::fs::rename(&tmp, &latest))
                .err()
                .map(|e| {
                    format!(
                        "cannot point {} at {}: {e}",
                        latest.display(),
                        dir.display()
                    )
                })
        }
        #[cfg(not(unix))]
        {
            let _ = name;
            None
        }
    };
    Ok((dir, note))
}
