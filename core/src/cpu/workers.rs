//! What the CPU engine borrows from its host: threads to run a pass's runs at once, a team of
//! threads for a batch of steps, and a clock. The core has none of its own (it builds for a
//! browser, where there is one thread and no clock of the standard library's): the native crate
//! lends rayon's pool and its team of threads (`vibrobed::host::cpu`), and [`Alone`] is the
//! calling thread with no clock. Every pass gives the same bytes whoever runs its runs, so the
//! workers change how fast a bed goes, never where it goes.

use super::CpuState;
use crate::common::layout::BaseFrame;

/// Threads and a clock, lent by the host.
pub trait Workers: Send + Sync {
    /// Threads that may run at once (1: the calling thread alone).
    fn threads(&self) -> usize;

    /// Calls `f(r)` once for every run `r` in `0..runs`, in any order, at once where there are
    /// threads; returns when every call has returned.
    fn each(&self, runs: usize, f: &(dyn Fn(usize) + Sync));

    /// Runs one step per frame on a team of [`Workers::threads`] threads that stay awake for
    /// the batch. Returns None where the host has no team (the engine then runs the serial
    /// step), else the outcome: the index of the step after which a list or the slots
    /// overflowed, if one did.
    fn team(&self, state: &mut CpuState, frames: &[BaseFrame]) -> Option<Option<usize>>;

    /// Seconds on the host's clock since a moment of its choosing, for the engine's choice
    /// between the team and the serial step and for the profile; None where the host has no
    /// clock (then nothing is timed and the engine keeps its first choice).
    fn now(&self) -> Option<f64>;
}

/// The calling thread alone, with no clock: the workers of a bed that nobody lent threads
/// (a state read from a checkpoint; a CPU engine built for wasm32).
#[derive(Debug, Clone, Copy, Default)]
pub struct Alone;

impl Workers for Alone {
    fn threads(&self) -> usize {
        1
    }
    fn each(&self, runs: usize, f: &(dyn Fn(usize) + Sync)) {
        (0..runs).for_each(f);
    }
    fn team(&self, _: &mut CpuState, _: &[BaseFrame]) -> Option<Option<usize>> {
        None
    }
    fn now(&self) -> Option<f64> {
        None
    }
}

/// Seconds since `since` on `w`'s clock (0 where it has none).
pub fn elapsed(w: &dyn Workers, since: Option<f64>) -> f64 {
    match (since, w.now()) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    }
}
