// gas_predict: the drag-implicit predictor on every face — the predicted superficial flux εû
// and the conductance K = ε²/(ρ_gε/Δt_g + β). Side walls, the base (unless a distributor)
// and a lid carry no flux; an inflow base carries the imposed flux. One invocation per face:
// x-faces first ((nx + 1) × nz), then z-faces (nx × (nz + 1)). Mirror: src/cpu/gas/predict.rs gas_predict.

@group(0) @binding(0) var<uniform> gas: GasParams;
@group(0) @binding(1) var<storage, read> frames: array<BaseFrame>;
@group(0) @binding(2) var<storage, read> control: ControlView;
@group(0) @binding(3) var<storage, read> eps: array<f32>;
@group(0) @binding(4) var<storage, read_write> drag: array<atomic<i32>>;
@group(0) @binding(5) var<storage, read> ux: array<f32>;
@group(0) @binding(6) var<storage, read> uz: array<f32>;
@group(0) @binding(7) var<storage, read_write> fx: array<f32>;
@group(0) @binding(8) var<storage, read_write> fz: array<f32>;
@group(0) @binding(9) var<storage, read_write> kx: array<f32>;
@group(0) @binding(10) var<storage, read_write> kz: array<f32>;
// @item

// a cell's (D, D·v_x, D·v_z)
fn cell_d(c: u32) -> vec3<f32> {
    let o = DRAG_WORDS * c;
    return cell_drag_of(array<i32, 6>(atomicLoad(&drag[o]), atomicLoad(&drag[o + 1u]), atomicLoad(&drag[o + 2u]), atomicLoad(&drag[o + 3u]), atomicLoad(&drag[o + 4u]), atomicLoad(&drag[o + 5u])), gas);
}

// (β, β v̄) on a face along `axis` from its two cells: half of each cell's D and D·v (mirror
// of cpu::gas::face_drag); a boundary face has one cell
fn face_drag2(a: vec3<f32>, b: vec3<f32>, axis: u32) -> vec2<f32> {
    return vec2<f32>(0.5 * (a.x + b.x), 0.5 * (a[1u + axis] + b[1u + axis]));
}

// (εû, K): ρ_g ε (û − u)/Δt_g = β (v̄ − û) + ε ρ_g body
fn predict_face(eps_f: f32, d: vec2<f32>, u_f: f32, body: f32) -> vec2<f32> {
    let a = gas.density * eps_f / gas.delta_t + d.x;
    let uhat = (gas.density * eps_f * u_f / gas.delta_t + d.y + eps_f * gas.density * body) / a;
    return vec2<f32>(eps_f * uhat, eps_f * eps_f / a);
}

// the body force per unit mass on the gas, vertically, in replica rep's frame at batch step `step`
fn body_z(rep: u32, step: u32) -> f32 {
    return -(gas.gravity + frames[step * gas.replicas + rep].base_az);
}

// gas_predict on one face: id indexes them over all replicas.
fn gas_predict_item(id: u32, step: u32) {
    let f = face_of(gas, id);
    switch f.kind {
        case FACE_WALL: {
            fx[f.at] = 0.0;
            kx[f.at] = 0.0;
        }
        case FACE_X: {
            let r2 = predict_face(0.5 * (eps[f.lo] + eps[f.hi]), face_drag2(cell_d(f.lo), cell_d(f.hi), 0u), ux[f.at], 0.0);
            fx[f.at] = r2.x;
            kx[f.at] = r2.y;
        }
        case FACE_BASE: {
            fz[f.at] = gas.inflow;
            kz[f.at] = 0.0;
        }
        case FACE_TOP: {
            if (gas.lid != 0u) {
                fz[f.at] = 0.0;
                kz[f.at] = 0.0;
            } else {
                let r2 = predict_face(eps[f.lo], face_drag2(cell_d(f.lo), vec3<f32>(0.0), 1u), uz[f.at], body_z(f.rep, step));
                fz[f.at] = r2.x;
                kz[f.at] = r2.y;
            }
        }
        default: {
            let r2 = predict_face(0.5 * (eps[f.lo] + eps[f.hi]), face_drag2(cell_d(f.lo), cell_d(f.hi), 1u), uz[f.at], body_z(f.rep, step));
            fz[f.at] = r2.x;
            kz[f.at] = r2.y;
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
    gas_predict_item(id, control.step);
}
