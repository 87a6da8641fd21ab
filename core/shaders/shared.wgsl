// Records shared by every pass. Keep in sync with src/base/layout.rs (a test compares the
// offsets naga computes for these structs with the Rust ones).

const MAX_SLOTS: u32 = 12u;
const MAX_NEIGHBOURS: u32 = 24u;
const MAX_SPECIES: u32 = 4u;
const EMPTY: u32 = 0xffffffffu;
const WALL_ID: u32 = 0xffff0000u;
const WG_SIZE: u32 = 64u;

struct Particle {
    pos: vec2<f32>,
    vel: vec2<f32>,
    angle: f32,
    omega: f32,
    radius: f32,
    species: u32,
    pos_lo: vec2<f32>,
}

struct Slot {
    partner: u32,
    delta_t: f32,
}

struct Force {
    force: vec2<f32>,
    torque: f32,
    base_fz: f32,
}

struct Wall {
    a: vec2<f32>,
    b: vec2<f32>,
}

struct Law {
    k_n: f32,
    k_t: f32,
    mu: f32,
    delta_r: f32,
    mu_roll: f32,
    cohesion: f32,
    _pad0: f32,
    _pad1: f32,
}

struct SpeciesConst {
    mass: f32,
    inertia: f32,
    radius: f32,
    _pad: f32,
}

struct Params {
    n_particles: u32,
    n_walls: u32,
    grid_nx: u32,
    grid_nz: u32,
    cell: vec2<f32>,
    delta_t: f32,
    gravity: f32,
    integrator: u32,
    n_species: u32,
    skin: f32,
    // 1.0, read at run time so that the compiler cannot simplify the exact two-sum away
    one: f32,
    particle: Law,
    wall: Law,
    species: array<SpeciesConst, 4>,
    // [a * MAX_SPECIES + b] as vec4 rows: element (a, b) is c_n_pp[a][b]
    c_n_pp: array<vec4<f32>, 4>,
    c_t_pp: array<vec4<f32>, 4>,
    c_n_pw: vec4<f32>,
    c_t_pw: vec4<f32>,
    // beds advanced together (an ensemble; 1 for a single run), each of replica_particles
    // consecutive ids, each with its own block of grid_nx × grid_nz cells and its own frames
    replicas: u32,
    replica_particles: u32,
    _pad2: u32,
    _pad3: u32,
}

struct BaseFrame {
    base_z: f32,
    base_vz: f32,
    base_z_lo: f32,
    base_az: f32,
}

// Each replica's rebuild bookkeeping: the largest squared displacement since its last build
// (f32 bits) and whether it rebuilds its lists this step.
struct ReplicaControl {
    max_moved: atomic<u32>,
    stale: u32,
}

struct ReplicaView {
    max_moved: u32,
    stale: u32,
}

// The GPU's own bookkeeping: which step of the batch this is (its frames are
// frames[step * replicas + r]), whether some replica rebuilds its lists, the overflow flags,
// and each replica's rebuild record.
struct Control {
    step: u32,
    // 1 when some replica rebuilds this step (set by begin_step, cleared by integrate)
    stale: atomic<u32>,
    _reserved: u32,
    list_needed: atomic<u32>,
    list_particle: atomic<u32>,
    slot_needed: atomic<u32>,
    slot_particle: atomic<u32>,
    total: u32,
    replica: array<ReplicaControl>,
}

// The same record for passes that only read it.
struct ControlView {
    step: u32,
    stale: u32,
    _reserved: u32,
    list_needed: u32,
    list_particle: u32,
    slot_needed: u32,
    slot_particle: u32,
    total: u32,
    replica: array<ReplicaView>,
}

// Whether this invocation's chunk still has loop budget here. A software adapter (llvmpipe)
// gives each 8-wide chunk of invocations one budget of loop trips per dispatch and, once it is
// spent, ends every loop after its current trip without an error (src/gpu/budget.rs). A loop
// of two trips whose count the compiler cannot know (`n` is any value >= 1 read at run time,
// so the loop is not unrolled) finishes its second trip only while budget is left.
fn budget_left(n: u32) -> bool {
    let trips = min(n, 1u) + 1u;
    var done = 0u;
    for (var q = 0u; q < trips; q = q + 1u) {
        done = done + 1u;
    }
    return done == 2u;
}

// Whether a bed rebuilds its lists this step: some particle has moved half the skin since the
// last build (`moved_bits`: the largest squared displacement, f32 bits). Mirror:
// src/cpu/begin_step.rs.
fn lists_stale(p: Params, moved_bits: u32) -> bool {
    let moved = bitcast<f32>(moved_bits);
    let half = 0.5 * p.skin;
    return moved >= half * half;
}

// The replica particle i belongs to.
fn replica_of(p: Params, i: u32) -> u32 {
    return i / p.replica_particles;
}

// Cells in each replica's block.
fn replica_cells(p: Params) -> u32 {
    return p.grid_nx * p.grid_nz;
}

fn cell_coords(p: Params, frame: BaseFrame, pos: vec2<f32>) -> vec2<u32> {
    let cx = clamp(floor(pos.x / p.cell.x), 0.0, f32(p.grid_nx - 1u));
    let cz = clamp(floor((pos.y - frame.base_z) / p.cell.y), 0.0, f32(p.grid_nz - 1u));
    return vec2<u32>(u32(cx), u32(cz));
}
