//! `vibrobed sweep`: a phase diagram in process (CPU threads or GPU ensembles), as jobs, or
//! merged from jobs.

use super::SweepArgs;
use anyhow::Result;
use vibrobed::app::run::prepare;
use vibrobed::app::sweep::MAX_MEMBERS;
use vibrobed::host::threads::logical_cpus;
use vibrobed::sim::backend::Backend;

/// The sweep's plan: its base scenario (duration applied), its frequencies and Γ values and
/// every member, checked.
struct Plan {
    base: vibrobed::common::scenario::Scenario,
    freqs: Vec<f64>,
    gammas: Vec<f64>,
    members: Vec<vibrobed::app::sweep::Member>,
}

pub fn sweep(a: SweepArgs) -> Result<()> {
    if let Some(dir) = &a.collect {
        let results = vibrobed::app::sweep::collect(dir)?;
        vibrobed::say!(
            "{} members merged into {} and {}",
            results.len(),
            dir.join("sweep.csv").display(),
            dir.join("phase-diagram.png").display()
        );
        return Ok(());
    }
    let plan = plan(&a)?;
    if let Some(dir) = &a.emit_jobs {
        return emit(&a, dir, &plan);
    }
    run_in_process(&a, &plan)
}

/// The plan from the arguments: the scenario, the ranges, the replicas, each checked.
fn plan(a: &SweepArgs) -> Result<Plan> {
    use vibrobed::app::sweep;
    let file = a
        .file
        .as_ref()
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
    let model = prepare(file, a.duration)?;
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
    let members = sweep::members(&base, &freqs, &gammas, a.replicas);
    sweep::validate_members(&base, &members)?;
    Ok(Plan {
        base,
        freqs,
        gammas,
        members,
    })
}

/// `--emit-jobs DIR`: one scenario a member, jobs.txt and a Slurm array, nothing run.
fn emit(a: &SweepArgs, dir: &std::path::Path, plan: &Plan) -> Result<()> {
    // each job runs one bed: on the CPU unless the sweep asks for the GPU
    let backend = if Backend::from(a.backend) == Backend::Gpu {
        "gpu"
    } else {
        "cpu"
    };
    vibrobed::app::sweep::emit_jobs(dir, &plan.base, &plan.members, backend)?;
    vibrobed::say!(
        "{} members: scenarios in {}, one command per line in {} (GNU parallel), a Slurm job array in {}; merge with `vibrobed sweep --collect {}`",
        plan.members.len(),
        dir.join("points").display(),
        dir.join("jobs.txt").display(),
        dir.join("sweep.slurm").display(),
        dir.display()
    );
    Ok(())
}

/// The bar of the members' shaking (`steps` member-steps each), hidden when `quiet`.
fn progress_bar(quiet: bool, members: usize, steps: u64) -> indicatif::ProgressBar {
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(members as u64 * steps)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{bar:40}} {{percent}} % of {members} members' shaking | ETA {{eta}}"
        ))
        .expect("a valid template"),
    );
    bar
}

/// Where the members ran, in words: the GPU's ensembles or the CPU threads.
fn where_run(
    gpu: Option<&vibrobed::gpu::GpuContext>,
    base: &vibrobed::common::scenario::Scenario,
    members: usize,
    threads: usize,
) -> String {
    match gpu {
        Some(ctx) => {
            let per = vibrobed::app::sweep::ensemble::capacity(
                ctx,
                &vibrobed::common::model::Model::new(base),
            );
            let groups = members.div_ceil(per);
            format!(
                "the GPU ({}) as {groups} ensemble{} of up to {per} beds",
                vibrobed::gpu::describe(&ctx.info),
                if groups == 1 { "" } else { "s" }
            )
        }
        None => format!("{threads} CPU threads"),
    }
}

/// The members not yet in `out`'s sweep.csv run here (CPU threads or GPU ensembles), the
/// table written in the plan's order.
fn run_in_process(a: &SweepArgs, plan: &Plan) -> Result<()> {
    let (base, all) = (&plan.base, &plan.members);
    // one sweep in a folder at a time: held until sweep.csv is written
    let _lock = vibrobed::io::lock::lock(&a.out, "the sweep")?;
    let done = vibrobed::app::sweep::continue_from(&a.out, base, all, a.overwrite)?;
    let members = vibrobed::app::sweep::to_run(all, &done);
    if !done.is_empty() {
        eprintln!(
            "note: going on with the sweep in {}: {} of {} members are already in its sweep.csv",
            a.out.display(),
            done.len(),
            all.len()
        );
    }
    let gpu = vibrobed::host::engine::context(a.backend.into(), a.gpu.adapter.as_deref())?;
    let threads = a.threads.unwrap_or_else(logical_cpus);
    // the bar counts member-steps of shaking (settling has no known length)
    let steps =
        (base.time.duration / vibrobed::common::model::Model::new(base).delta_t).ceil() as u64;
    let bar = progress_bar(a.quiet, members.len(), steps);
    let start = std::time::Instant::now();
    // where no bar is drawn (a batch job's log, a pipe), a line as each member's shaking ends
    let lines = !a.quiet && !std::io::IsTerminal::is_terminal(&std::io::stderr());
    let shaken = std::sync::atomic::AtomicU64::new(0);
    let progress = |k: u64| {
        bar.inc(k);
        let before = shaken.fetch_add(k, std::sync::atomic::Ordering::Relaxed);
        let (was, now) = (before / steps.max(1), (before + k) / steps.max(1));
        if lines && now > was {
            eprintln!(
                "{now} of {} members shaken ({:.1} s)",
                members.len(),
                start.elapsed().as_secs_f64()
            );
        }
    };
    let outcome = vibrobed::app::sweep::run_rest(
        Some(&a.out),
        base,
        all,
        done,
        &members,
        gpu.as_ref(),
        threads,
        a.gpu.choice(),
        progress,
    );
    bar.finish_and_clear();
    let on = where_run(gpu.as_ref(), base, members.len(), threads);
    let vibrobed::app::sweep::Outcome {
        table: results,
        interrupted,
        failed,
    } = outcome?;
    if interrupted > 0 {
        vibrobed::common::stop::kept(format!(
            "{} of {} members in {}; run the same command again to go on",
            results.len(),
            all.len(),
            a.out.join("sweep.csv").display()
        ));
        anyhow::bail!(vibrobed::common::stop::Interrupted);
    }
    let points = plan.freqs.len() * plan.gammas.len();
    let plural = |n: usize| if n == 1 { "" } else { "s" };
    vibrobed::say!(
        "{} member{} ({points} point{} × {} replica{}) on {on} in {:.1} s; {} and {}",
        results.len(),
        plural(results.len()),
        plural(points),
        a.replicas,
        plural(a.replicas as usize),
        start.elapsed().as_secs_f64(),
        a.out.join("sweep.csv").display(),
        a.out.join("phase-diagram.png").display()
    );
    if !failed.is_empty() {
        for f in &failed {
            eprintln!("failed: {f}");
        }
        anyhow::bail!(
            "{} of {} members failed (state \"failed\" in {}, with the reason)",
            failed.len(),
            results.len(),
            a.out.join("sweep.csv").display()
        );
    }
    Ok(())
}
