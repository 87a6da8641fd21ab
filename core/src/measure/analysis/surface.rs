//! The free surface at the strobe phase: its profile h(x), the heap angle (a peaked fit) and
//! the tilt (the best linear slope), both in degrees, and whether the tilt flips.

use super::Grain;

/// The free surface h(x) in `n` equal columns across `width` (m): per column the highest
/// particle top (centre height above the base + radius, m) among the particles whose centre
/// lies in it and that touch the bed (another centre within [`TOUCH`] × the sum of the radii:
/// a particle in flight above the surface does not count). None for an empty column.
pub fn profile(grains: &[Grain], width: f64, n: usize) -> Vec<Option<f64>> {
    let n = n.max(1);
    let col = width / n as f64;
    let mut h: Vec<Option<f64>> = vec![None; n];
    for (g, _) in grains.iter().zip(touching(grains)).filter(|(_, t)| *t) {
        let i = ((g.x / col).floor().max(0.0) as usize).min(n - 1);
        let top = g.z + g.r;
        h[i] = Some(h[i].map_or(top, |v: f64| v.max(top)));
    }
    h
}

/// For each particle, whether it touches the bed: another centre lies within [`TOUCH`] × the
/// sum of their radii. A particle in flight above the surface (the splash layer) does not.
pub fn touching(grains: &[Grain]) -> Vec<bool> {
    let mut order: Vec<usize> = (0..grains.len()).collect();
    order.sort_by(|&a, &b| grains[a].x.total_cmp(&grains[b].x));
    let reach = grains.iter().map(|g| g.r).fold(0.0f64, f64::max) * 2.0 * TOUCH;
    let mut out = vec![false; grains.len()];
    for (k, &a) in order.iter().enumerate() {
        let g = grains[a];
        let near = |&&b: &&usize| {
            let o = grains[b];
            b != a && (o.x - g.x).powi(2) + (o.z - g.z).powi(2) < (TOUCH * (o.r + g.r)).powi(2)
        };
        let lo = order[..k]
            .iter()
            .rev()
            .take_while(|&&b| g.x - grains[b].x < reach);
        let hi = order[k + 1..]
            .iter()
            .take_while(|&&b| grains[b].x - g.x < reach);
        out[a] = lo.clone().any(|b| near(&b)) || hi.clone().any(|b| near(&b));
    }
    out
}

/// Two particles touch the bed together when their centres lie within this many times the
/// sum of their radii.
pub const TOUCH: f64 = 1.2;

/// The columns' centres and heights where a profile has a height, m.
fn points(h: &[Option<f64>], width: f64) -> Vec<(f64, f64)> {
    let col = width / h.len().max(1) as f64;
    h.iter()
        .enumerate()
        .filter_map(|(i, v)| v.map(|z| ((i as f64 + 0.5) * col, z)))
        .collect()
}

/// Least squares of z = a + s·f(x): (a, s, residual sum of squares).
fn line(p: &[(f64, f64)], f: impl Fn(f64) -> f64) -> Option<(f64, f64, f64)> {
    let n = p.len() as f64;
    let (sx, sz) = p.iter().fold((0.0, 0.0), |a, q| (a.0 + f(q.0), a.1 + q.1));
    let (mx, mz) = (sx / n, sz / n);
    let (mut sxx, mut sxz) = (0.0, 0.0);
    for q in p {
        sxx += (f(q.0) - mx).powi(2);
        sxz += (f(q.0) - mx) * (q.1 - mz);
    }
    if p.len() < 3 || sxx <= 0.0 {
        return None;
    }
    let s = sxz / sxx;
    let a = mz - s * mx;
    let rss = p.iter().map(|q| (q.1 - a - s * f(q.0)).powi(2)).sum();
    Some((a, s, rss))
}

/// The tilt of a profile across `width` (m): the slope of its least-squares line, degrees
/// (positive: higher at the right wall).
pub fn tilt(h: &[Option<f64>], width: f64) -> Option<f64> {
    line(&points(h, width), |x| x).map(|(_, s, _)| s.atan().to_degrees())
}

/// The heap of a profile: the tent h = a − s·|x − x_p| fitted by least squares, with its
/// peak x_p (m) tried at every column boundary and centre of the middle 80 % of the width.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Heap {
    /// atan(s), degrees: positive for a heap (peaked), negative for a valley.
    pub angle: f64,
    /// The peak's place across the cell, m.
    pub peak: f64,
}

/// [`Heap`] of a profile across `width` (m).
pub fn heap(h: &[Option<f64>], width: f64) -> Option<Heap> {
    let p = points(h, width);
    let n = h.len().max(1);
    let col = width / n as f64;
    let mut best: Option<(f64, Heap)> = None;
    for k in 0..=2 * n {
        let xp = k as f64 * col / 2.0;
        if xp < 0.1 * width || xp > 0.9 * width {
            continue;
        }
        if let Some((_, s, rss)) = line(&p, |x| -(x - xp).abs()) {
            if best.is_none_or(|b| rss < b.0) {
                let angle = s.atan().to_degrees();
                best = Some((rss, Heap { angle, peak: xp }));
            }
        }
    }
    best.map(|b| b.1)
}

/// The tilt's flips over a series: the tilt (degrees) at times `t` (s) flips when it passes
/// from beyond +[`FLIP_DEG`] to beyond −[`FLIP_DEG`] or back.
#[derive(Debug, Clone, PartialEq)]
pub struct Flips {
    /// The times of the flips, s.
    pub at: Vec<f64>,
    /// Twice the mean time between flips (a whole oscillation), s; None below two flips.
    pub period: Option<f64>,
}

/// A tilt within ±this many degrees of level counts as neither side.
pub const FLIP_DEG: f64 = 2.0;

pub fn flips(t: &[f64], tilt: &[Option<f64>]) -> Flips {
    let mut side = 0.0;
    let mut at = Vec::new();
    for (&t, v) in t.iter().zip(tilt) {
        let Some(v) = *v else { continue };
        let s = if v > FLIP_DEG {
            1.0
        } else if v < -FLIP_DEG {
            -1.0
        } else {
            continue;
        };
        if side != 0.0 && s != side {
            at.push(t);
        }
        side = s;
    }
    let period = (at.len() >= 2).then(|| 2.0 * (at[at.len() - 1] - at[0]) / (at.len() - 1) as f64);
    Flips { at, period }
}

/// The share of the tilts (degrees, None left out) whose sign is the one most of them have: 1
/// for a tilt held one way all along, about 0.5 for a level surface whose tilt is noise either
/// way. None without tilts.
pub fn persistence(tilt: &[Option<f64>]) -> Option<f64> {
    let signs: Vec<f64> = tilt.iter().flatten().map(|x| x.signum()).collect();
    let up = signs.iter().filter(|&&x| x > 0.0).count();
    (!signs.is_empty()).then(|| up.max(signs.len() - up) as f64 / signs.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::rng::Rng;

    #[test]
    fn a_held_tilt_persists_and_noise_does_not() {
        let mut rng = Rng::new(9);
        // ±1° of noise about 3°: held one way; about 0°: either way
        let held: Vec<Option<f64>> = (0..200)
            .map(|_| Some(3.0 + 2.0 * (rng.uniform() - 0.5)))
            .collect();
        let level: Vec<Option<f64>> = (0..200)
            .map(|_| Some(2.0 * (rng.uniform() - 0.5)))
            .collect();
        let (p_held, p_level) = (persistence(&held).unwrap(), persistence(&level).unwrap());
        println!("persistence: held {p_held}, level {p_level}");
        assert_eq!(p_held, 1.0);
        // 200 signs at random: 0.5 within 3 binomial standard errors (0.106)
        assert!(p_level < 0.5 + 0.106, "{p_level}");
        assert_eq!(persistence(&[None, None]), None);
    }
}
