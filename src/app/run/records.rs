//! What a run writes as it goes: series rows, snapshots and gas grids, checkpoints,
//! run.json ([`Files`], the run's [`Records`] for the driver); the messages of a failed run.

use super::{RunSummary, Stop};
use crate::app::drive::{Bed, Now, Records};
use crate::app::RESULTS;
use crate::common::cadence::Cadence;
use crate::common::gas::GasReading;
use crate::common::model::Model;
use crate::common::stop::kept;
use crate::io::checkpoint::{self, Checkpoint, RunPoint};
use crate::io::output::write_gas_grid;
use crate::io::output::{snapshot_path, write_atomic, write_strobe, SeriesWriter, Snapshot};
use crate::measure::diagnostics::Settled;
use crate::sim::driver::Driver;
use crate::sim::Simulation;
use anyhow::{anyhow, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The run's error with where its last good checkpoint is.
pub(super) fn with_checkpoint(
    e: impl std::fmt::Display,
    dir: &Path,
    last: Option<f64>,
) -> anyhow::Error {
    match last {
        Some(t) => anyhow!(
            "{e}\nthe last good checkpoint, at t = {t:.6} s, is kept in {}; resuming it as it is would meet \
             the same fault: change the parameter the message names with `{} resume {} --set KEY=VALUE` \
             (e.g. --set gas.sweeps=400), or edit the scenario and run again",
            checkpoint::path(dir).display(),
            super::command_form(),
            dir.display()
        ),
        None => anyhow!(
            "{e}\nno checkpoint was written (see --checkpoint-every): edit the scenario and run again"
        ),
    }
}

/// A run's folder as the driver fills it: series.csv, the snapshots and gas grids, the
/// checkpoint; and the progress shown while it goes.
pub(super) struct Files {
    dir: PathBuf,
    snaps: PathBuf,
    series: Option<SeriesWriter>,
    pub(super) n_snap: usize,
    /// Strobe snapshots written so far.
    pub(super) n_strobe: usize,
    /// The bed as it started shaking.
    pub(super) settled: Settled,
    /// Wall time of earlier segments (before a resume), s.
    pub(super) wall_before: f64,
    /// Simulated seconds between checkpoints, as the checkpoint carries it.
    pub(super) checkpoint_every: Option<f64>,
    /// The time of the last checkpoint written, s (for the message of a second signal).
    pub(super) last_checkpoint: Option<f64>,
    start: Instant,
    spinner: ProgressBar,
    bar: ProgressBar,
    shaking_from: Option<(u64, Instant)>,
    progress: bool,
}

impl Files {
    pub(super) fn new(
        dir: &Path,
        series: Option<SeriesWriter>,
        settled: Settled,
        wall_before: f64,
        checkpoint_every: Option<f64>,
    ) -> Files {
        Files {
            dir: dir.to_path_buf(),
            snaps: dir.join("snapshots"),
            series,
            n_snap: 0,
            n_strobe: 0,
            settled,
            wall_before,
            checkpoint_every,
            last_checkpoint: None,
            start: Instant::now(),
            spinner: ProgressBar::hidden(),
            bar: ProgressBar::hidden(),
            shaking_from: None,
            progress: false,
        }
    }

    /// The progress shown from here: a spinner while the bed settles, then a bar.
    pub(super) fn start(
        &mut self,
        sim: &Simulation,
        drive: &Driver,
        progress: bool,
        start: Instant,
    ) {
        self.start = start;
        self.progress = progress;
        if drive.settles() && progress {
            self.spinner = ProgressBar::new_spinner();
            self.spinner.set_message("settling under gravity");
            self.spinner
                .enable_steady_tick(std::time::Duration::from_millis(200));
        } else {
            self.shaking(sim.step, drive.cadence.total);
        }
    }

    fn shaking(&mut self, step: u64, total: u64) {
        self.spinner.finish_and_clear();
        if self.progress {
            self.bar = ProgressBar::new(total);
            self.bar.set_style(
                ProgressStyle::with_template("{bar:40} {percent:>3}% {msg} | ETA {eta}")
                    .expect("a valid template"),
            );
            self.bar.set_position(step);
        }
        self.shaking_from = Some((step, Instant::now()));
    }

    pub(super) fn finish(&mut self) {
        self.spinner.finish_and_clear();
        self.bar.finish_and_clear();
    }

    /// What the run has on disk, for the message of a second signal.
    fn describe_kept(&self, drive_settling: Option<f64>, last: Option<f64>, t: f64) -> String {
        let ck = match (last, drive_settling) {
            (Some(_), Some(s)) => format!("the checkpoint at about {s:.4} s of settling"),
            (Some(c), None) => format!("the checkpoint at t = {c:.6} s"),
            (None, _) => "no checkpoint".into(),
        };
        format!(
            "{} snapshots and series.csv up to t = {t:.6} s, {ck}, in {} (its run.json says \"running\": \
             `vibrobed render` and `export` read the snapshots with a note)",
            self.n_snap,
            self.dir.display()
        )
    }
}

impl Records for Files {
    fn settled(&mut self, bed: &mut dyn Bed, _settle_time: f64) -> Result<()> {
        let particles = bed.particles();
        let model = bed.model();
        self.settled = Settled::of(model, &particles, model.base(0.0).0);
        if model.scenario.output.series {
            let p = self.dir.join("series.csv");
            self.series = Some(
                SeriesWriter::create(&p, model)
                    .with_context(|| format!("cannot write {}", p.display()))?,
            );
        }
        // a checkpoint written while settling is no place to go on from
        self.last_checkpoint = None;
        let total = Cadence::new(model).total;
        self.shaking(bed.step(), total);
        Ok(())
    }

    fn row(&mut self, bed: &mut dyn Bed, now: &Now) -> Result<()> {
        if let Some(w) = self.series.as_mut() {
            let r = now.series_row(bed);
            w.write(&r).with_context(|| {
                format!("cannot write {}", self.dir.join("series.csv").display())
            })?;
        }
        Ok(())
    }

    fn snapshot(&mut self, bed: &mut dyn Bed, now: &Now) -> Result<()> {
        let (k, t) = (self.n_snap, bed.time());
        if let (Some(GasReading { cells, .. }), Some(g)) = (now.gas, bed.model().gas) {
            let p = self.snaps.join(format!("gas-{k:06}.csv"));
            write_gas_grid(&p, &g, t, cells)
                .with_context(|| format!("cannot write {}", p.display()))?;
        }
        let snapshot = Snapshot {
            t,
            step: bed.step(),
            base_z: now.base_z,
            particles: now.particles.to_vec(),
        };
        let p = snapshot_path(&self.snaps, k);
        snapshot
            .write(&p)
            .with_context(|| format!("cannot write {}", p.display()))?;
        self.n_snap += 1;
        kept(self.describe_kept(None, self.last_checkpoint, t));
        Ok(())
    }

    fn strobe(&mut self, bed: &mut dyn Bed, now: &Now, cycle: u64) -> Result<()> {
        // the snapshot's own readout and format: the same bytes as a snapshot at this step
        let snapshot = Snapshot {
            t: bed.time(),
            step: bed.step(),
            base_z: now.base_z,
            particles: now.particles.to_vec(),
        };
        write_strobe(&self.dir.join("strobe"), cycle, &snapshot)?;
        self.n_strobe += 1;
        Ok(())
    }

    fn checkpoint(&mut self, bed: &mut dyn Bed, drive: &Driver) -> Result<()> {
        let sim = bed.simulation().expect("a run checkpoints a simulation");
        let path = checkpoint::path(&self.dir);
        let ck = Checkpoint {
            run: RunPoint {
                scenario: sim.model.scenario.clone(),
                backend: sim.engine.backend().to_string(),
                device: sim.engine.device(),
                step: sim.step,
                t: sim.time(),
                settle_time: drive.settle_time,
                settled: self.settled,
                snapshots: self.n_snap,
                strobes: self.n_strobe,
                series_bytes: self.series.as_ref().map_or(0, |w| w.bytes()),
                wall_seconds: self.wall_before + self.start.elapsed().as_secs_f64(),
                checkpoint_every: self.checkpoint_every,
                settling: drive.settling.clone(),
                earlier: sim.model.earlier.clone(),
                results: Some(RESULTS.to_string()),
            },
            state: sim.engine.state(),
        };
        ck.write(&path)
            .with_context(|| format!("cannot write checkpoint {}", path.display()))?;
        let t = sim.time();
        self.last_checkpoint = Some(t);
        kept(self.describe_kept(drive.settling.as_ref().map(|s| s.time), Some(t), t));
        Ok(())
    }

    fn advanced(&mut self, bed: &dyn Bed) {
        if let Some((from, at)) = self.shaking_from {
            self.bar.set_position(bed.step());
            let rate = (bed.step() - from) as f64 / at.elapsed().as_secs_f64().max(1e-9);
            self.bar.set_message(format!(
                "t = {:.4} s of {:.4} s | {:.0} steps/s",
                bed.time(),
                bed.model().scenario.time.duration,
                rate
            ));
        }
    }
}

pub(super) fn write_run_json(
    sim: &mut Simulation,
    dir: &Path,
    summary: &RunSummary,
    (n_snap, n_strobe): (usize, usize),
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
        "vibrobed_results": RESULTS,
        "status": status,
        "backend": sim.engine.backend(),
        "device": sim.engine.device(),
        "gpu_step": sim.engine.executor(),
        "gpu_workgroup": sim.engine.workgroup(),
        "threads": rayon::current_num_threads(),
        "scenario": serde_json::to_value(&m.scenario)?,
        "derived": m.derived_json(),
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
        "strobes": n_strobe,
        "wall_seconds": summary.wall_seconds,
        "particle_steps_per_second": summary.particle_steps_per_second,
    });
    let mut json = json;
    if !m.earlier.is_empty() {
        json["earlier_motions"] = serde_json::to_value(&m.earlier)?;
    }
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

/// How a run stands before its bed settles, for [`write_start_json`].
pub(super) enum Start {
    /// It has begun (written before the fill).
    Running,
    /// A signal stopped it before the bed settled.
    Interrupted,
    /// It failed before its bed settled (the device, the machine's memory, the fill): why.
    Failed(String),
}

/// `run.json` of a run before its bed shakes: the scenario and its derived quantities, the
/// backend asked for, no steps yet, and the status (with the reason of a failure). Readers
/// take the scenario from it while the run goes on, or after it was killed.
pub(super) fn write_start_json(
    dir: &Path,
    model: &Model,
    backend: &str,
    start: Start,
) -> Result<()> {
    let status = match &start {
        Start::Running => "running",
        Start::Interrupted => "interrupted",
        Start::Failed(_) => "failed",
    };
    let mut json = serde_json::json!({
        "vibrobed_version": env!("CARGO_PKG_VERSION"),
        "vibrobed_results": RESULTS,
        "status": status,
        "backend": backend,
        "scenario": serde_json::to_value(&model.scenario)?,
        "derived": model.derived_json(),
        "steps": 0,
        "simulated_seconds": 0.0,
        "snapshots": 0,
    });
    if !model.earlier.is_empty() {
        json["earlier_motions"] = serde_json::to_value(&model.earlier)?;
    }
    if let Start::Failed(reason) = start {
        json["reason"] = serde_json::Value::from(reason);
    }
    let p = dir.join("run.json");
    write_atomic(&p, &serde_json::to_string_pretty(&json)?)
        .with_context(|| format!("cannot write {}", p.display()))?;
    Ok(())
}
