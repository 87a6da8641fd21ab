// gas_predict: the drag-implicit predictor on every face — the predicted superficial flux εû
// and the conductance K = ε²/(ρ_gε/Δt_g + β). Side walls, the base (unless a distributor)
// and a lid carry no flux; an inflow base carries the imposed flux. One invocation per face:
// x-faces first ((nx + 1) × nz), then z-faces (nx × (nz + 1)). Mirror: src/cpu/gas.rs gas_predict.

@group(0) @binding(0) var<uniform> gas: GasParams;
@group(0) @binding(1) var<storage, read> frames: array<Frame>;
@group(0) @binding(2) var<storage, read> control: ControlView;
@group(0) @binding(3) var<storage, read> eps: array<f32>;
@group(0) @binding(4) var<storage, read> vbar: array<vec2<f32>>;
@group(0) @binding(5) var<storage, read> ux: array<f32>;
@group(0) @binding(6) var<storage, read> uz: array<f32>;
@group(0) @binding(7) var<storage, read_write> fx: array<f32>;
@group(0) @binding(8) var<storage, read_write> fz: array<f32>;
@group(0) @binding(9) var<storage, read_write> kx: array<f32>;
@group(0) @binding(10) var<storage, read_write> kz: array<f32>;

// (εû, K)
fn predict_face(eps_f: f32, vbar_f: f32, u_f: f32, body: f32) -> vec2<f32> {
    let w = abs(u_f - vbar_f);
    let beta = beta_over_solid(eps_f, w, gas.d_cell, gas) * (1.0 - eps_f);
    let a = gas.density * eps_f / gas.delta_t + beta;
    let uhat = (gas.density * eps_f * u_f / gas.delta_t + beta * vbar_f + eps_f * gas.density * body) / a;
    return vec2<f32>(eps_f * uhat, eps_f * eps_f / a);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let nx = gas.nx;
    let nz = gas.nz;
    let n_x = (nx + 1u) * nz;
    let n_z = nx * (nz + 1u);
    if (!gas_step_now(control.total - 1u, gas) || gid.x >= (n_x + n_z) * gas.replicas) {
        return;
    }
    // this replica's faces and cells, one block after another
    let rep = gid.x / (n_x + n_z);
    let f = gid.x % (n_x + n_z);
    let fxo = rep * n_x;
    let fzo = rep * n_z;
    let co = rep * nx * nz;
    if (f < n_x) {
        let j = f / (nx + 1u);
        let i = f % (nx + 1u);
        if (i == 0u || i == nx) {
            fx[fxo + f] = 0.0;
            kx[fxo + f] = 0.0;
            return;
        }
        let l = co + j * nx + i - 1u;
        let r = co + j * nx + i;
        let r2 = predict_face(0.5 * (eps[l] + eps[r]), 0.5 * (vbar[l].x + vbar[r].x), ux[fxo + f], 0.0);
        fx[fxo + f] = r2.x;
        kx[fxo + f] = r2.y;
        return;
    }
    let fz_ix = fzo + f - n_x;
    let j = (f - n_x) / nx;
    let i = (f - n_x) % nx;
    let body_z = -(gas.gravity + frames[control.step * gas.replicas + rep].base_az);
    if (j == 0u) {
        fz[fz_ix] = gas.inflow;
        kz[fz_ix] = 0.0;
    } else if (j == nz) {
        if (gas.lid != 0u) {
            fz[fz_ix] = 0.0;
            kz[fz_ix] = 0.0;
        } else {
            let b = co + (nz - 1u) * nx + i;
            let r2 = predict_face(eps[b], vbar[b].y, uz[fz_ix], body_z);
            fz[fz_ix] = r2.x;
            kz[fz_ix] = r2.y;
        }
    } else {
        let b = co + (j - 1u) * nx + i;
        let t = co + j * nx + i;
        let r2 = predict_face(0.5 * (eps[b] + eps[t]), 0.5 * (vbar[b].y + vbar[t].y), uz[fz_ix], body_z);
        fz[fz_ix] = r2.x;
        kz[fz_ix] = r2.y;
    }
}
