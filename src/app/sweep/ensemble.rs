//! Sweep members on the GPU as ensembles: up to [`capacity`] beds of the same scenario (its
//! points differ only in frequency, Γ and seed) advance together in the same dispatches, each
//! in its own block of cells with its own gas grid, rebuild decisions and base frames
//! ([`GpuEngine::ensemble`]).
//!
//! Each replica follows the single run of its point step for step: it fills from its own
//! seed, settles by its own rule (checked every settling chunk by its [`Driver`], as a single
//! run's is; while it settles its base is at rest), then shakes from phase zero from the step
//! it settled on, and records at its own steps with a run's health checks. A replica that has
//! finished (or failed) goes on shaking until the ensemble's last member is done; what it does
//! then is not recorded.

use crate::app::drive::{write_due, Bed, Failure, Records};
use crate::app::sweep::{Member, MemberResult, Recorder};
use crate::common::error::SimError;
use crate::common::gas::GasReading;
use crate::common::layout::{BaseFrame, Force, Particle, MAX_NEIGHBOURS, MAX_SLOTS};
use crate::common::model::Model;
use crate::common::scenario::Scenario;
use crate::common::stop::interrupted;
use crate::common::stop::Interrupted;
use crate::cpu::engine::Engine;
use crate::gpu::engine::GpuEngine;
use crate::gpu::GpuContext;
use crate::sim::backend::choose_step;
use crate::sim::backend::GpuChoice;
use crate::sim::driver::{Driver, Want};
use crate::sim::fill;
use anyhow::{anyhow, Result};

/// Most particles one ensemble holds (all replicas together).
pub const MAX_PARTICLES: usize = 1 << 20;

/// How many beds of `model` one ensemble on this device holds: as many as keep every buffer
/// within the device's largest storage binding and every dispatch within its most workgroups
/// (64 threads each: one per particle, cell or gas face), and at most [`MAX_PARTICLES`] in all.
pub fn capacity(ctx: &GpuContext, model: &Model) -> usize {
    let limits = ctx.device.limits();
    let binding = limits.max_storage_buffer_binding_size as usize;
    let threads = limits.max_compute_workgroups_per_dimension as usize * 64;
    let n = (model.scenario.particles.count as usize).max(1);
    let cells = model.params.n_cells().max(1);
    let faces = model
        .gas
        .map(|g| g.n_xfaces() + g.n_zfaces())
        .unwrap_or(1)
        .max(1);
    // the largest per-particle buffers: the neighbour lists and each history-slot buffer
    let per_particle = (MAX_NEIGHBOURS * 4).max(MAX_SLOTS * 8);
    let beds = [
        binding / per_particle / n,
        MAX_PARTICLES / n,
        threads / n,
        threads / cells,
        binding / (4 * cells),
        threads / faces,
    ];
    beds.into_iter().min().unwrap_or(1).max(1)
}

/// One bed of the ensemble, driven by its own [`Driver`].
struct Replica {
    member: Member,
    model: Model,
    drive: Driver,
    rec: Recorder,
    /// The ensemble step its shaking began on, once it has settled.
    shaking_from: Option<u64>,
    /// Its result once it has finished, or why it failed.
    result: Option<Result<MemberResult>>,
}

impl Replica {
    fn frame(&self, step: u64) -> BaseFrame {
        match self.shaking_from {
            Some(s0) if step >= s0 => self.model.frame(step - s0),
            _ => BaseFrame::default(),
        }
    }

    fn live(&self) -> bool {
        self.result.is_none()
    }

    /// What this replica's driver wants up to its next advance, done on replica `k` (of `n`
    /// particles) of `engine` at ensemble step `step`: Some(the steps it asks for), or None
    /// once it has finished (its result is then set).
    fn serve(
        &mut self,
        engine: &GpuEngine,
        k: usize,
        n: usize,
        step: u64,
    ) -> Result<Option<u64>, Failure> {
        let mut reading = None;
        loop {
            let local = self.drive.step();
            let mut bed = ReplicaBed {
                engine,
                model: &self.model,
                k,
                n,
                step: local,
            };
            match self.drive.poll() {
                Want::Advance { steps, .. } => return Ok(Some(steps)),
                Want::Read { forces } => {
                    let read = bed.read(forces && self.rec.reads_forces());
                    let base = self.model.frame(local).base_height();
                    self.drive.read(&self.model, base, &read)?;
                    reading = Some(read);
                }
                Want::Record(due) => {
                    if due.settled {
                        self.shaking_from = Some(step);
                    }
                    let base_z = self.model.frame(local).base_z as f64;
                    let (rec, drive) = (&mut self.rec, &mut self.drive);
                    write_due(rec, &mut bed, drive, due, reading.as_ref(), base_z)?;
                }
                Want::Flow(_) => {
                    let rec = std::mem::take(&mut self.rec);
                    let mine = bed.particles();
                    let settle_time = self.drive.settle_time;
                    self.result = Some(Ok(rec.finish(self.member.clone(), settle_time, mine)));
                    return Ok(None);
                }
            }
        }
    }
}

/// Replica `k` of an ensemble as the driver reads it: its slice of the particles, forces and
/// gas, its own clock.
struct ReplicaBed<'a> {
    engine: &'a GpuEngine,
    model: &'a Model,
    k: usize,
    n: usize,
    step: u64,
}

impl Bed for ReplicaBed<'_> {
    fn model(&self) -> &Model {
        self.model
    }
    fn step(&self) -> u64 {
        self.step
    }
    fn particles(&mut self) -> Vec<Particle> {
        self.engine
            .read_range(&self.engine.particles, self.k * self.n, self.n)
    }
    fn forces(&mut self) -> Vec<Force> {
        self.engine
            .read_range(&self.engine.forces, self.k * self.n, self.n)
    }
    fn gas(&mut self) -> Option<GasReading> {
        self.engine.replica_gas(self.k)
    }
}

/// Runs `members` of the sweep of `base` on the GPU, [`capacity`] at a time in one ensemble;
/// `progress(k)` is called as the shaking members advance, k member-steps at a time (a
/// member counts `time.duration / Δt` of them in all). A member whose point does not validate
/// gets its error, and so does a member whose bed fails (a health check, an overflow of its
/// own); the others go on. A dispatch that stops short stops its ensemble (every member of it
/// gets the error).
pub fn run_members(
    ctx: &GpuContext,
    base: &Scenario,
    members: &[Member],
    gpu: GpuChoice,
    progress: impl Fn(u64),
) -> Vec<Result<MemberResult>> {
    let per = capacity(ctx, &Model::new(base));
    let mut out = Vec::with_capacity(members.len());
    for group in members.chunks(per) {
        if interrupted() {
            out.extend(group.iter().map(|_| Err(anyhow!(Interrupted))));
            continue;
        }
        out.extend(run_group(ctx, base, group, gpu, &progress));
    }
    out
}

fn run_group(
    ctx: &GpuContext,
    base: &Scenario,
    members: &[Member],
    gpu: GpuChoice,
    progress: &impl Fn(u64),
) -> Vec<Result<MemberResult>> {
    let mut slots: Vec<Option<Result<MemberResult>>> = (0..members.len()).map(|_| None).collect();
    let mut reps = Vec::new();
    let mut index = Vec::new();
    let mut particles: Vec<Particle> = Vec::new();
    for (k, m) in members.iter().enumerate() {
        let s = m.scenario(base);
        if let Err(e) = s.validate() {
            slots[k] = Some(Err(anyhow!("sweep point {}: {e}", m.name())));
            continue;
        }
        let model = Model::new(&s);
        let fill = match fill::fill(&model) {
            Ok(p) => p,
            Err(e) => {
                slots[k] = Some(Err(anyhow!("{}: {e}", m.name())));
                continue;
            }
        };
        let mut drive = Driver::new(&model, &fill);
        // the ensemble bounds its advances itself
        drive.piece = u64::MAX;
        let rep = Replica {
            member: m.clone(),
            rec: Recorder::default(),
            shaking_from: None,
            drive,
            model,
            result: None,
        };
        particles.extend_from_slice(&fill);
        reps.push(rep);
        index.push(k);
    }
    if !reps.is_empty() {
        match advance_group(ctx, &mut reps, &particles, gpu, progress) {
            Ok(()) => {
                for (rep, &k) in reps.iter_mut().zip(&index) {
                    slots[k] = rep.result.take();
                }
            }
            Err(e) => {
                for &k in &index {
                    slots[k] = Some(Err(anyhow!("{e}")));
                }
            }
        }
    }
    slots
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err(anyhow!(Interrupted))))
        .collect()
}

/// Advances the replicas together until each has recorded its run (or failed); each
/// replica's [`Driver`] sees to it at its own steps: the end of each settling chunk, its
/// records with their health checks.
fn advance_group(
    ctx: &GpuContext,
    reps: &mut [Replica],
    particles: &[Particle],
    gpu: GpuChoice,
    progress: &impl Fn(u64),
) -> Result<()> {
    let first = &reps[0].model;
    for r in reps.iter() {
        // the points of a sweep share every constant but the base motion
        let same = bytemuck::bytes_of(&r.model.params) == bytemuck::bytes_of(&first.params)
            && r.model.walls == first.walls
            && r.model.gas == first.gas;
        if !same {
            return Err(anyhow!(
                "{}: its constants differ from {}'s, so it cannot join its ensemble",
                r.member.name(),
                reps[0].member.name()
            ));
        }
    }
    let n = particles.len() / reps.len();
    let mut engine = GpuEngine::ensemble(ctx.clone(), first, particles, reps.len());
    choose_step(&mut engine, gpu)?;
    let dt = first.delta_t;
    let mut step = 0u64;
    loop {
        // each replica's driver does what it wants up to its next advance
        let mut next = u64::MAX;
        for (k, r) in reps.iter_mut().enumerate() {
            if !r.live() {
                continue;
            }
            match r.serve(&engine, k, n, step) {
                Ok(Some(steps)) => next = next.min(step + steps),
                Ok(None) => {}
                Err(e) => r.result = Some(Err(anyhow!("{}: {e}", r.member.name()))),
            }
        }
        if reps.iter().all(|r| !r.live()) {
            return Ok(());
        }
        // at most about a million frames (16 MB) on the host per advance
        let next = next.min(step + (4096 / reps.len().div_ceil(256)).max(1) as u64);
        if interrupted() {
            return Ok(()); // the unfinished members have no result: interrupted
        }
        let frames: Vec<BaseFrame> = (step..next)
            .flat_map(|s| reps.iter().map(move |r| r.frame(s)))
            .collect();
        engine.advance(&frames).map_err(|(e, _)| anyhow!("{e}"))?;
        for r in reps.iter_mut().filter(|r| r.live()) {
            r.drive.advanced(next - step);
        }
        // the shaking steps this advance took off the members' runs
        let done: u64 = reps
            .iter()
            .filter(|r| r.live())
            .filter_map(|r| r.shaking_from.map(|s0| (r.drive.cadence.total, s0)))
            .map(|(total, s0)| (next - s0).min(total) - (step.max(s0) - s0).min(total))
            .sum();
        progress(done);
        step = next;
        while let Some(e) = engine.failure() {
            let id = e.particle() as usize;
            let k = (id / n).min(reps.len() - 1);
            let r = &mut reps[k];
            let t = match r.shaking_from {
                Some(s0) => (step - s0) as f64 * dt,
                None => 0.0,
            };
            let what = format!(
                "{} (particle {} of the ensemble, in its member {}): {}",
                r.member.name(),
                id,
                id % n,
                e.clone().at(t)
            );
            if matches!(e, SimError::Incomplete { .. }) {
                // a dispatch that stopped short leaves no bed of it trusted
                return Err(anyhow!("{what}; the members run with it are stopped too"));
            }
            // an overflow is its own bed's: that member fails, the others go on
            if r.live() {
                r.result = Some(Err(anyhow!("{what}")));
            }
            engine.clear_overflow();
        }
    }
}
