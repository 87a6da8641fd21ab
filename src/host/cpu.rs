//! The threads and the clock this host lends the CPU engine: rayon's pool for a pass's runs,
//! the team (team/) for a batch of steps, and the monotonic clock.

use super::process::PerProcess;
use super::team;
use crate::common::layout::{BaseFrame, Particle};
use crate::common::model::Model;
use crate::cpu::engine::CpuEngine;
use crate::cpu::workers::Workers;
use crate::cpu::CpuState;
use rayon::prelude::*;
use std::sync::OnceLock;
use std::time::Instant;

/// The pool a simulation runs on (the one [`super::threads::Threads::run`] installs, else the
/// process's), its team and the clock.
#[derive(Debug, Clone, Copy, Default)]
pub struct Native;

/// The workers of every CPU engine of this host.
pub static NATIVE: Native = Native;

impl Workers for Native {
    fn threads(&self) -> usize {
        rayon::current_num_threads()
    }
    fn each(&self, runs: usize, f: &(dyn Fn(usize) + Sync)) {
        // on a pool's thread, that pool (its threads are this process's: one of them is
        // running this); elsewhere, this process's own pool, never one a fork left behind
        if rayon::current_thread_index().is_some() {
            (0..runs).into_par_iter().for_each(f);
            return;
        }
        match own_pool() {
            Some(pool) => pool.install(|| (0..runs).into_par_iter().for_each(f)),
            // no threads to be had: the runs one after another (the same bytes)
            None => (0..runs).for_each(f),
        }
    }
    fn team(&self, state: &mut CpuState, frames: &[BaseFrame]) -> Option<Option<usize>> {
        Some(team::advance(state, frames, self.threads()))
    }
    fn now(&self) -> Option<f64> {
        Some(seconds())
    }
}

/// The pool this process's passes run on when called from no pool's thread, as rayon's
/// global pool would have them (RAYON_NUM_THREADS threads, else one per logical CPU), made on
/// the first such pass. rayon's global pool is one per address space: a child forked after
/// its parent used it has the pool but not its threads, and a pass queued there would wait
/// for ever. None where no thread could be started.
fn own_pool() -> Option<&'static rayon::ThreadPool> {
    static POOL: PerProcess<Option<rayon::ThreadPool>> = PerProcess::new();
    POOL.get(|| {
        rayon::ThreadPoolBuilder::new()
            .thread_name(|k| format!("vibrobed-pass-{k}"))
            .build()
            .ok()
    })
    .as_ref()
}

/// Seconds since this process first read its clock.
pub fn seconds() -> f64 {
    static START: OnceLock<Instant> = OnceLock::new();
    START.get_or_init(Instant::now).elapsed().as_secs_f64()
}

/// A CPU engine for `particles` of `model` on this host's threads.
pub fn engine(model: &Model, particles: Vec<Particle>) -> CpuEngine {
    CpuEngine::new(model, particles, &NATIVE)
}

#[cfg(test)]
mod tests {
    use super::NATIVE;
    use crate::cpu::workers::Workers;
    use crate::host::process::{alone, forked_child_succeeds};
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// The sum of 0..64 over `NATIVE.each`'s runs.
    fn sum_of_runs() -> usize {
        let sum = AtomicUsize::new(0);
        NATIVE.each(64, &|r| {
            sum.fetch_add(r, Ordering::AcqRel);
        });
        sum.into_inner()
    }

    /// A child forked after its parent's passes ran on the pool (Python's multiprocessing
    /// forks after a run in the parent) has the parent's pool but not its threads: its passes
    /// still run, on threads of its own (a child that hangs is ended by an alarm after 20 s,
    /// and the test fails).
    #[test]
    fn a_forked_child_runs_its_passes_on_threads_of_its_own() {
        if !alone("host::cpu::tests::a_forked_child_runs_its_passes_on_threads_of_its_own") {
            return;
        }
        assert_eq!(sum_of_runs(), 2016);
        forked_child_succeeds(|| sum_of_runs() == 2016 && NATIVE.threads() >= 1, || ());
    }
}
