//! `vibrobed sweep`: a phase diagram in process (CPU threads or GPU ensembles), as jobs, or
//! merged from jobs.

use super::SweepArgs;
use anyhow::Result;
use vibrobed::app::run::prepare;
use vibrobed::app::sweep::MemberResult;
use vibrobed::app::sweep::MAX_MEMBERS;
use vibrobed::sim::backend::Backend;

pub fn sweep(a: SweepArgs) -> Result<()> {
    use vibrobed::app::sweep;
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
    sweep::validate_members(&base, members)?;
    if let Some(dir) = a.emit_jobs {
        // each job runs one bed: on the CPU unless the sweep asks for the GPU
        let backend = if Backend::from(a.backend) == Backend::Gpu {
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
    // one sweep in a folder at a time: held until sweep.csv is written
    let _lock = vibrobed::io::lock::lock(&a.out, "the sweep")?;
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
    let gpu = vibrobed::sim::backend::context(a.backend.into(), a.gpu.adapter.as_deref())?;
    let threads = a.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    // the bar counts member-steps of shaking (settling has no known length)
    let steps =
        (base.time.duration / vibrobed::base::model::Model::new(&base).delta_t).ceil() as u64;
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
    let choice = a.gpu.choice();
    let results = sweep::run_members_on(gpu.as_ref(), &base, &members, threads, choice, progress);
    let on = match &gpu {
        Some(ctx) => {
            let per = vibrobed::app::sweep::ensemble::capacity(
                ctx,
                &vibrobed::base::model::Model::new(&base),
            );
            let groups = members.len().div_ceil(per);
            format!(
                "the GPU ({}) as {groups} ensemble{} of up to {per} beds",
                vibrobed::gpu::describe(&ctx.info),
                if groups == 1 { "" } else { "s" }
            )
        }
        None => format!("{threads} CPU threads"),
    };
    bar.finish_and_clear();
    let mut finished = done;
    let (mut interrupted, mut failed) = (0, Vec::new());
    for (m, r) in members.iter().zip(results) {
        match r {
            Ok(r) => finished.push(r),
            Err(e) if vibrobed::base::stop::is_interrupted(&e) => interrupted += 1,
            // a member whose bed failed is reported as failed, with why
            Err(e) => {
                let reason = format!("{e:#}");
                failed.push(reason.clone());
                finished.push(MemberResult::failed(m.clone(), reason));
            }
        }
    }
    // sweep.csv in the order of the plan
    finished.sort_by_key(|r| all.iter().position(|m| *m == r.member));
    let results = finished;
    sweep::finish(&a.out, &results)?;
    if interrupted > 0 {
        vibrobed::base::stop::kept(format!(
            "{} of {} members in {}; run the same command again to go on",
            results.len(),
            all.len(),
            a.out.join("sweep.csv").display()
        ));
        anyhow::bail!(vibrobed::base::stop::Interrupted);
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
