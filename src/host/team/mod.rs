//! Running the passes on a team of threads that stay awake for a whole batch of steps.
//!
//! A bed of a thousand particles does ~50 µs of work per step; waking a thread pool for each pass
//! costs as much as the pass. A team splits every pass into one contiguous range per thread — the
//! way a dispatch splits into workgroups — and separates the passes with a barrier that spins, then
//! sleeps (barrier.rs). Each pass writes only its own range (or, for the scatter, the places its
//! atomics claimed), so the results are the same bytes as on one thread. Whether a batch runs on
//! the team at all is the engine's choice (the core's cpu/adapt.rs).
//!
//! A thread's part of a pass is the pass's own kernel over its range, the one the serial step calls
//! (`count_range` in the core's cpu/count.rs, `neighbours_range` in cpu/neighbours.rs, …): the team
//! adds only the barriers, the split into ranges, each thread's private accumulators for the gas
//! depositions (summed by cell after a barrier) and the passes the lead runs alone (the scan, the
//! pairs' layout, the gas grid).

use crate::common::gas::DRAG_WORDS;
use crate::common::layout::{
    BaseFrame, Force, Params, Particle, Slot, Wall, MAX_NEIGHBOURS, MAX_SLOTS,
};
use crate::common::passes::{gas_update_due, plan, Pass, Step, PLAN};
use crate::cpu::begin_step::begin_step;
use crate::cpu::count::count_range;
use crate::cpu::gas::{
    gas_beta_private, gas_deposit_private, gas_drag_range, gas_force_range, gas_start, grid_pass,
    GasState,
};
use crate::cpu::integrate::integrate_range;
use crate::cpu::law::{gather_range, wall_boxes, ContactInputs, WallBoxes};
use crate::cpu::neighbours::{neighbours_range, ListInputs};
use crate::cpu::pairs::{upper_range, Fill, Pairs};
use crate::cpu::profile::{slot, Profile};
use crate::cpu::scan::scan;
use crate::cpu::scatter::scatter_range;
use crate::cpu::shared::Shared;
use crate::cpu::sort_cells::sort_cells_range;
use crate::cpu::tail::{tail, TailInputs};
use crate::cpu::CpuState;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicI32, AtomicU32, Ordering};
use std::sync::{Mutex, RwLock};
use std::time::Instant;

mod barrier;
mod gas;
mod helpers;
mod list;
mod ranges;
#[cfg(test)]
mod tests;

use barrier::SpinBarrier;

use ranges::{balanced, cut, rebalance, split, sum_private, usable};

/// Runs one step per frame on `threads` threads. Returns the index of the step after which a
/// list or the slots overflowed, if one did.
pub fn advance(state: &mut CpuState, frames: &[BaseFrame], threads: usize) -> Option<usize> {
    state.refresh_pairs();
    let mut scratch = Scratch::new(state, threads);
    let shares = usable(&state.team_shares, threads);
    let (((done, failed, prof, lead_waits, _), other_waits, busy), cut_short, gas_seconds) = {
        let team = Team::new(state, &mut scratch, &shares);
        let outcome = team.run(frames);
        let gas_seconds = team.gas_seconds.into_inner().unwrap();
        (outcome, team.cut_short.into_inner(), gas_seconds)
    };
    state.team_shares = rebalance(&shares, &busy, done);
    state.pairs.cut_short = cut_short;
    if let (Some(total), Some(mut p)) = (state.profile.as_mut(), prof) {
        p.lead_waits = lead_waits.unwrap_or_default();
        p.other_waits = other_waits;
        p.others = threads as u32 - 1;
        total.add(&p);
    }
    if let Some(g) = state.gas.as_mut() {
        g.seconds += gas_seconds;
        g.at_particles = scratch.reads;
    }
    state.steps += done as u64;
    if done % 2 == 1 {
        std::mem::swap(&mut state.slots, &mut state.slots_next);
    }
    if let Some(last) = frames.get(done.max(1) - 1) {
        state.frame = *last;
    }
    failed
}

/// Words of a thread's private gas accumulators per gas cell: the volume, then the drag.
const WORDS: usize = 1 + DRAG_WORDS;

/// The team's own buffers for a batch of steps, besides the bed's.
struct Scratch {
    /// Each particle's pairs (list entries of higher id), counted as its list is built.
    upper: Vec<u32>,
    /// Where the pairs' fills write, as the lead lays them out.
    fill_to: [Fill; 1],
    /// What particles read of the gas, shared out by range: held apart from the grid for the
    /// batch, so that writing a range never aliases the grid another thread reads.
    reads: Vec<[f32; 5]>,
    /// Each thread's own deposition accumulators ([`WORDS`] per gas cell: the volumes, then
    /// the drag), summed per cell afterwards.
    private: Vec<Vec<i32>>,
}

impl Scratch {
    /// The team's buffers for `state` on `threads` threads; the particles' gas reads are
    /// taken from the gas for the batch (and given back after it).
    fn new(state: &mut CpuState, threads: usize) -> Scratch {
        let n = state.particles.len();
        let gas_cells = state.gas.as_ref().map_or(0, |g| g.g.n_cells());
        let mut scratch = Scratch {
            upper: vec![0; n],
            fill_to: [Fill::default()],
            reads: (state.gas.as_mut())
                .map(|g| std::mem::take(&mut g.at_particles))
                .unwrap_or_default(),
            private: (0..threads).map(|_| vec![0; WORDS * gas_cells]).collect(),
        };
        scratch.reads.resize(n, [0.0; 5]);
        scratch
    }
}

/// What a thread of the team returns: the steps done, the step that overflowed, the lead's
/// profile, when profiling the thread's waits at each pass's barriers, and the seconds it was
/// busy (the batch less its waits).
type Outcome = (
    usize,
    Option<usize>,
    Option<Profile>,
    Option<[f64; PLAN.len()]>,
    f64,
);

/// A bed's buffers as the threads of the team share them for a batch of steps, and the
/// barrier between the passes.
struct Team<'a> {
    threads: usize,
    /// Each thread's share of the work this batch (of the pairs, and of the particles' lists).
    shares: Vec<f64>,
    /// Each thread's particles.
    ranges: Vec<Range<usize>>,
    p: Params,
    walls: &'a [Wall],
    wall_boxes: WallBoxes,
    particles: Shared<Particle>,
    forces: Shared<Force>,
    cell_of: Shared<u32>,
    cell_count: &'a [AtomicU32],
    cell_start: Shared<u32>,
    cursor: &'a [AtomicU32],
    sorted: Shared<u32>,
    lists: Shared<u32>,
    list_count: Shared<u32>,
    built_at: Shared<[f32; 2]>,
    max_moved: &'a AtomicU32,
    list_overflow: &'a [AtomicU32; 2],
    /// The slots read and written in turn, step by step.
    slots: [Shared<Slot>; 2],
    overflow: &'a [AtomicU32; 2],
    pairs: Shared<Pairs>,
    upper: Shared<u32>,
    /// Whether a list was cut short: the pairs' flag, kept here while the fills set it.
    cut_short: AtomicBool,
    fill_to: Shared<Fill>,
    /// The gas: thread 0 updates it every `gas.every` steps; every thread then reads it.
    gas: RwLock<Option<&'a mut GasState>>,
    has_gas: bool,
    gas_every: u32,
    gas_cells: usize,
    gas_reads: Shared<[f32; 5]>,
    private: Vec<Shared<i32>>,
    /// The lead's time in the gas updates.
    gas_seconds: Mutex<f64>,
    /// Steps taken before the batch.
    steps0: u64,
    profiling: bool,
    barrier: SpinBarrier,
}

/// One thread of the team: its particles and its clocks.
struct Member {
    t: usize,
    mine: Range<usize>,
    /// The lead's profile: a pass's time includes its wait at the barrier.
    prof: Option<Profile>,
    lap: Instant,
    /// This thread's waits at each pass's barriers, and the current pass's so far.
    waits: Option<[f64; PLAN.len()]>,
    waited: f64,
    /// When the current gas update began.
    t_gas: Instant,
    /// Seconds waited at the barriers in the batch.
    waited_all: f64,
}

impl Member {
    fn new(t: usize, mine: Range<usize>, profiling: bool) -> Member {
        Member {
            t,
            mine,
            prof: (t == 0 && profiling).then(Profile::default),
            lap: Instant::now(),
            waits: profiling.then_some([0.0; PLAN.len()]),
            waited: 0.0,
            t_gas: Instant::now(),
            waited_all: 0.0,
        }
    }

    /// The end of `pass`: its time on the lead's clock, and this thread's waits in it.
    fn lap(&mut self, pass: Pass) {
        if let Some(p) = self.prof.as_mut() {
            let now = Instant::now();
            p.book(pass, (now - self.lap).as_secs_f64());
            self.lap = now;
        }
        if let Some(w) = self.waits.as_mut() {
            w[slot(pass)] += self.waited;
        }
        self.waited = 0.0;
    }
}

impl<'a> Team<'a> {
    fn new(state: &'a mut CpuState, scratch: &'a mut Scratch, shares: &[f64]) -> Team<'a> {
        let threads = shares.len();
        let has_gas = state.gas.is_some();
        let gas_every = state.gas.as_ref().map_or(1, |g| g.g.every);
        Team {
            threads,
            shares: shares.to_vec(),
            ranges: balanced(&state.neighbour_count, shares),
            p: state.params,
            wall_boxes: wall_boxes(&state.walls),
            walls: &state.walls,
            particles: Shared::new(&mut state.particles),
            forces: Shared::new(&mut state.forces),
            cell_of: Shared::new(&mut state.cell_of),
            cell_count: &state.cell_count,
            cell_start: Shared::new(&mut state.cell_start),
            cursor: &state.cell_cursor,
            sorted: Shared::new(&mut state.sorted),
            lists: Shared::new(&mut state.neighbours),
            list_count: Shared::new(&mut state.neighbour_count),
            built_at: Shared::new(&mut state.built_at),
            max_moved: &state.max_moved,
            list_overflow: &state.neighbour_overflow,
            slots: [
                Shared::new(&mut state.slots),
                Shared::new(&mut state.slots_next),
            ],
            overflow: &state.overflow,
            cut_short: AtomicBool::new(state.pairs.cut_short),
            pairs: Shared::new(std::slice::from_mut(&mut state.pairs)),
            upper: Shared::new(&mut scratch.upper),
            fill_to: Shared::new(&mut scratch.fill_to),
            has_gas,
            gas_every,
            gas_cells: state.gas.as_ref().map_or(0, |g| g.g.n_cells()),
            gas: RwLock::new(state.gas.as_mut()),
            gas_reads: Shared::new(&mut scratch.reads),
            private: scratch.private.iter_mut().map(|v| Shared::new(v)).collect(),
            gas_seconds: Mutex::new(0.0),
            steps0: state.steps,
            profiling: state.profile.is_some(),
            barrier: SpinBarrier::new(threads),
        }
    }

    /// The batch on the team: the helpers on the threads kept for them ([`helpers`]), the
    /// lead on this one. Returns the lead's outcome, the helpers' waits summed, and every
    /// thread's busy seconds.
    fn run(&self, frames: &[BaseFrame]) -> (Outcome, [f64; PLAN.len()], Vec<f64>) {
        let outcomes: Vec<Mutex<Option<Outcome>>> =
            (0..self.threads).map(|_| Mutex::new(None)).collect();
        // a member that panics poisons the barrier, so that the others panic out of their
        // waits for it instead of waiting for ever
        let member = |t: usize| {
            let run = std::panic::AssertUnwindSafe(|| self.member(t, frames));
            std::panic::catch_unwind(run).unwrap_or_else(|e| {
                self.barrier.poison();
                std::panic::resume_unwind(e)
            })
        };
        let part = |t: usize| {
            let outcome = member(t);
            *outcomes[t].lock().unwrap_or_else(|e| e.into_inner()) = Some(outcome);
        };
        let lead = helpers::scope(self.threads - 1, &part, || member(0));
        let mut others = [0.0f64; PLAN.len()];
        let mut busy = vec![lead.4];
        for o in &outcomes[1..] {
            let outcome = o.lock().unwrap_or_else(|e| e.into_inner()).take();
            let (.., waits, b) = outcome.expect("a team thread returned its outcome");
            busy.push(b);
            for (sum, w) in others.iter_mut().zip(waits.unwrap_or_default()) {
                *sum += w;
            }
        }
        (lead, others, busy)
    }

    /// Thread `t`'s steps, one per frame, until one overflows.
    fn member(&self, t: usize, frames: &[BaseFrame]) -> Outcome {
        let mut m = Member::new(t, self.ranges[t].clone(), self.profiling);
        let start = Instant::now();
        let busy = |m: &Member| start.elapsed().as_secs_f64() - m.waited_all;
        for (k, frame) in frames.iter().enumerate() {
            let step = Step {
                rebuild: begin_step(&self.p, self.max_moved.load(Ordering::Relaxed)),
                gas: self.has_gas,
                gas_update: self.has_gas && gas_update_due(self.steps0 + k as u64, self.gas_every),
            };
            let mut failed = false;
            for pass in plan(step) {
                // SAFETY: every thread runs the same passes in the same order
                failed |= unsafe { self.pass(&mut m, pass, k, frame) };
                m.lap(pass);
            }
            if let Some(p) = m.prof.as_mut() {
                p.steps += 1;
            }
            if failed {
                let b = busy(&m);
                return (k + 1, Some(k), m.prof, m.waits, b);
            }
        }
        let b = busy(&m);
        (frames.len(), None, m.prof, m.waits, b)
    }

    /// Waits at the barrier, on the profile's clock when profiling, and adds the wait to the
    /// thread's waits in the batch.
    fn wait(&self, m: &mut Member) {
        m.waited_all += self
            .barrier
            .wait_timed(self.profiling.then_some(&mut m.waited));
    }

    /// Thread `m`'s part of `pass` in step `k`: the pass's kernel over its range (the lead's
    /// alone for a pass of the whole grid), and the pass's barriers. Returns whether a list or
    /// the slots overflowed in the step (known after the integration's barrier).
    ///
    /// # Safety
    /// Every thread of the team runs the same passes in the same order. Each writes only its
    /// own range, or cells and places claimed by atomics, or (the lead) what no other thread
    /// touches until the next barrier; the barriers order the passes.
    unsafe fn pass(&self, m: &mut Member, pass: Pass, k: usize, frame: &BaseFrame) -> bool {
        let (t, mine) = (m.t, m.mine.clone());
        let n_cells = self.cell_count.len();
        match pass {
            Pass::Count => {
                let cells = self.cell_of.part(mine.clone());
                let all = self.particles.all();
                count_range(&self.p, frame, all, mine.start, cells, self.cell_count);
                self.wait(m);
            }
            Pass::Scan => {
                if t == 0 {
                    scan(self.cell_count, self.cell_start.part(0..n_cells + 1));
                }
                self.wait(m);
            }
            Pass::Scatter => {
                let (cells, starts) = (self.cell_of.all(), self.cell_start.all());
                let put = |at: usize, i: u32| self.sorted.part(at..at + 1)[0] = i;
                scatter_range(cells, starts, self.cursor, mine, put);
                self.wait(m);
            }
            Pass::SortCells => {
                let (starts, cells) = (self.cell_start.all(), split(n_cells, self.threads, t));
                let ids = starts[cells.start] as usize..starts[cells.end] as usize;
                let ids = self.sorted.part(ids);
                sort_cells_range(starts, cells, ids, self.cell_count, self.cursor);
                self.wait(m);
            }
            Pass::Neighbours => self.neighbours(m, frame),
            Pass::Contacts => self.contacts(m, k, frame),
            Pass::Integrate => return self.integrate(m, k, frame),
            gas => self.gas_pass(m, gas, frame),
        }
        false
    }

    /// Thread `t`'s pairs of the current lists, by its share.
    ///
    /// # Safety
    /// No thread lays the pairs out until the next barrier.
    unsafe fn pairs_of(&self, t: usize) -> Range<usize> {
        cut(self.pairs.all()[0].ij.len(), &self.shares, t)
    }

    /// What the contact law reads in step `k`, with `particles` (none for the tail's gathers).
    ///
    /// # Safety
    /// No thread writes the lists or the step's slots until the next barrier.
    unsafe fn contact_inputs<'b>(
        &'b self,
        k: usize,
        frame: &'b BaseFrame,
        particles: &'b [Particle],
    ) -> ContactInputs<'b> {
        ContactInputs {
            p: &self.p,
            frame,
            walls: self.walls,
            wall_boxes: &self.wall_boxes,
            particles,
            neighbours: self.lists.all(),
            neighbour_count: self.list_count.all(),
            slots_in: self.slots[k % 2].all(),
        }
    }

    /// The contact pass: each pair once, from its lower id (the pairs cut by the threads'
    /// shares), then each particle gathers its pairs. The gathers join the tail (the
    /// integration) unless a list was cut short: then a gather reads its partner's position,
    /// and all gather here, before a barrier.
    ///
    /// # Safety
    /// As [`Team::pass`].
    unsafe fn contacts(&self, m: &mut Member, k: usize, frame: &BaseFrame) {
        let inputs = self.contact_inputs(k, frame, self.particles.all());
        let pairs = &self.pairs.all()[0];
        pairs.compute(
            &self.p,
            inputs.particles,
            inputs.slots_in,
            self.pairs_of(m.t),
        );
        self.wait(m);
        if self.cut_short.load(Ordering::Relaxed) {
            let mine = m.mine.clone();
            let out = self.slots[(k + 1) % 2].part(mine.start * MAX_SLOTS..mine.end * MAX_SLOTS);
            let gather =
                |i: usize, out: &mut [Slot]| pairs.gather(&inputs, i, &inputs.particles[i], out);
            gather_range(
                mine.start,
                self.forces.part(mine),
                out,
                self.overflow,
                gather,
            );
            self.wait(m);
        }
    }

    /// The integration, each particle's gather and gas force first (the tail) unless a list
    /// was cut short, then the end-of-step barrier. Returns whether a list or the slots
    /// overflowed in the step.
    ///
    /// # Safety
    /// As [`Team::pass`].
    unsafe fn integrate(&self, m: &mut Member, k: usize, frame: &BaseFrame) -> bool {
        let mine = m.mine.clone();
        if !self.cut_short.load(Ordering::Relaxed) {
            let inputs = TailInputs {
                contacts: self.contact_inputs(k, frame, &[]),
                pairs: &self.pairs.all()[0],
                gas_reads: self.has_gas.then(|| self.gas_reads.all()),
                built_at: self.built_at.all(),
                max_moved: self.max_moved,
                overflow: self.overflow,
            };
            tail(
                &inputs,
                &self.particles,
                &self.forces,
                &self.slots[(k + 1) % 2],
                mine,
            );
        } else {
            let forces = self.forces.all();
            let run = self.particles.part(mine.clone());
            integrate_range(
                &self.p,
                forces,
                run,
                mine.start,
                self.built_at.all(),
                self.max_moved,
            );
        }
        self.wait(m);
        // every thread reads the overflow flags right after the end-of-step barrier: all were
        // set before it (in the gathers and the list build), and none of the next step's can
        // be set yet (a fast thread meets the next step's first barrier, the pair kernel's or
        // the count's, before it can set one), so the threads agree on whether to stop
        self.overflow[1].load(Ordering::Relaxed) > 0
            || self.list_overflow[1].load(Ordering::Relaxed) > 0
    }
}
