// Integrate pass: Newton for translation and rotation, gravity along −z; symplectic Euler
// (integrator 0) or the seed's explicit Euler (1). Positions are (pos + pos_lo), advanced
// with an exact two-sum. Each workgroup reduces the largest squared displacement since the
// lists were built for (at most) the first two replicas it spans, then raises each one's
// max_moved once. Mirror: src/cpu/integrate.rs.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> control: Control;
@group(0) @binding(2) var<storage, read> forces: array<Force>;
@group(0) @binding(3) var<storage, read_write> particles: array<Particle>;
@group(0) @binding(4) var<storage, read> built_at: array<vec2<f32>>;
// @item

// Knuth's two-sum: s + e = a + b exactly. Every intermediate is multiplied by params.one
// (1.0, unknown to the compiler): a compiler that treats floats as reals (reassociation, as
// Mesa's does) would otherwise see a - (s - (s - a)) = 0 and fold the error away.
fn two_sum(a: f32, b: f32) -> vec2<f32> {
    let one = params.one;
    let s = (a + b) * one;
    let bb = (s - a) * one;
    let av = (s - bb) * one;
    return vec2<f32>(s, (a - av) * one + (b - bb));
}

// integrate on one particle: moves it and returns its squared displacement since its
// lists were built (f32 bits, comparable as u32 since it is not negative).
fn integrate_item(i: u32) -> u32 {
    var q = particles[i];
    let f = forces[i];
    let dt = params.delta_t;
    let s = params.species[q.species];
    let a = vec2<f32>(f.force.x / s.mass, f.force.y / s.mass - params.gravity);
    let alpha = f.torque / s.inertia;
    var v = q.vel;
    if (params.integrator == 0u) {
        q.vel = vec2<f32>(q.vel.x + a.x * dt, q.vel.y + a.y * dt);
        q.omega = q.omega + alpha * dt;
        v = q.vel;
    }
    let sx = two_sum(q.pos.x, v.x * dt + q.pos_lo.x);
    let sz = two_sum(q.pos.y, v.y * dt + q.pos_lo.y);
    q.pos = vec2<f32>(sx.x, sz.x);
    q.pos_lo = vec2<f32>(sx.y, sz.y);
    q.angle = q.angle + q.omega * dt;
    if (params.integrator != 0u) {
        q.vel = vec2<f32>(q.vel.x + a.x * dt, q.vel.y + a.y * dt);
        q.omega = q.omega + alpha * dt;
    }
    particles[i] = q;
    let d = q.pos - built_at[i];
    return bitcast<u32>(d.x * d.x + d.y * d.y);
}

// @entry
var<workgroup> wg_moved: array<atomic<u32>, 2>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    if (lid.x < 2u) {
        atomicStore(&wg_moved[lid.x], 0u);
    }
    workgroupBarrier();
    let i = gid.x;
    // the replica of the workgroup's first particle
    let r0 = (wid.x * 64u) / params.replica_particles;
    if (i < params.n_particles) {
        let moved = integrate_item(i);
        let r = replica_of(params, i);
        if (r - r0 < 2u) {
            atomicMax(&wg_moved[r - r0], moved);
        } else {
            atomicMax(&control.replica[r].max_moved, moved);
        }
    }
    workgroupBarrier();
    if (lid.x < 2u && r0 + lid.x < params.replicas) {
        atomicMax(&control.replica[r0 + lid.x].max_moved, atomicLoad(&wg_moved[lid.x]));
    }
    if (gid.x == 0u) {
        atomicStore(&control.stale, 0u);
    }
}
