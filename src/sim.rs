//! A simulation: a model, an engine that runs the pass list, and the clock.

use crate::cpu::CpuState;
use crate::layout::{Force, Frame, Particle, Slot, MAX_NEIGHBOURS, MAX_SLOTS};
use crate::model::Model;
use std::fmt;

/// Why a run stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// More simultaneous contacts than history slots: a contact would have been dropped.
    SlotOverflow { needed: u32, particle: u32, t: f64 },
    /// More particles within the skin than a neighbour list holds.
    NeighbourOverflow { needed: u32, particle: u32, t: f64 },
    /// A GPU dispatch did not finish what it was given (the message says which bed, what it
    /// finished, the dispatch and the adapter); `particle` is the bed's first.
    Incomplete {
        message: String,
        particle: u32,
        t: f64,
    },
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::SlotOverflow { needed, particle, t } => write!(
                f,
                "contact history overflow at t = {t:.6} s: particle {particle} had {needed} simultaneous contacts \
                 but there are {MAX_SLOTS} history slots per particle; the run stops rather than drop a contact \
                 (such a pile-up usually means overlapping particles: check Δt and the stiffness)"
            ),
            SimError::NeighbourOverflow { needed, particle, t } => write!(
                f,
                "neighbour list overflow at t = {t:.6} s: particle {particle} had {needed} particles within the \
                 contact distance plus the skin but a list holds {MAX_NEIGHBOURS}; the run stops rather than miss a \
                 contact (a species much smaller than the largest can crowd a list)"
            ),
            SimError::Incomplete { message, t, .. } => {
                write!(f, "at t = {t:.6} s (the last check's step or later): {message}")
            }
        }
    }
}

impl std::error::Error for SimError {}

impl SimError {
    /// The particle that overflowed.
    pub fn particle(&self) -> u32 {
        match self {
            SimError::SlotOverflow { particle, .. }
            | SimError::NeighbourOverflow { particle, .. }
            | SimError::Incomplete { particle, .. } => *particle,
        }
    }

    /// The time of the error, s.
    pub fn t(&self) -> f64 {
        match self {
            SimError::SlotOverflow { t, .. }
            | SimError::NeighbourOverflow { t, .. }
            | SimError::Incomplete { t, .. } => *t,
        }
    }

    /// The same error at time `t`, s.
    pub fn at(self, t: f64) -> SimError {
        match self {
            SimError::SlotOverflow {
                needed, particle, ..
            } => SimError::SlotOverflow {
                needed,
                particle,
                t,
            },
            SimError::NeighbourOverflow {
                needed, particle, ..
            } => SimError::NeighbourOverflow {
                needed,
                particle,
                t,
            },
            SimError::Incomplete {
                message, particle, ..
            } => SimError::Incomplete {
                message,
                particle,
                t,
            },
        }
    }
}

/// What runs the passes: the CPU reference or a GPU.
pub trait Engine: Send {
    /// "cpu" or "gpu".
    fn backend(&self) -> &'static str;
    /// The device in words: CPU threads, or the GPU adapter.
    fn device(&self) -> String;
    /// The GPU executor that advances the bed ("fused" or "passes"); None on the CPU.
    fn executor(&self) -> Option<&'static str> {
        None
    }
    /// Invocations of the fused GPU step's workgroup; None on the CPU and the GPU's passes.
    fn workgroup(&self) -> Option<u32> {
        None
    }
    /// Runs one step per frame, each frame the base state at the start of its step.
    fn advance(&mut self, frames: &[Frame]) -> Result<(), (SimError, usize)>;
    fn particles(&mut self) -> Vec<Particle>;
    fn forces(&mut self) -> Vec<Force>;
    fn slots(&mut self) -> Vec<Slot>;
    /// The overflow that stopped the run, if any (its time is filled in by the caller). The
    /// GPU reads its flags back here, so callers ask at each dump, not at each step.
    fn failure(&mut self) -> Option<SimError>;
    /// Waits until every submitted step has run (for timing).
    fn sync(&mut self) {}
    /// The gas grid's cells (row by row from the base) and the last update's continuity
    /// residual, 1/s; None in vacuum.
    fn gas(&mut self) -> Option<(Vec<crate::gas::GasCell>, f32)> {
        None
    }
    /// Every buffer of the bed as a CPU state, for a checkpoint (the GPU reads its buffers
    /// back; the walls and parameters stay with the model).
    fn state(&mut self) -> CpuState;
    /// Puts a checkpoint's buffers in place of the engine's.
    fn restore(&mut self, s: &CpuState);
}

/// The CPU reference engine.
pub struct CpuEngine {
    pub state: CpuState,
}

impl CpuEngine {
    pub fn new(model: &Model, particles: Vec<Particle>) -> CpuEngine {
        let mut params = model.params;
        params.n_particles = particles.len() as u32;
        let mut state = CpuState::new(params, model.walls.clone(), particles);
        if let Some(g) = model.gas {
            state.gas = Some(crate::cpu::gas::GasState::new(g));
        }
        CpuEngine { state }
    }
}

impl Engine for CpuEngine {
    fn backend(&self) -> &'static str {
        "cpu"
    }
    fn device(&self) -> String {
        format!("CPU, {} threads", rayon::current_num_threads())
    }
    fn advance(&mut self, frames: &[Frame]) -> Result<(), (SimError, usize)> {
        let threads = rayon::current_num_threads();
        if threads > 1 && self.state.particles.len() >= crate::cpu::team::TEAM_THRESHOLD {
            return match crate::cpu::team::advance(&mut self.state, frames, threads) {
                None => Ok(()),
                Some(k) => Err((
                    self.state
                        .failure()
                        .expect("a team stops only on an overflow"),
                    k,
                )),
            };
        }
        for (k, frame) in frames.iter().enumerate() {
            self.state.frame = *frame;
            self.state.step();
            if let Some(e) = self.state.failure() {
                return Err((e, k));
            }
        }
        Ok(())
    }
    fn particles(&mut self) -> Vec<Particle> {
        self.state.particles.clone()
    }
    fn forces(&mut self) -> Vec<Force> {
        self.state.forces.clone()
    }
    fn slots(&mut self) -> Vec<Slot> {
        self.state.slots.clone()
    }
    fn failure(&mut self) -> Option<SimError> {
        self.state.failure()
    }
    fn state(&mut self) -> CpuState {
        self.state.duplicate()
    }
    fn restore(&mut self, s: &CpuState) {
        // the model's constants stay (a resume may have changed some: `resume --set`)
        let (params, walls) = (self.state.params, std::mem::take(&mut self.state.walls));
        let gas_params = self.state.gas.as_ref().map(|g| g.g);
        self.state = s.duplicate();
        self.state.params = params;
        self.state.walls = walls;
        if let (Some(g), Some(p)) = (self.state.gas.as_mut(), gas_params) {
            g.g = p;
        }
    }
    fn gas(&mut self) -> Option<(Vec<crate::gas::GasCell>, f32)> {
        self.state
            .gas
            .as_ref()
            .map(|g| (g.cells.clone(), g.residual))
    }
}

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
            let settled = settling.settled_after_chunk(&particles);
            let gas = self.engine.gas();
            let gas = gas.as_ref().map(|(c, r)| (c.as_slice(), *r));
            if let Some(fault) = crate::health::check(&self.model, 0.0, &particles, gas) {
                return Err(SettleError::Health {
                    fault,
                    t: settling.time,
                });
            }
            if settled {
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
    Health { fault: crate::health::Fault, t: f64 },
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
        let chunk = ((2e-3 / model.delta_t).ceil() as u64).max(1);
        Some(Settling {
            chunk,
            done: 0,
            time: 0.0,
            chunk_time: chunk as f64 * model.delta_t,
            t_min: (2.0 * top / crate::model::G).sqrt(),
            speed: rule.speed,
            max_time: rule.max_time,
        })
    }

    /// Counts one more chunk of settling that left the bed's particles as `particles`;
    /// whether the bed has now settled.
    pub fn settled_after_chunk(&mut self, particles: &[Particle]) -> bool {
        self.time += self.chunk_time;
        let rms = crate::diagnostics::rms_speed(particles);
        (self.time >= self.t_min && rms < self.speed) || self.time >= self.max_time
    }
}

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
