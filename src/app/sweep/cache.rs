//! A run cache for sweeps spread over other processes or machines (Python's `executor=`): each
//! member is a `vibrobed run` of its job scenario into a folder named by what it runs — the
//! member's name and a hash of the job scenario (point, seed, duration, every other field) and
//! of the engine's version — so that a member whose folder holds a finished run that belongs
//! to it (the checks of `--collect`) is read, not run again; a failed, stopped or torn one
//! is run again from the start.

use super::files::{job_scenario, member_from_run, mismatch, scenario_hash};
use super::{Member, MemberResult};
use crate::app::run::{run, RunOptions};
use crate::base::model::Model;
use crate::base::scenario::Scenario;
use crate::sim::backend::Backend;
use anyhow::Result;
use std::path::{Path, PathBuf};

/// The folder of `member` of the sweep over `base` in `cache`: `NAME-HASH`, the hash (16 hex
/// digits) of the job scenario and of this engine's version.
pub fn folder(cache: &Path, base: &Scenario, member: &Member) -> PathBuf {
    let job = job_scenario(base, member);
    let key = scenario_hash(&job) ^ version_hash();
    cache.join(format!("{}-{key:016x}", member.name()))
}

/// FNV-1a of the engine's version: a new version runs every member again.
fn version_hash() -> u64 {
    env!("CARGO_PKG_VERSION")
        .bytes()
        .fold(0xcbf2_9ce4_8422_2325, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
        })
        .rotate_left(17)
}

/// The member's result from its folder in the cache, when that holds a finished run of it
/// whose records read whole.
pub fn cached(cache: &Path, base: &Scenario, member: &Member) -> Option<MemberResult> {
    let dir = folder(cache, base, member);
    if !dir.join("run.json").exists() || !matches!(mismatch(&dir, base, member), Ok(None)) {
        return None;
    }
    let model = Model::new(&job_scenario(base, member));
    member_from_run(&dir, member, &model).ok()
}

/// The member's result: from the cache when it holds it, else run (CPU, `threads` threads)
/// into its folder there, replacing what a failed or torn run left. Also whether it ran.
/// A member whose bed fails is a result of state `failed` with the reason, as a sweep writes.
pub fn run_member_cached(
    cache: &Path,
    base: &Scenario,
    member: &Member,
    threads: usize,
) -> Result<(MemberResult, bool)> {
    if let Some(r) = cached(cache, base, member) {
        return Ok((r, false));
    }
    let dir = folder(cache, base, member);
    std::fs::create_dir_all(cache)?;
    let job = job_scenario(base, member);
    let model = Model::new(&job);
    let opts = RunOptions {
        backend: Backend::Cpu,
        threads: Some(threads),
        overwrite: true,
        ..RunOptions::new(&dir)
    };
    let result = match run(model.clone(), &opts) {
        Ok(_) => member_from_run(&dir, member, &model)?,
        Err(e) => {
            let why = format!("{e:#}");
            MemberResult::failed(member.clone(), why.lines().next().unwrap_or("").into())
        }
    };
    Ok((result, true))
}
