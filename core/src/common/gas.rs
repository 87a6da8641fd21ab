//! Interstitial air (SPEC §4, seed eqs 25–28): the constants of the gas grid, and the
//! interphase momentum coefficient β (Ergun below ε = 0.8, Wen–Yu above).
//!
//! The grid is fixed to the container, `nx × nz` cells of `h[0] × h[1]`, with pressure at cell
//! centres and the gas velocity on the faces (a staggered grid). Per unit volume the gas obeys
//! ρ_g ε ∂u/∂t = −ε∇p + β(v̄ − u) + ερ_g g_eff and ∂ε/∂t + ∇·(εu) = 0 (the convective term
//! ∇·(εuu) is dropped: beside the drag of a packed bed it is negligible at these speeds). Each
//! update predicts u with the drag implicit, solves ∇·(K∇p) = ∇·(εû) + ∂ε/∂t for p by SOR
//! sweeps (red-black, warm-started) with K = ε²/(ρ_gε/Δt_g + β), and corrects u.

use bytemuck::{Pod, Zeroable};

/// Fixed-point scale of deposited volume fractions (i32 atomics: exact, order-independent).
pub const VOLUME_SCALE: f32 = 536_870_912.0; // 2^29: a cell may hold up to 4
/// Fixed-point drag sums are carried in two i32 each, x·scale = hi·DRAG_SPLIT + lo with
/// 0 ≤ lo ≤ DRAG_SPLIT: each accumulator sums integers (exact, order-independent) and together
/// they hold 43 bits, so a term keeps its f32 precision over a wide range.
pub const DRAG_SPLIT: f32 = 4096.0;
/// i32 per gas cell in the drag accumulators: (hi, lo) of D, of D·v_x and of D·v_z.
pub const DRAG_WORDS: usize = 6;
/// Void fraction is kept in [EPS_MIN, 1].
pub const EPS_MIN: f32 = 0.2;
/// Over-relaxation factor of the pressure sweeps.
pub const OMEGA_SOR: f32 = 1.8;

/// Constants of the gas passes. Keep in sync with `shaders/gas_shared.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GasParams {
    pub nx: u32,
    pub nz: u32,
    /// 1 when the top is closed (no flow through it), 0 when open (p = 0 there).
    pub lid: u32,
    pub n_particles: u32,
    /// Cell size (x, z), m.
    pub h: [f32; 2],
    /// Slab thickness, m.
    pub slab: f32,
    /// Gas viscosity μ_g, Pa·s.
    pub viscosity: f32,
    /// Gas density ρ_g, kg/m³.
    pub density: f32,
    /// Exponent of ε in Wen–Yu.
    pub wen_yu_exponent: f32,
    /// Gas time step Δt_g = every × Δt, s.
    pub delta_t: f32,
    /// Superficial inflow through the base, m/s.
    pub inflow: f32,
    /// Fixed-point scale of the deposited drag coefficient D = Σ β/(1 − ε) V_i w / V_cell
    /// (and of D·v), (kg/(m³·s))⁻¹: 2^30 over β/(1 − ε) of a packed bed (ε = 0.4) of the
    /// smallest particles at rest.
    pub drag_scale: f32,
    /// Gravity, m/s².
    pub gravity: f32,
    pub omega_sor: f32,
    pub eps_min: f32,
    /// The gas advances every `every` DEM steps.
    pub every: u32,
    /// Most pressure sweeps per update.
    pub max_sweeps: u32,
    /// Continuity residual at which the sweeps stop, 1/s.
    pub tolerance: f32,
    /// Beds advanced together on the GPU (an ensemble), each with its own grid; 1 on the CPU.
    pub replicas: u32,
}

impl GasParams {
    pub fn n_cells(&self) -> usize {
        (self.nx * self.nz) as usize
    }
    /// The centre of cell `k` (column k mod nx, row k / nx from the base), m. In f64 it is
    /// exact: cast to f32 it is the f32 product (i + ½)·h.
    pub fn cell_centre(&self, k: usize) -> [f64; 2] {
        let nx = self.nx as usize;
        [
            ((k % nx) as f64 + 0.5) * self.h[0] as f64,
            ((k / nx) as f64 + 0.5) * self.h[1] as f64,
        ]
    }
    pub fn n_xfaces(&self) -> usize {
        ((self.nx + 1) * self.nz) as usize
    }
    pub fn n_zfaces(&self) -> usize {
        (self.nx * (self.nz + 1)) as usize
    }
}

/// What particles read of the gas, per cell centre.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GasCell {
    /// Gas velocity (container frame), m/s.
    pub u: [f32; 2],
    /// Pressure gradient, Pa/m.
    pub grad_p: [f32; 2],
    /// Void fraction.
    pub eps: f32,
    /// Pressure (gauge), Pa.
    pub p: f32,
    /// β/(1 − ε), kg/(m³·s): the drag coefficient per particle volume.
    pub beta_s: f32,
    pub _pad: f32,
}

/// The gas grid as an engine reads it back: its cells (row by row from the base) and the
/// continuity residual of the last update, 1/s.
#[derive(Clone, Debug, PartialEq)]
pub struct GasReading {
    pub cells: Vec<GasCell>,
    pub residual: f32,
}

impl GasReading {
    /// What the health checks and the series read of it: the cells and the residual.
    pub fn view(&self) -> (&[GasCell], f32) {
        (&self.cells, self.residual)
    }
}

/// β/(1−ε), kg/(m³·s), for void fraction `eps`, slip speed `w` (m/s) and diameter `d` (m):
/// Ergun below ε = 0.8, Wen–Yu (Schiller–Naumann C_D) above. Divided by the solid fraction so
/// that it stays finite as ε → 1.
pub fn beta_over_solid(eps: f32, w: f32, d: f32, g: &GasParams) -> f32 {
    let (mu, rho) = (g.viscosity, g.density);
    if eps < 0.8 {
        150.0 * (1.0 - eps) * mu / (eps * d * d) + 1.75 * rho * w / d
    } else {
        let re = eps * rho * w * d / mu;
        // C_D·w, finite as w → 0
        let cdw = if re < 1000.0 {
            24.0 * mu / (eps * rho * d) * (1.0 + 0.15 * re.powf(0.687))
        } else {
            0.44 * w
        };
        0.75 * cdw * eps * rho * eps.powf(g.wen_yu_exponent) / d
    }
}

/// Splits `x · scale` into (hi, lo) with x·scale ≈ hi·DRAG_SPLIT + lo, lo in [0, DRAG_SPLIT]
/// (the shaders' `split_fixed`): hi is exact in f32 and so is the remainder.
#[inline]
pub fn split_fixed(x: f32, scale: f32) -> (i32, i32) {
    let y = x * scale;
    let hi = (y / DRAG_SPLIT).floor();
    let lo = (y - hi * DRAG_SPLIT).round();
    (hi.clamp(-2.0e9, 2.0e9) as i32, lo as i32)
}

/// [`split_fixed`] of twelve values at once (a particle's drag shares): the his and the los,
/// the same bits as one by one. On x86-64 with AVX-512 in one 16-lane vector: the floor and
/// the round (half away from zero, as `f32::round`: the truncation of x + copysign(0.5⁻, x))
/// are the scalar ones lane by lane, the clamp and the conversion the same for every finite
/// value, and a NaN gives 0 as `as i32` does.
#[inline(always)]
pub fn split_fixed_12(x: &[f32; 12], scale: f32) -> ([i32; 12], [i32; 12]) {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx512f"))]
    {
        use std::arch::x86_64::*;
        let mut lanes = [0.0f32; 16];
        lanes[..12].copy_from_slice(x);
        let (mut hi_out, mut lo_out) = ([0i32; 16], [0i32; 16]);
        // SAFETY: AVX-512F is enabled at compile time; the pointers are to 16 lanes each
        unsafe {
            let y = _mm512_mul_ps(_mm512_loadu_ps(lanes.as_ptr()), _mm512_set1_ps(scale));
            // y / DRAG_SPLIT: a power of two, so the product by its inverse is the quotient
            let q = _mm512_mul_ps(y, _mm512_set1_ps(1.0 / DRAG_SPLIT));
            let hi = _mm512_roundscale_ps::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(q);
            let r = _mm512_sub_ps(y, _mm512_mul_ps(hi, _mm512_set1_ps(DRAG_SPLIT)));
            let sign = _mm512_and_si512(_mm512_castps_si512(r), _mm512_set1_epi32(i32::MIN));
            let half = _mm512_or_si512(sign, _mm512_set1_epi32(0.49999997f32.to_bits() as i32));
            let lo = _mm512_roundscale_ps::<{ _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC }>(
                _mm512_add_ps(r, _mm512_castsi512_ps(half)),
            );
            let clamped = _mm512_min_ps(
                _mm512_max_ps(hi, _mm512_set1_ps(-2.0e9)),
                _mm512_set1_ps(2.0e9),
            );
            let hi_ok = _mm512_cmp_ps_mask::<_CMP_ORD_Q>(hi, hi);
            let lo_ok = _mm512_cmp_ps_mask::<_CMP_ORD_Q>(lo, lo);
            _mm512_storeu_si512(
                hi_out.as_mut_ptr().cast(),
                _mm512_maskz_mov_epi32(hi_ok, _mm512_cvttps_epi32(clamped)),
            );
            _mm512_storeu_si512(
                lo_out.as_mut_ptr().cast(),
                _mm512_maskz_mov_epi32(lo_ok, _mm512_cvttps_epi32(lo)),
            );
        }
        let mut out = ([0i32; 12], [0i32; 12]);
        out.0.copy_from_slice(&hi_out[..12]);
        out.1.copy_from_slice(&lo_out[..12]);
        out
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx512f")))]
    {
        let mut out = ([0i32; 12], [0i32; 12]);
        for (m, &xm) in x.iter().enumerate() {
            (out.0[m], out.1[m]) = split_fixed(xm, scale);
        }
        out
    }
}

/// The value of a (hi, lo) pair of sums (the shaders' `join_fixed`).
#[inline]
pub fn join_fixed(hi: i32, lo: i32, scale: f32) -> f32 {
    (hi as f32 * DRAG_SPLIT + lo as f32) / scale
}

/// One cell's deposited drag from its accumulators: [D, D·v_x, D·v_z] with
/// D = Σ β_i/(1 − ε_i) V_i w_i / V_cell over the particles that deposit into it (kg/(m³·s)) and
/// v the particles' velocities in the container's frame (m/s).
#[inline]
pub fn cell_drag(g: &GasParams, acc: &[i32]) -> [f32; 3] {
    [
        join_fixed(acc[0], acc[1], g.drag_scale),
        join_fixed(acc[2], acc[3], g.drag_scale),
        join_fixed(acc[4], acc[5], g.drag_scale),
    ]
}

/// The Schiller–Naumann terminal velocity of a sphere (diameter d, density rho_s) in still
/// gas, m/s, by bisection on C_D(Re) ½ρw² πd²/4 = (ρ_s − ρ)g πd³/6.
pub fn terminal_velocity(d: f64, rho_s: f64, g: &GasParams) -> f64 {
    let (mu, rho) = (g.viscosity as f64, g.density as f64);
    let weight = (rho_s - rho) * g.gravity as f64 * std::f64::consts::PI * d.powi(3) / 6.0;
    let drag = |w: f64| {
        let re = rho * w * d / mu;
        let cd = if re < 1000.0 {
            24.0 / re * (1.0 + 0.15 * re.powf(0.687))
        } else {
            0.44
        };
        cd * 0.5 * rho * w * w * std::f64::consts::PI * d * d / 4.0
    };
    let (mut lo, mut hi) = (1e-9, 100.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if drag(mid) < weight {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}
