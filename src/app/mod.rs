//! The applications: a run and its resume, a sweep (on CPU threads or as GPU ensembles), the
//! report on the seed's cases, the benchmarks.

pub mod bench;
pub mod bench_profile;
pub mod drive;
pub mod report;
pub mod run;
pub mod sweep;

/// The fingerprint of this engine's results: FNV-1a of scripts/identity.md5 (16 hex digits;
/// "unknown" in a source tree without it), which records what every shipped scenario's run
/// writes on each executor. The file is recorded again whenever a change changes a result, and
/// CI checks the engine against it: the fingerprint changes with the results and with nothing
/// else, where the version stays the same across changes that do change them. run.json names
/// it (`vibrobed_results`), and a sweep's run cache keys on it.
pub const RESULTS: &str = env!("VIBROBED_RESULTS");
