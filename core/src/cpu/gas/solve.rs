//! The CPU mirror of gas_solve: red-black SOR sweeps of the pressure equation, the gauge, the residual.

use super::*;

/// gas_solve (one workgroup on the GPU): red-black SOR sweeps, warm-started, until the
/// residual is below `tolerance` (checked every 8 sweeps) or `max_sweeps`. The sweeps and
/// residuals run on the grid split by colour ([`ColourGrid`]): the bits of [`gas_sweep`] and
/// [`gas_residual`] (`tests/gas.rs` compares them). Under a lid the
/// pressure equation is a pure Neumann problem, solvable only when the sources sum to zero:
/// their mean (a rounding-level remainder of clamping ε) is removed first, and the mean
/// pressure is set to zero after.
pub fn gas_solve(g: &GasParams, s: &mut GasState, max_sweeps: u32, tolerance: f32) {
    if g.lid != 0 {
        let mean = s.rhs.iter().map(|&r| r as f64).sum::<f64>() / s.rhs.len() as f64;
        s.rhs.iter_mut().for_each(|r| *r -= mean as f32);
    }
    let mut grid = std::mem::take(&mut s.by_colour);
    grid.pack(g, s);
    let mut sweeps = 0;
    while sweeps < max_sweeps {
        grid.half_sweep(0, g.omega_sor);
        grid.half_sweep(1, g.omega_sor);
        sweeps += 2;
        if sweeps % 8 == 0 && grid.residual() < tolerance {
            break;
        }
    }
    grid.unpack(s);
    s.by_colour = grid;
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

/// gas_sweep: one SOR half-sweep over the cells of one colour ((i + j) % 2 == colour), the
/// reference for [`ColourGrid::half_sweep`].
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

/// Largest |Σ K(p_nb − p)/h² − rhs| over the cells, 1/s (the reference for
/// [`ColourGrid::residual`]).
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

/// Cells a vector of [`ColourGrid`] holds.
const LANES: usize = 8;

/// The pressure equation split by colour ((i + j) % 2), for sweeps that run as vectors: a
/// cell of one colour reads only cells of the other, so each colour's cells of a row lie side
/// by side (cell i at i / 2), with zeros around (a ghost column at both ends of a row, rows of
/// ghosts above and below, and the row padded to whole vectors). A ghost or pad cell has zero
/// coefficients, right-hand side and pressure; a missing neighbour's coefficient is zero.
///
/// Each cell computes what [`gas_sweep`] and [`gas_residual`] compute, in the same order, so
/// the same bits: the west, east, south and north terms are added in turn to 0, and a missing
/// neighbour's term (0 × 0 = +0) leaves the sum as it was, which is never −0 (a sum that
/// starts at +0 cannot become −0 in round-to-nearest).
#[derive(Default)]
pub struct ColourGrid {
    shape: Shape,
    /// Per colour: pressure, Pa.
    p: [Vec<f32>; 2],
    /// Per colour: the coefficients [west, east, south, north, diagonal], 1/(Pa·s).
    a: [[Vec<f32>; 5]; 2],
    /// Per colour: the right-hand side, 1/s.
    rhs: [Vec<f32>; 2],
}

/// How a [`ColourGrid`] lies in its arrays.
#[derive(Clone, Copy, Default, PartialEq)]
struct Shape {
    nx: usize,
    nz: usize,
    /// Cells of a row computed, a multiple of [`LANES`].
    k: usize,
    /// Row stride: `k` and the ghosts.
    w: usize,
}

impl Shape {
    fn new(nx: usize, nz: usize) -> Shape {
        let k = nx.div_ceil(2).div_ceil(LANES) * LANES;
        Shape {
            nx,
            nz,
            k,
            w: k + 2,
        }
    }

    /// Array length: the rows, the ghost rows and a vector's overhang.
    fn len(&self) -> usize {
        (self.nz + 2) * self.w + LANES
    }

    /// Where cell (i, j) lies in its colour's arrays.
    fn at(&self, i: usize, j: usize) -> usize {
        (j + 1) * self.w + 1 + i / 2
    }

    /// Row by row, the vectors of colour `colour`: calls `f(at, west, east)` for each, with
    /// its first cell's place and where that cell's west and east neighbours lie in the other
    /// colour's arrays (south and north: `at ∓ w`).
    #[inline(always)]
    fn each_vector(&self, colour: usize, mut f: impl FnMut(usize, usize, usize)) {
        for j in 0..self.nz {
            // the row's first cell of this colour is i = o: its west neighbour is the other
            // colour's cell o - 1 (a ghost when o = 0), its east one cell o
            let o = (j + colour) % 2;
            let row = (j + 1) * self.w + 1;
            for k in (0..self.k).step_by(LANES) {
                f(row + k, row + k + o - 1, row + k + o);
            }
        }
    }
}

impl ColourGrid {
    /// Copies the coefficients, the right-hand side and the pressure of `s` in.
    pub fn pack(&mut self, g: &GasParams, s: &GasState) {
        let (nx, nz) = (g.nx as usize, g.nz as usize);
        let shape = Shape::new(nx, nz);
        if shape != self.shape {
            let len = shape.len();
            *self = ColourGrid {
                shape,
                p: [vec![0.0; len], vec![0.0; len]],
                a: std::array::from_fn(|_| std::array::from_fn(|_| vec![0.0; len])),
                rhs: [vec![0.0; len], vec![0.0; len]],
            };
        }
        for j in 0..nz {
            for i in 0..nx {
                let (c, at, cell) = ((i + j) % 2, shape.at(i, j), j * nx + i);
                let a = s.coef[cell];
                let has = [i > 0, i + 1 < nx, j > 0, j + 1 < nz, true];
                for d in 0..5 {
                    self.a[c][d][at] = if has[d] { a[d] } else { 0.0 };
                }
                self.rhs[c][at] = s.rhs[cell];
                self.p[c][at] = s.p[cell];
            }
        }
    }

    /// Copies the pressure out to `s`.
    pub fn unpack(&self, s: &mut GasState) {
        let Shape { nx, nz, .. } = self.shape;
        for j in 0..nz {
            for i in 0..nx {
                s.p[j * nx + i] = self.p[(i + j) % 2][self.shape.at(i, j)];
            }
        }
    }

    /// One SOR half-sweep over the cells of `colour`: [`gas_sweep`], as vectors.
    pub fn half_sweep(&mut self, colour: usize, omega: f32) {
        let [red, black] = &mut self.p;
        let (mine, other) = if colour == 0 {
            (red, &*black)
        } else {
            (black, &*red)
        };
        let (a, rhs, w) = (&self.a[colour], &self.rhs[colour], self.shape.w);
        self.shape.each_vector(colour, |at, west, east| {
            let off = neighbour_sums(a, other, at, [west, east, at - w, at + w]);
            let (b, diag) = (lanes(rhs, at), lanes(&a[4], at));
            let p = &mut mine[at..at + LANES];
            for l in 0..LANES {
                let p_gs = (off[l] - b[l]) / diag[l];
                let new = p[l] + omega * (p_gs - p[l]);
                p[l] = if diag[l] > 0.0 { new } else { p[l] };
            }
        });
    }

    /// Largest |Σ a_nb p_nb − a_diag p − rhs| over the cells: [`gas_residual`], as vectors
    /// (a ghost or pad cell gives 0; the largest is the same in any order).
    pub fn residual(&self) -> f32 {
        let mut worst = [0.0f32; LANES];
        for colour in 0..2 {
            let (a, rhs, w) = (&self.a[colour], &self.rhs[colour], self.shape.w);
            let (mine, other) = (&self.p[colour], &self.p[1 - colour]);
            self.shape.each_vector(colour, |at, west, east| {
                let off = neighbour_sums(a, other, at, [west, east, at - w, at + w]);
                let (b, diag, p) = (lanes(rhs, at), lanes(&a[4], at), lanes(mine, at));
                for l in 0..LANES {
                    let r = off[l] - diag[l] * p[l] - b[l];
                    worst[l] = worst[l].max(r.abs());
                }
            });
        }
        worst.iter().fold(0.0f32, |m, &x| m.max(x))
    }
}

/// `LANES` values from `at`.
#[inline(always)]
fn lanes(v: &[f32], at: usize) -> [f32; LANES] {
    v[at..at + LANES].try_into().unwrap()
}

/// Σ a_nb p_nb of the cells from `at`, the west, east, south and north terms added in turn
/// to 0, their neighbours in `other` from `from`.
#[inline(always)]
fn neighbour_sums(a: &[Vec<f32>; 5], other: &[f32], at: usize, from: [usize; 4]) -> [f32; LANES] {
    let mut off = [0.0f32; LANES];
    for d in 0..4 {
        let (coef, p) = (lanes(&a[d], at), lanes(other, from[d]));
        for l in 0..LANES {
            off[l] += coef[l] * p[l];
        }
    }
    off
}
