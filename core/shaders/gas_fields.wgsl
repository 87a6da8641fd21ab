// gas_fields: ε = clamp(1 − deposited volume, ε_min, 1) per cell; clears the volume and drag
// accumulators; on the first update ε_old = ε. Every replica's cells, one after another.
// Mirror: src/cpu/gas/fields.rs gas_fields (and gas_start in src/cpu/gas/mod.rs).

@group(0) @binding(0) var<uniform> gas: GasParams;
@group(0) @binding(1) var<storage, read> control: ControlView;
@group(0) @binding(2) var<storage, read> gas_control: array<GasControl>;
@group(0) @binding(3) var<storage, read_write> vol: array<atomic<i32>>;
@group(0) @binding(4) var<storage, read_write> drag: array<atomic<i32>>;
@group(0) @binding(5) var<storage, read_write> eps: array<f32>;
@group(0) @binding(6) var<storage, read_write> eps_old: array<f32>;
// @item

// gas_fields on one cell: c indexes them over all replicas.
fn gas_fields_item(c: u32) {
    let v = f32(atomicLoad(&vol[c])) / VOLUME_SCALE;
    atomicStore(&vol[c], 0);
    for (var k = 0u; k < DRAG_WORDS; k = k + 1u) {
        atomicStore(&drag[DRAG_WORDS * c + k], 0);
    }
    eps[c] = clamp(1.0 - v, gas.eps_min, 1.0);
    if (gas_control[c / (gas.nx * gas.nz)].started == 0u) {
        eps_old[c] = eps[c];
    }
}

// @entry
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let c = gid.x;
    if (!gas_step_now(control.total - 1u, gas) || c >= gas.nx * gas.nz * gas.replicas) {
        return;
    }
    gas_fields_item(c);
}
