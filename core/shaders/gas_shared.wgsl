// Records and helpers of the gas passes. Keep in sync with src/base/gas.rs (a test compares
// the offsets naga computes with the Rust ones).

const VOLUME_SCALE: f32 = 536870912.0;
// drag sums in two i32 each: x·scale = hi·DRAG_SPLIT + lo (src/base/gas.rs split_fixed)
const DRAG_SPLIT: f32 = 4096.0;
const DRAG_WORDS: u32 = 6u;

struct GasParams {
    nx: u32,
    nz: u32,
    lid: u32,
    n_particles: u32,
    h: vec2<f32>,
    slab: f32,
    viscosity: f32,
    density: f32,
    wen_yu_exponent: f32,
    delta_t: f32,
    inflow: f32,
    drag_scale: f32,
    gravity: f32,
    omega_sor: f32,
    eps_min: f32,
    every: u32,
    max_sweeps: u32,
    tolerance: f32,
    // beds advanced together; each has its own grid of nx × nz cells (arrays hold them one
    // after another) and n_particles / replicas particles
    replicas: u32,
}

struct GasCell {
    u: vec2<f32>,
    grad_p: vec2<f32>,
    eps: f32,
    p: f32,
    beta_s: f32,
    _pad: f32,
}

// The gas grid's bookkeeping on the device.
struct GasControl {
    // 1 once an update has run (the first starts from rest)
    started: u32,
    // sweeps the last update took
    sweeps: u32,
    // the last update's residual, 1/s
    residual: f32,
    // solves that ran whole (every invocation with loop budget left at the end), which the
    // host checks against the updates it dispatched
    solved: u32,
}

struct Coef {
    w: f32,
    e: f32,
    s: f32,
    n: f32,
    diag: f32,
}

// scalars only: the Rust side is [f32; 5] (stride 20)
struct Read {
    ux: f32,
    uz: f32,
    gx: f32,
    gz: f32,
    beta_s: f32,
}

// whether this step updates the gas: `total` is control.total − 1, the steps begun before
// this one (begin_step counts them; the host writes the count modulo gas.every at each batch)
fn gas_step_now(total: u32, g: GasParams) -> bool {
    return total % g.every == 0u;
}

fn particle_volume(r: f32) -> f32 {
    return 4.0 / 3.0 * 3.14159265358979 * r * r * r;
}

// The replica of particle i.
fn gas_replica(g: GasParams, i: u32) -> u32 {
    return i / (g.n_particles / g.replicas);
}

fn container_centre(q: Particle, frame: BaseFrame) -> vec2<f32> {
    return vec2<f32>(q.pos.x + q.pos_lo.x, (q.pos.y - frame.base_z) + (q.pos_lo.y - frame.base_z_lo));
}

struct Stencil {
    idx: vec4<u32>,
    w: vec4<f32>,
}

fn stencil(g: GasParams, x: f32, z: f32) -> Stencil {
    let fx = x / g.h.x - 0.5;
    let fz = z / g.h.y - 0.5;
    let i0 = floor(fx);
    let j0 = floor(fz);
    let tx = fx - i0;
    let tz = fz - j0;
    let ia = min(u32(max(i0, 0.0)), g.nx - 1u);
    let ib = min(u32(max(i0 + 1.0, 0.0)), g.nx - 1u);
    let ja = min(u32(max(j0, 0.0)), g.nz - 1u);
    let jb = min(u32(max(j0 + 1.0, 0.0)), g.nz - 1u);
    var s: Stencil;
    s.idx = vec4<u32>(ja * g.nx + ia, ja * g.nx + ib, jb * g.nx + ia, jb * g.nx + ib);
    s.w = vec4<f32>((1.0 - tx) * (1.0 - tz), tx * (1.0 - tz), (1.0 - tx) * tz, tx * tz);
    return s;
}

// β/(1 − ε): Ergun below ε = 0.8, Wen–Yu (Schiller–Naumann C_D) above. Mirror of
// gas::beta_over_solid.
fn beta_over_solid(eps: f32, w: f32, d: f32, g: GasParams) -> f32 {
    let mu = g.viscosity;
    let rho = g.density;
    if (eps < 0.8) {
        return 150.0 * (1.0 - eps) * mu / (eps * d * d) + 1.75 * rho * w / d;
    }
    let re = eps * rho * w * d / mu;
    var cdw: f32;
    if (re < 1000.0) {
        cdw = 24.0 * mu / (eps * rho * d) * (1.0 + 0.15 * pow(re, 0.687));
    } else {
        cdw = 0.44 * w;
    }
    return 0.75 * cdw * eps * rho * pow(eps, g.wen_yu_exponent) / d;
}

fn fixed_point(x: f32, scale: f32) -> i32 {
    return i32(clamp(round(x * scale), -2.0e9, 2.0e9));
}

// (hi, lo) with x·scale ≈ hi·DRAG_SPLIT + lo, lo in [0, DRAG_SPLIT]. Mirror of gas::split_fixed.
fn split_fixed(x: f32, scale: f32) -> vec2<i32> {
    let y = x * scale;
    let hi = floor(y / DRAG_SPLIT);
    let lo = round(y - hi * DRAG_SPLIT);
    return vec2<i32>(i32(clamp(hi, -2.0e9, 2.0e9)), i32(lo));
}

fn join_fixed(hi: i32, lo: i32, scale: f32) -> f32 {
    return (f32(hi) * DRAG_SPLIT + f32(lo)) / scale;
}

// A cell's deposited drag sums from their words, (D, D·v_x, D·v_z). Mirror of gas::cell_drag.
fn cell_drag_of(w: array<i32, 6>, g: GasParams) -> vec3<f32> {
    return vec3<f32>(join_fixed(w[0], w[1], g.drag_scale), join_fixed(w[2], w[3], g.drag_scale), join_fixed(w[4], w[5], g.drag_scale));
}

// β/(1 − ε) per solid volume from a cell's D; 0 where it holds no solid. Mirror of
// cpu::gas::beta_solid.
fn beta_solid(d: f32, eps: f32) -> f32 {
    if (eps < 1.0) {
        return d / (1.0 - eps);
    }
    return 0.0;
}

// Particle i (q, in its replica's frame) on its replica's grid: the replica, its first cell
// and the bilinear stencil of its centre in the container frame. Shared by the passes that read or deposit at
// particles (gas_deposit, gas_beta, gas_drag).
struct AtParticle {
    r: u32,
    block: u32,
    st: Stencil,
}

fn at_particle(g: GasParams, i: u32, q: Particle, frame: BaseFrame) -> AtParticle {
    let r = gas_replica(g, i);
    let c = container_centre(q, frame);
    return AtParticle(r, r * g.nx * g.nz, stencil(g, c.x, c.y));
}

// The particle's volume as a fraction of one cell's.
fn volume_fraction(g: GasParams, q: Particle) -> f32 {
    return particle_volume(q.radius) / (g.h.x * g.h.y * g.slab);
}

// Faces of every replica's grid, one replica's block after another: x-faces first
// ((nx + 1) × nz), then z-faces (nx × (nz + 1)).
fn gas_faces(g: GasParams) -> u32 {
    return (g.nx + 1u) * g.nz + g.nx * (g.nz + 1u);
}

const FACE_WALL: u32 = 0u; // an x-face on a side wall
const FACE_X: u32 = 1u;    // an x-face between cells lo (west) and hi (east)
const FACE_BASE: u32 = 2u; // the z-face under the bottom cell hi
const FACE_TOP: u32 = 3u;  // the z-face over the top cell lo
const FACE_Z: u32 = 4u;    // a z-face between cells lo (below) and hi (above)

struct Face {
    kind: u32,
    // the replica
    rep: u32,
    // the face's index in ux, fx, kx (x-faces) or uz, fz, kz (z-faces), over all replicas
    at: u32,
    // its cells (over all replicas), where it has them
    lo: u32,
    hi: u32,
}

// Face `id` (< gas_faces · replicas), as gas_predict and gas_correct number them.
fn face_of(g: GasParams, id: u32) -> Face {
    let nx = g.nx;
    let nz = g.nz;
    let n_x = (nx + 1u) * nz;
    let n_z = nx * (nz + 1u);
    let rep = id / (n_x + n_z);
    let f = id % (n_x + n_z);
    let co = rep * nx * nz;
    if (f < n_x) {
        let j = f / (nx + 1u);
        let i = f % (nx + 1u);
        if (i == 0u || i == nx) {
            return Face(FACE_WALL, rep, rep * n_x + f, 0u, 0u);
        }
        return Face(FACE_X, rep, rep * n_x + f, co + j * nx + i - 1u, co + j * nx + i);
    }
    let at = rep * n_z + f - n_x;
    let j = (f - n_x) / nx;
    let i = (f - n_x) % nx;
    if (j == 0u) {
        return Face(FACE_BASE, rep, at, 0u, co + i);
    }
    if (j == nz) {
        return Face(FACE_TOP, rep, at, co + (nz - 1u) * nx + i, 0u);
    }
    return Face(FACE_Z, rep, at, co + (j - 1u) * nx + i, co + j * nx + i);
}

// Cell c (over all replicas) and the indices of its four faces, as gas_rhs and gas_cells
// read them.
struct CellFaces {
    i: u32,
    j: u32,
    // x-faces west and east, in ux, fx, kx
    w: u32,
    e: u32,
    // z-faces south and north, in uz, fz, kz
    s: u32,
    n: u32,
}

fn cell_faces(g: GasParams, c: u32) -> CellFaces {
    let nx = g.nx;
    let nz = g.nz;
    let rep = c / (nx * nz);
    let fxo = rep * (nx + 1u) * nz;
    let fzo = rep * nx * (nz + 1u);
    let i = (c % (nx * nz)) % nx;
    let j = (c % (nx * nz)) / nx;
    let w = fxo + j * (nx + 1u) + i;
    let s = fzo + j * nx + i;
    return CellFaces(i, j, w, w + 1u, s, s + nx);
}
