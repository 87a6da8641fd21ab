// Count pass: the cell of each particle (in its replica's block), and how many particles
// each cell holds.
// Mirror: src/cpu/count.rs. Counts are zero on entry (sort_cells leaves them so).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> frames: array<BaseFrame>;
@group(0) @binding(2) var<storage, read> control: ControlView;
@group(0) @binding(3) var<storage, read> particles: array<Particle>;
@group(0) @binding(4) var<storage, read_write> cell_of: array<u32>;
@group(0) @binding(5) var<storage, read_write> cell_count: array<atomic<u32>>;
// @item

// count on one particle: i indexes them over all replicas.
fn count_item(i: u32, step: u32) {
    let r = replica_of(params, i);
    if (control.replica[r].stale == 0u) {
        return;
    }
    let c = cell_coords(params, frames[step * params.replicas + r], particles[i].pos);
    let cell = r * replica_cells(params) + c.y * params.grid_nx + c.x;
    cell_of[i] = cell;
    atomicAdd(&cell_count[cell], 1u);
}

// @entry
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= params.n_particles) {
        return;
    }
    count_item(i, control.step);
}
