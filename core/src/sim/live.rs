//! The base's motion of a bed whose drive changes while it shakes (the browser page's
//! sliders): a new frequency and Γ take over where the current motion ends a cycle, with the
//! base at its rest height there, so that the base does not jump.

use crate::common::layout::BaseFrame;
use crate::common::model::Model;
use crate::common::motion::cycles_since;
use crate::common::scenario::{Scenario, ScenarioError};

/// The scenario `s` shaken at frequency `f`, Hz, and Γ from its time 0 on (validated: a bad
/// value is named).
pub fn driven_at(s: &Scenario, f: f64, gamma: f64) -> Result<Model, ScenarioError> {
    let mut s = s.clone();
    s.vibration.frequency = f;
    s.vibration.gamma = Some(gamma);
    s.vibration.amplitude = None;
    s.vibration.start = 0.0;
    s.validate()?;
    Ok(Model::new(&s))
}

/// The motion now, and the one asked for next.
pub struct LiveMotion {
    /// The base's motion now.
    pub now: Model,
    /// Time after settling at which `now` is at its time 0, s.
    pub t0: f64,
    /// A motion asked for: it takes over where `now` ends a cycle.
    pub pending: Option<Model>,
}

impl LiveMotion {
    /// The model's own motion, from the end of settling on.
    pub fn new(model: &Model) -> LiveMotion {
        LiveMotion {
            now: model.clone(),
            t0: 0.0,
            pending: None,
        }
    }

    /// The base's state at the start of each of the steps `first..first + k`, each `dt` long,
    /// counted from the end of settling; a pending motion takes over at the first step that
    /// begins a new cycle of the current one (or at step 0).
    pub fn frames(&mut self, first: u64, k: u64, dt: f64) -> Vec<BaseFrame> {
        let mut out = Vec::with_capacity(k as usize);
        for s in first..first + k {
            let t = s as f64 * dt;
            if self.pending.is_some() {
                let v = &self.now.scenario.vibration;
                let cycle = |t: f64| cycles_since(t - self.t0, v.start, v.frequency).floor();
                if s == 0 || cycle(t) > cycle(t - dt) {
                    self.now = self.pending.take().expect("a pending motion");
                    self.t0 = t;
                }
            }
            out.push(self.now.frame_at_time(t - self.t0));
        }
        out
    }

    /// The base's height at time `t` after settling, m.
    pub fn height(&self, t: f64) -> f64 {
        self.now.frame_at_time(t - self.t0).base_height()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::model::G;

    /// Mixture A at 30 Hz, Γ 3.5 changed to 20 Hz, Γ 2 in its 3rd step: the new motion takes
    /// over at the first step that begins at or after the end of the cycle (1/30 s), with the
    /// base at rest height there (a sine from its start), and the base's height changes from
    /// step to step by no more than the old motion's travel in one step (no jump).
    #[test]
    fn a_new_drive_takes_over_at_the_end_of_a_cycle_without_a_jump() {
        let s = Scenario::from_toml(include_str!("../../../scenarios/mixture-a.toml")).unwrap();
        let model = Model::new(&s);
        let dt = model.delta_t;
        let mut m = LiveMotion::new(&model);
        let mut heights = m.frames(0, 3, dt);
        m.pending = Some(driven_at(&s, 20.0, 2.0).unwrap());
        let per_cycle = (1.0 / (30.0 * dt)).ceil() as u64;
        heights.extend(m.frames(3, 2 * per_cycle, dt));
        let at = (m.t0 / dt).round() as u64;
        println!(
            "dt {dt:e} s, a cycle of 30 Hz {per_cycle} steps; the new drive from step {at}: t0 {} s, f {} Hz",
            m.t0, m.now.scenario.vibration.frequency
        );
        assert_eq!(m.now.scenario.vibration.frequency, 20.0);
        let cycle = 1.0 / 30.0;
        assert!(
            m.t0 >= cycle && m.t0 - dt < cycle,
            "t0 {} s, a cycle {cycle} s",
            m.t0
        );
        // from its time 0 on the new motion starts at rest height
        assert!(heights[at as usize].base_height().abs() < 1e-12);
        let amplitude = model.gamma * G / (2.0 * std::f64::consts::PI * 30.0).powi(2);
        let step_travel = amplitude * 2.0 * std::f64::consts::PI * 30.0 * dt;
        let jump = heights
            .windows(2)
            .map(|w| (w[1].base_height() - w[0].base_height()).abs())
            .fold(0.0, f64::max);
        println!("largest change of height between steps {jump:e} m (a step's travel at most {step_travel:e} m)");
        assert!(jump <= 1.01 * step_travel, "a jump of {jump} m");
    }

    #[test]
    fn a_bad_gamma_is_named() {
        let s = Scenario::from_toml(include_str!("../../../scenarios/mixture-a.toml")).unwrap();
        let e = driven_at(&s, 30.0, -1.0).unwrap_err().to_string();
        println!("{e}");
        assert!(e.contains("gamma"), "{e}");
        assert!(driven_at(&s, 30.0, 2.0).is_ok());
    }
}
