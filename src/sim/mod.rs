//! A simulation: a model, an engine that runs the pass list, and the clock.

pub mod backend;
pub mod fill;
pub mod resources;
pub mod threads;

use crate::base::error::SimError;
use crate::base::gas::GasReading;
use crate::base::layout::{Frame, Particle};
use crate::base::model::Model;
use crate::base::model::G;
use crate::base::scenario::SETTLE_CHUNK;
use crate::engine::{CpuEngine, Engine};
use crate::measure::diagnostics::rms_speed;
use crate::measure::diagnostics::{series_row_now, SeriesRow};
use crate::measure::health::{self, Fault};
use std::fmt;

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

    /// A CPU simulation of the given particles.
    pub fn cpu(model: Model, particles: Vec<Particle>) -> Simulation {
        let engine = CpuEngine::new(&model, particles);
        Simulation::new(model, Box::new(engine))
    }

    /// Simulated time since the end of settling, s.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.model.delta_t
    }

    /// The base state at the start of step `step`.
    pub fn frame_at(&self, step: u64) -> Frame {
        if !self.shaking {
            return Frame::default();
        }
        self.model.frame(step)
    }

    /// The series row now, from the particles and gas as just read back.
    pub fn series_row_now(
        &mut self,
        particles: &[Particle],
        gas: Option<&GasReading>,
    ) -> SeriesRow {
        let base_z = self.frame_at(self.step).base_z as f64;
        let f = self.engine.forces();
        series_row_now(&self.model, self.time(), base_z, particles, &f, gas)
    }

    /// The health checks ([`health::check`]) on the state now: `particles` and `gas` as just
    /// read back from the engine, the base where the clock puts it.
    pub fn health(&self, particles: &[Particle], gas: Option<&GasReading>) -> Option<Fault> {
        let frame = self.frame_at(self.step);
        health::check(
            &self.model,
            frame.base_height(),
            particles,
            gas.map(GasReading::view),
        )
    }

    /// Runs `n` steps.
    pub fn advance(&mut self, n: u64) -> Result<(), SimError> {
        // steps an engine call takes: a CPU team starts its threads once a call (tens of µs),
        // so a small bed takes many steps a call; a large one no fewer than 256
        let batch = ((1u64 << 22) / (self.model.params.n_particles as u64).max(1)).clamp(256, 4096);
        let mut left = n;
        while left > 0 {
            let k = left.min(batch);
            let frames: Vec<Frame> = (0..k).map(|s| self.frame_at(self.step + s)).collect();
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

    /// Settles the fill under gravity with the base at rest: at least the free-fall time
    /// from the top of the fill, then until the rms speed falls below the scenario's
    /// threshold or the maximum settling time passes. Returns the settling time, s.
    pub fn settle(&mut self) -> Result<f64, SettleError> {
        let Some(mut settling) = Settling::new(&self.model, &self.engine.particles()) else {
            return Ok(0.0);
        };
        let piece = settling.chunk;
        Ok(self
            .settle_from(&mut settling, piece, &|| false)?
            .expect("settling that is never asked to stop ends settled"))
    }

    /// Goes on settling as `settling` says, in pieces of at most `piece` steps, asking `stop`
    /// before each; checks the bed's health at the end of every chunk. Ok(Some(settling
    /// time, s)) once settled; Ok(None) when stopped, with `settling` holding where it stands
    /// (a checkpoint carries it, and going on from there is bit-identical to not stopping).
    pub fn settle_from(
        &mut self,
        settling: &mut Settling,
        piece: u64,
        stop: &dyn Fn() -> bool,
    ) -> Result<Option<f64>, SettleError> {
        let dt = self.model.delta_t;
        loop {
            if stop() {
                return Ok(None);
            }
            let k = (settling.chunk - settling.done).min(piece.max(1));
            let t0 = settling.time + settling.done as f64 * dt;
            if let Err(e) = self.advance_at_rest(k) {
                let t = t0 + e.t();
                return Err(SettleError::Sim(e.at(t)));
            }
            settling.done += k;
            if settling.done < settling.chunk {
                continue;
            }
            settling.done = 0;
            let particles = self.engine.particles();
            let gas = self.engine.gas();
            if settling.after_chunk(&self.model, &particles, gas.as_ref())? {
                return Ok(Some(settling.time));
            }
        }
    }
}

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

/// The settling rule ([`Simulation::settle`]; a GPU ensemble's replicas follow it each on its
/// own): checked every `chunk` steps (2 ms) with the base at rest, a bed has settled once at
/// least the free-fall time from the top of its fill has passed and its rms speed is below
/// `settle.speed`, or once `settle.max_time` has passed.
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
    pub fn settled_after_chunk(&mut self, particles: &[Particle]) -> bool {
        self.time += self.chunk_time;
        let rms = rms_speed(particles);
        (self.time >= self.t_min && rms < self.speed) || self.time >= self.max_time
    }

    /// The end of a chunk of settling of a bed of `model` that left it as `particles` and
    /// `gas` (as read back, the base at rest): whether it has settled, or the health fault that
    /// stops it.
    pub fn after_chunk(
        &mut self,
        model: &Model,
        particles: &[Particle],
        gas: Option<&GasReading>,
    ) -> Result<bool, SettleError> {
        let settled = self.settled_after_chunk(particles);
        let gas = gas.map(GasReading::view);
        match health::check(model, 0.0, particles, gas) {
            Some(fault) => Err(SettleError::Health {
                fault,
                t: self.time,
            }),
            None => Ok(settled),
        }
    }
}
