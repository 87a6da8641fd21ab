use anyhow::Result;
use clap::Parser;
use cli::{Cli, Command};
use std::process::ExitCode;

mod cli;

fn main() -> ExitCode {
    vibrobed::host::gpu::give_loader_a_runtime_dir();
    let cli = Cli::parse();
    install_signal_handler();
    match real_main(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if vibrobed::common::stop::is_interrupted(&e) => {
            eprintln!("interrupted; kept: {}", vibrobed::common::stop::kept_text());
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
        if vibrobed::common::stop::INTERRUPT.swap(true, Ordering::SeqCst) {
            eprintln!(
                "second signal: stopping at once; kept: {}",
                vibrobed::common::stop::kept_text()
            );
            std::process::exit(130);
        }
        eprintln!("signal: stopping at the next record (a second signal stops at once)");
    });
}

fn real_main(cli: Cli) -> Result<()> {
    use cli::commands;
    match cli.command {
        Command::Check { file } => commands::check(&file),
        Command::Render {
            dir,
            overlay,
            arrows,
            scale,
            trail,
            average,
            backend,
        } => {
            let opts = vibrobed::io::export::RenderOptions {
                scale,
                overlay: overlay.into(),
                arrows,
                trail,
                average,
                backend: backend.into(),
            };
            commands::render(&dir, &opts)
        }
        Command::Report {
            emit_jobs: Some(dir),
            cases,
            seeds,
            scenarios,
            ..
        } => commands::report_jobs(&cases, &scenarios, seeds, &dir),
        Command::Report { cases, out, .. } => {
            let n = vibrobed::app::report::report(&cases, &out)?;
            vibrobed::say!("{n} cases in {}", out.display());
            Ok(())
        }
        Command::Analyze { dir } => commands::analyze(&dir),
        Command::Export { dir } => commands::export(&dir),
        Command::Run {
            file,
            out,
            overwrite,
            frames,
            go,
        } => commands::run_file(&file, out, overwrite, frames, go),
        Command::Resume { dir, set, go } => commands::resume(&dir, &set, go),
        Command::Sweep(a) => cli::sweep::sweep(a),
        Command::Adapters => commands::adapters(),
        Command::Bench(args) => {
            if args.profile {
                cli::bench::profile(args.backend.into(), args.sizes, args.budget)
            } else {
                cli::bench::bench(&args)
            }
        }
    }
}
