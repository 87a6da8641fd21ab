//! The air near the surface: the time-averaged gas velocity above and inside the bed from the
//! gas grids.

/// A gas cell lies inside the bed when its time-averaged void fraction is below this.
pub const BED_EPS: f64 = 0.9;
/// A gas cell lies above the bed when its time-averaged void fraction is at least this and
/// no cell above it in its column is inside the bed.
pub const FREE_EPS: f64 = 0.99;

/// The time-averaged gas grid and its speeds.
#[derive(Debug, Clone, PartialEq)]
pub struct GasMean {
    pub nx: usize,
    pub nz: usize,
    /// Per cell (i + nx·j, from the base up): void fraction, gas velocity across and up, m/s.
    pub eps: Vec<f64>,
    pub ux: Vec<f64>,
    pub uz: Vec<f64>,
    /// Mean speed |ū| of the cells inside the bed, m/s; None without such cells.
    pub inside: Option<f64>,
    /// Mean and largest speed |ū| of the cells above the bed, m/s.
    pub above: Option<f64>,
    pub above_max: Option<f64>,
}

/// An up-flow counts towards a channel where it is at least this share of the row's largest
/// |u_z|.
pub const CHANNEL_SHARE: f64 = 0.25;

/// Where the air enters the bed from below in one gas grid (cells (eps, p, ux, uz), `nx` × `nz`,
/// from the base up): along the bed's bottom (in each column its lowest cell inside the bed,
/// ε < [`BED_EPS`]), the runs of neighbouring columns whose gas rises there at least
/// [`CHANNEL_SHARE`] of the row's largest |u_z|. None where no gas rises faster than `floor`
/// (m/s) along the bed's bottom (the bed at rest on the base: nothing enters). The seed sees
/// the air "introduced from various locations in the vertically vibrated rectangular cell
/// bottom" (its §5.3).
pub fn inflow_channels(grid: &[[f32; 4]], nx: usize, nz: usize, floor: f64) -> Option<usize> {
    if grid.len() != nx * nz {
        return None;
    }
    let uz: Vec<Option<f64>> = (0..nx)
        .map(|i| {
            (0..nz)
                .map(|j| grid[i + nx * j])
                .find(|c| (c[0] as f64) < BED_EPS)
                .map(|c| c[3] as f64)
        })
        .collect();
    let largest = uz.iter().flatten().fold(0.0f64, |a, &u| a.max(u.abs()));
    if uz
        .iter()
        .flatten()
        .fold(f64::NEG_INFINITY, |a, &u| a.max(u))
        <= floor
    {
        return None;
    }
    let rising: Vec<bool> = uz
        .iter()
        .map(|u| u.is_some_and(|u| u > 0.0 && u >= CHANNEL_SHARE * largest))
        .collect();
    Some(
        (0..nx)
            .filter(|&i| rising[i] && (i == 0 || !rising[i - 1]))
            .count(),
    )
}

/// The mean of `grids` (each cell's (eps, p, ux, uz), as the gas grid files hold them) over
/// a grid of `nx` × `nz` cells; None without grids or with a grid of another size.
pub fn mean_grid(grids: &[Vec<[f32; 4]>], nx: usize, nz: usize) -> Option<GasMean> {
    let n = nx * nz;
    if grids.is_empty() || grids.iter().any(|g| g.len() != n) {
        return None;
    }
    let (mut eps, mut ux, mut uz) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for g in grids {
        for (k, c) in g.iter().enumerate() {
            eps[k] += c[0] as f64;
            ux[k] += c[2] as f64;
            uz[k] += c[3] as f64;
        }
    }
    let m = grids.len() as f64;
    for k in 0..n {
        eps[k] /= m;
        ux[k] /= m;
        uz[k] /= m;
    }
    let speed = |k: usize| (ux[k] * ux[k] + uz[k] * uz[k]).sqrt();
    let (mut ins, mut abv) = (Vec::new(), Vec::new());
    for i in 0..nx {
        // the highest bed cell of the column; cells above it are above the bed
        let top = (0..nz).rev().find(|&j| eps[i + nx * j] < BED_EPS);
        for j in 0..nz {
            let k = i + nx * j;
            if eps[k] < BED_EPS {
                ins.push(speed(k));
            } else if eps[k] >= FREE_EPS && top.is_none_or(|t| j > t) {
                abv.push(speed(k));
            }
        }
    }
    let avg = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    Some(GasMean {
        nx,
        nz,
        inside: avg(&ins),
        above: avg(&abv),
        above_max: abv.iter().copied().reduce(f64::max),
        eps,
        ux,
        uz,
    })
}
