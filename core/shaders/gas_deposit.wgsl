// gas_deposit: each particle adds its volume fraction to its four cells, in i32 fixed point
// with atomics (exact and order-independent). Mirror: src/cpu/gas/deposit.rs gas_deposit. The
// accumulators are zero on entry.

@group(0) @binding(0) var<uniform> gas: GasParams;
@group(0) @binding(1) var<storage, read> frames: array<BaseFrame>;
@group(0) @binding(2) var<storage, read> control: ControlView;
@group(0) @binding(3) var<storage, read> particles: array<Particle>;
@group(0) @binding(4) var<storage, read_write> vol: array<atomic<i32>>;
// @item

// gas_deposit on one particle: i indexes them over all replicas.
fn gas_deposit_item(i: u32, step: u32) {
    let q = particles[i];
    let frame = frames[step * gas.replicas + gas_replica(gas, i)];
    let at = at_particle(gas, i, q, frame);
    let frac = volume_fraction(gas, q);
    for (var k = 0u; k < 4u; k = k + 1u) {
        atomicAdd(&vol[at.block + at.st.idx[k]], fixed_point(frac * at.st.w[k], VOLUME_SCALE));
    }
}

// @entry
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (!gas_step_now(control.total - 1u, gas) || i >= gas.n_particles) {
        return;
    }
    gas_deposit_item(i, control.step);
}
