//! The contact pass as the CPU executors run it: each listed pair once, then a gather.
//!
//! The shader computes every contact twice, once from each side (a gather per particle, no
//! scatter). The pair kernel computes it once, from the lower id, and each particle then adds
//! its pairs' results in its own list order, the higher id negated. Every operation of the
//! contact ([`pp_contact`]) is symmetric in the two particles or exactly negated, and the two
//! sides' tangential springs start together at zero and evolve alike, so the other side's
//! force is the negated one bit for bit: the forces, torques and slots are the bytes the
//! per-side pass ([`crate::cpu::contacts::contacts`]) gives, which `tests/pairs.rs` checks. A
//! list entry whose partner's list lacks it (a truncated list, on the step that stops the
//! run) is computed from its own side, as the shader does.
//!
//! The constants a contact needs of its pair, R_i R_j/(R_i + R_j) and I_i I_j/(I_i + I_j),
//! are computed once per build (the same operations, so the same bits).

use super::law::{for_each_wall_contact, gather_all, history, pp_contact, ContactInputs, Gathered};
use super::workers::Workers;
use crate::common::layout::{
    Force, Params, Particle, Slot, MAX_NEIGHBOURS, MAX_SLOTS, MAX_SPECIES,
};
use crate::cpu::law::CONTACTS_PAR_THRESHOLD;
use std::cell::UnsafeCell;
use std::ops::Range;

/// Particle i's neighbour list.
#[inline(always)]
fn list<'a>(lists: &'a [u32], counts: &[u32], i: usize) -> &'a [u32] {
    &lists[i * MAX_NEIGHBOURS..i * MAX_NEIGHBOURS + counts[i] as usize]
}

/// How many of particle `i`'s list entries are its pairs (the partners of higher id).
#[inline]
pub fn upper(list: &[u32], i: usize) -> u32 {
    list.iter().filter(|&&j| j as usize > i).count() as u32
}

/// The build's first kernel over particles `first..first + out.len()` (`lists` and `counts`
/// theirs): how many pairs each has, [`upper`] of its list.
#[inline]
pub fn upper_range(lists: &[u32], counts: &[u32], first: usize, out: &mut [u32]) {
    for (k, u) in out.iter_mut().enumerate() {
        *u = upper(list(lists, counts, k), first + k);
    }
}

/// A list entry whose partner's list lacks it.
pub const NO_PAIR: u32 = u32::MAX;
/// Set in a list entry's pair when the particle is the pair's higher id (its force negated).
pub const FLIP: u32 = 1 << 31;

/// One touching pair's result this step, seen from its lower id.
#[derive(Clone, Copy, Debug, Default)]
pub struct PairForce {
    /// The force on the lower id, (f_N n + f_T t), N.
    pub f: [f32; 2],
    /// Tangential force, N (the same from both sides).
    pub f_t: f32,
    /// Rolling torque on the lower id, N·m.
    pub roll: f32,
    /// The tangential spring after this step, m (the same from both sides).
    pub delta_t: f32,
}

/// Per-pair results, written by the pair kernel (each pair by one thread) and read by the
/// gather after a barrier.
pub struct PairOut<T>(Vec<UnsafeCell<T>>);

impl<T> Default for PairOut<T> {
    fn default() -> Self {
        PairOut(Vec::new())
    }
}

// SAFETY: the pair kernel writes each pair from one thread and the gather reads them only
// after the barrier that ends the kernel.
unsafe impl<T: Send> Sync for PairOut<T> {}

impl<T: Default> PairOut<T> {
    fn resize(&mut self, n: usize) {
        self.0.resize_with(n, Default::default);
    }
    /// # Safety
    /// No other thread reads or writes pair `k` until the next barrier.
    #[inline(always)]
    unsafe fn set(&self, k: usize, v: T) {
        *self.0[k].get() = v;
    }
    /// # Safety
    /// No thread writes pair `k` until the next barrier.
    #[inline(always)]
    unsafe fn get(&self, k: usize) -> &T {
        &*self.0[k].get()
    }
}

/// The pairs of the neighbour lists, rebuilt with them.
///
/// The gather of a particle walks its links (compact, in list order, each with its partner's
/// id), reads a byte per pair to learn whether it touched and the pair's forces only when it
/// did: a bed's lists hold several pairs for each that touches (the skin), and a large bed
/// streams these arrays from memory.
#[derive(Default)]
pub struct Pairs {
    /// Whether the pairs are those of the current lists (false after a list build, a restore
    /// or a copy: the next contact pass builds them).
    pub fresh: bool,
    /// (i, j) with i < j: each pair once, in order of i, then of i's list.
    pub ij: Vec<[u32; 2]>,
    /// R_i R_j/(R_i + R_j) of each pair, m.
    pub r_eff: Vec<f32>,
    /// First pair of each particle's (n + 1 entries): particle i's pairs are
    /// `start[i]..start[i + 1]`.
    pub start: Vec<u32>,
    /// Every particle's list entries in list order, packed: (the entry's pair, with [`FLIP`]
    /// when the particle is its higher id, or [`NO_PAIR`]; the partner's id).
    pub links: Vec<[u32; 2]>,
    /// First link of each particle's (n + 1 entries): particle i's are
    /// `link_start[i]..link_start[i + 1]`.
    pub link_start: Vec<u32>,
    /// Whether some entry is [`NO_PAIR`] (its gather then reads the partner's position). A
    /// plain flag (an atomic here would cost the pair kernel: a `&Pairs` holding a cell
    /// inline is no longer known to be read-only, and every Vec is reloaded at each store);
    /// the team keeps its own while it fills ([`Pairs::fill`] says).
    pub cut_short: bool,
    /// I_i I_j/(I_i + I_j) per species pair, kg·m².
    pub i_eff: [f32; MAX_SPECIES * MAX_SPECIES],
    /// Whether each pair touches this step.
    pub touches: PairOut<bool>,
    /// This step's result per touching pair.
    pub out: PairOut<PairForce>,
}

/// Where [`Pairs::fill`] writes the pairs and links: their arrays as [`Pairs::lay_out`] sized
/// them, by raw pointer, so that the team's threads fill their ranges side by side (the
/// arrays stay plain vectors for the pair kernel and the gathers that read them).
#[derive(Clone, Copy)]
pub struct Fill {
    ij: *mut [u32; 2],
    r_eff: *mut f32,
    links: *mut [u32; 2],
}

// SAFETY: the threads write disjoint ranges through these pointers between two barriers,
// and nothing reads the arrays meanwhile
unsafe impl Send for Fill {}
unsafe impl Sync for Fill {}

impl Default for Fill {
    fn default() -> Fill {
        use std::ptr::null_mut;
        Fill {
            ij: null_mut(),
            r_eff: null_mut(),
            links: null_mut(),
        }
    }
}

impl Pairs {
    /// The pairs of `lists` (the lists of `particles`): [`upper_range`], [`Pairs::lay_out`]
    /// and [`Pairs::fill`] on one thread.
    pub fn build(&mut self, p: &Params, particles: &[Particle], lists: &[u32], counts: &[u32]) {
        let mut upper = vec![0; counts.len()];
        upper_range(lists, counts, 0, &mut upper);
        let to = self.lay_out(p, &upper, counts);
        // SAFETY: `&mut self`: this thread alone fills every range
        self.cut_short = unsafe { self.fill(to, particles, lists, counts, 0..counts.len()) };
    }

    /// Where each particle's pairs and links go, from how many pairs each has (`upper`, its
    /// list entries of higher id) and its list's length (`counts`): the starts, and every
    /// array sized; returns where the fills write. The pairs count as fresh from here (the
    /// fills complete them).
    pub fn lay_out(&mut self, p: &Params, upper: &[u32], counts: &[u32]) -> Fill {
        for a in 0..MAX_SPECIES {
            for b in 0..MAX_SPECIES {
                let (ia, ib) = (p.species[a].inertia, p.species[b].inertia);
                self.i_eff[a * MAX_SPECIES + b] = ia * ib / (ia + ib);
            }
        }
        let prefix = |v: &mut Vec<u32>, of: &[u32]| {
            v.clear();
            v.push(0);
            let mut sum = 0;
            v.extend(of.iter().map(|&c| {
                sum += c;
                sum
            }));
            sum as usize
        };
        let n_pairs = prefix(&mut self.start, upper);
        let n_links = prefix(&mut self.link_start, counts);
        self.ij.resize(n_pairs, [0; 2]);
        self.r_eff.resize(n_pairs, 0.0);
        self.links.resize(n_links, [0; 2]);
        self.touches.resize(n_pairs);
        self.out.resize(n_pairs);
        self.cut_short = false;
        self.fresh = true;
        Fill {
            ij: self.ij.as_mut_ptr(),
            r_eff: self.r_eff.as_mut_ptr(),
            links: self.links.as_mut_ptr(),
        }
    }

    /// Particles `range`'s pairs and links, after [`Pairs::lay_out`]: each entry's pair is
    /// the lower id's next, or for the higher id the pair's place among the lower id's pairs.
    /// Returns whether some entry of the range has no pair (the caller sets `cut_short`).
    ///
    /// # Safety
    /// `to` is the last [`Pairs::lay_out`]'s; no other thread fills an overlapping range, and
    /// none reads the pairs or links until the next barrier.
    pub unsafe fn fill(
        &self,
        to: Fill,
        particles: &[Particle],
        lists: &[u32],
        counts: &[u32],
        range: Range<usize>,
    ) -> bool {
        let mut cut_short = false;
        for i in range {
            let me = &particles[i];
            let mut own = self.start[i] as usize;
            let first_link = self.link_start[i] as usize;
            for (m, &j) in list(lists, counts, i).iter().enumerate() {
                let e = if j as usize > i {
                    let other = &particles[j as usize];
                    let r_sum = me.radius + other.radius;
                    *to.ij.add(own) = [i as u32, j];
                    *to.r_eff.add(own) = me.radius * other.radius / r_sum;
                    own += 1;
                    own as u32 - 1
                } else {
                    let upper = list(lists, counts, j as usize).iter().filter(|&&m| m > j);
                    match upper.clone().position(|&m| m as usize == i) {
                        Some(rank) => (self.start[j as usize] + rank as u32) | FLIP,
                        None => {
                            cut_short = true;
                            NO_PAIR
                        }
                    }
                };
                *to.links.add(first_link + m) = [e, j];
            }
        }
        cut_short
    }

    /// How many pairs touched in the last contact pass.
    pub fn touching(&mut self) -> usize {
        self.touches
            .0
            .iter_mut()
            .map(|c| *c.get_mut())
            .filter(|&t| t)
            .count()
    }

    /// The pair kernel over `pairs`: each pair's contact from its lower id.
    ///
    /// # Safety
    /// No other thread reads or writes these pairs' results until the next barrier.
    pub unsafe fn compute(
        &self,
        p: &Params,
        particles: &[Particle],
        slots_in: &[Slot],
        pairs: Range<usize>,
    ) {
        for k in pairs {
            let [i, j] = self.ij[k];
            let (me, other) = (&particles[i as usize], &particles[j as usize]);
            // what only a contact needs is looked up only for one (most pairs do not touch)
            let effective = |_| {
                let species = me.species as usize * MAX_SPECIES + other.species as usize;
                (self.r_eff[k], self.i_eff[species])
            };
            let old = || history(&slots_in[i as usize * MAX_SLOTS..][..MAX_SLOTS], j);
            let hit = pp_contact(p, me, other, effective, old);
            self.touches.set(k, hit.is_some());
            if let Some((n, c)) = hit {
                let result = PairForce {
                    f: [c.f_n * n[0] + c.f_t * n[1], c.f_n * n[1] + c.f_t * -n[0]],
                    f_t: c.f_t,
                    roll: c.torque_roll,
                    delta_t: c.delta_t,
                };
                self.out.set(k, result);
            }
        }
    }

    /// The pair kernel over every pair, in parallel (chunks of pairs) from
    /// [`crate::cpu::law::CONTACTS_PAR_THRESHOLD`] particles on.
    ///
    /// # Safety
    /// No other thread reads or writes any pair's results until it returns.
    pub unsafe fn compute_all(
        &self,
        w: &dyn Workers,
        p: &Params,
        particles: &[Particle],
        slots_in: &[Slot],
    ) {
        const CHUNK: usize = 1024;
        let total = self.ij.len();
        if particles.len() < CONTACTS_PAR_THRESHOLD {
            // SAFETY: one thread
            unsafe { self.compute(p, particles, slots_in, 0..total) };
        } else {
            w.each(total.div_ceil(CHUNK), &|c| {
                // SAFETY: each chunk of pairs is one task's
                unsafe {
                    self.compute(
                        p,
                        particles,
                        slots_in,
                        c * CHUNK..((c + 1) * CHUNK).min(total),
                    )
                }
            });
        }
    }

    /// Everything acting on particle `i` (`me`) from its pairs (in list order) and the walls,
    /// with its slots; the same as [`crate::cpu::contacts::contacts_one`]. Only a list entry
    /// without a pair reads `inputs.particles` (never when `!self.cut_short`).
    ///
    /// # Safety
    /// The pair kernel has finished (a barrier lies between) and no thread writes pairs.
    #[inline(always)]
    pub unsafe fn gather(
        &self,
        inputs: &ContactInputs,
        i: usize,
        me: &Particle,
        out: &mut [Slot],
    ) -> (Force, u32) {
        let mut acc = Gathered::new(me.radius, out);
        let links = self.link_start[i] as usize..self.link_start[i + 1] as usize;
        for &[e, j] in &self.links[links] {
            if e == NO_PAIR {
                // the partner's list was cut short: this side computes its own contact
                let other = &inputs.particles[j as usize];
                let old = &inputs.slots_in[i * MAX_SLOTS..(i + 1) * MAX_SLOTS];
                let effective = |r_sum: f32| {
                    let i_eff =
                        self.i_eff[me.species as usize * MAX_SPECIES + other.species as usize];
                    (me.radius * other.radius / r_sum, i_eff)
                };
                if let Some((n, c)) = pp_contact(inputs.p, me, other, effective, || history(old, j))
                {
                    acc.contact(j, n, &c);
                }
                continue;
            }
            let k = (e & !FLIP) as usize;
            if !*self.touches.get(k) {
                continue;
            }
            let r = self.out.get(k);
            if e & FLIP == 0 {
                acc.add(j, r.f, r.roll, r.f_t, r.delta_t);
            } else {
                acc.add(j, [-r.f[0], -r.f[1]], -r.roll, r.f_t, r.delta_t);
            }
        }
        let old = &inputs.slots_in[i * MAX_SLOTS..(i + 1) * MAX_SLOTS];
        for_each_wall_contact(
            inputs.p,
            inputs.frame,
            inputs.walls,
            inputs.wall_boxes,
            me,
            old,
            |w, n, c| acc.contact(w, n, c),
        );
        acc.finish()
    }
}

/// The contact pass on all of a bed: the pair kernel over every pair, then the gather of
/// every particle into `forces` and `slots_out`, with the overflow flags raised as the
/// per-side pass raises them. Builds the pairs first when they are not those of the lists.
pub fn contacts(
    w: &dyn Workers,
    inputs: &ContactInputs,
    pairs: &mut Pairs,
    slots_out: &mut [Slot],
    forces: &mut [Force],
    overflow: &[std::sync::atomic::AtomicU32; 2],
) {
    if !pairs.fresh {
        pairs.build(
            inputs.p,
            inputs.particles,
            inputs.neighbours,
            inputs.neighbour_count,
        );
    }
    let pairs = &*pairs;
    // SAFETY: this function holds the pairs alone (`&mut`) until it returns
    unsafe { pairs.compute_all(w, inputs.p, inputs.particles, inputs.slots_in) };
    gather_all(w, slots_out, forces, overflow, |i, out| {
        // SAFETY: the pair kernel has returned
        unsafe { pairs.gather(inputs, i, &inputs.particles[i], out) }
    });
}
