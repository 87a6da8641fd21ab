// gas_deposit: each particle adds its volume fraction and momentum (container frame) to its
// four cells, in i32 fixed point with atomics (exact and order-independent).
// Mirror: src/cpu/gas.rs gas_deposit. The accumulators are zero on entry.

@group(0) @binding(0) var<uniform> gas: GasParams;
@group(0) @binding(1) var<storage, read> frames: array<Frame>;
@group(0) @binding(2) var<storage, read> control: ControlView;
@group(0) @binding(3) var<storage, read> particles: array<Particle>;
@group(0) @binding(4) var<storage, read_write> vol: array<atomic<i32>>;
@group(0) @binding(5) var<storage, read_write> mom: array<atomic<i32>>;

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
    let v = vec2<f32>(q.vel.x, q.vel.y - frame.base_vz);
    for (var k = 0u; k < 4u; k = k + 1u) {
        let f = frac * st.w[k];
        let cell = block + st.idx[k];
        atomicAdd(&vol[cell], fixed_point(f, VOLUME_SCALE));
        atomicAdd(&mom[2u * cell], fixed_point(f * v.x, MOMENTUM_SCALE));
        atomicAdd(&mom[2u * cell + 1u], fixed_point(f * v.y, MOMENTUM_SCALE));
    }
}
