//! Integrate pass: Newton for translation and rotation (seed eqs 29–33), with gravity along −z.
//! Mirror of `shaders/integrate.wgsl`.

use super::for_each_mut;
use crate::layout::{Force, Params, Particle};

/// Symplectic Euler (kick, then drift with the new velocity: the Störmer–Verlet trajectory)
/// when `p.integrator == 0`, the seed's explicit Euler (drift with the old velocity) when 1.
pub fn integrate(p: &Params, forces: &[Force], particles: &mut [Particle]) {
    let dt = p.delta_t;
    for_each_mut(particles, |i, q| {
        let f = forces[i];
        let s = p.species[q.species as usize];
        let a = [f.force[0] / s.mass, f.force[1] / s.mass - p.gravity];
        let alpha = f.torque / s.inertia;
        if p.integrator == 0 {
            q.vel[0] += a[0] * dt;
            q.vel[1] += a[1] * dt;
            q.omega += alpha * dt;
            q.pos[0] += q.vel[0] * dt;
            q.pos[1] += q.vel[1] * dt;
            q.angle += q.omega * dt;
        } else {
            q.pos[0] += q.vel[0] * dt;
            q.pos[1] += q.vel[1] * dt;
            q.angle += q.omega * dt;
            q.vel[0] += a[0] * dt;
            q.vel[1] += a[1] * dt;
            q.omega += alpha * dt;
        }
    });
}
