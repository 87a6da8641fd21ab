// gas_deposit: each particle adds its volume fraction to its four cells, in i32 fixed point
// with atomics (exact and order-independent). Mirror: src/cpu/gas.rs gas_deposit. The
// accumulators are zero on entry.

@group(0) @binding(0) var<uniform> gas: GasParams;
@group(0) @binding(1) var<storage, read> frames: array<Frame>;
@group(0) @binding(2) var<storage, read> control: ControlView;
@group(0) @binding(3) var<storage, read> particles: array<Particle>;
@group(0) @binding(4) var<storage, read_write> vol: array<atomic<i32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (!gas_step_now(control.total - 1u, gas) || i >= gas.n_particles) {
        return;
    }
    let r = gas_replica(gas, i);
    let frame = frames[control.step * gas.replicas + r];
    let block = r * gas.nx * gas.nz;
    let q = particles[i];
    let c = container_centre(q, frame);
    let st = stencil(gas, c.x, c.y);
    let frac = particle_volume(q.radius) / (gas.h.x * gas.h.y * gas.slab);
    for (var k = 0u; k < 4u; k = k + 1u) {
        atomicAdd(&vol[block + st.idx[k]], fixed_point(frac * st.w[k], VOLUME_SCALE));
    }
}
