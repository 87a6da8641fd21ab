//! Contacts pass: for each particle, gather the forces and torques of its particle–particle
//! contacts (over its neighbour list) and particle–wall contacts (SPEC §2), carrying each
//! contact's tangential spring from the previous step's history slots. Mirror of
//! `shaders/contacts.wgsl`; the law and its conventions are in law.rs.

use super::law::{
    for_each_wall_contact, gather_all, history, pp_contact, ContactForce, ContactInputs, Gathered,
};
use super::workers::Workers;
use crate::common::layout::{Force, Slot, MAX_NEIGHBOURS, MAX_SLOTS};
use std::sync::atomic::AtomicU32;

/// Calls `visit(partner, n, force)` for every contact of particle `i`: its neighbours in
/// list order, then the walls in order (partner `WALL_ID + w`). The tangential springs come
/// from the previous step's slots.
#[inline(always)]
pub fn for_each_contact(
    inputs: &ContactInputs,
    i: usize,
    mut visit: impl FnMut(u32, [f32; 2], &ContactForce),
) {
    let ContactInputs {
        p,
        frame,
        walls,
        wall_boxes,
        particles,
        neighbours,
        neighbour_count,
        slots_in,
    } = *inputs;
    let me = particles[i];
    let mi = p.species[me.species as usize];
    let old = &slots_in[i * MAX_SLOTS..(i + 1) * MAX_SLOTS];

    // particle–particle, over the neighbour list
    let list = &neighbours[i * MAX_NEIGHBOURS..i * MAX_NEIGHBOURS + neighbour_count[i] as usize];
    for &j in list {
        let other = &particles[j as usize];
        let effective = |r_sum: f32| {
            let mj = p.species[other.species as usize];
            (
                me.radius * other.radius / r_sum,
                mi.inertia * mj.inertia / (mi.inertia + mj.inertia),
            )
        };
        if let Some((n, c)) = pp_contact(p, &me, other, effective, || history(old, j)) {
            visit(j, n, &c);
        }
    }

    for_each_wall_contact(p, frame, walls, wall_boxes, &me, old, visit);
}

/// Gathers everything acting on particle `i`. Returns the force and the number of contacts
/// (which may exceed [`MAX_SLOTS`]; only the first `MAX_SLOTS` are kept in `out`).
pub fn contacts_one(inputs: &ContactInputs, i: usize, out: &mut [Slot]) -> (Force, u32) {
    let mut acc = Gathered::new(inputs.particles[i].radius, out);
    for_each_contact(inputs, i, |partner, n, c| acc.contact(partner, n, c));
    acc.finish()
}

/// The pass: every particle, in parallel, each writing only its own force and slots.
pub fn contacts(
    w: &dyn Workers,
    inputs: &ContactInputs,
    slots_out: &mut [Slot],
    forces: &mut [Force],
    overflow: &[AtomicU32; 2],
) {
    gather_all(w, slots_out, forces, overflow, |i, out| {
        contacts_one(inputs, i, out)
    });
}
