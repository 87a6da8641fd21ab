//! Integrate pass: Newton for translation and rotation (seed eqs 29–33), with gravity along −z.
//! Mirror of `shaders/integrate.wgsl`.

use super::for_each_run_mut;
use super::workers::Workers;
use crate::common::layout::{two_sum, Force, Params, Particle};
use std::sync::atomic::{AtomicU32, Ordering};

/// Particles per workgroup: each reduces its largest displacement locally, then one atomic.
pub const WG_SIZE: usize = 256;

/// Symplectic Euler (kick, then drift with the new velocity: the Störmer–Verlet trajectory)
/// when `p.integrator == 0`, the seed's explicit Euler (drift with the old velocity) when 1.
///
/// It also raises `max_moved` (the bits of an f32, which order like the floats for values
/// ≥ 0) to the largest squared displacement since the neighbour lists were built.
pub fn integrate(
    w: &dyn Workers,
    p: &Params,
    forces: &[Force],
    particles: &mut [Particle],
    built_at: &[[f32; 2]],
    max_moved: &AtomicU32,
) {
    for_each_run_mut(w, particles, WG_SIZE, |first, run| {
        integrate_range(p, forces, run, first, built_at, max_moved)
    });
}

/// The particles `first..first + particles.len()`, in workgroups of [`WG_SIZE`], each
/// reducing its largest displacement locally before one atomic.
pub fn integrate_range(
    p: &Params,
    forces: &[Force],
    particles: &mut [Particle],
    first: usize,
    built_at: &[[f32; 2]],
    max_moved: &AtomicU32,
) {
    for (wg, chunk) in particles.chunks_mut(WG_SIZE).enumerate() {
        let mut moved = 0.0f32;
        for (local_ix, q) in chunk.iter_mut().enumerate() {
            let i = first + wg * WG_SIZE + local_ix;
            integrate_one(p, &forces[i], q);
            let d = [q.pos[0] - built_at[i][0], q.pos[1] - built_at[i][1]];
            moved = moved.max(d[0] * d[0] + d[1] * d[1]);
        }
        max_moved.fetch_max(moved.to_bits(), Ordering::Relaxed);
    }
}

/// Four quotients in one vector division where there is one (each lane is the IEEE quotient,
/// the scalar division's bits).
#[inline(always)]
fn divide4(num: [f32; 4], den: [f32; 4]) -> [f32; 4] {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_div_ps, _mm_loadu_ps, _mm_storeu_ps};
        let mut q = [0.0f32; 4];
        // SAFETY: SSE is part of x86_64; the pointers are to four f32 each
        unsafe {
            _mm_storeu_ps(
                q.as_mut_ptr(),
                _mm_div_ps(_mm_loadu_ps(num.as_ptr()), _mm_loadu_ps(den.as_ptr())),
            )
        };
        q
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        [
            num[0] / den[0],
            num[1] / den[1],
            num[2] / den[2],
            num[3] / den[3],
        ]
    }
}

#[inline]
pub fn integrate_one(p: &Params, f: &Force, q: &mut Particle) {
    let dt = p.delta_t;
    let s = p.species[q.species as usize];
    let q4 = divide4(
        [f.force[0], f.force[1], f.torque, 1.0],
        [s.mass, s.mass, s.inertia, 1.0],
    );
    let a = [q4[0], q4[1] - p.gravity];
    let alpha = q4[2];
    if p.integrator == 0 {
        q.vel[0] += a[0] * dt;
        q.vel[1] += a[1] * dt;
        q.omega += alpha * dt;
        let v = q.vel;
        drift(q, v, dt);
    } else {
        let v = q.vel;
        drift(q, v, dt);
        q.vel[0] += a[0] * dt;
        q.vel[1] += a[1] * dt;
        q.omega += alpha * dt;
    }
}

/// Moves a particle by v·dt, keeping `pos + pos_lo` exact to f32 × f32 precision.
#[inline]
fn drift(q: &mut Particle, v: [f32; 2], dt: f32) {
    for (k, vk) in v.iter().enumerate() {
        let (hi, lo) = two_sum(q.pos[k], vk * dt + q.pos_lo[k]);
        q.pos[k] = hi;
        q.pos_lo[k] = lo;
    }
    q.angle += q.omega * dt;
}
