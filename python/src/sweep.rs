//! `sweep`: a phase diagram from Python, run as `vibrobed sweep` runs it.

use crate::{runtime_error, value_error, PyScenario};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::Receiver;
use std::sync::Mutex;
use vibrobed::app::sweep::{self as plan, Member, MemberResult};
use vibrobed::common::scenario::Scenario;
use vibrobed::host::threads::{logical_cpus, MOST_THREADS};
use vibrobed::sim::backend::{Backend, GpuStepArg};

/// Runs every (frequency, Γ) point `replicas` times (seeds base, base + 1, …), on CPU threads
/// or as GPU ensembles; writes sweep.csv and the phase diagram into `out` when given; returns
/// the sweep table as a dict of lists. Ctrl-C stops the members running, keeps the finished
/// ones in `out` and raises KeyboardInterrupt. `out` follows `vibrobed sweep --out`'s rules: a
/// folder holding the same sweep goes on from its sweep.csv, one holding another sweep is
/// refused unless `overwrite`.
#[pyfunction]
#[pyo3(signature = (scenario, frequencies, gammas, replicas = 1, duration = None, backend = "cpu", threads = None, out = None, overwrite = false, progress = None))]
#[allow(clippy::too_many_arguments)]
pub fn sweep<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    frequencies: Vec<f64>,
    gammas: Vec<f64>,
    replicas: i64,
    duration: Option<f64>,
    backend: &str,
    threads: Option<i64>,
    out: Option<PathBuf>,
    overwrite: bool,
    progress: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let backend: Backend = backend
        .parse()
        .map_err(|e: String| PyValueError::new_err(e.replace("--backend", "backend")))?;
    let threads = threads
        .map(|t| count_argument("threads", t, MOST_THREADS))
        .transpose()?;
    let (base, all) = plan_of(scenario, &frequencies, &gammas, replicas, duration)?;
    // one writer in `out` at a time (a CLI sweep or another Python one is refused by name)
    let _lock = out
        .as_deref()
        .map(|d| vibrobed::io::lock::lock(d, "the sweep"))
        .transpose()
        .map_err(runtime_error)?;
    // as `vibrobed sweep --out`: the same sweep goes on, another one is refused unless
    // `overwrite`
    let done = match &out {
        Some(dir) => plan::continue_from(dir, &base, &all, overwrite).map_err(continue_error)?,
        None => Vec::new(),
    };
    let members = plan::to_run(&all, &done);
    let threads = threads.unwrap_or_else(logical_cpus);
    let gpu = vibrobed::host::engine::context(backend, None).map_err(runtime_error)?;
    // the sweep on a thread of its own; this one waits with the GIL released and looks at
    // Python's signals ten times a second
    let (tx, rx) = std::sync::mpsc::channel();
    let rx = Mutex::new(rx);
    // the members' shaking so far, in member-steps, for `progress(done, total)`
    let per_member =
        vibrobed::common::cadence::Cadence::new(&vibrobed::common::model::Model::new(&base)).total;
    let total = per_member.saturating_mul(members.len() as u64);
    let shaken = AtomicU64::new(0);
    let tell = |done: u64| crate::tell(progress, done.min(total), total);
    tell(0)?;
    let outcome = std::thread::scope(|sc| -> PyResult<plan::Outcome> {
        let (base, all, members, gpu, shaken) = (&base, &all, &members, &gpu, &shaken);
        sc.spawn(move || {
            // sweep.csv is written on this thread, which holds `out`'s lock
            let r = plan::run_rest(
                None,
                base,
                all,
                done,
                members,
                gpu.as_ref(),
                threads,
                GpuStepArg::Auto.into(),
                |k| {
                    shaken.fetch_add(k, Ordering::Relaxed);
                },
            );
            let _ = tx.send(r);
        });
        wait_for(py, &rx, &tell, shaken, out.as_deref())
    })?;
    // a member whose bed failed is a row of its own, state "failed" with the reason, as
    // `vibrobed sweep` writes it
    table(py, &outcome.table)
}

/// Waits for the sweep's thread with the GIL released, telling `progress` the member-steps
/// shaken so far and looking at Python's signals ten times a second: a signal, or a progress
/// callback that raises, stops the members at their next look at the stop flag (as Ctrl-C stops
/// `vibrobed sweep`), and the members that finished are kept in `out` also then.
fn wait_for(
    py: Python<'_>,
    rx: &Mutex<Receiver<anyhow::Result<plan::Outcome>>>,
    tell: &dyn Fn(u64) -> PyResult<()>,
    shaken: &AtomicU64,
    out: Option<&std::path::Path>,
) -> PyResult<plan::Outcome> {
    let mut signal = None;
    loop {
        let got = py.detach(|| {
            let rx = rx.lock().unwrap_or_else(|p| p.into_inner());
            rx.recv_timeout(std::time::Duration::from_millis(100))
        });
        if signal.is_none() {
            if let Err(e) = tell(shaken.load(Ordering::Relaxed)) {
                // a progress callback that raises stops the sweep as Ctrl-C does
                vibrobed::common::stop::INTERRUPT.store(true, Ordering::SeqCst);
                signal = Some(e);
            }
        }
        match got {
            Ok(r) => {
                vibrobed::common::stop::INTERRUPT.store(false, Ordering::SeqCst);
                let r = r.map_err(runtime_error)?;
                // the members that finished, kept in `out` also when interrupted
                if signal.is_none() || !r.table.is_empty() {
                    write_out(out, &r.table)?;
                }
                return match signal {
                    Some(e) => Err(e),
                    None => Ok(r),
                };
            }
            Err(_) if signal.is_some() => continue,
            Err(_) => {
                if let Err(e) = py.check_signals() {
                    // the members stop at their next look at the flag
                    vibrobed::common::stop::INTERRUPT.store(true, Ordering::SeqCst);
                    signal = Some(e);
                }
            }
        }
    }
}

/// The sweep's base scenario (with `duration`) and its members, validated as `vibrobed sweep`
/// validates them (a ValueError naming the argument).
fn plan_of(
    scenario: &PyScenario,
    frequencies: &[f64],
    gammas: &[f64],
    replicas: i64,
    duration: Option<f64>,
) -> PyResult<(Scenario, Vec<Member>)> {
    let replicas = count_argument("replicas", replicas, plan::MAX_MEMBERS)? as u32;
    for (name, v) in [("frequencies", frequencies), ("gammas", gammas)] {
        if v.is_empty() {
            return Err(PyValueError::new_err(format!(
                "{name}: give at least one value"
            )));
        }
    }
    vibrobed::app::run::positive_seconds("duration", duration).map_err(value_error)?;
    let mut base = scenario.inner.clone();
    if let Some(d) = duration {
        base.time.duration = d;
    }
    base.validate().map_err(value_error)?;
    let count = (frequencies.len() * gammas.len()).saturating_mul(replicas as usize);
    if count > plan::MAX_MEMBERS {
        return Err(PyValueError::new_err(format!(
            "{count} members ({} frequencies × {} gammas × replicas {replicas}): at most {} in one sweep",
            frequencies.len(),
            gammas.len(),
            plan::MAX_MEMBERS
        )));
    }
    let all = plan::members(&base, frequencies, gammas, replicas);
    plan::validate_members(&base, &all).map_err(value_error)?;
    Ok((base, all))
}

/// A sweep planned for an executor: its base scenario (TOML, the duration applied) and its
/// members (JSON, in sweep.csv's order), validated as `sweep` validates them. With `out`, the
/// folder is claimed as `sweep(out=…)` claims it (its sweep-plan.json written; a folder
/// holding another sweep refused unless `overwrite`).
#[pyfunction]
#[pyo3(signature = (scenario, frequencies, gammas, replicas = 1, duration = None, out = None, overwrite = false))]
pub fn sweep_plan(
    scenario: &PyScenario,
    frequencies: Vec<f64>,
    gammas: Vec<f64>,
    replicas: i64,
    duration: Option<f64>,
    out: Option<PathBuf>,
    overwrite: bool,
) -> PyResult<(String, Vec<String>)> {
    let (base, all) = plan_of(scenario, &frequencies, &gammas, replicas, duration)?;
    if let Some(dir) = &out {
        plan::continue_from(dir, &base, &all, overwrite).map_err(continue_error)?;
    }
    let members = all
        .iter()
        .map(|m| serde_json::to_string(m).map_err(runtime_error))
        .collect::<PyResult<_>>()?;
    Ok((base.to_toml(), members))
}

/// One member of a planned sweep through the run cache `cache` (a `vibrobed run` folder per
/// member, [`vibrobed::app::sweep::cache`]): its sweep.csv row and why it ran, in words
/// (None: read from the cache). Runs on the CPU on `threads` threads, the GIL released.
#[pyfunction]
#[pyo3(signature = (base, member, cache, threads = 1))]
pub fn run_member(
    py: Python<'_>,
    base: &str,
    member: &str,
    cache: PathBuf,
    threads: i64,
) -> PyResult<(String, Option<String>)> {
    let threads = count_argument("threads", threads, MOST_THREADS)?;
    let base = Scenario::from_toml(base).map_err(value_error)?;
    let member: Member = serde_json::from_str(member).map_err(value_error)?;
    let (result, why) = py
        .detach(|| plan::cache::run_member_cached(&cache, &base, &member, threads))
        .map_err(runtime_error)?;
    let text = plan::csv_text(&[result]);
    Ok((text[plan::csv_header().len()..].to_string(), why))
}

/// The name of a member's folder in the run cache (NAME-HASH).
#[pyfunction]
pub fn cache_name(base: &str, member: &str) -> PyResult<String> {
    let base = Scenario::from_toml(base).map_err(value_error)?;
    let member: Member = serde_json::from_str(member).map_err(value_error)?;
    let dir = plan::cache::folder(std::path::Path::new(""), &base, &member);
    Ok(dir.to_string_lossy().into_owned())
}

/// The sweep's table from its members' rows (any order; each as [`run_member`] gives it),
/// in the plan's order; with `out`, sweep.csv and the phase diagram written there as `sweep`
/// writes them.
#[pyfunction]
#[pyo3(signature = (members, rows, out = None))]
pub fn sweep_table<'py>(
    py: Python<'py>,
    members: Vec<String>,
    rows: Vec<String>,
    out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let all: Vec<Member> = members
        .iter()
        .map(|m| serde_json::from_str(m).map_err(value_error))
        .collect::<PyResult<_>>()?;
    let text = format!("{}{}", plan::csv_header(), rows.concat());
    let mut results = plan::parse_csv(&text, "a member's row").map_err(runtime_error)?;
    results.sort_by_key(|r| all.iter().position(|m| *m == r.member));
    write_out(out.as_deref(), &results)?;
    table(py, &results)
}

/// [`plan::continue_from`]'s refusal as a ValueError in Python's words (`overwrite=True`,
/// `out`, not the CLI's flags).
fn continue_error(e: anyhow::Error) -> PyErr {
    PyValueError::new_err(
        format!("{e:#}")
            .replace("--overwrite", "overwrite=True")
            .replace("another --out", "another out"),
    )
}

/// `value` of the argument `name` as a count from 1 to `most`, else a ValueError naming it.
fn count_argument(name: &str, value: i64, most: usize) -> PyResult<usize> {
    if value < 1 || value as u64 > most as u64 {
        return Err(PyValueError::new_err(format!(
            "{name} = {value}: give a whole number from 1 to {most}"
        )));
    }
    Ok(value as usize)
}

/// Writes sweep.csv and the phase diagram of `finished` into `out`, when given.
fn write_out(out: Option<&std::path::Path>, finished: &[MemberResult]) -> PyResult<()> {
    if let Some(dir) = out {
        std::fs::create_dir_all(dir)
            .map_err(|e| PyValueError::new_err(format!("cannot create {}: {e}", dir.display())))?;
        plan::finish(dir, finished).map_err(runtime_error)?;
    }
    Ok(())
}

/// The sweep table (the columns of sweep.csv, [`plan::row`], and each failed member's reason
/// apart) as a dict of lists.
fn table<'py>(py: Python<'py>, results: &[MemberResult]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let rows: Vec<_> = results.iter().map(plan::row).collect();
    let Some(first) = rows.first() else {
        // no member: the columns, empty
        for name in plan::columns() {
            d.set_item(name, Vec::<f64>::new())?;
        }
        d.set_item("reason", Vec::<Option<String>>::new())?;
        return Ok(d);
    };
    for (k, (name, cell)) in first.iter().enumerate() {
        let column = rows.iter().map(|r| &r[k].1);
        match cell {
            plan::Cell::Number(..) => d.set_item(
                name,
                column
                    .map(|c| match c {
                        plan::Cell::Number(x, _) => *x,
                        _ => f64::NAN,
                    })
                    .collect::<Vec<_>>(),
            )?,
            plan::Cell::Count(_) => d.set_item(
                name,
                column
                    .map(|c| match c {
                        plan::Cell::Count(k) => *k,
                        _ => 0,
                    })
                    .collect::<Vec<_>>(),
            )?,
            plan::Cell::State(..) => d.set_item(
                name,
                column
                    .map(|c| match c {
                        plan::Cell::State(s, _) => *s,
                        _ => "",
                    })
                    .collect::<Vec<_>>(),
            )?,
        }
    }
    d.set_item(
        "reason",
        results.iter().map(|r| r.reason.clone()).collect::<Vec<_>>(),
    )?;
    Ok(d)
}

/// The runs `vibrobed report CASES` lacks for `seeds` seeds of every case and its vacuum twin,
/// written as `vibrobed report --emit-jobs JOBS` writes them (jobs.txt, report.slurm,
/// points/), returned as dicts: resume (bool), point (the scenario file to start, or None),
/// duration (s), out (the run's folder in CASES).
#[pyfunction]
#[pyo3(signature = (cases, seeds, jobs, scenarios))]
pub fn report_jobs<'py>(
    py: Python<'py>,
    cases: PathBuf,
    seeds: i64,
    jobs: PathBuf,
    scenarios: PathBuf,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let seeds = count_argument("seeds", seeds, 10_000)? as u32;
    let e = vibrobed::app::report::jobs::emit_jobs(&cases, &scenarios, seeds, &jobs)
        .map_err(value_error)?;
    e.jobs
        .iter()
        .map(|j| {
            let d = PyDict::new(py);
            d.set_item("resume", j.point.is_none())?;
            d.set_item("point", j.point.as_ref().map(|p| p.display().to_string()))?;
            d.set_item("duration", j.duration)?;
            d.set_item("out", j.out.display().to_string())?;
            Ok(d)
        })
        .collect()
}

/// Asks every run under way in this process to stop where it next looks (`stop = True`), as
/// Ctrl-C does a sweep's, or lets runs go on again (`False`): what `run_many` and
/// `run_report_jobs` do when their caller is interrupted while runs go side by side.
#[pyfunction]
pub fn stop_runs(stop: bool) {
    vibrobed::common::stop::INTERRUPT.store(stop, Ordering::SeqCst);
}

/// How `threads` CPU threads (None: one per logical CPU) serve `members` runs here, as a
/// sweep shares them out: (runs at once, threads each). One run a thread, on the serial step,
/// where there are at least as many runs as threads; otherwise the threads shared among them.
#[pyfunction]
#[pyo3(signature = (members, threads = None))]
pub fn members_at_once(members: i64, threads: Option<i64>) -> PyResult<(usize, usize)> {
    let members = count_argument("members", members, usize::MAX)?;
    let threads = match threads {
        Some(t) => count_argument("threads", t, MOST_THREADS)?,
        None => logical_cpus(),
    };
    Ok(plan::members_at_once(threads, members))
}

/// Runs one of [`report_jobs`]'s jobs here (CPU, `threads` threads, the GIL released): start
/// from `point`, or resume `out` where there is none; "finished", or "failed: REASON" for a
/// run the health checks stopped (a result the report keeps, not an error).
#[pyfunction]
#[pyo3(signature = (point, duration, out, threads = 1))]
pub fn run_report_job(
    py: Python<'_>,
    point: Option<PathBuf>,
    duration: f64,
    out: PathBuf,
    threads: i64,
) -> PyResult<String> {
    let threads = count_argument("threads", threads, MOST_THREADS)?;
    let job = vibrobed::app::report::jobs::Job {
        point,
        duration,
        out,
    };
    Ok(match py.detach(|| job.run(threads)) {
        Ok(_) => "finished".into(),
        Err(e) => format!("failed: {}", format!("{e:#}").lines().next().unwrap_or("")),
    })
}
