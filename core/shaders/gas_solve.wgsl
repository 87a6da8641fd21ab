// gas_solve (one workgroup): red-black SOR sweeps of the pressure equation, warm-started,
// until the residual is below the tolerance (checked every 8 sweeps) or the most sweeps
// (ten times as many on the first update). Under a lid the equation is a pure Neumann
// problem: the mean of the sources is removed first and the mean pressure set to zero
// after. Mirror: src/cpu/gas/solve.rs gas_solve. The grids of vibrated beds have hundreds to a few
// thousand cells, which one workgroup sweeps without a dispatch per sweep: one workgroup per
// replica, each on its own block of cells.

@group(0) @binding(0) var<uniform> gas: GasParams;
@group(0) @binding(1) var<storage, read> control: ControlView;
@group(0) @binding(2) var<storage, read_write> gas_control: array<GasControl>;
@group(0) @binding(3) var<storage, read> coef: array<Coef>;
@group(0) @binding(4) var<storage, read_write> rhs: array<f32>;
@group(0) @binding(5) var<storage, read_write> p: array<f32>;
// @item
const SOLVE_WG: u32 = 256u;

var<workgroup> red: array<f32, SUM_LANES>;
var<workgroup> verdict: f32;
// the first cell of this workgroup's replica
var<private> base: u32;

fn neighbours_sum(c: u32) -> f32 {
    let nx = gas.nx;
    let i = c % nx;
    let j = c / nx;
    let a = coef[base + c];
    var off = 0.0;
    if (i > 0u) {
        off = off + a.w * p[base + c - 1u];
    }
    if (i + 1u < nx) {
        off = off + a.e * p[base + c + 1u];
    }
    if (j > 0u) {
        off = off + a.s * p[base + c - nx];
    }
    if (j + 1u < gas.nz) {
        off = off + a.n * p[base + c + nx];
    }
    return off;
}

// Partial sums a sum over the grid is cut into, whatever the workgroup's size (which must
// divide it): the same bits from a workgroup of 64 as of 256.
const SUM_LANES: u32 = 256u;

// rhs (which = 0) or p (1) of this replica's cell c
fn cell_value(which: u32, c: u32) -> f32 {
    if (which == 0u) {
        return rhs[base + c];
    }
    return p[base + c];
}

// The sum of rhs (which = 0) or p (1) over this replica's grid, the same for every thread: lane
// v of SUM_LANES sums the cells c ≡ v (mod SUM_LANES) in order, then a tree of the lanes.
fn grid_sum(lid: u32, which: u32) -> f32 {
    let n = gas.nx * gas.nz;
    for (var v = lid; v < SUM_LANES; v = v + SOLVE_WG) {
        var s = 0.0;
        for (var c = v; c < n; c = c + SUM_LANES) {
            s = s + cell_value(which, c);
        }
        red[v] = s;
    }
    workgroupBarrier();
    for (var half = SUM_LANES / 2u; half > 0u; half = half / 2u) {
        for (var v = lid; v < half; v = v + SOLVE_WG) {
            red[v] = red[v] + red[v + half];
        }
        workgroupBarrier();
    }
    if (lid == 0u) {
        verdict = red[0];
    }
    return workgroupUniformLoad(&verdict);
}

// The largest of x ≥ 0 over the workgroup, the same for every thread: an atomic maximum of
// the bits (non-negative floats order as their bits do), two barriers where a tree takes nine
// (a software adapter's barriers are dear). Left at 0 for the next call.
var<workgroup> worst_bits: atomic<u32>;
// invocations of this solve that still had loop budget at its end
var<workgroup> solve_whole: atomic<u32>;
// gas_control.started of the grid being solved, as every invocation sees it
var<workgroup> solve_started: u32;

fn reduce_max(lid: u32, x: f32) -> f32 {
    atomicMax(&worst_bits, bitcast<u32>(x));
    workgroupBarrier();
    if (lid == 0u) {
        verdict = bitcast<f32>(atomicLoad(&worst_bits));
        atomicStore(&worst_bits, 0u);
    }
    return workgroupUniformLoad(&verdict);
}

fn local_residual(lid: u32) -> f32 {
    var worst = 0.0;
    for (var c = lid; c < gas.nx * gas.nz; c = c + SOLVE_WG) {
        let r = neighbours_sum(c) - coef[base + c].diag * p[base + c] - rhs[base + c];
        worst = max(worst, abs(r));
    }
    return worst;
}

// gas_solve on one replica's grid, by the SOLVE_WG invocations of one workgroup (lid is
// this invocation's index in it); every invocation must call it.
fn gas_solve_item(rep: u32, lid: u32) {
    base = rep * gas.nx * gas.nz;
    let n = gas.nx * gas.nz;
    if (gas.lid != 0u) {
        let mean = grid_sum(lid, 0u) / f32(n);
        for (var c = lid; c < n; c = c + SOLVE_WG) {
            rhs[base + c] = rhs[base + c] - mean;
        }
        workgroupBarrier();
    }
    // whether the grid has had its first solve, read once and shared: the sweeps' loop holds
    // barriers, so its bound must be uniform, and a read_write buffer's value is not (a
    // browser's compiler checks it)
    if (lid == 0u) {
        solve_started = gas_control[rep].started;
    }
    var max_sweeps = gas.max_sweeps;
    if (workgroupUniformLoad(&solve_started) == 0u) {
        max_sweeps = 10u * gas.max_sweeps;
    }
    var sweeps = 0u;
    loop {
        if (sweeps >= max_sweeps) {
            break;
        }
        for (var colour = 0u; colour < 2u; colour = colour + 1u) {
            for (var c = lid; c < n; c = c + SOLVE_WG) {
                let i = c % gas.nx;
                let j = c / gas.nx;
                let d = coef[base + c].diag;
                if ((i + j) % 2u == colour && d > 0.0) {
                    let p_gs = (neighbours_sum(c) - rhs[base + c]) / d;
                    p[base + c] = p[base + c] + gas.omega_sor * (p_gs - p[base + c]);
                }
            }
            // a control barrier for the storage the half-sweep wrote
            storageBarrier();
        }
        sweeps = sweeps + 2u;
        if (sweeps % 8u == 0u) {
            let r = reduce_max(lid, local_residual(lid));
            if (r < gas.tolerance) {
                break;
            }
        }
    }
    if (gas.lid != 0u) {
        let mean = grid_sum(lid, 1u) / f32(n);
        for (var c = lid; c < n; c = c + SOLVE_WG) {
            p[base + c] = p[base + c] - mean;
        }
        storageBarrier();
        workgroupBarrier();
    }
    let worst = local_residual(lid);
    // the proof that the solve ran whole: each invocation with loop budget left counts itself
    // (reduce_max's barrier orders the counts before lid 0 reads them)
    if (budget_left(gas.nx)) {
        atomicAdd(&solve_whole, 1u);
    }
    let r = reduce_max(lid, worst);
    if (lid == 0u) {
        gas_control[rep].residual = r;
        gas_control[rep].sweeps = sweeps;
        gas_control[rep].started = 1u;
        if (atomicLoad(&solve_whole) == SOLVE_WG) {
            gas_control[rep].solved = gas_control[rep].solved + 1u;
        }
        atomicStore(&solve_whole, 0u);
    }
}

// @entry
@compute @workgroup_size(256)
fn main(@builtin(local_invocation_id) lid3: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    if (!gas_step_now(control.total - 1u, gas)) {
        return;
    }
    gas_solve_item(wid.x, lid3.x);
}
