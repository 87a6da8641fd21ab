//! `vibrobed run`: fill, settle, shake, and write the outputs; `vibrobed resume`: go on
//! from a run's checkpoint.
//!
//! Every output is written atomically (snapshots, gas grids, `run.json`, the checkpoint) or
//! appended a whole record at a time (`series.csv`), so a run killed at any moment leaves
//! readable files up to its last record. A checkpoint is written every `--checkpoint-every`
//! simulated seconds, at `--stop-at`, and when SIGINT or SIGTERM arrives ([`INTERRUPT`]); a
//! resumed run cuts `series.csv` back to the checkpoint and continues bit for bit as the
//! uninterrupted run would have (same backend, same adapter).

mod folder;
mod records;
mod set;

pub use folder::{fresh_out, holds_run, prepare_out, OUTPUTS};
pub use records::health_fault;
use records::*;
pub use set::{apply_sets, with_fields, with_sets};

use crate::base::cadence::Cadence;
use crate::base::model::Model;
use crate::base::scenario::Scenario;
use crate::base::stop::{interrupted, kept, piece, Interrupted};
use crate::io::checkpoint::{self, Checkpoint};
use crate::io::output::SeriesWriter;
use crate::measure::diagnostics::Settled;
use crate::sim::backend;
use crate::sim::backend::Backend;
use crate::sim::backend::GpuChoice;
use crate::sim::fill::fill;
use crate::sim::Settling;
use crate::sim::Simulation;
use anyhow::{anyhow, bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, Clone)]
pub struct RunOptions {
    pub out: PathBuf,
    /// Overrides `time.duration`, s.
    pub duration: Option<f64>,
    pub progress: bool,
    pub backend: Backend,
    /// Part of the GPU adapter's name (else `WGPU_ADAPTER_NAME`, else the default adapter).
    pub adapter: Option<String>,
    /// Which GPU executor advances the bed, and its workgroup.
    pub gpu: GpuChoice,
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
            backend: Backend::Auto,
            adapter: None,
            gpu: GpuChoice::default(),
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
    pub settled: Settled,
    pub wall_seconds: f64,
    pub particle_steps_per_second: f64,
    /// The device the run used, in words.
    pub device: String,
    /// Set when the run stopped early, at `stopped_at` s, with its checkpoint written.
    pub stopped: Option<Stop>,
    pub stopped_at: f64,
    /// Set when it stopped while settling: the settling time so far, s.
    pub stopped_settling: Option<f64>,
    /// Wall time of this segment's settling, s.
    pub settle_wall_seconds: f64,
    /// Wall time of this segment's shaking, s (stepping and records).
    pub shake_wall_seconds: f64,
    /// Of the shaking, the wall time spent writing records (series rows, snapshots,
    /// checkpoints and their health checks), s.
    pub records_seconds: f64,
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
    // an interrupted fill ends early with an error: the signal is the reason
    let particles = fill(&model);
    if interrupted() {
        bail!(Interrupted);
    }
    let particles = particles?;
    let engine = backend::engine(
        &model,
        particles,
        opts.backend,
        opts.adapter.as_deref(),
        opts.gpu,
    )?;
    let mut sim = Simulation::new(model, engine);
    let settling = Settling::new(&sim.model, &sim.engine.particles());
    let place = Place {
        n_snap: 0,
        settle_time: 0.0,
        settled: Default::default(),
        wall_before: 0.0,
        last_checkpoint: None,
        checkpoint_every: opts.checkpoint_every,
        settling,
        shake_wall: 0.0,
        settle_wall: 0.0,
        records_wall: 0.0,
    };
    drive(sim, None, place, false, opts)
}

/// `vibrobed resume`: goes on from `RUN_DIR/checkpoint.bin`. `opts.duration` may lengthen the
/// run; `opts.backend` auto takes the checkpoint's backend; `opts.checkpoint_every` None keeps
/// the checkpoint's cadence.
pub fn resume(dir: &Path, opts: &RunOptions) -> Result<RunSummary> {
    resume_with(dir, opts, &[])
}

/// [`resume`] with the checkpoint's scenario changed by `sets` ([`with_sets`]: `resume --set`);
/// the checkpoints written from here on carry the change.
pub fn resume_with(dir: &Path, opts: &RunOptions, sets: &[String]) -> Result<RunSummary> {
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
    if !sets.is_empty() {
        model = with_sets(&model, sets)?;
    }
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
        Backend::Auto => run.backend.parse().map_err(|e: String| anyhow!(e))?,
        b => b,
    };
    let engine = backend::engine(
        &model,
        ck.state.particles.clone(),
        backend,
        opts.adapter.as_deref(),
        opts.gpu,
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
        settle_wall: 0.0,
        records_wall: 0.0,
    };
    let mut opts = opts.clone();
    opts.out = dir.to_path_buf();
    drive(sim, series, place, true, &opts)
}

/// Where a run stands, besides the engine.
pub(super) struct Place {
    pub(super) n_snap: usize,
    pub(super) settle_time: f64,
    pub(super) settled: Settled,
    /// Wall time of earlier segments (before a resume), s.
    pub(super) wall_before: f64,
    /// Time of the last checkpoint written, s.
    pub(super) last_checkpoint: Option<f64>,
    pub(super) checkpoint_every: Option<f64>,
    /// Where settling stands while the bed settles; None once it shakes.
    pub(super) settling: Option<Settling>,
    /// Wall time of this segment's shaking, s.
    pub(super) shake_wall: f64,
    /// Wall time of this segment's settling, s.
    pub(super) settle_wall: f64,
    /// Of this segment's shaking, the wall time spent writing records, s.
    pub(super) records_wall: f64,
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
        settle_wall_seconds: place.settle_wall,
        shake_wall_seconds: place.shake_wall,
        records_seconds: place.records_wall,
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
    let cadence = Cadence::new(&sim.model);
    let total = cadence.total;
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
        let settle_start = Instant::now();
        let r = sim.settle_from(&mut settling, piece, &interrupted);
        place.settle_wall = settle_start.elapsed().as_secs_f64();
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
                place.settled =
                    Settled::of(&sim.model, &sim.engine.particles(), sim.model.base(0.0).0);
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
        let (row, snap) = cadence.wants(step);
        let snap = snap && s.output.snapshots;
        let ck_due = ck_every.is_some_and(|k| step > 0 && step.is_multiple_of(k) && step < total);
        if !records_done && (row || snap || ck_due) {
            let t_records = Instant::now();
            write_records(
                sim,
                series,
                place,
                &dir,
                &snap_dir,
                [row, snap, ck_due],
                start.elapsed().as_secs_f64(),
            )?;
            place.records_wall += t_records.elapsed().as_secs_f64();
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
        let mut next = cadence.next(step).min(step + piece);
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
