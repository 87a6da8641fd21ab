// Neighbours pass: each particle's list of the particles closer than R_i + R_j + skin,
// gathered from the 3 × 3 cells around it (in its replica's block) in cell order, and where
// it was at the build. Only replicas whose lists are stale rebuild.
// Mirror: src/cpu/neighbours.rs.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> frames: array<BaseFrame>;
@group(0) @binding(2) var<storage, read_write> control: Control;
@group(0) @binding(3) var<storage, read> particles: array<Particle>;
@group(0) @binding(4) var<storage, read> cell_start: array<u32>;
@group(0) @binding(5) var<storage, read> sorted: array<u32>;
@group(0) @binding(6) var<storage, read_write> lists: array<u32>;
@group(0) @binding(7) var<storage, read_write> list_count: array<u32>;
@group(0) @binding(8) var<storage, read_write> built_at: array<vec2<f32>>;
// @item

// neighbours on one particle: i indexes them over all replicas.
fn neighbours_item(i: u32, step: u32) {
    let rep = replica_of(params, i);
    if (control.replica[rep].stale == 0u) {
        return;
    }
    let me = particles[i];
    let c = cell_coords(params, frames[step * params.replicas + rep], me.pos);
    let block = rep * replica_cells(params);
    let x0 = select(c.x - 1u, 0u, c.x == 0u);
    let x1 = min(c.x + 1u, params.grid_nx - 1u);
    let z0 = select(c.y - 1u, 0u, c.y == 0u);
    let z1 = min(c.y + 1u, params.grid_nz - 1u);
    var n = 0u;
    for (var gz = z0; gz <= z1; gz = gz + 1u) {
        let row = block + gz * params.grid_nx;
        let first = cell_start[row + x0];
        let last = cell_start[row + x1 + 1u];
        for (var k = first; k < last; k = k + 1u) {
            let j = sorted[k];
            if (j == i) {
                continue;
            }
            let other = particles[j];
            let d = me.pos - other.pos;
            let reach = me.radius + other.radius + params.skin;
            if (d.x * d.x + d.y * d.y < reach * reach) {
                if (n < MAX_NEIGHBOURS) {
                    lists[i * MAX_NEIGHBOURS + n] = j;
                }
                n = n + 1u;
            }
        }
    }
    list_count[i] = min(n, MAX_NEIGHBOURS);
    built_at[i] = me.pos;
    if (n > MAX_NEIGHBOURS) {
        atomicMax(&control.list_needed, n);
        atomicMax(&control.list_particle, i + 1u);
    }
}

// @entry
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= params.n_particles) {
        return;
    }
    neighbours_item(i, control.step);
}
