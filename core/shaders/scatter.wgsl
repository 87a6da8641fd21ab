// Scatter pass: each particle claims a place in its cell's run with an atomic cursor.
// Mirror: src/cpu/scatter.rs. The cursors are zero on entry (sort_cells leaves them so).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> control: ControlView;
@group(0) @binding(2) var<storage, read> cell_of: array<u32>;
@group(0) @binding(3) var<storage, read> cell_start: array<u32>;
@group(0) @binding(4) var<storage, read_write> cursor: array<atomic<u32>>;
@group(0) @binding(5) var<storage, read_write> sorted: array<u32>;
// @item

// scatter on one particle: i indexes them over all replicas.
fn scatter_item(i: u32) {
    let c = cell_of[i];
    let at = cell_start[c] + atomicAdd(&cursor[c], 1u);
    sorted[at] = i;
}

// @entry
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= params.n_particles || control.replica[replica_of(params, i)].stale == 0u) {
        return;
    }
    scatter_item(i);
}
