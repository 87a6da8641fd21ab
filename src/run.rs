//! `vibrobed run`: fill, settle, shake, and write the outputs; `vibrobed resume`: go on
//! from a run's checkpoint.
//!
//! Every output is written atomically (snapshots, gas grids, `run.json`, the checkpoint) or
//! appended a whole record at a time (`series.csv`), so a run killed at any moment leaves
//! readable files up to its last record. A checkpoint is written every `--checkpoint-every`
//! simulated seconds, at `--stop-at`, and when SIGINT or SIGTERM arrives ([`INTERRUPT`]); a
//! resumed run cuts `series.csv` back to the checkpoint and continues bit for bit as the
//! uninterrupted run would have (same backend, same adapter).

use crate::checkpoint::{self, Checkpoint, RunPoint};
use crate::diagnostics::series_row;
use crate::fill::fill;
use crate::model::Model;
use crate::output::{snapshot_path, write_atomic, SeriesWriter, Snapshot};
use crate::scenario::Scenario;
use crate::sim::Simulation;
use anyhow::{anyhow, bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Set by the SIGINT/SIGTERM handler (`vibrobed run` installs it): the run writes a
/// checkpoint at its next record and stops.
pub static INTERRUPT: AtomicBool = AtomicBool::new(false);

/// What an interrupted command has kept so far, in words (the second signal prints it).
pub static KEPT: std::sync::Mutex<String> = std::sync::Mutex::new(String::new());

/// Says what the command has kept so far (for [`KEPT`]).
pub fn kept(what: impl Into<String>) {
    if let Ok(mut k) = KEPT.lock() {
        *k = what.into();
    }
}

/// [`KEPT`] as a message says it (without waiting: the signal handler asks while the
/// command may hold it).
pub fn kept_text() -> String {
    match KEPT.try_lock() {
        Ok(k) if !k.is_empty() => k.clone(),
        _ => "nothing written yet".into(),
    }
}

/// Whether SIGINT or SIGTERM has arrived.
pub fn interrupted() -> bool {
    INTERRUPT.load(Ordering::Relaxed)
}

/// The error of work stopped by a signal (a sweep's unfinished members).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interrupted;

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "interrupted by a signal")
    }
}

impl std::error::Error for Interrupted {}

/// Whether an error is (or was caused by) [`Interrupted`].
pub fn is_interrupted(e: &anyhow::Error) -> bool {
    e.chain().any(|c| c.is::<Interrupted>())
}

/// Steps between two looks at [`INTERRUPT`] for a bed of `n` particles: about 10⁶
/// particle-steps (0.05 s of wall time at the CPU's 2·10⁷ particle-steps/s), 1 to 4096.
pub fn piece(n: u64) -> u64 {
    (1_000_000 / n.max(1)).clamp(1, 4096)
}

/// The files and folders a run writes into its folder (what `--overwrite` clears).
pub const OUTPUTS: [&str; 11] = [
    "run.json",
    checkpoint::FILE,
    "series.csv",
    "series.png",
    "snapshots",
    "frames",
    "averaged",
    "vtk",
    "animation.gif",
    "animation.mp4",
    "dump.lammpstrj",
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
                "{} holds a run ({what}): give --overwrite to replace it, `vibrobed resume {}` to go on \
                 with it, or another --out",
                dir.display(),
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

#[derive(Debug, Clone)]
pub struct RunOptions {
    pub out: PathBuf,
    /// Overrides `time.duration`, s.
    pub duration: Option<f64>,
    pub progress: bool,
    pub backend: crate::backend::Backend,
    /// Part of the GPU adapter's name (else `WGPU_ADAPTER_NAME`, else the default adapter).
    pub adapter: Option<String>,
    /// Simulated seconds between checkpoints; None: only at a stop or an interrupt.
    pub checkpoint_every: Option<f64>,
    /// Stop at this simulated time as if interrupted (a checkpoint is written), s.
    pub stop_at: Option<f64>,
    /// Replace a run already in `out` (else a folder holding a run is refused).
    pub overwrite: bool,
}

impl RunOptions {
    /// Options for a run into `out` with every default (the scenario's backend choice
    /// `auto`, no progress bar, no checkpoints).
    pub fn new(out: impl Into<PathBuf>) -> RunOptions {
        RunOptions {
            out: out.into(),
            duration: None,
            progress: false,
            backend: crate::backend::Backend::Auto,
            adapter: None,
            checkpoint_every: None,
            stop_at: None,
            overwrite: false,
        }
    }
}

/// Why a run ended before its duration.
#[derive(Debug, Clone, PartialEq)]
pub enum Stop {
    /// `--stop-at` was reached.
    StopAt,
    /// SIGINT or SIGTERM.
    Signal,
}

/// What a finished run reports.
#[derive(Debug, Clone)]
pub struct RunSummary {
    pub particles: u64,
    /// Steps since the end of settling.
    pub steps: u64,
    pub settle_time: f64,
    /// The bed as it started shaking.
    pub settled: crate::diagnostics::Settled,
    pub wall_seconds: f64,
    pub particle_steps_per_second: f64,
    /// The device the run used, in words.
    pub device: String,
    /// Set when the run stopped early, at `stopped_at` s, with its checkpoint written.
    pub stopped: Option<Stop>,
    pub stopped_at: f64,
    /// Set when it stopped while settling: the settling time so far, s.
    pub stopped_settling: Option<f64>,
}

/// A command-line time, when given, must be a positive number of simulated seconds.
pub fn positive_seconds(flag: &str, v: Option<f64>) -> Result<()> {
    match v {
        Some(x) if !(x.is_finite() && x > 0.0) => {
            bail!("{flag} = {x}: must be a positive number of simulated seconds")
        }
        _ => Ok(()),
    }
}

/// Applies command-line overrides and validates.
pub fn prepare(path: &Path, duration: Option<f64>) -> Result<Model> {
    let mut scenario = Scenario::from_toml(
        &std::fs::read_to_string(path)
            .with_context(|| format!("cannot read scenario {}", path.display()))?,
    )?;
    positive_seconds("--duration", duration)?;
    if let Some(d) = duration {
        scenario.time.duration = d;
    }
    scenario.validate()?;
    Ok(Model::new(&scenario))
}

/// A fresh run: fill, settle, shake.
pub fn run(model: Model, opts: &RunOptions) -> Result<RunSummary> {
    let dir = &opts.out;
    prepare_out(dir, opts.overwrite)?;
    kept(format!(
        "nothing yet in {} (the run was filling its container)",
        dir.display()
    ));
    let particles = match fill(&model) {
        Err(_) | Ok(_) if interrupted() => bail!(Interrupted),
        r => r?,
    };
    let engine = crate::backend::engine(&model, particles, opts.backend, opts.adapter.as_deref())?;
    let mut sim = Simulation::new(model, engine);
    let settling = crate::sim::Settling::new(&sim.model, &sim.engine.particles());
    let place = Place {
        n_snap: 0,
        settle_time: 0.0,
        settled: Default::default(),
        wall_before: 0.0,
        last_checkpoint: None,
        checkpoint_every: opts.checkpoint_every,
        settling,
        shake_wall: 0.0,
    };
    drive(sim, None, place, false, opts)
}

/// The scenario keys `resume --set` may change: none that changes the bed (species,
/// particles, container, fill, seed, tracer) or the gas grid.
const SETTABLE: [&str; 6] = [
    "contact.",
    "vibration.",
    "settle.",
    "output.",
    "time.",
    "gas.",
];
const FIXED_GAS: [&str; 4] = [
    "gas.enabled",
    "gas.cell_size",
    "gas.slab_thickness",
    "gas.inflow",
];

/// `scenario` with each `KEY=VALUE` of `sets` applied (VALUE in TOML: 0.4, true, "text").
pub fn apply_sets(scenario: &Scenario, sets: &[String]) -> Result<Scenario> {
    let mut doc: toml::Value =
        toml::from_str(&scenario.to_toml()).context("the scenario as TOML")?;
    for set in sets {
        let (key, value) = set
            .split_once('=')
            .ok_or_else(|| anyhow!("--set {set:?}: give KEY=VALUE, e.g. gas.sweeps=400"))?;
        let key = key.trim();
        if !SETTABLE.iter().any(|p| key.starts_with(p)) || FIXED_GAS.contains(&key) {
            bail!(
                "--set {key}: a resumed run keeps its bed and gas grid; the keys it may change start with {} \
                 (not {}); to change anything else, edit the scenario and run again",
                SETTABLE.join(", "),
                FIXED_GAS.join(", ")
            );
        }
        let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {}", value.trim()))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .ok_or_else(|| anyhow!("--set {key}: {value:?} is not a TOML value (a number, true/false, or \"text\")"))?;
        let mut at = &mut doc;
        let parts: Vec<&str> = key.split('.').collect();
        for part in &parts[..parts.len() - 1] {
            at = at
                .as_table_mut()
                .and_then(|t| t.get_mut(*part))
                .ok_or_else(|| anyhow!("--set {key}: the scenario has no table {part:?}"))?;
        }
        let table = at
            .as_table_mut()
            .ok_or_else(|| anyhow!("--set {key}: not a field of a table"))?;
        table.insert(parts[parts.len() - 1].to_string(), value);
    }
    let text = toml::to_string(&doc).context("the changed scenario as TOML")?;
    let s = Scenario::from_toml(&text).map_err(|e| anyhow!("--set: {e}"))?;
    s.validate().map_err(|e| anyhow!("--set: {e}"))?;
    Ok(s)
}

/// [`resume`] with the scenario changed by `sets` ([`apply_sets`]); the time step must stay.
pub fn resume_with(dir: &Path, opts: &RunOptions, sets: &[String]) -> Result<RunSummary> {
    if sets.is_empty() {
        return resume(dir, opts);
    }
    let path = checkpoint::path(dir);
    if !path.exists() {
        return resume(dir, opts); // says what is missing
    }
    let (ck, model) = Checkpoint::read(&path)?;
    let changed = apply_sets(&ck.run.scenario, sets)?;
    let new = Model::new(&changed);
    if new.delta_t != model.delta_t {
        bail!(
            "--set: the change makes Δt {:.6e} s instead of {:.6e} s, and a run keeps its step (its \
             times are step × Δt); give time.delta_t = {:e} with it, or edit the scenario and run again",
            new.delta_t,
            model.delta_t,
            model.delta_t
        );
    }
    let mut ck = ck;
    ck.run.scenario = changed;
    ck.write(&path)
        .with_context(|| format!("cannot write checkpoint {}", path.display()))?;
    eprintln!(
        "note: {} changed in the checkpoint's scenario",
        sets.join(", ")
    );
    resume(dir, opts)
}

/// `vibrobed resume`: goes on from `RUN_DIR/checkpoint.bin`. `opts.duration` may lengthen the
/// run; `opts.backend` auto takes the checkpoint's backend; `opts.checkpoint_every` None keeps
/// the checkpoint's cadence.
pub fn resume(dir: &Path, opts: &RunOptions) -> Result<RunSummary> {
    let path = checkpoint::path(dir);
    if !dir.is_dir() {
        bail!(
            "{}: no such folder (give the --out folder of a run)",
            dir.display()
        );
    }
    if !path.exists() {
        bail!(
            "{} has no checkpoint ({}): run with --checkpoint-every, or stop a run with Ctrl-C, to have one",
            dir.display(),
            checkpoint::FILE
        );
    }
    let (ck, mut model) = Checkpoint::read(&path)?;
    let run = ck.run.clone();
    positive_seconds("--duration", opts.duration)?;
    if let Some(d) = opts.duration {
        if d < run.t {
            bail!(
                "--duration = {d}: the checkpoint is already at t = {} s; give a longer duration",
                run.t
            );
        }
        model.scenario.time.duration = d;
    }
    let backend = match opts.backend {
        crate::backend::Backend::Auto => run.backend.parse().map_err(|e: String| anyhow!(e))?,
        b => b,
    };
    let engine = crate::backend::engine(
        &model,
        ck.state.particles.clone(),
        backend,
        opts.adapter.as_deref(),
    )?;
    let mut sim = Simulation::new(model, engine);
    sim.engine.restore(&ck.state);
    sim.step = run.step;
    let same = sim.engine.backend() == run.backend
        && (run.backend == "cpu" || sim.engine.device() == run.device);
    if !same {
        eprintln!(
            "note: the checkpoint was written on {} ({}); going on on {} ({}), so the run will not be \
             bit-identical to an uninterrupted one",
            run.backend,
            run.device,
            sim.engine.backend(),
            sim.engine.device()
        );
    }
    // a run stopped while settling has no series yet
    let series = if sim.model.scenario.output.series && run.settling.is_none() {
        let p = dir.join("series.csv");
        Some(SeriesWriter::append(&p, run.series_bytes).with_context(|| {
            format!(
                "cannot go on with {} (the checkpoint's series, {} bytes long)",
                p.display(),
                run.series_bytes
            )
        })?)
    } else {
        None
    };
    let snaps = dir.join("snapshots");
    std::fs::create_dir_all(&snaps)
        .with_context(|| format!("cannot create {}", snaps.display()))?;
    let place = Place {
        n_snap: run.snapshots,
        settle_time: run.settle_time,
        settled: run.settled,
        wall_before: run.wall_seconds,
        last_checkpoint: Some(run.t),
        checkpoint_every: opts.checkpoint_every.or(run.checkpoint_every),
        settling: run.settling.clone(),
        shake_wall: 0.0,
    };
    let mut opts = opts.clone();
    opts.out = dir.to_path_buf();
    drive(sim, series, place, true, &opts)
}

/// Where a run stands, besides the engine.
struct Place {
    n_snap: usize,
    settle_time: f64,
    settled: crate::diagnostics::Settled,
    /// Wall time of earlier segments (before a resume), s.
    wall_before: f64,
    /// Time of the last checkpoint written, s.
    last_checkpoint: Option<f64>,
    checkpoint_every: Option<f64>,
    /// Where settling stands while the bed settles; None once it shakes.
    settling: Option<crate::sim::Settling>,
    /// Wall time of this segment's shaking, s.
    shake_wall: f64,
}

/// The run's error with where its last good checkpoint is.
fn with_checkpoint(e: impl std::fmt::Display, dir: &Path, last: Option<f64>) -> anyhow::Error {
    match last {
        Some(t) => anyhow!(
            "{e}\nthe last good checkpoint, at t = {t:.6} s, is kept in {}; resuming it as it is would meet \
             the same fault: change the parameter the message names with `vibrobed resume {} --set KEY=VALUE` \
             (e.g. --set time.c=0.05), or edit the scenario and run again",
            checkpoint::path(dir).display(),
            dir.display()
        ),
        None => anyhow!(
            "{e}\nno checkpoint was written (see --checkpoint-every): edit the scenario and run again"
        ),
    }
}

/// The run from where `place` stands: the rest of the settling (when the bed still settles),
/// then the shaking, record by record. A run that fails writes `run.json` with status
/// "failed" and the reason before the error goes up.
fn drive(
    mut sim: Simulation,
    mut series: Option<SeriesWriter>,
    mut place: Place,
    resumed: bool,
    opts: &RunOptions,
) -> Result<RunSummary> {
    let start = Instant::now();
    let start_step = sim.step;
    let n = sim.model.params.n_particles as u64;
    let outcome = go(&mut sim, &mut series, &mut place, resumed, opts, start);
    let segment = start.elapsed().as_secs_f64();
    let summary = RunSummary {
        particles: n,
        steps: sim.step,
        settle_time: place.settle_time,
        settled: place.settled,
        wall_seconds: place.wall_before + segment,
        particle_steps_per_second: (n * (sim.step - start_step)) as f64
            / place.shake_wall.max(1e-9),
        device: sim.engine.device(),
        stopped_at: sim.time(),
        stopped: outcome.as_ref().ok().cloned().flatten(),
        stopped_settling: place.settling.as_ref().map(|s| s.time),
    };
    match outcome {
        Ok(_) => {
            write_run_json(&mut sim, &opts.out, &summary, place.n_snap, None)?;
            Ok(summary)
        }
        Err(e) => {
            let reason = format!("{e:#}");
            if let Err(w) =
                write_run_json(&mut sim, &opts.out, &summary, place.n_snap, Some(&reason))
            {
                return Err(e.context(format!("(and run.json could not be written: {w:#})")));
            }
            Err(e)
        }
    }
}

/// The settling and the shaking of [`drive`]: advance from record to record, writing series
/// rows, snapshots and checkpoints, checking the state's health at each row. `resumed`: the
/// records of the current step are already on disk. Returns why the run stopped early.
fn go(
    sim: &mut Simulation,
    series: &mut Option<SeriesWriter>,
    place: &mut Place,
    resumed: bool,
    opts: &RunOptions,
    start: Instant,
) -> Result<Option<Stop>> {
    let dir = opts.out.clone();
    let snap_dir = dir.join("snapshots");
    let s = sim.model.scenario.clone();
    let dt = sim.model.delta_t;
    let piece = piece(sim.model.params.n_particles as u64);
    let total = (s.time.duration / dt).ceil() as u64;
    let series_every = ((s.output.series_interval / dt).round() as u64).max(1);
    let snap_every = ((s.output.snapshot_interval / dt).round() as u64).max(1);
    let ck_every = place
        .checkpoint_every
        .map(|c| ((c / dt).round() as u64).max(1));
    let stop_step = opts.stop_at.map(|t| ((t / dt).round() as u64).max(1));
    if let Some(k) = stop_step {
        if k <= sim.step {
            bail!(
                "--stop-at = {}: the run is already at t = {} s",
                opts.stop_at.unwrap_or(0.0),
                sim.time()
            );
        }
    }
    let mut records_done = resumed;

    if let Some(mut settling) = place.settling.take() {
        let spinner = if opts.progress {
            ProgressBar::new_spinner()
        } else {
            ProgressBar::hidden()
        };
        spinner.set_message("settling under gravity");
        spinner.enable_steady_tick(std::time::Duration::from_millis(200));
        if place.last_checkpoint.is_none() {
            kept(format!(
                "nothing yet in {} (the bed was settling)",
                dir.display()
            ));
        }
        let r = sim.settle_from(&mut settling, piece, &interrupted);
        spinner.finish_and_clear();
        match r {
            Err(e) => return Err(with_checkpoint(e, &dir, place.last_checkpoint)),
            Ok(None) => {
                place.settling = Some(settling);
                write_checkpoint(sim, series, place, &dir, 0.0)?;
                return Ok(Some(Stop::Signal));
            }
            Ok(Some(t)) => {
                // a checkpoint written while settling is no place to go on from once shaking
                place.last_checkpoint = None;
                place.settle_time = t;
                place.settled = crate::diagnostics::Settled::of(
                    &sim.model,
                    &sim.engine.particles(),
                    sim.model.base(0.0).0,
                );
            }
        }
        if s.output.series {
            let p = dir.join("series.csv");
            *series = Some(
                SeriesWriter::create(&p, &sim.model)
                    .with_context(|| format!("cannot write {}", p.display()))?,
            );
        }
        records_done = false;
    }

    let bar = if opts.progress {
        ProgressBar::new(total)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {percent:>3}% {msg} | ETA {eta}")
            .expect("a valid template"),
    );
    bar.set_position(sim.step);
    let start_step = sim.step;
    let shaking_start = Instant::now();
    let stopped = loop {
        let step = sim.step;
        let due = |every: u64| step.is_multiple_of(every) || step == total;
        let ck_due = ck_every.is_some_and(|k| step > 0 && step.is_multiple_of(k) && step < total);
        if !records_done && (due(series_every) || (s.output.snapshots && due(snap_every)) || ck_due)
        {
            write_records(
                sim,
                series,
                place,
                &dir,
                &snap_dir,
                [
                    due(series_every),
                    s.output.snapshots && due(snap_every),
                    ck_due,
                ],
                start.elapsed().as_secs_f64(),
            )?;
        }
        records_done = false;
        if step >= total {
            break None;
        }
        let stop = if interrupted() {
            Some(Stop::Signal)
        } else if stop_step == Some(step) {
            Some(Stop::StopAt)
        } else {
            None
        };
        if let Some(why) = stop {
            if place.last_checkpoint != Some(sim.time()) {
                let particles = sim.engine.particles();
                let gas = sim.engine.gas();
                health(sim, &particles, gas.as_ref(), &dir, place.last_checkpoint)?;
                write_checkpoint(sim, series, place, &dir, start.elapsed().as_secs_f64())?;
            }
            break Some(why);
        }
        let mut next = ((step / series_every + 1) * series_every)
            .min((step / snap_every + 1) * snap_every)
            .min(total)
            .min(step + piece);
        if let Some(k) = ck_every {
            next = next.min((step / k + 1) * k);
        }
        if let Some(k) = stop_step.filter(|&k| k > step) {
            next = next.min(k);
        }
        sim.advance(next - step)
            .map_err(|e| with_checkpoint(e, &dir, place.last_checkpoint))?;
        bar.set_position(sim.step);
        let rate = (sim.step - start_step) as f64 / shaking_start.elapsed().as_secs_f64().max(1e-9);
        bar.set_message(format!(
            "t = {:.4} s of {:.4} s | {:.0} steps/s",
            sim.time(),
            s.time.duration,
            rate
        ));
    };
    bar.finish_and_clear();
    place.shake_wall = shaking_start.elapsed().as_secs_f64();
    Ok(stopped)
}

/// Runs the health checks on the state just read back; a fault stops the run.
fn health(
    sim: &Simulation,
    particles: &[crate::layout::Particle],
    gas: Option<&(Vec<crate::gas::GasCell>, f32)>,
    dir: &Path,
    last: Option<f64>,
) -> Result<()> {
    let fault = crate::health::check_simulation(sim, particles, gas);
    match fault {
        None => Ok(()),
        Some(f) => Err(with_checkpoint(
            format!(
                "health check failed at t = {:.6} s (step {}): {f}; the run stops",
                sim.time(),
                sim.step
            ),
            dir,
            last,
        )),
    }
}

/// The records due at this step: a series row, a snapshot (and its gas grid), a checkpoint.
fn write_records(
    sim: &mut Simulation,
    series: &mut Option<SeriesWriter>,
    place: &mut Place,
    dir: &Path,
    snap_dir: &Path,
    [row, snap, ck]: [bool; 3],
    segment_wall: f64,
) -> Result<()> {
    let step = sim.step;
    let t = sim.time();
    let base_z = sim.frame_at(step).base_z as f64;
    let particles = sim.engine.particles();
    let gas = sim.engine.gas();
    health(sim, &particles, gas.as_ref(), dir, place.last_checkpoint)?;
    if row {
        if let Some(w) = series.as_mut() {
            let f = sim.engine.forces();
            let mut r = series_row(&sim.model, t, base_z, &particles, &f);
            if let (Some((cells, residual)), Some(g)) = (&gas, sim.model.gas) {
                r.pressure_under_bed = crate::diagnostics::pressure_under_bed(cells, g.nx as usize);
                r.gas_residual = *residual as f64;
            }
            w.write(&r)
                .with_context(|| format!("cannot write {}", dir.join("series.csv").display()))?;
        }
    }
    if snap {
        let k = place.n_snap;
        if let (Some((cells, _)), Some(g)) = (&gas, sim.model.gas) {
            let p = snap_dir.join(format!("gas-{k:06}.csv"));
            crate::output::write_gas_grid(&p, &g, t, cells)
                .with_context(|| format!("cannot write {}", p.display()))?;
        }
        let snapshot = Snapshot {
            t,
            step,
            base_z,
            particles,
        };
        let p = snapshot_path(snap_dir, k);
        snapshot
            .write(&p)
            .with_context(|| format!("cannot write {}", p.display()))?;
        place.n_snap += 1;
        kept(describe_kept(dir, place, t));
    }
    if ck {
        write_checkpoint(sim, series, place, dir, segment_wall)?;
    }
    Ok(())
}

fn write_checkpoint(
    sim: &mut Simulation,
    series: &Option<SeriesWriter>,
    place: &mut Place,
    dir: &Path,
    segment_wall: f64,
) -> Result<()> {
    let path = checkpoint::path(dir);
    let ck = Checkpoint {
        run: RunPoint {
            scenario: sim.model.scenario.clone(),
            backend: sim.engine.backend().to_string(),
            device: sim.engine.device(),
            step: sim.step,
            t: sim.time(),
            settle_time: place.settle_time,
            settled: place.settled,
            snapshots: place.n_snap,
            series_bytes: series.as_ref().map_or(0, |w| w.bytes()),
            wall_seconds: place.wall_before + segment_wall,
            checkpoint_every: place.checkpoint_every,
            settling: place.settling.clone(),
        },
        state: sim.engine.state(),
    };
    ck.write(&path)
        .with_context(|| format!("cannot write checkpoint {}", path.display()))?;
    place.last_checkpoint = Some(sim.time());
    kept(describe_kept(dir, place, sim.time()));
    Ok(())
}

/// What a run has on disk, for the message of a second signal.
fn describe_kept(dir: &Path, place: &Place, t: f64) -> String {
    let ck = match (place.last_checkpoint, &place.settling) {
        (Some(_), Some(s)) => format!("the checkpoint at about {:.4} s of settling", s.time),
        (Some(c), None) => format!("the checkpoint at t = {c:.6} s"),
        (None, _) => "no checkpoint".into(),
    };
    format!(
        "{} snapshots and series.csv up to t = {t:.6} s, {ck}, in {} (no run.json: `vibrobed render` \
         and `export` read the snapshots with a note)",
        place.n_snap,
        dir.display()
    )
}

fn write_run_json(
    sim: &mut Simulation,
    dir: &Path,
    summary: &RunSummary,
    n_snap: usize,
    failed: Option<&str>,
) -> Result<()> {
    let m = &sim.model;
    let dt = m.delta_t;
    let status = match (failed, &summary.stopped) {
        (Some(_), _) => "failed",
        (None, None) => "finished",
        (None, Some(Stop::StopAt)) => "stopped",
        (None, Some(Stop::Signal)) => "interrupted",
    };
    let json = serde_json::json!({
        "vibrobed_version": env!("CARGO_PKG_VERSION"),
        "status": status,
        "backend": sim.engine.backend(),
        "device": sim.engine.device(),
        "scenario": serde_json::to_value(&m.scenario)?,
        "derived": {
            "omega_rad_per_s": m.omega,
            "amplitude_m": m.amplitude,
            "gamma": m.gamma,
            "delta_t_s": m.delta_t,
            "delta_t_limit_s": m.delta_t_limit,
            "steps_per_second": m.steps_per_second(),
            "species_counts": m.counts,
            "species_masses_kg": m.masses,
            "contact_time_min_s": m.scenario.contact_time_min(),
            "grid": [m.params.grid_nx, m.params.grid_nz],
            "cell_m": m.params.cell,
        },
        "settle_time_s": summary.settle_time,
        "settled": {
            "segregation_index": summary.settled.segregation_index,
            "enrichment_bottom": summary.settled.enrichment[0],
            "enrichment_middle": summary.settled.enrichment[1],
            "enrichment_top": summary.settled.enrichment[2],
        },
        "steps": summary.steps,
        "simulated_seconds": summary.steps as f64 * dt,
        "snapshots": n_snap,
        "wall_seconds": summary.wall_seconds,
        "particle_steps_per_second": summary.particle_steps_per_second,
    });
    let mut json = json;
    if let Some(reason) = failed {
        json["reason"] = serde_json::Value::from(reason);
    }
    if let Some(t) = summary.stopped_settling {
        json["stopped_while_settling_s"] = serde_json::Value::from(t);
    }
    let p = dir.join("run.json");
    write_atomic(&p, &serde_json::to_string_pretty(&json)?)
        .with_context(|| format!("cannot write {}", p.display()))?;
    Ok(())
}
