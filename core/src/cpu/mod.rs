//! The CPU reference path: one module per pass, each a loop over particles or cells in the
//! shape its shader takes (gather, no shared mutable state but integer atomics). Each pass's
//! kernel runs over an index range, so that both executors run the same code: the serial
//! step ([`CpuState::step`]) over all of a bed, or over runs of it on the host's threads
//! ([`workers::Workers::each`]), and the host's team (`vibrobed::host::team`) over each
//! thread's range. Every pass gives the same bytes for any thread count.

pub mod adapt;
pub mod begin_step;
pub mod contacts;
pub mod count;
pub mod engine;
pub mod gas;
pub mod integrate;
pub mod law;
pub mod neighbours;
pub mod pairs;
pub mod profile;
pub mod scan;
pub mod scatter;
pub mod shared;
pub mod sort_cells;
pub mod tail;
pub mod workers;

use crate::common::error::SimError;
use crate::common::layout::{
    BaseFrame, Force, Params, Particle, Slot, Wall, MAX_NEIGHBOURS, MAX_SLOTS,
};
use crate::common::passes::gas_update_due;
use crate::common::passes::plan;
use crate::common::passes::Pass;
use crate::common::passes::Step;
use shared::Shared;
use std::ops::Range;
use std::sync::atomic::{AtomicU32, Ordering};
use workers::{elapsed, Alone, Workers};

/// Below this many items a pass runs on the calling thread: the work is smaller than the
/// cost of waking the pool.
pub const PAR_THRESHOLD: usize = 2048;

/// Calls `f(range)` once for all of 0..n, or from [`PAR_THRESHOLD`] on for runs of `len`
/// indices (the last may be shorter) on `w`'s threads: a pass's kernel over an index range, the
/// serial step's way (the team gives each thread its own range instead).
pub fn for_each_run(w: &dyn Workers, n: usize, len: usize, f: impl Fn(Range<usize>) + Sync) {
    if n < PAR_THRESHOLD {
        f(0..n);
    } else {
        w.each(n.div_ceil(len), &|r| f(r * len..((r + 1) * len).min(n)));
    }
}

/// [`for_each_run`] over the items of `out`: `f(first, run)`, `first` the index of the run's
/// first item.
pub fn for_each_run_mut<T: Send>(
    w: &dyn Workers,
    out: &mut [T],
    len: usize,
    f: impl Fn(usize, &mut [T]) + Sync,
) {
    let n = out.len();
    if n < PAR_THRESHOLD {
        f(0, out);
        return;
    }
    let out = Shared::new(out);
    w.each(n.div_ceil(len), &|r| {
        let run = r * len..((r + 1) * len).min(n);
        // SAFETY: the runs are disjoint, each one call's
        f(run.start, unsafe { out.part(run) })
    });
}

/// The buffers of one bed, as the GPU holds them.
pub struct CpuState {
    pub params: Params,
    pub walls: Vec<Wall>,
    pub frame: BaseFrame,
    pub particles: Vec<Particle>,
    pub forces: Vec<Force>,
    /// Cell index of each particle (count pass).
    pub cell_of: Vec<u32>,
    /// Particles per cell (count pass).
    pub cell_count: Vec<AtomicU32>,
    /// Exclusive prefix sum of `cell_count`, one more entry than cells (scan pass).
    pub cell_start: Vec<u32>,
    /// Fill cursor per cell (scatter pass).
    pub cell_cursor: Vec<AtomicU32>,
    /// Particle ids ordered by cell (scatter, then sort_cells).
    pub sorted: Vec<u32>,
    /// Neighbour lists, `MAX_NEIGHBOURS` per particle (neighbours pass).
    pub neighbours: Vec<u32>,
    /// Entries in use in each list.
    pub neighbour_count: Vec<u32>,
    /// Where each particle was when the lists were built.
    pub built_at: Vec<[f32; 2]>,
    /// Largest squared displacement since the build, as f32 bits (integrate pass).
    pub max_moved: AtomicU32,
    /// [most neighbours any particle had, 1 + id of the highest overflowing particle].
    pub neighbour_overflow: [AtomicU32; 2],
    /// Tangential history read by the contact pass.
    pub slots: Vec<Slot>,
    /// Tangential history written by the contact pass; swapped with `slots` after it.
    pub slots_next: Vec<Slot>,
    /// [most contacts any particle needed, 1 + id of the highest overflowing particle].
    pub overflow: [AtomicU32; 2],
    /// The gas grid, when the gas is on.
    pub gas: Option<gas::GasState>,
    /// Steps taken (the gas updates every `gas.every` of them).
    pub steps: u64,
    /// Time per pass, when asked for (`vibrobed bench --profile`).
    pub profile: Option<Box<profile::Profile>>,
    /// The lists' pairs, for the contact pass (built from the lists when not fresh).
    pub pairs: pairs::Pairs,
    /// The host's threads and clock ([`Alone`] unless the engine was lent some).
    pub workers: &'static dyn Workers,
    /// Each thread's share of the work in the host's team's next batch (empty: even shares;
    /// the team moves them toward its threads' measured speeds). Not part of the bed: any
    /// shares give the same bytes, and a copy of the state or a checkpoint starts even.
    pub team_shares: Vec<f64>,
}

impl CpuState {
    pub fn new(params: Params, walls: Vec<Wall>, particles: Vec<Particle>) -> CpuState {
        let n = particles.len();
        let n_cells = params.n_cells();
        CpuState {
            params,
            walls,
            frame: BaseFrame::default(),
            forces: vec![Force::default(); n],
            cell_of: vec![0; n],
            cell_count: (0..n_cells).map(|_| AtomicU32::new(0)).collect(),
            cell_start: vec![0; n_cells + 1],
            cell_cursor: (0..n_cells).map(|_| AtomicU32::new(0)).collect(),
            sorted: vec![0; n],
            neighbours: vec![0; n * MAX_NEIGHBOURS],
            neighbour_count: vec![0; n],
            built_at: vec![[0.0; 2]; n],
            max_moved: AtomicU32::new(f32::INFINITY.to_bits()),
            neighbour_overflow: [AtomicU32::new(0), AtomicU32::new(0)],
            slots: vec![Slot::default(); n * MAX_SLOTS],
            slots_next: vec![Slot::default(); n * MAX_SLOTS],
            overflow: [AtomicU32::new(0), AtomicU32::new(0)],
            gas: None,
            steps: 0,
            profile: None,
            pairs: pairs::Pairs::default(),
            workers: &Alone,
            team_shares: Vec::new(),
            particles,
        }
    }

    /// A copy of every buffer (the atomics by value).
    pub fn duplicate(&self) -> CpuState {
        use std::sync::atomic::Ordering::Relaxed;
        let s = self;
        let mut c = CpuState::new(s.params, s.walls.clone(), s.particles.clone());
        c.frame = s.frame;
        c.forces = s.forces.clone();
        c.cell_of = s.cell_of.clone();
        for (a, b) in c.cell_count.iter().zip(&s.cell_count) {
            a.store(b.load(Relaxed), Relaxed);
        }
        c.cell_start = s.cell_start.clone();
        for (a, b) in c.cell_cursor.iter().zip(&s.cell_cursor) {
            a.store(b.load(Relaxed), Relaxed);
        }
        c.sorted = s.sorted.clone();
        c.neighbours = s.neighbours.clone();
        c.neighbour_count = s.neighbour_count.clone();
        c.built_at = s.built_at.clone();
        c.max_moved.store(s.max_moved.load(Relaxed), Relaxed);
        for k in 0..2 {
            c.neighbour_overflow[k].store(s.neighbour_overflow[k].load(Relaxed), Relaxed);
            c.overflow[k].store(s.overflow[k].load(Relaxed), Relaxed);
        }
        c.slots = s.slots.clone();
        c.slots_next = s.slots_next.clone();
        c.gas = s.gas.as_ref().map(|g| g.duplicate());
        c.steps = s.steps;
        c.workers = s.workers;
        c
    }

    /// Runs one pass on these buffers.
    pub fn run(&mut self, pass: Pass) {
        match pass {
            Pass::Count => count::count(
                self.workers,
                &self.params,
                &self.frame,
                &self.particles,
                &mut self.cell_of,
                &self.cell_count,
            ),
            Pass::Scan => scan::scan(&self.cell_count, &mut self.cell_start),
            Pass::Scatter => scatter::scatter(
                self.workers,
                &self.cell_of,
                &self.cell_start,
                &self.cell_cursor,
                &mut self.sorted,
            ),
            Pass::SortCells => sort_cells::sort_cells(
                self.workers,
                &self.cell_start,
                &mut self.sorted,
                &self.cell_count,
                &self.cell_cursor,
            ),
            Pass::Neighbours => {
                neighbours::neighbours(
                    self.workers,
                    &self.params,
                    &self.frame,
                    &self.particles,
                    &self.cell_start,
                    &self.sorted,
                    &mut self.neighbours,
                    &mut self.neighbour_count,
                    &mut self.built_at,
                    &self.neighbour_overflow,
                );
                self.pairs.fresh = false;
                self.max_moved.store(0, Ordering::Relaxed);
            }
            Pass::Contacts => {
                let inputs = law::ContactInputs {
                    p: &self.params,
                    frame: &self.frame,
                    walls: &self.walls,
                    wall_boxes: &law::wall_boxes(&self.walls),
                    particles: &self.particles,
                    neighbours: &self.neighbours,
                    neighbour_count: &self.neighbour_count,
                    slots_in: &self.slots,
                };
                pairs::contacts(
                    self.workers,
                    &inputs,
                    &mut self.pairs,
                    &mut self.slots_next,
                    &mut self.forces,
                    &self.overflow,
                );
                std::mem::swap(&mut self.slots, &mut self.slots_next);
            }
            Pass::Integrate => integrate::integrate(
                self.workers,
                &self.params,
                &self.forces,
                &mut self.particles,
                &self.built_at,
                &self.max_moved,
            ),
            // the rest are the gas's
            gas => self.run_gas(gas),
        }
    }

    /// Whether the neighbour lists must be rebuilt before the next step: some particle has
    /// moved half the skin since they were built (or they never were).
    pub fn lists_stale(&self) -> bool {
        begin_step::begin_step(&self.params, self.max_moved.load(Ordering::Relaxed))
    }

    /// The gates of the next step: the lists are stale, the scenario has a gas, the gas is
    /// due an update.
    pub fn next_step(&self) -> Step {
        Step {
            rebuild: self.lists_stale(),
            gas: self.gas.is_some(),
            gas_update: self
                .gas
                .as_ref()
                .is_some_and(|g| gas_update_due(self.steps, g.g.every)),
        }
    }

    /// One step: every pass of [`crate::common::passes::PLAN`] its gates open, in order.
    pub fn step(&mut self) {
        let step = self.next_step();
        let mut gas_seconds = 0.0;
        let mut profile = self.profile.take();
        let w = self.workers;
        let mut lap = profile.as_ref().and_then(|_| w.now());
        let mut fused = false;
        for pass in plan(step) {
            // only the gas update is timed (the bench's share of the gas)
            let start = pass.updates_gas().then(|| w.now());
            match pass {
                // the pair kernel; the gathers join the tail (unless a list was cut short)
                Pass::Contacts => {
                    fused = self.pair_kernel();
                    if !fused {
                        self.run(pass);
                    }
                }
                Pass::GasForce if fused => {}
                Pass::Integrate if fused => self.tail(),
                _ => self.run(pass),
            }
            if let Some(t) = start {
                gas_seconds += elapsed(w, t);
            }
            if let Some(p) = profile.as_mut() {
                lap = p.lap(pass, w, lap);
            }
        }
        if let Some(p) = profile.as_mut() {
            p.steps += 1;
        }
        self.profile = profile;
        if let Some(g) = self.gas.as_mut() {
            g.seconds += gas_seconds;
        }
        self.steps += 1;
    }

    /// Builds the pairs when they are not the lists' (the serial step and the team, before
    /// their pair kernels).
    pub fn refresh_pairs(&mut self) {
        if !self.pairs.fresh {
            let s = &mut *self;
            s.pairs
                .build(&s.params, &s.particles, &s.neighbours, &s.neighbour_count);
        }
    }

    /// The contact pass's pair kernel (building the pairs when they are not the lists').
    /// Returns whether the tail may take the gathers (no list was cut short).
    fn pair_kernel(&mut self) -> bool {
        self.refresh_pairs();
        if self.pairs.cut_short {
            return false;
        }
        // SAFETY: `&mut self`: nothing else touches the pairs meanwhile
        unsafe {
            self.pairs
                .compute_all(self.workers, &self.params, &self.particles, &self.slots)
        };
        true
    }

    /// The tail after [`Self::pair_kernel`]: every particle's gather, gas force and
    /// integration in one sweep, then the slots swap as after the contact pass.
    fn tail(&mut self) {
        let wall_boxes = law::wall_boxes(&self.walls);
        let gas_reads = self.gas.as_ref().map(|g| &g.at_particles[..]);
        let inputs = tail::TailInputs {
            contacts: law::ContactInputs {
                p: &self.params,
                frame: &self.frame,
                walls: &self.walls,
                wall_boxes: &wall_boxes,
                particles: &[],
                neighbours: &self.neighbours,
                neighbour_count: &self.neighbour_count,
                slots_in: &self.slots,
            },
            pairs: &self.pairs,
            gas_reads,
            built_at: &self.built_at,
            max_moved: &self.max_moved,
            overflow: &self.overflow,
        };
        let n = self.particles.len();
        let particles = Shared::new(&mut self.particles);
        let forces = Shared::new(&mut self.forces);
        let slots_out = Shared::new(&mut self.slots_next);
        const WG: usize = integrate::WG_SIZE;
        // SAFETY: the pair kernel has returned, no list is cut short, and each run of
        // workgroups of particles is one task's
        for_each_run(self.workers, n, WG, |run| unsafe {
            tail::tail(&inputs, &particles, &forces, &slots_out, run)
        });
        std::mem::swap(&mut self.slots, &mut self.slots_next);
    }

    /// One gas pass on its own (the pass-by-pass cross-check); a no-op in vacuum.
    pub fn run_gas(&mut self, pass: Pass) {
        let Some(s) = self.gas.as_mut() else { return };
        let (frame, w) = (self.frame, self.workers);
        match pass {
            Pass::GasForce => gas::gas_force(
                w,
                &frame,
                &self.particles,
                &s.at_particles,
                &mut self.forces,
            ),
            _ => gas::update_pass(w, pass, s, &frame, &self.particles),
        }
    }

    /// The overflow that stops the run, if any (time filled in by the caller).
    pub fn failure(&self) -> Option<SimError> {
        if let Some((needed, particle)) = self.neighbour_overflow() {
            return Some(SimError::NeighbourOverflow {
                needed,
                particle,
                t: 0.0,
            });
        }
        self.overflow()
            .map(|(needed, particle)| SimError::SlotOverflow {
                needed,
                particle,
                t: 0.0,
            })
    }

    /// (most neighbours a particle had, id of an overflowing particle) when a list overflowed.
    pub fn neighbour_overflow(&self) -> Option<(u32, u32)> {
        let id = self.neighbour_overflow[1].load(Ordering::Relaxed);
        (id > 0).then(|| (self.neighbour_overflow[0].load(Ordering::Relaxed), id - 1))
    }

    /// (most contacts a particle needed, id of an overflowing particle) when the slots overflowed.
    pub fn overflow(&self) -> Option<(u32, u32)> {
        let id = self.overflow[1].load(Ordering::Relaxed);
        (id > 0).then(|| (self.overflow[0].load(Ordering::Relaxed), id - 1))
    }
}
