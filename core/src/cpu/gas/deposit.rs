//! The CPU mirror of gas_deposit: each particle's volume into its cells (i32 fixed point, exact and order-free).

use super::*;

/// gas_deposit: each particle adds its volume fraction to its four cells. The accumulators
/// are zero on entry (gas_fields leaves them so). The shader adds with atomics; here one
/// thread runs the loop, so a plain read-modify-write of each accumulator gives the same
/// integer sums (fixed point: exact, in any order) without the locked adds.
pub fn gas_deposit(g: &GasParams, frame: &BaseFrame, particles: &[Particle], vol: &[AtomicI32]) {
    deposit(g, frame, particles, |c, x| add(&vol[c], x));
}

/// gas_deposit for one thread's share of the particles, into that thread's own
/// accumulators (one per cell); the shares are summed into the grid's afterwards, which gives
/// the same integers as the shader's atomics.
pub fn gas_deposit_private(
    g: &GasParams,
    frame: &BaseFrame,
    particles: &[Particle],
    acc: &mut [i32],
) {
    deposit(g, frame, particles, |c, x| acc[c] = acc[c].wrapping_add(x));
}

/// The cloud-in-cell deposition of the volume fraction: `add(cell, x)` for each particle's
/// four cells, fixed point.
#[inline(always)]
pub(crate) fn deposit(
    g: &GasParams,
    frame: &BaseFrame,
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
