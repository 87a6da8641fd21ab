//! The CPU threads a simulation runs on: the process's pool (RAYON_NUM_THREADS, else one
//! thread per logical CPU) or a pool of its own (`--threads N`, `Simulation(threads=N)`). The
//! CPU engine takes as many threads as the pool it runs on has; its results are the same bytes
//! for any count.

use super::process::PerProcess;
use anyhow::{bail, Context, Result};

/// Most threads one simulation may ask for.
pub const MOST_THREADS: usize = 4096;

/// The machine's logical CPUs (1 where it cannot tell): how many members a sweep runs at once
/// unless told.
pub fn logical_cpus() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// A pool of its own, or the process's.
pub struct Threads {
    /// The threads asked for (None: the process's pool).
    asked: Option<usize>,
    /// A pool of that many threads, one for each process that runs on it: a child forked
    /// from the process (Python's multiprocessing) starts one of its own, since its parent's
    /// threads are not in it.
    pool: PerProcess<Option<rayon::ThreadPool>>,
}

/// A pool of `n` threads.
fn pool(n: usize) -> std::result::Result<rayon::ThreadPool, rayon::ThreadPoolBuildError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .thread_name(|k| format!("vibrobed-{k}"))
        .build()
}

impl Threads {
    /// `count` threads (None: the process's pool); `what` names the argument in the error
    /// for a count outside 1..=[`MOST_THREADS`] (`--threads`, `threads`).
    pub fn new(count: Option<usize>, what: &str) -> Result<Threads> {
        let Some(n) = count else {
            return Ok(Threads {
                asked: None,
                pool: PerProcess::new(),
            });
        };
        if n == 0 || n > MOST_THREADS {
            bail!("{what} = {n}: give a whole number from 1 to {MOST_THREADS} (or leave it out for one thread per logical CPU)");
        }
        let made = pool(n).with_context(|| format!("{what} = {n}: cannot start {n} threads"))?;
        Ok(Threads {
            asked: Some(n),
            pool: PerProcess::with(Some(made)),
        })
    }

    /// This process's pool of the threads asked for (None: the process's pool was asked for,
    /// or a forked child could start no threads: then the caller's thread runs).
    fn own(&self) -> Option<&rayon::ThreadPool> {
        let n = self.asked?;
        self.pool.get(|| pool(n).ok()).as_ref()
    }

    /// Runs `f` on these threads.
    pub fn run<T: Send>(&self, f: impl FnOnce() -> T + Send) -> T {
        match self.own() {
            Some(pool) => pool.install(f),
            None => f(),
        }
    }

    /// How many threads `run` gives the engine.
    pub fn count(&self) -> usize {
        match self.own() {
            Some(pool) => pool.current_num_threads(),
            None => rayon::current_num_threads(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Threads;
    use crate::cpu::workers::Workers;
    use crate::host::cpu::NATIVE;
    use crate::host::process::{alone, forked_child_succeeds};
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A pool of two threads made and used by a parent, then run on by a child forked from it
    /// (a `Simulation(threads=2)` of Python's reached from a `ProcessPoolExecutor`'s worker):
    /// the child's run starts threads of its own and finishes (a child that hangs is ended
    /// by an alarm after 20 s, and the test fails).
    #[test]
    fn a_forked_child_runs_on_a_pool_its_parent_made() {
        if !alone("host::threads::tests::a_forked_child_runs_on_a_pool_its_parent_made") {
            return;
        }
        let threads = Threads::new(Some(2), "threads").unwrap();
        let runs = || {
            threads.run(|| {
                let sum = AtomicUsize::new(0);
                NATIVE.each(64, &|r| {
                    sum.fetch_add(r, Ordering::AcqRel);
                });
                (sum.into_inner(), NATIVE.threads())
            })
        };
        assert_eq!(runs(), (2016, 2));
        forked_child_succeeds(|| runs() == (2016, 2) && threads.count() == 2, || ());
    }
}
