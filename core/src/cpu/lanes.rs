//! The step's arithmetic in SIMD lanes: the pair kernel's overlap screen for [`Lanes::N`]
//! pairs at a time, and the tail's walls' bounding-box screen, gas force, integration and
//! largest displacement for [`Lanes::N`] particles at a time, out of the structure of arrays
//! ([`super::soa`]).
//!
//! Each kernel is written once, generic over [`Lanes`], and performs in every lane exactly the
//! operations of the scalar code in the same order (`pp_contact`'s overlap test,
//! `integrate_one`, `gas_force_one`, the walls' screen in `for_each_wall_contact`): IEEE
//! addition, subtraction, multiplication, division and comparison are the same in a lane as in
//! a scalar register, and no operation is fused or reassociated, so a lane gives the scalar
//! code's bits. `f32` is the one-lane instance (a block's ragged end, and every block where
//! the lanes are off); `Avx` is eight lanes of AVX, chosen at run time ([`have_avx`]).
//! `tests/pairs.rs` holds the lanes to the scalar passes bit for bit, and `tests/cli.rs` a run
//! with the lanes off (`VIBROBED_SCALAR=1`) to one with them.

use super::soa::{Particles, Word};
use crate::common::layout::{BaseFrame, Force, Params};

/// A register of f32 lanes.
pub trait Lanes: Copy {
    /// Lanes in the register.
    const N: usize;
    /// # Safety
    /// `p` points at `N` readable f32.
    unsafe fn load(p: *const f32) -> Self;
    /// # Safety
    /// `p` points at `N` writable f32.
    unsafe fn store(self, p: *mut f32);
    fn splat(x: f32) -> Self;
    fn add(self, o: Self) -> Self;
    fn sub(self, o: Self) -> Self;
    fn mul(self, o: Self) -> Self;
    fn div(self, o: Self) -> Self;
    /// Bit k set where lane k of `self` < lane k of `o` (false for a NaN, as `<`).
    fn lt(self, o: Self) -> u32;
    /// Bit k set where lane k of `self` is not ≥ lane k of `o` (true for a NaN, as `!(a >= b)`).
    fn not_ge(self, o: Self) -> u32;
    /// Bit k set where lane k of `self` ≠ lane k of `o` (true for a NaN, as `!=`).
    fn ne(self, o: Self) -> u32;
}

impl Lanes for f32 {
    const N: usize = 1;
    #[inline(always)]
    unsafe fn load(p: *const f32) -> f32 {
        *p
    }
    #[inline(always)]
    unsafe fn store(self, p: *mut f32) {
        *p = self
    }
    #[inline(always)]
    fn splat(x: f32) -> f32 {
        x
    }
    #[inline(always)]
    fn add(self, o: f32) -> f32 {
        self + o
    }
    #[inline(always)]
    fn sub(self, o: f32) -> f32 {
        self - o
    }
    #[inline(always)]
    fn mul(self, o: f32) -> f32 {
        self * o
    }
    #[inline(always)]
    fn div(self, o: f32) -> f32 {
        self / o
    }
    #[inline(always)]
    fn lt(self, o: f32) -> u32 {
        (self < o) as u32
    }
    #[inline(always)]
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // the scalar test's own words, NaN and all
    fn not_ge(self, o: f32) -> u32 {
        !(self >= o) as u32
    }
    #[inline(always)]
    fn ne(self, o: f32) -> u32 {
        (self != o) as u32
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use avx::Avx;

#[cfg(target_arch = "x86_64")]
mod avx {
    use super::Lanes;
    use std::arch::x86_64::*;

    /// Eight lanes of AVX. Its methods are only called from code compiled with AVX enabled
    /// (`#[target_feature(enable = "avx")]`) on a CPU that has it (checked at run time).
    #[derive(Clone, Copy)]
    pub struct Avx(__m256);

    // SAFETY (every method): reached only from a function compiled for AVX, called where
    // `is_x86_feature_detected!("avx")` held
    impl Lanes for Avx {
        const N: usize = 8;
        #[inline(always)]
        unsafe fn load(p: *const f32) -> Avx {
            Avx(_mm256_loadu_ps(p))
        }
        #[inline(always)]
        unsafe fn store(self, p: *mut f32) {
            _mm256_storeu_ps(p, self.0)
        }
        #[inline(always)]
        fn splat(x: f32) -> Avx {
            unsafe { Avx(_mm256_set1_ps(x)) }
        }
        #[inline(always)]
        fn add(self, o: Avx) -> Avx {
            unsafe { Avx(_mm256_add_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn sub(self, o: Avx) -> Avx {
            unsafe { Avx(_mm256_sub_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn mul(self, o: Avx) -> Avx {
            unsafe { Avx(_mm256_mul_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn div(self, o: Avx) -> Avx {
            unsafe { Avx(_mm256_div_ps(self.0, o.0)) }
        }
        #[inline(always)]
        fn lt(self, o: Avx) -> u32 {
            unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(self.0, o.0)) as u32 }
        }
        #[inline(always)]
        fn not_ge(self, o: Avx) -> u32 {
            unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_NGE_UQ>(self.0, o.0)) as u32 }
        }
        #[inline(always)]
        fn ne(self, o: Avx) -> u32 {
            unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_NEQ_UQ>(self.0, o.0)) as u32 }
        }
    }
}

/// Whether the eight-lane kernels run: the CPU has AVX and the environment does not set
/// `VIBROBED_SCALAR` (which keeps every kernel to one lane, to compare or to time them). Read
/// once a process.
#[inline]
pub fn have_avx() -> bool {
    static AVX: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *AVX.get_or_init(|| {
        let scalar = std::env::var_os("VIBROBED_SCALAR").is_some_and(|v| !v.is_empty());
        #[cfg(target_arch = "x86_64")]
        {
            !scalar && std::arch::is_x86_feature_detected!("avx")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = scalar;
            false
        }
    })
}

/// Most particles a block holds ([`Avx`]'s lanes).
pub const BLOCK: usize = 8;

/// One block's words, where a kernel reads and writes them: pointers to the block's first
/// particle in each array of the structure of arrays (particles) or of the block's own.
#[derive(Clone, Copy)]
pub struct Block {
    pub x: *mut f32,
    pub z: *mut f32,
    pub vx: *mut f32,
    pub vz: *mut f32,
    pub angle: *mut f32,
    pub omega: *mut f32,
    pub radius: *const f32,
    pub x_lo: *mut f32,
    pub z_lo: *mut f32,
}

/// What a block's particles need besides their words, gathered lane by lane (the block's own
/// arrays, [`BLOCK`] long).
#[derive(Clone, Copy, Default)]
pub struct Gathered {
    /// The contacts' force (fx, fz) and torque, and the base's force, N and N·m.
    pub fx: [f32; BLOCK],
    pub fz: [f32; BLOCK],
    pub torque: [f32; BLOCK],
    pub base_fz: [f32; BLOCK],
    /// The species' mass and moment of inertia, kg and kg·m².
    pub mass: [f32; BLOCK],
    pub inertia: [f32; BLOCK],
    /// Where the lists were built, m.
    pub built_x: [f32; BLOCK],
    pub built_z: [f32; BLOCK],
    /// What each read of the gas ([`crate::cpu::gas::gas_drag`]'s five words), word by word.
    pub gas: [[f32; BLOCK]; 5],
}

/// The walls' bounding-box screen (`for_each_wall_contact`'s) of the `V::N` particles of
/// block `b` from lane `at`: bit w of lane k's word set where the box of wall w (< 32), grown
/// by the radius, holds the particle's centre in the container frame.
///
/// # Safety
/// `b`'s pointers hold `at + V::N` particles.
#[inline(always)]
pub unsafe fn near_walls<V: Lanes>(
    frame: &BaseFrame,
    boxes: &[[f32; 4]],
    b: &Block,
    at: usize,
    near: &mut [u32; BLOCK],
) {
    let x = V::load(b.x.add(at)).add(V::load(b.x_lo.add(at)));
    let z = V::load(b.z.add(at))
        .sub(V::splat(frame.base_z))
        .add(V::load(b.z_lo.add(at)).sub(V::splat(frame.base_z_lo)));
    let r = V::load(b.radius.add(at));
    for (w, bx) in boxes.iter().take(32).enumerate() {
        let out = x.add(r).lt(V::splat(bx[0]))
            | V::splat(bx[1]).lt(x.sub(r))
            | z.add(r).lt(V::splat(bx[2]))
            | V::splat(bx[3]).lt(z.sub(r));
        for (k, n) in near[at..at + V::N].iter_mut().enumerate() {
            *n |= (!out >> k & 1) << w;
        }
    }
}

/// The gas force (`gas_force_one`'s), the forces' store and the integration
/// (`integrate_one`'s) of the `V::N` particles of block `b` from lane `at`; returns their
/// squared displacements since the lists were built, and writes their forces to `forces`
/// (the block's, from its first particle).
///
/// # Safety
/// `b`'s pointers hold `at + V::N` particles, `forces` at least as many.
#[inline(always)]
pub unsafe fn finish<V: Lanes>(
    p: &Params,
    frame: &BaseFrame,
    b: &Block,
    g: &mut Gathered,
    gas: bool,
    at: usize,
    forces: &mut [Force],
) -> V {
    let ld = |a: &[f32; BLOCK]| V::load(a.as_ptr().add(at));
    let (vx, vz) = (V::load(b.vx.add(at)), V::load(b.vz.add(at)));
    let (mut fx, mut fz) = (ld(&g.fx), ld(&g.fz));
    if gas {
        let [u, w, gx, gz, beta] = &g.gas;
        let r = V::load(b.radius.add(at));
        let v = V::splat(4.0 / 3.0 * std::f32::consts::PI)
            .mul(r)
            .mul(r)
            .mul(r);
        let slip = [ld(u).sub(vx), ld(w).sub(vz.sub(V::splat(frame.base_vz)))];
        let beta = ld(beta);
        fx = fx.add(beta.mul(v).mul(slip[0]).sub(v.mul(ld(gx))));
        fz = fz.add(beta.mul(v).mul(slip[1]).sub(v.mul(ld(gz))));
    }
    fx.store(g.fx.as_mut_ptr().add(at));
    fz.store(g.fz.as_mut_ptr().add(at));
    for (k, f) in forces[at..at + V::N].iter_mut().enumerate() {
        let l = at + k;
        *f = Force {
            force: [g.fx[l], g.fz[l]],
            torque: g.torque[l],
            base_fz: g.base_fz[l],
        };
    }
    let dt = V::splat(p.delta_t);
    let mass = ld(&g.mass);
    let a = [fx.div(mass), fz.div(mass).sub(V::splat(p.gravity))];
    let alpha = ld(&g.torque).div(ld(&g.inertia));
    let omega = V::load(b.omega.add(at));
    let (v, omega_drift) = if p.integrator == 0 {
        let v = [vx.add(a[0].mul(dt)), vz.add(a[1].mul(dt))];
        let omega = omega.add(alpha.mul(dt));
        v[0].store(b.vx.add(at));
        v[1].store(b.vz.add(at));
        omega.store(b.omega.add(at));
        (v, omega)
    } else {
        vx.add(a[0].mul(dt)).store(b.vx.add(at));
        vz.add(a[1].mul(dt)).store(b.vz.add(at));
        omega.add(alpha.mul(dt)).store(b.omega.add(at));
        ([vx, vz], omega)
    };
    // the drift, keeping pos + pos_lo exact (two_sum's operations)
    let mut moved = V::splat(0.0);
    for (k, (hi, lo, built)) in [(b.x, b.x_lo, &g.built_x), (b.z, b.z_lo, &g.built_z)]
        .into_iter()
        .enumerate()
    {
        let a = V::load(hi.add(at));
        let bv = v[k].mul(dt).add(V::load(lo.add(at)));
        let s = a.add(bv);
        let bb = s.sub(a);
        let e = a.sub(s.sub(bb)).add(bv.sub(bb));
        s.store(hi.add(at));
        e.store(lo.add(at));
        let d = s.sub(ld(built));
        moved = if k == 0 {
            d.mul(d)
        } else {
            moved.add(d.mul(d))
        };
    }
    let angle = V::load(b.angle.add(at));
    angle.add(omega_drift.mul(dt)).store(b.angle.add(at));
    moved
}

/// The pair kernel's overlap screen (`pp_contact`'s first test) of the `V::N` pairs `ij`:
/// bit k set where pair k goes on to the contact law, that is where neither
/// dist² ≥ (R_i + R_j)² nor dist² = 0 (a NaN goes on, as in the scalar test).
///
/// # Safety
/// `ij` holds `V::N` pairs.
#[inline(always)]
pub unsafe fn overlapping<V: Lanes>(particles: &Particles, ij: &[[u32; 2]]) -> u32 {
    debug_assert_eq!(ij.len(), V::N);
    let words = [Word::X, Word::XLo, Word::Z, Word::ZLo, Word::Radius].map(|w| particles.word(w));
    // [word][side][lane]
    let mut g = [[[0.0f32; BLOCK]; 2]; 5];
    for (l, &[i, j]) in ij.iter().enumerate() {
        for (w, word) in words.iter().enumerate() {
            (g[w][0][l], g[w][1][l]) = (word[i as usize], word[j as usize]);
        }
    }
    let ld = |w: usize, side: usize| V::load(g[w][side].as_ptr());
    let dx = ld(0, 0).sub(ld(0, 1)).add(ld(1, 0).sub(ld(1, 1)));
    let dz = ld(2, 0).sub(ld(2, 1)).add(ld(3, 0).sub(ld(3, 1)));
    let dist2 = dx.mul(dx).add(dz.mul(dz));
    let r_sum = ld(4, 0).add(ld(4, 1));
    dist2.not_ge(r_sum.mul(r_sum)) & dist2.ne(V::splat(0.0))
}
