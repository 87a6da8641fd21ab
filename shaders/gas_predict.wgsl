// gas_predict: the drag-implicit predictor on every face — the predicted superficial flux εû
// and the conductance K = ε²/(ρ_gε/Δt_g + β). Side walls, the base (unless a distributor)
// and a lid carry no flux; an inflow base carries the imposed flux. One invocation per face:
// x-faces first ((nx + 1) × nz), then z-faces (nx × (nz + 1)). Mirror: src/cpu/gas.rs gas_predict.

@group(0) @binding(0) var<uniform> gas: GasParams;
@group(0) @binding(1) var<storage, read> frames: array<Frame>;
@group(0) @binding(2) var<storage, read> control: ControlView;
@group(0) @binding(3) var<storage, read> eps: array<f32>;
@group(0) @binding(4) var<storage, read> drag: array<i32>;
@group(0) @binding(5) var<storage, read> ux: array<f32>;
@group(0) @binding(6) var<storage, read> uz: array<f32>;
@group(0) @binding(7) var<storage, read_write> fx: array<f32>;
@group(0) @binding(8) var<storage, read_write> fz: array<f32>;
@group(0) @binding(9) var<storage, read_write> kx: array<f32>;
@group(0) @binding(10) var<storage, read_write> kz: array<f32>;

// a cell's (D, D·v_x, D·v_z)
fn cell_d(c: u32) -> vec3<f32> {
    let o = DRAG_WORDS * c;
    return cell_drag_of(array<i32, 6>(drag[o], drag[o + 1u], drag[o + 2u], drag[o + 3u], drag[o + 4u], drag[o + 5u]), gas);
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
        let r2 = predict_face(0.5 * (eps[l] + eps[r]), face_drag2(cell_d(l), cell_d(r), 0u), ux[fxo + f], 0.0);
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
            let r2 = predict_face(eps[b], face_drag2(cell_d(b), vec3<f32>(0.0), 1u), uz[fz_ix], body_z);
            fz[fz_ix] = r2.x;
            kz[fz_ix] = r2.y;
        }
    } else {
        let b = co + (j - 1u) * nx + i;
        let t = co + j * nx + i;
        let r2 = predict_face(0.5 * (eps[b] + eps[t]), face_drag2(cell_d(b), cell_d(t), 1u), uz[fz_ix], body_z);
        fz[fz_ix] = r2.x;
        kz[fz_ix] = r2.y;
    }
}
