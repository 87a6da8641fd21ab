//! A simulation: a model, an engine that runs the pass list, and the clock.

pub mod backend;
pub mod driver;
pub mod fill;
pub mod live;
pub mod resources;
pub mod settling;

use crate::common::error::SimError;
use crate::common::layout::{BaseFrame, Particle};
use crate::common::model::Model;
use crate::cpu::engine::{CpuEngine, Engine};
use crate::cpu::workers::Workers;
pub use driver::Failure;
use driver::{Driver, Reading, Want};
pub use settling::{SettleError, Settling};

/// A run in progress.
pub struct Simulation {
    pub model: Model,
    pub engine: Box<dyn Engine>,
    /// Steps taken since the end of settling.
    pub step: u64,
    /// Whether the base follows the vibration (false while settling).
    pub shaking: bool,
}

impl Simulation {
    pub fn new(model: Model, engine: Box<dyn Engine>) -> Simulation {
        Simulation {
            model,
            engine,
            step: 0,
            shaking: true,
        }
    }

    /// A CPU simulation of the given particles on `workers`.
    pub fn cpu(
        model: Model,
        particles: Vec<Particle>,
        workers: &'static dyn Workers,
    ) -> Simulation {
        let engine = CpuEngine::new(&model, particles, workers);
        Simulation::new(model, Box::new(engine))
    }

    /// Simulated time since the end of settling, s.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.model.delta_t
    }

    /// The base state at the start of step `step`.
    pub fn frame_at(&self, step: u64) -> BaseFrame {
        if !self.shaking {
            return BaseFrame::default();
        }
        self.model.frame(step)
    }

    /// Runs `n` steps.
    pub fn advance(&mut self, n: u64) -> Result<(), SimError> {
        // steps an engine call takes: a CPU team starts its threads once a call (tens of µs),
        // so a small bed takes many steps a call; a large one no fewer than 256
        let batch = ((1u64 << 22) / (self.model.params.n_particles as u64).max(1)).clamp(256, 4096);
        let mut left = n;
        while left > 0 {
            let k = left.min(batch);
            let frames: Vec<BaseFrame> = (0..k).map(|s| self.frame_at(self.step + s)).collect();
            match self.engine.advance(&frames) {
                Ok(()) => self.step += k,
                Err((e, done)) => {
                    self.step += done as u64;
                    return Err(e.at(self.time()));
                }
            }
            left -= k;
        }
        // the GPU flags overflows in a buffer: read it once per call (at each dump)
        if let Some(e) = self.engine.failure() {
            return Err(e.at(self.time()));
        }
        Ok(())
    }

    /// Runs `n` steps with the base at rest (settling); the clock (`step`) stays where it is.
    pub fn advance_at_rest(&mut self, n: u64) -> Result<(), SimError> {
        let shaking = std::mem::replace(&mut self.shaking, false);
        let start = self.step;
        let r = self.advance(n);
        self.step = start;
        self.shaking = shaking;
        r
    }

    /// Settles the fill under gravity with the base at rest, by the scenario's rule
    /// ([`Settling`], followed by the [`Driver`] as every run's settling is). Returns the
    /// settling time, s (0 where the scenario does not settle).
    pub fn settle(&mut self) -> Result<f64, Failure> {
        let mut driver = Driver::new(&self.model, &self.engine.particles());
        // one advance a chunk: a bed settled here is never asked to stop
        driver.piece = u64::MAX;
        loop {
            match driver.poll() {
                Want::Advance { steps, .. } => {
                    self.advance_at_rest(steps).map_err(|e| driver.failed(e))?;
                    driver.advanced(steps);
                }
                Want::Read { .. } => {
                    let reading = Reading {
                        particles: self.engine.particles(),
                        forces: None,
                        gas: self.engine.gas(),
                    };
                    driver.read(&self.model, 0.0, &reading)?;
                }
                Want::Record(due) if !due.settled => driver.recorded(),
                Want::Record(_) | Want::Flow(_) => return Ok(driver.settle_time),
            }
        }
    }
}
