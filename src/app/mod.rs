//! The applications: a run and its resume, a sweep (on CPU threads or as GPU ensembles), the
//! report on the seed's cases, the benchmarks.

pub mod bench;
pub mod bench_profile;
pub mod drive;
pub mod report;
pub mod run;
pub mod sweep;
