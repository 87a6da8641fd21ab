//! The CPU threads a simulation runs on: the process's pool (RAYON_NUM_THREADS, else one
//! thread per logical CPU) or a pool of its own (`--threads N`, `Simulation(threads=N)`). The
//! CPU engine takes as many threads as the pool it runs on has; its results are the same bytes
//! for any count.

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
    pool: Option<rayon::ThreadPool>,
}

impl Threads {
    /// `count` threads (None: the process's pool); `what` names the argument in the error
    /// for a count outside 1..=[`MOST_THREADS`] (`--threads`, `threads`).
    pub fn new(count: Option<usize>, what: &str) -> Result<Threads> {
        let Some(n) = count else {
            return Ok(Threads { pool: None });
        };
        if n == 0 || n > MOST_THREADS {
            bail!("{what} = {n}: give a whole number from 1 to {MOST_THREADS} (or leave it out for one thread per logical CPU)");
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .thread_name(|k| format!("vibrobed-{k}"))
            .build()
            .with_context(|| format!("{what} = {n}: cannot start {n} threads"))?;
        Ok(Threads { pool: Some(pool) })
    }

    /// Runs `f` on these threads.
    pub fn run<T: Send>(&self, f: impl FnOnce() -> T + Send) -> T {
        match &self.pool {
            Some(pool) => pool.install(f),
            None => f(),
        }
    }

    /// How many threads `run` gives the engine.
    pub fn count(&self) -> usize {
        match &self.pool {
            Some(pool) => pool.current_num_threads(),
            None => rayon::current_num_threads(),
        }
    }
}
