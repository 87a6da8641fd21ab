// gas_cells: what particles read, at cell centres — u (mean of the faces), ∇p (mean of the
// face gradients that exist in each direction), ε, p, the deposited β/(1 − ε) — and ε kept
// as ε_old.
// Mirror: src/cpu/gas/cells.rs gas_cells.

@group(0) @binding(0) var<uniform> gas: GasParams;
@group(0) @binding(1) var<storage, read> control: ControlView;
@group(0) @binding(2) var<storage, read> eps: array<f32>;
@group(0) @binding(3) var<storage, read_write> drag: array<atomic<i32>>;
@group(0) @binding(4) var<storage, read> p: array<f32>;
@group(0) @binding(5) var<storage, read> ux: array<f32>;
@group(0) @binding(6) var<storage, read> uz: array<f32>;
@group(0) @binding(7) var<storage, read_write> cells: array<GasCell>;
@group(0) @binding(8) var<storage, read_write> eps_old: array<f32>;
// @item

// mean of the gradients that exist (a flag each)
fn grad(a: f32, has_a: bool, b: f32, has_b: bool) -> f32 {
    if (has_a && has_b) {
        return 0.5 * (a + b);
    }
    if (has_a) {
        return a;
    }
    if (has_b) {
        return b;
    }
    return 0.0;
}

// gas_cells on one cell: c indexes them over all replicas.
fn gas_cells_item(c: u32) {
    let nx = gas.nx;
    let nz = gas.nz;
    let cf = cell_faces(gas, c);
    let i = cf.i;
    let j = cf.j;
    let u = vec2<f32>(0.5 * (ux[cf.w] + ux[cf.e]), 0.5 * (uz[cf.s] + uz[cf.n]));
    var west = 0.0;
    var east = 0.0;
    if (i > 0u) {
        west = (p[c] - p[c - 1u]) / gas.h.x;
    }
    if (i + 1u < nx) {
        east = (p[c + 1u] - p[c]) / gas.h.x;
    }
    let gx = grad(west, i > 0u, east, i + 1u < nx);
    var south = 0.0;
    if (j > 0u) {
        south = (p[c] - p[c - nx]) / gas.h.y;
    }
    var north = 0.0;
    var has_north = false;
    if (j + 1u < nz) {
        north = (p[c + nx] - p[c]) / gas.h.y;
        has_north = true;
    } else if (gas.lid == 0u) {
        north = (0.0 - p[c]) / (0.5 * gas.h.y);
        has_north = true;
    }
    let gz = grad(south, j > 0u, north, has_north);
    let o = DRAG_WORDS * c;
    let d = join_fixed(atomicLoad(&drag[o]), atomicLoad(&drag[o + 1u]), gas.drag_scale);
    cells[c] = GasCell(u, vec2<f32>(gx, gz), eps[c], p[c], beta_solid(d, eps[c]), 0.0);
    eps_old[c] = eps[c];
}

// @entry
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let c = gid.x;
    if (!gas_step_now(control.total - 1u, gas) || c >= gas.nx * gas.nz * gas.replicas) {
        return;
    }
    gas_cells_item(c);
}
