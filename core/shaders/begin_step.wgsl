// Begin-step pass (one thread per replica): advance to this step's frames and decide, for
// each replica, whether its neighbour lists are rebuilt (one of its particles moved half the
// skin since its last build). The CPU engine makes the same decision on the host
// (CpuState::lists_stale).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> control: Control;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let r = gid.x;
    if (r == 0u) {
        control.step = control.step + 1u;
        control.total = control.total + 1u;
    }
    if (r >= params.replicas) {
        return;
    }
    if (lists_stale(params, atomicLoad(&control.replica[r].max_moved))) {
        control.replica[r].stale = 1u;
        atomicStore(&control.replica[r].max_moved, 0u);
        atomicOr(&control.stale, 1u);
    } else {
        control.replica[r].stale = 0u;
    }
}
