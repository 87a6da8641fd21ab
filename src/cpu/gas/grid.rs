//! The gas passes on the grid: fields, the drag-implicit predictor, the pressure equation
//! and its sweeps, the correction, the cells' summary.

use super::*;

/// The drag coefficient on a face and the drag-weighted particle velocity term: each cell
/// gives half its deposited D and D·v to each of its two faces in a direction, so an empty
/// neighbour adds nothing (the face's solid velocity is the mean of its cells' weighted by
/// their drag, i.e. by their solid fraction for particles alike) and the faces together feel
/// what the particles feel.
#[inline]
pub fn face_drag(a: [f32; 3], b: Option<[f32; 3]>, axis: usize) -> (f32, f32) {
    match b {
        Some(b) => (0.5 * (a[0] + b[0]), 0.5 * (a[1 + axis] + b[1 + axis])),
        None => (0.5 * a[0], 0.5 * a[1 + axis]),
    }
}

/// One face's predictor: (predicted flux εû, conductance K) from the face's ε, its drag
/// coefficient β and drag term β v̄ (from [`face_drag`]), u and the body force per unit mass
/// `body`: ρ_g ε (û − u)/Δt_g = β (v̄ − û) + ε ρ_g body.
#[inline]
pub(crate) fn predict_face(
    g: &GasParams,
    eps_f: f32,
    (beta, beta_v): (f32, f32),
    u_f: f32,
    body: f32,
) -> (f32, f32) {
    let a = g.density * eps_f / g.delta_t + beta;
    let uhat = (g.density * eps_f * u_f / g.delta_t + beta_v + eps_f * g.density * body) / a;
    (eps_f * uhat, eps_f * eps_f / a)
}

/// gas_predict: the drag-implicit predictor on every face. Side walls, the base (unless a
/// distributor) and a lid carry no flux; an inflow base carries the imposed superficial flux.
pub fn gas_predict(g: &GasParams, frame: &Frame, s: &mut GasState) {
    let (nx, nz) = (g.nx as usize, g.nz as usize);
    let body_z = -(g.gravity + frame.base_az);
    let d = |c: usize| drag_of(g, &s.drag, c);
    for j in 0..nz {
        for i in 0..=nx {
            let f = j * (nx + 1) + i;
            if i == 0 || i == nx {
                s.fx[f] = 0.0;
                s.kx[f] = 0.0;
                continue;
            }
            let (l, r) = (j * nx + i - 1, j * nx + i);
            let eps_f = 0.5 * (s.eps[l] + s.eps[r]);
            let drag = face_drag(d(l), Some(d(r)), 0);
            (s.fx[f], s.kx[f]) = predict_face(g, eps_f, drag, s.ux[f], 0.0);
        }
    }
    for j in 0..=nz {
        for i in 0..nx {
            let f = j * nx + i;
            if j == 0 {
                s.fz[f] = g.inflow;
                s.kz[f] = 0.0;
            } else if j == nz {
                if g.lid != 0 {
                    s.fz[f] = 0.0;
                    s.kz[f] = 0.0;
                } else {
                    let b = (nz - 1) * nx + i;
                    let drag = face_drag(d(b), None, 1);
                    (s.fz[f], s.kz[f]) = predict_face(g, s.eps[b], drag, s.uz[f], body_z);
                }
            } else {
                let (b, t) = ((j - 1) * nx + i, j * nx + i);
                let eps_f = 0.5 * (s.eps[b] + s.eps[t]);
                let drag = face_drag(d(b), Some(d(t)), 1);
                (s.fz[f], s.kz[f]) = predict_face(g, eps_f, drag, s.uz[f], body_z);
            }
        }
    }
}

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
