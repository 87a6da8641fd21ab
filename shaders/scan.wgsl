// Scan pass: exclusive prefix sum of the cell counts, over as many levels as the cell count
// needs. Level 0 scans the counts into cell_start block by block and writes each block's
// total; each higher level scans the totals below it in place; then scan_add adds each
// block's offset back down. Mirror: src/cpu/scan.rs.

const SCAN_WG: u32 = 256u;

struct Level {
    // elements at this level
    n: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> level: Level;
@group(0) @binding(1) var<storage, read> control: ControlView;
@group(0) @binding(2) var<storage, read_write> data: array<u32>;
@group(0) @binding(3) var<storage, read_write> sums: array<u32>;
@group(0) @binding(4) var<storage, read> counts: array<u32>;

var<workgroup> tile: array<u32, 256>;

// Exclusive scan of `x` across the workgroup; the workgroup total goes to tile[255].
fn block_scan(local_ix: u32, x: u32) -> u32 {
    tile[local_ix] = x;
    workgroupBarrier();
    for (var offset = 1u; offset < SCAN_WG; offset = offset * 2u) {
        var y = 0u;
        if (local_ix >= offset) {
            y = tile[local_ix - offset];
        }
        workgroupBarrier();
        tile[local_ix] = tile[local_ix] + y;
        workgroupBarrier();
    }
    return tile[local_ix] - x;
}

// Level 0: counts (n_cells of them; the entry at n_cells reads as 0) into data = cell_start.
@compute @workgroup_size(256)
fn scan_counts(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    if (control.stale == 0u) {
        return;
    }
    let i = gid.x;
    var x = 0u;
    if (i + 1u < level.n) {
        x = counts[i];
    }
    let e = block_scan(lid.x, x);
    if (i < level.n) {
        data[i] = e;
    }
    if (lid.x == SCAN_WG - 1u) {
        sums[wid.x] = tile[SCAN_WG - 1u];
    }
}

// Higher levels: block totals scanned in place.
@compute @workgroup_size(256)
fn scan_in_place(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    if (control.stale == 0u) {
        return;
    }
    let i = gid.x;
    var x = 0u;
    if (i < level.n) {
        x = data[i];
    }
    let e = block_scan(lid.x, x);
    if (i < level.n) {
        data[i] = e;
    }
    if (lid.x == SCAN_WG - 1u) {
        sums[wid.x] = tile[SCAN_WG - 1u];
    }
}

// Each block of `data` gets the scanned total of the blocks before it.
@compute @workgroup_size(256)
fn scan_add(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    if (control.stale == 0u) {
        return;
    }
    let i = gid.x;
    if (i < level.n) {
        data[i] = data[i] + sums[wid.x];
    }
}
