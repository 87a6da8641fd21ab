//! `vibrobed run`: fill, settle, shake, and write the outputs.

use crate::diagnostics::series_row;
use crate::fill::fill;
use crate::model::Model;
use crate::output::{snapshot_path, write_atomic, SeriesWriter, Snapshot};
use crate::scenario::Scenario;
use crate::sim::Simulation;
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, Clone)]
pub struct RunOptions {
    pub out: PathBuf,
    /// Overrides `time.duration`, s.
    pub duration: Option<f64>,
    pub progress: bool,
    pub backend: crate::backend::Backend,
    /// Part of the GPU adapter's name (else `WGPU_ADAPTER_NAME`, else the default adapter).
    pub adapter: Option<String>,
}

/// What a finished run reports.
#[derive(Debug, Clone)]
pub struct RunSummary {
    pub steps: u64,
    pub settle_time: f64,
    pub wall_seconds: f64,
    pub particle_steps_per_second: f64,
    /// The device the run used, in words.
    pub device: String,
}

/// Applies command-line overrides and validates.
pub fn prepare(path: &Path, duration: Option<f64>) -> Result<Model> {
    let mut scenario = Scenario::from_toml(
        &std::fs::read_to_string(path)
            .with_context(|| format!("cannot read scenario {}", path.display()))?,
    )?;
    if let Some(d) = duration {
        if !(d.is_finite() && d > 0.0) {
            bail!("--duration = {d}: must be a positive number of seconds");
        }
        scenario.time.duration = d;
    }
    scenario.validate()?;
    Ok(Model::new(&scenario))
}

pub fn run(model: Model, opts: &RunOptions) -> Result<RunSummary> {
    let particles = fill(&model)?;
    let n = particles.len() as u64;
    let engine = crate::backend::engine(&model, particles, opts.backend, opts.adapter.as_deref())?;
    let mut sim = Simulation::new(model, engine);
    let dir = &opts.out;
    let snap_dir = dir.join("snapshots");
    std::fs::create_dir_all(&snap_dir)
        .with_context(|| format!("cannot create output folder {}", dir.display()))?;

    let spinner = if opts.progress {
        ProgressBar::new_spinner()
    } else {
        ProgressBar::hidden()
    };
    spinner.set_message("settling under gravity");
    spinner.enable_steady_tick(std::time::Duration::from_millis(200));
    let settle_time = sim.settle()?;
    spinner.finish_and_clear();

    let s = sim.model.scenario.clone();
    let dt = sim.model.delta_t;
    let total = (s.time.duration / dt).ceil() as u64;
    let series_every = ((s.output.series_interval / dt).round() as u64).max(1);
    let snap_every = ((s.output.snapshot_interval / dt).round() as u64).max(1);
    let mut series = if s.output.series {
        Some(SeriesWriter::create(&dir.join("series.csv"), &sim.model)?)
    } else {
        None
    };

    let bar = if opts.progress {
        ProgressBar::new(total)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {percent:>3}% {msg} | ETA {eta}")
            .expect("a valid template"),
    );
    let start = Instant::now();
    let mut n_snap = 0usize;
    loop {
        let step = sim.step;
        let t = sim.time();
        let base_z = sim.frame_at(step).base_z as f64;
        if step.is_multiple_of(series_every) || step == total {
            if let Some(w) = series.as_mut() {
                let p = sim.engine.particles();
                let f = sim.engine.forces();
                let mut row = series_row(&sim.model, t, base_z, &p, &f);
                if let (Some((cells, residual)), Some(g)) = (sim.engine.gas(), sim.model.gas) {
                    row.pressure_under_bed =
                        crate::diagnostics::pressure_under_bed(&cells, g.nx as usize);
                    row.gas_residual = residual as f64;
                }
                w.write(&row)?;
            }
        }
        if s.output.snapshots && (step.is_multiple_of(snap_every) || step == total) {
            let snap = Snapshot {
                t,
                step,
                base_z,
                particles: sim.engine.particles(),
            };
            snap.write(&snapshot_path(&snap_dir, n_snap))?;
            if let (Some((cells, _)), Some(g)) = (sim.engine.gas(), sim.model.gas) {
                crate::output::write_gas_grid(
                    &snap_dir.join(format!("gas-{n_snap:06}.csv")),
                    &g,
                    t,
                    &cells,
                )?;
            }
            n_snap += 1;
        }
        if step >= total {
            break;
        }
        let next = ((step / series_every + 1) * series_every)
            .min((step / snap_every + 1) * snap_every)
            .min(total);
        sim.advance(next - step)?;
        bar.set_position(sim.step);
        let rate = sim.step as f64 / start.elapsed().as_secs_f64().max(1e-9);
        bar.set_message(format!(
            "t = {:.4} s of {:.4} s | {:.0} steps/s",
            sim.time(),
            s.time.duration,
            rate
        ));
    }
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let summary = RunSummary {
        steps: total,
        settle_time,
        wall_seconds: wall,
        particle_steps_per_second: (n * total) as f64 / wall.max(1e-9),
        device: sim.engine.device(),
    };
    let m = &sim.model;
    let json = serde_json::json!({
        "vibrobed_version": env!("CARGO_PKG_VERSION"),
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
        "settle_time_s": settle_time,
        "steps": total,
        "simulated_seconds": total as f64 * dt,
        "snapshots": n_snap,
        "wall_seconds": wall,
        "particle_steps_per_second": summary.particle_steps_per_second,
    });
    write_atomic(&dir.join("run.json"), &serde_json::to_string_pretty(&json)?)?;
    Ok(summary)
}
