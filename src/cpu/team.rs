//! Running the passes on a team of threads that stay awake for a whole batch of steps.
//!
//! A bed of a thousand particles does ~50 µs of work per step; waking a thread pool for each
//! pass costs as much as the pass. A team splits every pass into one contiguous range per
//! thread — the way a dispatch splits into workgroups — and separates the passes with a
//! spinning barrier. Each pass writes only its own range (or, for the scatter, the places its
//! atomics claimed), so the results are the same bytes as on one thread.

use super::barrier::SpinBarrier;
use super::count::cell_coords;
use super::gas::{
    gas_beta_private, gas_deposit_private, gas_drag, gas_force_one, gas_start, grid_pass,
};
use super::integrate::integrate_range;
use super::neighbours::neighbours_one;
use super::profile::Profile;
use super::scan::scan;
use super::shared::Shared;
use super::sort_cells::insertion_sort;
use super::tail::{tail, TailInputs};
use super::CpuState;
use crate::base::gas::DRAG_WORDS;
use crate::base::layout::{Frame, MAX_NEIGHBOURS, MAX_SLOTS};
use crate::base::passes::{gas_update_due, plan, Pass, Step, PLAN};
use crate::cpu::law::{self, raise_overflow, ContactInputs};
use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};

/// Beds at least this large run on a team when there is more than one thread.
pub const TEAM_THRESHOLD: usize = 512;

fn split(n: usize, threads: usize, t: usize) -> Range<usize> {
    (n * t / threads)..(n * (t + 1) / threads)
}

/// Particle ranges of equal work: a particle costs a fixed part plus one per entry of its
/// neighbour list (as the lists stand at the batch's start). The fill gives ids in spatial
/// order, so the bottom of the bed, densely packed and on the base, holds more work per id
/// than its surface. Any cut gives the same bits: every pass is a gather per particle.
fn balanced(list_count: &[u32], threads: usize) -> Vec<Range<usize>> {
    const FIXED: u64 = 3;
    let n = list_count.len();
    let total: u64 = list_count.iter().map(|&c| FIXED + c as u64).sum();
    let mut cuts = vec![0usize];
    let mut acc = 0u64;
    let mut t = 1;
    for (i, &c) in list_count.iter().enumerate() {
        while t < threads && acc >= total * t as u64 / threads as u64 {
            cuts.push(i);
            t += 1;
        }
        acc += FIXED + c as u64;
    }
    while cuts.len() < threads {
        cuts.push(n);
    }
    cuts.push(n);
    (0..threads).map(|t| cuts[t]..cuts[t + 1]).collect()
}

/// Sums the threads' private accumulators into `dest` for `cells` (`words` i32 per cell, from
/// `at` in each thread's buffer) and clears them. Integer sums: the same in any order.
///
/// # Safety
/// No other thread touches these cells' words of any buffer meanwhile.
unsafe fn sum_shares(
    private: &[Shared<i32>],
    at: usize,
    words: usize,
    cells: Range<usize>,
    dest: &[std::sync::atomic::AtomicI32],
) {
    let words = words * cells.start..words * cells.end;
    for (w, out) in words.clone().zip(&dest[words]) {
        let mut sum = 0i32;
        for acc in private {
            let a = &mut acc.part(at + w..at + w + 1)[0];
            sum = sum.wrapping_add(*a);
            *a = 0;
        }
        out.store(sum, Ordering::Relaxed);
    }
}

/// Runs one step per frame on `threads` threads. Returns the index of the step after which a
/// list or the slots overflowed, if one did.
pub fn advance(state: &mut CpuState, frames: &[Frame], threads: usize) -> Option<usize> {
    let n = state.particles.len();
    let n_cells = state.params.n_cells();
    if !state.pairs.fresh {
        let s = &mut *state;
        s.pairs
            .build(&s.params, &s.particles, &s.neighbours, &s.neighbour_count);
    }
    let pairs = Shared::new(std::slice::from_mut(&mut state.pairs));
    let p = state.params;
    let walls = state.walls.clone();
    let wall_boxes = law::wall_boxes(&walls);
    let particles = Shared::new(&mut state.particles);
    let forces = Shared::new(&mut state.forces);
    let cell_of = Shared::new(&mut state.cell_of);
    let cell_start = Shared::new(&mut state.cell_start);
    let sorted = Shared::new(&mut state.sorted);
    let lists = Shared::new(&mut state.neighbours);
    let list_count = Shared::new(&mut state.neighbour_count);
    let built_at = Shared::new(&mut state.built_at);
    // each particle's pairs (list entries of higher id), counted as its list is built
    let mut upper = vec![0u32; n];
    let upper = Shared::new(&mut upper);
    // whether a list was cut short: the pairs' flag, kept here while the fills set it
    let cut_short = AtomicBool::new(state.pairs.cut_short);
    // where the pairs' fills write, as the lead lays them out
    let mut fill_to = [super::pairs::Fill::default()];
    let fill_to = Shared::new(&mut fill_to);
    let slots = [
        Shared::new(&mut state.slots),
        Shared::new(&mut state.slots_next),
    ];
    let (cell_count, cursor) = (&state.cell_count, &state.cell_cursor);
    // the gas: thread 0 updates it every `gas.every` steps; every thread then reads it
    let gas_every = state.gas.as_ref().map_or(1, |g| g.g.every);
    let steps0 = state.steps;
    // what particles read of the gas, shared out by range: held apart from the grid for the
    // batch, so that writing a range never aliases the grid another thread reads
    let mut reads = state
        .gas
        .as_mut()
        .map(|g| std::mem::take(&mut g.at_particles))
        .unwrap_or_default();
    reads.resize(n, [0.0; 5]);
    let gas_reads = Shared::new(&mut reads);
    // each thread's own deposition accumulators (the volume, then the drag: 1 + DRAG_WORDS
    // per gas cell), summed per cell afterwards
    let gas_cells_n = state.gas.as_ref().map(|g| g.g.n_cells()).unwrap_or(0);
    const WORDS: usize = 1 + DRAG_WORDS;
    let mut private: Vec<Vec<i32>> = (0..threads).map(|_| vec![0; WORDS * gas_cells_n]).collect();
    let private: Vec<Shared<i32>> = private.iter_mut().map(|v| Shared::new(v)).collect();
    let gas_seconds = std::sync::Mutex::new(0.0f64);
    let has_gas = state.gas.is_some();
    let gas = std::sync::RwLock::new(state.gas.as_mut());
    let (max_moved, overflow, list_overflow) =
        (&state.max_moved, &state.overflow, &state.neighbour_overflow);
    let barrier = SpinBarrier::new(threads);

    let ranges = balanced(&state.neighbour_count, threads);
    let profiling = state.profile.is_some();
    // what a thread of the team returns: the steps done, the step that overflowed, the lead's
    // profile and, when profiling, the thread's waits at each pass's barriers
    type Outcome = (
        usize,
        Option<usize>,
        Option<Profile>,
        Option<[f64; PLAN.len()]>,
    );
    let member = |t: usize| -> Outcome {
        let mine = ranges[t].clone();
        let mut done = 0;
        // the lead's clock: a pass's time includes its wait at the barrier
        let mut prof = (t == 0 && profiling).then(Profile::default);
        let mut lap = std::time::Instant::now();
        // this thread's waits at each pass's barriers, and the current pass's so far
        let mut waits = profiling.then_some([0.0f64; PLAN.len()]);
        let mut waited = 0.0f64;
        let wait = |waited: &mut f64| barrier.wait_timed(profiling.then_some(waited));
        for (k, frame) in frames.iter().enumerate() {
            let stale = super::begin_step::begin_step(&p, max_moved.load(Ordering::Relaxed));
            // SAFETY (every block below): each thread writes only its own range, or cells and
            // places claimed by atomics, and the barriers order the passes.
            let step = Step {
                rebuild: stale,
                gas: has_gas,
                gas_update: has_gas && gas_update_due(steps0 + k as u64, gas_every),
            };
            let mut failed = false;
            let mut t_gas = std::time::Instant::now();
            // SAFETY (every block below): each thread writes only its own range, or cells and
            // places claimed by atomics, or (the lead) what no other thread touches until the
            // next barrier; the barriers order the passes.
            for pass in plan(step) {
                unsafe {
                    match pass {
                        Pass::Count => {
                            let all = particles.all();
                            for (i, c) in mine.clone().zip(cell_of.part(mine.clone())) {
                                let (cx, cz) = cell_coords(&p, frame, all[i].pos);
                                *c = cz * p.grid_nx + cx;
                                cell_count[*c as usize].fetch_add(1, Ordering::Relaxed);
                            }
                            wait(&mut waited);
                        }
                        Pass::Scan => {
                            if t == 0 {
                                scan(cell_count, cell_start.part(0..n_cells + 1));
                            }
                            wait(&mut waited);
                        }
                        Pass::Scatter => {
                            let (starts, cells) = (cell_start.all(), cell_of.all());
                            for i in mine.clone() {
                                let c = cells[i] as usize;
                                let at = (starts[c] + cursor[c].fetch_add(1, Ordering::Relaxed))
                                    as usize;
                                sorted.part(at..at + 1)[0] = i as u32;
                            }
                            wait(&mut waited);
                        }
                        Pass::SortCells => {
                            let starts = cell_start.all();
                            for c in split(n_cells, threads, t) {
                                insertion_sort(
                                    sorted.part(starts[c] as usize..starts[c + 1] as usize),
                                );
                                cell_count[c].store(0, Ordering::Relaxed);
                                cursor[c].store(0, Ordering::Relaxed);
                            }
                            wait(&mut waited);
                        }
                        // each thread builds its particles' lists and counts their pairs;
                        // the lead lays the pairs out; each fills its particles' pairs and
                        // links (Pairs::build, range by range)
                        Pass::Neighbours => {
                            let (all, starts, order) =
                                (particles.all(), cell_start.all(), sorted.all());
                            for i in mine.clone() {
                                let list = lists.part(i * MAX_NEIGHBOURS..(i + 1) * MAX_NEIGHBOURS);
                                let m = neighbours_one(&p, frame, all, starts, order, i, list);
                                let count = m.min(MAX_NEIGHBOURS as u32);
                                list_count.part(i..i + 1)[0] = count;
                                upper.part(i..i + 1)[0] =
                                    super::pairs::upper(&list[..count as usize], i);
                                built_at.part(i..i + 1)[0] = all[i].pos;
                                if m as usize > MAX_NEIGHBOURS {
                                    list_overflow[0].fetch_max(m, Ordering::Relaxed);
                                    list_overflow[1].fetch_max(i as u32 + 1, Ordering::Relaxed);
                                }
                            }
                            wait(&mut waited);
                            if t == 0 {
                                max_moved.store(0, Ordering::Relaxed);
                                fill_to.part(0..1)[0] =
                                    pairs.part(0..1)[0].lay_out(&p, upper.all(), list_count.all());
                                cut_short.store(false, Ordering::Relaxed);
                            }
                            wait(&mut waited);
                            if pairs.all()[0].fill(
                                fill_to.all()[0],
                                particles.all(),
                                lists.all(),
                                list_count.all(),
                                mine.clone(),
                            ) {
                                cut_short.store(true, Ordering::Relaxed);
                            }
                            wait(&mut waited);
                        }
                        Pass::Contacts => {
                            let (from, to) = (&slots[k % 2], &slots[(k + 1) % 2]);
                            let inputs = ContactInputs {
                                p: &p,
                                frame,
                                walls: &walls,
                                wall_boxes: &wall_boxes,
                                particles: particles.all(),
                                neighbours: lists.all(),
                                neighbour_count: list_count.all(),
                                slots_in: from.all(),
                            };
                            // each pair once, from its lower id (the pairs cut evenly over
                            // the threads), then each particle gathers its pairs
                            let pr = &pairs.all()[0];
                            let share = split(pr.ij.len(), threads, t);
                            pr.compute(&p, inputs.particles, inputs.slots_in, share);
                            wait(&mut waited);
                            // the gathers join the tail (the integration) unless a list was
                            // cut short: then a gather reads its partner's position, and all
                            // gather here, before a barrier
                            if cut_short.load(Ordering::Relaxed) {
                                for (i, f) in mine.clone().zip(forces.part(mine.clone())) {
                                    let out = to.part(i * MAX_SLOTS..(i + 1) * MAX_SLOTS);
                                    let (force, m) =
                                        pr.gather(&inputs, i, &inputs.particles[i], out);
                                    *f = force;
                                    raise_overflow(overflow, m, i);
                                }
                                wait(&mut waited);
                            }
                        }
                        // each thread deposits its particles' volumes into its own grid,
                        // then each sums its share of the cells over the threads' grids
                        Pass::GasDeposit => {
                            t_gas = std::time::Instant::now();
                            if let Some(g) = gas.read().unwrap().as_ref() {
                                let vol = private[t].part(0..gas_cells_n);
                                gas_deposit_private(
                                    &g.g,
                                    frame,
                                    &particles.all()[mine.clone()],
                                    vol,
                                );
                            }
                            wait(&mut waited);
                            if let Some(g) = gas.read().unwrap().as_ref() {
                                sum_shares(&private, 0, 1, split(gas_cells_n, threads, t), &g.vol);
                            }
                            wait(&mut waited);
                        }
                        Pass::GasFields => {
                            if t == 0 {
                                if let Some(g) = gas.write().unwrap().as_mut() {
                                    gas_start(g);
                                }
                            }
                            wait(&mut waited);
                        }
                        Pass::GasBeta => {
                            if let Some(g) = gas.read().unwrap().as_ref() {
                                let drag = private[t].part(gas_cells_n..WORDS * gas_cells_n);
                                gas_beta_private(
                                    &g.g,
                                    frame,
                                    &particles.all()[mine.clone()],
                                    &g.eps,
                                    &g.cells,
                                    drag,
                                    gas_reads.part(mine.clone()),
                                );
                            }
                            wait(&mut waited);
                            if let Some(g) = gas.read().unwrap().as_ref() {
                                let cells = split(gas_cells_n, threads, t);
                                sum_shares(&private, gas_cells_n, DRAG_WORDS, cells, &g.drag);
                            }
                            wait(&mut waited);
                        }
                        // the grid's passes: the lead alone, one after another; the others
                        // wait for them at the barrier after the last
                        Pass::GasPredict
                        | Pass::GasRhs
                        | Pass::GasSolve
                        | Pass::GasCorrect
                        | Pass::GasCells => {
                            if t == 0 {
                                if let Some(g) = gas.write().unwrap().as_mut() {
                                    grid_pass(pass, g, frame);
                                }
                            }
                            if pass == Pass::GasCells {
                                wait(&mut waited);
                            }
                        }
                        Pass::GasDrag => {
                            if let Some(g) = gas.read().unwrap().as_ref() {
                                gas_drag(
                                    &g.g,
                                    frame,
                                    &particles.all()[mine.clone()],
                                    &g.cells,
                                    gas_reads.part(mine.clone()),
                                );
                            }
                            if t == 0 {
                                *gas_seconds.lock().unwrap() += t_gas.elapsed().as_secs_f64();
                            }
                        }
                        Pass::GasForce if !cut_short.load(Ordering::Relaxed) => {}
                        Pass::GasForce => {
                            let (all, reads) = (particles.all(), gas_reads.all());
                            for (i, f) in mine.clone().zip(forces.part(mine.clone())) {
                                gas_force_one(frame, &all[i], &reads[i], f);
                            }
                        }
                        Pass::Integrate if !cut_short.load(Ordering::Relaxed) => {
                            let inputs = TailInputs {
                                contacts: ContactInputs {
                                    p: &p,
                                    frame,
                                    walls: &walls,
                                    wall_boxes: &wall_boxes,
                                    particles: &[],
                                    neighbours: lists.all(),
                                    neighbour_count: list_count.all(),
                                    slots_in: slots[k % 2].all(),
                                },
                                pairs: &pairs.all()[0],
                                gas_reads: has_gas.then(|| gas_reads.all()),
                                built_at: built_at.all(),
                                max_moved,
                                overflow,
                            };
                            tail(
                                &inputs,
                                &particles,
                                &forces,
                                &slots[(k + 1) % 2],
                                mine.clone(),
                            );
                            wait(&mut waited);
                            failed = overflow[1].load(Ordering::Relaxed) > 0
                                || list_overflow[1].load(Ordering::Relaxed) > 0;
                        }
                        Pass::Integrate => {
                            integrate_range(
                                &p,
                                forces.all(),
                                particles.part(mine.clone()),
                                mine.start,
                                built_at.all(),
                                max_moved,
                            );
                            wait(&mut waited);
                            // every thread reads the overflow flags right after the
                            // end-of-step barrier: all were set before it (in the gathers and
                            // the list build), and none of the next step's can be set yet (a
                            // fast thread meets the next step's first barrier, the pair
                            // kernel's or the count's, before it can set one), so the threads
                            // agree on whether to stop
                            failed = overflow[1].load(Ordering::Relaxed) > 0
                                || list_overflow[1].load(Ordering::Relaxed) > 0;
                        }
                    }
                }
                if let Some(p) = prof.as_mut() {
                    lap = p.lap(pass, lap);
                }
                if let Some(w) = waits.as_mut() {
                    w[super::profile::slot(pass)] += waited;
                }
                waited = 0.0;
            }
            if let Some(p) = prof.as_mut() {
                p.steps += 1;
            }
            done = k + 1;
            if failed {
                return (done, Some(k), prof, waits);
            }
        }
        (done, None, prof, waits)
    };

    let ((done, failed, prof, lead_waits), other_waits) = std::thread::scope(|s| {
        let helpers: Vec<_> = (1..threads).map(|t| s.spawn(move || member(t))).collect();
        let lead = member(0);
        let mut others = [0.0f64; PLAN.len()];
        for h in helpers {
            let (.., waits) = h.join().expect("a team thread panicked");
            for (sum, w) in others.iter_mut().zip(waits.unwrap_or_default()) {
                *sum += w;
            }
        }
        (lead, others)
    });
    state.pairs.cut_short = cut_short.into_inner();
    if let (Some(total), Some(mut p)) = (state.profile.as_mut(), prof) {
        p.lead_waits = lead_waits.unwrap_or_default();
        p.other_waits = other_waits;
        p.others = threads as u32 - 1;
        total.add(&p);
    }
    if let Some(g) = state.gas.as_mut() {
        g.seconds += *gas_seconds.lock().unwrap();
        g.at_particles = reads;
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
