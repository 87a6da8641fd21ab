//! The commands' bodies, one function each; `real_main` in main.rs dispatches to them.

use anyhow::Result;
use std::path::{Path, PathBuf};
use vibrobed::app::run::{prepare, run};
use vibrobed::host::scenario::load as load_scenario;

use super::RunArgs;

/// `vibrobed check FILE`: the scenario valid, its derived quantities, its projected outputs
/// and memory.
pub fn check(file: &Path) -> Result<()> {
    let scenario = load_scenario(file)?;
    let model = vibrobed::common::model::Model::new(&scenario);
    vibrobed::say!("{}: valid", file.display());
    vibrobed::say_part!("{}", model.report());
    let (bytes, snaps, rows) = scenario.projected_output();
    vibrobed::say!(
        "{:<34} about {} ({snaps} snapshots of {} particles, {rows} series rows)",
        "projected output",
        vibrobed::io::output::human_bytes(bytes),
        scenario.particles.count
    );
    use vibrobed::host::memory::host_available;
    use vibrobed::sim::resources::{cpu_host_bytes, device_bytes, gpu_host_bytes, mib};
    let host = cpu_host_bytes(&model);
    let (device, (largest, largest_bytes)) = device_bytes(&model);
    vibrobed::say!(
        "{:<34} about {} of host memory",
        "memory on the CPU backend",
        mib(host)
    );
    vibrobed::say!(
        "{:<34} about {} of device memory (largest buffer: {largest}, {}) and {} of host memory",
        "memory on a GPU",
        mib(device),
        mib(largest_bytes),
        mib(gpu_host_bytes(&model))
    );
    if let Some((have, from)) = host_available().map_err(anyhow::Error::msg)? {
        if host > have {
            eprintln!(
                "warning: the CPU backend would need about {}, more than the {} available ({from}): `run` will refuse it",
                mib(host),
                mib(have)
            );
        }
    }
    warn_of_large_outputs(bytes);
    Ok(())
}

/// The warning that a run's outputs would be large, as `check` and `run` give it.
fn warn_of_large_outputs(bytes: f64) {
    if bytes > vibrobed::common::scenario::OUTPUT_WARN_BYTES {
        eprintln!(
            "warning: the outputs would take about {}: raise output.snapshot_interval or set output.snapshots = false",
            vibrobed::io::output::human_bytes(bytes)
        );
    }
}

/// `vibrobed render DIR`: the frames, the animation, series.png and the averaged maps.
pub fn render(dir: &Path, opts: &vibrobed::io::export::RenderOptions) -> Result<()> {
    let n = vibrobed::io::export::render(dir, opts)?;
    vibrobed::say!(
        "{n} frames in {}; animation.gif, series.png and .svg, averaged/ (time-averaged maps) in {}",
        dir.join("frames").display(),
        dir.display()
    );
    Ok(())
}

/// `vibrobed report CASES --seeds N --emit-jobs DIR`: the runs the cases lack, as jobs.
pub fn report_jobs(cases: &Path, scenarios: &Path, seeds: Option<u32>, dir: &Path) -> Result<()> {
    let e = vibrobed::app::report::jobs::emit_jobs(cases, scenarios, seeds.unwrap_or(1), dir)?;
    vibrobed::say!(
        "{} runs wanted ({} seeds of {} cases, with air and in vacuum): {} finished and {} failed kept; {} to resume and {} to start as jobs in {}/jobs.txt (`parallel -j 2 < {}/jobs.txt`, or `sbatch {}/report.slurm`), then `{} report {}`",
        e.wanted,
        seeds.unwrap_or(1),
        vibrobed::app::report::CASES.len(),
        e.finished,
        e.failed,
        e.resumes,
        e.starts,
        dir.display(),
        dir.display(),
        dir.display(),
        vibrobed::app::run::command_form(),
        cases.display()
    );
    Ok(())
}

/// `vibrobed analyze DIR`: analysis.json and its pictures, and a line of what they say.
pub fn analyze(dir: &Path) -> Result<()> {
    let json = vibrobed::io::analyze::analyze(dir)?;
    let c = &json["convection"];
    let num = |v: &serde_json::Value, digits: usize| {
        v.as_f64()
            .map_or("not measured".to_string(), |x| format!("{x:.digits$}"))
    };
    let rolls = match c["rolls"].as_u64() {
        Some(0) | None => "no convection rolls".to_string(),
        Some(1) => format!("1 roll ({})", c["walls"].as_str().unwrap_or("?")),
        Some(n) => format!("{n} rolls ({})", c["walls"].as_str().unwrap_or("?")),
    };
    vibrobed::say!(
        "{}: Δ mean {}, intensity of segregation {} (random-label baseline {}), {rolls}, tilt {}°, heap {}°; pictures in {}",
        dir.join("analysis.json").display(),
        num(&json["segregation"]["mean"], 3),
        num(&json["intensity_of_segregation"]["mean"], 3),
        num(&json["intensity_of_segregation"]["baseline_mean"], 3),
        num(&json["surface"]["tilt_mean_deg"], 2),
        num(&json["surface"]["heap_mean_deg"], 2),
        dir.join("analysis").display()
    );
    Ok(())
}

/// `vibrobed export DIR`: VTK files and a LAMMPS dump.
pub fn export(dir: &Path) -> Result<()> {
    let n = vibrobed::io::export::export(dir)?;
    vibrobed::say!(
        "{n} snapshots to {} and {}",
        dir.join("vtk").display(),
        dir.join("dump.lammpstrj").display()
    );
    Ok(())
}

/// `vibrobed run FILE`: a run into `out` (default: a fresh folder under runs/).
pub fn run_file(
    file: &Path,
    out: Option<PathBuf>,
    overwrite: bool,
    frames: bool,
    go: RunArgs,
) -> Result<()> {
    let mut opts = go.options(PathBuf::new())?;
    opts.overwrite = overwrite;
    let model = prepare(file, opts.duration)?;
    let (bytes, _, _) = model.scenario.projected_output();
    warn_of_large_outputs(bytes);
    let out = match out {
        Some(out) => out,
        None => {
            let (dir, note) = vibrobed::app::run::fresh_out(Path::new("runs"), file)?;
            if let Some(note) = note {
                eprintln!("note: {note}");
            }
            dir
        }
    };
    opts.out = out.clone();
    let summary = run(model, &opts)?;
    finish(&summary, &out, frames)
}

/// `vibrobed resume DIR`: a run on from its checkpoint, its scenario changed by `set`.
pub fn resume(dir: &Path, set: &[String], go: RunArgs) -> Result<()> {
    let opts = go.options(dir.to_path_buf())?;
    let summary = vibrobed::app::run::resume_with(dir, &opts, set)?;
    finish(&summary, dir, false)
}

/// `vibrobed adapters`: the GPU adapters wgpu sees.
pub fn adapters() -> Result<()> {
    let all = vibrobed::host::gpu::adapters();
    if all.is_empty() {
        vibrobed::say!(
            "no adapters on {:?}; {}",
            vibrobed::host::gpu::backends(),
            vibrobed::gpu::INSTALL_HINT
        );
    }
    for info in all {
        vibrobed::say!("{}", vibrobed::gpu::describe(&info));
    }
    Ok(())
}

/// What a run or a resume prints at its end; exits with 130 after an interrupt.
fn finish(summary: &vibrobed::app::run::RunSummary, out: &Path, frames: bool) -> Result<()> {
    use vibrobed::app::run::Stop;
    if let Some(why) = &summary.stopped {
        let what = match why {
            Stop::StopAt => "stopped",
            Stop::Signal => "interrupted",
        };
        let at = match summary.stopped_settling {
            Some(t) => format!("while settling, after about {t:.4} s of settling"),
            None => format!(
                "at t = {:.6} s (step {})",
                summary.stopped_at, summary.steps
            ),
        };
        vibrobed::say!(
            "{what} {at}; checkpoint in {}; go on with `{} resume {}`",
            vibrobed::io::checkpoint::path(out).display(),
            vibrobed::app::run::command_form(),
            out.display()
        );
        if *why == Stop::Signal {
            std::process::exit(130);
        }
        return Ok(());
    }
    // a resumed run's steps and wall time are the whole run's: say so, with this session's
    let sessions = if summary.session_seconds < summary.wall_seconds - 1e-6 {
        format!(
            " (every session of the run; this one {:.2} s)",
            summary.session_seconds
        )
    } else {
        String::new()
    };
    vibrobed::say!(
        "{} particles on {}, settled {:.3} s, {} steps in {:.2} s{sessions} ({:.3e} particle-steps/s); outputs in {}",
        summary.particles,
        summary.device,
        summary.settle_time,
        summary.steps,
        summary.wall_seconds,
        summary.particle_steps_per_second,
        out.display()
    );
    if frames {
        let opts = vibrobed::io::export::RenderOptions {
            scale: 0.0,
            overlay: vibrobed::io::render::Overlay::None,
            arrows: false,
            trail: 20,
            average: 10,
            backend: vibrobed::sim::backend::Backend::Auto,
        };
        let k = vibrobed::io::export::render(out, &opts)?;
        vibrobed::say!("{k} frames in {}", out.join("frames").display());
    }
    Ok(())
}
