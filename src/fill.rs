//! Initial fill: random non-overlapping placement (random sequential addition over a hash
//! grid) in the lower part of the container, species in random order, the tracer first at
//! the bottom, the other ids then given in spatial order (rows from the base up). Settling under gravity happens in [`crate::sim::Simulation::settle`].

use crate::layout::{Particle, Wall};
use crate::model::Model;
use crate::rng::Rng;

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
    // ids in spatial order, row by row from the base (the tracer stays first): a thread's
    // share of the ids is then a compact band of the bed, and the threads of the CPU team
    // share only the particles along the band's edges instead of every other neighbour
    let first = s.tracer.is_some() as usize;
    let row = 2.0 * model.d_max();
    placed[first..].sort_by(|a, b| {
        let key = |p: &Particle| ((p.pos[1] as f64 / row).floor() as i64, p.pos[0]);
        let (ka, kb) = (key(a), key(b));
        ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
    });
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
        let q = crate::cpu::contacts::closest_on_segment([x as f32, z as f32], wall.a, wall.b);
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
