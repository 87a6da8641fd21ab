//! Neighbours pass: for each particle, the ids of every other particle closer than
//! R_i + R_j + skin, gathered from the 3 × 3 cells around it in cell order (so the list
//! order is fixed), and the position the list was built at. Mirror of `shaders/neighbours.wgsl`.

use super::count::cell_coords;
use super::shared::Shared;
use super::workers::Workers;
use super::PAR_THRESHOLD;
use crate::common::layout::{BaseFrame, Params, Particle, MAX_NEIGHBOURS};
use std::sync::atomic::{AtomicU32, Ordering};

/// Particles per run when the serial step splits the pass over threads.
const RUN: usize = 256;

/// What the list build reads, and the flags it raises.
#[derive(Clone, Copy)]
pub struct ListInputs<'a> {
    pub p: &'a Params,
    pub frame: &'a BaseFrame,
    pub particles: &'a [Particle],
    pub cell_start: &'a [u32],
    pub sorted: &'a [u32],
    /// [most neighbours any particle had, 1 + id of the highest overflowing particle].
    pub overflow: &'a [AtomicU32; 2],
}

/// Fills one particle's list; returns how many neighbours it has (which may exceed the list).
fn list_one(inputs: &ListInputs, i: usize, list: &mut [u32]) -> u32 {
    let ListInputs {
        p,
        frame,
        particles,
        cell_start,
        sorted,
        ..
    } = *inputs;
    let me = particles[i];
    let (cx, cz) = cell_coords(p, frame, me.pos);
    let x0 = cx.saturating_sub(1);
    let x1 = (cx + 1).min(p.grid_nx - 1);
    let z0 = cz.saturating_sub(1);
    let z1 = (cz + 1).min(p.grid_nz - 1);
    // the candidates' ids go to `found` whether they are neighbours or not, the count moving
    // on only for a neighbour: no branch on the distance (the last place takes the ids past
    // a full list, which is only counted)
    let mut found = [0u32; MAX_NEIGHBOURS + 1];
    let mut n = 0u32;
    for gz in z0..=z1 {
        let row = (gz * p.grid_nx) as usize;
        let (from, to) = (
            cell_start[row + x0 as usize] as usize,
            cell_start[row + x1 as usize + 1] as usize,
        );
        for &j in &sorted[from..to] {
            let other = &particles[j as usize];
            let d = [me.pos[0] - other.pos[0], me.pos[1] - other.pos[1]];
            let reach = me.radius + other.radius + p.skin;
            let near = (d[0] * d[0] + d[1] * d[1] < reach * reach) & (j as usize != i);
            found[(n as usize).min(MAX_NEIGHBOURS)] = j;
            n += near as u32;
        }
    }
    let kept = (n as usize).min(MAX_NEIGHBOURS);
    list[..kept].copy_from_slice(&found[..kept]);
    n
}

/// The pass on every particle.
#[allow(clippy::too_many_arguments)]
pub fn neighbours(
    w: &dyn Workers,
    p: &Params,
    frame: &BaseFrame,
    particles: &[Particle],
    cell_start: &[u32],
    sorted: &[u32],
    lists: &mut [u32],
    counts: &mut [u32],
    built_at: &mut [[f32; 2]],
    overflow: &[AtomicU32; 2],
) {
    let inputs = ListInputs {
        p,
        frame,
        particles,
        cell_start,
        sorted,
        overflow,
    };
    if counts.len() < PAR_THRESHOLD {
        neighbours_range(&inputs, 0, lists, counts, built_at);
    } else {
        let n = counts.len();
        let (lists, counts, at) = (
            Shared::new(lists),
            Shared::new(counts),
            Shared::new(built_at),
        );
        w.each(n.div_ceil(RUN), &|r| {
            let run = r * RUN..((r + 1) * RUN).min(n);
            let entries = run.start * MAX_NEIGHBOURS..run.end * MAX_NEIGHBOURS;
            // SAFETY: the runs, and so their lists, are disjoint
            let (l, c, a) =
                unsafe { (lists.part(entries), counts.part(run.clone()), at.part(run)) };
            neighbours_range(&inputs, r * RUN, l, c, a)
        });
    }
}

/// The pass's kernel over particles `first..first + counts.len()` (`lists` and `built_at`
/// theirs): each one's list, its length (at most [`MAX_NEIGHBOURS`]) and where it was built,
/// raising the overflow flags for a list that did not hold every neighbour.
#[inline]
pub fn neighbours_range(
    inputs: &ListInputs,
    first: usize,
    lists: &mut [u32],
    counts: &mut [u32],
    built_at: &mut [[f32; 2]],
) {
    let each = lists.chunks_mut(MAX_NEIGHBOURS).zip(counts).zip(built_at);
    for (k, ((list, count), at)) in each.enumerate() {
        let i = first + k;
        let n = list_one(inputs, i, list);
        *count = n.min(MAX_NEIGHBOURS as u32);
        *at = inputs.particles[i].pos;
        if n as usize > MAX_NEIGHBOURS {
            inputs.overflow[0].fetch_max(n, Ordering::Relaxed);
            inputs.overflow[1].fetch_max(i as u32 + 1, Ordering::Relaxed);
        }
    }
}
