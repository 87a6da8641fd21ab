// gas_force (every step): adds F = β/(1−ε) V (u − v) − V∇p to the contact force, with the
// particle's current velocity and what it read of the gas at the last update.
// Mirror: src/cpu/gas/force.rs gas_force.

@group(0) @binding(0) var<uniform> gas: GasParams;
@group(0) @binding(1) var<storage, read> frames: array<BaseFrame>;
@group(0) @binding(2) var<storage, read> control: ControlView;
@group(0) @binding(3) var<storage, read> particles: array<Particle>;
@group(0) @binding(4) var<storage, read> reads: array<Read>;
@group(0) @binding(5) var<storage, read_write> forces: array<Force>;
// @item

// gas_force on one particle: i indexes them over all replicas.
fn gas_force_item(i: u32, step: u32) {
    let frame = frames[step * gas.replicas + gas_replica(gas, i)];
    let q = particles[i];
    let at = reads[i];
    let v = particle_volume(q.radius);
    let slip = vec2<f32>(at.ux - q.vel.x, at.uz - (q.vel.y - frame.base_vz));
    var f = forces[i];
    f.force = vec2<f32>(f.force.x + (at.beta_s * v * slip.x - v * at.gx), f.force.y + (at.beta_s * v * slip.y - v * at.gz));
    forces[i] = f;
}

// @entry
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= gas.n_particles) {
        return;
    }
    gas_force_item(i, control.step);
}
