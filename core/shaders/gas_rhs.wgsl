// gas_rhs: the pressure equation's coefficients [west, east, south, north, diagonal] and its
// right-hand side ∇·(εû) + (ε − ε_old)/Δt_g, per cell. Mirror: src/cpu/gas/rhs.rs gas_rhs.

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
// @item

// gas_rhs on one cell: c indexes them over all replicas.
fn gas_rhs_item(c: u32) {
    let nx = gas.nx;
    let nz = gas.nz;
    let cf = cell_faces(gas, c);
    let i = cf.i;
    let j = cf.j;
    let hx2 = gas.h.x * gas.h.x;
    let hz2 = gas.h.y * gas.h.y;
    var a: Coef;
    a.w = select(0.0, kx[cf.w] / hx2, i > 0u);
    a.e = select(0.0, kx[cf.e] / hx2, i + 1u < nx);
    a.s = select(0.0, kz[cf.s] / hz2, j > 0u);
    let kn = kz[cf.n];
    var top = 0.0;
    if (j + 1u < nz) {
        a.n = kn / hz2;
    } else {
        a.n = 0.0;
        top = 2.0 * kn / hz2;
    }
    a.diag = a.w + a.e + a.s + a.n + top;
    coef[c] = a;
    let div = (fx[cf.e] - fx[cf.w]) / gas.h.x
        + (fz[cf.n] - fz[cf.s]) / gas.h.y;
    rhs[c] = div + (eps[c] - eps_old[c]) / gas.delta_t;
}

// @entry
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let c = gid.x;
    if (!gas_step_now(control.total - 1u, gas) || c >= gas.nx * gas.nz * gas.replicas) {
        return;
    }
    gas_rhs_item(c);
}
