//! The CPU mirror of gas_force: the gas's force on each particle, every step.

use super::*;
use crate::cpu::for_each_run_mut;
use crate::cpu::workers::Workers;

/// Particles per run when the serial step splits the pass over threads.
const RUN: usize = 512;

/// gas_force (every step): adds F = β/(1−ε) V (u − v) − V∇p to the contact force, with the
/// particle's current velocity and what it read of the gas at the last update.
pub fn gas_force(
    w: &dyn Workers,
    frame: &BaseFrame,
    particles: &[Particle],
    at: &[[f32; 5]],
    forces: &mut [Force],
) {
    for_each_run_mut(w, forces, RUN, |first, run| {
        gas_force_range(frame, &particles[first..], &at[first..], run)
    });
}

/// The pass's kernel over `forces` (`particles` and `at` from the same particle on).
#[inline]
pub fn gas_force_range(
    frame: &BaseFrame,
    particles: &[Particle],
    at: &[[f32; 5]],
    forces: &mut [Force],
) {
    for ((q, a), f) in particles.iter().zip(at).zip(forces) {
        gas_force_one(frame, q, a, f);
    }
}

#[inline]
pub fn gas_force_one(frame: &BaseFrame, q: &Particle, at: &[f32; 5], f: &mut Force) {
    let v = particle_volume(q.radius);
    let slip = [at[0] - q.vel[0], at[1] - (q.vel[1] - frame.base_vz)];
    f.force[0] += at[4] * v * slip[0] - v * at[2];
    f.force[1] += at[4] * v * slip[1] - v * at[3];
}
