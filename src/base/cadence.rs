//! When a run records.

use crate::base::model::Model;

/// When a run records (the CPU's record cadence, in one place: `vibrobed run`, a sweep's
/// members and a GPU ensemble's replicas follow it): a series row every
/// `output.series_interval`, a snapshot every `output.snapshot_interval` (both rounded to
/// whole steps, at least one), both at step 0 and at the last step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cadence {
    /// Steps of the run after settling.
    pub total: u64,
    pub series_every: u64,
    pub snap_every: u64,
}

impl Cadence {
    pub fn new(model: &Model) -> Cadence {
        let (s, dt) = (&model.scenario, model.delta_t);
        Cadence {
            total: (s.time.duration / dt).ceil() as u64,
            series_every: ((s.output.series_interval / dt).round() as u64).max(1),
            snap_every: ((s.output.snapshot_interval / dt).round() as u64).max(1),
        }
    }

    /// Whether step `step` (after settling) takes a series row, a snapshot.
    pub fn wants(&self, step: u64) -> (bool, bool) {
        (
            step.is_multiple_of(self.series_every) || step == self.total,
            step.is_multiple_of(self.snap_every) || step == self.total,
        )
    }

    /// The next step after `step` that records something.
    pub fn next(&self, step: u64) -> u64 {
        ((step / self.series_every + 1) * self.series_every)
            .min((step / self.snap_every + 1) * self.snap_every)
            .min(self.total)
    }
}
