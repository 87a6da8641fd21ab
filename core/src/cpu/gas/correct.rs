//! The CPU mirror of gas_correct: the face velocities corrected by the pressure, the update's continuity residual.

use super::*;

/// gas_correct: u = (εû − K∇p)/ε on every face.
pub fn gas_correct(g: &GasParams, s: &mut GasState) {
    let (nx, nz) = (g.nx as usize, g.nz as usize);
    for j in 0..nz {
        for i in 0..=nx {
            let f = j * (nx + 1) + i;
            if i == 0 || i == nx {
                s.ux[f] = 0.0;
                continue;
            }
            let (l, r) = (j * nx + i - 1, j * nx + i);
            let eps_f = 0.5 * (s.eps[l] + s.eps[r]);
            s.ux[f] = (s.fx[f] - s.kx[f] * (s.p[r] - s.p[l]) / g.h[0]) / eps_f;
        }
    }
    for j in 0..=nz {
        for i in 0..nx {
            let f = j * nx + i;
            s.uz[f] = if j == 0 {
                s.fz[f] / s.eps[i]
            } else if j == nz {
                let b = (nz - 1) * nx + i;
                if g.lid != 0 {
                    0.0
                } else {
                    (s.fz[f] - s.kz[f] * (0.0 - s.p[b]) / (0.5 * g.h[1])) / s.eps[b]
                }
            } else {
                let (b, t) = ((j - 1) * nx + i, j * nx + i);
                let eps_f = 0.5 * (s.eps[b] + s.eps[t]);
                (s.fz[f] - s.kz[f] * (s.p[t] - s.p[b]) / g.h[1]) / eps_f
            };
        }
    }
}

/// The flux form of the residual: |(ε − ε_old)/Δt_g + ∇·(εu)| after the correction, 1/s.
pub fn continuity_residual(g: &GasParams, s: &GasState) -> f32 {
    let (nx, nz) = (g.nx as usize, g.nz as usize);
    let eps_x = |f: usize, i: usize, j: usize| -> f32 {
        if i == 0 || i == nx {
            0.0
        } else {
            0.5 * (s.eps[j * nx + i - 1] + s.eps[j * nx + i]) * s.ux[f]
        }
    };
    let eps_z = |f: usize, i: usize, j: usize| -> f32 {
        if j == 0 {
            s.eps[i] * s.uz[f]
        } else if j == nz {
            s.eps[(nz - 1) * nx + i] * s.uz[f]
        } else {
            0.5 * (s.eps[(j - 1) * nx + i] + s.eps[j * nx + i]) * s.uz[f]
        }
    };
    let mut worst = 0.0f32;
    for j in 0..nz {
        for i in 0..nx {
            let div = (eps_x(j * (nx + 1) + i + 1, i + 1, j) - eps_x(j * (nx + 1) + i, i, j))
                / g.h[0]
                + (eps_z((j + 1) * nx + i, i, j + 1) - eps_z(j * nx + i, i, j)) / g.h[1];
            let c = j * nx + i;
            worst = worst.max((div + (s.eps[c] - s.eps_old[c]) / g.delta_t).abs());
        }
    }
    worst
}
