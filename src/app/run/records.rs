//! What a run writes as it goes: series rows, snapshots and gas grids, checkpoints,
//! run.json; the health checks before each; the messages of a failed run.

use super::{Place, RunSummary, Stop};
use crate::base::gas::GasCell;
use crate::base::layout::Particle;
use crate::base::stop::kept;
use crate::io::checkpoint::{self, Checkpoint, RunPoint};
use crate::io::output::write_gas_grid;
use crate::io::output::{snapshot_path, write_atomic, SeriesWriter, Snapshot};
use crate::sim::Simulation;
use anyhow::{anyhow, Context, Result};
use std::path::Path;

/// The run's error with where its last good checkpoint is.
pub(super) fn with_checkpoint(
    e: impl std::fmt::Display,
    dir: &Path,
    last: Option<f64>,
) -> anyhow::Error {
    match last {
        Some(t) => anyhow!(
            "{e}\nthe last good checkpoint, at t = {t:.6} s, is kept in {}; resuming it as it is would meet \
             the same fault: change the parameter the message names with `vibrobed resume {} --set KEY=VALUE` \
             (e.g. --set gas.sweeps=400), or edit the scenario and run again",
            checkpoint::path(dir).display(),
            dir.display()
        ),
        None => anyhow!(
            "{e}\nno checkpoint was written (see --checkpoint-every): edit the scenario and run again"
        ),
    }
}

/// The health checks on the state just read back: the fault, in words with where and when
/// it happened, if there is one.
pub fn health_fault(
    sim: &Simulation,
    particles: &[Particle],
    gas: Option<&(Vec<GasCell>, f32)>,
) -> Option<String> {
    sim.health(particles, gas).map(|f| {
        format!(
            "health check failed at t = {:.6} s (step {}): {f}",
            sim.time(),
            sim.step
        )
    })
}

/// Runs the health checks on the state just read back; a fault stops the run.
pub(super) fn health(
    sim: &Simulation,
    particles: &[Particle],
    gas: Option<&(Vec<GasCell>, f32)>,
    dir: &Path,
    last: Option<f64>,
) -> Result<()> {
    match health_fault(sim, particles, gas) {
        None => Ok(()),
        Some(f) => Err(with_checkpoint(format!("{f}; the run stops"), dir, last)),
    }
}

/// The records due at this step: a series row, a snapshot (and its gas grid), a checkpoint.
pub(super) fn write_records(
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
            let r = sim.series_row_now(&particles, gas.as_ref());
            w.write(&r)
                .with_context(|| format!("cannot write {}", dir.join("series.csv").display()))?;
        }
    }
    if snap {
        let k = place.n_snap;
        if let (Some((cells, _)), Some(g)) = (&gas, sim.model.gas) {
            let p = snap_dir.join(format!("gas-{k:06}.csv"));
            write_gas_grid(&p, &g, t, cells)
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

pub(super) fn write_checkpoint(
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
pub(super) fn describe_kept(dir: &Path, place: &Place, t: f64) -> String {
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

pub(super) fn write_run_json(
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
        "gpu_step": sim.engine.executor(),
        "gpu_workgroup": sim.engine.workgroup(),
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
