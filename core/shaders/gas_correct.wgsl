// gas_correct: the interstitial gas velocity u = (εû − K∇p)/ε on every face (x-faces first,
// then z-faces, as gas_predict). Mirror: src/cpu/gas/correct.rs gas_correct.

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
// @item

// gas_correct on one face: id indexes them over all replicas.
fn gas_correct_item(id: u32) {
    let f = face_of(gas, id);
    switch f.kind {
        case FACE_WALL: {
            ux[f.at] = 0.0;
        }
        case FACE_X: {
            let eps_f = 0.5 * (eps[f.lo] + eps[f.hi]);
            ux[f.at] = (fx[f.at] - kx[f.at] * (p[f.hi] - p[f.lo]) / gas.h.x) / eps_f;
        }
        case FACE_BASE: {
            uz[f.at] = fz[f.at] / eps[f.hi];
        }
        case FACE_TOP: {
            if (gas.lid != 0u) {
                uz[f.at] = 0.0;
            } else {
                uz[f.at] = (fz[f.at] - kz[f.at] * (0.0 - p[f.lo]) / (0.5 * gas.h.y)) / eps[f.lo];
            }
        }
        default: {
            let eps_f = 0.5 * (eps[f.lo] + eps[f.hi]);
            uz[f.at] = (fz[f.at] - kz[f.at] * (p[f.hi] - p[f.lo]) / gas.h.y) / eps_f;
        }
    }
}

// @entry
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let id = gid.x;
    if (!gas_step_now(control.total - 1u, gas) || id >= gas_faces(gas) * gas.replicas) {
        return;
    }
    gas_correct_item(id);
}
