//! The CPU mirror of gas_beta: each particle's drag coefficient β/(1 − ε), kept for its drag and deposited into its cells.

use super::*;

/// One particle's drag coefficient β/(1 − ε) at a gas update, from ε at the particle (this
/// update's, bilinear from the cells), the gas velocity there (the last update's: the drag
/// is implicit in the new one), its own slip and its own diameter; and its share of the
/// drag on the gas, `add(cell, words)` into each of the four cells it deposits into (D, D·v_x,
/// D·v_z, each as a (hi, lo) pair, fixed point: [`DRAG_WORDS`] words).
#[inline(always)]
pub fn beta_one(
    g: &GasParams,
    frame: &BaseFrame,
    q: &Particle,
    eps: &[f32],
    cells: &[GasCell],
    mut add: impl FnMut(usize, &[i32]),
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
    // the twelve shares, split at once (one vector where there is AVX-512), then added a
    // cell's six words at a time: the same integers into the same words
    let mut x = [0.0f32; 12];
    for k in 0..4 {
        let d = b * frac * w[k];
        x[3 * k..3 * k + 3].copy_from_slice(&[d, d * v[0], d * v[1]]);
    }
    let (hi, lo) = split_fixed_12(&x, g.drag_scale);
    for (k, &cell) in idx.iter().enumerate() {
        let m = 3 * k;
        add(
            cell,
            &[hi[m], lo[m], hi[m + 1], lo[m + 1], hi[m + 2], lo[m + 2]],
        );
    }
    b
}

/// gas_beta (at each gas update, after gas_fields): each particle's drag coefficient into
/// `reads[i][4]` (what it feels until the next update) and, deposited onto its cells, the drag
/// the gas feels from it: the two are the same coefficients, so the drag on the gas is minus
/// the sum of the drags on the particles.
pub fn gas_beta(
    g: &GasParams,
    frame: &BaseFrame,
    particles: &[Particle],
    eps: &[f32],
    cells: &[GasCell],
    drag: &[AtomicI32],
    reads: &mut [[f32; 5]],
) {
    beta_range(g, frame, particles, eps, cells, reads, |c, words| {
        for (a, &x) in drag[DRAG_WORDS * c..DRAG_WORDS * (c + 1)].iter().zip(words) {
            add(a, x)
        }
    });
}

/// gas_beta for one thread's share of the particles, into that thread's own accumulators
/// ([`DRAG_WORDS`] per cell), summed into the grid's afterwards.
pub fn gas_beta_private(
    g: &GasParams,
    frame: &BaseFrame,
    particles: &[Particle],
    eps: &[f32],
    cells: &[GasCell],
    acc: &mut [i32],
    reads: &mut [[f32; 5]],
) {
    beta_range(g, frame, particles, eps, cells, reads, |c, words| {
        for (a, &x) in acc[DRAG_WORDS * c..DRAG_WORDS * (c + 1)]
            .iter_mut()
            .zip(words)
        {
            *a = a.wrapping_add(x)
        }
    });
}

/// The pass's kernel over `particles` (`reads` theirs): [`beta_one`] of each into its
/// `reads[4]`, its shares into `add(cell, words)`.
#[inline(always)]
fn beta_range(
    g: &GasParams,
    frame: &BaseFrame,
    particles: &[Particle],
    eps: &[f32],
    cells: &[GasCell],
    reads: &mut [[f32; 5]],
    mut add: impl FnMut(usize, &[i32]),
) {
    for (q, r) in particles.iter().zip(reads.iter_mut()) {
        r[4] = beta_one(g, frame, q, eps, cells, &mut add);
    }
}

/// A cell's deposited drag coefficient per solid volume, β/(1 − ε), kg/(m³·s); 0 where the
/// cell holds no solid (the shaders' `beta_solid`).
#[inline]
pub fn beta_solid(d: f32, eps: f32) -> f32 {
    if eps < 1.0 {
        d / (1.0 - eps)
    } else {
        0.0
    }
}
