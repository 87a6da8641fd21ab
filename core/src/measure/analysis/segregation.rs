//! Segregation: the heavy species' vertical profile c(z) with a sandwich (top-and-bottom)
//! detector, and Danckwerts' intensity of segregation over cells of a few diameters beside the
//! same measure for random relabellings of the same positions (the finite-size baseline).

use super::{mean, Grain};
use crate::common::rng::Rng;
use std::collections::BTreeMap;

/// The heavy species' number fraction c(z) in horizontal bins of height `bin` (m) from the
/// base up, over all `frames`: per bin, heavy centres / all centres; None for an empty bin.
/// The bins reach the highest centre.
pub fn profile(frames: &[&[Grain]], heavy: u32, bin: f64) -> Vec<Option<f64>> {
    let top = frames
        .iter()
        .flat_map(|g| g.iter())
        .map(|g| g.z)
        .fold(0.0f64, f64::max);
    // at most flight::MAX_BINS bins (a damaged height does not size the profile)
    let n = ((top / bin).floor().min(super::flight::MAX_BINS as f64) as usize + 1).max(1);
    let (mut all, mut hv) = (vec![0u64; n], vec![0u64; n]);
    for g in frames.iter().flat_map(|g| g.iter()) {
        let k = ((g.z / bin).floor().max(0.0) as usize).min(n - 1);
        all[k] += 1;
        hv[k] += (g.species == heavy) as u64;
    }
    all.iter()
        .zip(&hv)
        .map(|(&a, &h)| (a > 0).then(|| h as f64 / a as f64))
        .collect()
}

/// The sandwich detector's figures: the heavy fraction of the bed's bottom quarter, middle
/// half and top quarter of particles (by height, each frame), averaged over frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sandwich {
    pub bottom: f64,
    pub middle: f64,
    pub top: f64,
    /// The excess either end must show over the middle: max(0.1, 3σ) with σ the binomial
    /// spread of a quarter's fraction, √(c̄(1 − c̄)/(N/4)).
    pub threshold: f64,
    /// Heavy-rich at both the top and the bottom: top − middle and bottom − middle both above
    /// the threshold.
    pub detected: bool,
}

/// [`Sandwich`] of `frames` (None without particles).
pub fn sandwich(frames: &[&[Grain]], heavy: u32) -> Option<Sandwich> {
    let (mut b, mut m, mut t, mut n) = (Vec::new(), Vec::new(), Vec::new(), 0usize);
    let mut cbar = Vec::new();
    for grains in frames {
        if grains.len() < 4 {
            continue;
        }
        let mut zs: Vec<(f64, bool)> = grains.iter().map(|g| (g.z, g.species == heavy)).collect();
        zs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let q = zs.len() / 4;
        let frac = |s: &[(f64, bool)]| s.iter().filter(|x| x.1).count() as f64 / s.len() as f64;
        b.push(frac(&zs[..q]));
        m.push(frac(&zs[q..zs.len() - q]));
        t.push(frac(&zs[zs.len() - q..]));
        cbar.push(frac(&zs));
        n = zs.len();
    }
    let (bottom, middle, top, c) = (mean(b)?, mean(m)?, mean(t)?, mean(cbar)?);
    let threshold = (3.0 * (c * (1.0 - c) / (n as f64 / 4.0)).sqrt()).max(0.1);
    Some(Sandwich {
        bottom,
        middle,
        top,
        threshold,
        detected: top - middle > threshold && bottom - middle > threshold,
    })
}

/// Danckwerts' intensity of segregation of one frame: the particles are binned into square
/// cells of side `cell` (m) from the left wall and the base; over the cells holding at least
/// [`MIN_PER_CELL`] particles, I = Σ n_i (c_i − c̄)² / (Σ n_i · c̄(1 − c̄)), with c_i a cell's
/// heavy fraction and c̄ that of those cells together. 1: every cell pure; about 1/n̄ for a
/// random mixture of n̄ particles a cell. None when no cell qualifies or c̄ is 0 or 1.
pub fn intensity(grains: &[Grain], heavy: u32, cell: f64) -> Option<f64> {
    let labels: Vec<bool> = grains.iter().map(|g| g.species == heavy).collect();
    intensity_of(grains, &labels, cell)
}

/// Cells with fewer particles than this are left out of the intensity.
pub const MIN_PER_CELL: u32 = 3;

fn intensity_of(grains: &[Grain], heavy: &[bool], cell: f64) -> Option<f64> {
    // in key order: the same sums, to the last bit, on every call
    let mut cells: BTreeMap<(i64, i64), (u32, u32)> = BTreeMap::new();
    for (g, &h) in grains.iter().zip(heavy) {
        let key = ((g.x / cell).floor() as i64, (g.z / cell).floor() as i64);
        let e = cells.entry(key).or_default();
        e.0 += 1;
        e.1 += h as u32;
    }
    danckwerts(
        cells
            .values()
            .filter(|c| c.0 >= MIN_PER_CELL)
            .map(|&(n, h)| (n as f64, h as f64 / n as f64))
            .collect(),
    )
}

/// Danckwerts' intensity of cells given as (particles n_i, heavy fraction c_i):
/// Σ n_i (c_i − c̄)² / (Σ n_i · c̄(1 − c̄)); None without particles or with c̄ 0 or 1.
pub(super) fn danckwerts(used: Vec<(f64, f64)>) -> Option<f64> {
    let total: f64 = used.iter().map(|c| c.0).sum();
    if total == 0.0 {
        return None;
    }
    let cbar = used.iter().map(|c| c.0 * c.1).sum::<f64>() / total;
    let var = used.iter().map(|c| c.0 * (c.1 - cbar).powi(2)).sum::<f64>() / total;
    let norm = cbar * (1.0 - cbar);
    (norm > 0.0).then(|| var / norm)
}

/// The intensity of the same positions with the species labels shuffled at random,
/// averaged over `draws` relabellings (seeded by `seed`: the same figure every time): the
/// value a perfectly mixed bed of this size and shape has.
pub fn relabelled_intensity(
    grains: &[Grain],
    heavy: u32,
    cell: f64,
    draws: usize,
    seed: u64,
) -> Option<f64> {
    let mut labels: Vec<bool> = grains.iter().map(|g| g.species == heavy).collect();
    let mut rng = Rng::new(seed);
    mean((0..draws).filter_map(|_| {
        rng.shuffle(&mut labels);
        intensity_of(grains, &labels, cell)
    }))
}
