//! The gas passes that go particle by particle: what each particle gives its cells (volume,
//! drag coefficient) and what it reads back (the gas at the particle, its force).

use super::*;

#[inline]
pub(crate) fn particle_volume(r: f32) -> f32 {
    4.0 / 3.0 * std::f32::consts::PI * r * r * r
}

/// Container-frame centre of a particle.
#[inline]
pub(crate) fn centre(q: &Particle, frame: &Frame) -> [f32; 2] {
    [
        q.pos[0] + q.pos_lo[0],
        (q.pos[1] - frame.base_z) + (q.pos_lo[1] - frame.base_z_lo),
    ]
}

/// gas_deposit: each particle adds its volume fraction to its four cells. The accumulators
/// are zero on entry (gas_fields leaves them so). The shader adds with atomics; here one
/// thread runs the loop, so a plain read-modify-write of each accumulator gives the same
/// integer sums (fixed point: exact, in any order) without the locked adds.
pub fn gas_deposit(g: &GasParams, frame: &Frame, particles: &[Particle], vol: &[AtomicI32]) {
    deposit(g, frame, particles, |c, x| add(&vol[c], x));
}

#[inline]
pub(crate) fn add(a: &AtomicI32, x: i32) {
    a.store(a.load(Relaxed).wrapping_add(x), Relaxed)
}

/// gas_deposit for one thread's share of the particles, into that thread's own
/// accumulators (one per cell); the shares are summed into the grid's afterwards, which gives
/// the same integers as the shader's atomics.
pub fn gas_deposit_private(g: &GasParams, frame: &Frame, particles: &[Particle], acc: &mut [i32]) {
    deposit(g, frame, particles, |c, x| acc[c] = acc[c].wrapping_add(x));
}

/// The cloud-in-cell deposition of the volume fraction: `add(cell, x)` for each particle's
/// four cells, fixed point.
#[inline(always)]
pub(crate) fn deposit(
    g: &GasParams,
    frame: &Frame,
    particles: &[Particle],
    mut add: impl FnMut(usize, i32),
) {
    let cell_volume = g.h[0] * g.h[1] * g.slab;
    for q in particles {
        let c = centre(q, frame);
        let (idx, w) = stencil(g, c[0], c[1]);
        let frac = particle_volume(q.radius) / cell_volume;
        for k in 0..4 {
            add(idx[k], fixed(frac * w[k], VOLUME_SCALE));
        }
    }
}

/// A value in fixed point, clamped so that no sum of a cell's few hundred terms overflows.
#[inline]
pub fn fixed(x: f32, scale: f32) -> i32 {
    (x * scale).round().clamp(-2.0e9, 2.0e9) as i32
}

/// gas_fields: ε = clamp(1 − deposited volume, ε_min, 1) per cell; clears the volume and
/// drag accumulators.
pub fn gas_fields(g: &GasParams, vol: &[AtomicI32], drag: &[AtomicI32], eps: &mut [f32]) {
    for c in 0..g.n_cells() {
        let v = vol[c].swap(0, Relaxed) as f32 / VOLUME_SCALE;
        eps[c] = (1.0 - v).clamp(g.eps_min, 1.0);
        for a in &drag[DRAG_WORDS * c..DRAG_WORDS * (c + 1)] {
            a.store(0, Relaxed);
        }
    }
}

/// One particle's drag coefficient β/(1 − ε) at a gas update, from ε at the particle (this
/// update's, bilinear from the cells), the gas velocity there (the last update's: the drag
/// is implicit in the new one), its own slip and its own diameter; and its share of the
/// drag on the gas, `add(cell, word, x)` into the four cells it deposits into (D, D·v_x,
/// D·v_z, each as a (hi, lo) pair, fixed point).
#[inline(always)]
pub fn beta_one(
    g: &GasParams,
    frame: &Frame,
    q: &Particle,
    eps: &[f32],
    cells: &[GasCell],
    mut add: impl FnMut(usize, usize, i32),
) -> f32 {
    let c = centre(q, frame);
    let (idx, w) = stencil(g, c[0], c[1]);
    let (mut u, mut e) = ([0.0f32; 2], 0.0f32);
    for k in 0..4 {
        u[0] += w[k] * cells[idx[k]].u[0];
        u[1] += w[k] * cells[idx[k]].u[1];
        e += w[k] * eps[idx[k]];
    }
    let v = [q.vel[0], q.vel[1] - frame.base_vz];
    let slip = [u[0] - v[0], u[1] - v[1]];
    let b = beta_over_solid(
        e,
        (slip[0] * slip[0] + slip[1] * slip[1]).sqrt(),
        2.0 * q.radius,
        g,
    );
    let frac = particle_volume(q.radius) / (g.h[0] * g.h[1] * g.slab);
    for k in 0..4 {
        let d = b * frac * w[k];
        for (word, x) in [d, d * v[0], d * v[1]].into_iter().enumerate() {
            let (hi, lo) = split_fixed(x, g.drag_scale);
            add(idx[k], 2 * word, hi);
            add(idx[k], 2 * word + 1, lo);
        }
    }
    b
}

/// gas_beta (at each gas update, after gas_fields): each particle's drag coefficient into
/// `reads[i][4]` (what it feels until the next update) and, deposited onto its cells, the drag
/// the gas feels from it: the two are the same coefficients, so the drag on the gas is minus
/// the sum of the drags on the particles.
pub fn gas_beta(
    g: &GasParams,
    frame: &Frame,
    particles: &[Particle],
    eps: &[f32],
    cells: &[GasCell],
    drag: &[AtomicI32],
    reads: &mut [[f32; 5]],
) {
    for (q, r) in particles.iter().zip(reads.iter_mut()) {
        r[4] = beta_one(g, frame, q, eps, cells, |c, k, x| {
            add(&drag[DRAG_WORDS * c + k], x)
        });
    }
}

/// gas_beta for one thread's share of the particles, into that thread's own accumulators
/// ([`DRAG_WORDS`] per cell), summed into the grid's afterwards.
pub fn gas_beta_private(
    g: &GasParams,
    frame: &Frame,
    particles: &[Particle],
    eps: &[f32],
    cells: &[GasCell],
    acc: &mut [i32],
    reads: &mut [[f32; 5]],
) {
    for (q, r) in particles.iter().zip(reads.iter_mut()) {
        r[4] = beta_one(g, frame, q, eps, cells, |c, k, x| {
            let a = &mut acc[DRAG_WORDS * c + k];
            *a = a.wrapping_add(x)
        });
    }
}

/// The gas fields at a particle: (u, ∇p), bilinear from the cell centres.
#[inline]
pub(crate) fn at_particle(
    g: &GasParams,
    frame: &Frame,
    q: &Particle,
    cells: &[GasCell],
) -> ([f32; 2], [f32; 2]) {
    let c = centre(q, frame);
    let (idx, w) = stencil(g, c[0], c[1]);
    let (mut u, mut gp) = ([0.0f32; 2], [0.0f32; 2]);
    for k in 0..4 {
        let cell = &cells[idx[k]];
        u[0] += w[k] * cell.u[0];
        u[1] += w[k] * cell.u[1];
        gp[0] += w[k] * cell.grad_p[0];
        gp[1] += w[k] * cell.grad_p[1];
    }
    (u, gp)
}

/// gas_drag (at each gas update, last): what each particle reads of the gas until the next
/// update — u and ∇p at the particle, beside the β/(1 − ε) gas_beta gave it. (Between updates
/// a particle moves a few µm; the cells are mm.)
pub fn gas_drag(
    g: &GasParams,
    frame: &Frame,
    particles: &[Particle],
    cells: &[GasCell],
    out: &mut [[f32; 5]],
) {
    crate::cpu::for_each_mut(out, |i, o| {
        let (u, gp) = at_particle(g, frame, &particles[i], cells);
        *o = [u[0], u[1], gp[0], gp[1], o[4]];
    });
}

/// gas_force (every step): adds F = β/(1−ε) V (u − v) − V∇p to the contact force, with the
/// particle's current velocity and what it read of the gas at the last update.
pub fn gas_force(frame: &Frame, particles: &[Particle], at: &[[f32; 5]], forces: &mut [Force]) {
    crate::cpu::for_each_mut(forces, |i, f| {
        gas_force_one(frame, &particles[i], &at[i], f)
    });
}

#[inline]
pub fn gas_force_one(frame: &Frame, q: &Particle, at: &[f32; 5], f: &mut Force) {
    let v = particle_volume(q.radius);
    let slip = [at[0] - q.vel[0], at[1] - (q.vel[1] - frame.base_vz)];
    f.force[0] += at[4] * v * slip[0] - v * at[2];
    f.force[1] += at[4] * v * slip[1] - v * at[3];
}
