// Begin-step pass (one thread): advance to this step's frame and decide whether the
// neighbour lists are rebuilt (some particle moved half the skin since the last build).
// The CPU engine makes the same decision on the host (CpuState::lists_stale).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> control: Control;

@compute @workgroup_size(1)
fn main() {
    control.step = control.step + 1u;
    control.total = control.total + 1u;
    let moved = bitcast<f32>(atomicLoad(&control.max_moved));
    let half = 0.5 * params.skin;
    if (moved >= half * half) {
        control.stale = 1u;
        atomicStore(&control.max_moved, 0u);
    } else {
        control.stale = 0u;
    }
}
