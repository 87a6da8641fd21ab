//! The command line: clap's definitions of every command and its options.

use anyhow::Result;
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use vibrobed::sim::backend::{parse_workgroup, Backend, GpuChoice, GpuStepArg};

/// `--backend`: a GPU adapter when there is one (auto), a GPU or fail (gpu), the CPU (cpu).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BackendArg {
    /// A GPU adapter when there is one, else the CPU (with a notice).
    Auto,
    /// A GPU adapter, or an error saying what to install.
    Gpu,
    /// The CPU reference path.
    Cpu,
}

impl From<BackendArg> for Backend {
    fn from(b: BackendArg) -> Backend {
        match b {
            BackendArg::Auto => Backend::Auto,
            BackendArg::Gpu => Backend::Gpu,
            BackendArg::Cpu => Backend::Cpu,
        }
    }
}

/// `--gpu-step`: which GPU executor advances the beds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum StepArg {
    /// The fused step where a bed fits it (at most 16384 particles a bed and the storage
    /// buffers it binds within the adapter's limit), else the passes.
    Auto,
    /// One workgroup a bed, many steps a dispatch; an error where a bed does not fit.
    Fused,
    /// A dispatch a pass, several a step (any bed size).
    Passes,
}

impl From<StepArg> for GpuStepArg {
    fn from(s: StepArg) -> GpuStepArg {
        match s {
            StepArg::Auto => GpuStepArg::Auto,
            StepArg::Fused => GpuStepArg::Fused,
            StepArg::Passes => GpuStepArg::Passes,
        }
    }
}
use vibrobed::app::run::{positive_seconds, RunOptions};

pub mod bench;
pub mod commands;
pub mod sweep;

/// DEM simulator of vertically vibrated particle beds (glass/bronze mixtures in a shaken cell).
#[derive(Parser)]
#[command(
    name = "vibrobed",
    version = concat!(env!("CARGO_PKG_VERSION"), " (results ", env!("VIBROBED_RESULTS"), ")"),
    after_help = "Examples:\n  vibrobed check scenarios/mixture-a.toml\n  vibrobed run scenarios/mixture-a.toml --out runs/mixture-a --duration 0.2\n  vibrobed run scenarios/mixture-a.toml --out runs/long --duration 10 --checkpoint-every 1\n  vibrobed resume runs/long\n  vibrobed sweep scenarios/mixture-a.toml --frequency 20:40:10 --gamma 2:4:1 --replicas 2 --duration 1\n  vibrobed adapters\n  vibrobed bench --backend cpu"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum OverlayArg {
    None,
    /// Void fraction ε.
    Eps,
    /// Gas pressure.
    Pressure,
}

/// The GPU's choices, as `run`, `resume`, `sweep` and `bench` take them.
#[derive(clap::Args)]
pub struct GpuArgs {
    /// GPU adapter: part of its name, as `vibrobed adapters` prints it (default: WGPU_ADAPTER_NAME, else the default adapter).
    #[arg(long)]
    pub adapter: Option<String>,
    /// GPU executor: fused (one workgroup a bed, many steps a dispatch), passes (a dispatch a pass), or auto (fused where each bed fits: at most 16384 particles; `bench` times both side by side).
    #[arg(long, value_enum, default_value = "auto")]
    pub gpu_step: StepArg,
    /// Invocations of a fused GPU workgroup: 64, 128, 256, 512 or 1024 where the adapter allows (default 256); the results do not depend on it.
    #[arg(long, value_name = "N", value_parser = parse_workgroup)]
    pub gpu_workgroup: Option<u32>,
}

impl GpuArgs {
    /// The executor and workgroup chosen.
    pub fn choice(&self) -> GpuChoice {
        GpuChoice {
            step: self.gpu_step.into(),
            workgroup: self.gpu_workgroup,
        }
    }
}

impl From<OverlayArg> for vibrobed::io::render::Overlay {
    fn from(o: OverlayArg) -> Self {
        match o {
            OverlayArg::None => Self::None,
            OverlayArg::Eps => Self::VoidFraction,
            OverlayArg::Pressure => Self::Pressure,
        }
    }
}

/// What `run` and `resume` share.
#[derive(clap::Args)]
pub struct RunArgs {
    /// Compute backend (for `resume`, auto takes the checkpoint's).
    #[arg(long, value_enum, default_value = "auto")]
    pub backend: BackendArg,
    #[command(flatten)]
    pub gpu: GpuArgs,
    /// Simulated seconds to run after settling (overrides time.duration; `resume` may lengthen a run).
    #[arg(long, allow_hyphen_values = true)]
    pub duration: Option<f64>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// CPU threads of the run (default: RAYON_NUM_THREADS, else one per logical CPU); the results do not depend on it; run.json records it.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Write a checkpoint (OUT/checkpoint.bin) every this many simulated seconds (for `resume`, default: the run's own); Ctrl-C always writes one.
    #[arg(long, allow_hyphen_values = true, value_name = "SECONDS")]
    pub checkpoint_every: Option<f64>,
    /// Stop at this simulated time, writing a checkpoint, as Ctrl-C would (`vibrobed resume` goes on).
    #[arg(long, allow_hyphen_values = true, value_name = "SECONDS")]
    pub stop_at: Option<f64>,
}

impl RunArgs {
    pub fn options(self, out: PathBuf) -> Result<RunOptions> {
        positive_seconds("--checkpoint-every", self.checkpoint_every)?;
        positive_seconds("--stop-at", self.stop_at)?;
        Ok(RunOptions {
            out,
            duration: self.duration,
            progress: !self.quiet,
            backend: self.backend.into(),
            gpu: self.gpu.choice(),
            adapter: self.gpu.adapter,
            checkpoint_every: self.checkpoint_every,
            stop_at: self.stop_at,
            overwrite: false,
            threads: self.threads,
        })
    }
}

#[derive(Subcommand)]
pub enum Command {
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
        /// Also render the frames, the animation and series.png and .svg when the run ends (as `vibrobed render`).
        #[arg(long)]
        frames: bool,
        #[command(flatten)]
        go: RunArgs,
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
        go: RunArgs,
    },
    /// Run a phase diagram: every (f, Γ) point, R replicas each; write sweep.csv and phase-diagram.png.
    #[command(
        after_help = "Examples:\n  vibrobed sweep scenarios/mixture-a.toml --frequency 10:60:5 --gamma 1:5:0.5 --replicas 2 --duration 2 --out runs/sweep\n  vibrobed sweep scenarios/mixture-a.toml --frequency 10:60:5 --gamma 1:5:0.5 --replicas 4 --backend gpu   (every member in one GPU ensemble)\n  vibrobed sweep scenarios/mixture-a.toml --frequency 20:40:10 --gamma 2:4:1 --emit-jobs runs/sweep-jobs\n  (cd runs/sweep-jobs && sbatch sweep.slurm)   # or: parallel < jobs.txt\n  vibrobed sweep --collect runs/sweep-jobs"
    )]
    Sweep(SweepArgs),
    /// Draw a run's snapshots: frames/frame-NNNNNN.png, animation.gif (and .mp4 with ffmpeg), series.png and .svg, averaged/average-NNNNNN.png and .svg.
    #[command(
        after_help = "Examples:\n  vibrobed render runs/latest\n  vibrobed render runs/latest --overlay eps --arrows\n  vibrobed render runs/latest --scale 40"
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
        /// Frames' pixels per millimetre (0, the default: the smallest particle 10 px across, the
        /// container at least 600 px across).
        #[arg(
            long,
            value_name = "PX_PER_MM",
            default_value_t = 0.0,
            allow_hyphen_values = true
        )]
        scale: f64,
        /// Snapshots of the tracer's trail.
        #[arg(long, default_value_t = 20)]
        trail: usize,
        /// Snapshots per time-averaged picture (averaged/average-NNNNNN.png).
        #[arg(long, default_value_t = 10)]
        average: usize,
        /// Draw with a wgpu render pass (auto: when there is an adapter) or the CPU rasteriser.
        #[arg(long, value_enum, default_value = "auto")]
        backend: BackendArg,
    },
    /// Measure the seed's phenomena from a run's records: RUN_DIR/analysis.json (segregation, intensity of segregation, profiles, convection rolls, surface heap and tilt, flight and void layers, chambers, air) and pictures in RUN_DIR/analysis/. The run needs output.strobe = true (docs/analysis.md).
    #[command(
        after_help = "Example:\n  vibrobed run scenarios/mixture-a.toml --out runs/a --duration 0.5\n  vibrobed analyze runs/a\n  (scenarios/mixture-a.toml writes strobe/ once a cycle; another scenario needs [output] strobe = true)"
    )]
    Analyze {
        /// A run's output folder (with series.csv, strobe/ and, with air, snapshots/ and their gas grids).
        dir: PathBuf,
    },
    /// Write a run's snapshots for ParaView (vtk/*.vtp, *.vti, *.pvd) and OVITO (dump.lammpstrj).
    #[command(after_help = "Example:\n  vibrobed export runs/latest")]
    Export {
        /// A run's output folder.
        dir: PathBuf,
    },
    /// docs/results.md from runs of the paper's cases (one folder per case and its -vacuum twin,
    /// `<case>.seedK` for seed K), judged phenomenon by phenomenon; the runs kept by an earlier
    /// report (`<out stem>/runs/`) are judged with them.
    #[command(
        after_help = "Examples:\n  for f in scenarios/*.toml; do vibrobed run $f --out cases/$(basename $f .toml) --duration 1; done\n  vibrobed report cases --out docs/results.md\n  vibrobed report cases --seeds 6 --emit-jobs jobs    (the runs still lacking, as jobs)\n  parallel -j 2 < jobs/jobs.txt   (or: sbatch jobs/report.slurm), then vibrobed report cases"
    )]
    Report {
        /// Folder of run folders named after the scenario files.
        cases: PathBuf,
        /// The Markdown file to write; its pictures go beside it, in a folder of the same stem.
        #[arg(long, default_value = "docs/results.md")]
        out: PathBuf,
        /// With --emit-jobs: the seeds each case and its vacuum twin are to have.
        #[arg(long, requires = "emit_jobs")]
        seeds: Option<u32>,
        /// Write the runs CASES still lacks for --seeds (finished and failed runs kept, stopped
        /// ones resumed) as jobs into this folder (jobs.txt for GNU parallel, report.slurm),
        /// instead of the report.
        #[arg(long, value_name = "DIR", requires = "seeds")]
        emit_jobs: Option<PathBuf>,
        /// The scenario files of the cases (with --emit-jobs).
        #[arg(long, default_value = "scenarios")]
        scenarios: PathBuf,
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
    Bench(BenchArgs),
}

/// `vibrobed bench`'s arguments.
#[derive(clap::Args)]
pub struct BenchArgs {
    /// cpu: the CPU alone; gpu (or auto with an adapter): the GPU and the CPU side by side.
    #[arg(long, value_enum, default_value = "cpu")]
    pub backend: BackendArg,
    #[command(flatten)]
    pub gpu: GpuArgs,
    /// Bed sizes (particle counts, at least 50 each), comma-separated [default: 1000,10000,100000, and 1000000 with a GPU].
    #[arg(long, value_delimiter = ',')]
    pub sizes: Vec<u32>,
    /// Particle-steps to time per bed and repetition.
    #[arg(long, default_value_t = 2e7, allow_hyphen_values = true)]
    pub budget: f64,
    /// Instead: REPLICAS Mixture A beds as one ensemble against the same one after another
    /// (GPU: --ensemble-steps each, CPU: 20000), as `cargo bench --bench ensemble`.
    #[arg(long, value_name = "REPLICAS")]
    pub ensemble: Option<u32>,
    /// Steps each bed of a GPU ensemble takes (with --ensemble).
    #[arg(long, value_name = "STEPS", default_value_t = 2000)]
    pub ensemble_steps: u64,
    /// Time the GPU alone: no CPU rows, no CPU ensemble.
    #[arg(long)]
    pub gpu_only: bool,
    /// Leave out the last comparison (1000 particles shaken with air against vacuum).
    #[arg(long)]
    pub no_air: bool,
    /// Instead: where the CPU's time goes: µs per pass per step on the settled, the shaken
    /// and the shaken bed with air (--sizes, default 1000; --budget particle-steps each)
    /// and on the bed a run shakes (the shipped Mixture A filled and settled as `run` does,
    /// 0.1 s into its shaking), with, on a team of threads, the lead's and the other
    /// threads' waits at each pass's barriers (µs per step); then a 0.05 s run of Mixture A
    /// split into settling, stepping and records. Example: `vibrobed bench --profile`.
    #[arg(long, conflicts_with = "ensemble")]
    pub profile: bool,
}

/// `vibrobed sweep`'s arguments.
#[derive(clap::Args)]
pub struct SweepArgs {
    /// Scenario file (TOML); not needed with --collect.
    pub file: Option<PathBuf>,
    /// Frequencies START:STOP:STEP, Hz (inclusive).
    #[arg(long)]
    pub frequency: Option<String>,
    /// Γ values START:STOP:STEP (inclusive).
    #[arg(long)]
    pub gamma: Option<String>,
    /// Replicas per point (seeds seed, seed + 1, …).
    #[arg(long, default_value_t = 1)]
    pub replicas: u32,
    /// Simulated seconds per member after settling (overrides time.duration).
    #[arg(long, allow_hyphen_values = true)]
    pub duration: Option<f64>,
    /// Output folder.
    #[arg(long, default_value = "runs/sweep")]
    pub out: PathBuf,
    /// Members running at once on the CPU backend (default: the logical CPUs).
    #[arg(long)]
    pub threads: Option<usize>,
    /// gpu: every member of the sweep in ensembles on one GPU (replicas advance in the same
    /// dispatches); cpu: members in parallel, one per thread; auto: the GPU when there is a
    /// hardware adapter.
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    pub backend: BackendArg,
    #[command(flatten)]
    pub gpu: GpuArgs,
    /// Write one scenario per member, jobs.txt and a Slurm job array into this folder instead of running.
    #[arg(long, value_name = "DIR")]
    pub emit_jobs: Option<PathBuf>,
    /// Merge the runs of an emitted sweep in DIR into DIR/sweep.csv and DIR/phase-diagram.png.
    #[arg(long, value_name = "DIR")]
    pub collect: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Replace a different sweep already in --out (the same sweep, interrupted, is continued).
    #[arg(long)]
    pub overwrite: bool,
}
