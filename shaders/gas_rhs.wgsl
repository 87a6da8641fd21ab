// gas_rhs: the pressure equation's coefficients [west, east, south, north, diagonal] and its
// right-hand side ∇·(εû) + (ε − ε_old)/Δt_g, per cell. Mirror: src/cpu/gas.rs gas_rhs.

@group(0) @binding(0) var<uniform> gas: GasParams;
@group(0) @binding(1) var<storage, read> control: ControlView;
@group(0) @binding(2) var<storage, read> eps: array<f32>;
@group(0) @binding(3) var<storage, read> eps_old: array<f32>;
@group(0) @binding(4) var<storage, read> fx: array<f32>;
@group(0) @binding(5) var<storage, read> fz: array<f32>;
@group(0) @binding(6) var<storage, read> kx: array<f32>;
@group(0) @binding(7) var<storage, read> kz: array<f32>;
@group(0) @binding(8) var<storage, read_write> coef: array<Coef>;
@group(0) @binding(9) var<storage, read_write> rhs: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let nx = gas.nx;
    let nz = gas.nz;
    let c = gid.x;
    if (!gas_step_now(control.total - 1u, gas) || c >= nx * nz * gas.replicas) {
        return;
    }
    // this replica's faces, one block after another
    let rep = c / (nx * nz);
    let fxo = rep * (nx + 1u) * nz;
    let fzo = rep * nx * (nz + 1u);
    let i = (c % (nx * nz)) % nx;
    let j = (c % (nx * nz)) / nx;
    let hx2 = gas.h.x * gas.h.x;
    let hz2 = gas.h.y * gas.h.y;
    var a: Coef;
    a.w = select(0.0, kx[fxo + j * (nx + 1u) + i] / hx2, i > 0u);
    a.e = select(0.0, kx[fxo + j * (nx + 1u) + i + 1u] / hx2, i + 1u < nx);
    a.s = select(0.0, kz[fzo + j * nx + i] / hz2, j > 0u);
    let kn = kz[fzo + (j + 1u) * nx + i];
    var top = 0.0;
    if (j + 1u < nz) {
        a.n = kn / hz2;
    } else {
        a.n = 0.0;
        top = 2.0 * kn / hz2;
    }
    a.diag = a.w + a.e + a.s + a.n + top;
    coef[c] = a;
    let div = (fx[fxo + j * (nx + 1u) + i + 1u] - fx[fxo + j * (nx + 1u) + i]) / gas.h.x
        + (fz[fzo + (j + 1u) * nx + i] - fz[fzo + j * nx + i]) / gas.h.y;
    rhs[c] = div + (eps[c] - eps_old[c]) / gas.delta_t;
}
