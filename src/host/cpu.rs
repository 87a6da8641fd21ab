//! The threads and the clock this host lends the CPU engine: rayon's pool for a pass's runs,
//! the team (team/) for a batch of steps, and the monotonic clock.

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
        (0..runs).into_par_iter().for_each(f);
    }
    fn team(&self, state: &mut CpuState, frames: &[BaseFrame]) -> Option<Option<usize>> {
        Some(team::advance(state, frames, self.threads()))
    }
    fn now(&self) -> Option<f64> {
        Some(seconds())
    }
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
