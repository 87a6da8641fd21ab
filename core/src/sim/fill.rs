//! Initial fill. By default (`fill.packing = "dense"`, `fill.mix = "layered"`) the particles
//! are dropped row by row onto the base and onto each other, close to their settled packing,
//! in a species order that gives every row the scenario's fractions (species random within a
//! row): the bed starts mixed, so the segregation index measures segregation and not the draw,
//! and settling only lets the rows sink into each other. `mix = "random"` orders the species
//! at random instead; `packing = "loose"` is the earlier fill (random non-overlapping places at
//! an area fraction of 0.35, species drawn independently). The tracer is first, at the bottom;
//! the other ids are then given in spatial order (rows from the base up). Settling under
//! gravity happens in [`crate::sim::Simulation::settle`].

use crate::common::layout::{Particle, Wall};
use crate::common::model::Model;
use crate::common::rng::Rng;
use crate::common::scenario::{Mix, Packing};
use crate::common::stop::interrupted;
use crate::cpu::law::closest_on_segment;

/// Area fraction the random placement aims for; it stops getting places near 0.55.
pub const PLACEMENT_FRACTION: f64 = 0.35;
const ATTEMPTS: usize = 400;

#[derive(Debug)]
pub struct FillError(pub String);

impl std::fmt::Display for FillError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for FillError {}

/// Places every particle of the model; particle 0 is the tracer when there is one.
pub fn fill(model: &Model) -> Result<Vec<Particle>, FillError> {
    let mut placed = match model.scenario.fill.packing {
        Packing::Dense => dense(model)?,
        Packing::Loose => loose(model)?,
    };
    // ids in spatial order, row by row from the base (the tracer stays first): a thread's
    // share of the ids is then a compact band of the bed, and the threads of the CPU team
    // share only the particles along the band's edges instead of every other neighbour
    let first = model.scenario.tracer.is_some() as usize;
    let row = 2.0 * model.d_max();
    placed[first..].sort_by(|a, b| {
        let key = |p: &Particle| ((p.pos[1] as f64 / row).floor() as i64, p.pos[0]);
        let (ka, kb) = (key(a), key(b));
        ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
    });
    Ok(placed)
}

/// Clearance factor between placed particles and from the walls.
const CLEAR: f64 = 1.001;
/// Most f32 spacings a particle the walls' rounding leaves no place is moved inward.
const NUDGES: usize = 64;

/// The species of every particle but the tracer, in the order the dense fill places them
/// (row after row from the base, left to right), and the tracer's species.
///
/// `layered`: every species is spread evenly over the sequence — particle j of the N_k of
/// species k gets the key (j + U)/N_k (U uniform in [0, 1); the tracer is its species' j = 0)
/// and the sequence is sorted by key, so that any stretch of m places holds m N_k/N ± 1 of
/// species k — and then shuffled within each stretch of `layer` places (a row's worth).
/// `random`: a shuffle of all of them.
fn species_order(model: &Model, rng: &mut Rng, layer: usize) -> (Vec<u32>, Option<usize>) {
    let s = &model.scenario;
    let tracer = s.tracer.as_ref().map(|t| s.tracer_species(t));
    let counts = &model.counts;
    match s.fill.mix {
        Mix::Random => {
            let mut order: Vec<u32> = Vec::new();
            for (k, &c) in counts.iter().enumerate() {
                let c = c as usize - (tracer == Some(k)) as usize;
                order.extend(std::iter::repeat_n(k as u32, c));
            }
            rng.shuffle(&mut order);
            (order, tracer)
        }
        Mix::Layered => {
            let mut keyed: Vec<(f64, u32)> = Vec::new();
            for (k, &c) in counts.iter().enumerate() {
                let skip = (tracer == Some(k)) as u32;
                for j in skip..c {
                    keyed.push(((j as f64 + rng.uniform()) / c as f64, k as u32));
                }
            }
            keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut order: Vec<u32> = keyed.into_iter().map(|(_, k)| k).collect();
            // the tracer holds the first place of the first stretch
            let first = layer.saturating_sub(tracer.is_some() as usize).max(1);
            let len = order.len();
            let (head, rest) = order.split_at_mut(first.min(len));
            rng.shuffle(head);
            for chunk in rest.chunks_mut(layer.max(1)) {
                rng.shuffle(chunk);
            }
            (order, tracer)
        }
    }
}

/// The row `row` of the fill marched from `order[next]` on, within `x_lo..x_hi`: each member's
/// place in `order` and its x, m, the slack spread over the gaps of each segment (a segment
/// ends at `obstacle`, the tracer's span on the base's row).
fn march_row(
    order: &[u32],
    next: usize,
    row: usize,
    (x_lo, x_hi): (f64, f64),
    radius: &dyn Fn(usize) -> f64,
    obstacle: Option<(f64, f64)>,
    gap: f64,
) -> Result<Vec<(usize, f64)>, FillError> {
    // march the row: (place in `order`, x); a new segment starts past the obstacle
    let mut members: Vec<(usize, f64)> = Vec::new();
    let mut segments: Vec<(usize, f64)> = Vec::new(); // (first member, right bound)
    let mut x = x_lo
        + if row % 2 == 1 {
            radius(order[next] as usize)
        } else {
            0.0
        };
    let mut seg_start = 0;
    let mut k = next;
    while k < order.len() {
        let r = radius(order[k] as usize);
        let mut cx = x + r * CLEAR;
        if let Some((a, b)) = obstacle {
            if cx + r > a && cx - r < b {
                segments.push((seg_start, a));
                seg_start = members.len();
                x = x.max(b);
                cx = x + r * CLEAR;
            }
        }
        if cx + r * CLEAR > x_hi {
            break;
        }
        members.push((k, cx));
        x = cx + r + gap;
        k += 1;
    }
    segments.push((seg_start, x_hi));
    if members.is_empty() {
        return Err(FillError(format!(
            "initial fill: a particle of {} m does not fit the fill's width ({} m)",
            2.0 * radius(order[next] as usize),
            x_hi - x_lo
        )));
    }
    // spread each segment's slack over its gaps
    for (s_idx, &(first, right)) in segments.iter().enumerate() {
        let end = segments.get(s_idx + 1).map_or(members.len(), |s| s.0);
        if end <= first {
            continue;
        }
        let (last, cx) = members[end - 1];
        let slack = (right - (cx + radius(order[last] as usize) * CLEAR)).max(0.0);
        let m = (end - first) as f64;
        for (j, member) in members[first..end].iter_mut().enumerate() {
            member.1 += slack * j as f64 / m;
        }
    }
    Ok(members)
}

/// The dense fill: rows from the base up, each marched from left to right with a small gap
/// (odd rows start half a diameter in, so that rows nest), the row's slack spread over its
/// gaps, and every particle dropped straight down onto the base or the particles below.
fn dense(model: &Model) -> Result<Vec<Particle>, FillError> {
    let s = &model.scenario;
    let mut rng = Rng::new(s.seed);
    let (w, h) = (s.container.width, s.container.height);
    let radius = |k: usize| s.species[k].diameter / 2.0;
    let (x_lo, x_hi) = (s.particles.x_min * w, s.particles.x_max * w);
    let n = s.particles.count as usize;
    let d_mean = model
        .counts
        .iter()
        .enumerate()
        .map(|(k, &c)| c as f64 * 2.0 * radius(k))
        .sum::<f64>()
        / n as f64;
    let layer = (((x_hi - x_lo) / d_mean).floor() as usize).max(1);
    let (order, tracer) = species_order(model, &mut rng, layer);
    let gap = 1e-3 * model.d_max();
    let mut placed: Vec<Particle> = Vec::with_capacity(n);
    let mut grid = Grid::new(w, h, model.d_max());
    // the tracer: on the base at its x, an obstacle the bottom row marches around
    let mut obstacle: Option<(f64, f64)> = None;
    if let (Some(tr), Some(k)) = (&s.tracer, tracer) {
        let r = radius(k);
        let x = (tr.x * w).clamp(r * CLEAR, w - r * CLEAR);
        let q = particle(x, r * CLEAR, r, k);
        grid.insert(&q, 0);
        placed.push(q);
        obstacle = Some((x - r - gap, x + r + gap));
    }
    let full = |placed: usize| {
        FillError(format!(
            "initial fill: placed {placed} of {n} particles before the container ({w} m × {h} m) \
             had no free place left; use fewer particles or a larger container"
        ))
    };
    let mut next = 0;
    let mut row = 0usize;
    while next < order.len() {
        if interrupted() {
            return Err(FillError("interrupted while filling".into()));
        }
        let members = march_row(
            &order,
            next,
            row,
            (x_lo, x_hi),
            &radius,
            obstacle.filter(|_| row == 0),
            gap,
        )?;
        for &(k, cx) in &members {
            let sp = order[k] as usize;
            let r = radius(sp);
            // dropped at x: the lowest free height clear of the walls, if below the top
            let drop = |placed: &[Particle], x: f64| -> Option<f64> {
                let mut z = grid.resting_height(placed, x, r, gap);
                let mut tries = 0;
                while !(grid.free(placed, x, z, r) && clear_of_walls(&model.walls, x, z, r)) {
                    z += 0.05 * r;
                    tries += 1;
                    if tries > 10_000 || z + r * CLEAR > h {
                        return None;
                    }
                }
                (z + r * CLEAR <= h).then_some(z)
            };
            // The row is marched within the fill's bounds in f64, the walls are f32: a wall
            // the rounding brings closer than the bound (w = 1.15 m is 1.1499999762 as f32)
            // takes a row's last particle's clearance, at every height. Such a particle is
            // moved inward by whole f32 spacings until it finds a place.
            let inward = if cx > 0.5 * (x_lo + x_hi) { -1.0 } else { 1.0 };
            let ulp = (cx.abs() as f32 * f32::EPSILON).max(f32::MIN_POSITIVE) as f64;
            let Some((cx, z)) = drop(&placed, cx).map(|z| (cx, z)).or_else(|| {
                (1..=NUDGES).find_map(|t| {
                    let x = cx + inward * t as f64 * ulp;
                    drop(&placed, x).map(|z| (x, z))
                })
            }) else {
                return Err(full(placed.len()));
            };
            let q = particle(cx, z, r, sp);
            grid.insert(&q, placed.len());
            placed.push(q);
        }
        next = members.last().unwrap().0 + 1;
        row += 1;
    }
    Ok(placed)
}

/// The loose fill: random sequential addition at an area fraction of 0.35 (growing the
/// region when it runs out of places), species in random order.
fn loose(model: &Model) -> Result<Vec<Particle>, FillError> {
    let s = &model.scenario;
    let mut rng = Rng::new(s.seed);
    let (w, h) = (s.container.width, s.container.height);
    let mut counts = model.counts.clone();
    let mut order: Vec<u32> = Vec::with_capacity(s.particles.count as usize);
    let mut placed: Vec<Particle> = Vec::with_capacity(s.particles.count as usize);
    let radius = |k: usize| s.species[k].diameter / 2.0;

    if let Some(tr) = &s.tracer {
        let k = s.tracer_species(tr);
        counts[k] -= 1;
        let r = radius(k);
        let x = (tr.x * w).clamp(r * 1.001, w - r * 1.001);
        placed.push(particle(x, r * 1.001, r, k));
    }
    for (k, &c) in counts.iter().enumerate() {
        order.extend(std::iter::repeat_n(k as u32, c as usize));
    }
    rng.shuffle(&mut order);

    let area: f64 = order
        .iter()
        .map(|&k| std::f64::consts::PI * radius(k as usize).powi(2))
        .sum();
    let fill_w = (s.particles.x_max - s.particles.x_min) * w;
    let mut top = (area / (PLACEMENT_FRACTION * fill_w)).clamp(model.d_max() * 2.0, h);
    let cell = model.d_max();
    let mut grid = Grid::new(w, h, cell);
    for q in &placed {
        grid.insert(q, 0);
    }
    for &k in order.iter() {
        let k = k as usize;
        let r = radius(k);
        loop {
            let mut done = false;
            for _ in 0..ATTEMPTS {
                let (xa, xb) = (s.particles.x_min * w, s.particles.x_max * w);
                let x = xa + r + rng.uniform() * (xb - xa - 2.0 * r).max(0.0);
                let z = r + rng.uniform() * (top - 2.0 * r).max(0.0);
                if grid.free(&placed, x, z, r) && clear_of_walls(&model.walls, x, z, r) {
                    let q = particle(x, z, r, k);
                    grid.insert(&q, placed.len());
                    placed.push(q);
                    done = true;
                    break;
                }
            }
            if done {
                break;
            }
            if top >= h {
                return Err(FillError(format!(
                    "initial fill: placed {} of {} particles before the container ({} m × {} m) had no free place left; \
                     use fewer particles or a larger container",
                    placed.len(),
                    s.particles.count,
                    w,
                    h
                )));
            }
            top = (top * 1.1).min(h);
        }
    }
    Ok(placed)
}

fn particle(x: f64, z: f64, r: f64, k: usize) -> Particle {
    Particle {
        pos: [x as f32, z as f32],
        radius: r as f32,
        species: k as u32,
        ..Default::default()
    }
}

fn clear_of_walls(walls: &[Wall], x: f64, z: f64, r: f64) -> bool {
    walls.iter().all(|wall| {
        let q = closest_on_segment([x as f32, z as f32], wall.a, wall.b);
        let d2 = (x - q[0] as f64).powi(2) + (z - q[1] as f64).powi(2);
        d2 > (r * 1.001).powi(2)
    })
}

/// A hash grid of placed particles for the overlap test.
struct Grid {
    nx: usize,
    nz: usize,
    cell: f64,
    cells: Vec<Vec<u32>>,
    /// Every placed particle by column, in the order placed.
    columns: Vec<Vec<u32>>,
}

impl Grid {
    fn new(w: f64, h: f64, cell: f64) -> Grid {
        let nx = ((w / cell).ceil() as usize).max(1);
        let nz = ((h / cell).ceil() as usize).max(1);
        Grid {
            nx,
            nz,
            cell,
            cells: vec![Vec::new(); nx * nz],
            columns: vec![Vec::new(); nx],
        }
    }
    fn coords(&self, x: f64, z: f64) -> (usize, usize) {
        let cx = ((x / self.cell) as usize).min(self.nx - 1);
        let cz = ((z / self.cell) as usize).min(self.nz - 1);
        (cx, cz)
    }
    fn insert(&mut self, q: &Particle, id: usize) {
        let (cx, cz) = self.coords(q.pos[0] as f64, q.pos[1] as f64);
        self.cells[cz * self.nx + cx].push(id as u32);
        self.columns[cx].push(id as u32);
    }
    /// The height a particle of radius `r` dropped straight down at `x` comes to rest at: on
    /// the base, or touching (with `gap`) the highest placed particle in its way. Only the
    /// top of each column is searched: the dense fill places row after row.
    fn resting_height(&self, placed: &[Particle], x: f64, r: f64, gap: f64) -> f64 {
        let mut z = r * CLEAR;
        let (cx, _) = self.coords(x, 0.0);
        let reach = (r + self.cell + gap) / self.cell;
        let span = reach.ceil() as usize;
        for gx in cx.saturating_sub(span)..=(cx + span).min(self.nx - 1) {
            let column = &self.columns[gx];
            for &j in column.iter().rev().take(48) {
                let q = &placed[j as usize];
                let dx = x - q.pos[0] as f64;
                let touch = r + q.radius as f64 + gap;
                if dx.abs() < touch {
                    z = z.max(q.pos[1] as f64 + (touch * touch - dx * dx).sqrt());
                }
            }
        }
        z
    }

    fn free(&self, placed: &[Particle], x: f64, z: f64, r: f64) -> bool {
        let (cx, cz) = self.coords(x, z);
        for gz in cz.saturating_sub(1)..=(cz + 1).min(self.nz - 1) {
            for gx in cx.saturating_sub(1)..=(cx + 1).min(self.nx - 1) {
                for &j in &self.cells[gz * self.nx + gx] {
                    let q = &placed[j as usize];
                    let d2 = (x - q.pos[0] as f64).powi(2) + (z - q.pos[1] as f64).powi(2);
                    let gap = (r + q.radius as f64) * 1.001;
                    if d2 < gap * gap {
                        return false;
                    }
                }
            }
        }
        true
    }
}
