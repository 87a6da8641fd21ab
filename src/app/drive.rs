//! The native host of the [`Driver`]: a bed read and advanced by blocking calls, its records
//! written by the caller's [`Records`] — for `vibrobed run` and `resume`, a sweep member on
//! the CPU or a GPU, each replica of a GPU ensemble, and the Python Simulation.
//!
//! The driver (sim/driver.rs) decides what happens at each step; [`run`] does what it asks
//! for one simulation, from record to record, looking at the caller's signal and pause
//! before each advance. A GPU ensemble advances its beds together and lets each replica's
//! driver see to it at its own steps ([`write_due`] writes what one asks for).

use crate::common::gas::GasReading;
use crate::common::layout::{Force, Particle};
use crate::common::model::Model;
use crate::measure::diagnostics::{series_row_now, SeriesRow};
use crate::sim::driver::{Driver, Due, Reading, Want};
pub use crate::sim::driver::{Failure, Flow, Stop};
use crate::sim::Simulation;
use std::time::Instant;

/// What the host reads of a bed.
pub trait Bed {
    fn model(&self) -> &Model;
    /// Steps since the end of settling.
    fn step(&self) -> u64;
    fn particles(&mut self) -> Vec<Particle>;
    fn forces(&mut self) -> Vec<Force>;
    fn gas(&mut self) -> Option<GasReading>;
    /// The simulation itself, when the bed is one (a run's checkpoint holds its engine).
    fn simulation(&mut self) -> Option<&mut Simulation> {
        None
    }

    /// Simulated time since the end of settling, s.
    fn time(&self) -> f64 {
        self.step() as f64 * self.model().delta_t
    }

    /// The bed read back: its particles and gas, and its forces when `forces`.
    fn read(&mut self, forces: bool) -> Reading {
        Reading {
            particles: self.particles(),
            forces: forces.then(|| self.forces()),
            gas: self.gas(),
        }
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
    fn gas(&mut self) -> Option<GasReading> {
        self.engine.gas()
    }
    fn simulation(&mut self) -> Option<&mut Simulation> {
        Some(self)
    }
}

/// What the bed looks like at a record: its particles, gas (and forces, when read) as just
/// read back.
pub struct Now<'a> {
    pub particles: &'a [Particle],
    pub forces: Option<&'a [Force]>,
    pub gas: Option<&'a GasReading>,
    /// The base's height, m.
    pub base_z: f64,
}

impl Now<'_> {
    /// The series row of `bed` at this record (its forces read back for the base's force
    /// where the reading has none).
    pub fn series_row(&self, bed: &mut dyn Bed) -> SeriesRow {
        let read;
        let forces = match self.forces {
            Some(f) => f,
            None => {
                read = bed.forces();
                &read
            }
        };
        series_row_now(
            bed.model(),
            bed.time(),
            self.base_z,
            self.particles,
            forces,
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
    /// (`driver` says where the bed stands). Only a run writes one.
    fn checkpoint(&mut self, _bed: &mut dyn Bed, _driver: &Driver) -> anyhow::Result<()> {
        Ok(())
    }
    /// The bed has advanced (for a progress bar).
    fn advanced(&mut self, _bed: &dyn Bed) {}
    /// Whether a series row reads the forces (the base's force): where not, they are not
    /// read back.
    fn reads_forces(&self) -> bool {
        true
    }
}

/// Writes the records `due` of `bed` at its step from `reading` (the driver's last), the base
/// at `base_z`, m, each after the one before it; then tells the driver.
pub fn write_due(
    records: &mut dyn Records,
    bed: &mut dyn Bed,
    driver: &mut Driver,
    due: Due,
    reading: Option<&Reading>,
    base_z: f64,
) -> Result<(), Failure> {
    let rec = |r: anyhow::Result<()>| r.map_err(Failure::Records);
    if due.settled {
        rec(records.settled(bed, driver.settle_time))?;
    }
    if let Some(reading) = reading.filter(|_| due.row || due.snapshot || due.strobe.is_some()) {
        let now = Now {
            particles: &reading.particles,
            forces: reading.forces.as_deref(),
            gas: reading.gas.as_ref(),
            base_z,
        };
        if due.row {
            rec(records.row(bed, &now))?;
        }
        if due.snapshot {
            rec(records.snapshot(bed, &now))?;
        }
        if let Some(cycle) = due.strobe {
            rec(records.strobe(bed, &now, cycle))?;
        }
    }
    if due.checkpoint {
        rec(records.checkpoint(bed, driver))?;
    }
    driver.recorded();
    Ok(())
}

/// Wall time of the driving, s.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WallTimes {
    /// Settling.
    pub settle: f64,
    /// Shaking (stepping and records).
    pub shake: f64,
    /// Of the shaking, the records: reading the bed back, its health check and the records.
    pub records: f64,
}

/// Drives one simulation on as `driver` says: the rest of its settling, then its shaking,
/// record by record, until its end, a stop (`signal()` true, or the driver's `stop_at`), its
/// `pause_at`, or `pause()` true (asked before each advance of at most the driver's `piece`
/// steps); the wall time it took is added to `walls`.
pub fn run(
    driver: &mut Driver,
    sim: &mut Simulation,
    records: &mut dyn Records,
    signal: &dyn Fn() -> bool,
    pause: &mut dyn FnMut() -> bool,
    walls: &mut WallTimes,
) -> Result<Flow, Failure> {
    let mut reading = None;
    loop {
        if signal() {
            driver.signal();
        }
        let t0 = Instant::now();
        let settling = driver.settles();
        let want = driver.poll();
        match want {
            Want::Advance { steps, at_rest } => {
                if pause() {
                    // the driver says Paused next
                    driver.pause();
                    continue;
                }
                let done = match at_rest {
                    true => sim.advance_at_rest(steps),
                    false => sim.advance(steps),
                };
                done.map_err(|e| driver.failed(e))?;
                driver.advanced(steps);
                records.advanced(sim);
            }
            Want::Read { forces } => {
                let read = sim.read(forces && records.reads_forces());
                let base = sim.frame_at(sim.step).base_height();
                driver.read(&sim.model, base, &read)?;
                reading = Some(read);
            }
            Want::Record(due) => {
                let base_z = sim.frame_at(sim.step).base_z as f64;
                write_due(records, sim, driver, due, reading.as_ref(), base_z)?;
            }
            Want::Flow(flow) => return Ok(flow),
        }
        let took = t0.elapsed().as_secs_f64();
        match (settling, want) {
            (true, _) => walls.settle += took,
            (false, Want::Advance { .. }) => walls.shake += took,
            // the records are part of the shaking
            (false, _) => {
                walls.shake += took;
                walls.records += took;
            }
        }
    }
}
