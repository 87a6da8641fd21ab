//! `vibrobed resume`: a run going on from its checkpoint.

use super::*;
use crate::app::RESULTS;

/// `vibrobed resume`: goes on from `RUN_DIR/checkpoint.bin`. `opts.duration` may lengthen the
/// run; `opts.backend` auto takes the checkpoint's backend; `opts.checkpoint_every` None keeps
/// the checkpoint's cadence.
pub fn resume(dir: &Path, opts: &RunOptions) -> Result<RunSummary> {
    resume_with(dir, opts, &[])
}

/// [`resume`] with the checkpoint's scenario changed by `sets` ([`with_sets`]: `resume --set`);
/// the checkpoints written from here on carry the change.
pub fn resume_with(dir: &Path, opts: &RunOptions, sets: &[String]) -> Result<RunSummary> {
    Threads::new(opts.threads, "--threads")?.run(|| resume_here(dir, opts, sets))
}

fn resume_here(dir: &Path, opts: &RunOptions, sets: &[String]) -> Result<RunSummary> {
    if !dir.is_dir() {
        bail!(
            "{}: no such folder (give the --out folder of a run)",
            dir.display()
        );
    }
    let _lock = lock(dir, "the resume")?;
    let (ck, model) = checkpoint_to_go_on(dir, opts, sets)?;
    let run = ck.run.clone();
    let backend = match opts.backend {
        Backend::Auto => run.backend.parse().map_err(|e: String| anyhow!(e))?,
        b => b,
    };
    let engine = backend::engine(
        &model,
        ck.state.particles.clone(),
        backend,
        opts.adapter.as_deref(),
        opts.gpu,
    )?;
    write_start_json(dir, &model, backend_name(backend), Start::Running)?;
    let mut sim = Simulation::new(model, engine);
    sim.engine.restore(&ck.state);
    sim.step = run.step;
    let same = sim.engine.backend() == run.backend
        && (run.backend == "cpu" || sim.engine.device() == run.device);
    if !same {
        eprintln!(
            "note: the checkpoint was written on {} ({}); going on on {} ({}), so the run will not be \
             bit-identical to an uninterrupted one",
            run.backend,
            run.device,
            sim.engine.backend(),
            sim.engine.device()
        );
    }
    if let Some(theirs) = run.results.as_deref().filter(|&r| r != RESULTS) {
        eprintln!(
            "note: the checkpoint was written by an engine whose results differ from this one's \
             (results {theirs}; this vibrobed's are {RESULTS}): the run goes on, but what it \
             records from here on is another engine's than what it recorded before"
        );
    }
    // a run stopped while settling has no series yet
    let series = if sim.model.scenario.output.series && run.settling.is_none() {
        let p = dir.join("series.csv");
        Some(SeriesWriter::append(&p, run.series_bytes).with_context(|| {
            format!(
                "cannot go on with {} (the checkpoint's series, {} bytes long)",
                p.display(),
                run.series_bytes
            )
        })?)
    } else {
        None
    };
    let snaps = dir.join("snapshots");
    std::fs::create_dir_all(&snaps)
        .with_context(|| format!("cannot create {}", snaps.display()))?;
    let drive = Driver::resumed(
        &sim.model,
        run.settling.clone(),
        sim.step,
        run.settle_time,
        run.t,
    );
    let every = opts.checkpoint_every.or(run.checkpoint_every);
    let mut files = Files::new(dir, series, run.settled, run.wall_seconds, every);
    files.n_snap = run.snapshots;
    files.n_strobe = run.strobes;
    files.last_checkpoint = Some(run.t);
    let mut opts = opts.clone();
    opts.out = dir.to_path_buf();
    go(sim, drive, files, &opts)
}

/// How far a folder's records reach, s after settling, and which record says so: run.json's
/// simulated time, or the last snapshot or strobe snapshot on disk; None when it holds none.
fn recorded_end(dir: &Path) -> Option<(f64, String)> {
    let mut best: Option<(f64, String)> = None;
    let mut take = |t: f64, what: String| {
        if t.is_finite() && best.as_ref().is_none_or(|b| t > b.0) {
            best = Some((t, what));
        }
    };
    if let Ok(text) = std::fs::read_to_string(dir.join("run.json")) {
        if let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) {
            if let Some(t) = v["simulated_seconds"].as_f64() {
                take(t, "its run.json".into());
            }
        }
    }
    for sub in ["snapshots", "strobe"] {
        let last = std::fs::read_dir(dir.join(sub))
            .into_iter()
            .flatten()
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| {
                let n = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
                (n.starts_with("snapshot-") || n.starts_with("strobe-")) && n.ends_with(".csv")
            })
            .max();
        if let Some(p) = last {
            if let Ok(snap) = Snapshot::read(&p) {
                take(snap.t, p.display().to_string());
            }
        }
    }
    best
}

/// The checkpoint of the run in `dir` and the model to go on with: read, its duration
/// replaced by `--duration` or `--set time.duration` before it is validated, `sets` applied
/// (the base's motion kept where the run shakes), and refused where the resume would end
/// before the folder's records do.
fn checkpoint_to_go_on(
    dir: &Path,
    opts: &RunOptions,
    sets: &[String],
) -> Result<(Checkpoint, Model)> {
    let path = checkpoint::path(dir);
    if !path.exists() {
        bail!(
            "{} has no checkpoint ({}): run with --checkpoint-every, or stop a run with Ctrl-C, to have one",
            dir.display(),
            checkpoint::FILE
        );
    }
    positive_seconds("--duration", opts.duration)?;
    // what the folder holds already: a resume must not end before it (it would cut it)
    let recorded = recorded_end(dir);
    // a duration given now replaces the checkpoint's before it is validated, so a checkpoint
    // whose duration no longer validates can still be continued
    let duration = opts.duration.map(|d| ("--duration", d)).or_else(|| {
        sets.iter().rev().find_map(|s| {
            let (k, v) = s.split_once('=')?;
            (k.trim() == "time.duration")
                .then(|| v.trim().parse::<f64>().ok())
                .flatten()
                .map(|d| ("--set time.duration", d))
        })
    });
    let (ck, mut model) = Checkpoint::read_with(&path, |s| {
        if let Some((flag, d)) = duration {
            s.time.duration = d;
            s.validate()
                .map_err(|e| anyhow!("{flag} = {}: {e}", Num(d)))?;
        }
        Ok(())
    })
    .map_err(|e| {
        if duration.is_none() && format!("{e:#}").contains("time.duration") {
            e.context("give the resume a --duration (or --set time.duration=…) that validates")
        } else {
            e
        }
    })?;
    let run = ck.run.clone();
    if let Some((flag, d)) = duration {
        if d < run.t {
            bail!(
                "{flag} = {}: the checkpoint is already at t = {:.6} s; give a longer duration",
                Num(d),
                run.t
            );
        }
    }
    if !sets.is_empty() {
        let before = model.clone();
        model = with_sets(&model, sets)?;
        if run.settling.is_none() {
            model = with_motion_kept(&before, model, run.t)?;
        }
    }
    if let Some((end, what)) = recorded {
        let d = model.scenario.time.duration;
        if d + 0.5 * model.delta_t < end {
            bail!(
                "{}: {what} reaches t = {end:.6} s, and this resume would end at t = {} s, cutting the \
                 run's records short; give --duration {end:.6} or more (or run again into a new folder)",
                dir.display(),
                Num(d)
            );
        }
    }
    Ok((ck, model))
}
