// gas_correct: the interstitial gas velocity u = (εû − K∇p)/ε on every face (x-faces first,
// then z-faces, as gas_predict). Mirror: src/cpu/gas.rs gas_correct.

@group(0) @binding(0) var<uniform> gas: GasParams;
@group(0) @binding(1) var<storage, read> control: ControlView;
@group(0) @binding(2) var<storage, read> eps: array<f32>;
@group(0) @binding(3) var<storage, read> p: array<f32>;
@group(0) @binding(4) var<storage, read> fx: array<f32>;
@group(0) @binding(5) var<storage, read> fz: array<f32>;
@group(0) @binding(6) var<storage, read> kx: array<f32>;
@group(0) @binding(7) var<storage, read> kz: array<f32>;
@group(0) @binding(8) var<storage, read_write> ux: array<f32>;
@group(0) @binding(9) var<storage, read_write> uz: array<f32>;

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
            ux[fxo + f] = 0.0;
            return;
        }
        let l = co + j * nx + i - 1u;
        let r = co + j * nx + i;
        let eps_f = 0.5 * (eps[l] + eps[r]);
        ux[fxo + f] = (fx[fxo + f] - kx[fxo + f] * (p[r] - p[l]) / gas.h.x) / eps_f;
        return;
    }
    let k = fzo + f - n_x;
    let j = (f - n_x) / nx;
    let i = (f - n_x) % nx;
    if (j == 0u) {
        uz[k] = fz[k] / eps[co + i];
    } else if (j == nz) {
        let b = co + (nz - 1u) * nx + i;
        if (gas.lid != 0u) {
            uz[k] = 0.0;
        } else {
            uz[k] = (fz[k] - kz[k] * (0.0 - p[b]) / (0.5 * gas.h.y)) / eps[b];
        }
    } else {
        let b = co + (j - 1u) * nx + i;
        let t = co + j * nx + i;
        let eps_f = 0.5 * (eps[b] + eps[t]);
        uz[k] = (fz[k] - kz[k] * (p[t] - p[b]) / gas.h.y) / eps_f;
    }
}
