//! Figures measured on a state: energies, bed height, species heights, segregation index.
//! All sums run in particle order in f64, so they are the same for any thread count.

use crate::common::gas::{GasCell, GasReading};
use crate::common::layout::{Force, Particle};
use crate::common::model::Model;

/// Root-mean-square speed of the centres, m/s.
pub fn rms_speed(particles: &[Particle]) -> f64 {
    if particles.is_empty() {
        return 0.0;
    }
    let s: f64 = particles
        .iter()
        .map(|p| (p.vel[0] as f64).powi(2) + (p.vel[1] as f64).powi(2))
        .sum();
    (s / particles.len() as f64).sqrt()
}

/// Translational plus rotational kinetic energy, J.
pub fn kinetic_energy(model: &Model, particles: &[Particle]) -> f64 {
    particles
        .iter()
        .map(|p| {
            let s = model.params.species[p.species as usize];
            let v2 = (p.vel[0] as f64).powi(2) + (p.vel[1] as f64).powi(2);
            0.5 * s.mass as f64 * v2 + 0.5 * s.inertia as f64 * (p.omega as f64).powi(2)
        })
        .sum()
}

/// One row of `series.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct SeriesRow {
    /// Time since the end of settling, s.
    pub t: f64,
    /// Base displacement, m.
    pub base_z: f64,
    /// Kinetic energy, J.
    pub kinetic_energy: f64,
    /// Bed height above the base: twice the mean centre height, m.
    pub bed_height: f64,
    /// Mean centre height above the base per species, m.
    pub species_z: Vec<f64>,
    /// Δ = (z̄_heavy − z̄_light)/H_bed (positive: heavy on top).
    pub segregation_index: f64,
    /// Vertical force of the base on the bed, N.
    pub base_force: f64,
    /// Tracer centre (x, z above the base), m; NaN when there is no tracer.
    pub tracer: [f64; 2],
    /// Mean gas pressure of the bottom row of gas cells minus that of the top row, Pa
    /// (0 in vacuum).
    pub pressure_under_bed: f64,
    /// Continuity residual of the last gas update, 1/s (0 in vacuum).
    pub gas_residual: f64,
    /// With vertical partitions: particles of each species in each chamber, chambers from
    /// left to right (indexed `[chamber][species]`); empty otherwise.
    pub chambers: Vec<Vec<u32>>,
}

/// x positions of the vertical partitions (extra segments with x0 = x1), ascending, m.
pub fn partitions(model: &Model) -> Vec<f64> {
    let mut xs: Vec<f64> = model
        .scenario
        .container
        .segments
        .iter()
        .filter(|s| s.x0 == s.x1)
        .map(|s| s.x0)
        .collect();
    xs.sort_by(f64::total_cmp);
    xs
}

/// Bottom-row minus top-row mean pressure of a gas grid `nx` cells wide, Pa.
pub fn pressure_under_bed(cells: &[GasCell], nx: usize) -> f64 {
    if cells.is_empty() || nx == 0 {
        return 0.0;
    }
    let mean = |row: &[GasCell]| row.iter().map(|c| c.p as f64).sum::<f64>() / row.len() as f64;
    mean(&cells[..nx]) - mean(&cells[cells.len() - nx..])
}

impl SeriesRow {
    /// The row's values in the order of `vibrobed::io::output::series_columns` (the native crate's).
    pub fn values(&self) -> Vec<f64> {
        let mut v = vec![self.t, self.base_z, self.kinetic_energy, self.bed_height];
        v.extend(&self.species_z);
        v.extend([
            self.segregation_index,
            self.base_force,
            self.tracer[0],
            self.tracer[1],
            self.pressure_under_bed,
            self.gas_residual,
        ]);
        v.extend(self.chambers.iter().flatten().map(|&n| n as f64));
        v
    }
}

/// The series row at time `t` (s) of a bed whose base is at `base_z` (m), from its particles,
/// forces and gas (cells and residual) as read back.
pub fn series_row_now(
    model: &Model,
    t: f64,
    base_z: f64,
    particles: &[Particle],
    forces: &[Force],
    gas: Option<&GasReading>,
) -> SeriesRow {
    let mut r = series_row(model, t, base_z, particles, forces);
    if let (Some(gas), Some(g)) = (gas, model.gas) {
        r.pressure_under_bed = pressure_under_bed(&gas.cells, g.nx as usize);
        r.gas_residual = gas.residual as f64;
    }
    r
}

pub fn series_row(
    model: &Model,
    t: f64,
    base_z: f64,
    particles: &[Particle],
    forces: &[Force],
) -> SeriesRow {
    let ns = model.scenario.species.len();
    let mut sum = vec![0.0; ns];
    let mut count = vec![0usize; ns];
    let mut all = 0.0;
    for p in particles {
        let z = p.centre()[1] - base_z;
        sum[p.species as usize] += z;
        count[p.species as usize] += 1;
        all += z;
    }
    let bed_height = if particles.is_empty() {
        0.0
    } else {
        2.0 * all / particles.len() as f64
    };
    let species_z: Vec<f64> = sum
        .iter()
        .zip(&count)
        .map(|(&s, &c)| if c > 0 { s / c as f64 } else { f64::NAN })
        .collect();
    let (heavy, light) = (
        model.scenario.densest_species(),
        model.scenario.lightest_species(),
    );
    let segregation_index = if heavy != light && bed_height > 0.0 {
        (species_z[heavy] - species_z[light]) / bed_height
    } else {
        0.0
    };
    let tracer = match (&model.scenario.tracer, particles.first()) {
        (Some(_), Some(p)) => [p.centre()[0], p.centre()[1] - base_z],
        _ => [f64::NAN, f64::NAN],
    };
    SeriesRow {
        t,
        base_z,
        kinetic_energy: kinetic_energy(model, particles),
        bed_height,
        species_z,
        segregation_index,
        base_force: forces.iter().map(|f| f.base_fz as f64).sum(),
        tracer,
        pressure_under_bed: 0.0,
        gas_residual: 0.0,
        chambers: chamber_counts(model, particles),
    }
}

/// Particles of each species in each chamber between vertical partitions (none without them).
pub fn chamber_counts(model: &Model, particles: &[Particle]) -> Vec<Vec<u32>> {
    let xs = partitions(model);
    if xs.is_empty() {
        return Vec::new();
    }
    let ns = model.scenario.species.len();
    let mut out = vec![vec![0u32; ns]; xs.len() + 1];
    for p in particles {
        let x = p.centre()[0];
        let k = xs.iter().filter(|&&w| x > w).count();
        out[k][p.species as usize] += 1;
    }
    out
}

type HashGrid = std::collections::HashMap<(i64, i64), Vec<usize>, CellHash>;

/// A cheap hash of a cell's two coordinates (multiply and rotate, as rustc's FxHash): the
/// grids are rebuilt at every health check and record, and the default (SipHash, proof against
/// crafted keys) costs more than the search. Lookups find the same cells with any hash.
type CellHash = std::hash::BuildHasherDefault<CellHasher>;

#[derive(Default)]
struct CellHasher(u64);

impl std::hash::Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
    fn write_i64(&mut self, x: i64) {
        self.write_u64(x as u64);
    }
}

#[inline]
fn cell_key(x: f64, z: f64, cell: f64) -> (i64, i64) {
    ((x / cell).floor() as i64, (z / cell).floor() as i64)
}

/// Particle indices by square cell of side `cell` (for the diagnostics' neighbour searches).
fn hash_grid(particles: &[Particle], cell: f64) -> HashGrid {
    let mut map = HashGrid::default();
    for (i, p) in particles.iter().enumerate() {
        map.entry(cell_key(p.pos[0] as f64, p.pos[1] as f64, cell))
            .or_default()
            .push(i);
    }
    map
}

/// Calls `f(i, j, distance)` for every pair i < j whose centres lie within one cell of side
/// two largest radii of each other (so every touching pair), in the order of i, then of the
/// 3 × 3 cells around it, then of j: an O(N) grid search.
pub(crate) fn for_each_near_pair(particles: &[Particle], mut f: impl FnMut(usize, usize, f64)) {
    for_each_near_pair_squared(particles, |i, j, d2| f(i, j, d2.sqrt()));
}

/// [`for_each_near_pair`] with the squared distance, m², in the same order: a caller that
/// needs only the close pairs screens on it before it takes the root.
pub(crate) fn for_each_near_pair_squared(particles: &[Particle], f: impl FnMut(usize, usize, f64)) {
    let r_max = particles.iter().map(|p| p.radius).fold(0.0f32, f32::max) as f64;
    if particles.is_empty() || r_max <= 0.0 {
        return;
    }
    let cell = 2.0 * r_max;
    let keys: Vec<(i64, i64)> = particles
        .iter()
        .map(|p| cell_key(p.pos[0] as f64, p.pos[1] as f64, cell))
        .collect();
    let grid = match DenseGrid::of(&keys) {
        Some(grid) => Grid::Dense(grid),
        // the cells spread far wider than the bed (a particle flown off)
        None => Grid::Hashed(hash_grid(particles, cell)),
    };
    visit_near(particles, &keys, &grid, f);
}

/// The search of [`for_each_near_pair_squared`] on `grid`, the particles' cells `keys`.
fn visit_near(
    particles: &[Particle],
    keys: &[(i64, i64)],
    grid: &Grid,
    mut f: impl FnMut(usize, usize, f64),
) {
    for (i, p) in particles.iter().enumerate() {
        let (cx, cz) = keys[i];
        for dx in -1..=1 {
            for dz in -1..=1 {
                let near = grid.cell((cx.wrapping_add(dx), cz.wrapping_add(dz)));
                for &j in near.iter().filter(|&&j| j > i) {
                    let (a, b) = (p.centre(), particles[j].centre());
                    f(i, j, (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2));
                }
            }
        }
    }
}

/// The particles by cell: dense over the rectangle of cells they occupy, or hashed where that
/// rectangle is far wider than the bed.
enum Grid {
    Dense(DenseGrid),
    Hashed(HashGrid),
}

impl Grid {
    /// The indices in cell `k`, ascending.
    fn cell(&self, k: (i64, i64)) -> &[usize] {
        match self {
            Grid::Dense(g) => g.cell(k),
            Grid::Hashed(m) => m.get(&k).map_or(&[], |v| v.as_slice()),
        }
    }
}

/// Particle indices by cell over the rectangle of cells the particles occupy, in a counting
/// sort: each cell's indices ascending, as [`hash_grid`] pushes them, so that a search visits
/// the same pairs in the same order with either grid.
struct DenseGrid {
    x0: i64,
    z0: i64,
    nx: i64,
    nz: i64,
    /// Cell c's indices are `order[starts[c]..starts[c + 1]]` (c = (x − x0) · nz + z − z0).
    starts: Vec<usize>,
    order: Vec<usize>,
}

impl DenseGrid {
    /// The grid of `keys` (each particle's cell); None where the rectangle holds more than a
    /// few cells a particle.
    fn of(keys: &[(i64, i64)]) -> Option<DenseGrid> {
        let (x0, x1) = (
            keys.iter().map(|k| k.0).min()?,
            keys.iter().map(|k| k.0).max()?,
        );
        let (z0, z1) = (
            keys.iter().map(|k| k.1).min()?,
            keys.iter().map(|k| k.1).max()?,
        );
        let (nx, nz) = (x1 as i128 - x0 as i128 + 1, z1 as i128 - z0 as i128 + 1);
        if nx * nz > 8 * keys.len() as i128 + 1024 {
            return None;
        }
        let (nx, nz) = (nx as i64, nz as i64);
        let at = |(x, z): (i64, i64)| ((x - x0) * nz + (z - z0)) as usize;
        let mut starts = vec![0usize; (nx * nz) as usize + 1];
        for &k in keys {
            starts[at(k) + 1] += 1;
        }
        for c in 1..starts.len() {
            starts[c] += starts[c - 1];
        }
        let mut next = starts.clone();
        let mut order = vec![0usize; keys.len()];
        for (i, &k) in keys.iter().enumerate() {
            order[next[at(k)]] = i;
            next[at(k)] += 1;
        }
        Some(DenseGrid {
            x0,
            z0,
            nx,
            nz,
            starts,
            order,
        })
    }

    /// The indices in cell `(x, z)`, ascending; none outside the rectangle.
    fn cell(&self, (x, z): (i64, i64)) -> &[usize] {
        let (a, b) = (x.wrapping_sub(self.x0), z.wrapping_sub(self.z0));
        if a < 0 || a >= self.nx || b < 0 || b >= self.nz {
            return &[];
        }
        let c = (a * self.nz + b) as usize;
        &self.order[self.starts[c]..self.starts[c + 1]]
    }
}

/// Largest overlap between two particles, m (an O(N) grid search).
pub fn max_overlap(particles: &[Particle]) -> f64 {
    let mut worst: f64 = 0.0;
    for_each_near_pair(particles, |i, j, d| {
        worst = worst.max(particles[i].radius as f64 + particles[j].radius as f64 - d);
    });
    worst
}

/// Fraction of the window [x0, x1] × [z0, z1] covered by particles, measured on a sample
/// grid of `res` points per largest diameter.
pub fn area_fraction(
    particles: &[Particle],
    x0: f64,
    x1: f64,
    z0: f64,
    z1: f64,
    res: usize,
) -> f64 {
    let r_max = particles.iter().map(|p| p.radius).fold(0.0f32, f32::max) as f64;
    let h = 2.0 * r_max / res as f64;
    let cell = 2.0 * r_max;
    let map = hash_grid(particles, cell);
    let (nx, nz) = (((x1 - x0) / h) as usize, ((z1 - z0) / h) as usize);
    let mut covered = 0usize;
    for a in 0..nx {
        for b in 0..nz {
            let (x, z) = (x0 + (a as f64 + 0.5) * h, z0 + (b as f64 + 0.5) * h);
            let (cx, cz) = ((x / cell).floor() as i64, (z / cell).floor() as i64);
            let hit = (-1..=1).any(|dx| {
                (-1..=1).any(|dz| {
                    map.get(&(cx + dx, cz + dz)).is_some_and(|v| {
                        v.iter().any(|&j| {
                            let q = &particles[j];
                            (x - q.pos[0] as f64).powi(2) + (z - q.pos[1] as f64).powi(2)
                                < (q.radius as f64).powi(2)
                        })
                    })
                })
            });
            covered += hit as usize;
        }
    }
    covered as f64 / (nx * nz).max(1) as f64
}

/// The bed as it starts shaking: its segregation index Δ and the heavy species' enrichment in
/// its [bottom, middle, top] thirds (as in `sweep.csv`).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Settled {
    pub segregation_index: f64,
    pub enrichment: [f64; 3],
}

impl Settled {
    /// Of a settled bed whose base is at `base_z` (m).
    pub fn of(model: &Model, particles: &[Particle], base_z: f64) -> Settled {
        Settled {
            segregation_index: series_row(model, 0.0, base_z, particles, &[]).segregation_index,
            enrichment: enrichment(model, particles, base_z),
        }
    }
}

/// The heavy species' enrichment in the bed's [bottom, middle, top] thirds (each third's heavy fraction over
/// the whole bed's: 1 is even, above 1 rich); `base_z` is the base's height, m.
pub fn enrichment(model: &Model, particles: &[Particle], base_z: f64) -> [f64; 3] {
    let heavy = model.scenario.densest_species() as u32;
    if particles.is_empty() {
        return [1.0; 3];
    }
    let zs: Vec<f64> = particles.iter().map(|p| p.centre()[1] - base_z).collect();
    let h = 2.0 * zs.iter().sum::<f64>() / zs.len() as f64;
    let (mut n, mut nh) = ([0usize; 3], [0usize; 3]);
    for (p, z) in particles.iter().zip(&zs) {
        let k = if h > 0.0 {
            ((3.0 * z / h).floor().max(0.0) as usize).min(2)
        } else {
            0
        };
        n[k] += 1;
        nh[k] += (p.species == heavy) as usize;
    }
    let all = nh.iter().sum::<usize>() as f64 / particles.len() as f64;
    let mut e = [1.0; 3];
    for k in 0..3 {
        if n[k] > 0 && all > 0.0 {
            e[k] = (nh[k] as f64 / n[k] as f64) / all;
        }
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` particles of radius 250 µm (every fifth 400 µm) in a `w` × `h` box, m, from a
    /// fixed linear congruential sequence.
    fn bed(n: usize, w: f32, h: f32, seed: u64) -> Vec<Particle> {
        let mut s = seed;
        let mut u = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        (0..n)
            .map(|i| Particle {
                pos: [u() * w, u() * h],
                pos_lo: [u() * 1e-9, 0.0],
                radius: if i % 5 == 0 { 400e-6 } else { 250e-6 },
                ..Default::default()
            })
            .collect()
    }

    /// Every (i, j, d²) a search calls, in its order.
    fn calls(particles: &[Particle], grid: &Grid, keys: &[(i64, i64)]) -> Vec<(usize, usize, u64)> {
        let mut out = Vec::new();
        visit_near(particles, keys, grid, |i, j, d2| {
            out.push((i, j, d2.to_bits()))
        });
        out
    }

    /// The dense grid visits the pairs the hashed grid visits, in the same order, with the
    /// same distances, on a packed bed, a sparse one and one with a particle flown far off
    /// (where the search takes the hashed grid itself); and every pair within one cell is
    /// among them. Mutation-checked: each cell's indices in reverse order fails the order.
    #[test]
    fn the_dense_grid_visits_what_the_hashed_grid_visits_in_its_order() {
        for (n, w, h, seed) in [
            (1000, 0.025, 0.012, 1),
            (300, 0.025, 0.05, 2),
            (40, 0.003, 0.003, 3),
        ] {
            let mut ps = bed(n, w, h, seed);
            for flown in [false, true] {
                if flown {
                    ps[n / 2].pos = [0.5, 40.0];
                }
                let r_max = ps.iter().map(|p| p.radius).fold(0.0f32, f32::max) as f64;
                let cell = 2.0 * r_max;
                let keys: Vec<_> = ps
                    .iter()
                    .map(|p| cell_key(p.pos[0] as f64, p.pos[1] as f64, cell))
                    .collect();
                let hashed = calls(&ps, &Grid::Hashed(hash_grid(&ps, cell)), &keys);
                let dense = DenseGrid::of(&keys);
                assert_eq!(
                    dense.is_none(),
                    flown,
                    "the dense grid refused only the far-flown bed"
                );
                if let Some(g) = dense {
                    let dense = calls(&ps, &Grid::Dense(g), &keys);
                    println!(
                        "{n} particles in {w} × {h} m: {} pairs visited",
                        dense.len()
                    );
                    let first = dense.iter().zip(&hashed).position(|(a, b)| a != b);
                    assert!(
                        first.is_none() && dense.len() == hashed.len(),
                        "{n} particles, seed {seed}: {} and {} calls, first differing at {first:?}",
                        dense.len(),
                        hashed.len()
                    );
                }
                let mut searched = Vec::new();
                for_each_near_pair_squared(&ps, |i, j, d2| searched.push((i, j, d2.to_bits())));
                assert!(searched == hashed, "the search took another grid's order");
                // every pair closer than a cell's side is visited
                for i in 0..n {
                    for j in i + 1..n {
                        let (a, b) = (ps[i].centre(), ps[j].centre());
                        let d2 = (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
                        if d2 < cell * cell {
                            assert!(hashed.iter().any(|c| c.0 == i && c.1 == j), "{i}, {j}");
                        }
                    }
                }
            }
        }
    }
}
