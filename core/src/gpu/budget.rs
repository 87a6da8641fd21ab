//! The loop budget of software adapters, and the dispatch lengths that stay inside it.
//!
//! Mesa's llvmpipe (lavapipe) gives each 8-wide SIMD chunk of a workgroup one budget of
//! [`SOFTWARE_LOOP_BUDGET`] loop trips per dispatch, shared by every loop the chunk runs
//! (gallivm's `LP_MAX_TGSI_LOOP_ITERATIONS`). Once it is spent every loop ends after its
//! current trip, and the shader carries on with the wrong values, without an error. A loop
//! that runs t trips costs t + 1 (measured on Mesa 22.3: a loop of 65 528 trips after two
//! of one trip each leaves exactly the three a two-trip loop needs). Loops with a constant
//! trip count are unrolled by the compiler and cost nothing; they are counted here anyway.
//!
//! The fused kernel runs a whole dispatch of steps in one workgroup, so its budget is what
//! caps the steps a dispatch may take on a software adapter: [`Trips`] is an upper bound on
//! the trips any chunk spends on a step, read from the kernel's loops (shaders/fused.wgsl and
//! the passes' item code), and [`Trips::steps_within`] the most steps that stay inside the
//! budget with [`SAFETY`] to spare. Every dispatch proves it finished in any case (a
//! two-trip loop at its end, which runs both trips only while budget is left), so a bound
//! that turned out short would stop the run with an error, never give a silent difference.

use crate::common::gas::{GasParams, DRAG_WORDS};
use crate::common::layout::{Params, MAX_NEIGHBOURS, MAX_SLOTS};

/// Loop trips one 8-wide chunk of invocations may take in one dispatch on llvmpipe.
pub const SOFTWARE_LOOP_BUDGET: u64 = 65_535;

/// How far below the budget a dispatch is planned: the bound is an upper bound already; this
/// is the margin for a compiler that adds a loop of its own.
pub const SAFETY: f64 = 1.25;

/// The trips a budget allows a dispatch to plan for.
pub fn allowed() -> u64 {
    (SOFTWARE_LOOP_BUDGET as f64 / SAFETY) as u64
}

/// A loop of `trips` trips (the exit counts as one more).
fn lp(trips: u64) -> u64 {
    trips + 1
}

/// Centres that fit in an a × b rectangle when no two are closer than s (Oler's bound for
/// points at least s apart in a convex region of area A and perimeter P: 2A/(√3 s²) + P/(2s) + 1).
fn centres_in(a: f64, b: f64, s: f64) -> u64 {
    (2.0 * a * b / (3f64.sqrt() * s * s) + (a + b) / s + 1.0).floor() as u64
}

/// What one bed is, as far as the loops of a step are concerned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BedShape {
    /// Particles of the bed.
    pub particles: u64,
    /// Cells of its neighbour grid.
    pub cells: u64,
    /// Walls (the container's and the extra segments).
    pub walls: u64,
    /// Most particle centres in one neighbour cell.
    pub per_cell: u64,
    /// Most particle centres in a block of 3 × 3 neighbour cells.
    pub per_block: u64,
    /// The gas grid, when there is one.
    pub gas: Option<GasShape>,
}

/// The gas grid of a bed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GasShape {
    pub cells: u64,
    pub faces: u64,
    /// Steps between updates.
    pub every: u64,
    /// Most sweeps of an update (ten times as many on the first).
    pub max_sweeps: u64,
}

impl BedShape {
    /// The shape of one bed of `params` (its `replica_particles`) with the gas `gas`. Two
    /// centres are taken to be at least 0.8 of the smallest diameter apart: the health check
    /// stops a run at an overlap of a tenth of a diameter, and the densest settled beds
    /// overlap by a thousandth.
    pub fn of(params: &Params, gas: Option<&GasParams>) -> BedShape {
        let k = (params.n_species as usize).clamp(1, params.species.len());
        let r_min = params.species[..k]
            .iter()
            .map(|s| s.radius as f64)
            .fold(f64::INFINITY, f64::min);
        let s = 1.6 * r_min;
        let (cx, cz) = (params.cell[0] as f64, params.cell[1] as f64);
        BedShape {
            particles: params.replica_particles.max(1) as u64,
            cells: params.n_cells() as u64,
            walls: params.n_walls as u64,
            per_cell: centres_in(cx, cz, s),
            per_block: centres_in(3.0 * cx, 3.0 * cz, s),
            gas: gas.map(|g| GasShape {
                cells: g.n_cells() as u64,
                faces: (g.n_xfaces() + g.n_zfaces()) as u64,
                every: g.every.max(1) as u64,
                max_sweeps: g.max_sweeps as u64,
            }),
        }
    }
}

/// The most loop trips a chunk of a fused workgroup spends, by what it does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Trips {
    /// Every step (the list build counted in each).
    pub step: u64,
    /// Each gas update, on top of its step.
    pub update: u64,
    /// The first update of a grid (ten times the sweeps) on top of an update.
    pub first_update: u64,
    /// Once a dispatch: the step loop's exit and the proof at the end.
    pub dispatch: u64,
}

/// Items of `n` an invocation of a workgroup of `wg` takes (a strided loop's trips).
fn per(n: u64, wg: u64) -> u64 {
    n.div_ceil(wg)
}

/// The trips of gas_solve (shaders/gas_solve.wgsl) in a workgroup of `wg` on a grid of
/// `cells` cells, with at most `max_sweeps` sweeps.
pub fn solve_trips(cells: u64, max_sweeps: u64, wg: u64) -> u64 {
    const SUM_LANES: u64 = 256;
    let c = per(cells, wg);
    // grid_sum: the lanes' partial sums, then the tree of the lanes
    let lanes = per(SUM_LANES, wg);
    let tree: u64 = (0..8).map(|k| lp(per(SUM_LANES >> (k + 1), wg))).sum();
    let grid_sum = lp(lanes) + lanes * lp(per(cells, SUM_LANES)) + lp(8) + tree;
    let residual = lp(c);
    // two sweeps (a colour each) an iteration, the residual every fourth
    let iterations = max_sweeps.div_ceil(2);
    let iteration = 1 + lp(2) + 2 * lp(c) + residual.div_ceil(4);
    // under a lid: the mean removed before and after
    let lid = 2 * (grid_sum + lp(c));
    lid + lp(iterations) + iterations * iteration + residual
}

impl Trips {
    /// The bound for a fused workgroup of `wg` invocations on a bed of `shape`
    /// (shaders/fused.wgsl and the item code it calls, loop by loop).
    pub fn fused(shape: &BedShape, wg: u32) -> Trips {
        let wg = wg as u64;
        let (p, c) = (per(shape.particles, wg), per(shape.cells, wg));
        let (m, block) = (shape.per_cell, shape.per_block);
        let particles = |inner: u64| lp(p) + p * inner;
        // insertion sort of m ids: m − 1 outer trips, at most m(m − 1)/2 inner ones
        let sort = lp(m) + m * (m.saturating_sub(1)) / 2 + m;
        // the 3 rows of the 3 × 3 cells, whose runs hold at most `block` particles in all
        let neighbours = lp(3) + 3 + block;
        // the list, then a history search (at most every slot) for each of at most
        // MAX_SLOTS contacts, then the walls
        let contacts =
            lp(MAX_NEIGHBOURS as u64) + MAX_SLOTS as u64 * lp(MAX_SLOTS as u64) + lp(shape.walls);
        // the scan: each invocation's run of cells twice, one invocation the runs' totals
        let scan = 2 * lp(c) + lp(wg);
        let mut step = 1 // the step loop's trip
            + particles(0) // count
            + scan
            + particles(0) // scatter
            + lp(c) + c * sort
            + particles(neighbours)
            + particles(contacts)
            + particles(0); // integrate
        let (mut update, mut first_update) = (0, 0);
        if let Some(g) = shape.gas {
            let (gc, gf) = (per(g.cells, wg), per(g.faces, wg));
            step += particles(0); // gas_force
            update = particles(lp(4)) // gas_deposit: the 2 × 2 stencil
                + lp(gc) + gc * lp(DRAG_WORDS as u64) // gas_fields
                + particles(2 * lp(4)) // gas_beta
                + lp(gf) // gas_predict
                + lp(gc) // gas_rhs
                + solve_trips(g.cells, g.max_sweeps, wg)
                + lp(gf) // gas_correct
                + lp(gc) // gas_cells
                + particles(lp(4)); // gas_drag
            first_update = solve_trips(g.cells, 10 * g.max_sweeps, wg)
                - solve_trips(g.cells, g.max_sweeps, wg);
        }
        Trips {
            step,
            update,
            first_update,
            dispatch: 1 + lp(2),
        }
    }

    /// The most trips `steps` consecutive steps may take: every step, every update among
    /// them (one in `every`, whichever step comes first), and the first update's extra
    /// sweeps when the grid has not been updated yet.
    pub fn of_steps(&self, steps: u64, gas: Option<&GasShape>, started: bool) -> u64 {
        let updates = gas.map_or(0, |g| steps.div_ceil(g.every));
        let first = if !started && updates > 0 {
            self.first_update
        } else {
            0
        };
        self.dispatch + steps * self.step + updates * self.update + first
    }

    /// The most steps (at most `most`) a dispatch may take within the budget, 0 when not even
    /// one fits.
    pub fn steps_within(&self, most: u64, gas: Option<&GasShape>, started: bool) -> u64 {
        let allowed = allowed();
        let (mut lo, mut hi) = (0u64, most);
        // the trips grow with the steps: the largest that fits
        while lo < hi {
            let mid = (lo + hi).div_ceil(2);
            if self.of_steps(mid, gas, started) <= allowed {
                lo = mid;
            } else {
                hi = mid - 1;
            }
        }
        lo
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_steps_within_are_the_largest_that_fit() {
        let t = Trips {
            step: 1000,
            update: 3000,
            first_update: 20000,
            dispatch: 4,
        };
        let g = GasShape {
            cells: 300,
            faces: 700,
            every: 20,
            max_sweeps: 200,
        };
        for started in [false, true] {
            let k = t.steps_within(256, Some(&g), started);
            assert!(t.of_steps(k, Some(&g), started) <= allowed());
            assert!(t.of_steps(k + 1, Some(&g), started) > allowed());
        }
        assert_eq!(t.steps_within(5, None, false), 5);
        let heavy = Trips {
            step: allowed(),
            ..t
        };
        assert_eq!(heavy.steps_within(256, None, true), 0);
    }

    #[test]
    fn centres_in_a_cell_are_bounded_by_their_packing() {
        // discs of diameter s in a square of side 2s: at most 4 whole ones, and the bound
        // allows for the centres on its edges
        let n = centres_in(2.0, 2.0, 1.0);
        assert!((4..=9).contains(&n), "{n}");
    }
}
