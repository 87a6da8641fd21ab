//! Local concentrates: clusters of the heavy species beside one another at one height, as the
//! seed's time-averaged pictures show them (Mixtures A and B), told apart from layering.
//!
//! Danckwerts' intensity of segregation (Danckwerts 1952, *Appl. Sci. Res.* A3, 279) of the
//! **time-averaged** heavy-fraction field over square cells, set against the same intensity
//! with the species relabelled at random **within height strata**, particle by particle (the
//! particles whose mean height falls in one cell row share their species out, each keeping
//! its new label in every frame: the same paths, the labels shuffled): a bed in horizontal
//! layers keeps its intensity under that relabelling, and a frozen random mixture scores as
//! its own relabelling does, so only what varies *across* a height stratum, beyond chance,
//! counts. The excess
//!
//!   e = I − I_strata
//!
//! is the intensity the strata do not explain: 0 for a mixed or a layered bed, and for pure
//! clusters side by side (cells pure, rows mixed) 1 less the finite-size intensity of a
//! relabelled row (about 1/n̄, n̄ the particles a cell holds over all frames).
//! Beside it: the clusters (4-connected cells of the time-averaged field whose heavy fraction
//! lies more than halfway from their row's fraction to pure heavy), and their lifetime, the
//! lag at which the autocorrelation of the cells' deviations from their row falls below 1/e.

use super::Grain;
use crate::common::rng::Rng;
use std::collections::{BTreeMap, BTreeSet};

/// A cell of the time-averaged field counts when it held on average at least this many
/// particles a frame (as [`super::segregation::MIN_PER_CELL`] for one frame).
pub const MIN_PER_CELL: f64 = 3.0;

/// The figures of [`local_concentrates`].
#[derive(Debug, Clone, PartialEq)]
pub struct Concentrates {
    /// Danckwerts' intensity of the time-averaged field.
    pub intensity: f64,
    /// The same with species relabelled within height strata (mean over the draws).
    pub strata_baseline: f64,
    /// I − I_strata: 0 mixed or layered, near 1 for pure clusters side by side.
    pub excess: f64,
    /// Heavy clusters of the time-averaged field, and their mean size in cells.
    pub clusters: usize,
    pub mean_cluster_cells: f64,
    /// The lag, in frames, at which the deviations' autocorrelation falls below 1/e
    /// (interpolated); None when it stays above within the lags the frames allow (a lifetime
    /// longer than half the frames).
    pub lifetime_frames: Option<f64>,
    /// The cells of the time-averaged field that count.
    pub cells: usize,
}

type Key = (i64, i64);

fn key(g: &Grain, cell: f64) -> Key {
    ((g.x / cell).floor() as i64, (g.z / cell).floor() as i64)
}

/// Per cell, (particles, heavy ones) summed over `frames` with `labels[f][k]` the heavy label
/// of particle k of frame f.
fn field(frames: &[&[Grain]], labels: &[Vec<bool>], cell: f64) -> BTreeMap<Key, (f64, f64)> {
    let mut cells: BTreeMap<Key, (f64, f64)> = BTreeMap::new();
    for (grains, heavy) in frames.iter().zip(labels) {
        for (g, &h) in grains.iter().zip(heavy) {
            let e = cells.entry(key(g, cell)).or_default();
            e.0 += 1.0;
            e.1 += h as u8 as f64;
        }
    }
    cells
}

/// Danckwerts' intensity of a field of (count, heavy) over the cells with at least `min`
/// particles: Σ n_i (c_i − c̄)² / (Σ n_i · c̄(1 − c̄)); None if none counts or c̄ is 0 or 1.
fn intensity(cells: &BTreeMap<Key, (f64, f64)>, min: f64) -> Option<f64> {
    super::segregation::danckwerts(
        cells
            .values()
            .filter(|c| c.0 >= min)
            .map(|&(n, h)| (n, h / n))
            .collect(),
    )
}

/// The heavy fraction of each cell row (z index) of a field, over its counting cells.
fn rows(cells: &BTreeMap<Key, (f64, f64)>, min: f64) -> BTreeMap<i64, f64> {
    let mut r: BTreeMap<i64, (f64, f64)> = BTreeMap::new();
    for (&(_, j), &(n, h)) in cells.iter().filter(|c| c.1 .0 >= min) {
        let e = r.entry(j).or_default();
        e.0 += n;
        e.1 += h;
    }
    r.into_iter().map(|(j, (n, h))| (j, h / n)).collect()
}

/// [`Concentrates`] of `frames` (the strobe snapshots) over square cells of side `cell` (m),
/// the baseline averaged over `draws` relabellings seeded by `seed`. None with no frames, no
/// counting cell, or one species only.
pub fn local_concentrates(
    frames: &[&[Grain]],
    heavy: u32,
    cell: f64,
    draws: usize,
    seed: u64,
) -> Option<Concentrates> {
    if frames.is_empty() {
        return None;
    }
    let min = MIN_PER_CELL * frames.len() as f64;
    let labels: Vec<Vec<bool>> = frames
        .iter()
        .map(|g| g.iter().map(|g| g.species == heavy).collect())
        .collect();
    let cells = field(frames, &labels, cell);
    let i = intensity(&cells, min)?;
    // relabelled within strata, particle by particle: the particles whose mean height over the
    // frames falls in one cell row share their species out at random, and each keeps its new
    // label in every frame (the same paths, the labels shuffled): a frozen random mixture then
    // scores as its own relabelling does, and a bed whose particles stay in their layers keeps
    // its layers
    let n = frames[0].len();
    if frames.iter().any(|f| f.len() != n) {
        return None;
    }
    let nf = frames.len() as f64;
    let mut strata: BTreeMap<i64, Vec<usize>> = BTreeMap::new();
    for k in 0..n {
        let z = frames.iter().map(|f| f[k].z).sum::<f64>() / nf;
        strata.entry((z / cell).floor() as i64).or_default().push(k);
    }
    let species: Vec<bool> = labels[0].clone();
    let mut rng = Rng::new(seed);
    let mut base = Vec::with_capacity(draws);
    for _ in 0..draws {
        let mut new = species.clone();
        for members in strata.values() {
            let mut l: Vec<bool> = members.iter().map(|&k| species[k]).collect();
            rng.shuffle(&mut l);
            for (&k, v) in members.iter().zip(l) {
                new[k] = v;
            }
        }
        let shuffled = vec![new; frames.len()];
        base.extend(intensity(&field(frames, &shuffled, cell), min));
    }
    let strata_baseline = super::mean(base)?;
    let excess = i - strata_baseline;
    let (clusters, mean_cluster_cells) = clusters_of(&cells, min);
    Some(Concentrates {
        intensity: i,
        strata_baseline,
        excess,
        clusters,
        mean_cluster_cells,
        lifetime_frames: lifetime(frames, &labels, cell),
        cells: cells.values().filter(|c| c.0 >= min).count(),
    })
}

/// The heavy clusters of a time-averaged field: 4-connected counting cells whose heavy
/// fraction c exceeds c_row + (1 − c_row)/2; their number and mean size in cells.
/// The excess of [`local_concentrates`] over the first and over the second half of `frames`
/// (each half its own time-mean field): concentrates that come and go average away in a half's
/// mean, those that hold stand out, so (second − first) > 0 says they grew steadier. None
/// below 2 × `min_frames` frames, or where a half gives no excess.
pub fn halves(
    frames: &[&[Grain]],
    heavy: u32,
    cell: f64,
    draws: usize,
    seed: u64,
    min_frames: usize,
) -> Option<(f64, f64)> {
    let n = frames.len();
    if n < 2 * min_frames.max(1) {
        return None;
    }
    let first = local_concentrates(&frames[..n / 2], heavy, cell, draws, seed)?.excess;
    let second = local_concentrates(&frames[n / 2..], heavy, cell, draws, seed)?.excess;
    Some((first, second))
}

fn clusters_of(cells: &BTreeMap<Key, (f64, f64)>, min: f64) -> (usize, f64) {
    let row = rows(cells, min);
    let rich: BTreeSet<Key> = cells
        .iter()
        .filter(|(_, c)| c.0 >= min)
        .filter(|(k, &(n, h))| {
            let r = row[&k.1];
            h / n > r + (1.0 - r) / 2.0
        })
        .map(|(&k, _)| k)
        .collect();
    let mut seen: BTreeSet<Key> = BTreeSet::new();
    let mut sizes = Vec::new();
    for &start in &rich {
        if !seen.insert(start) {
            continue;
        }
        let (mut stack, mut size) = (vec![start], 0usize);
        while let Some((i, j)) = stack.pop() {
            size += 1;
            for n in [(i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)] {
                if rich.contains(&n) && seen.insert(n) {
                    stack.push(n);
                }
            }
        }
        sizes.push(size);
    }
    let mean = if sizes.is_empty() {
        0.0
    } else {
        sizes.iter().sum::<usize>() as f64 / sizes.len() as f64
    };
    (sizes.len(), mean)
}

/// The lag (frames) at which C(τ) = Σ δ_i(t) δ_i(t+τ) / Σ δ_i(t)² first falls below 1/e, δ_i(t)
/// a cell's heavy fraction in frame t less its row's in that frame (cells with at least 3
/// particles in both frames); linear between lags, C(0) = 1. None when it stays above up to
/// half the frames.
fn lifetime(frames: &[&[Grain]], labels: &[Vec<bool>], cell: f64) -> Option<f64> {
    let per_frame: Vec<BTreeMap<Key, f64>> = frames
        .iter()
        .zip(labels)
        .map(|(g, l)| {
            let cells = field(&[g], std::slice::from_ref(l), cell);
            let row = rows(&cells, MIN_PER_CELL);
            cells
                .iter()
                .filter(|c| c.1 .0 >= MIN_PER_CELL)
                .map(|(&k, &(n, h))| (k, h / n - row[&k.1]))
                .collect()
        })
        .collect();
    let c = |lag: usize| -> Option<f64> {
        let (mut num, mut den) = (0.0, 0.0);
        for t in 0..per_frame.len() - lag {
            for (k, &a) in &per_frame[t] {
                if let Some(&b) = per_frame[t + lag].get(k) {
                    num += a * b;
                    den += 0.5 * (a * a + b * b);
                }
            }
        }
        (den > 0.0).then(|| num / den)
    };
    let target = (-1.0f64).exp();
    let mut prev = (0usize, 1.0f64);
    for lag in 1..=per_frame.len() / 2 {
        let now = c(lag)?;
        if now < target {
            let (l0, c0) = prev;
            return Some(l0 as f64 + (c0 - target) / (c0 - now) * (lag - l0) as f64);
        }
        prev = (lag, now);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bed of `cols` × `rows` particles on a square lattice of pitch `d`, species by
    /// `heavy(i, j)` of column i, row j.
    fn lattice(
        cols: usize,
        rows: usize,
        d: f64,
        heavy: impl Fn(usize, usize) -> bool,
    ) -> Vec<Grain> {
        let mut g = Vec::new();
        for j in 0..rows {
            for i in 0..cols {
                g.push(Grain {
                    x: (i as f64 + 0.5) * d,
                    z: (j as f64 + 0.5) * d,
                    r: 0.5 * d,
                    species: heavy(i, j) as u32,
                });
            }
        }
        g
    }

    const D: f64 = 1e-3;

    /// A frame of particles whose species never change: the sites of `pattern` (a lattice,
    /// species per site) taken by particles in id order, the heavy ids 0..H on its heavy sites
    /// and the light ids after them on the others, both in site order. Frames of patterns
    /// with as many heavy sites are the same particles moved about.
    fn moved(pattern: &[Grain]) -> Vec<Grain> {
        let mut heavy: Vec<Grain> = pattern.iter().copied().filter(|g| g.species == 1).collect();
        heavy.extend(pattern.iter().copied().filter(|g| g.species != 1));
        heavy
    }

    fn of(frames: &[Vec<Grain>]) -> Concentrates {
        let f: Vec<&[Grain]> = frames.iter().map(|g| g.as_slice()).collect();
        local_concentrates(&f, 1, 3.0 * D, 20, 7).unwrap()
    }

    #[test]
    fn a_layered_bed_has_no_concentrates() {
        // heavy below, light above, the interface inside a cell row (row 10 of 3 d cells is
        // rows 9-11 of particles): 0 against the strata, though its intensity is high
        let frames = vec![lattice(48, 24, D, |_, j| j < 10); 6];
        let c = of(&frames);
        println!("layered: {c:?}");
        assert!(
            c.intensity > 0.8,
            "a layered bed's intensity is high: {}",
            c.intensity
        );
        assert!(c.excess.abs() < 0.02, "layered: excess {}", c.excess);
        assert_eq!(c.clusters, 0);
    }

    #[test]
    fn pure_clusters_side_by_side_are_concentrates() {
        // pure heavy and light blocks of 6 d across, each row half heavy
        let frames = vec![lattice(48, 24, D, |i, j| (i / 6 + j / 6) % 2 == 0); 6];
        let c = of(&frames);
        println!("clusters: {c:?}");
        // 1 less a relabelled row's finite-size intensity, about 1/9 for 9 particles a cell
        assert!(c.excess > 0.85, "clusters: excess {}", c.excess);
        // 8 blocks a row band, 4 bands; each block 2 × 2 cells of 3 d
        assert_eq!(c.clusters, 16, "{c:?}");
        assert!((c.mean_cluster_cells - 4.0).abs() < 1e-9, "{c:?}");
        assert_eq!(
            c.lifetime_frames, None,
            "clusters that never move outlive the run"
        );
    }

    #[test]
    fn a_mixed_bed_has_no_concentrates_and_a_lifetime_under_one_frame() {
        // a third of the particles heavy, each frame every particle on a random site: a bed
        // mixing as it goes. No concentrate; decorrelated from one frame to the next
        let mut rng = Rng::new(3);
        let sites = lattice(48, 24, D, |_, _| false);
        let frames: Vec<Vec<Grain>> = (0..20)
            .map(|_| {
                let mut order: Vec<usize> = (0..sites.len()).collect();
                rng.shuffle(&mut order);
                order
                    .iter()
                    .enumerate()
                    .map(|(k, &site)| Grain {
                        species: (k % 3 == 0) as u32,
                        ..sites[site]
                    })
                    .collect()
            })
            .collect();
        let c = of(&frames);
        println!("mixed: {c:?}");
        assert!(c.excess.abs() < 0.05, "mixed: excess {}", c.excess);
        let life = c.lifetime_frames.expect("a lifetime");
        assert!(
            life < 1.0,
            "random frames decorrelate within one frame: {life}"
        );
    }

    #[test]
    fn a_frozen_random_mixture_has_no_concentrates() {
        // one random placing of a third heavy, held still over 20 frames (a bed at rest): its
        // time-mean field keeps a single placing's scatter, about 1/n a cell of n particles,
        // and so does the same bed relabelled: no excess. Mutation-checked: relabelling each
        // frame anew (the per-frame baseline of before) gives an excess near 0.1 and this fails
        let mut rng = Rng::new(8);
        let mut labels: Vec<bool> = (0..48 * 24).map(|k| k % 3 == 0).collect();
        rng.shuffle(&mut labels);
        let bed: Vec<Grain> = lattice(48, 24, D, |_, _| false)
            .into_iter()
            .zip(&labels)
            .map(|(g, &h)| Grain {
                species: h as u32,
                ..g
            })
            .collect();
        let c = of(&vec![bed; 20]);
        println!("frozen random: {c:?}");
        assert!(
            c.intensity > 0.05,
            "a single placing's scatter: {}",
            c.intensity
        );
        assert!(c.excess.abs() < 0.03, "frozen random: excess {}", c.excess);
    }

    #[test]
    fn clusters_that_wander_early_and_hold_later_are_steadier_later() {
        // the first 10 frames: the heavy blocks at a random place each frame (their mean field
        // is a smear); the last 10: the same blocks held still
        let mut rng = Rng::new(5);
        // the same particles moved about: blocks of a periodic pattern, shifted
        let held = |oi: usize, oj: usize| {
            moved(&lattice(48, 24, D, move |i, j| {
                ((i + oi) % 48 / 6 + (j + oj) % 24 / 6).is_multiple_of(2)
            }))
        };
        let frames: Vec<Vec<Grain>> = (0..20)
            .map(|t| {
                if t < 10 {
                    held(
                        (rng.uniform() * 12.0) as usize,
                        (rng.uniform() * 12.0) as usize,
                    )
                } else {
                    held(0, 0)
                }
            })
            .collect();
        let f: Vec<&[Grain]> = frames.iter().map(|g| g.as_slice()).collect();
        let (first, second) = halves(&f, 1, 3.0 * D, 20, 7, 3).unwrap();
        println!("wandering then held: first half {first}, second half {second}");
        assert!(second > 0.85 && second - first > 0.3, "{first} {second}");
        // the other way round: steadier early
        let mut back = f.clone();
        back.reverse();
        let (a, b) = halves(&back, 1, 3.0 * D, 20, 7, 3).unwrap();
        assert!(b - a < -0.3, "{a} {b}");
        // too few frames: no figure
        assert_eq!(halves(&f[..5], 1, 3.0 * D, 20, 7, 3), None);
    }

    #[test]
    fn a_cluster_that_moves_one_cell_a_frame_lives_a_few_frames() {
        // one heavy block of 6 d drifting right by 3 d a frame: its cells overlap the next
        // frame's by half
        let frames: Vec<Vec<Grain>> = (0..12)
            .map(|t| {
                lattice(48, 24, D, |i, j| {
                    (j / 6 == 1) && (i + 48 - 3 * t % 48) % 48 < 6
                })
            })
            .collect();
        let c = of(&frames);
        println!("drifting: {c:?}");
        let life = c.lifetime_frames.expect("a lifetime");
        assert!(life > 0.5 && life < 3.0, "{life}");
    }
}
