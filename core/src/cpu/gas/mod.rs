//! The gas passes (SPEC §4), in the shape of their shaders (`shaders/gas_*.wgsl`): loops over
//! particles, cells or faces. Deposition scatters with i32 fixed-point atomics (exact and
//! order-independent); everything else gathers.

use crate::common::gas::{
    beta_over_solid, cell_drag, split_fixed_12, GasCell, GasParams, DRAG_WORDS, VOLUME_SCALE,
};
use crate::common::layout::{BaseFrame, Force, Particle};
use crate::common::passes::gated;
use crate::common::passes::Gate;
use crate::common::passes::Pass;
use crate::cpu::workers::{elapsed, Workers};
use std::sync::atomic::{AtomicI32, Ordering::Relaxed};

/// Cloud-in-cell stencil of a container-frame point: the four cells and their weights
/// (indices clamped at the edges, so no weight leaves the grid).
#[inline]
pub fn stencil(g: &GasParams, x: f32, z: f32) -> ([usize; 4], [f32; 4]) {
    let fx = x / g.h[0] - 0.5;
    let fz = z / g.h[1] - 0.5;
    let (i0, j0) = (fx.floor(), fz.floor());
    let (tx, tz) = (fx - i0, fz - j0);
    let clamp_i = |i: f32| (i.max(0.0) as u32).min(g.nx - 1) as usize;
    let clamp_j = |j: f32| (j.max(0.0) as u32).min(g.nz - 1) as usize;
    let (ia, ib, ja, jb) = (
        clamp_i(i0),
        clamp_i(i0 + 1.0),
        clamp_j(j0),
        clamp_j(j0 + 1.0),
    );
    let nx = g.nx as usize;
    (
        [ja * nx + ia, ja * nx + ib, jb * nx + ia, jb * nx + ib],
        [
            (1.0 - tx) * (1.0 - tz),
            tx * (1.0 - tz),
            (1.0 - tx) * tz,
            tx * tz,
        ],
    )
}

mod beta;
mod cells;
mod correct;
mod deposit;
mod drag;
mod fields;
mod force;
mod predict;
mod rhs;
mod solve;
mod state;

pub use beta::{beta_one, beta_solid, gas_beta, gas_beta_private};
pub use cells::gas_cells;
pub use correct::{continuity_residual, gas_correct};
pub use deposit::{gas_deposit, gas_deposit_private};
pub use drag::{gas_drag, gas_drag_range};
pub use fields::gas_fields;
pub use force::{gas_force, gas_force_one, gas_force_range};
pub use predict::{face_drag, gas_predict};
pub use rhs::{gas_coefficients, gas_rhs};
pub use solve::{gas_gauge, gas_residual, gas_solve, gas_sweep, ColourGrid};
pub use state::{GasBuffer, GasState, Per, GAS_BUFFERS};

/// The fields of an update (after the deposit): ε, the drag accumulators cleared for
/// gas_beta, and on the first update ε_old = ε.
pub fn gas_start(s: &mut GasState) {
    let g = s.g;
    gas_fields(&g, &s.vol, &s.drag, &mut s.eps);
    if !s.started {
        s.eps_old.copy_from_slice(&s.eps);
    }
}

/// One pass of a gas update (every pass but the force) on a gas state, for `particles`.
pub fn update_pass(
    w: &dyn Workers,
    pass: Pass,
    s: &mut GasState,
    frame: &BaseFrame,
    particles: &[Particle],
) {
    let g = s.g;
    match pass {
        Pass::GasDeposit => gas_deposit(&g, frame, particles, &s.vol),
        Pass::GasFields => gas_start(s),
        Pass::GasBeta => {
            s.at_particles.resize(particles.len(), [0.0; 5]);
            gas_beta(
                &g,
                frame,
                particles,
                &s.eps,
                &s.cells,
                &s.drag,
                &mut s.at_particles,
            )
        }
        Pass::GasDrag => gas_drag(w, &g, frame, particles, &s.cells, &mut s.at_particles),
        _ => grid_pass(pass, s, frame),
    }
}

/// One whole gas update of a gas state for `particles`: every pass the plan gates by the gas
/// update, in order, with `max_sweeps` and `tolerance` for the sweeps (the state's own are
/// `gas.sweeps` and `gas.tolerance`).
pub fn gas_update(
    w: &dyn Workers,
    s: &mut GasState,
    frame: &BaseFrame,
    particles: &[Particle],
    max_sweeps: u32,
    tolerance: f32,
) {
    let start = w.now();
    let own = (s.g.max_sweeps, s.g.tolerance);
    (s.g.max_sweeps, s.g.tolerance) = (max_sweeps, tolerance);
    for pass in gated(Gate::GasUpdate) {
        update_pass(w, pass, s, frame, particles);
    }
    (s.g.max_sweeps, s.g.tolerance) = own;
    s.seconds += elapsed(w, start);
}

/// One pass of the grid part of an update, on the whole grid (one workgroup on the GPU):
/// predict, coefficients and rhs, the sweeps ([`gas_solve`] until the residual is below
/// `gas.tolerance`, checked every 8 sweeps, or `gas.sweeps`; the first update starts from
/// rest and may take ten times the sweeps), correct (and the update's continuity residual),
/// cells.
pub fn grid_pass(pass: Pass, s: &mut GasState, frame: &BaseFrame) {
    let g = s.g;
    match pass {
        Pass::GasPredict => gas_predict(&g, frame, s),
        Pass::GasRhs => gas_rhs(&g, s),
        Pass::GasSolve => {
            let max_sweeps = if s.started {
                g.max_sweeps
            } else {
                10 * g.max_sweeps
            };
            s.started = true;
            gas_solve(&g, s, max_sweeps, g.tolerance);
        }
        Pass::GasCorrect => {
            gas_correct(&g, s);
            s.flux_residual = continuity_residual(&g, s);
        }
        Pass::GasCells => gas_cells(&g, s),
        _ => unreachable!("{} is not a pass of the gas grid", pass.name()),
    }
}

/// The drag the gas feels on its faces (N, container frame), Σ over every face of
/// V_cell β_f (v̄_f − u_f) with the face coefficients the predictor used (boundary faces
/// included: there the wall, lid or distributor holds the gas and takes the force), summed
/// in f64. Minus the sum of the particles' drags β/(1 − ε) V (u − v) at the same update.
pub fn drag_on_gas(s: &GasState) -> [f64; 2] {
    let g = &s.g;
    let (nx, nz) = (g.nx as usize, g.nz as usize);
    let d = |c: usize| s.cell_drag(c);
    let v_cell = (g.h[0] * g.h[1] * g.slab) as f64;
    let mut f = [0.0f64; 2];
    for j in 0..nz {
        for i in 0..=nx {
            let (beta, beta_v) = match (i > 0, i < nx) {
                (true, true) => face_drag(d(j * nx + i - 1), Some(d(j * nx + i)), 0),
                (true, false) => face_drag(d(j * nx + i - 1), None, 0),
                _ => face_drag(d(j * nx + i), None, 0),
            };
            f[0] += v_cell * (beta_v as f64 - beta as f64 * s.ux[j * (nx + 1) + i] as f64);
        }
    }
    for j in 0..=nz {
        for i in 0..nx {
            let (beta, beta_v) = match (j > 0, j < nz) {
                (true, true) => face_drag(d((j - 1) * nx + i), Some(d(j * nx + i)), 1),
                (true, false) => face_drag(d((j - 1) * nx + i), None, 1),
                _ => face_drag(d(j * nx + i), None, 1),
            };
            f[1] += v_cell * (beta_v as f64 - beta as f64 * s.uz[j * nx + i] as f64);
        }
    }
    f
}

/// The sum of the particles' drags β/(1 − ε) V (u − v) (N, f64) from what they read at the
/// last update and their velocities now (the pressure-gradient force left out).
pub fn drag_on_particles(frame: &BaseFrame, particles: &[Particle], at: &[[f32; 5]]) -> [f64; 2] {
    let mut f = [0.0f64; 2];
    for (q, a) in particles.iter().zip(at) {
        let v = particle_volume(q.radius) as f64 * a[4] as f64;
        f[0] += v * (a[0] as f64 - q.vel[0] as f64);
        f[1] += v * (a[1] as f64 - (q.vel[1] - frame.base_vz) as f64);
    }
    f
}

#[inline]
pub(crate) fn particle_volume(r: f32) -> f32 {
    4.0 / 3.0 * std::f32::consts::PI * r * r * r
}

/// Container-frame centre of a particle.
#[inline]
pub(crate) fn centre(q: &Particle, frame: &BaseFrame) -> [f32; 2] {
    [
        q.pos[0] + q.pos_lo[0],
        (q.pos[1] - frame.base_z) + (q.pos_lo[1] - frame.base_z_lo),
    ]
}

#[inline]
pub(crate) fn add(a: &AtomicI32, x: i32) {
    a.store(a.load(Relaxed).wrapping_add(x), Relaxed)
}

/// A value in fixed point, clamped so that no sum of a cell's few hundred terms overflows.
#[inline]
pub fn fixed(x: f32, scale: f32) -> i32 {
    (x * scale).round().clamp(-2.0e9, 2.0e9) as i32
}

/// Cell `c`'s deposited drag from the accumulators `drag` ([`GasState::cell_drag`]; a free
/// function so that a pass can read it while it writes the state's other fields).
#[inline]
pub(crate) fn drag_of(g: &GasParams, drag: &[AtomicI32], c: usize) -> [f32; 3] {
    cell_drag(
        g,
        &ints::<DRAG_WORDS>(&drag[DRAG_WORDS * c..DRAG_WORDS * (c + 1)]),
    )
}

/// The values of a run of atomics.
#[inline]
pub(crate) fn ints<const N: usize>(a: &[AtomicI32]) -> [i32; N] {
    std::array::from_fn(|k| a[k].load(Relaxed))
}
