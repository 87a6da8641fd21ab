//! Begin-step decision: whether this step rebuilds the neighbour lists — some particle has
//! moved half the skin since they were built (or they never were). Mirror of
//! `shaders/begin_step.wgsl`; the CPU engine takes it on the host before each step.

use crate::common::layout::Params;

/// `max_moved`: the largest squared displacement since the build, as f32 bits.
pub fn begin_step(p: &Params, max_moved: u32) -> bool {
    let half = 0.5 * p.skin;
    f32::from_bits(max_moved) >= half * half
}
