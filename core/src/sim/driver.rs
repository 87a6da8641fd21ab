//! The driver of a bed, without IO: it owns settle → shake → record → health → checkpoint →
//! stop, and says at each turn what it wants next ([`Want`]): advance the bed so many steps,
//! read it back, write the records due, or stop. The host does each of them however it can —
//! blocking on native, awaited in the browser, a GPU ensemble's beds together — and tells the
//! driver what came of it ([`Driver::advanced`], [`Driver::read`], [`Driver::recorded`]).
//! It keeps no clock and touches no file: what it decides depends on the steps alone.
//!
//! A host's loop, in outline:
//!
//! ```text
//! loop {
//!     match driver.poll() {
//!         Want::Advance { steps, at_rest } => { advance the bed; driver.advanced(steps) }
//!         Want::Read { forces } => { read it back; driver.read(model, base, &reading)? }
//!         Want::Record(due) => { write what is due; driver.recorded() }
//!         Want::Flow(flow) => return flow,
//!     }
//! }
//! ```
//!
//! A signal or the host's wish for its turn back goes in by [`Driver::signal`] and
//! [`Driver::pause`]; the driver heeds them where it would next advance.

use crate::common::cadence::Cadence;
use crate::common::error::SimError;
use crate::common::gas::GasReading;
use crate::common::layout::Particle;
use crate::common::model::Model;
pub use crate::common::reading::Reading;
use crate::common::stop::piece;
use crate::measure::health::{self, Fault};
use crate::sim::settling::{SettleError, Settling};
use std::fmt;

/// What the driver wants of its host next.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Want {
    /// Advance the bed `steps` steps (a host may take fewer and say so): with the base at rest
    /// while it settles (`at_rest`; the clock stays), else following the base's motion.
    Advance { steps: u64, at_rest: bool },
    /// Read the bed back (its forces too when `forces`: a series row is due) and hand it to
    /// [`Driver::read`].
    Read { forces: bool },
    /// Write the records due, from the reading just handed over, then [`Driver::recorded`].
    Record(Due),
    /// Nothing more until the host drives again: the bed is done, stopped or paused.
    Flow(Flow),
}

/// The records due at a step, in the order a host writes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Due {
    /// The bed has just settled (after [`Driver::settle_time`] s).
    pub settled: bool,
    /// A series row.
    pub row: bool,
    /// A snapshot (only where the scenario writes snapshots).
    pub snapshot: bool,
    /// The strobe snapshot of this base cycle.
    pub strobe: Option<u64>,
    /// A checkpoint: every so often, at a stop, or at a signal while settling.
    pub checkpoint: bool,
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
    /// It stopped early (with a checkpoint where the host keeps one).
    Stopped(Stop),
    /// The host asked for its turn back ([`Driver::pause`], [`Driver::pause_at`]); polling
    /// again goes on.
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
    /// The host's records could not be written.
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

/// What the driver waits for.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Next {
    /// Nothing: it decides afresh.
    Decide,
    /// A reading, for the end of a settling chunk, the records due, or a stop.
    Read(ReadFor),
    /// The records due to be written; then going on, or a flow.
    Record(Due, Option<Flow>),
    /// It has ended (done or stopped).
    End(Flow),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum ReadFor {
    Chunk,
    Records(Due),
    /// A stop's (or a finished run's) checkpoint, then the flow.
    Stop(Flow),
}

/// Where a bed stands and what it is to do (module docs).
#[derive(Debug, Clone)]
pub struct Driver {
    /// Where settling stands while the bed settles; None once it shakes.
    pub settling: Option<Settling>,
    /// How long it settled, s (once it shakes).
    pub settle_time: f64,
    pub cadence: Cadence,
    /// Steps between checkpoints; None: only at a stop or a signal.
    pub checkpoint_every: Option<u64>,
    /// The step to stop at, with a checkpoint.
    pub stop_at: Option<u64>,
    /// The step to pause at (the host's turn back, without a checkpoint).
    pub pause_at: Option<u64>,
    /// The time of the last checkpoint written (a resume's own), s.
    pub last_checkpoint: Option<f64>,
    /// The most steps one advance takes (a host looks at its signals between advances).
    pub piece: u64,
    /// Steps since the end of settling.
    step: u64,
    /// Δt, s.
    delta_t: f64,
    /// Whether the scenario writes snapshots.
    snapshots: bool,
    /// The current step's records are taken (or on disk already: a resumed run).
    records_done: bool,
    signal: bool,
    pause: bool,
    next: Next,
}

impl Driver {
    /// A bed of `model` from its fill: it settles by the scenario's rule (when it settles),
    /// then shakes for `time.duration`. A bed that does not settle has settled before its
    /// first step (the host is told so first).
    pub fn new(model: &Model, fill: &[Particle]) -> Driver {
        let settling = Settling::new(model, fill);
        let next = match settling {
            None => Next::Record(
                Due {
                    settled: true,
                    ..Due::default()
                },
                None,
            ),
            Some(_) => Next::Decide,
        };
        Driver::at(model, settling, 0, next)
    }

    /// A bed going on from where a checkpoint left it: settling as `settling` says (None: it
    /// shakes, at the checkpoint's `step`, whose records are on disk), having settled for
    /// `settle_time` s, its last checkpoint at `checkpoint` s.
    pub fn resumed(
        model: &Model,
        settling: Option<Settling>,
        step: u64,
        settle_time: f64,
        checkpoint: f64,
    ) -> Driver {
        let mut d = Driver::at(model, settling, step, Next::Decide);
        d.records_done = d.settling.is_none();
        d.settle_time = settle_time;
        d.last_checkpoint = Some(checkpoint);
        d
    }

    /// A bed shaking at step `step`, its records there still to take (a test's, or a host's
    /// that sets its bed's state itself).
    pub fn shaking_at(model: &Model, step: u64) -> Driver {
        Driver::at(model, None, step, Next::Decide)
    }

    fn at(model: &Model, settling: Option<Settling>, step: u64, next: Next) -> Driver {
        Driver {
            settling,
            settle_time: 0.0,
            cadence: Cadence::new(model),
            checkpoint_every: None,
            stop_at: None,
            pause_at: None,
            last_checkpoint: None,
            piece: piece(model.params.n_particles as u64),
            step,
            delta_t: model.delta_t,
            snapshots: model.scenario.output.snapshots,
            records_done: false,
            signal: false,
            pause: false,
            next,
        }
    }

    /// Whether the bed still settles.
    pub fn settles(&self) -> bool {
        self.settling.is_some()
    }

    /// Steps since the end of settling.
    pub fn step(&self) -> u64 {
        self.step
    }

    /// Simulated time since the end of settling, s.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.delta_t
    }

    /// A signal came: the bed stops where it would next advance, with a checkpoint.
    pub fn signal(&mut self) {
        self.signal = true;
    }

    /// The host wants its turn back where the bed would next advance ([`Flow::Paused`]).
    pub fn pause(&mut self) {
        self.pause = true;
    }

    /// What the driver wants now. Asking again before answering asks the same (a pause the
    /// host asked for with [`Driver::pause`] is said once; one at `pause_at` as long as the bed
    /// stands there).
    pub fn poll(&mut self) -> Want {
        match self.next {
            Next::Read(why) => Want::Read {
                forces: matches!(why, ReadFor::Records(d) if d.row),
            },
            Next::Record(due, _) => Want::Record(due),
            Next::End(flow) => Want::Flow(flow),
            Next::Decide if self.settling.is_some() => self.decide_settling(),
            Next::Decide => self.decide_shaking(),
        }
    }

    fn decide_settling(&mut self) -> Want {
        if self.signal {
            // a checkpoint to go on settling from
            self.next = Next::Record(
                Due {
                    checkpoint: true,
                    ..Due::default()
                },
                Some(Flow::Stopped(Stop::Signal)),
            );
            return self.poll();
        }
        if std::mem::take(&mut self.pause) {
            return Want::Flow(Flow::Paused);
        }
        let s = self.settling.as_mut().expect("a settling bed");
        if s.done >= s.chunk {
            // a chunk already whole (a checkpoint that says so): its end is due, not a step
            s.done = 0;
            self.next = Next::Read(ReadFor::Chunk);
            return self.poll();
        }
        Want::Advance {
            steps: (s.chunk - s.done).min(self.piece.max(1)),
            at_rest: true,
        }
    }

    fn decide_shaking(&mut self) -> Want {
        let step = self.step;
        if !self.records_done {
            self.records_done = true;
            let due = self.due(step);
            if due != Due::default() {
                self.next = Next::Read(ReadFor::Records(due));
                return self.poll();
            }
        }
        if step >= self.cadence.total {
            self.next = Next::End(Flow::Done);
            return self.poll();
        }
        let stop = if self.signal {
            Some(Stop::Signal)
        } else if self.stop_at == Some(step) {
            Some(Stop::StopAt)
        } else {
            None
        };
        if let Some(why) = stop {
            // healthy, and with a checkpoint unless the last one stands here
            self.next = if self.last_checkpoint != Some(self.time()) {
                Next::Read(ReadFor::Stop(Flow::Stopped(why)))
            } else {
                Next::End(Flow::Stopped(why))
            };
            return self.poll();
        }
        if self.pause_at == Some(step) || std::mem::take(&mut self.pause) {
            self.pause = false;
            return Want::Flow(Flow::Paused);
        }
        let mut next = self
            .next_look(step)
            .min(step.saturating_add(self.piece.max(1)));
        if let Some(u) = self.pause_at.filter(|&u| u > step) {
            next = next.min(u);
        }
        Want::Advance {
            steps: next - step,
            at_rest: false,
        }
    }

    /// The records due at shaking step `step`.
    fn due(&self, step: u64) -> Due {
        let (row, snapshot) = self.cadence.wants(step);
        let total = self.cadence.total;
        Due {
            settled: false,
            row,
            snapshot: snapshot && self.snapshots,
            strobe: self.cadence.strobe_at(step),
            checkpoint: self
                .checkpoint_every
                .is_some_and(|k| step > 0 && step.is_multiple_of(k) && step < total),
        }
    }

    /// The first step after `step` at which a shaking bed needs looking at: its next record
    /// or checkpoint, its stop, or its end.
    fn next_look(&self, step: u64) -> u64 {
        let mut next = self.cadence.next(step);
        if let Some(k) = self.checkpoint_every {
            next = next.min((step / k + 1) * k);
        }
        if let Some(k) = self.stop_at.filter(|&k| k > step) {
            next = next.min(k);
        }
        next
    }

    /// The host advanced the bed `steps` steps of those asked for (at most that many).
    pub fn advanced(&mut self, steps: u64) {
        if steps == 0 {
            return;
        }
        match self.settling.as_mut() {
            Some(s) => {
                s.done += steps;
                debug_assert!(s.done <= s.chunk, "an advance past a settling chunk's end");
                if s.done >= s.chunk {
                    s.done = 0;
                    self.next = Next::Read(ReadFor::Chunk);
                }
            }
            None => {
                self.step += steps;
                self.records_done = false;
            }
        }
    }

    /// The host's advance failed with `e` (its time as the host's clock had it): the failure
    /// to stop with, timed as the driver knows the bed (settling time while it settles).
    pub fn failed(&self, e: SimError) -> Failure {
        match &self.settling {
            Some(s) => {
                let t0 = s.time + s.done as f64 * self.delta_t;
                let t = t0 + e.t();
                Failure::Settle(SettleError::Sim(e.at(t)))
            }
            None => Failure::Sim(e),
        }
    }

    /// The reading the driver asked for, of a bed of `model` whose base stands at height
    /// `base`, m (ignored while it settles: the base is at rest): the health check, then the
    /// settling rule at a chunk's end, or the records due.
    pub fn read(&mut self, model: &Model, base: f64, reading: &Reading) -> Result<(), Failure> {
        let Next::Read(why) = self.next else {
            return Ok(());
        };
        match why {
            ReadFor::Chunk => {
                let s = self.settling.as_mut().expect("a settling bed");
                let settled = s.count_chunk(&reading.particles);
                let t = s.time;
                if let Some(fault) = judge(model, 0.0, reading) {
                    return Err(Failure::Settle(SettleError::Health { fault, t }));
                }
                self.next = Next::Decide;
                if settled {
                    self.settle_time = t;
                    self.settling = None;
                    self.records_done = false;
                    // a checkpoint written while settling is no place to go on from once
                    // shaking
                    self.last_checkpoint = None;
                    self.next = Next::Record(
                        Due {
                            settled: true,
                            ..Due::default()
                        },
                        None,
                    );
                }
            }
            ReadFor::Records(due) => {
                self.look(model, base, reading)?;
                self.next = Next::Record(due, None);
            }
            ReadFor::Stop(flow) => {
                self.look(model, base, reading)?;
                let due = Due {
                    checkpoint: true,
                    ..Due::default()
                };
                self.next = Next::Record(due, Some(flow));
            }
        }
        Ok(())
    }

    /// A reading the host took for itself (a page's frame): the health check of a shaking bed
    /// at a record (a settling bed's is made at each chunk's end).
    pub fn look(&self, model: &Model, base: f64, reading: &Reading) -> Result<(), Failure> {
        if self.settling.is_some() {
            return Ok(());
        }
        match judge(model, base, reading) {
            Some(fault) => Err(Failure::Health {
                fault,
                t: self.time(),
                step: self.step,
            }),
            None => Ok(()),
        }
    }

    /// A bed that has shaken to its end gets a checkpoint there, unless its last one stands
    /// there (a finished run that keeps a checkpoint: lengthening it goes on from its end);
    /// the driver then says [`Flow::Done`] again.
    pub fn checkpoint_at_end(&mut self) {
        if self.next == Next::End(Flow::Done) && self.last_checkpoint != Some(self.time()) {
            self.next = Next::Read(ReadFor::Stop(Flow::Done));
        }
    }

    /// The host wrote the records due.
    pub fn recorded(&mut self) {
        let Next::Record(due, then) = self.next else {
            return;
        };
        if due.checkpoint {
            self.last_checkpoint = Some(self.time());
        }
        self.next = match then {
            None => Next::Decide,
            Some(flow) => Next::End(flow),
        };
    }
}

/// The health checks ([`health::check`]) of a bed of `model` read back as `reading`, its base
/// at height `base`, m: the one place they are called from.
fn judge(model: &Model, base: f64, reading: &Reading) -> Option<Fault> {
    let gas = reading.gas.as_ref().map(GasReading::view);
    health::check(model, base, &reading.particles, gas)
}
