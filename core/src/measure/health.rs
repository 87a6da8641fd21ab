//! Runtime health checks, run on the state read back at each series row and before every
//! checkpoint, on either backend: a non-finite number, a particle outside the container, an
//! overlap above the scenario's `health.max_overlap` of a diameter (default
//! [`MAX_OVERLAP`]), and a diverging gas solve. The contact-slot and
//! neighbour-list overflows are flagged by the passes themselves ([`crate::common::error::SimError`]).

use crate::common::gas::GasCell;
use crate::common::gas::GasParams;
use crate::common::layout::Particle;
use crate::common::model::Model;
use crate::measure::diagnostics::for_each_near_pair_squared;
use std::fmt;

/// The default of the largest overlap a healthy run shows (`health.max_overlap`), as a fraction
/// of the smaller diameter of the pair (or of the particle's diameter against a wall). Sound
/// runs stay below 1 % most of the time.
pub const MAX_OVERLAP: f64 = 0.10;
/// The gas solve has diverged when its residual passes this many times its tolerance.
pub const RESIDUAL_FACTOR: f64 = 1e3;

/// What a health check found.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// A particle's position, velocity, angle or spin is NaN or infinite.
    NonFinite {
        particle: usize,
        field: &'static str,
        value: [f64; 2],
    },
    /// A particle's centre is outside the container (container coordinates, m).
    Outside { particle: usize, at: [f64; 2] },
    /// Two particles overlap by `overlap` diameters.
    Overlap {
        a: usize,
        b: usize,
        at: [f64; 2],
        overlap: f64,
        limit: f64,
    },
    /// A particle overlaps wall `wall` by `overlap` of its diameter.
    WallOverlap {
        particle: usize,
        wall: usize,
        at: [f64; 2],
        overlap: f64,
        limit: f64,
    },
    /// The gas solve diverged: a non-finite value in cell (i, j), or the residual far above
    /// the tolerance (the cell is then the one of largest |p|).
    GasDiverged {
        cell: [usize; 2],
        at: [f64; 2],
        /// The cell's worst field, in words with its unit ("pressure p, Pa"), and its value.
        field: &'static str,
        value: [f64; 2],
        residual: f64,
        tolerance: f64,
    },
}

/// A limit as a percentage with the digits it needs: "10 %", "12.5 %".
fn percent(limit: f64) -> String {
    let s = format!("{:.2}", 100.0 * limit);
    format!("{} %", s.trim_end_matches('0').trim_end_matches('.'))
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fault::NonFinite {
                particle,
                field,
                value,
            } => write!(
                f,
                "particle {particle} has a non-finite {field} ({:e}, {:e})",
                value[0], value[1]
            ),
            Fault::Outside { particle, at } => write!(
                f,
                "particle {particle} is outside the container, its centre at x = {:.6e} m, z = {:.6e} m above the base",
                at[0], at[1]
            ),
            Fault::Overlap {
                a,
                b,
                at,
                overlap,
                limit,
            } => write!(
                f,
                "particles {a} and {b} overlap by {:.1} % of a diameter (limit {}, health.max_overlap) at x = {:.6e} m, z = {:.6e} m above the base: the time step is too long for the stiffness, or the bed was compressed",
                100.0 * overlap,
                percent(*limit),
                at[0],
                at[1]
            ),
            Fault::WallOverlap {
                particle,
                wall,
                at,
                overlap,
                limit,
            } => write!(
                f,
                "particle {particle} overlaps wall {wall} by {:.1} % of its diameter (limit {}, health.max_overlap) at x = {:.6e} m, z = {:.6e} m above the base",
                100.0 * overlap,
                percent(*limit),
                at[0],
                at[1]
            ),
            Fault::GasDiverged {
                cell,
                at,
                field,
                value,
                residual,
                tolerance,
            } => {
                let shown = if field.starts_with("pressure") || field.starts_with("void") {
                    format!("{:e}", value[0])
                } else {
                    format!("({:e}, {:e})", value[0], value[1])
                };
                write!(
                    f,
                    "the gas solve diverged: cell ({}, {}) at x = {:.4e} m, z = {:.4e} m has {field} = {shown}; \
                     the continuity residual is {residual:e} 1/s (tolerance {tolerance:e}, the limit {RESIDUAL_FACTOR:e} × that); \
                     try more gas.sweeps or a smaller gas.every",
                    cell[0], cell[1], at[0], at[1]
                )
            }
        }
    }
}

fn finite2(v: [f32; 2]) -> bool {
    v[0].is_finite() && v[1].is_finite()
}

/// Checks the particles, then the gas; the first fault found, if any. `base_z` is the base's
/// height at the time of the state, m.
pub fn check(
    model: &Model,
    base_z: f64,
    particles: &[Particle],
    gas: Option<(&[GasCell], f32)>,
) -> Option<Fault> {
    if let (Some((cells, residual)), Some(g)) = (gas, model.gas) {
        if let Some(f) = check_gas(&g, cells, residual) {
            return Some(f);
        }
    }
    for (i, p) in particles.iter().enumerate() {
        let v2 = |v: [f32; 2]| [v[0] as f64, v[1] as f64];
        let bad = if !finite2(p.pos) || !finite2(p.pos_lo) {
            Some(("position", v2(p.pos)))
        } else if !finite2(p.vel) {
            Some(("velocity", v2(p.vel)))
        } else if !p.angle.is_finite() || !p.omega.is_finite() {
            Some(("angle or spin", [p.angle as f64, p.omega as f64]))
        } else {
            None
        };
        if let Some((field, value)) = bad {
            return Some(Fault::NonFinite {
                particle: i,
                field,
                value,
            });
        }
    }
    for (i, p) in particles.iter().enumerate() {
        if !inside(model, base_z, p) {
            let [x, z] = p.centre();
            return Some(Fault::Outside {
                particle: i,
                at: [x, z - base_z],
            });
        }
    }
    check_walls(model, base_z, particles)
        .or_else(|| check_pairs(model.scenario.health.max_overlap, base_z, particles))
}

/// Whether a particle's centre lies inside the container (walls, base, top) when the base is
/// at `base_z`, m.
pub fn inside(model: &Model, base_z: f64, p: &Particle) -> bool {
    let c = &model.scenario.container;
    let [x, z] = p.centre();
    (0.0..=c.width).contains(&x) && (0.0..=c.height).contains(&(z - base_z))
}

fn check_gas(g: &GasParams, cells: &[GasCell], residual: f32) -> Option<Fault> {
    let nx = g.nx as usize;
    let at = |k: usize| g.cell_centre(k);
    // the cell's first non-finite field, else its pressure
    let worst = |c: &GasCell| -> (&'static str, [f64; 2]) {
        let v = |x: [f32; 2]| [x[0] as f64, x[1] as f64];
        if !c.p.is_finite() {
            ("pressure p, Pa", [c.p as f64, 0.0])
        } else if !finite2(c.u) {
            ("gas velocity u, m/s", v(c.u))
        } else if !finite2(c.grad_p) {
            ("pressure gradient ∇p, Pa/m", v(c.grad_p))
        } else if !c.eps.is_finite() {
            ("void fraction ε", [c.eps as f64, 0.0])
        } else {
            ("pressure p, Pa", [c.p as f64, 0.0])
        }
    };
    let fault = |k: usize, c: &GasCell| {
        let (field, value) = worst(c);
        Fault::GasDiverged {
            cell: [k % nx, k / nx],
            at: at(k),
            field,
            value,
            residual: residual as f64,
            tolerance: g.tolerance as f64,
        }
    };
    if let Some((k, c)) = cells
        .iter()
        .enumerate()
        .find(|(_, c)| !(c.p.is_finite() && finite2(c.u) && finite2(c.grad_p) && c.eps.is_finite()))
    {
        return Some(fault(k, c));
    }
    if !residual.is_finite() || residual as f64 > RESIDUAL_FACTOR * g.tolerance as f64 {
        let (k, c) = cells
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.p.abs().total_cmp(&b.1.p.abs()))?;
        return Some(fault(k, c));
    }
    None
}

/// Distance from `q` to the segment `a`–`b`, m.
pub fn segment_distance(q: [f64; 2], a: [f32; 2], b: [f32; 2]) -> f64 {
    let (ax, az) = (a[0] as f64, a[1] as f64);
    let (dx, dz) = (b[0] as f64 - ax, b[1] as f64 - az);
    let len2 = dx * dx + dz * dz;
    let s = if len2 > 0.0 {
        (((q[0] - ax) * dx + (q[1] - az) * dz) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((q[0] - ax - s * dx).powi(2) + (q[1] - az - s * dz).powi(2)).sqrt()
}

fn check_walls(model: &Model, base_z: f64, particles: &[Particle]) -> Option<Fault> {
    let limit = model.scenario.health.max_overlap;
    // a particle farther than its radius from a wall's bounding box (by a margin past the
    // rounding of the distance) overlaps it by less than 0, within any limit (limit > 0)
    let boxes: Vec<[f64; 4]> = model
        .walls
        .iter()
        .map(|w| {
            let (a, b) = (
                [w.a[0] as f64, w.a[1] as f64],
                [w.b[0] as f64, w.b[1] as f64],
            );
            [
                a[0].min(b[0]),
                a[0].max(b[0]),
                a[1].min(b[1]),
                a[1].max(b[1]),
            ]
        })
        .collect();
    for (i, p) in particles.iter().enumerate() {
        let [x, z] = p.centre();
        let q = [x, z - base_z];
        let r = p.radius as f64;
        let reach = 1.001 * r;
        for (k, w) in model.walls.iter().enumerate() {
            let b = &boxes[k];
            let apart = q[0] + reach < b[0]
                || q[0] - reach > b[1]
                || q[1] + reach < b[2]
                || q[1] - reach > b[3];
            if apart && limit > 0.0 {
                continue;
            }
            let overlap = (r - segment_distance(q, w.a, w.b)) / (2.0 * r);
            if overlap > limit {
                return Some(Fault::WallOverlap {
                    particle: i,
                    wall: k,
                    at: q,
                    overlap,
                    limit,
                });
            }
        }
    }
    None
}

fn check_pairs(limit: f64, base_z: f64, particles: &[Particle]) -> Option<Fault> {
    let mut worst: Option<Fault> = None;
    let mut worst_overlap = limit;
    for_each_near_pair_squared(particles, |i, j, d2| {
        let (p, q) = (&particles[i], &particles[j]);
        let r_sum = p.radius as f64 + q.radius as f64;
        // a pair apart by more than its radii (with a margin past the root's rounding)
        // overlaps by less than 0, within any limit (limit > 0)
        if d2 > 1.001 * r_sum * r_sum && limit > 0.0 {
            return;
        }
        let d = d2.sqrt();
        let overlap = (r_sum - d) / (2.0 * p.radius.min(q.radius) as f64);
        if overlap > worst_overlap {
            let (a, b) = (p.centre(), q.centre());
            worst_overlap = overlap;
            worst = Some(Fault::Overlap {
                a: i,
                b: j,
                at: [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]) - base_z],
                overlap,
                limit,
            });
        }
    });
    worst
}
