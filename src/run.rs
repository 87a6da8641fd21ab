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

/// At most this many steps between two looks at [`INTERRUPT`].
const MAX_CHUNK: u64 = 4096;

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
    let particles = fill(&model)?;
    let engine = crate::backend::engine(&model, particles, opts.backend, opts.adapter.as_deref())?;
    let mut sim = Simulation::new(model, engine);
    let dir = &opts.out;
    std::fs::create_dir_all(dir.join("snapshots"))
        .with_context(|| format!("cannot create output folder {}", dir.display()))?;
    // an old run's checkpoint must not be resumed into this one's outputs
    let _ = std::fs::remove_file(checkpoint::path(dir));

    let spinner = if opts.progress {
        ProgressBar::new_spinner()
    } else {
        ProgressBar::hidden()
    };
    spinner.set_message("settling under gravity");
    spinner.enable_steady_tick(std::time::Duration::from_millis(200));
    let settle_time = sim.settle()?;
    spinner.finish_and_clear();
    let settled =
        crate::diagnostics::Settled::of(&sim.model, &sim.engine.particles(), sim.model.base(0.0).0);

    let series = if sim.model.scenario.output.series {
        Some(SeriesWriter::create(&dir.join("series.csv"), &sim.model)?)
    } else {
        None
    };
    let place = Place {
        n_snap: 0,
        settle_time,
        settled,
        wall_before: 0.0,
        last_checkpoint: None,
        checkpoint_every: opts.checkpoint_every,
    };
    drive(sim, series, place, false, opts)
}

/// `vibrobed resume`: goes on from `RUN_DIR/checkpoint.bin`. `opts.duration` may lengthen the
/// run; `opts.backend` auto takes the checkpoint's backend; `opts.checkpoint_every` None keeps
/// the checkpoint's cadence.
pub fn resume(dir: &Path, opts: &RunOptions) -> Result<RunSummary> {
    let path = checkpoint::path(dir);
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
    let series = if sim.model.scenario.output.series {
        Some(SeriesWriter::append(
            &dir.join("series.csv"),
            run.series_bytes,
        )?)
    } else {
        None
    };
    let place = Place {
        n_snap: run.snapshots,
        settle_time: run.settle_time,
        settled: run.settled,
        wall_before: run.wall_seconds,
        last_checkpoint: Some(run.t),
        checkpoint_every: opts.checkpoint_every.or(run.checkpoint_every),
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
}

/// The run's error with where its last good checkpoint is.
fn with_checkpoint(e: impl std::fmt::Display, dir: &Path, last: Option<f64>) -> anyhow::Error {
    match last {
        Some(t) => anyhow!(
            "{e}\nthe last good checkpoint, at t = {t:.6} s, is kept in {}: fix the cause and `vibrobed resume {}`",
            checkpoint::path(dir).display(),
            dir.display()
        ),
        None => anyhow!("{e}\nno checkpoint was written (see --checkpoint-every)"),
    }
}

/// The shaking: advance from record to record, writing series rows, snapshots and checkpoints,
/// checking the state's health at each row. `resumed`: the records of the current step are
/// already on disk.
fn drive(
    mut sim: Simulation,
    mut series: Option<SeriesWriter>,
    mut place: Place,
    resumed: bool,
    opts: &RunOptions,
) -> Result<RunSummary> {
    let dir = opts.out.clone();
    let snap_dir = dir.join("snapshots");
    let s = sim.model.scenario.clone();
    let dt = sim.model.delta_t;
    let n = sim.model.params.n_particles as u64;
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
    let start = Instant::now();
    let start_step = sim.step;
    let mut records_done = resumed;
    let stopped = loop {
        let step = sim.step;
        let due = |every: u64| step.is_multiple_of(every) || step == total;
        let ck_due = ck_every.is_some_and(|k| step > 0 && step.is_multiple_of(k) && step < total);
        if !records_done && (due(series_every) || (s.output.snapshots && due(snap_every)) || ck_due)
        {
            write_records(
                &mut sim,
                &mut series,
                &mut place,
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
        let stop = if INTERRUPT.load(Ordering::Relaxed) {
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
                health(&sim, &particles, gas.as_ref(), &dir, place.last_checkpoint)?;
                write_checkpoint(
                    &mut sim,
                    &series,
                    &mut place,
                    &dir,
                    start.elapsed().as_secs_f64(),
                )?;
            }
            break Some(why);
        }
        let mut next = ((step / series_every + 1) * series_every)
            .min((step / snap_every + 1) * snap_every)
            .min(total)
            .min(step + MAX_CHUNK);
        if let Some(k) = ck_every {
            next = next.min((step / k + 1) * k);
        }
        if let Some(k) = stop_step.filter(|&k| k > step) {
            next = next.min(k);
        }
        sim.advance(next - step)
            .map_err(|e| with_checkpoint(e, &dir, place.last_checkpoint))?;
        bar.set_position(sim.step);
        let rate = (sim.step - start_step) as f64 / start.elapsed().as_secs_f64().max(1e-9);
        bar.set_message(format!(
            "t = {:.4} s of {:.4} s | {:.0} steps/s",
            sim.time(),
            s.time.duration,
            rate
        ));
    };
    bar.finish_and_clear();
    let segment = start.elapsed().as_secs_f64();
    let wall = place.wall_before + segment;
    let summary = RunSummary {
        particles: n,
        steps: sim.step,
        settle_time: place.settle_time,
        settled: place.settled,
        wall_seconds: wall,
        particle_steps_per_second: (n * (sim.step - start_step)) as f64 / segment.max(1e-9),
        device: sim.engine.device(),
        stopped_at: sim.time(),
        stopped,
    };
    write_run_json(&mut sim, &dir, &summary, place.n_snap)?;
    Ok(summary)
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
            w.write(&r)?;
        }
    }
    if snap {
        let k = place.n_snap;
        if let (Some((cells, _)), Some(g)) = (&gas, sim.model.gas) {
            crate::output::write_gas_grid(&snap_dir.join(format!("gas-{k:06}.csv")), &g, t, cells)?;
        }
        let snapshot = Snapshot {
            t,
            step,
            base_z,
            particles,
        };
        snapshot.write(&snapshot_path(snap_dir, k))?;
        place.n_snap += 1;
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
        },
        state: sim.engine.state(),
    };
    ck.write(&path)
        .with_context(|| format!("cannot write checkpoint {}", path.display()))?;
    place.last_checkpoint = Some(sim.time());
    Ok(())
}

fn write_run_json(
    sim: &mut Simulation,
    dir: &Path,
    summary: &RunSummary,
    n_snap: usize,
) -> Result<()> {
    let m = &sim.model;
    let dt = m.delta_t;
    let status = match summary.stopped {
        None => "finished",
        Some(Stop::StopAt) => "stopped",
        Some(Stop::Signal) => "interrupted",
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
    write_atomic(&dir.join("run.json"), &serde_json::to_string_pretty(&json)?)?;
    Ok(())
}
