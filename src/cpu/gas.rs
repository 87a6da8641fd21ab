//! The gas passes (SPEC §4), in the shape of their shaders (`shaders/gas_*.wgsl`): loops over
//! particles, cells or faces. Deposition scatters with i32 fixed-point atomics (exact and
//! order-independent); everything else gathers.

use crate::gas::{
    beta_over_solid, cell_drag, split_fixed, GasCell, GasParams, DRAG_WORDS, VOLUME_SCALE,
};
use crate::layout::{Force, Frame, Particle};
use std::sync::atomic::{AtomicI32, Ordering::Relaxed};

/// The gas grid's buffers.
pub struct GasState {
    pub g: GasParams,
    /// Deposited volume fraction per cell, fixed point ([`VOLUME_SCALE`]).
    pub vol: Vec<AtomicI32>,
    /// The particles' drag coefficients deposited per cell ([`DRAG_WORDS`] i32 each: hi and
    /// lo of D, D·v_x, D·v_z; see [`crate::gas::cell_drag`]), what the gas predictor feels.
    pub drag: Vec<AtomicI32>,
    pub eps: Vec<f32>,
    pub eps_old: Vec<f32>,
    /// Interstitial gas velocity on x-faces ((nx + 1) × nz) and z-faces (nx × (nz + 1)), m/s.
    pub ux: Vec<f32>,
    pub uz: Vec<f32>,
    /// Predicted superficial flux εû on the faces, m/s.
    pub fx: Vec<f32>,
    pub fz: Vec<f32>,
    /// Face conductance K = ε²/(ρ_gε/Δt_g + β), m³·s/kg.
    pub kx: Vec<f32>,
    pub kz: Vec<f32>,
    /// Pressure per cell (gauge), Pa.
    pub p: Vec<f32>,
    pub rhs: Vec<f32>,
    /// Pressure-equation coefficients per cell: [west, east, south, north, diagonal], 1/(Pa·s).
    pub coef: Vec<[f32; 5]>,
    /// What each particle read of the gas at the last update: u (2), ∇p (2), β/(1 − ε).
    pub at_particles: Vec<[f32; 5]>,
    pub cells: Vec<GasCell>,
    /// Largest |Σ K(p_nb − p)/h² − rhs| after the last update (the solver's residual), 1/s.
    pub residual: f32,
    /// Largest |∂ε/∂t + ∇·(εu)| after the last update, from the corrected fluxes, 1/s.
    pub flux_residual: f32,
    /// Sweeps the last update took.
    pub sweeps: u32,
    /// Wall time spent in gas updates so far, s.
    pub seconds: f64,
    /// Whether ε_old holds a previous update's ε.
    pub started: bool,
}

impl GasState {
    /// A copy of every buffer (the atomics by value).
    pub fn duplicate(&self) -> GasState {
        use std::sync::atomic::Ordering::Relaxed;
        let s = self;
        use std::sync::atomic::AtomicI32;
        let mut c = GasState::new(s.g);
        c.vol = s
            .vol
            .iter()
            .map(|a| AtomicI32::new(a.load(Relaxed)))
            .collect();
        c.drag = s
            .drag
            .iter()
            .map(|a| AtomicI32::new(a.load(Relaxed)))
            .collect();
        c.eps = s.eps.clone();
        c.eps_old = s.eps_old.clone();
        c.ux = s.ux.clone();
        c.uz = s.uz.clone();
        c.fx = s.fx.clone();
        c.fz = s.fz.clone();
        c.kx = s.kx.clone();
        c.kz = s.kz.clone();
        c.p = s.p.clone();
        c.rhs = s.rhs.clone();
        c.coef = s.coef.clone();
        c.cells = s.cells.clone();
        c.at_particles = s.at_particles.clone();
        c.residual = s.residual;
        c.flux_residual = s.flux_residual;
        c.sweeps = s.sweeps;
        c.started = s.started;
        c
    }

    /// Cell `c`'s deposited drag, [D, D·v_x, D·v_z] ([`crate::gas::cell_drag`]).
    pub fn cell_drag(&self, c: usize) -> [f32; 3] {
        drag_of(&self.g, &self.drag, c)
    }

    pub fn new(g: GasParams) -> GasState {
        let (c, fx, fz) = (g.n_cells(), g.n_xfaces(), g.n_zfaces());
        GasState {
            g,
            vol: (0..c).map(|_| AtomicI32::new(0)).collect(),
            drag: (0..DRAG_WORDS * c).map(|_| AtomicI32::new(0)).collect(),
            eps: vec![1.0; c],
            eps_old: vec![1.0; c],
            ux: vec![0.0; fx],
            uz: vec![0.0; fz],
            fx: vec![0.0; fx],
            fz: vec![0.0; fz],
            kx: vec![0.0; fx],
            kz: vec![0.0; fz],
            p: vec![0.0; c],
            rhs: vec![0.0; c],
            coef: vec![[0.0; 5]; c],
            at_particles: Vec::new(),
            cells: vec![
                GasCell {
                    eps: 1.0,
                    ..Default::default()
                };
                c
            ],
            residual: 0.0,
            flux_residual: 0.0,
            sweeps: 0,
            seconds: 0.0,
            started: false,
        }
    }
}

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

#[inline]
fn particle_volume(r: f32) -> f32 {
    4.0 / 3.0 * std::f32::consts::PI * r * r * r
}

/// Container-frame centre of a particle.
#[inline]
fn centre(q: &Particle, frame: &Frame) -> [f32; 2] {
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
fn add(a: &AtomicI32, x: i32) {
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
fn deposit(g: &GasParams, frame: &Frame, particles: &[Particle], mut add: impl FnMut(usize, i32)) {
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
fn predict_face(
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
fn coefficients(g: &GasParams, s: &GasState, i: usize, j: usize) -> [f32; 5] {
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
fn neighbours_sum(nx: usize, nz: usize, a: &[f32; 5], p: &[f32], i: usize, j: usize) -> f32 {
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
fn drag_of(g: &GasParams, drag: &[AtomicI32], c: usize) -> [f32; 3] {
    cell_drag(
        g,
        &ints::<DRAG_WORDS>(&drag[DRAG_WORDS * c..DRAG_WORDS * (c + 1)]),
    )
}

/// The values of a run of atomics.
#[inline]
fn ints<const N: usize>(a: &[AtomicI32]) -> [i32; N] {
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

/// The gas fields at a particle: (u, ∇p), bilinear from the cell centres.
#[inline]
fn at_particle(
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
    super::for_each_mut(out, |i, o| {
        let (u, gp) = at_particle(g, frame, &particles[i], cells);
        *o = [u[0], u[1], gp[0], gp[1], o[4]];
    });
}

/// gas_force (every step): adds F = β/(1−ε) V (u − v) − V∇p to the contact force, with the
/// particle's current velocity and what it read of the gas at the last update.
pub fn gas_force(frame: &Frame, particles: &[Particle], at: &[[f32; 5]], forces: &mut [Force]) {
    super::for_each_mut(forces, |i, f| {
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
    pass: crate::passes::Pass,
    s: &mut GasState,
    frame: &Frame,
    particles: &[Particle],
) {
    use crate::passes::Pass;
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
        Pass::GasDrag => gas_drag(&g, frame, particles, &s.cells, &mut s.at_particles),
        _ => grid_pass(pass, s, frame),
    }
}

/// One whole gas update of a gas state for `particles`: every pass the plan gates by the gas
/// update, in order, with `max_sweeps` and `tolerance` for the sweeps (the state's own are
/// `gas.sweeps` and `gas.tolerance`).
pub fn gas_update(
    s: &mut GasState,
    frame: &Frame,
    particles: &[Particle],
    max_sweeps: u32,
    tolerance: f32,
) {
    let start = std::time::Instant::now();
    let own = (s.g.max_sweeps, s.g.tolerance);
    (s.g.max_sweeps, s.g.tolerance) = (max_sweeps, tolerance);
    for pass in crate::passes::gated(crate::passes::Gate::GasUpdate) {
        update_pass(pass, s, frame, particles);
    }
    (s.g.max_sweeps, s.g.tolerance) = own;
    s.seconds += start.elapsed().as_secs_f64();
}

/// One pass of the grid part of an update, on the whole grid (one workgroup on the GPU):
/// predict, coefficients and rhs, the sweeps ([`gas_solve`] until the residual is below
/// `gas.tolerance`, checked every 8 sweeps, or `gas.sweeps`; the first update starts from
/// rest and may take ten times the sweeps), correct (and the update's continuity residual),
/// cells.
pub fn grid_pass(pass: crate::passes::Pass, s: &mut GasState, frame: &Frame) {
    use crate::passes::Pass;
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
pub fn drag_on_particles(frame: &Frame, particles: &[Particle], at: &[[f32; 5]]) -> [f64; 2] {
    let mut f = [0.0f64; 2];
    for (q, a) in particles.iter().zip(at) {
        let v = particle_volume(q.radius) as f64 * a[4] as f64;
        f[0] += v * (a[0] as f64 - q.vel[0] as f64);
        f[1] += v * (a[1] as f64 - (q.vel[1] - frame.base_vz) as f64);
    }
    f
}
