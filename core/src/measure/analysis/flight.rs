//! Flight and layers: the bed's flight over each base cycle from the series (how long the
//! base bears no load, how far the bed's centre of mass rises off the base), and void layers
//! inside the bed in the packing-fraction profile.

use super::{mean, Grain};
use crate::common::motion::cycles_since;
use std::f64::consts::PI;

/// The base bears no load when its force on the bed is below this fraction of the bed's
/// weight.
pub const FREE: f64 = 0.05;

/// The most bins [`packing`] makes (a bed 10⁵ diameters high at one diameter a bin).
pub const MAX_BINS: usize = 100_000;

/// One base cycle's flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cycle {
    /// The cycle's number from the base's start.
    pub k: u64,
    /// Time the base bore no load, s (rows in flight × the cycle's length / its rows).
    pub duration: f64,
    /// How far the centre of mass rose over the cycle: its highest minus its lowest height
    /// above the base, m.
    pub height: f64,
}

/// The flight of every whole cycle in a series: rows at times `t` (s) with the base's force
/// `force` (N) and the centre of mass's height above the base `z_cm` (m); the base starts at
/// `start` s with frequency `f` Hz; the bed weighs `weight` N.
pub fn cycles(
    t: &[f64],
    force: &[f64],
    z_cm: &[f64],
    start: f64,
    f: f64,
    weight: f64,
) -> Vec<Cycle> {
    let mut out = Vec::new();
    let mut k0 = 0usize;
    while k0 < t.len() {
        let c = cycles_since(t[k0], start, f).floor();
        // at least the row itself: a NaN time (c NaN) is a cycle of one row, never whole
        let mut k1 = k0 + 1;
        while k1 < t.len() && cycles_since(t[k1], start, f).floor() == c {
            k1 += 1;
        }
        // a whole cycle: rows from its first tenth to its last (the series' ends cut cycles)
        let first = cycles_since(t[k0], start, f) - c;
        let last = cycles_since(t[k1 - 1], start, f) - c;
        if c >= 0.0 && c.is_finite() && k1 - k0 >= 4 && first < 0.1 && last > 0.9 {
            let free = (k0..k1).filter(|&i| force[i] < FREE * weight).count();
            let (lo, hi) = z_cm[k0..k1]
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |a, &z| {
                    (a.0.min(z), a.1.max(z))
                });
            out.push(Cycle {
                k: c as u64,
                duration: free as f64 / (k1 - k0) as f64 / f,
                height: hi - lo,
            });
        }
        k0 = k1;
    }
    out
}

/// The packing (area) fraction in horizontal bins of height `bin` (m) from the base up to the
/// highest particle top, across `width` (m): each disk's area split between the bins by its
/// chords.
pub fn packing(grains: &[Grain], width: f64, bin: f64) -> Vec<f64> {
    if !(bin > 0.0 && bin.is_finite()) {
        return Vec::new();
    }
    // a grain with a non-finite height is left out; the profile reaches at most MAX_BINS bins
    let ok = |g: &&Grain| (g.z + g.r).is_finite() && g.x.is_finite();
    let top = grains
        .iter()
        .filter(ok)
        .map(|g| g.z + g.r)
        .fold(0.0f64, f64::max);
    let n = ((top / bin).ceil().min(MAX_BINS as f64) as usize).max(1);
    let mut area = vec![0.0; n];
    for g in grains.iter().filter(ok) {
        let (lo, hi) = (g.z - g.r, g.z + g.r);
        let j0 = ((lo / bin).floor().max(0.0) as usize).min(n - 1);
        let j1 = ((hi / bin).floor().max(0.0) as usize).min(n - 1);
        for (j, a) in area.iter_mut().enumerate().take(j1 + 1).skip(j0) {
            let (a0, a1) = (j as f64 * bin - g.z, (j + 1) as f64 * bin - g.z);
            *a += below(g.r, a1) - below(g.r, a0);
        }
    }
    area.iter().map(|a| a / (width * bin)).collect()
}

/// The area of a disk of radius r below the height y from its centre.
fn below(r: f64, y: f64) -> f64 {
    let y = y.clamp(-r, r);
    r * r * (PI / 2.0 + (y / r).asin()) + y * (r * r - y * y).sqrt()
}

/// A bin is dense at half the bed's median packing fraction or more.
pub const DENSE: f64 = 0.5;
/// A bin is void below a quarter of the bed's median packing fraction.
pub const VOID: f64 = 0.25;

/// The void layers of a packing profile (bins of `bin` m): runs of void bins with a dense bin
/// somewhere below and somewhere above them, against the median of the non-empty bins.
/// Returns the heights of the voids' centres above the base, m.
pub fn voids(phi: &[f64], bin: f64) -> Vec<f64> {
    let mut filled: Vec<f64> = phi.iter().copied().filter(|&p| p > 0.0).collect();
    if filled.is_empty() {
        return Vec::new();
    }
    filled.sort_by(f64::total_cmp);
    let med = filled[filled.len() / 2];
    let dense: Vec<bool> = phi.iter().map(|&p| p >= DENSE * med).collect();
    let (Some(first), Some(last)) = (
        dense.iter().position(|&d| d),
        dense.iter().rposition(|&d| d),
    ) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut j = first;
    while j < last {
        if phi[j] < VOID * med {
            let s = j;
            while j < last && phi[j] < VOID * med {
                j += 1;
            }
            out.push(0.5 * (s + j) as f64 * bin);
        }
        j += 1;
    }
    out
}

/// A void's two sides differ in their heavy number fraction by at least this for the void to
/// part a heavy band from a light one.
pub const LIFTED: f64 = 0.2;

/// Whether one of the void layers at heights `voids` (m, [`voids`]) parts a heavy band above
/// from a light one below: the particles above it (centres higher) hold a heavy (`heavy`)
/// number fraction at least [`LIFTED`] above those below it. The second reading of the
/// seed's "layer separation" (the first: any void layer inside the bed).
pub fn heavy_lifted(grains: &[Grain], voids: &[f64], heavy: u32) -> bool {
    voids.iter().any(|&zv| {
        let (mut up, mut up_h, mut down, mut down_h) = (0usize, 0usize, 0usize, 0usize);
        for g in grains {
            let h = (g.species == heavy) as usize;
            if g.z > zv {
                up += 1;
                up_h += h;
            } else {
                down += 1;
                down_h += h;
            }
        }
        up > 0 && down > 0 && up_h as f64 / up as f64 - down_h as f64 / down as f64 >= LIFTED
    })
}

/// The mean flight over cycles: (duration s, height m); None without cycles.
pub fn mean_flight(c: &[Cycle]) -> (Option<f64>, Option<f64>) {
    (
        mean(c.iter().map(|c| c.duration)),
        mean(c.iter().map(|c| c.height)),
    )
}
