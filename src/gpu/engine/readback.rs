//! Writing to and reading back from the device's buffers, and the engine as [`Engine`].

use super::pending::copy_parts;
use super::*;
use crate::common::gas::GasReading;
use crate::cpu::gas::GasState;
use crate::gpu::describe;
use crate::gpu::gas::GasControl;
use crate::gpu::submit_and_map;

impl GpuEngine {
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

    /// Copies `count` records of a buffer back to the host (waits for the device).
    pub fn read<T: Pod>(&self, buffer: &wgpu::Buffer, count: usize) -> Vec<T> {
        self.read_range(buffer, 0, count)
    }

    /// Copies records `first .. first + count` of a buffer back to the host.
    pub fn read_range<T: Pod>(&self, buffer: &wgpu::Buffer, first: usize, count: usize) -> Vec<T> {
        let size = (count * std::mem::size_of::<T>()) as u64;
        let offset = (first * std::mem::size_of::<T>()) as u64;
        if size == 0 {
            return Vec::new();
        }
        let parts = [(buffer, offset, size)];
        let (staging, enc) = copy_parts(&self.ctx.device, &parts, "vibrobed.readback");
        let bytes = submit_and_map(&self.ctx, enc, &staging, "readback buffer");
        bytemuck::pod_collect_to_vec(&bytes)
    }

    pub fn control(&self) -> Control {
        self.read::<Control>(&self.control, 1)[0]
    }
}

impl Engine for GpuEngine {
    fn backend(&self) -> &'static str {
        "gpu"
    }
    fn device(&self) -> String {
        describe(&self.ctx.info)
    }
    fn executor(&self) -> Option<&'static str> {
        Some(self.step_kind.name())
    }
    fn workgroup(&self) -> Option<u32> {
        (self.step_kind == GpuStep::Fused)
            .then(|| self.fused_options().map(|o| o.workgroup))
            .flatten()
    }
    /// One step per frame; an ensemble takes `replicas` frames per step (step-major:
    /// `frames[step * replicas + r]`).
    fn advance(&mut self, frames: &[BaseFrame]) -> Result<(), (SimError, usize)> {
        for batch in frames.chunks(BATCH * self.replicas) {
            self.submit_steps(batch);
        }
        Ok(())
    }
    fn particles(&mut self) -> Vec<Particle> {
        self.read(&self.particles, self.n)
    }
    fn forces(&mut self) -> Vec<Force> {
        self.read(&self.forces, self.n)
    }
    fn slots(&mut self) -> Vec<Slot> {
        self.read(&self.slots[self.parity], self.n * MAX_SLOTS)
    }
    fn sync(&mut self) {
        self.ctx
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("the device answers");
    }
    fn gas(&mut self) -> Option<GasReading> {
        let g = self.gas.as_ref()?;
        let cells = self.read(g.buffer("cells"), g.g.n_cells());
        let control = self.read::<GasControl>(&g.control, 1)[0];
        Some(GasReading {
            cells,
            residual: control.residual,
        })
    }
    fn state(&mut self) -> CpuState {
        let mut s = CpuState::new(self.params, Vec::new(), Vec::new());
        // download fills the gas state too
        s.gas = self.gas.as_ref().map(|g| GasState::new(g.g));
        self.download(&mut s);
        s.steps = self.total;
        s
    }
    fn restore(&mut self, s: &CpuState) {
        self.upload(s);
    }
    /// Also whether every dispatch since the last call finished ([`GpuEngine::incomplete`]):
    /// one read-back for both.
    fn failure(&mut self) -> Option<SimError> {
        let (c, incomplete) = self.control_and_completion();
        failure_of(c, incomplete)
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
