//! When a run records.

use crate::common::model::Model;
use crate::common::motion::cycles_since;

/// When a run records (the CPU's record cadence, in one place: `vibrobed run`, a sweep's
/// members and a GPU ensemble's replicas follow it): a series row every
/// `output.series_interval`, a snapshot every `output.snapshot_interval` (both rounded to
/// whole steps, at least one), both at step 0 and at the last step (the last taking the place
/// of a regular snapshot a few steps before it, [`Cadence::snap_skipped`]); with `output.strobe`, a
/// strobe snapshot once a base cycle ([`Strobe`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cadence {
    /// Steps of the run after settling.
    pub total: u64,
    pub series_every: u64,
    pub snap_every: u64,
    /// The regular snapshot the last step's takes the place of: where the duration is a
    /// whole number of snapshot intervals, the interval's rounding to whole steps may put
    /// the last regular snapshot a few steps before the end (two snapshots a step apart);
    /// the end's is then that snapshot.
    pub snap_skipped: Option<u64>,
    /// The strobe's steps; None without `output.strobe`.
    pub strobe: Option<Strobe>,
    /// The strobe of the earlier motion the base still follows where the run stands, and the
    /// step from which the scenario's own motion takes over (a resume that changed the
    /// vibration, [`Model::earlier`]).
    pub strobe_before: Option<(Strobe, u64)>,
}

/// The strobe's steps: cycle k's snapshot is taken at the step nearest
/// t = t0 + (k − k0 + φ)/f (t0: `vibration.start`, s; φ: `output.strobe_phase`, a fraction of
/// a cycle; f: `vibration.frequency`, Hz; k0: the cycles of the base's earlier motions, 0
/// unless a resume changed the vibration), so within half a step of the stated phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Strobe {
    /// The base's start, s.
    pub start: f64,
    /// The base's period 1/f, s.
    pub period: f64,
    /// φ, a fraction of a cycle.
    pub phase: f64,
    /// Δt, s.
    pub delta_t: f64,
    /// The run's cycle number of this motion's first cycle, k0.
    pub first: u64,
}

impl Strobe {
    /// The step of cycle `k`'s strobe snapshot.
    /// The step of cycle `k`'s strobe snapshot (`k` ≥ k0).
    pub fn step(&self, k: u64) -> u64 {
        let t = self.start + ((k - self.first) as f64 + self.phase) * self.period;
        (t / self.delta_t).round() as u64
    }

    /// The cycle whose strobe snapshot falls at `step`, if one does.
    pub fn cycle_at(&self, step: u64) -> Option<u64> {
        let k = self.cycles(step).round();
        let k0 = (k as i64 - 1).max(0) as u64 + self.first;
        (k0..k0 + 3).find(|&c| self.step(c) == step)
    }

    /// The first step after `step` that takes a strobe snapshot.
    pub fn next(&self, step: u64) -> u64 {
        let mut k = (self.cycles(step).floor() as i64 - 1).max(0) as u64 + self.first;
        while self.step(k) <= step {
            k += 1;
        }
        self.step(k)
    }

    /// Cycles since this motion started, minus φ, at `step` (may be negative).
    fn cycles(&self, step: u64) -> f64 {
        cycles_since(step as f64 * self.delta_t, self.start, 1.0 / self.period) - self.phase
    }
}

impl Cadence {
    pub fn new(model: &Model) -> Cadence {
        let (s, dt) = (&model.scenario, model.delta_t);
        let total = (s.time.duration / dt).ceil() as u64;
        let snap_every = ((s.output.snapshot_interval / dt).round() as u64).max(1);
        let intervals = s.time.duration / s.output.snapshot_interval;
        let k = intervals.round();
        let snap_skipped = ((intervals - k).abs() < 1e-6 && k >= 1.0)
            .then(|| k as u64 * snap_every)
            .filter(|&last| last > 0 && last < total);
        Cadence {
            total,
            series_every: ((s.output.series_interval / dt).round() as u64).max(1),
            snap_every,
            snap_skipped,
            strobe: s.output.strobe.then(|| Strobe {
                start: s.vibration.start,
                period: 1.0 / s.vibration.frequency,
                phase: s.output.strobe_phase,
                delta_t: dt,
                first: model.first_cycle(),
            }),
            strobe_before: match model.earlier.last() {
                Some(m) if s.output.strobe => Some((
                    Strobe {
                        start: m.start_s,
                        period: 1.0 / m.frequency_hz,
                        phase: s.output.strobe_phase,
                        delta_t: dt,
                        first: m.first_cycle,
                    },
                    (m.until_s / dt).round() as u64,
                )),
                _ => None,
            },
        }
    }

    /// The cadence of a bed its host watches rather than records (the browser's page, which
    /// reads a frame when it wants one): no end, and no records but the series row at step 0.
    pub fn watched() -> Cadence {
        Cadence {
            total: u64::MAX,
            series_every: u64::MAX,
            snap_every: u64::MAX,
            snap_skipped: None,
            strobe: None,
            strobe_before: None,
        }
    }

    /// Whether step `step` (after settling) takes a series row, a snapshot.
    pub fn wants(&self, step: u64) -> (bool, bool) {
        (
            step.is_multiple_of(self.series_every) || step == self.total,
            (step.is_multiple_of(self.snap_every) && Some(step) != self.snap_skipped)
                || step == self.total,
        )
    }

    /// The cycle whose strobe snapshot step `step` takes, if any (within the run).
    pub fn strobe_at(&self, step: u64) -> Option<u64> {
        if step > self.total {
            return None;
        }
        match self.strobe_before {
            Some((b, until)) if step < until => b.cycle_at(step).filter(|&k| b.step(k) < until),
            _ => self.strobe.and_then(|s| s.cycle_at(step)),
        }
    }

    /// The next step after `step` that records something.
    pub fn next(&self, step: u64) -> u64 {
        let mut snap = (step / self.snap_every + 1) * self.snap_every;
        if Some(snap) == self.snap_skipped {
            snap += self.snap_every;
        }
        let next = ((step / self.series_every + 1) * self.series_every)
            .min(snap)
            .min(self.total);
        let next = match self.strobe {
            Some(s) => next.min(s.next(step)),
            None => next,
        };
        match self.strobe_before {
            Some((b, until)) if step < until => {
                let k = b.next(step);
                if k < until {
                    next.min(k)
                } else {
                    next
                }
            }
            _ => next,
        }
    }
}
