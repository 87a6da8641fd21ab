// The fused step: one workgroup advances one bed (replica wid.x) through fused.steps steps in
// one dispatch. src/gpu/fused.rs composes it: the shared records, every pass's item code (the
// part of shaders/<pass>.wgsl between its header and its entry point), this file, and in the
// place of `// @plan` the plan's passes (passes::PLAN) as loops of the workgroup's invocations
// over the bed's particles, cells or faces, a barrier after each, gated as the plan says. The
// bindings are the union of the passes' headers and of this file's.

@group(0) @binding(0) var<uniform> fused: FusedControl;
@group(0) @binding(1) var<storage, read_write> slots_a: array<Slot>;
@group(0) @binding(2) var<storage, read_write> slots_b: array<Slot>;
// the scan is the fused kernel's own
@group(0) @binding(3) var<storage, read_write> cell_start: array<u32>;
// invocation-steps each bed finished whole, which the host checks against what it dispatched
@group(0) @binding(4) var<storage, read_write> fused_done: array<atomic<u32>>;

// @item
struct FusedControl {
    // steps this dispatch advances; step k reads frames[k * replicas + r]
    steps: u32,
    // which history slots the first step reads: 0 (slots_a) or 1 (slots_b)
    parity: u32,
    // steps begun before the first, as the device counts them (modulo gas.every)
    total: u32,
    // the most steps a dispatch runs: all of them (0xffffffff) but under the test knob
    // VIBROBED_TEST_FUSED_CUT, which stops a dispatch as a spent loop budget would, on any
    // adapter, so that the completion check must fire
    cut: u32,
}

const FUSED_WG: u32 = 256u;

// which slots this step reads (the other it writes)
var<private> parity: u32;

fn slot_in(k: u32) -> Slot {
    if (parity == 0u) {
        return slots_a[k];
    }
    return slots_b[k];
}

fn slot_out(k: u32, s: Slot) {
    if (parity == 0u) {
        slots_b[k] = s;
    } else {
        slots_a[k] = s;
    }
}

var<workgroup> wg_stale: u32;
var<workgroup> wg_moved_max: atomic<u32>;
var<workgroup> wg_runs: array<u32, FUSED_WG>;

// begin_step for bed r: whether it rebuilds its lists this step (some particle moved half the
// skin since the last build), the same for every invocation.
fn begin_bed(r: u32, lid: u32) -> u32 {
    if (lid == 0u) {
        if (lists_stale(params, atomicLoad(&control.replica[r].max_moved))) {
            control.replica[r].stale = 1u;
            atomicStore(&control.replica[r].max_moved, 0u);
            wg_stale = 1u;
        } else {
            control.replica[r].stale = 0u;
            wg_stale = 0u;
        }
    }
    storageBarrier();
    return workgroupUniformLoad(&wg_stale);
}

// scan for bed r: the exclusive prefix sum of its cells' counts, offset by the particles of
// the beds before it, into cell_start (and the end of its block). Each invocation sums a run
// of consecutive cells; one scans the runs' totals.
fn fused_scan(r: u32, lid: u32) {
    let cells = replica_cells(params);
    let c0 = r * cells;
    let per = (cells + FUSED_WG - 1u) / FUSED_WG;
    let a = c0 + min(lid * per, cells);
    let b = c0 + min((lid + 1u) * per, cells);
    var s = 0u;
    for (var c = a; c < b; c = c + 1u) {
        s = s + atomicLoad(&cell_count[c]);
    }
    wg_runs[lid] = s;
    workgroupBarrier();
    if (lid == 0u) {
        var acc = 0u;
        for (var t = 0u; t < FUSED_WG; t = t + 1u) {
            let x = wg_runs[t];
            wg_runs[t] = acc;
            acc = acc + x;
        }
    }
    workgroupBarrier();
    var at = r * params.replica_particles + wg_runs[lid];
    for (var c = a; c < b; c = c + 1u) {
        cell_start[c] = at;
        at = at + atomicLoad(&cell_count[c]);
    }
    // the block's end, which is also the next bed's first start: the same value
    if (lid == FUSED_WG - 1u) {
        cell_start[c0 + cells] = at;
    }
}

// integrate's largest squared displacement of bed r this step, into its rebuild record
fn fused_moved(r: u32, lid: u32) {
    if (lid == 0u) {
        atomicMax(&control.replica[r].max_moved, atomicLoad(&wg_moved_max));
        atomicStore(&wg_moved_max, 0u);
    }
}

// @entry
@compute @workgroup_size(FUSED_WG)
fn main(@builtin(local_invocation_id) lid3: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let r = wid.x;
    // which item of each pass this invocation takes (the tests permute it)
    let lid = lid3.x; // @lid
    // the bed's particles and list-build cells
    let p0 = r * params.replica_particles;
    let p1 = p0 + params.replica_particles;
    let c0 = r * replica_cells(params);
    let c1 = c0 + replica_cells(params);
    // @ranges
    var k = 0u;
    let last = min(fused.steps, fused.cut);
    for (; k < last; k = k + 1u) {
        parity = (fused.parity + k) % 2u;
        let stale = begin_bed(r, lid);
        // @plan
    }
    // the steps this invocation finished whole: every one it began, unless its loop budget ran
    // out (then not the one it was in)
    let whole = select(k - min(k, 1u), k, budget_left(fused.steps));
    atomicAdd(&fused_done[r], whole);
}
