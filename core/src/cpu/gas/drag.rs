//! The CPU mirror of gas_drag: what each particle reads of the gas (velocity, pressure gradient, drag coefficient).

use super::*;
use crate::cpu::for_each_run_mut;
use crate::cpu::workers::Workers;

/// The gas fields at a particle: (u, ∇p), bilinear from the cell centres.
#[inline]
pub(crate) fn at_particle(
    g: &GasParams,
    frame: &BaseFrame,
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

/// Particles per run when the serial step splits the pass over threads.
const RUN: usize = 512;

/// gas_drag (at each gas update, last): what each particle reads of the gas until the next
/// update — u and ∇p at the particle, beside the β/(1 − ε) gas_beta gave it. (Between updates
/// a particle moves a few µm; the cells are mm.)
pub fn gas_drag(
    w: &dyn Workers,
    g: &GasParams,
    frame: &BaseFrame,
    particles: &[Particle],
    cells: &[GasCell],
    out: &mut [[f32; 5]],
) {
    for_each_run_mut(w, out, RUN, |first, run| {
        gas_drag_range(g, frame, &particles[first..], cells, run)
    });
}

/// The pass's kernel over `particles` (`out` theirs, as many or fewer).
#[inline]
pub fn gas_drag_range(
    g: &GasParams,
    frame: &BaseFrame,
    particles: &[Particle],
    cells: &[GasCell],
    out: &mut [[f32; 5]],
) {
    for (q, o) in particles.iter().zip(out) {
        let (u, gp) = at_particle(g, frame, q, cells);
        *o = [u[0], u[1], gp[0], gp[1], o[4]];
    }
}
