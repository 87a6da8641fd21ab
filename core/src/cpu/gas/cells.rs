//! The CPU mirror of gas_cells: each cell's summary (ε, p, u, ∇p, β) for the particles and the outputs.

use super::*;

/// gas_cells: what particles read, at cell centres: u (mean of the faces), ∇p (mean of the
/// face gradients that exist in each direction), ε, p and the deposited β/(1 − ε). Keeps ε as
/// ε_old.
pub fn gas_cells(g: &GasParams, s: &mut GasState) {
    let (nx, nz) = (g.nx as usize, g.nz as usize);
    let grad = |a: Option<f32>, b: Option<f32>| match (a, b) {
        (Some(a), Some(b)) => 0.5 * (a + b),
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => 0.0,
    };
    for j in 0..nz {
        for i in 0..nx {
            let c = j * nx + i;
            let u = [
                0.5 * (s.ux[j * (nx + 1) + i] + s.ux[j * (nx + 1) + i + 1]),
                0.5 * (s.uz[j * nx + i] + s.uz[(j + 1) * nx + i]),
            ];
            let gx = grad(
                (i > 0).then(|| (s.p[c] - s.p[c - 1]) / g.h[0]),
                (i + 1 < nx).then(|| (s.p[c + 1] - s.p[c]) / g.h[0]),
            );
            let top = if j + 1 < nz {
                Some((s.p[c + nx] - s.p[c]) / g.h[1])
            } else if g.lid == 0 {
                Some((0.0 - s.p[c]) / (0.5 * g.h[1]))
            } else {
                None
            };
            let gz = grad((j > 0).then(|| (s.p[c] - s.p[c - nx]) / g.h[1]), top);
            let d = drag_of(g, &s.drag, c);
            s.cells[c] = GasCell {
                u,
                grad_p: [gx, gz],
                eps: s.eps[c],
                p: s.p[c],
                beta_s: beta_solid(d[0], s.eps[c]),
                _pad: 0.0,
            };
            s.eps_old[c] = s.eps[c];
        }
    }
}
