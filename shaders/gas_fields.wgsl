// gas_fields: ε = clamp(1 − deposited volume, ε_min, 1) and v̄ per cell; clears the
// accumulators; on the first update ε_old = ε. Every replica's cells, one after another. Mirror: src/cpu/gas.rs gas_fields.

@group(0) @binding(0) var<uniform> gas: GasParams;
@group(0) @binding(1) var<storage, read> control: ControlView;
@group(0) @binding(2) var<storage, read> gas_control: array<GasControl>;
@group(0) @binding(3) var<storage, read_write> vol: array<i32>;
@group(0) @binding(4) var<storage, read_write> mom: array<i32>;
@group(0) @binding(5) var<storage, read_write> eps: array<f32>;
@group(0) @binding(6) var<storage, read_write> eps_old: array<f32>;
@group(0) @binding(7) var<storage, read_write> vbar: array<vec2<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let c = gid.x;
    if (!gas_step_now(control.total - 1u, gas) || c >= gas.nx * gas.nz * gas.replicas) {
        return;
    }
    let v = f32(vol[c]) / VOLUME_SCALE;
    let mx = f32(mom[2u * c]);
    let mz = f32(mom[2u * c + 1u]);
    vol[c] = 0;
    mom[2u * c] = 0;
    mom[2u * c + 1u] = 0;
    eps[c] = clamp(1.0 - v, gas.eps_min, 1.0);
    if (v > 1e-6) {
        vbar[c] = vec2<f32>(mx / (MOMENTUM_SCALE * v), mz / (MOMENTUM_SCALE * v));
    } else {
        vbar[c] = vec2<f32>(0.0, 0.0);
    }
    if (gas_control[c / (gas.nx * gas.nz)].started == 0u) {
        eps_old[c] = eps[c];
    }
}
