//! The one driver of a bed: settle → shake → record → health → checkpoint → signal, for every
//! caller — `vibrobed run` and `resume`, a sweep member on the CPU or a GPU, each replica of a
//! GPU ensemble, and the Python Simulation.
//!
//! [`Drive`] holds where a bed stands (settling, or shaking with its record cadence,
//! checkpoints and stop) and decides what it needs at each step: at a record it reads the bed
//! back, checks its health and hands it to the caller's [`Records`] (files for a run, a
//! summary for a sweep member, tables for Python). [`Drive::run`] advances one simulation from
//! record to record; a GPU ensemble advances its beds together and lets each replica's Drive
//! see to it at its own steps ([`Drive::settle_chunk`], [`Drive::records`], [`Drive::next`]).

use crate::base::cadence::Cadence;
use crate::base::error::SimError;
use crate::base::gas::GasReading;
use crate::base::layout::{Force, Particle};
use crate::base::model::Model;
use crate::base::stop::piece;
use crate::measure::diagnostics::{series_row_now, SeriesRow};
use crate::measure::health::{self, Fault};
use crate::sim::{SettleError, Settling, Simulation};
use std::fmt;

/// The gas grid as read back: its cells and the last update's residual, 1/s.
pub type Gas = GasReading;

/// What the driver reads of a bed.
pub trait Bed {
    fn model(&self) -> &Model;
    /// Steps since the end of settling.
    fn step(&self) -> u64;
    fn particles(&mut self) -> Vec<Particle>;
    fn forces(&mut self) -> Vec<Force>;
    fn gas(&mut self) -> Option<Gas>;
    /// The simulation itself, when the bed is one (a run's checkpoint holds its engine).
    fn simulation(&mut self) -> Option<&mut Simulation> {
        None
    }

    /// Simulated time since the end of settling, s.
    fn time(&self) -> f64 {
        self.step() as f64 * self.model().delta_t
    }
}

impl Bed for Simulation {
    fn model(&self) -> &Model {
        &self.model
    }
    fn step(&self) -> u64 {
        self.step
    }
    fn particles(&mut self) -> Vec<Particle> {
        self.engine.particles()
    }
    fn forces(&mut self) -> Vec<Force> {
        self.engine.forces()
    }
    fn gas(&mut self) -> Option<Gas> {
        self.engine.gas()
    }
    fn simulation(&mut self) -> Option<&mut Simulation> {
        Some(self)
    }
}

/// What the bed looks like at a record: its particles and gas as just read back.
pub struct Now<'a> {
    pub particles: &'a [Particle],
    pub gas: Option<&'a Gas>,
    /// The base's height, m.
    pub base_z: f64,
}

impl Now<'_> {
    /// The series row of `bed` at this record (its forces read back for the base's force).
    pub fn series_row(&self, bed: &mut dyn Bed) -> SeriesRow {
        let forces = bed.forces();
        series_row_now(
            bed.model(),
            bed.time(),
            self.base_z,
            self.particles,
            &forces,
            self.gas,
        )
    }
}

/// What a caller does with a bed's records. Each is called after the bed passed its health
/// check at that step; an error stops the bed.
pub trait Records {
    /// The bed has settled, after `settle_time` s of settling.
    fn settled(&mut self, _bed: &mut dyn Bed, _settle_time: f64) -> anyhow::Result<()> {
        Ok(())
    }
    /// A series row is due.
    fn row(&mut self, bed: &mut dyn Bed, now: &Now) -> anyhow::Result<()>;
    /// A snapshot is due.
    fn snapshot(&mut self, bed: &mut dyn Bed, now: &Now) -> anyhow::Result<()>;
    /// The strobe snapshot of base cycle `cycle` is due (`output.strobe`; only a run writes
    /// one).
    fn strobe(&mut self, _bed: &mut dyn Bed, _now: &Now, _cycle: u64) -> anyhow::Result<()> {
        Ok(())
    }
    /// A checkpoint is due: every so often, at a stop, or at a signal while settling
    /// (`drive` says where the bed stands). Only a run writes one.
    fn checkpoint(&mut self, _bed: &mut dyn Bed, _drive: &Drive) -> anyhow::Result<()> {
        Ok(())
    }
    /// The bed has advanced (for a progress bar).
    fn advanced(&mut self, _bed: &dyn Bed) {}
}

/// Wall time of the driving, s.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Walls {
    /// Settling.
    pub settle: f64,
    /// Shaking (stepping and records).
    pub shake: f64,
    /// Of the shaking, the records: reading the bed back, its health check and the records.
    pub records: f64,
}

/// Why a bed stopped before its end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// SIGINT or SIGTERM.
    Signal,
    /// `--stop-at`.
    StopAt,
}

/// How a stretch of driving ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// The bed has shaken for its whole duration.
    Done,
    /// It stopped early (with a checkpoint where the caller keeps one).
    Stopped(Stop),
    /// The caller asked for its turn back (`pause`); drive again to go on.
    Paused,
}

/// Why a bed failed.
#[derive(Debug)]
pub enum Failure {
    /// A pass overflowed or a GPU dispatch stopped short, at shaking time `t` of the error.
    Sim(SimError),
    /// Settling failed (an overflow, or a health check at the end of a chunk).
    Settle(SettleError),
    /// A health check at a record failed.
    Health { fault: Fault, t: f64, step: u64 },
    /// The caller's records could not be written.
    Records(anyhow::Error),
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Sim(e) => write!(f, "{e}"),
            Failure::Settle(e) => write!(f, "{e}"),
            Failure::Health { fault, t, step } => {
                write!(
                    f,
                    "health check failed at t = {t:.6} s (step {step}): {fault}"
                )
            }
            Failure::Records(e) => write!(f, "{e:#}"),
        }
    }
}

impl std::error::Error for Failure {}

/// Where a bed stands and what it is to do.
#[derive(Debug, Clone)]
pub struct Drive {
    /// Where settling stands while the bed settles; None once it shakes.
    pub settling: Option<Settling>,
    /// How long it settled, s (once it shakes).
    pub settle_time: f64,
    pub cadence: Cadence,
    /// Steps between checkpoints; None: only at a stop or a signal.
    pub checkpoint_every: Option<u64>,
    /// The step to stop at, with a checkpoint.
    pub stop_at: Option<u64>,
    /// The time of the last checkpoint written (a resume's own), s.
    pub last_checkpoint: Option<f64>,
    /// The current step's records are on disk already (a resumed run).
    pub records_done: bool,
    /// The bed starts without settling (`settle.max_time = 0`): the caller is told it has
    /// settled before its first step.
    unsettled_start: bool,
    /// Wall time of this stretch of driving.
    pub walls: Walls,
}

impl Drive {
    /// A bed of `model` from its fill: it settles by the scenario's rule (when it settles),
    /// then shakes for `time.duration`.
    pub fn new(model: &Model, fill: &[Particle]) -> Drive {
        let settling = Settling::new(model, fill);
        Drive {
            unsettled_start: settling.is_none(),
            settling,
            settle_time: 0.0,
            cadence: Cadence::new(model),
            checkpoint_every: None,
            stop_at: None,
            last_checkpoint: None,
            records_done: false,
            walls: Walls::default(),
        }
    }

    /// A bed going on from where a checkpoint left it: settling as `settling` says (None: it
    /// shakes, at the checkpoint's step, whose records are on disk), having settled for
    /// `settle_time` s, its last checkpoint at `checkpoint` s.
    pub fn resumed(
        model: &Model,
        settling: Option<Settling>,
        settle_time: f64,
        checkpoint: f64,
    ) -> Drive {
        Drive {
            records_done: settling.is_none(),
            settling,
            settle_time,
            cadence: Cadence::new(model),
            checkpoint_every: None,
            stop_at: None,
            last_checkpoint: Some(checkpoint),
            unsettled_start: false,
            walls: Walls::default(),
        }
    }

    /// Whether the bed still settles.
    pub fn settles(&self) -> bool {
        self.settling.is_some()
    }

    /// The first step after `step` at which a shaking bed needs looking at: its next record
    /// or checkpoint, its stop, or its end.
    pub fn next(&self, step: u64) -> u64 {
        let mut next = self.cadence.next(step);
        if let Some(k) = self.checkpoint_every {
            next = next.min((step / k + 1) * k);
        }
        if let Some(k) = self.stop_at.filter(|&k| k > step) {
            next = next.min(k);
        }
        next
    }

    /// A settling bed at the end of one of its chunks: its rule and health, and when it has
    /// settled the caller's `settled`. Returns whether it has.
    pub fn settle_chunk(
        &mut self,
        bed: &mut dyn Bed,
        records: &mut dyn Records,
    ) -> Result<bool, Failure> {
        let settling = self.settling.as_mut().expect("a settling bed");
        let particles = bed.particles();
        let gas = bed.gas();
        let settled = settling
            .after_chunk(bed.model(), &particles, gas.as_ref())
            .map_err(Failure::Settle)?;
        if settled {
            self.settle_time = settling.time;
            self.settling = None;
            self.records_done = false;
            // a checkpoint written while settling is no place to go on from once shaking
            self.last_checkpoint = None;
            records
                .settled(bed, self.settle_time)
                .map_err(Failure::Records)?;
        }
        Ok(settled)
    }

    /// A shaking bed at its step: the records due (each after the health check of the state
    /// read back). Returns whether the bed has reached its end.
    pub fn records(
        &mut self,
        bed: &mut dyn Bed,
        records: &mut dyn Records,
    ) -> Result<bool, Failure> {
        let step = bed.step();
        let (row, snap) = self.cadence.wants(step);
        let snap = snap && bed.model().scenario.output.snapshots;
        let strobe = self.cadence.strobe_at(step);
        let total = self.cadence.total;
        let ck = self
            .checkpoint_every
            .is_some_and(|k| step > 0 && step.is_multiple_of(k) && step < total);
        if !self.records_done && (row || snap || strobe.is_some() || ck) {
            let (particles, gas, base_z) = self.healthy(bed)?;
            let now = Now {
                particles: &particles,
                gas: gas.as_ref(),
                base_z,
            };
            if row {
                records.row(bed, &now).map_err(Failure::Records)?;
            }
            if snap {
                records.snapshot(bed, &now).map_err(Failure::Records)?;
            }
            if let Some(cycle) = strobe {
                records.strobe(bed, &now, cycle).map_err(Failure::Records)?;
            }
            if ck {
                self.checkpoint(bed, records)?;
            }
        }
        self.records_done = false;
        Ok(step >= total)
    }

    /// The bed read back, once it has passed its health check.
    fn healthy(&self, bed: &mut dyn Bed) -> Result<(Vec<Particle>, Option<Gas>, f64), Failure> {
        let particles = bed.particles();
        let gas = bed.gas();
        let frame = bed.model().frame(bed.step());
        let fault = health::check(
            bed.model(),
            frame.base_height(),
            &particles,
            gas.as_ref().map(GasReading::view),
        );
        match fault {
            Some(fault) => Err(Failure::Health {
                fault,
                t: bed.time(),
                step: bed.step(),
            }),
            None => Ok((particles, gas, frame.base_z as f64)),
        }
    }

    fn checkpoint(&mut self, bed: &mut dyn Bed, records: &mut dyn Records) -> Result<(), Failure> {
        records.checkpoint(bed, self).map_err(Failure::Records)?;
        self.last_checkpoint = Some(bed.time());
        Ok(())
    }

    /// A shaking bed stopped, or finished, at its step: healthy, and with a checkpoint unless
    /// the last one stands here (a finished run that keeps a checkpoint calls it too, so that
    /// its checkpoint stands at its end).
    pub fn stop(&mut self, bed: &mut dyn Bed, records: &mut dyn Records) -> Result<(), Failure> {
        if self.last_checkpoint != Some(bed.time()) {
            self.healthy(bed)?;
            self.checkpoint(bed, records)?;
        }
        Ok(())
    }

    /// Drives one simulation on: the rest of its settling, then its shaking, record by record,
    /// until its end, a stop (`signal()` true, or `stop_at`), step `until`, or `pause()` true
    /// (asked before each advance of at most [`piece`] steps).
    pub fn run(
        &mut self,
        sim: &mut Simulation,
        records: &mut dyn Records,
        signal: &dyn Fn() -> bool,
        pause: &mut dyn FnMut() -> bool,
        until: Option<u64>,
    ) -> Result<Flow, Failure> {
        let piece = piece(sim.model.params.n_particles as u64);
        if std::mem::take(&mut self.unsettled_start) {
            records.settled(sim, 0.0).map_err(Failure::Records)?;
        }
        let t0 = std::time::Instant::now();
        let settled = self.settle(sim, records, signal, pause, piece);
        self.walls.settle += t0.elapsed().as_secs_f64();
        if let Some(flow) = settled? {
            return Ok(flow);
        }
        let t0 = std::time::Instant::now();
        let flow = self.shake(sim, records, signal, pause, until, piece);
        self.walls.shake += t0.elapsed().as_secs_f64();
        flow
    }

    /// The rest of the settling of [`Drive::run`]: Some(flow) when it stops there.
    fn settle(
        &mut self,
        sim: &mut Simulation,
        records: &mut dyn Records,
        signal: &dyn Fn() -> bool,
        pause: &mut dyn FnMut() -> bool,
        piece: u64,
    ) -> Result<Option<Flow>, Failure> {
        while let Some(settling) = self.settling.as_mut() {
            if signal() {
                records.checkpoint(sim, self).map_err(Failure::Records)?;
                self.last_checkpoint = Some(0.0);
                return Ok(Some(Flow::Stopped(Stop::Signal)));
            }
            if pause() {
                return Ok(Some(Flow::Paused));
            }
            let k = (settling.chunk - settling.done).min(piece.max(1));
            let t0 = settling.time + settling.done as f64 * sim.model.delta_t;
            if let Err(e) = sim.advance_at_rest(k) {
                let t = t0 + e.t();
                return Err(Failure::Settle(SettleError::Sim(e.at(t))));
            }
            settling.done += k;
            if settling.done == settling.chunk {
                settling.done = 0;
                self.settle_chunk(sim, records)?;
            }
            records.advanced(sim);
        }
        Ok(None)
    }

    /// The shaking of [`Drive::run`].
    fn shake(
        &mut self,
        sim: &mut Simulation,
        records: &mut dyn Records,
        signal: &dyn Fn() -> bool,
        pause: &mut dyn FnMut() -> bool,
        until: Option<u64>,
        piece: u64,
    ) -> Result<Flow, Failure> {
        loop {
            let t0 = std::time::Instant::now();
            let done = self.records(sim, records);
            self.walls.records += t0.elapsed().as_secs_f64();
            if done? {
                return Ok(Flow::Done);
            }
            let step = sim.step;
            let stop = if signal() {
                Some(Stop::Signal)
            } else if self.stop_at == Some(step) {
                Some(Stop::StopAt)
            } else {
                None
            };
            if let Some(why) = stop {
                self.stop(sim, records)?;
                return Ok(Flow::Stopped(why));
            }
            if until == Some(step) || pause() {
                // this step's records are taken: going on must not take them again
                self.records_done = true;
                return Ok(Flow::Paused);
            }
            let mut next = self.next(step).min(step + piece);
            if let Some(u) = until.filter(|&u| u > step) {
                next = next.min(u);
            }
            sim.advance(next - step).map_err(Failure::Sim)?;
            records.advanced(sim);
        }
    }
}
