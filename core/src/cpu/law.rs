//! The contact law (SPEC §2) and what both contact loops share: the per-side pass
//! (contacts.rs, the shader's shape) and the pair kernel (pairs.rs) call the law, walk the
//! walls, search the history and sum a particle's contacts with [`Gathered`] from here, so the
//! two give the same bits.
//!
//! Conventions (x–z plane, rotation about y): for a contact with unit normal n pointing from
//! the partner to this particle, the tangent is t = (n_z, −n_x); a particle spinning at ω
//! moves its contact point by −Rω along t. The normal force may turn attractive at the end
//! of a damped contact (no clipping): that keeps the restitution at the analytic
//! e = exp(−πγ/√(1−γ²)); clipping would raise it (0.5 → 0.55).

use super::shared::Shared;
use super::workers::Workers;
use crate::common::layout::{
    BaseFrame, Force, Law, Params, Particle, Slot, Wall, EMPTY, MAX_SLOTS, MAX_SPECIES, WALL_ID,
};
use std::sync::atomic::{AtomicU32, Ordering};

/// The contact pass is the heavy one: the serial path splits it over threads from this many
/// particles on (the CPU team, from `team::TEAM_THRESHOLD`, splits every pass).
pub const CONTACTS_PAR_THRESHOLD: usize = 2048;

/// The result of one contact seen from one side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactForce {
    /// Normal force along n, N (positive pushes this particle away from the partner).
    pub f_n: f32,
    /// Tangential force along t, N.
    pub f_t: f32,
    /// Rolling-resistance torque, N·m.
    pub torque_roll: f32,
    /// The tangential spring after this step, m.
    pub delta_t: f32,
}

/// What the contact law needs of one contact, seen from this particle.
pub struct ContactGeometry {
    /// Overlap δ_N, m (> 0).
    pub delta_n: f32,
    /// Unit normal from the partner to this particle.
    pub n: [f32; 2],
    /// Relative velocity of the centres, v_i − v_j, m/s.
    pub v_rel: [f32; 2],
    /// R_i ω_i + R_j ω_j, m/s.
    pub spin: f32,
    /// ω_i − ω_j, rad/s (rolling).
    pub omega_rel: f32,
    /// R_i R_j/(R_i + R_j) (R_i for a wall), m.
    pub r_eff: f32,
    /// I_i I_j/(I_i + I_j) (I_i for a wall), kg·m².
    pub i_eff: f32,
}

/// The linear spring–dashpot law with tangential history and gross sliding.
#[inline]
pub fn contact_law(
    law: &Law,
    c_n: f32,
    c_t: f32,
    g: &ContactGeometry,
    delta_t_old: f32,
    dt: f32,
) -> ContactForce {
    let [nx, nz] = g.n;
    // normal component
    let v_n = g.v_rel[0] * nx + g.v_rel[1] * nz;
    let f_ne = law.k_n * g.delta_n;
    let f_n = f_ne - c_n * v_n - law.cohesion;
    // tangential spring, integrated over the contact's life
    let v_t = g.v_rel[0] * nz - g.v_rel[1] * nx - g.spin;
    let spring = delta_t_old + v_t * dt;
    let delta_t_max = law.delta_r * g.delta_n;
    // gross sliding: the spring stops growing, friction μF_NE opposes the slip (the
    // stopped spring has the slip's sign). Both outcomes computed and one kept by a mask:
    // whether a contact slides is a coin toss to the branch predictor
    let slides = spring.abs() > delta_t_max;
    let delta_t = select(slides, delta_t_max.copysign(spring), spring);
    let f_t = select(
        slides,
        -(law.mu * f_ne).copysign(spring),
        -law.k_t * spring - c_t * v_t,
    );
    // rolling resistance, never reversing the relative rolling within one step
    let torque_roll = if law.mu_roll > 0.0 && g.omega_rel != 0.0 {
        // the division on every contact, no branch on which is smaller: one is unpredictable
        let m = (law.mu_roll * g.r_eff * f_ne).min(g.i_eff * g.omega_rel.abs() / dt);
        -m.copysign(g.omega_rel)
    } else {
        0.0
    };
    ContactForce {
        f_n,
        f_t,
        torque_roll,
        delta_t,
    }
}

/// `if c { a } else { b }` by a mask of bits, without a branch.
#[inline(always)]
pub fn select(c: bool, a: f32, b: f32) -> f32 {
    let m = (c as u32).wrapping_neg();
    f32::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
}

/// Closest point to `p` on the segment a–b.
#[inline]
pub fn closest_on_segment(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> [f32; 2] {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let s = if len2 > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    [a[0] + s * ab[0], a[1] + s * ab[1]]
}

/// The previous step's tangential spring with `partner`, or 0 for a new contact.
#[inline]
pub fn history(slots: &[Slot], partner: u32) -> f32 {
    for s in slots {
        if s.partner == partner {
            return s.delta_t;
        }
        if s.partner == EMPTY {
            break;
        }
    }
    0.0
}

/// The contact of particle `me` with particle `other` seen from `me`, when they overlap: the
/// unit normal from `other` to `me` and the law's result. `effective(r_sum)` gives
/// (R_i R_j/(R_i + R_j), I_i I_j/(I_i + I_j)), computed or looked up, and `old` the previous
/// step's tangential spring; both are asked only of a contact. Every operation is symmetric in the two
/// particles or exactly negated (a − b = −(b − a) in IEEE arithmetic), so the result seen
/// from `other` is the same force negated, bit for bit (the pair kernel relies on it).
#[inline(always)]
pub fn pp_contact(
    p: &Params,
    me: &Particle,
    other: &Particle,
    effective: impl FnOnce(f32) -> (f32, f32),
    old: impl FnOnce() -> f32,
) -> Option<([f32; 2], ContactForce)> {
    // the high parts of nearby centres subtract exactly; the low parts refine
    let d = [
        (me.pos[0] - other.pos[0]) + (me.pos_lo[0] - other.pos_lo[0]),
        (me.pos[1] - other.pos[1]) + (me.pos_lo[1] - other.pos_lo[1]),
    ];
    let dist2 = d[0] * d[0] + d[1] * d[1];
    let r_sum = me.radius + other.radius;
    if dist2 >= r_sum * r_sum || dist2 == 0.0 {
        return None;
    }
    let dist = dist2.sqrt();
    let inv = 1.0 / dist;
    let n = [d[0] * inv, d[1] * inv];
    let (sp, so) = (me.species as usize, other.species as usize);
    let (r_eff, i_eff) = effective(r_sum);
    let g = ContactGeometry {
        delta_n: r_sum - dist,
        n,
        v_rel: [me.vel[0] - other.vel[0], me.vel[1] - other.vel[1]],
        spin: me.radius * me.omega + other.radius * other.omega,
        omega_rel: me.omega - other.omega,
        r_eff,
        i_eff,
    };
    let pair = sp * MAX_SPECIES + so;
    let c = contact_law(
        &p.particle,
        p.c_n_pp[pair],
        p.c_t_pp[pair],
        &g,
        old(),
        p.delta_t,
    );
    Some((n, c))
}

/// What the contact pass reads: the bed's constants, this step's frame, the walls, the
/// particles, their neighbour lists and the previous step's history slots.
#[derive(Clone, Copy)]
pub struct ContactInputs<'a> {
    pub p: &'a Params,
    pub frame: &'a BaseFrame,
    pub walls: &'a [Wall],
    /// The walls' bounding boxes, m: [`wall_boxes`] of `walls`.
    pub wall_boxes: &'a WallBoxes,
    pub particles: &'a [Particle],
    pub neighbours: &'a [u32],
    pub neighbour_count: &'a [u32],
    pub slots_in: &'a [Slot],
}

/// The walls' bounding boxes and a rectangle inside them all, in container coordinates, m.
#[derive(Clone, Debug, Default)]
pub struct WallBoxes {
    /// Each wall's bounding box (x_min, x_max, z_min, z_max).
    pub boxes: Vec<[f32; 4]>,
    /// (x_lo, x_hi, z_lo, z_hi): a particle of radius r at (x, z) with x − r > x_lo,
    /// x + r < x_hi, z − r > z_lo and z + r < z_hi lies outside every box grown by r, so
    /// that one test stands for every wall's ([`interior`]).
    pub interior: [f32; 4],
}

impl WallBoxes {
    /// Whether a particle of radius `r` at `pc` (container frame) lies inside
    /// [`WallBoxes::interior`]: then [`box_rejects`] holds for every box.
    #[inline(always)]
    pub fn clear_of_all(&self, pc: [f32; 2], r: f32) -> bool {
        let [x_lo, x_hi, z_lo, z_hi] = self.interior;
        (pc[0] - r > x_lo) & (pc[0] + r < x_hi) & (pc[1] - r > z_lo) & (pc[1] + r < z_hi)
    }
}

/// Whether a wall's bounding box `b`, grown by the radius `r`, misses a particle at `pc`.
#[inline(always)]
pub fn box_rejects(b: &[f32; 4], pc: [f32; 2], r: f32) -> bool {
    pc[0] + r < b[0] || pc[0] - r > b[1] || pc[1] + r < b[2] || pc[1] - r > b[3]
}

/// Each wall's bounding box (x_min, x_max, z_min, z_max) in container coordinates, m, and
/// the rectangle inside them ([`interior`]).
pub fn wall_boxes(walls: &[Wall]) -> WallBoxes {
    let boxes: Vec<[f32; 4]> = walls
        .iter()
        .map(|w| {
            [
                w.a[0].min(w.b[0]),
                w.a[0].max(w.b[0]),
                w.a[1].min(w.b[1]),
                w.a[1].max(w.b[1]),
            ]
        })
        .collect();
    let interior = interior(&boxes);
    WallBoxes { boxes, interior }
}

/// The rectangle (x_lo, x_hi, z_lo, z_hi) a particle inside which every box rejects. Each
/// box's test rejects a particle of radius r at (x, z) when x + r < x_min, x − r > x_max,
/// z + r < z_min or z − r > z_max; each box is given the one of its four sides that faces
/// the centre of all the boxes most (a side wall its inner x, the floor its top z), and the
/// rectangle's edges are the tightest of those sides. The same f32 sums compared with a
/// bound past each box's side decide as the box's own test: inside the rectangle, every
/// box's chosen comparison holds, so every box rejects (an empty rectangle, when the boxes
/// leave none, is never entered, and NaN positions fail it).
pub fn interior(boxes: &[[f32; 4]]) -> [f32; 4] {
    let mut out = [
        f32::NEG_INFINITY,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::INFINITY,
    ];
    let span = |k: usize| {
        let lo = boxes.iter().map(|b| b[2 * k]).fold(f32::INFINITY, f32::min);
        let hi = boxes
            .iter()
            .map(|b| b[2 * k + 1])
            .fold(f32::NEG_INFINITY, f32::max);
        0.5 * (lo + hi)
    };
    let c = [span(0), span(1)];
    for b in boxes {
        // how far each side lies past the centre: left of it, right, below, above
        let past = [c[0] - b[1], b[0] - c[0], c[1] - b[3], b[2] - c[1]];
        let mut side = 0;
        for k in 1..4 {
            if past[k] > past[side] {
                side = k;
            }
        }
        match side {
            0 => out[0] = out[0].max(b[1]),
            1 => out[1] = out[1].min(b[0]),
            2 => out[2] = out[2].max(b[3]),
            _ => out[3] = out[3].min(b[2]),
        }
    }
    out
}

/// Calls `visit(WALL_ID + w, n, force)` for every wall `w` particle `me` touches, in order,
/// with the tangential springs from its previous step's slots `old`.
#[inline(always)]
pub fn for_each_wall_contact(
    p: &Params,
    frame: &BaseFrame,
    walls: &[Wall],
    boxes: &WallBoxes,
    me: &Particle,
    old: &[Slot],
    mut visit: impl FnMut(u32, [f32; 2], &ContactForce),
) {
    // particle–wall, in the container frame
    let pc = [
        me.pos[0] + me.pos_lo[0],
        (me.pos[1] - frame.base_z) + (me.pos_lo[1] - frame.base_z_lo),
    ];
    let r = me.radius;
    // one test for the particles away from every wall, the same decision as every box's
    if boxes.clear_of_all(pc, r) {
        return;
    }
    let mi = p.species[me.species as usize];
    let sp = me.species as usize;
    let dt = p.delta_t;
    for (w, (wall, b)) in walls.iter().zip(&boxes.boxes).enumerate() {
        // the segment's bounding box, grown by the radius, rejects most walls cheaply
        if box_rejects(b, pc, r) {
            continue;
        }
        let q = closest_on_segment(pc, wall.a, wall.b);
        let d = [pc[0] - q[0], pc[1] - q[1]];
        let dist2 = d[0] * d[0] + d[1] * d[1];
        if dist2 >= r * r || dist2 == 0.0 {
            continue;
        }
        let dist = dist2.sqrt();
        let n = [d[0] / dist, d[1] / dist];
        let g = ContactGeometry {
            delta_n: r - dist,
            n,
            v_rel: [me.vel[0], me.vel[1] - frame.base_vz],
            spin: me.radius * me.omega,
            omega_rel: me.omega,
            r_eff: me.radius,
            i_eff: mi.inertia,
        };
        let id = WALL_ID + w as u32;
        let c = contact_law(
            &p.wall,
            p.c_n_pw[sp],
            p.c_t_pw[sp],
            &g,
            history(old, id),
            dt,
        );
        visit(id, n, &c);
    }
}

/// Raises the slot-overflow flags when particle `i` needed more than [`MAX_SLOTS`] slots.
#[inline]
pub fn raise_overflow(overflow: &[AtomicU32; 2], needed: u32, i: usize) {
    if needed as usize > MAX_SLOTS {
        overflow[0].fetch_max(needed, Ordering::Relaxed);
        overflow[1].fetch_max(i as u32 + 1, Ordering::Relaxed);
    }
}

/// Gathers every particle's force and slots with `one(i, slots)` (which returns the force and
/// the contacts it needed), raising the overflow flags; in parallel from
/// [`CONTACTS_PAR_THRESHOLD`] particles on.
pub fn gather_all(
    w: &dyn Workers,
    slots_out: &mut [Slot],
    forces: &mut [Force],
    overflow: &[AtomicU32; 2],
    one: impl Fn(usize, &mut [Slot]) -> (Force, u32) + Sync,
) {
    /// Particles per run when the pass is split over threads.
    const RUN: usize = 64;
    if forces.len() < CONTACTS_PAR_THRESHOLD {
        gather_range(0, forces, slots_out, overflow, &one);
    } else {
        let n = forces.len();
        let (forces, slots_out) = (Shared::new(forces), Shared::new(slots_out));
        w.each(n.div_ceil(RUN), &|r| {
            let run = r * RUN..((r + 1) * RUN).min(n);
            let slots = run.start * MAX_SLOTS..run.end * MAX_SLOTS;
            // SAFETY: the runs, and so their slots, are disjoint
            let (f, out) = unsafe { (forces.part(run), slots_out.part(slots)) };
            gather_range(r * RUN, f, out, overflow, &one)
        });
    }
}

/// The gathers' kernel over particles `first..first + forces.len()` (`slots_out` theirs):
/// each one's force and slots from `one(i, slots)`, raising the overflow flags.
#[inline]
pub fn gather_range(
    first: usize,
    forces: &mut [Force],
    slots_out: &mut [Slot],
    overflow: &[AtomicU32; 2],
    one: impl Fn(usize, &mut [Slot]) -> (Force, u32),
) {
    for (k, (f, out)) in forces
        .iter_mut()
        .zip(slots_out.chunks_mut(MAX_SLOTS))
        .enumerate()
    {
        let i = first + k;
        let (force, n) = one(i, out);
        *f = force;
        raise_overflow(overflow, n, i);
    }
}

/// One particle's sums over its contacts, in order, and its slots.
pub struct Gathered<'a> {
    radius: f32,
    force: Force,
    n: usize,
    out: &'a mut [Slot],
}

impl<'a> Gathered<'a> {
    pub fn new(radius: f32, out: &'a mut [Slot]) -> Gathered<'a> {
        Gathered {
            radius,
            force: Force::default(),
            n: 0,
            out,
        }
    }

    /// A contact with `partner`: force `f` (f_N n + f_T t), rolling torque `roll`,
    /// tangential force `f_t` and spring `delta_t`.
    #[inline(always)]
    pub fn add(&mut self, partner: u32, f: [f32; 2], roll: f32, f_t: f32, delta_t: f32) {
        self.force.force[0] += f[0];
        self.force.force[1] += f[1];
        self.force.torque += -self.radius * f_t + roll;
        if self.n < MAX_SLOTS {
            self.out[self.n] = Slot { partner, delta_t };
        }
        self.n += 1;
    }

    /// A contact with `partner` along the unit normal `n` (from it to this particle).
    #[inline(always)]
    pub fn contact(&mut self, partner: u32, n: [f32; 2], c: &ContactForce) {
        let t = [n[1], -n[0]];
        let f = [c.f_n * n[0] + c.f_t * t[0], c.f_n * n[1] + c.f_t * t[1]];
        self.add(partner, f, c.torque_roll, c.f_t, c.delta_t);
        if partner == WALL_ID {
            self.force.base_fz += c.f_n * n[1] - c.f_t * n[0];
        }
    }

    /// The force and the number of contacts (which may exceed [`MAX_SLOTS`]: only the first
    /// `MAX_SLOTS` are kept); the slot list ends at the first empty slot.
    pub fn finish(self) -> (Force, u32) {
        if self.n < MAX_SLOTS {
            self.out[self.n] = Slot::default();
        }
        (self.force, self.n as u32)
    }
}
