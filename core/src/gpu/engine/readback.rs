//! Writing to the device's buffers, and what a read-back of the checks says.

use super::*;

impl GpuEngine {
    /// Submits one step per frame (the device runs them in order; nothing is waited for); an
    /// ensemble takes `replicas` frames per step (step-major: `frames[step * replicas + r]`).
    pub fn submit(&mut self, frames: &[BaseFrame]) {
        for batch in frames.chunks(BATCH * self.replicas) {
            self.submit_steps(batch);
        }
    }

    /// The device's step count for the host's `total`: its remainder modulo gas.every (a
    /// batch adds at most a few thousand to it, far from u32's end).
    pub(crate) fn device_total(&self, total: u64) -> u32 {
        let every = self.gas.as_ref().map_or(1, |g| g.g.every.max(1)) as u64;
        (total % every) as u32
    }

    pub(crate) fn write_control(&self, control: &Control, replicas: &[ReplicaControl]) {
        let mut bytes = bytemuck::bytes_of(control).to_vec();
        bytes.extend_from_slice(bytemuck::cast_slice(replicas));
        self.ctx.queue.write_buffer(&self.control, 0, &bytes);
    }

    pub(crate) fn write<T: Pod>(&self, buffer: &wgpu::Buffer, data: &[T]) {
        if !data.is_empty() {
            self.ctx
                .queue
                .write_buffer(buffer, 0, bytemuck::cast_slice(data));
        }
    }
}

/// The error of a check's read-back: a dispatch that stopped short first, then an overflow
/// the control record flags.
pub(crate) fn failure_of(c: Control, incomplete: Option<SimError>) -> Option<SimError> {
    if incomplete.is_some() {
        return incomplete;
    }
    if c.list_particle > 0 {
        return Some(SimError::NeighbourOverflow {
            needed: c.list_needed,
            particle: c.list_particle - 1,
            t: 0.0,
        });
    }
    (c.slot_particle > 0).then(|| SimError::SlotOverflow {
        needed: c.slot_needed,
        particle: c.slot_particle - 1,
        t: 0.0,
    })
}
