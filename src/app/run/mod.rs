//! `vibrobed run`: fill, settle, shake, and write the outputs; `vibrobed resume`: go on
//! from a run's checkpoint.
//!
//! Every output is written atomically (snapshots, gas grids, `run.json`, the checkpoint) or
//! appended a whole record at a time (`series.csv`), so a run killed at any moment leaves
//! readable files up to its last record. A checkpoint is written every `--checkpoint-every`
//! simulated seconds, at `--stop-at`, and when SIGINT or SIGTERM arrives ([`crate::common::stop::INTERRUPT`]); a
//! resumed run cuts `series.csv` back to the checkpoint and continues bit for bit as the
//! uninterrupted run would have (same backend, same adapter).
//!
//! One writer at a time: a run and a resume hold the folder's lock ([`lock`]) while they
//! write, and a second writer is refused naming the first's pid and command. `run.json` is
//! written when a run starts (status "running", before the fill) and again when it ends
//! (finished, stopped, interrupted or failed with the reason), so a folder killed at any
//! moment has one to read. A bed the machine cannot hold (host memory, the adapter's buffer
//! limits) is refused before the fill ([`backend::fits`]).

mod folder;
mod records;
mod resume;
mod set;

pub use crate::app::drive::Stop;
pub use folder::{fresh_out, holds_run, prepare_out, OUTPUTS};
pub use resume::{resume, resume_with};
pub use set::{apply_sets, with_fields, with_motion_kept, with_sets};

use crate::app::drive::{self, Failure, Flow, WallTimes};
use crate::common::cadence::Cadence;
use crate::common::model::Model;
use crate::common::scenario::{Num, Scenario};
use crate::common::stop::{interrupted, is_interrupted, kept, Interrupted};
use crate::host::engine as backend;
use crate::host::threads::Threads;
use crate::io::checkpoint::{self, Checkpoint};
use crate::io::lock::lock;
use crate::io::output::{SeriesWriter, Snapshot};
use crate::measure::diagnostics::Settled;
use crate::sim::backend::Backend;
use crate::sim::backend::GpuChoice;
use crate::sim::driver::Driver;
use crate::sim::fill::fill;
use crate::sim::Simulation;
use anyhow::{anyhow, bail, Context, Result};
use records::{with_checkpoint, write_run_json, write_start_json, Files, Start};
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
    /// CPU threads of the run (None: the process's, RAYON_NUM_THREADS or one per logical
    /// CPU); run.json records the count.
    pub threads: Option<usize>,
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
            threads: None,
        }
    }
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
    /// Wall time of the whole run, every session of it (a resume adds its own), s.
    pub wall_seconds: f64,
    /// Wall time of this session alone, s (less than `wall_seconds` after a resume).
    pub session_seconds: f64,
    /// This session's shaking speed.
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

/// `--checkpoint-every` and `--stop-at` against the run of `model`: a checkpoint (a copy of the
/// whole bed) at most once a series row, as one below `output.series_interval` would be written
/// every few steps (every step at 1e-9 s, a run many times slower); a stop before the run's
/// end, as at or past it the run finishes there without stopping and writes no checkpoint.
/// `every` names where the cadence comes from, for the message.
pub fn check_cadence(
    model: &Model,
    checkpoint_every: Option<f64>,
    every: &str,
    stop_at: Option<f64>,
) -> Result<()> {
    let cadence = Cadence::new(model);
    let dt = model.delta_t;
    let steps = |t: f64| ((t / dt).round() as u64).max(1);
    if let Some(c) = checkpoint_every {
        if steps(c) < cadence.series_every {
            let interval = model.scenario.output.series_interval;
            let n = steps(c);
            bail!(
                "{every} = {c} s is below the scenario's series interval (output.series_interval \
                 = {interval} s): a checkpoint is a copy of the whole bed, and one every {n} \
                 step{} (a series row every {}) would slow the run many times over; give \
                 --checkpoint-every {interval} or more",
                if n == 1 { "" } else { "s" },
                cadence.series_every
            );
        }
    }
    if let Some(t) = stop_at {
        if steps(t) >= cadence.total {
            let end = model.scenario.time.duration;
            bail!(
                "--stop-at = {t} s is not before the run's end (t = {end} s, its time.duration or \
                 --duration): the run would finish there without stopping, and write no \
                 checkpoint; give a --stop-at below {end} s, or a longer --duration"
            );
        }
    }
    Ok(())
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

/// A fresh run on `opts.threads`: fill, settle, shake. It holds the folder's lock ([`lock`])
/// throughout and writes `run.json` with status "running" before it fills; a run that fails
/// at any point leaves `run.json` with status "failed" and the reason.
pub fn run(model: Model, opts: &RunOptions) -> Result<RunSummary> {
    Threads::new(opts.threads, "--threads")?.run(|| run_here(model, opts))
}

fn run_here(model: Model, opts: &RunOptions) -> Result<RunSummary> {
    let dir = &opts.out;
    // before the folder is touched: a refused option loses nothing
    check_cadence(
        &model,
        opts.checkpoint_every,
        "--checkpoint-every",
        opts.stop_at,
    )?;
    let _lock = lock(dir, "the run")?;
    prepare_out(dir, opts.overwrite)?;
    let requested = backend_name(opts.backend);
    write_start_json(dir, &model, requested, Start::Running)?;
    kept(format!(
        "only run.json (status \"running\") in {} (the run was filling its container)",
        dir.display()
    ));
    let begun = begin(model.clone(), opts);
    let mut sim = match begun {
        Ok(sim) => sim,
        Err(e) => {
            let start = if is_interrupted(&e) {
                Start::Interrupted
            } else {
                Start::Failed(format!("{e:#}"))
            };
            if let Err(w) = write_start_json(dir, &model, requested, start) {
                return Err(e.context(format!("(and run.json could not be written: {w:#})")));
            }
            return Err(e);
        }
    };
    let drive = Driver::new(&sim.model, &sim.engine.particles());
    let files = Files::new(dir, None, Settled::default(), 0.0, opts.checkpoint_every);
    go(sim, drive, files, opts)
}

/// The backend asked for, in run.json's words.
fn backend_name(b: Backend) -> &'static str {
    match b {
        Backend::Auto => "auto",
        Backend::Gpu => "gpu",
        Backend::Cpu => "cpu",
    }
}

/// A run's bed before it settles: the device, the refusal of a bed the machine cannot hold
/// (before the fill), the fill, the engine.
fn begin(model: Model, opts: &RunOptions) -> Result<Simulation> {
    let ctx = backend::context(opts.backend, opts.adapter.as_deref())?;
    backend::fits(&model, ctx.as_ref()).map_err(anyhow::Error::msg)?;
    // an interrupted fill ends early with an error: the signal is the reason
    let particles = fill(&model);
    if interrupted() {
        bail!(Interrupted);
    }
    let particles = particles?;
    let engine = backend::engine_on(ctx, &model, particles, opts.backend, opts.gpu)?;
    Ok(Simulation::new(model, engine))
}

/// The run's settling and shaking ([`drive::run`]) into `files`, after the note that nothing is
/// kept yet where the bed settles from its fill; the error of a failed run names its last good
/// checkpoint.
fn shake(
    sim: &mut Simulation,
    drive: &mut Driver,
    files: &mut Files,
    opts: &RunOptions,
    start: Instant,
    walls: &mut WallTimes,
) -> Result<Flow> {
    let dir = &opts.out;
    if drive.settles() && drive.last_checkpoint.is_none() {
        kept(format!(
            "nothing yet in {} (the bed was settling)",
            dir.display()
        ));
    }
    files.start(sim, drive, opts.progress, start);
    let mut go = |drive: &mut Driver| {
        let never = &mut || false;
        drive::run(drive, sim, files, &interrupted, never, walls)
    };
    let mut flow = go(drive);
    // a finished run that keeps a checkpoint keeps it at its end, not where an earlier
    // session stopped: lengthening it (`resume --duration`) goes on from there
    if matches!(flow, Ok(Flow::Done)) && checkpoint::path(dir).exists() {
        drive.checkpoint_at_end();
        flow = go(drive);
    }
    files.finish();
    flow.map_err(|e| match e {
        // a file that cannot be written says so itself
        Failure::Records(e) => e,
        Failure::Health { .. } => {
            with_checkpoint(format!("{e}; the run stops"), dir, drive.last_checkpoint)
        }
        e => with_checkpoint(e, dir, drive.last_checkpoint),
    })
}

/// The run from where `drive` stands: the rest of the settling (when the bed still settles),
/// then the shaking, record by record ([`drive::run`]). A run that fails writes `run.json`
/// with status "failed" and the reason before the error goes up.
fn go(
    mut sim: Simulation,
    mut drive: Driver,
    mut files: Files,
    opts: &RunOptions,
) -> Result<RunSummary> {
    let dir = opts.out.clone();
    let start = Instant::now();
    let start_step = sim.step;
    let n = sim.model.params.n_particles as u64;
    let dt = sim.model.delta_t;
    drive.checkpoint_every = files
        .checkpoint_every
        .map(|c| ((c / dt).round() as u64).max(1));
    drive.stop_at = opts.stop_at.map(|t| ((t / dt).round() as u64).max(1));
    // a resume's cadence may be its checkpoint's (a fresh run's was checked before it began)
    let every = if opts.checkpoint_every.is_some() {
        "--checkpoint-every"
    } else {
        "the checkpoint's --checkpoint-every (give --checkpoint-every to change it)"
    };
    let mut walls = WallTimes::default();
    let refused = check_cadence(&sim.model, files.checkpoint_every, every, opts.stop_at).err();
    let outcome = match (drive.stop_at, refused) {
        (Some(k), _) if k <= sim.step => Err(anyhow!(
            "--stop-at = {}: the run is already at t = {} s",
            opts.stop_at.unwrap_or(0.0),
            sim.time()
        )),
        (_, Some(e)) => Err(e),
        _ => shake(&mut sim, &mut drive, &mut files, opts, start, &mut walls),
    };
    let segment = start.elapsed().as_secs_f64();
    let summary = RunSummary {
        particles: n,
        steps: sim.step,
        settle_time: drive.settle_time,
        settled: files.settled,
        wall_seconds: files.wall_before + segment,
        session_seconds: segment,
        particle_steps_per_second: (n * (sim.step - start_step)) as f64 / walls.shake.max(1e-9),
        device: sim.engine.device(),
        stopped_at: sim.time(),
        stopped: match &outcome {
            Ok(Flow::Stopped(why)) => Some(*why),
            _ => None,
        },
        stopped_settling: drive.settling.as_ref().map(|s| s.time),
        settle_wall_seconds: walls.settle,
        shake_wall_seconds: walls.shake,
        records_seconds: walls.records,
    };
    match outcome {
        Ok(_) => {
            write_run_json(
                &mut sim,
                &dir,
                &summary,
                (files.n_snap, files.n_strobe),
                None,
            )?;
            Ok(summary)
        }
        Err(e) => {
            let reason = format!("{e:#}");
            if let Err(w) = write_run_json(
                &mut sim,
                &dir,
                &summary,
                (files.n_snap, files.n_strobe),
                Some(&reason),
            ) {
                return Err(e.context(format!("(and run.json could not be written: {w:#})")));
            }
            Err(e)
        }
    }
}

/// How the user started this program, for the commands a message tells them to run next:
/// `cargo run --release --` (or `cargo run --`) where cargo started it from its target folder
/// (cargo sets CARGO for what it runs), else `vibrobed`.
pub fn command_form() -> String {
    let exe = std::env::current_exe().ok();
    let profile = exe
        .as_deref()
        .and_then(|e| e.parent())
        .filter(|d| d.parent().and_then(|t| t.file_name()) == Some("target".as_ref()))
        .and_then(|d| d.file_name())
        .map(|p| p.to_string_lossy().into_owned());
    match (std::env::var_os("CARGO"), profile.as_deref()) {
        (Some(_), Some("release")) => "cargo run --release --".into(),
        (Some(_), Some("debug")) => "cargo run --".into(),
        (Some(_), Some(p)) => format!("cargo run --profile {p} --"),
        _ => "vibrobed".into(),
    }
}
