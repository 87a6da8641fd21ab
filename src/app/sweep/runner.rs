//! Running the members: one on the CPU or a GPU, many on CPU threads, and what each records.

use super::files::finish;
use super::*;
use crate::app::drive::{self, Flow, WallTimes};
use crate::app::sweep::ensemble::run_members;
use crate::common::cadence::Cadence;
use crate::common::stop::interrupted;
use crate::common::stop::is_interrupted;
use crate::common::stop::Interrupted;
use crate::gpu::engine::GpuEngine;
use crate::gpu::GpuContext;
use crate::host::cpu::NATIVE;
use crate::sim::backend::choose_step;
use crate::sim::backend::GpuChoice;
use crate::sim::driver::Driver;
use crate::sim::fill::fill;
use std::path::Path;

/// Runs one member on the CPU, on the calling thread. Records at the steps `vibrobed run`
/// writes them: series rows every `series_interval`, snapshots every `snapshot_interval`, and
/// both at the last step.
pub fn run_member(base: &Scenario, member: &Member) -> Result<MemberResult> {
    run_member_on(base, member, 1)
}

/// [`run_member`] with `threads` CPU threads for the one member (the one-after-another
/// baseline of the ensemble benchmark).
pub fn run_member_on(base: &Scenario, member: &Member, threads: usize) -> Result<MemberResult> {
    let s = member.scenario(base);
    s.validate()
        .map_err(|e| anyhow!("sweep point {}: {e}", member.name()))?;
    let model = Model::new(&s);
    let particles = fill(&model)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .context("a thread pool")?;
    pool.install(|| drive_member(Simulation::cpu(model, particles, &NATIVE), member))
}

/// One member alone on a GPU (what a replica of a GPU ensemble is compared against).
pub fn run_member_gpu(
    ctx: &GpuContext,
    base: &Scenario,
    member: &Member,
    gpu: GpuChoice,
) -> Result<MemberResult> {
    let s = member.scenario(base);
    s.validate()
        .map_err(|e| anyhow!("sweep point {}: {e}", member.name()))?;
    let model = Model::new(&s);
    let particles = fill(&model)?;
    let mut engine = GpuEngine::new(ctx.clone(), &model, &particles);
    choose_step(&mut engine, gpu)?;
    drive_member(Simulation::new(model, Box::new(engine)), member)
}

/// Settles, shakes and records one member's simulation ([`drive::run`]: with the health
/// checks of a run at every record); a signal stops it with [`Interrupted`], a failure with
/// its reason, named by the member.
pub(crate) fn drive_member(mut sim: Simulation, member: &Member) -> Result<MemberResult> {
    let mut drive = Driver::new(&sim.model, &sim.engine.particles());
    let mut rec = Recorder::default();
    let walls = &mut WallTimes::default();
    match drive::run(
        &mut drive,
        &mut sim,
        &mut rec,
        &interrupted,
        &mut || false,
        walls,
    ) {
        Ok(Flow::Done) => {}
        Ok(_) => bail!(Interrupted),
        Err(e) => bail!("{}: {e}", member.name()),
    }
    let particles = sim.engine.particles();
    Ok(rec.finish(member.clone(), drive.settle_time, particles))
}

/// How `threads` CPU threads serve `members` members: (members run at once, threads each).
/// With at least as many members as threads, one member a thread on the serial step (members
/// side by side share no barrier, where a team's threads wait for each other at every pass);
/// with fewer, the threads shared out among them, each member's on its team.
pub fn members_at_once(threads: usize, members: usize) -> (usize, usize) {
    let threads = threads.max(1);
    let at_once = threads.min(members.max(1));
    (at_once, threads / at_once)
}

/// Runs the members on `threads` threads at once ([`members_at_once`]: each member on one,
/// or on a team where there are fewer members than threads), in order of the list;
/// `progress` is called after each member.
pub fn run_ensemble(
    base: &Scenario,
    members: &[Member],
    threads: usize,
    progress: impl Fn() + Sync,
) -> Vec<Result<MemberResult>> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    let next = AtomicUsize::new(0);
    let out: Mutex<Vec<Option<Result<MemberResult>>>> =
        Mutex::new((0..members.len()).map(|_| None).collect());
    let (at_once, each) = members_at_once(threads, members.len());
    std::thread::scope(|sc| {
        for _ in 0..at_once {
            sc.spawn(|| loop {
                if interrupted() {
                    break;
                }
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= members.len() {
                    break;
                }
                let r = run_member_on(base, &members[k], each);
                out.lock().expect("no member panics")[k] = Some(r);
                progress();
            });
        }
    });
    out.into_inner()
        .expect("no member panics")
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err(anyhow!(Interrupted))))
        .collect()
}

/// Every member's scenario must be valid (a high f with a large Γ may not be): the first that
/// is not, named by its point.
pub fn validate_members(base: &Scenario, members: &[Member]) -> Result<()> {
    for m in members {
        m.scenario(base)
            .validate()
            .map_err(|e| anyhow!("sweep point f = {} Hz, Γ = {}: {e}", m.frequency, m.gamma))?;
    }
    Ok(())
}

/// Runs the members on the GPU `gpu` as ensembles when there is one, else on `threads` CPU
/// threads; `progress(k)` is told of k more member-steps of shaking as they finish.
pub fn run_members_on(
    gpu: Option<&GpuContext>,
    base: &Scenario,
    members: &[Member],
    threads: usize,
    choice: GpuChoice,
    progress: impl Fn(u64) + Sync,
) -> Vec<Result<MemberResult>> {
    match gpu {
        Some(ctx) => run_members(ctx, base, members, choice, progress),
        None => {
            let steps = Cadence::new(&Model::new(base)).total;
            run_ensemble(base, members, threads, || progress(steps))
        }
    }
}

/// What a sweep run in this process came to ([`run_rest`]).
pub struct Outcome {
    /// The table: the members done before and those run now, in the plan's order; a member
    /// whose bed failed is a row of state failed, with why; one stopped by a signal is left out.
    pub table: Vec<MemberResult>,
    /// Members stopped by a signal.
    pub interrupted: usize,
    /// The failed members' reasons.
    pub failed: Vec<String>,
}

/// The members of the plan `all` not among `done` (those an earlier run of the same sweep left
/// in its sweep.csv), in the plan's order.
pub fn to_run(all: &[Member], done: &[MemberResult]) -> Vec<Member> {
    all.iter()
        .filter(|m| !done.iter().any(|r| r.member == **m))
        .cloned()
        .collect()
}

/// The rest of a sweep, for `vibrobed sweep` and Python's `sweep()`: `members` of the plan
/// `all` of `base` run on `gpu` or `threads` CPU threads ([`run_members_on`], `progress` as
/// there), gathered with those `done` before into the table in the plan's order, written with
/// its phase diagram into `out` when given.
#[allow(clippy::too_many_arguments)]
pub fn run_rest(
    out: Option<&Path>,
    base: &Scenario,
    all: &[Member],
    done: Vec<MemberResult>,
    members: &[Member],
    gpu: Option<&GpuContext>,
    threads: usize,
    choice: GpuChoice,
    progress: impl Fn(u64) + Sync,
) -> Result<Outcome> {
    let results = run_members_on(gpu, base, members, threads, choice, progress);
    let mut table = done;
    let (mut interrupted, mut failed) = (0, Vec::new());
    for (m, r) in members.iter().zip(results) {
        match r {
            Ok(r) => table.push(r),
            Err(e) if is_interrupted(&e) => interrupted += 1,
            Err(e) => {
                let reason = format!("{e:#}");
                failed.push(reason.clone());
                table.push(MemberResult::failed(m.clone(), reason));
            }
        }
    }
    table.sort_by_key(|r| all.iter().position(|m| *m == r.member));
    if let Some(dir) = out {
        finish(dir, &table)?;
    }
    Ok(Outcome {
        table,
        interrupted,
        failed,
    })
}
