//! The step's per-particle tail as the CPU executors run it: after the pair kernel (and the
//! gas update, when due), one sweep takes each particle through its contact gather, its gas
//! force and its integration. Those three passes each read and write only their own
//! particle's force, slots and state, and the gas update between the contacts and the gas
//! force reads neither forces nor slots, so the sweep gives the bytes the passes give one
//! after another. A bed with a cut-short list (whose gather reads a partner's position) runs
//! the gather for all its particles before it integrates any.

use super::gas::gas_force_one;
use super::integrate::{integrate_one, WG_SIZE};
use super::pairs::Pairs;
use super::shared::Shared;
use crate::common::layout::{Force, Particle, Slot, MAX_SLOTS};
use crate::cpu::law::{raise_overflow, ContactInputs};
use std::ops::Range;
use std::sync::atomic::{AtomicU32, Ordering};

/// What the tail reads besides the particles, forces and slots it writes.
pub struct TailInputs<'a> {
    /// What the gathers read (their `particles` are not read: the tail passes each its own).
    pub contacts: ContactInputs<'a>,
    pub pairs: &'a Pairs,
    /// What each particle reads of the gas; None in vacuum.
    pub gas_reads: Option<&'a [[f32; 5]]>,
    pub built_at: &'a [[f32; 2]],
    pub max_moved: &'a AtomicU32,
    pub overflow: &'a [AtomicU32; 2],
}

/// The tail of particles `range` (a cut at multiples of [`WG_SIZE`], or the bed's end), in
/// workgroups of [`WG_SIZE`] that each reduce their largest displacement before one atomic.
///
/// # Safety
/// The pair kernel has finished, `!t.pairs.cut_short`, and no other thread touches the
/// particles, forces and slots of `range` until the next barrier.
pub unsafe fn tail(
    t: &TailInputs,
    particles: &Shared<Particle>,
    forces: &Shared<Force>,
    slots_out: &Shared<Slot>,
    range: Range<usize>,
) {
    debug_assert!(!t.pairs.cut_short);
    // the gather of an entry with a pair never reads the particles
    let inputs = ContactInputs {
        particles: &[],
        ..t.contacts
    };
    let mut start = range.start;
    while start < range.end {
        let end = (start + WG_SIZE).min(range.end);
        let mut moved = 0.0f32;
        for i in start..end {
            let q = &mut particles.part(i..i + 1)[0];
            let out = slots_out.part(i * MAX_SLOTS..(i + 1) * MAX_SLOTS);
            let (mut force, m) = t.pairs.gather(&inputs, i, q, out);
            raise_overflow(t.overflow, m, i);
            if let Some(reads) = t.gas_reads {
                gas_force_one(t.contacts.frame, q, &reads[i], &mut force);
            }
            forces.part(i..i + 1)[0] = force;
            integrate_one(t.contacts.p, &force, q);
            let b = t.built_at[i];
            let d = [q.pos[0] - b[0], q.pos[1] - b[1]];
            moved = moved.max(d[0] * d[0] + d[1] * d[1]);
        }
        t.max_moved.fetch_max(moved.to_bits(), Ordering::Relaxed);
        start = end;
    }
}
