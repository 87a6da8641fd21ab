// gas_beta (at each gas update, after gas_fields): each particle's drag coefficient β/(1 − ε)
// from ε at the particle (this update's), the gas velocity there (the last update's: the drag
// is implicit in the new one), its own slip and its own diameter — kept in reads for its
// drag until the next update — and the same coefficient deposited onto its four cells as the
// drag the gas feels (D, D·v_x, D·v_z in (hi, lo) i32 pairs with atomics: exact and
// order-independent). So the drag on the gas is minus the sum of the drags on the particles.
// Mirror: src/cpu/gas/beta.rs gas_beta (beta_one).

@group(0) @binding(0) var<uniform> gas: GasParams;
@group(0) @binding(1) var<storage, read> frames: array<BaseFrame>;
@group(0) @binding(2) var<storage, read> control: ControlView;
@group(0) @binding(3) var<storage, read> particles: array<Particle>;
@group(0) @binding(4) var<storage, read> eps: array<f32>;
@group(0) @binding(5) var<storage, read> cells: array<GasCell>;
@group(0) @binding(6) var<storage, read_write> reads: array<Read>;
@group(0) @binding(7) var<storage, read_write> drag: array<atomic<i32>>;
// @item

fn deposit(cell: u32, word: u32, x: f32) {
    let p = split_fixed(x, gas.drag_scale);
    atomicAdd(&drag[DRAG_WORDS * cell + 2u * word], p.x);
    atomicAdd(&drag[DRAG_WORDS * cell + 2u * word + 1u], p.y);
}

// gas_beta on one particle: i indexes them over all replicas.
fn gas_beta_item(i: u32, step: u32) {
    let q = particles[i];
    let frame = frames[step * gas.replicas + gas_replica(gas, i)];
    let at = at_particle(gas, i, q, frame);
    var u = vec2<f32>(0.0, 0.0);
    var e = 0.0;
    for (var k = 0u; k < 4u; k = k + 1u) {
        let cell = at.block + at.st.idx[k];
        u = vec2<f32>(u.x + at.st.w[k] * cells[cell].u.x, u.y + at.st.w[k] * cells[cell].u.y);
        e = e + at.st.w[k] * eps[cell];
    }
    let v = vec2<f32>(q.vel.x, q.vel.y - frame.base_vz);
    let slip = u - v;
    let b = beta_over_solid(e, sqrt(slip.x * slip.x + slip.y * slip.y), 2.0 * q.radius, gas);
    reads[i].beta_s = b;
    let frac = volume_fraction(gas, q);
    for (var k = 0u; k < 4u; k = k + 1u) {
        let d = b * frac * at.st.w[k];
        let cell = at.block + at.st.idx[k];
        deposit(cell, 0u, d);
        deposit(cell, 1u, d * v.x);
        deposit(cell, 2u, d * v.y);
    }
}

// @entry
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (!gas_step_now(control.total - 1u, gas) || i >= gas.n_particles) {
        return;
    }
    gas_beta_item(i, control.step);
}
