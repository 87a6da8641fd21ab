//! The base's motions: a sine from its start, at rest before; and the earlier motions a run
//! followed before a resume changed the vibration.

use std::f64::consts::PI;

/// Base cycles at time `t`, s, of a motion of frequency `f`, Hz, that started at `start`, s:
/// fractional, negative before the start; its floor is the number of the cycle `t` lies in.
/// The one count of cycles that the strobe, the flight analysis, the estimate of a run's
/// output and the page's change of motion use.
pub fn cycles_since(t: f64, start: f64, f: f64) -> f64 {
    (t - start) * f
}

/// A motion the base followed before a resume changed the vibration: z = A sin(2πf(t − t0))
/// for t0 ≤ t < `until` (at rest before t0). A change takes over at the end of a cycle of the
/// motion it replaces, where the base is back at its rest height, so the base does not jump.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Motion {
    /// f, Hz.
    pub frequency_hz: f64,
    /// A, m.
    pub amplitude_m: f64,
    /// t0, s after settling.
    pub start_s: f64,
    /// The time the next motion takes over, s (the end of one of this motion's cycles).
    pub until_s: f64,
    /// The run's count of base cycles at t0 (the strobe's cycle numbers go on from it).
    pub first_cycle: u64,
}

impl Motion {
    /// Whole cycles of this motion, from its start to its end.
    pub fn cycles(&self) -> u64 {
        cycles_since(self.until_s, self.start_s, self.frequency_hz)
            .round()
            .max(0.0) as u64
    }

    /// Displacement, velocity and acceleration of the base at `t` (s).
    pub(crate) fn at(&self, t: f64) -> (f64, f64, f64) {
        sine(
            self.amplitude_m,
            2.0 * PI * self.frequency_hz,
            t - self.start_s,
        )
    }
}

/// z = A sin(ωτ), its velocity and acceleration; at rest for τ < 0.
pub(crate) fn sine(a: f64, omega: f64, tau: f64) -> (f64, f64, f64) {
    if tau < 0.0 {
        return (0.0, 0.0, 0.0);
    }
    let phase = omega * tau;
    (
        a * phase.sin(),
        a * omega * phase.cos(),
        -a * omega * omega * phase.sin(),
    )
}
