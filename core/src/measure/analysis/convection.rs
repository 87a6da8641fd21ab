//! Convection: the cycle-averaged drift velocity on a grid from consecutive strobe snapshots,
//! its stream function, and the rolls it makes (how many, their sense, their speed).

use super::surface::touching;
use super::Frame;

/// The drift field on a grid of `nx` × `nz` square cells of side `cell` (m) from the left
/// wall and the base; cell (i, j) is `i + nx·j`.
#[derive(Debug, Clone, PartialEq)]
pub struct Drift {
    pub nx: usize,
    pub nz: usize,
    /// The cell's width, m (the grid spans it in `nx` equal columns).
    pub width: f64,
    /// Cell height, m (the columns are as close to it across as whole columns go).
    pub cell: f64,
    /// Mean horizontal drift velocity per cell, m/s (0 where no particle passed).
    pub u: Vec<f64>,
    /// Mean vertical drift velocity per cell, m/s (0 where no particle passed).
    pub w: Vec<f64>,
    /// Displacements averaged per cell.
    pub count: Vec<u32>,
    /// Per pair of consecutive frames (one base cycle), each column's mean vertical drift
    /// velocity less the whole bed's in that cycle, m/s (NaN where no displacement fell in
    /// it): the cycle-block samples of
    /// [`rolls`], as the displacements of one cycle are not independent of one another.
    pub cycles: Vec<Vec<f64>>,
    /// Stream function ψ per cell, m²/s ([`stream_function`]).
    pub psi: Vec<f64>,
}

/// The drift field from consecutive `frames` (strobe snapshots one base period apart, the
/// particles in the same order): each particle's displacement from one frame to the next
/// over the time between them, a velocity, put in the cell of its mid-point. A particle in
/// the splash layer at either end (touching no other, [`touching`]: in flight above the
/// surface) is left out: its path is a throw, not the bed's circulation. The grid spans
/// `width` (m) across and the highest centre up.
pub fn drift(frames: &[Frame], width: f64, cell: f64) -> Option<Drift> {
    drift_groups(&[frames], width, cell)
}

/// [`drift`] over several runs of consecutive frames (one a motion of the base): the pairs
/// are taken within each group, never across two.
pub fn drift_groups(groups: &[&[Frame]], width: f64, cell: f64) -> Option<Drift> {
    if groups.iter().all(|g| g.len() < 2) || cell.is_nan() || cell <= 0.0 {
        return None;
    }
    let top = groups
        .iter()
        .flat_map(|g| g.iter())
        .flat_map(|f| f.grains.iter())
        .map(|g| g.z)
        .filter(|z| z.is_finite())
        .fold(0.0f64, f64::max);
    let nx = ((width / cell).round() as usize).max(1);
    // at most flight::MAX_BINS rows (a damaged height does not size the grid)
    let nz = ((top / cell).floor().min(super::flight::MAX_BINS as f64) as usize + 1).max(1);
    let cell_x = width / nx as f64;
    let (mut u, mut w, mut count) = (vec![0.0; nx * nz], vec![0.0; nx * nz], vec![0u32; nx * nz]);
    let mut cycles = Vec::new();
    for group in groups {
        let in_bed: Vec<Vec<bool>> = group.iter().map(|f| touching(&f.grains)).collect();
        for (p, pair) in group.windows(2).enumerate() {
            let dt = pair[1].t - pair[0].t;
            if dt.is_nan() || dt <= 0.0 || pair[0].grains.len() != pair[1].grains.len() {
                continue;
            }
            let (mut cs, mut cn) = (vec![0.0; nx], vec![0u32; nx]);
            let both = in_bed[p].iter().zip(&in_bed[p + 1]).map(|(a, b)| *a && *b);
            for ((a, b), _) in pair[0]
                .grains
                .iter()
                .zip(&pair[1].grains)
                .zip(both)
                .filter(|(_, keep)| *keep)
            {
                let (mx, mz) = (0.5 * (a.x + b.x), 0.5 * (a.z + b.z));
                let i = ((mx / cell_x).floor().max(0.0) as usize).min(nx - 1);
                let j = ((mz / cell).floor().max(0.0) as usize).min(nz - 1);
                let k = i + nx * j;
                u[k] += (b.x - a.x) / dt;
                w[k] += (b.z - a.z) / dt;
                count[k] += 1;
                cs[i] += (b.z - a.z) / dt;
                cn[i] += 1;
            }
            // less the whole bed's mean vertical drift over the cycle: in a closed box convection
            // carries no net flux up, and a bed sitting higher at one strobe than at the last
            // (its flight varies from cycle to cycle) moves every column alike
            let (all_s, all_n) = (cs.iter().sum::<f64>(), cn.iter().sum::<u32>());
            let common = if all_n > 0 { all_s / all_n as f64 } else { 0.0 };
            cycles.push(
                cs.iter()
                    .zip(&cn)
                    .map(|(&s, &n)| {
                        if n > 0 {
                            s / n as f64 - common
                        } else {
                            f64::NAN
                        }
                    })
                    .collect(),
            );
        }
    }
    for k in 0..nx * nz {
        if count[k] > 0 {
            u[k] /= count[k] as f64;
            w[k] /= count[k] as f64;
        }
    }
    let psi = stream_function(nx, nz, cell_x, cell, &u, &w);
    Some(Drift {
        nx,
        nz,
        width,
        cell,
        u,
        w,
        count,
        cycles,
        psi,
    })
}

/// The stream function ψ of a 2-D field (u = ∂ψ/∂z, w = −∂ψ/∂x), m²/s: the mean of ψ
/// integrated up each column from ψ = 0 at the base and ψ integrated across each row from
/// ψ = 0 at the left wall (the two agree for a field with no flow through the walls; their
/// mean keeps a rigid rotation's closed circles). Cells of `hx` × `hz` m.
pub fn stream_function(nx: usize, nz: usize, hx: f64, hz: f64, u: &[f64], w: &[f64]) -> Vec<f64> {
    let mut psi = vec![0.0; nx * nz];
    for i in 0..nx {
        let mut s = 0.0;
        for j in 0..nz {
            let k = i + nx * j;
            psi[k] += 0.5 * (s + 0.5 * u[k] * hz);
            s += u[k] * hz;
        }
    }
    for j in 0..nz {
        let mut s = 0.0;
        for i in 0..nx {
            let k = i + nx * j;
            psi[k] += 0.5 * (s - 0.5 * w[k] * hx);
            s -= w[k] * hx;
        }
    }
    psi
}

/// One roll: the columns between an up-flowing and a down-flowing band.
#[derive(Debug, Clone, PartialEq)]
pub struct Roll {
    /// Where the roll's centre lies across the cell, m (the boundary of its two bands).
    pub x: f64,
    /// "clockwise" (up on its left, down on its right, x to the right and z up) or
    /// "counterclockwise".
    pub sense: &'static str,
}

/// The rolls of a drift field and its speed.
#[derive(Debug, Clone, PartialEq)]
pub struct Rolls {
    pub rolls: Vec<Roll>,
    /// "down at the walls" or "up at the walls" when both wall bands flow the same way, else
    /// "one way at each wall"; "none" without bands.
    pub walls: &'static str,
    /// RMS of the cells' drift speed, each cell weighted by its displacements, m/s.
    pub speed: f64,
}

/// Bands whose column-mean vertical drift is below this fraction of the largest are merged
/// into their neighbours (noise, not flow).
pub const BAND_FLOOR: f64 = 0.15;

/// A column's mean vertical drift counts only when it exceeds this many standard errors of
/// the mean over cycles (each base cycle one sample: the spread of the cycles' column means
/// over the root of their number): noise makes no band.
pub const BAND_SIGMAS: f64 = 2.0;

/// The rolls of `d`: each column's mean vertical drift w̄(x), the mean over cycles of the
/// cycle's column mean ([`Drift::cycles`]); columns with |w̄| ≥ [`BAND_FLOOR`]·max|w̄| and
/// beyond [`BAND_SIGMAS`] standard errors (over at least 3 cycles) form up and down bands; a
/// roll sits at each boundary between an up band and a down band.
pub fn rolls(d: &Drift) -> Rolls {
    let mut cols = vec![0.0; d.nx];
    for (i, c) in cols.iter_mut().enumerate() {
        let samples: Vec<f64> = d
            .cycles
            .iter()
            .map(|cycle| cycle[i])
            .filter(|w| w.is_finite())
            .collect();
        let m = samples.len() as f64;
        if m < 3.0 {
            *c = 0.0;
            continue;
        }
        let mean = samples.iter().sum::<f64>() / m;
        let var = samples.iter().map(|w| (w - mean).powi(2)).sum::<f64>() / (m - 1.0);
        let se = (var / m).sqrt();
        *c = if mean.abs() > BAND_SIGMAS * se {
            mean
        } else {
            0.0
        };
    }
    let top = cols.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
    // (sign, first column, last column) of each band
    let mut bands: Vec<(f64, usize, usize)> = Vec::new();
    for (i, &c) in cols.iter().enumerate() {
        if top == 0.0 || c.abs() < BAND_FLOOR * top {
            continue;
        }
        match bands.last_mut() {
            Some(b) if b.0 == c.signum() => b.2 = i,
            _ => bands.push((c.signum(), i, i)),
        }
    }
    let hx = d.cell_x();
    let rolls = bands
        .windows(2)
        .map(|b| Roll {
            x: 0.5 * ((b[0].2 + 1) as f64 + b[1].1 as f64) * hx,
            sense: if b[0].0 > 0.0 {
                "clockwise"
            } else {
                "counterclockwise"
            },
        })
        .collect();
    let walls = match (bands.first(), bands.last()) {
        (Some(a), Some(b)) if a.0 < 0.0 && b.0 < 0.0 => "down at the walls",
        (Some(a), Some(b)) if a.0 > 0.0 && b.0 > 0.0 => "up at the walls",
        (Some(_), Some(_)) => "one way at each wall",
        _ => "none",
    };
    let (mut s2, mut n) = (0.0, 0.0);
    for k in 0..d.u.len() {
        s2 += (d.u[k].powi(2) + d.w[k].powi(2)) * d.count[k] as f64;
        n += d.count[k] as f64;
    }
    Rolls {
        rolls,
        walls,
        speed: if n > 0.0 { (s2 / n).sqrt() } else { 0.0 },
    }
}

impl Drift {
    /// The columns' width, m.
    pub fn cell_x(&self) -> f64 {
        self.width / self.nx as f64
    }
}
