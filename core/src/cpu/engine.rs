//! What runs the passes: the engine a simulation drives, and the CPU reference engine.

use crate::common::error::SimError;
use crate::common::gas::GasReading;
use crate::common::layout::{BaseFrame, Force, Particle, Slot};
use crate::common::model::Model;
use crate::cpu::adapt::{Adapt, Executor, LOOK_STEPS, MIN_STEPS};
use crate::cpu::gas::GasState;
use crate::cpu::workers::{elapsed, Workers};
use crate::cpu::CpuState;

/// Beds at least this large run on the host's team when it lends more than one thread.
pub const TEAM_THRESHOLD: usize = 512;

/// What runs the passes: the CPU reference or a GPU (the GPU engine is one only where a thread
/// may block: not in a browser's build, which awaits its read-backs). Natively an engine can go
/// to another thread; in a browser wgpu's handles cannot, and there is one thread
/// ([`wgpu::WasmNotSend`]).
pub trait Engine: wgpu::WasmNotSend {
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
    fn advance(&mut self, frames: &[BaseFrame]) -> Result<(), (SimError, usize)>;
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
    fn gas(&mut self) -> Option<GasReading> {
        None
    }
    /// Every buffer of the bed as a CPU state, for a checkpoint (the GPU reads its buffers
    /// back; the walls and parameters stay with the model).
    fn state(&mut self) -> CpuState;
    /// Puts a checkpoint's buffers in place of the engine's.
    fn restore(&mut self, s: &CpuState);
}

/// The CPU reference engine, on the threads its host lends ([`Workers`]).
pub struct CpuEngine {
    pub state: CpuState,
    /// Whether a batch runs on the team or the serial step, by their measured speed.
    pub adapt: Adapt,
}

impl CpuEngine {
    /// An engine for `particles` of `model` on `workers`.
    pub fn new(
        model: &Model,
        particles: Vec<Particle>,
        workers: &'static dyn Workers,
    ) -> CpuEngine {
        let mut params = model.params;
        params.n_particles = particles.len() as u32;
        let mut state = CpuState::new(params, model.walls.clone(), particles);
        state.workers = workers;
        if let Some(g) = model.gas {
            state.gas = Some(GasState::new(g));
        }
        CpuEngine::from_state(state)
    }

    /// An engine for a state as it stands (on its workers).
    pub fn from_state(state: CpuState) -> CpuEngine {
        CpuEngine {
            state,
            adapt: Adapt::default(),
        }
    }

    /// `frames` on `e`: one step each.
    fn advance_on(&mut self, e: Executor, frames: &[BaseFrame]) -> Result<(), (SimError, usize)> {
        if e == Executor::Team {
            let w = self.state.workers;
            match w.team(&mut self.state, frames) {
                Some(None) => return Ok(()),
                Some(Some(k)) => {
                    return Err((
                        self.state
                            .failure()
                            .expect("a team stops only on an overflow"),
                        k,
                    ))
                }
                // no team: the serial step
                None => {}
            }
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
}

impl Engine for CpuEngine {
    fn backend(&self) -> &'static str {
        "cpu"
    }
    fn device(&self) -> String {
        match self.state.workers.threads() {
            1 => "CPU, 1 thread".to_string(),
            n => format!("CPU, {n} threads"),
        }
    }
    fn advance(&mut self, frames: &[BaseFrame]) -> Result<(), (SimError, usize)> {
        let w = self.state.workers;
        if w.threads() == 1 || self.state.particles.len() < TEAM_THRESHOLD {
            return self.advance_on(Executor::Step, frames);
        }
        // a profile is the team's
        if self.state.profile.is_some() {
            return self.advance_on(Executor::Team, frames);
        }
        let e = self.adapt.next();
        // a look at the other executor takes the batch's first LOOK_STEPS steps only (the
        // rest runs on the choice): on a busy machine a look at the team costs a few times
        // its steps, so a short one keeps the looks' cost under 1 % of a run
        let look = e != self.adapt.choice() && frames.len() >= LOOK_STEPS + MIN_STEPS;
        let split = if look { LOOK_STEPS } else { frames.len() };
        // without a clock nothing is timed: the first choice (the team) stays
        let Some(t0) = w.now() else {
            return self.advance_on(self.adapt.choice(), frames);
        };
        self.advance_on(e, &frames[..split])?;
        self.adapt.record(e, split, elapsed(w, Some(t0)));
        if split < frames.len() {
            // the choice after the look (which the look may have changed)
            let c = self.adapt.choice();
            let t1 = w.now();
            self.advance_on(c, &frames[split..])
                .map_err(|(err, k)| (err, k + split))?;
            self.adapt.record(c, frames.len() - split, elapsed(w, t1));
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
        // the model's constants stay (a resume may have changed some: `resume --set`), and
        // the engine's workers (a checkpoint's state has none lent)
        let (params, walls) = (self.state.params, std::mem::take(&mut self.state.walls));
        let gas_params = self.state.gas.as_ref().map(|g| g.g);
        let workers = self.state.workers;
        self.state = s.duplicate();
        self.state.params = params;
        self.state.walls = walls;
        self.state.workers = workers;
        if let (Some(g), Some(p)) = (self.state.gas.as_mut(), gas_params) {
            g.g = p;
        }
    }
    fn gas(&mut self) -> Option<GasReading> {
        self.state.gas.as_ref().map(|g| GasReading {
            cells: g.cells.clone(),
            residual: g.residual,
        })
    }
}
