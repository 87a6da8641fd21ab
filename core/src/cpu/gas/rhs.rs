//! The CPU mirror of gas_rhs: the pressure equation's coefficients and right-hand side.

use super::*;

/// gas_rhs: the pressure equation's coefficients and right-hand side ∇·(εû) + (ε − ε_old)/Δt_g
/// of every cell.
pub fn gas_rhs(g: &GasParams, s: &mut GasState) {
    gas_coefficients(g, s);
    let (nx, nz) = (g.nx as usize, g.nz as usize);
    for j in 0..nz {
        for i in 0..nx {
            let c = j * nx + i;
            let div = (s.fx[j * (nx + 1) + i + 1] - s.fx[j * (nx + 1) + i]) / g.h[0]
                + (s.fz[(j + 1) * nx + i] - s.fz[j * nx + i]) / g.h[1];
            s.rhs[c] = div + (s.eps[c] - s.eps_old[c]) / g.delta_t;
        }
    }
}

/// The pressure equation's coefficients at one cell, from the face conductances:
/// [west, east, south, north, diagonal], so that Σ K(p_nb − p)/h² = Σ a_nb p_nb − a_diag p.
/// A face without flow has 0; the open top's face (p = 0, half a cell away) adds to the diagonal.
pub(crate) fn coefficients(g: &GasParams, s: &GasState, i: usize, j: usize) -> [f32; 5] {
    let (nx, nz) = (g.nx as usize, g.nz as usize);
    let (hx2, hz2) = (g.h[0] * g.h[0], g.h[1] * g.h[1]);
    let w = if i > 0 {
        s.kx[j * (nx + 1) + i] / hx2
    } else {
        0.0
    };
    let e = if i + 1 < nx {
        s.kx[j * (nx + 1) + i + 1] / hx2
    } else {
        0.0
    };
    let so = if j > 0 { s.kz[j * nx + i] / hz2 } else { 0.0 };
    let kn = s.kz[(j + 1) * nx + i];
    let (n, top) = if j + 1 < nz {
        (kn / hz2, 0.0)
    } else {
        (0.0, 2.0 * kn / hz2)
    };
    [w, e, so, n, w + e + so + n + top]
}

/// gas_coefficients: the pressure equation's coefficients of every cell (after the predictor).
pub fn gas_coefficients(g: &GasParams, s: &mut GasState) {
    let (nx, nz) = (g.nx as usize, g.nz as usize);
    for j in 0..nz {
        for i in 0..nx {
            s.coef[j * nx + i] = coefficients(g, s, i, j);
        }
    }
}
