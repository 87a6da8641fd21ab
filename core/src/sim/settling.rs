//! Settling: the rule a bed settles by before it shakes, and why settling failed. The
//! [`Driver`](crate::sim::driver::Driver) follows it for every host.

use crate::common::error::SimError;
use crate::common::layout::Particle;
use crate::common::model::{Model, G};
use crate::common::scenario::SETTLE_CHUNK;
use crate::measure::diagnostics::rms_speed;
use crate::measure::health::Fault;
use std::fmt;

/// Why settling failed.
#[derive(Debug, Clone, PartialEq)]
pub enum SettleError {
    /// A pass overflowed (its time is the settling time).
    Sim(SimError),
    /// A health check failed at the end of a chunk, at settling time `t`, s.
    Health { fault: Fault, t: f64 },
}

impl fmt::Display for SettleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SettleError::Sim(e) => write!(f, "while settling: {e}"),
            SettleError::Health { fault, t } => write!(
                f,
                "health check failed while settling, t = {t:.6} s of settling: {fault}; the run stops"
            ),
        }
    }
}

impl std::error::Error for SettleError {}

/// The settling rule: checked every `chunk` steps (2 ms) with the base at rest, a bed has
/// settled once at least the free-fall time from the top of its fill has passed and its rms
/// speed is below `settle.speed`, or once `settle.max_time` has passed.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Settling {
    /// Steps between checks.
    pub chunk: u64,
    /// Steps of the current chunk already taken.
    #[serde(default)]
    pub done: u64,
    /// Settling time so far, s (summed chunk by chunk).
    pub time: f64,
    chunk_time: f64,
    t_min: f64,
    speed: f64,
    max_time: f64,
}

impl Settling {
    /// The rule for a fill of `model`; None when the scenario does not settle.
    pub fn new(model: &Model, fill: &[Particle]) -> Option<Settling> {
        let rule = &model.scenario.settle;
        if rule.max_time <= 0.0 {
            return None;
        }
        let top = fill.iter().map(|p| p.pos[1] as f64).fold(0.0, f64::max);
        let chunk = ((SETTLE_CHUNK / model.delta_t).ceil() as u64).max(1);
        Some(Settling {
            chunk,
            done: 0,
            time: 0.0,
            chunk_time: chunk as f64 * model.delta_t,
            t_min: (2.0 * top / G).sqrt(),
            speed: rule.speed,
            max_time: rule.max_time,
        })
    }

    /// Counts one more chunk of settling that left the bed's particles as `particles`;
    /// whether the bed has now settled.
    pub fn count_chunk(&mut self, particles: &[Particle]) -> bool {
        self.time += self.chunk_time;
        let rms = rms_speed(particles);
        (self.time >= self.t_min && rms < self.speed) || self.time >= self.max_time
    }
}
