//! What waits for the device: the blocking read-backs (the checks, the buffers, the CPU states
//! out of the device, one per replica), and the engine as [`Engine`]. Only
//! where a thread may block: the browser's build has none of it and awaits
//! [`GpuEngine::begin_read`] instead, so that no blocking wait compiles for it.

use super::pending::{copy_parts, split, ChecksRead};
use super::readback::failure_of;
use super::replicas::renumber;
use super::*;
use crate::common::gas::GasReading;
use crate::cpu::engine::Engine;
use crate::cpu::gas::GasState;
use crate::cpu::gas::GAS_BUFFERS;
use crate::gpu::describe;
use crate::gpu::gas::GasControl;
use crate::gpu::submit_and_map;

impl GpuEngine {
    /// Reads `parts` (buffer, first byte, bytes) back in one submission.
    fn read_parts(&self, parts: &[(&wgpu::Buffer, u64, u64)]) -> Vec<Vec<u8>> {
        let (staging, enc) = copy_parts(&self.ctx.device, parts, "vibrobed.checks");
        let bytes = submit_and_map(&self.ctx, enc, &staging, "check buffer");
        let sizes: Vec<u64> = parts.iter().map(|p| p.2).collect();
        split(&bytes, &sizes)
    }

    /// The control record, and whether every dispatch since the last check finished: the
    /// error names the bed, what it finished of what was dispatched, the dispatch length and
    /// the adapter. One read-back for all of it; the counts go on from there.
    pub(crate) fn control_and_completion(&mut self) -> (Control, Option<SimError>) {
        let read = self.read_parts(&self.checks_parts());
        let checks = ChecksRead::parse(self, &read);
        self.judge_checks(&checks)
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

impl GpuEngine {
    /// Reads every device buffer into `s` (slots: the current ones into `slots`).
    pub fn download(&self, s: &mut CpuState) {
        self.download_replicas(std::slice::from_mut(s));
    }

    /// Reads every device buffer into one CPU state per replica, back in each bed's own
    /// numbering (the gas too, into the states that have a gas state).
    pub fn download_replicas(&self, states: &mut [CpuState]) {
        use std::sync::atomic::{AtomicU32, Ordering::Relaxed};
        assert_eq!(states.len(), self.replicas, "one CPU state per replica");
        let (n, cells) = (self.n / self.replicas, self.n_cells / self.replicas);
        let particles: Vec<Particle> = self.read(&self.particles, self.n);
        let forces: Vec<Force> = self.read(&self.forces, self.n);
        let cell_of: Vec<u32> = self.read(&self.cell_of, self.n);
        let cell_count: Vec<u32> = self.read(&self.cell_count, self.n_cells);
        let cell_start: Vec<u32> = self.read(&self.cell_start, self.n_cells + 1);
        let cursor: Vec<u32> = self.read(&self.cursor, self.n_cells);
        let sorted: Vec<u32> = self.read(&self.sorted, self.n);
        let lists: Vec<u32> = self.read(&self.lists, self.n * MAX_NEIGHBOURS);
        let list_count: Vec<u32> = self.read(&self.list_count, self.n);
        let built_at: Vec<[f32; 2]> = self.read(&self.built_at, self.n);
        let slots: Vec<Slot> = self.read(&self.slots[self.parity], self.n * MAX_SLOTS);
        let slots_next: Vec<Slot> = self.read(&self.slots[1 - self.parity], self.n * MAX_SLOTS);
        let c = self.read::<Control>(&self.control, 1)[0];
        let replicas = self.read_range::<ReplicaControl>(&self.control, 4, self.replicas);
        for (r, s) in states.iter_mut().enumerate() {
            let (id, cell) = ((r * n) as u32, (r * cells) as u32);
            let ids = r * n..(r + 1) * n;
            let cs = r * cells..(r + 1) * cells;
            let atomics = |v: &[u32]| v.iter().map(|&x| AtomicU32::new(x)).collect();
            s.particles = particles[ids.clone()].to_vec();
            s.forces = forces[ids.clone()].to_vec();
            s.cell_of = cell_of[ids.clone()]
                .iter()
                .map(|c| c.wrapping_sub(cell))
                .collect();
            s.cell_count = atomics(&cell_count[cs.clone()]);
            // the scan packs the blocks of the replicas that rebuilt: this replica's run of
            // sorted ids starts where its block's first cell says (r·n when every replica
            // rebuilt; what a replica that did not rebuild finds there is stale)
            let base = (cell_start[r * cells] as usize).min(self.n - n);
            s.cell_start = cell_start[r * cells..=(r + 1) * cells]
                .iter()
                .map(|c| c.wrapping_sub(base as u32))
                .collect();
            s.cell_cursor = atomics(&cursor[cs]);
            s.sorted = sorted[base..base + n]
                .iter()
                .map(|k| k.wrapping_sub(id))
                .collect();
            s.neighbours = lists[r * n * MAX_NEIGHBOURS..(r + 1) * n * MAX_NEIGHBOURS]
                .iter()
                .map(|k| k.wrapping_sub(id))
                .collect();
            s.neighbour_count = list_count[ids.clone()].to_vec();
            s.built_at = built_at[ids].to_vec();
            let slot_range = r * n * MAX_SLOTS..(r + 1) * n * MAX_SLOTS;
            s.slots = slots[slot_range.clone()]
                .iter()
                .map(|x| renumber(*x, id, false))
                .collect();
            s.slots_next = slots_next[slot_range]
                .iter()
                .map(|x| renumber(*x, id, false))
                .collect();
            s.max_moved.store(replicas[r].max_moved, Relaxed);
            // an overflow belongs to the replica of its particle
            let mine = |k: u32| {
                if k > id && k <= id + n as u32 {
                    k - id
                } else {
                    0
                }
            };
            let (lp, sp) = (mine(c.list_particle), mine(c.slot_particle));
            s.neighbour_overflow[0].store(if lp > 0 { c.list_needed } else { 0 }, Relaxed);
            s.neighbour_overflow[1].store(lp, Relaxed);
            s.overflow[0].store(if sp > 0 { c.slot_needed } else { 0 }, Relaxed);
            s.overflow[1].store(sp, Relaxed);
        }
        let mut gas: Vec<&mut GasState> =
            states.iter_mut().filter_map(|s| s.gas.as_mut()).collect();
        if self.gas.is_some() && gas.len() == self.replicas {
            self.download_gas_replicas(&mut gas);
        }
    }

    /// Reads the gas buffers back into one gas state per replica.
    pub fn download_gas_replicas(&self, states: &mut [&mut GasState]) {
        let Some(g) = &self.gas else { return };
        let r = states.len();
        let n = g.g.n_particles as usize / r;
        for b in GAS_BUFFERS {
            // a replica's part, bytes
            let part = b.records(&g.g, n) * b.bytes;
            let all: Vec<u8> = self.read(g.buffer(b.name), part * r);
            for (k, s) in states.iter_mut().enumerate() {
                s.set_bytes(b.name, &all[k * part..(k + 1) * part]);
            }
        }
        let control: Vec<GasControl> = self.read(&g.control, r);
        for (k, s) in states.iter_mut().enumerate() {
            s.started = control[k].started != 0;
            s.sweeps = control[k].sweeps;
            s.residual = control[k].residual;
        }
    }

    /// Replica `k`'s gas grid (as [`Engine::gas`] reads a single bed's): its cells and the last
    /// update's residual, 1/s; None in vacuum.
    pub fn replica_gas(&self, k: usize) -> Option<GasReading> {
        let g = self.gas.as_ref()?;
        let c = g.g.n_cells();
        let cells = self.read_range(g.buffer("cells"), k * c, c);
        let control = self.read_range::<GasControl>(&g.control, k, 1)[0];
        Some(GasReading {
            cells,
            residual: control.residual,
        })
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
    fn advance(&mut self, frames: &[BaseFrame]) -> Result<(), (SimError, usize)> {
        self.submit(frames);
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
    /// Also whether every dispatch since the last call finished (`GpuEngine::incomplete`):
    /// one read-back for both.
    fn failure(&mut self) -> Option<SimError> {
        let (c, incomplete) = self.control_and_completion();
        failure_of(c, incomplete)
    }
}
