//! The step's per-particle tail as the CPU executors run it: after the pair kernel (and the
//! gas update, when due), one sweep takes each particle through its contact gather, its gas
//! force and its integration. Those three passes each read and write only their own
//! particle's force, slots and state, and the gas update between the contacts and the gas
//! force reads neither forces nor slots, so the sweep gives the bytes the passes give one
//! after another. A bed with a cut-short list (whose gather reads a partner's position) runs
//! the gather for all its particles before it integrates any.

use super::integrate::WG_SIZE;
#[cfg(target_arch = "x86_64")]
use super::lanes::Avx;
use super::lanes::{finish, have_avx, near_walls, Block, Gathered, Lanes, BLOCK};
use super::pairs::Pairs;
use super::shared::Shared;
use super::soa::{SharedParticles, Word, NONE};
use crate::common::layout::{Force, Slot, MAX_SLOTS};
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
/// workgroups of [`WG_SIZE`] that each reduce their largest displacement before one atomic;
/// within a workgroup, blocks of [`BLOCK`] particles: the walls' screen in lanes, each
/// particle's gather, then the gas force and the integration in lanes ([`super::lanes`]).
///
/// # Safety
/// The pair kernel has finished, `!t.pairs.cut_short`, and no other thread touches the
/// particles, forces and slots of `range` until the next barrier.
pub unsafe fn tail(
    t: &TailInputs,
    particles: &SharedParticles,
    forces: &Shared<Force>,
    slots_out: &Shared<Slot>,
    range: Range<usize>,
) {
    debug_assert!(!t.pairs.cut_short);
    let avx = have_avx();
    let mut start = range.start;
    while start < range.end {
        let end = (start + WG_SIZE).min(range.end);
        let mut moved = 0.0f32;
        let mut i0 = start;
        while i0 < end {
            let n = BLOCK.min(end - i0);
            moved = moved.max(block_on(avx, t, particles, forces, slots_out, i0, n));
            i0 += n;
        }
        t.max_moved.fetch_max(moved.to_bits(), Ordering::Relaxed);
        start = end;
    }
}

/// [`block`] in eight lanes of AVX where the CPU has it, else one lane at a time.
///
/// # Safety
/// As [`block`].
#[inline(always)]
unsafe fn block_on(
    avx: bool,
    t: &TailInputs,
    particles: &SharedParticles,
    forces: &Shared<Force>,
    slots_out: &Shared<Slot>,
    i0: usize,
    n: usize,
) -> f32 {
    #[cfg(target_arch = "x86_64")]
    if avx {
        return block_avx(t, particles, forces, slots_out, i0, n);
    }
    let _ = avx;
    block::<f32>(t, particles, forces, slots_out, i0, n)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn block_avx(
    t: &TailInputs,
    particles: &SharedParticles,
    forces: &Shared<Force>,
    slots_out: &Shared<Slot>,
    i0: usize,
    n: usize,
) -> f32 {
    block::<Avx>(t, particles, forces, slots_out, i0, n)
}

/// The tail of the `n` (≤ [`BLOCK`]) particles from `i0`, in lanes of `V` (a block of fewer
/// than `V::N` particles one lane at a time). Returns their largest squared displacement
/// since the lists were built.
///
/// # Safety
/// As [`tail`], for particles `i0..i0 + n`.
#[inline(always)]
unsafe fn block<V: Lanes>(
    t: &TailInputs,
    particles: &SharedParticles,
    forces: &Shared<Force>,
    slots_out: &Shared<Slot>,
    i0: usize,
    n: usize,
) -> f32 {
    // the gather of an entry with a pair never reads the particles
    let inputs = ContactInputs {
        particles: &NONE,
        ..t.contacts
    };
    let (p, frame) = (t.contacts.p, t.contacts.frame);
    assert!(i0 + n <= particles.len());
    let at = |w: Word| particles.word_ptr(w, i0);
    let b = Block {
        x: at(Word::X),
        z: at(Word::Z),
        vx: at(Word::Vx),
        vz: at(Word::Vz),
        angle: at(Word::Angle),
        omega: at(Word::Omega),
        radius: at(Word::Radius),
        x_lo: at(Word::XLo),
        z_lo: at(Word::ZLo),
    };
    // every lane of a full block at once, else one at a time
    let (lanes, step) = if n == V::N { (1, V::N) } else { (n, 1) };
    let mut near = [0u32; BLOCK];
    for l in 0..lanes {
        if step == 1 {
            near_walls::<f32>(frame, inputs.wall_boxes, &b, l, &mut near);
        } else {
            near_walls::<V>(frame, inputs.wall_boxes, &b, 0, &mut near);
        }
    }
    let mut g = Gathered::default();
    for k in 0..n {
        let i = i0 + k;
        let q = particles.get(i);
        let out = slots_out.part(i * MAX_SLOTS..(i + 1) * MAX_SLOTS);
        let (force, m) = t.pairs.gather(&inputs, i, &q, out, Some(near[k]));
        raise_overflow(t.overflow, m, i);
        let s = p.species[q.species as usize];
        (g.fx[k], g.fz[k], g.torque[k], g.base_fz[k]) =
            (force.force[0], force.force[1], force.torque, force.base_fz);
        (g.mass[k], g.inertia[k]) = (s.mass, s.inertia);
        [g.built_x[k], g.built_z[k]] = t.built_at[i];
        if let Some(reads) = t.gas_reads {
            for (word, &r) in g.gas.iter_mut().zip(&reads[i]) {
                word[k] = r;
            }
        }
    }
    let forces = forces.part(i0..i0 + n);
    let gas = t.gas_reads.is_some();
    let mut moved = [0.0f32; BLOCK];
    for l in 0..lanes {
        if step == 1 {
            let d = finish::<f32>(p, frame, &b, &mut g, gas, l, forces);
            moved[l] = d;
        } else {
            finish::<V>(p, frame, &b, &mut g, gas, 0, forces).store(moved.as_mut_ptr());
        }
    }
    moved[..n].iter().fold(0.0f32, |m, &d| m.max(d))
}
