//! Where a CPU step's time goes: wall time per pass of [`crate::common::passes::PLAN`], summed over
//! the steps of a run, as `vibrobed bench --profile` prints it. On a team the lead thread's
//! clock is read, so a pass's time includes the wait at its barrier (the imbalance shows as
//! time of the pass the others finish late). Each thread of a team also times its own waits
//! at each pass's barriers: the lead's and the others' waits say which pass is out of
//! balance, and by how much.

use super::workers::{elapsed, Workers};
use crate::common::passes::{Pass, PLAN};

/// Seconds and runs per pass, in plan order.
#[derive(Debug, Clone, Default)]
pub struct Profile {
    pub seconds: [f64; PLAN.len()],
    pub runs: [u64; PLAN.len()],
    /// Steps profiled.
    pub steps: u64,
    /// Seconds the lead waited at each pass's barriers (part of `seconds`).
    pub lead_waits: [f64; PLAN.len()],
    /// Seconds the other threads of a team waited at each pass's barriers, summed over them.
    pub other_waits: [f64; PLAN.len()],
    /// Threads of the team besides the lead (0 on one thread).
    pub others: u32,
}

/// The position of `pass` in the plan.
pub fn slot(pass: Pass) -> usize {
    PLAN.iter()
        .position(|(p, _)| *p == pass)
        .expect("every pass is in the plan")
}

impl Profile {
    /// Adds the time since `since` on `w`'s clock to `pass`, and returns now (the next pass's
    /// start).
    pub fn lap(&mut self, pass: Pass, w: &dyn Workers, since: Option<f64>) -> Option<f64> {
        self.book(pass, elapsed(w, since));
        w.now()
    }

    /// Adds a run of `pass` that took `seconds`.
    pub fn book(&mut self, pass: Pass, seconds: f64) {
        let k = slot(pass);
        self.seconds[k] += seconds;
        self.runs[k] += 1;
    }

    /// Adds another profile's figures.
    pub fn add(&mut self, other: &Profile) {
        for k in 0..PLAN.len() {
            self.seconds[k] += other.seconds[k];
            self.runs[k] += other.runs[k];
            self.lead_waits[k] += other.lead_waits[k];
            self.other_waits[k] += other.other_waits[k];
        }
        self.steps += other.steps;
        self.others = self.others.max(other.others);
    }

    /// Seconds of all passes.
    pub fn total(&self) -> f64 {
        self.seconds.iter().sum()
    }

    /// Every pass that ran, in plan order.
    pub fn rows(&self) -> Vec<PassRow> {
        let steps = self.steps.max(1) as f64;
        let total = self.total().max(f64::MIN_POSITIVE);
        PLAN.iter()
            .enumerate()
            .filter(|(k, _)| self.runs[*k] > 0)
            .map(|(k, (p, _))| PassRow {
                pass: *p,
                us: 1e6 * self.seconds[k] / steps,
                share: self.seconds[k] / total,
                runs: self.runs[k] as f64 / steps,
                lead_wait_us: 1e6 * self.lead_waits[k] / steps,
                other_wait_us: 1e6 * self.other_waits[k] / steps / self.others.max(1) as f64,
            })
            .collect()
    }
}

/// One pass's line of a [`Profile`].
#[derive(Debug, Clone, Copy)]
pub struct PassRow {
    pub pass: Pass,
    /// The lead's time in the pass, µs per step (its waits included).
    pub us: f64,
    /// Of the step (the sum of every pass's time).
    pub share: f64,
    /// Runs per step (1 for every step's passes; less for the list build and the gas update).
    pub runs: f64,
    /// Of `us`, the lead's waits at the pass's barriers, µs per step.
    pub lead_wait_us: f64,
    /// The other threads' waits at the pass's barriers, µs per step, the mean over them.
    pub other_wait_us: f64,
}
