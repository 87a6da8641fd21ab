// Sort-cells pass: ids within each cell in ascending order (insertion sort; a cell holds a
// handful), then the cell's count and cursor zeroed for the next build.
// Mirror: src/cpu/sort_cells.rs.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> control: ControlView;
@group(0) @binding(2) var<storage, read> cell_start: array<u32>;
@group(0) @binding(3) var<storage, read_write> sorted: array<u32>;
@group(0) @binding(4) var<storage, read_write> cell_count: array<atomic<u32>>;
@group(0) @binding(5) var<storage, read_write> cursor: array<atomic<u32>>;
// @item

// sort_cells on one cell: c indexes them over all replicas.
fn sort_cells_item(c: u32) {
    let first = cell_start[c];
    let last = cell_start[c + 1u];
    for (var k = first + 1u; k < last; k = k + 1u) {
        let x = sorted[k];
        var m = k;
        while (m > first && sorted[m - 1u] > x) {
            sorted[m] = sorted[m - 1u];
            m = m - 1u;
        }
        sorted[m] = x;
    }
    atomicStore(&cell_count[c], 0u);
    atomicStore(&cursor[c], 0u);
}

// @entry
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let c = gid.x;
    if (c >= replica_cells(params) * params.replicas || control.replica[c / replica_cells(params)].stale == 0u) {
        return;
    }
    sort_cells_item(c);
}
