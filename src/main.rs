use anyhow::Result;
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;
use vibrobed::bench;
use vibrobed::run::{positive_seconds, prepare, run, RunOptions};
use vibrobed::scenario::Scenario;

/// DEM simulator of vertically vibrated particle beds (glass/bronze mixtures in a shaken cell).
#[derive(Parser)]
#[command(
    name = "vibrobed",
    version,
    after_help = "Examples:\n  vibrobed check scenarios/mixture-a.toml\n  vibrobed run scenarios/mixture-a.toml --out runs/mixture-a --duration 0.2\n  vibrobed run scenarios/mixture-a.toml --out runs/long --duration 10 --checkpoint-every 1\n  vibrobed resume runs/long\n  vibrobed sweep scenarios/mixture-a.toml --frequency 20:40:10 --gamma 2:4:1 --replicas 2 --duration 1\n  vibrobed adapters\n  vibrobed bench --backend cpu"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
enum Backend {
    /// A GPU adapter when there is one, else the CPU (with a notice).
    Auto,
    /// A GPU adapter, or an error saying what to install.
    Gpu,
    /// The CPU reference path.
    Cpu,
}

impl From<Backend> for vibrobed::backend::Backend {
    fn from(b: Backend) -> Self {
        match b {
            Backend::Auto => vibrobed::backend::Backend::Auto,
            Backend::Gpu => vibrobed::backend::Backend::Gpu,
            Backend::Cpu => vibrobed::backend::Backend::Cpu,
        }
    }
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
enum OverlayArg {
    None,
    /// Void fraction ε.
    Eps,
    /// Gas pressure.
    Pressure,
}

/// What `run` and `resume` share.
#[derive(clap::Args)]
struct Going {
    /// Compute backend (for `resume`, auto takes the checkpoint's).
    #[arg(long, value_enum, default_value = "auto")]
    backend: Backend,
    /// GPU adapter: part of its name, as `vibrobed adapters` prints it (default: WGPU_ADAPTER_NAME, else the default adapter).
    #[arg(long)]
    adapter: Option<String>,
    /// Simulated seconds to run after settling (overrides time.duration; `resume` may lengthen a run).
    #[arg(long, allow_hyphen_values = true)]
    duration: Option<f64>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Write a checkpoint (OUT/checkpoint.bin) every this many simulated seconds (for `resume`, default: the run's own); Ctrl-C always writes one.
    #[arg(long, allow_hyphen_values = true, value_name = "SECONDS")]
    checkpoint_every: Option<f64>,
    /// Stop at this simulated time, writing a checkpoint, as Ctrl-C would (`vibrobed resume` goes on).
    #[arg(long, allow_hyphen_values = true, value_name = "SECONDS")]
    stop_at: Option<f64>,
}

impl Going {
    fn options(self, out: PathBuf) -> Result<RunOptions> {
        positive_seconds("--checkpoint-every", self.checkpoint_every)?;
        positive_seconds("--stop-at", self.stop_at)?;
        Ok(RunOptions {
            out,
            duration: self.duration,
            progress: !self.quiet,
            backend: self.backend.into(),
            adapter: self.adapter,
            checkpoint_every: self.checkpoint_every,
            stop_at: self.stop_at,
            overwrite: false,
        })
    }
}

#[derive(Subcommand)]
enum Command {
    /// Validate a scenario and print its derived quantities.
    #[command(after_help = "Example:\n  vibrobed check scenarios/mixture-a.toml")]
    Check {
        /// Scenario file (TOML).
        file: PathBuf,
    },
    /// Fill, settle and shake a bed; write run.json, series.csv and snapshots/.
    #[command(
        after_help = "Examples:\n  vibrobed run scenarios/mixture-a.toml --out runs/mixture-a --duration 0.5\n  vibrobed run scenarios/mixture-a.toml --backend gpu --adapter llvmpipe"
    )]
    Run {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Output folder (default: a new runs/STEM-N, with the link runs/latest pointing at it).
        /// A folder that holds a run is refused unless --overwrite.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Clear the run already in --out (its run.json, checkpoint, series and snapshots) and run anew.
        #[arg(long)]
        overwrite: bool,
        /// Also render the frames, the animation and series.png when the run ends (as `vibrobed render`).
        #[arg(long)]
        frames: bool,
        #[command(flatten)]
        go: Going,
    },
    /// Go on with a run from its checkpoint: bit-identical to the uninterrupted run on the same backend and adapter.
    #[command(
        after_help = "Examples:\n  vibrobed run scenarios/mixture-a.toml --out runs/a --checkpoint-every 0.5\n  (Ctrl-C, a crash, or a killed job)\n  vibrobed resume runs/a\n  vibrobed resume runs/a --duration 20    # lengthen a finished run"
    )]
    Resume {
        /// The run's output folder (it holds checkpoint.bin).
        dir: PathBuf,
        /// Change a parameter of the checkpoint's scenario before going on, as KEY=VALUE with a
        /// TOML value (e.g. gas.sweeps=400, contact.particle.friction=0.4); repeatable. The bed
        /// (species, particles, container, fill, seed) and the time step stay as they are.
        #[arg(long, value_name = "KEY=VALUE")]
        set: Vec<String>,
        #[command(flatten)]
        go: Going,
    },
    /// Run a phase diagram: every (f, Γ) point, R replicas each; write sweep.csv and phase-diagram.png.
    #[command(
        after_help = "Examples:\n  vibrobed sweep scenarios/mixture-a.toml --frequency 10:60:5 --gamma 1:5:0.5 --replicas 2 --duration 2 --out runs/sweep\n  vibrobed sweep scenarios/mixture-a.toml --frequency 10:60:5 --gamma 1:5:0.5 --replicas 4 --backend gpu   (every member in one GPU ensemble)\n  vibrobed sweep scenarios/mixture-a.toml --frequency 20:40:10 --gamma 2:4:1 --emit-jobs runs/sweep-jobs\n  (cd runs/sweep-jobs && sbatch sweep.slurm)   # or: parallel < jobs.txt\n  vibrobed sweep --collect runs/sweep-jobs"
    )]
    Sweep(SweepArgs),
    /// Draw a run's snapshots: frames/frame-NNNNNN.png, animation.gif (and .mp4 with ffmpeg), series.png.
    #[command(
        after_help = "Examples:\n  vibrobed render runs/latest\n  vibrobed render runs/latest --overlay eps --arrows"
    )]
    Render {
        /// A run's output folder.
        dir: PathBuf,
        /// Colour map under the particles (needs the gas).
        #[arg(long, value_enum, default_value = "none")]
        overlay: OverlayArg,
        /// Gas velocity arrows (needs the gas).
        #[arg(long)]
        arrows: bool,
        /// Pixels per metre (default: about 600 pixels across the container).
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        scale: f64,
        /// Snapshots of the tracer's trail.
        #[arg(long, default_value_t = 20)]
        trail: usize,
        /// Snapshots per time-averaged picture (averaged/average-NNNNNN.png).
        #[arg(long, default_value_t = 10)]
        average: usize,
        /// Draw with a wgpu render pass (auto: when there is an adapter) or the CPU rasteriser.
        #[arg(long, value_enum, default_value = "auto")]
        backend: Backend,
    },
    /// Write a run's snapshots for ParaView (vtk/*.vtp, *.vti, *.pvd) and OVITO (dump.lammpstrj).
    #[command(after_help = "Example:\n  vibrobed export runs/latest")]
    Export {
        /// A run's output folder.
        dir: PathBuf,
    },
    /// docs/results.md from runs of the paper's cases (one folder per case and its -vacuum twin).
    #[command(
        after_help = "Example:\n  for f in scenarios/*.toml; do vibrobed run $f --out cases/$(basename $f .toml) --duration 1; done\n  vibrobed report cases --out docs/results.md"
    )]
    Report {
        /// Folder of run folders named after the scenario files.
        cases: PathBuf,
        /// The Markdown file to write; its pictures go beside it, in a folder of the same stem.
        #[arg(long, default_value = "docs/results.md")]
        out: PathBuf,
    },
    /// List the GPU adapters wgpu sees (WGPU_BACKEND chooses the backends; Vulkan by default).
    #[command(
        after_help = "Example:\n  vibrobed adapters\n  WGPU_BACKEND=vulkan,gl vibrobed adapters"
    )]
    Adapters,
    /// Particle-steps per second for the settled and the shaken Mixture A bed.
    #[command(
        after_help = "Examples:\n  vibrobed bench --backend cpu --sizes 1000,10000\n  vibrobed bench --backend gpu   (GPU and CPU side by side, up to 1M particles)\n  vibrobed bench --backend gpu --ensemble 64   (64 beds in one ensemble against one after another)"
    )]
    Bench {
        /// cpu: the CPU alone; gpu (or auto with an adapter): the GPU and the CPU side by side.
        #[arg(long, value_enum, default_value = "cpu")]
        backend: Backend,
        /// GPU adapter (part of its name).
        #[arg(long)]
        adapter: Option<String>,
        /// Bed sizes (particle counts, at least 50 each), comma-separated [default: 1000,10000,100000, and 1000000 with a GPU].
        #[arg(long, value_delimiter = ',')]
        sizes: Vec<u32>,
        /// Particle-steps to time per bed and repetition.
        #[arg(long, default_value_t = 2e7, allow_hyphen_values = true)]
        budget: f64,
        /// Instead: REPLICAS Mixture A beds as one ensemble against the same one after another
        /// (GPU: 2000 steps each, CPU: 20000), as `cargo bench --bench ensemble`.
        #[arg(long, value_name = "REPLICAS")]
        ensemble: Option<u32>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    install_signal_handler();
    match real_main(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if vibrobed::run::is_interrupted(&e) => {
            eprintln!("interrupted; kept: {}", vibrobed::run::kept_text());
            ExitCode::from(130)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// SIGINT and SIGTERM ask the command to stop at its next record (a run writes a
/// checkpoint); a second one ends it at once, saying what was kept.
fn install_signal_handler() {
    use std::sync::atomic::Ordering;
    let _ = ctrlc::set_handler(|| {
        if vibrobed::run::INTERRUPT.swap(true, Ordering::SeqCst) {
            eprintln!(
                "second signal: stopping at once; kept: {}",
                vibrobed::run::kept_text()
            );
            std::process::exit(130);
        }
        eprintln!("signal: stopping at the next record (a second signal stops at once)");
    });
}

/// What a run or a resume prints at its end; exits with 130 after an interrupt.
fn finish(summary: &vibrobed::run::RunSummary, out: &std::path::Path, frames: bool) -> Result<()> {
    use vibrobed::run::Stop;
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
            "{what} {at}; checkpoint in {}; go on with `vibrobed resume {}`",
            vibrobed::checkpoint::path(out).display(),
            out.display()
        );
        if *why == Stop::Signal {
            std::process::exit(130);
        }
        return Ok(());
    }
    vibrobed::say!(
        "{} particles on {}, settled {:.3} s, {} steps in {:.2} s ({:.3e} particle-steps/s); outputs in {}",
        summary.particles,
        summary.device,
        summary.settle_time,
        summary.steps,
        summary.wall_seconds,
        summary.particle_steps_per_second,
        out.display()
    );
    if frames {
        let opts = vibrobed::export::RenderOptions {
            scale: 0.0,
            overlay: vibrobed::render::Overlay::None,
            arrows: false,
            trail: 20,
            average: 10,
            gpu: true,
        };
        let k = vibrobed::export::render(out, &opts)?;
        vibrobed::say!("{k} frames in {}", out.join("frames").display());
    }
    Ok(())
}

/// `vibrobed sweep`'s arguments.
#[derive(clap::Args)]
struct SweepArgs {
    /// Scenario file (TOML); not needed with --collect.
    file: Option<PathBuf>,
    /// Frequencies START:STOP:STEP, Hz (inclusive).
    #[arg(long)]
    frequency: Option<String>,
    /// Γ values START:STOP:STEP (inclusive).
    #[arg(long)]
    gamma: Option<String>,
    /// Replicas per point (seeds seed, seed + 1, …).
    #[arg(long, default_value_t = 1)]
    replicas: u32,
    /// Simulated seconds per member after settling (overrides time.duration).
    #[arg(long, allow_hyphen_values = true)]
    duration: Option<f64>,
    /// Output folder.
    #[arg(long, default_value = "runs/sweep")]
    out: PathBuf,
    /// Members running at once on the CPU backend (default: the logical CPUs).
    #[arg(long)]
    threads: Option<usize>,
    /// gpu: every member of the sweep in ensembles on one GPU (replicas advance in the same
    /// dispatches); cpu: members in parallel, one per thread; auto: the GPU when there is a
    /// hardware adapter.
    #[arg(long, value_enum, default_value_t = Backend::Auto)]
    backend: Backend,
    /// GPU adapter (a part of its name; see `vibrobed adapters`).
    #[arg(long)]
    adapter: Option<String>,
    /// Write one scenario per member, jobs.txt and a Slurm job array into this folder instead of running.
    #[arg(long, value_name = "DIR")]
    emit_jobs: Option<PathBuf>,
    /// Merge the runs of an emitted sweep in DIR into DIR/sweep.csv and DIR/phase-diagram.png.
    #[arg(long, value_name = "DIR")]
    collect: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Replace a different sweep already in --out (the same sweep, interrupted, is continued).
    #[arg(long)]
    overwrite: bool,
}

/// Most members of one sweep.
const MAX_MEMBERS: usize = 100_000;

fn sweep(a: SweepArgs) -> Result<()> {
    use vibrobed::sweep;
    if let Some(dir) = a.collect {
        let results = sweep::collect(&dir)?;
        vibrobed::say!(
            "{} members merged into {} and {}",
            results.len(),
            dir.join("sweep.csv").display(),
            dir.join("phase-diagram.png").display()
        );
        return Ok(());
    }
    let file = a
        .file
        .ok_or_else(|| anyhow::anyhow!("give a scenario file (or --collect DIR)"))?;
    let freqs = sweep::parse_range(
        "--frequency",
        a.frequency
            .as_deref()
            .ok_or_else(|| anyhow::anyhow!("give --frequency START:STOP:STEP"))?,
    )?;
    let gammas = sweep::parse_range(
        "--gamma",
        a.gamma
            .as_deref()
            .ok_or_else(|| anyhow::anyhow!("give --gamma START:STOP:STEP"))?,
    )?;
    if a.replicas == 0 {
        anyhow::bail!("--replicas = 0: must be at least 1");
    }
    if a.threads == Some(0) {
        anyhow::bail!("--threads = 0: give at least 1 (or leave it out for one per logical CPU)");
    }
    let model = prepare(&file, a.duration)?;
    let base = model.scenario;
    let count = (freqs.len() * gammas.len()).saturating_mul(a.replicas as usize);
    if count > MAX_MEMBERS {
        anyhow::bail!(
            "{count} members ({} frequencies × {} Γ values × --replicas {}): at most {MAX_MEMBERS} in one sweep",
            freqs.len(),
            gammas.len(),
            a.replicas
        );
    }
    let all = sweep::members(&base, &freqs, &gammas, a.replicas);
    let members = &all;
    // every member's scenario must be valid (a high f with a large Γ may not be)
    for m in members {
        m.scenario(&base).validate().map_err(|e| {
            anyhow::anyhow!("sweep point f = {} Hz, Γ = {}: {e}", m.frequency, m.gamma)
        })?;
    }
    if let Some(dir) = a.emit_jobs {
        // each job runs one bed: on the CPU unless the sweep asks for the GPU
        let backend = if a.backend == Backend::Gpu {
            "gpu"
        } else {
            "cpu"
        };
        sweep::emit_jobs(&dir, &base, members, backend)?;
        vibrobed::say!(
            "{} members: scenarios in {}, one command per line in {} (GNU parallel), a Slurm job array in {}; merge with `vibrobed sweep --collect {}`",
            members.len(),
            dir.join("points").display(),
            dir.join("jobs.txt").display(),
            dir.join("sweep.slurm").display(),
            dir.display()
        );
        return Ok(());
    }
    let done = sweep::continue_from(&a.out, &base, &all, a.overwrite)?;
    let members: Vec<_> = all
        .iter()
        .filter(|m| !done.iter().any(|r| r.member == **m))
        .cloned()
        .collect();
    if !done.is_empty() {
        eprintln!(
            "note: going on with the sweep in {}: {} of {} members are already in its sweep.csv",
            a.out.display(),
            done.len(),
            all.len()
        );
    }
    let gpu = vibrobed::backend::context(a.backend.into(), a.adapter.as_deref())?;
    let threads = a.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    // the bar counts member-steps of shaking (settling has no known length)
    let steps = (base.time.duration / vibrobed::model::Model::new(&base).delta_t).ceil() as u64;
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(members.len() as u64 * steps)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{bar:40}} {{percent}} % of {} members' shaking | ETA {{eta}}",
            members.len()
        ))
        .expect("a valid template"),
    );
    let start = std::time::Instant::now();
    let (results, on) = match &gpu {
        Some(ctx) => {
            let per = vibrobed::ensemble::capacity(ctx, &vibrobed::model::Model::new(&base));
            let r = vibrobed::ensemble::run_members(ctx, &base, &members, |k| bar.inc(k));
            let groups = members.len().div_ceil(per);
            let on = format!(
                "the GPU ({}) as {groups} ensemble{} of up to {per} beds",
                vibrobed::gpu::describe(&ctx.info),
                if groups == 1 { "" } else { "s" }
            );
            (r, on)
        }
        None => (
            sweep::run_ensemble(&base, &members, threads, || bar.inc(steps)),
            format!("{threads} CPU threads"),
        ),
    };
    bar.finish_and_clear();
    let mut results = results;
    let mut finished = done;
    let mut interrupted = 0;
    for r in results.drain(..) {
        match r {
            Ok(r) => finished.push(r),
            Err(e) if vibrobed::run::is_interrupted(&e) => interrupted += 1,
            Err(e) => return Err(e),
        }
    }
    // sweep.csv in the order of the plan
    finished.sort_by_key(|r| all.iter().position(|m| *m == r.member));
    let results = finished;
    sweep::finish(&a.out, &results)?;
    if interrupted > 0 {
        vibrobed::run::kept(format!(
            "{} of {} members in {}; run the same command again to go on",
            results.len(),
            all.len(),
            a.out.join("sweep.csv").display()
        ));
        anyhow::bail!(vibrobed::run::Interrupted);
    }
    vibrobed::say!(
        "{} member{} ({} point{} × {} replica{}) on {on} in {:.1} s; {} and {}",
        results.len(),
        if results.len() == 1 { "" } else { "s" },
        freqs.len() * gammas.len(),
        if freqs.len() * gammas.len() == 1 {
            ""
        } else {
            "s"
        },
        a.replicas,
        if a.replicas == 1 { "" } else { "s" },
        start.elapsed().as_secs_f64(),
        a.out.join("sweep.csv").display(),
        a.out.join("phase-diagram.png").display()
    );
    Ok(())
}

fn real_main(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Check { file } => {
            let scenario = Scenario::load(&file)?;
            let model = vibrobed::model::Model::new(&scenario);
            vibrobed::say!("{}: valid", file.display());
            vibrobed::say_part!("{}", model.report());
            let (bytes, snaps, rows) = scenario.projected_output();
            vibrobed::say!(
                "{:<34} about {} ({snaps} snapshots of {} particles, {rows} series rows)",
                "projected output",
                vibrobed::output::human_bytes(bytes),
                scenario.particles.count
            );
            if bytes > vibrobed::scenario::OUTPUT_WARN_BYTES {
                eprintln!(
                    "warning: the outputs would take about {}: raise output.snapshot_interval or set output.snapshots = false",
                    vibrobed::output::human_bytes(bytes)
                );
            }
            Ok(())
        }
        Command::Render {
            dir,
            overlay,
            arrows,
            scale,
            trail,
            average,
            backend,
        } => {
            let overlay = match overlay {
                OverlayArg::None => vibrobed::render::Overlay::None,
                OverlayArg::Eps => vibrobed::render::Overlay::VoidFraction,
                OverlayArg::Pressure => vibrobed::render::Overlay::Pressure,
            };
            let n = vibrobed::export::render(
                &dir,
                &vibrobed::export::RenderOptions {
                    scale,
                    overlay,
                    arrows,
                    trail,
                    average,
                    gpu: backend != Backend::Cpu,
                },
            )?;
            vibrobed::say!(
                "{n} frames in {}, animation.gif and series.png in {}",
                dir.join("frames").display(),
                dir.display()
            );
            Ok(())
        }
        Command::Report { cases, out } => {
            let n = vibrobed::report::report(&cases, &out)?;
            vibrobed::say!("{n} cases in {}", out.display());
            Ok(())
        }
        Command::Export { dir } => {
            let n = vibrobed::export::export(&dir)?;
            vibrobed::say!(
                "{n} snapshots to {} and {}",
                dir.join("vtk").display(),
                dir.join("dump.lammpstrj").display()
            );
            Ok(())
        }
        Command::Run {
            file,
            out,
            overwrite,
            frames,
            go,
        } => {
            let mut opts = go.options(PathBuf::new())?;
            opts.overwrite = overwrite;
            let model = prepare(&file, opts.duration)?;
            let (bytes, _, _) = model.scenario.projected_output();
            if bytes > vibrobed::scenario::OUTPUT_WARN_BYTES {
                eprintln!(
                    "warning: the outputs would take about {}: raise output.snapshot_interval or set output.snapshots = false",
                    vibrobed::output::human_bytes(bytes)
                );
            }
            let out = match out {
                Some(out) => out,
                None => {
                    let (dir, note) =
                        vibrobed::run::fresh_out(std::path::Path::new("runs"), &file)?;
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
        Command::Resume { dir, set, go } => {
            let opts = go.options(dir.clone())?;
            let summary = vibrobed::run::resume_with(&dir, &opts, &set)?;
            finish(&summary, &dir, false)
        }
        Command::Sweep(a) => sweep(a),
        Command::Adapters => {
            let all = vibrobed::gpu::adapters();
            if all.is_empty() {
                vibrobed::say!(
                    "no adapters on {:?}; {}",
                    vibrobed::gpu::backends(),
                    vibrobed::gpu::INSTALL_HINT
                );
            }
            for info in all {
                vibrobed::say!("{}", vibrobed::gpu::describe(&info));
            }
            Ok(())
        }
        Command::Bench {
            backend,
            adapter,
            sizes,
            budget,
            ensemble,
        } => {
            let gpu = match backend {
                Backend::Cpu => None,
                Backend::Gpu => Some(vibrobed::gpu::GpuContext::open(adapter.as_deref())?),
                Backend::Auto => vibrobed::gpu::GpuContext::open(adapter.as_deref()).ok(),
            };
            if let Some(replicas) = ensemble {
                if replicas == 0 {
                    anyhow::bail!("--ensemble = 0: must be at least 1");
                }
                bench::ensemble(gpu.as_ref(), replicas, 20_000, 2000);
                return Ok(());
            }
            if !(budget.is_finite() && budget >= 1e4) {
                anyhow::bail!(
                    "--budget = {budget}: give at least 1e4 particle-steps per bed and repetition"
                );
            }
            if let Some(&n) = sizes.iter().find(|&&n| n < bench::MIN_SIZE) {
                anyhow::bail!(
                    "--sizes: {n} particles: each bed must hold at least {} (the bench scales \
                     Mixture A's 25 mm cell by N/1000, and below that the cell is a few particles wide)",
                    bench::MIN_SIZE
                );
            }
            let sizes = if !sizes.is_empty() {
                sizes
            } else if gpu.is_some() {
                vec![1000, 10_000, 100_000, 1_000_000]
            } else {
                vec![1000, 10_000, 100_000]
            };
            vibrobed::say!(
                "machine: {} logical CPUs, rayon threads {}",
                std::thread::available_parallelism()
                    .map(|n| n.get())
                    .unwrap_or(1),
                rayon::current_num_threads()
            );
            if let Some(ctx) = &gpu {
                vibrobed::say!("gpu: {}", vibrobed::gpu::describe(&ctx.info));
            }
            drop(gpu);
            for &n in &sizes {
                for shaken in [false, true] {
                    if backend != Backend::Cpu {
                        if let Ok(r) = bench::bench_gpu(adapter.as_deref(), n, shaken, budget) {
                            vibrobed::say!("{}", bench::format_result(&r));
                        }
                    }
                    vibrobed::say!(
                        "{}",
                        bench::format_result(&bench::bench_cpu(n, shaken, budget))
                    );
                }
            }
            vibrobed::say!("Mixture A, 1000 particles, shaken, with air against vacuum:");
            let mut backends = vec![false];
            if backend != Backend::Cpu {
                backends.insert(0, true);
            }
            for gpu in backends {
                let steps = if gpu { 2000 } else { 20_000 };
                if let Ok((air, vacuum, share)) = bench::bench_air(gpu, adapter.as_deref(), steps) {
                    vibrobed::say!(
                        "{:<4} with air {:.3e} particle-steps/s, vacuum {:.3e}: the gas takes {:.0} % of a step",
                        air.backend,
                        air.particle_steps_per_second,
                        vacuum.particle_steps_per_second,
                        100.0 * share
                    );
                }
            }
            Ok(())
        }
    }
}
