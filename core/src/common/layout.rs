//! Data shared by the passes: plain `#[repr(C)]` records with explicit padding, laid out so
//! that the same bytes serve the CPU mirrors and the WGSL shaders.
//!
//! Keep in sync with `shaders/shared.wgsl`.

use bytemuck::{Pod, Zeroable};

/// History slots per particle (tangential springs keyed by the partner's stable id).
pub const MAX_SLOTS: usize = 12;
/// Neighbour-list entries per particle (partners within the contact distance plus the skin).
pub const MAX_NEIGHBOURS: usize = 24;
/// Species the per-pair tables hold.
pub const MAX_SPECIES: usize = 4;
/// Partner id of an unused slot.
pub const EMPTY: u32 = u32::MAX;
/// Partner ids at and above this are walls: `WALL_ID + wall index`.
pub const WALL_ID: u32 = 0xFFFF_0000;

/// One particle. Position and velocity are in the lab frame, x horizontal, z up, SI units.
///
/// The position is a pair of f32, `pos + pos_lo`: a step moves a particle by ~1e-10 m, below
/// half an f32 ulp of a coordinate of a few mm, so a plain f32 position would freeze while
/// its velocity did not (and the dashpots would push on a bed that cannot move). The integrate
/// pass adds each step's displacement exactly (two-sum) and the contact geometry uses both parts.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Particle {
    /// Centre (x, z), m.
    pub pos: [f32; 2],
    /// Velocity (vx, vz), m/s.
    pub vel: [f32; 2],
    /// Rotation angle about y, rad.
    pub angle: f32,
    /// Angular velocity about y, rad/s.
    pub omega: f32,
    /// Radius, m.
    pub radius: f32,
    /// Index into the species table.
    pub species: u32,
    /// Low part of the position, m: the true centre is `pos + pos_lo`.
    pub pos_lo: [f32; 2],
}

impl Particle {
    /// Centre (x, z) in f64, m.
    pub fn centre(&self) -> [f64; 2] {
        [
            self.pos[0] as f64 + self.pos_lo[0] as f64,
            self.pos[1] as f64 + self.pos_lo[1] as f64,
        ]
    }
}

/// a + b as an unevaluated pair (sum, error) with sum + error exactly a + b (Knuth's two-sum).
#[inline]
pub fn two_sum(a: f32, b: f32) -> (f32, f32) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// One tangential-history slot: the partner's id and the tangential spring displacement δ_T, m.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Slot {
    pub partner: u32,
    pub delta_t: f32,
}

impl Default for Slot {
    fn default() -> Self {
        Slot {
            partner: EMPTY,
            delta_t: 0.0,
        }
    }
}

/// What the contact pass gathers for one particle.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Force {
    /// Total contact force (fx, fz), N.
    pub force: [f32; 2],
    /// Torque about y, N·m.
    pub torque: f32,
    /// Vertical force the base wall (wall 0) exerts on this particle, N (a diagnostic).
    pub base_fz: f32,
}

/// A wall segment in container coordinates (it moves with the base), m.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Wall {
    pub a: [f32; 2],
    pub b: [f32; 2],
}

/// Contact-law constants for one kind of contact (particle–particle or particle–wall).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Law {
    /// K_N, N/m.
    pub k_n: f32,
    /// K_T, N/m.
    pub k_t: f32,
    /// Coulomb friction μ.
    pub mu: f32,
    /// δ_R of δ_Tmax = δ_R δ_N.
    pub delta_r: f32,
    /// Rolling friction μ_r.
    pub mu_roll: f32,
    /// Cohesive force F_c, N.
    pub cohesion: f32,
    pub _pad: [f32; 2],
}

/// Per-species constants.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct SpeciesConst {
    /// Mass, kg.
    pub mass: f32,
    /// Moment of inertia 2/5 m r², kg·m².
    pub inertia: f32,
    /// Radius, m.
    pub radius: f32,
    pub _pad: f32,
}

/// Everything the passes read that stays fixed during a run. Damping coefficients
/// C = 2γ√(m_ij K) are tabulated per species pair so no pass takes a square root for them.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Params {
    pub n_particles: u32,
    pub n_walls: u32,
    pub grid_nx: u32,
    pub grid_nz: u32,
    /// Cell width and height, m (each at least the largest diameter).
    pub cell: [f32; 2],
    /// Time step Δt, s.
    pub delta_t: f32,
    /// Gravitational acceleration g (acting along −z), m/s².
    pub gravity: f32,
    /// 0: symplectic Euler, 1: explicit Euler.
    pub integrator: u32,
    pub n_species: u32,
    /// Neighbour-list skin, m: pairs closer than R_i + R_j + skin are listed.
    pub skin: f32,
    /// 1.0, read at run time: shader compilers that treat float arithmetic as real
    /// arithmetic (Mesa's does) would otherwise simplify the exact two-sum to zero.
    pub one: f32,
    pub particle: Law,
    pub wall: Law,
    pub species: [SpeciesConst; MAX_SPECIES],
    /// C_N for particle pairs, indexed `a * MAX_SPECIES + b`, kg/s.
    pub c_n_pp: [f32; MAX_SPECIES * MAX_SPECIES],
    /// C_T for particle pairs, kg/s.
    pub c_t_pp: [f32; MAX_SPECIES * MAX_SPECIES],
    /// C_N for a particle of each species on a wall, kg/s.
    pub c_n_pw: [f32; MAX_SPECIES],
    /// C_T for a particle of each species on a wall, kg/s.
    pub c_t_pw: [f32; MAX_SPECIES],
    /// Beds advanced together in one set of dispatches (an ensemble; 1 for a single run).
    /// Replica r holds the ids `r * replica_particles ..`, its own block of
    /// `grid_nx * grid_nz` cells and its own frames. The CPU mirrors hold one bed.
    pub replicas: u32,
    /// Particles per replica.
    pub replica_particles: u32,
    pub _pad: [u32; 2],
}

/// The per-step state of the container that the host advances.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct BaseFrame {
    /// Base (and all walls) vertical displacement, m.
    pub base_z: f32,
    /// Base vertical velocity, m/s.
    pub base_vz: f32,
    /// Low part of the base displacement, m (`base_z + base_z_lo`).
    pub base_z_lo: f32,
    /// Base vertical acceleration, m/s² (the gas feels it in the container's frame).
    pub base_az: f32,
}

impl BaseFrame {
    /// The base's displacement in full, m: its high and low f32 parts recombined in f64.
    pub fn base_height(&self) -> f64 {
        self.base_z as f64 + self.base_z_lo as f64
    }
}

impl Params {
    pub fn n_cells(&self) -> usize {
        (self.grid_nx * self.grid_nz) as usize
    }
}

/// The GPU's own bookkeeping (shaders/shared.wgsl `Control`): which step of the batch this
/// is (its frames are `frames[step * replicas + r]`), whether some replica rebuilds its lists
/// this step, and the overflow flags (most needed, 1 + id of the highest offender). On the
/// device one [`ReplicaControl`] per replica follows it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Control {
    pub step: u32,
    pub stale: u32,
    pub _reserved: u32,
    pub list_needed: u32,
    pub list_particle: u32,
    pub slot_needed: u32,
    pub slot_particle: u32,
    /// Steps begun since the start, modulo gas.every at the start of each batch (the gas
    /// updates when (total − 1) % every == 0); the host counts in u64.
    pub total: u32,
}

/// One replica's rebuild record on the device (after [`Control`]): the largest squared
/// displacement since its last build (f32 bits) and whether it rebuilds this step.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct ReplicaControl {
    pub max_moved: u32,
    pub stale: u32,
}
