use anyhow::Result;
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;
use vibrobed::bench;
use vibrobed::run::{prepare, run, RunOptions};
use vibrobed::scenario::Scenario;

/// DEM simulator of vertically vibrated particle beds (glass/bronze mixtures in a shaken cell).
#[derive(Parser)]
#[command(
    name = "vibrobed",
    version,
    after_help = "Examples:\n  vibrobed check scenarios/mixture-a.toml\n  vibrobed run scenarios/mixture-a.toml --out runs/mixture-a --duration 0.2\n  vibrobed bench --backend cpu"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
enum Backend {
    Cpu,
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
        after_help = "Example:\n  vibrobed run scenarios/mixture-a.toml --out runs/mixture-a --duration 0.5"
    )]
    Run {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "runs/latest")]
        out: PathBuf,
        /// Compute backend.
        #[arg(long, value_enum, default_value = "cpu")]
        backend: Backend,
        /// Simulated seconds to run after settling (overrides time.duration).
        #[arg(long)]
        duration: Option<f64>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Particle-steps per second for the settled and the shaken Mixture A bed.
    #[command(after_help = "Example:\n  vibrobed bench --backend cpu --sizes 1000,10000")]
    Bench {
        #[arg(long, value_enum, default_value = "cpu")]
        backend: Backend,
        /// Bed sizes (particle counts), comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "1000,10000,100000")]
        sizes: Vec<u32>,
        /// Particle-steps to time per bed.
        #[arg(long, default_value_t = 2e7)]
        budget: f64,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match real_main(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn real_main(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Check { file } => {
            let scenario = Scenario::load(&file)?;
            let model = vibrobed::model::Model::new(&scenario);
            println!("{}: valid", file.display());
            print!("{}", model.report());
            Ok(())
        }
        Command::Run {
            file,
            out,
            backend: _,
            duration,
            quiet,
        } => {
            let model = prepare(&file, duration)?;
            let n = model.scenario.particles.count;
            let summary = run(
                model,
                &RunOptions {
                    out: out.clone(),
                    duration,
                    progress: !quiet,
                },
            )?;
            println!(
                "{} particles, settled {:.3} s, {} steps in {:.2} s ({:.3e} particle-steps/s); outputs in {}",
                n,
                summary.settle_time,
                summary.steps,
                summary.wall_seconds,
                summary.particle_steps_per_second,
                out.display()
            );
            Ok(())
        }
        Command::Bench {
            backend: _,
            sizes,
            budget,
        } => {
            println!(
                "machine: {} logical CPUs, rayon threads {}",
                std::thread::available_parallelism()
                    .map(|n| n.get())
                    .unwrap_or(1),
                rayon::current_num_threads()
            );
            for &n in &sizes {
                for shaken in [false, true] {
                    let r = bench::bench_cpu(n, shaken, budget);
                    println!("{}", bench::format_result(&r));
                }
            }
            Ok(())
        }
    }
}
