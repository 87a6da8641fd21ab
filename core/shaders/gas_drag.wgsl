// gas_drag (at each gas update, last): what each particle reads of the gas until the next
// update — u and ∇p at the particle (bilinear from the cell centres), beside the β/(1 − ε)
// gas_beta gave it. Mirror: src/cpu/gas/drag.rs gas_drag.

@group(0) @binding(0) var<uniform> gas: GasParams;
@group(0) @binding(1) var<storage, read> frames: array<BaseFrame>;
@group(0) @binding(2) var<storage, read> control: ControlView;
@group(0) @binding(3) var<storage, read> particles: array<Particle>;
@group(0) @binding(4) var<storage, read> cells: array<GasCell>;
@group(0) @binding(5) var<storage, read_write> reads: array<Read>;
// @item

// gas_drag on one particle: i indexes them over all replicas.
fn gas_drag_item(i: u32, step: u32) {
    let q = particles[i];
    let frame = frames[step * gas.replicas + gas_replica(gas, i)];
    let at = at_particle(gas, i, q, frame);
    var u = vec2<f32>(0.0, 0.0);
    var gp = vec2<f32>(0.0, 0.0);
    for (var k = 0u; k < 4u; k = k + 1u) {
        let cell = cells[at.block + at.st.idx[k]];
        u = vec2<f32>(u.x + at.st.w[k] * cell.u.x, u.y + at.st.w[k] * cell.u.y);
        gp = vec2<f32>(gp.x + at.st.w[k] * cell.grad_p.x, gp.y + at.st.w[k] * cell.grad_p.y);
    }
    reads[i] = Read(u.x, u.y, gp.x, gp.y, reads[i].beta_s);
}

// @entry
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (!gas_step_now(control.total - 1u, gas) || i >= gas.n_particles) {
        return;
    }
    gas_drag_item(i, control.step);
}
