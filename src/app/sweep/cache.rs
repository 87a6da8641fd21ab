//! A run cache for sweeps spread over other processes or machines (Python's `executor=`): each
//! member is a `vibrobed run` of its job scenario into a folder named by what it runs — the
//! member's name and a hash of the job scenario (point, seed, duration, every other field) and
//! of the engine's version — so that a member whose folder holds a finished run that belongs
//! to it (the checks of `--collect`) is read, not run again; a failed, stopped or torn one
//! is run again from the start.

use super::files::{fnv1a, job_scenario, member_from_run, mismatch, scenario_hash};
use super::{Member, MemberResult};
use crate::app::run::{run, RunOptions};
use crate::app::RESULTS;
use crate::common::model::Model;
use crate::common::scenario::Scenario;
use crate::sim::backend::Backend;
use anyhow::Result;
use std::path::{Path, PathBuf};

/// The folder of `member` of the sweep over `base` in `cache`: `NAME-HASH`, the hash (16 hex
/// digits) of the job scenario, of this engine's version and of the fingerprint of its results
/// ([`RESULTS`]).
pub fn folder(cache: &Path, base: &Scenario, member: &Member) -> PathBuf {
    folder_of(cache, member, &job_scenario(base, member))
}

/// [`folder`] of the member's job scenario `job`.
fn folder_of(cache: &Path, member: &Member, job: &Scenario) -> PathBuf {
    let key = key(job, env!("CARGO_PKG_VERSION"), RESULTS);
    cache.join(format!("{}-{key:016x}", member.name()))
}

/// The cache's key for a job scenario run by an engine of `version` whose results have the
/// fingerprint `results`: a new version runs every member again, and so does an engine whose
/// results differ under the same version (a member the cache kept would be another engine's).
fn key(job: &Scenario, version: &str, results: &str) -> u64 {
    scenario_hash(job) ^ fnv1a(version).rotate_left(17) ^ fnv1a(results).rotate_left(41)
}

/// The member's result from its folder `dir` in the cache (its job's model `model`), when
/// that holds a finished run of it whose records read whole; else why not, in words.
fn read(
    dir: &Path,
    base: &Scenario,
    member: &Member,
    model: &Model,
) -> Result<MemberResult, String> {
    if !dir.join("run.json").exists() {
        return Err("not in the cache".into());
    }
    match mismatch(dir, base, member) {
        Ok(None) => {}
        Ok(Some(why)) => return Err(why),
        Err(e) => return Err(format!("{e:#}")),
    }
    member_from_run(dir, member, model).map_err(|e| format!("its records do not read: {e:#}"))
}

/// The member's result: from the cache when it holds it, else run (CPU, `threads` threads)
/// into its folder there, replacing what a failed or torn run left. Also why it ran (None:
/// read from the cache), in words: "not in the cache", or what was wrong with the folder.
/// A member whose bed fails is a result of state `failed` with the reason, as a sweep writes.
pub fn run_member_cached(
    cache: &Path,
    base: &Scenario,
    member: &Member,
    threads: usize,
) -> Result<(MemberResult, Option<String>)> {
    let job = job_scenario(base, member);
    let dir = folder_of(cache, member, &job);
    let model = Model::new(&job);
    let why = match read(&dir, base, member, &model) {
        Ok(r) => return Ok((r, None)),
        Err(why) => why,
    };
    std::fs::create_dir_all(cache)?;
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
    Ok((result, Some(why)))
}

#[cfg(test)]
mod tests {
    use super::{fnv1a, key};
    use crate::app::RESULTS;
    use crate::common::scenario::Scenario;

    /// The key follows the job, the version and the results' fingerprint, each on its own.
    /// Mutation-checked: the fingerprint left out of the key fails.
    #[test]
    fn an_engine_whose_results_differ_has_other_cache_folders() {
        let job = Scenario::from_toml(include_str!("../../../scenarios/mixture-a.toml")).unwrap();
        let mut other = job.clone();
        other.seed += 1;
        let here = key(&job, "0.1.0", RESULTS);
        println!("key {here:016x} for results {}", RESULTS);
        assert_eq!(here, key(&job, "0.1.0", RESULTS));
        assert_ne!(here, key(&other, "0.1.0", RESULTS), "another seed");
        assert_ne!(here, key(&job, "0.1.1", RESULTS), "another version");
        assert_ne!(
            here,
            key(&job, "0.1.0", "0123456789abcdef"),
            "other results"
        );
    }

    /// The fingerprint is scripts/identity.md5's as it stands (the build script follows the
    /// file). Mutation-checked: a build script that hashes a constant fails.
    #[test]
    fn the_results_fingerprint_is_the_identity_files() {
        let file =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/identity.md5"))
                .expect("scripts/identity.md5");
        let h = fnv1a(&file);
        println!(
            "scripts/identity.md5: {} bytes, fingerprint {h:016x}",
            file.len()
        );
        assert_eq!(RESULTS, format!("{h:016x}"));
    }
}
