//! Where a CPU step's time goes: wall time per pass of [`crate::passes::PLAN`], summed over
//! the steps of a run, as `vibrobed bench --profile` prints it. On a team the lead thread's
//! clock is read, so a pass's time includes the wait at its barrier (the imbalance shows as
//! time of the pass the others finish late).

use crate::passes::{Pass, PLAN};
use std::time::Instant;

/// Seconds and runs per pass, in plan order.
#[derive(Debug, Clone, Default)]
pub struct Profile {
    pub seconds: [f64; PLAN.len()],
    pub runs: [u64; PLAN.len()],
    /// Steps profiled.
    pub steps: u64,
}

/// The position of `pass` in the plan.
pub fn slot(pass: Pass) -> usize {
    PLAN.iter()
        .position(|(p, _)| *p == pass)
        .expect("every pass is in the plan")
}

impl Profile {
    /// Adds the time since `since` to `pass`, and returns now (the next pass's start).
    pub fn lap(&mut self, pass: Pass, since: Instant) -> Instant {
        let now = Instant::now();
        let k = slot(pass);
        self.seconds[k] += (now - since).as_secs_f64();
        self.runs[k] += 1;
        now
    }

    /// Adds another profile's figures.
    pub fn add(&mut self, other: &Profile) {
        for k in 0..PLAN.len() {
            self.seconds[k] += other.seconds[k];
            self.runs[k] += other.runs[k];
        }
        self.steps += other.steps;
    }

    /// Seconds of all passes.
    pub fn total(&self) -> f64 {
        self.seconds.iter().sum()
    }

    /// (pass, µs per step, share of the step, runs per step) for every pass that ran, in
    /// plan order.
    pub fn rows(&self) -> Vec<(Pass, f64, f64, f64)> {
        let steps = self.steps.max(1) as f64;
        let total = self.total().max(f64::MIN_POSITIVE);
        PLAN.iter()
            .enumerate()
            .filter(|(k, _)| self.runs[*k] > 0)
            .map(|(k, (p, _))| {
                (
                    *p,
                    1e6 * self.seconds[k] / steps,
                    self.seconds[k] / total,
                    self.runs[k] as f64 / steps,
                )
            })
            .collect()
    }
}
