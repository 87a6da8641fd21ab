// Scan pass: exclusive prefix sum of the cell counts, over as many levels as the cell count
// needs. Level 0 scans the counts into cell_start block by block and writes each block's
// total; each higher level scans the totals below it in place; then scan_add adds each
// block's offset back down. A block is SCAN_WG threads of SCAN_ITEMS consecutive elements
// each: a thread sums its run, the workgroup scans the runs' totals, and each thread writes
// its run's prefixes (few workgroups and few barriers: a software adapter's barriers are
// dear). Mirror: src/cpu/scan.rs (the same sums; its blocks are its own).

const SCAN_WG: u32 = 256u;
const SCAN_ITEMS: u32 = 16u;
const SCAN_BLOCK: u32 = 4096u;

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

// One level's block: `from_counts` reads counts (n_cells of them; the entry at n_cells reads
// as 0), else data; writes the exclusive prefixes into data and the block total into sums.
fn scan_block(lid: u32, wid: u32, from_counts: bool) {
    let first = wid * SCAN_BLOCK + lid * SCAN_ITEMS;
    var run: array<u32, 16>;
    var total = 0u;
    for (var k = 0u; k < SCAN_ITEMS; k = k + 1u) {
        let i = first + k;
        var x = 0u;
        if (from_counts) {
            if (i + 1u < level.n) {
                x = counts[i];
            }
        } else if (i < level.n) {
            x = data[i];
        }
        run[k] = total;
        total = total + x;
    }
    let e = block_scan(lid, total);
    for (var k = 0u; k < SCAN_ITEMS; k = k + 1u) {
        let i = first + k;
        if (i < level.n) {
            data[i] = e + run[k];
        }
    }
    if (lid == SCAN_WG - 1u) {
        sums[wid] = tile[SCAN_WG - 1u];
    }
}

// Level 0: the counts into data = cell_start.
@compute @workgroup_size(256)
fn scan_counts(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    if (control.stale == 0u) {
        return;
    }
    scan_block(lid.x, wid.x, true);
}

// Higher levels: block totals scanned in place.
@compute @workgroup_size(256)
fn scan_in_place(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    if (control.stale == 0u) {
        return;
    }
    scan_block(lid.x, wid.x, false);
}

// Each block of `data` gets the scanned total of the blocks before it (one thread per
// element).
@compute @workgroup_size(256)
fn scan_add(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (control.stale == 0u) {
        return;
    }
    let i = gid.x;
    if (i < level.n) {
        data[i] = data[i] + sums[i / SCAN_BLOCK];
    }
}
