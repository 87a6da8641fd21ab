//! `vibrobed render` and `vibrobed export`: pictures, an animation, a plot, and files for
//! ParaView (VTK PolyData and ImageData with `.pvd` collections) and OVITO (LAMMPS dump text),
//! all from the files a run wrote.

use crate::common::gas::GasParams;
use crate::common::layout::Particle;
use crate::common::model::Model;
use crate::common::scenario::{parse_colour, Scenario};
use crate::io::checkpoint;
use crate::io::checkpoint::Checkpoint;
use crate::io::output::{write_atomic_bytes, Snapshot};
use crate::io::render::{GasFrame, Overlay, Scene};
use anyhow::{anyhow, bail, Context, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The model a run was made with, from its `run.json`; a run that failed, or stopped early,
/// is read with a note saying so. A run with no `run.json` (killed, or still running) is read
/// from the scenario in its checkpoint, with a note.
pub fn run_model(dir: &Path) -> Result<Model> {
    static NOTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    let note = |text: String| {
        if !NOTED.swap(true, std::sync::atomic::Ordering::Relaxed) {
            eprintln!("{text}");
        }
    };
    if dir.is_file() {
        let scenario = if dir.extension().is_some_and(|e| e == "toml") {
            format!(
                " (a scenario? `vibrobed run {} --out DIR` makes a run's folder)",
                dir.display()
            )
        } else {
            String::new()
        };
        bail!(
            "{} is a file, not a folder: render, export and analyze take a run's output folder \
             (the --out of `vibrobed run`){scenario}",
            dir.display()
        );
    }
    if !dir.is_dir() {
        bail!(
            "{}: no such folder (give a run's output folder)",
            dir.display()
        );
    }
    let path = dir.join("run.json");
    if !path.exists() {
        let ck = checkpoint::path(dir);
        if ck.exists() {
            let (_, model) = Checkpoint::read(&ck).with_context(|| {
                format!("{} has no run.json, and its checkpoint", dir.display())
            })?;
            note(format!(
                "note: {} has no run.json (the run has not ended, or was killed): reading its snapshots \
                 with the scenario of {}",
                dir.display(),
                ck.display()
            ));
            return Ok(model);
        }
    }
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "cannot read {} (is {} a run folder?)",
            path.display(),
            dir.display()
        )
    })?;
    let json: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))?;
    let scenario: Scenario = serde_json::from_value(json["scenario"].clone())
        .with_context(|| format!("{}: no scenario in it", path.display()))?;
    match json["status"].as_str() {
        Some("failed") => note(format!(
            "note: the run in {} failed after {:.6} s of shaking ({}); reading the outputs it wrote before",
            dir.display(),
            json["simulated_seconds"].as_f64().unwrap_or(0.0),
            json["reason"].as_str().unwrap_or("no reason recorded").lines().next().unwrap_or("")
        )),
        Some("running") => note(format!(
            "note: the run in {} is running, or was killed (its run.json says \"running\"); reading \
             the outputs it wrote so far",
            dir.display()
        )),
        Some(s @ ("stopped" | "interrupted")) => note(format!(
            "note: the run in {} was {s} at t = {:.6} s; reading the outputs it wrote so far",
            dir.display(),
            json["simulated_seconds"].as_f64().unwrap_or(0.0)
        )),
        _ => {}
    }
    let mut model = Model::new(&scenario);
    if let Some(m) = json.get("earlier_motions") {
        model.earlier = serde_json::from_value(m.clone())
            .with_context(|| format!("{}: earlier_motions does not parse", path.display()))?;
    }
    Ok(model)
}

/// The refusal of `command` (render, export) for a run that wrote no snapshots: what it reads.
pub(crate) fn no_snapshots(dir: &Path, model: &Model, command: &str) -> String {
    let why = if model.scenario.output.snapshots {
        "the run wrote none yet"
    } else {
        "its scenario has output.snapshots = false"
    };
    format!(
        "no snapshots in {} ({why}): {command} reads a run's snapshots, so there is nothing to \
         {command}; run with output.snapshots = true",
        dir.join("snapshots").display()
    )
}

/// The run's snapshot files in the order of their steps (not of their names: past snapshot
/// 999 999 the numbers take a seventh digit), with their gas grids where they exist.
pub fn snapshot_files(dir: &Path) -> Result<Vec<(PathBuf, Option<PathBuf>)>> {
    let snaps = dir.join("snapshots");
    let files: Vec<PathBuf> = std::fs::read_dir(&snaps)
        .with_context(|| format!("cannot list {}", snaps.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("snapshot-") && n.ends_with(".csv"))
        })
        .collect();
    let mut stepped = files
        .into_iter()
        .map(|p| Ok((Snapshot::read_step(&p).map_err(anyhow::Error::msg)?, p)))
        .collect::<Result<Vec<(u64, PathBuf)>>>()?;
    stepped.sort();
    Ok(stepped
        .into_iter()
        .map(|(_, p)| {
            let gas = p.with_file_name(
                p.file_name()
                    .unwrap()
                    .to_string_lossy()
                    .replace("snapshot-", "gas-"),
            );
            let gas = gas.exists().then_some(gas);
            (p, gas)
        })
        .collect())
}

/// Per cell (eps, p, ux, uz) from a `gas-NNNNNN.csv`. The file must be whole, or the error
/// names it and its line: its two header lines, a line end after its last row (a file cut
/// inside a row is refused), the cells in the writer's order (i across, then j up: row k is
/// cell (k mod nx, k div nx), nx the cells of row j = 0) and whole rows of cells (the last
/// cell is at i = nx − 1). A file cut between two rows of cells passes these; [`read_gas_grid_for`]
/// checks the count against the run's grid.
pub fn read_gas_grid(path: &Path) -> Result<Vec<[f32; 4]>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let cut = |what: &str| {
        anyhow!(
            "{}: {what}: the gas grid is cut short or damaged (a run killed while it wrote it?)",
            path.display()
        )
    };
    let mut lines = text.lines();
    if !lines
        .next()
        .is_some_and(|l| l.starts_with("# vibrobed gas grid"))
    {
        return Err(cut("line 1 is not `# vibrobed gas grid …`"));
    }
    if !lines.next().is_some_and(|l| l.starts_with("i,j,")) {
        return Err(cut("line 2 is not the header `i,j,x,z,eps,p,ux,uz,beta_s`"));
    }
    if !text.ends_with('\n') {
        return Err(cut(&format!(
            "line {}: the last row has no line end",
            text.lines().count()
        )));
    }
    let mut out = Vec::new();
    let mut nx: Option<usize> = None;
    let mut last = (0, 0);
    for (k, line) in lines.enumerate() {
        let n = k + 3;
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 9 {
            bail!(
                "{}: line {n}: {} fields, expected 9 (i,j,x,z,eps,p,ux,uz,beta_s)",
                path.display(),
                f.len()
            );
        }
        let index = |i: usize| {
            f[i].parse::<usize>()
                .with_context(|| format!("{}: line {n}: bad cell index {:?}", path.display(), f[i]))
        };
        let (i, j) = (index(0)?, index(1)?);
        if j > 0 && nx.is_none() {
            nx = Some(k);
        }
        let want = match nx {
            Some(w) if w > 0 => (k % w, k / w),
            _ => (k, 0),
        };
        if (i, j) != want {
            return Err(cut(&format!(
                "line {n}: cell ({i}, {j}) where ({}, {}) comes next",
                want.0, want.1
            )));
        }
        let num = |i: usize| {
            f[i].parse::<f32>()
                .with_context(|| format!("{}: line {n}: bad number {:?}", path.display(), f[i]))
        };
        out.push([num(4)?, num(5)?, num(6)?, num(7)?]);
        last = (i, n);
    }
    if out.is_empty() {
        return Err(cut("no cells"));
    }
    if let Some(w) = nx {
        if last.0 + 1 != w {
            return Err(cut(&format!(
                "line {}: the last row of cells ends at i = {}, of {w} cells a row",
                last.1, last.0
            )));
        }
    }
    Ok(out)
}

/// [`read_gas_grid`] of a run whose gas grid is `g`: the file must hold its nx × nz cells.
pub fn read_gas_grid_for(path: &Path, g: &GasParams) -> Result<Vec<[f32; 4]>> {
    let cells = read_gas_grid(path)?;
    let want = g.nx as usize * g.nz as usize;
    if cells.len() != want {
        bail!(
            "{}: {} cells, where the run's gas grid has {} × {} = {want}: the gas grid is cut \
             short or damaged (a run killed while it wrote it?)",
            path.display(),
            cells.len(),
            g.nx,
            g.nz
        );
    }
    Ok(cells)
}

pub mod averages;
/// A progress bar over `n` items of work (`what`, e.g. "frames") on standard error; drawn only
/// where standard error is a terminal.
pub(crate) fn progress(n: usize, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(n as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {what} | ETA {{eta}}"
        ))
        .expect("a valid template"),
    );
    bar
}

mod files;
mod pictures;
pub mod plots;

pub use files::{export, lammps_frame, pvd, read_lammps, vti, vtp};
pub use pictures::{
    frame_scale, plot_series, render, render_averages, scene, RenderOptions, MIN_PARTICLE_PX,
};
