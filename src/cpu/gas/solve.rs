//! The CPU mirror of gas_solve: red-black SOR sweeps of the pressure equation, the gauge, the residual.

use super::*;

/// gas_solve (one workgroup on the GPU): red-black SOR sweeps, warm-started, until the
/// residual is below `tolerance` (checked every 8 sweeps) or `max_sweeps`. Under a lid the
/// pressure equation is a pure Neumann problem, solvable only when the sources sum to zero:
/// their mean (a rounding-level remainder of clamping ε) is removed first, and the mean
/// pressure is set to zero after.
pub fn gas_solve(g: &GasParams, s: &mut GasState, max_sweeps: u32, tolerance: f32) {
    if g.lid != 0 {
        let mean = s.rhs.iter().map(|&r| r as f64).sum::<f64>() / s.rhs.len() as f64;
        s.rhs.iter_mut().for_each(|r| *r -= mean as f32);
    }
    let mut sweeps = 0;
    while sweeps < max_sweeps {
        gas_sweep(g, s, 0);
        gas_sweep(g, s, 1);
        sweeps += 2;
        if sweeps % 8 == 0 && gas_residual(g, s) < tolerance {
            break;
        }
    }
    gas_gauge(g, s);
    s.residual = gas_residual(g, s);
    s.sweeps = sweeps;
}

/// Under a lid the pressure is defined up to a constant: its mean is set to zero.
pub fn gas_gauge(g: &GasParams, s: &mut GasState) {
    if g.lid != 0 {
        let mean = s.p.iter().map(|&p| p as f64).sum::<f64>() / s.p.len() as f64;
        s.p.iter_mut().for_each(|p| *p -= mean as f32);
    }
}

/// Σ a_nb p_nb at cell (i, j).
#[inline]
pub(crate) fn neighbours_sum(
    nx: usize,
    nz: usize,
    a: &[f32; 5],
    p: &[f32],
    i: usize,
    j: usize,
) -> f32 {
    let c = j * nx + i;
    let mut off = 0.0;
    if i > 0 {
        off += a[0] * p[c - 1];
    }
    if i + 1 < nx {
        off += a[1] * p[c + 1];
    }
    if j > 0 {
        off += a[2] * p[c - nx];
    }
    if j + 1 < nz {
        off += a[3] * p[c + nx];
    }
    off
}

/// gas_sweep: one SOR half-sweep over the cells of one colour ((i + j) % 2 == colour).
pub fn gas_sweep(g: &GasParams, s: &mut GasState, colour: usize) {
    let (nx, nz) = (g.nx as usize, g.nz as usize);
    for j in 0..nz {
        for i in ((j + colour) % 2..nx).step_by(2) {
            let c = j * nx + i;
            let a = s.coef[c];
            if a[4] > 0.0 {
                let p_gs = (neighbours_sum(nx, nz, &a, &s.p, i, j) - s.rhs[c]) / a[4];
                s.p[c] += g.omega_sor * (p_gs - s.p[c]);
            }
        }
    }
}

/// Largest |Σ K(p_nb − p)/h² − rhs| over the cells, 1/s.
pub fn gas_residual(g: &GasParams, s: &GasState) -> f32 {
    let (nx, nz) = (g.nx as usize, g.nz as usize);
    let mut worst = 0.0f32;
    for j in 0..nz {
        for i in 0..nx {
            let c = j * nx + i;
            let a = &s.coef[c];
            let r = neighbours_sum(nx, nz, a, &s.p, i, j) - a[4] * s.p[c] - s.rhs[c];
            worst = worst.max(r.abs());
        }
    }
    worst
}
