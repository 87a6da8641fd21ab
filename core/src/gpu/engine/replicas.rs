//! CPU states into the device buffers, one per replica (ids, cells and history
//! partners moved into and out of the ensemble's numbering).

use super::*;
use crate::common::layout::EMPTY;
use crate::common::layout::WALL_ID;
use crate::cpu::gas::GasState;

/// A history slot's partner moved into (`into`) or out of the ensemble's numbering by `id`
/// (walls and empty slots keep theirs).
pub(super) fn renumber(mut s: Slot, id: u32, into: bool) -> Slot {
    if s.partner != EMPTY && s.partner < WALL_ID {
        s.partner = if into {
            s.partner.wrapping_add(id)
        } else {
            s.partner.wrapping_sub(id)
        };
    }
    s
}

impl GpuEngine {
    /// Writes a CPU state into the device buffers, to go on with [`crate::cpu::engine::Engine::advance`] (whose
    /// begin-step pass makes the rebuild decision from the state's displacement record).
    pub fn upload(&mut self, s: &CpuState) {
        self.upload_state(s, false);
    }

    /// Writes a CPU state as the begin-step pass would leave it on a step with the CPU's
    /// frame and the CPU's rebuild decision, for [`GpuEngine::run_passes`] (the pass-by-pass
    /// cross-check).
    pub fn upload_begun(&mut self, s: &CpuState) {
        self.upload_state(s, true);
    }

    pub(crate) fn upload_state(&mut self, s: &CpuState, begun: bool) {
        self.upload_replicas(std::slice::from_ref(s), begun);
    }

    /// Writes one CPU state per replica into the device buffers (ids, cells and history
    /// partners moved into the ensemble's numbering), as [`GpuEngine::upload_begun`] does
    /// for one bed when `begun`; the states must have taken the same number of steps.
    pub fn upload_replicas(&mut self, states: &[CpuState], begun: bool) {
        use std::sync::atomic::Ordering::Relaxed;
        assert_eq!(states.len(), self.replicas, "one CPU state per replica");
        let (n, cells) = (self.n / self.replicas, self.n_cells / self.replicas);
        self.parity = 0;
        let mut frames = Vec::new();
        let (mut particles, mut forces, mut built_at) = (Vec::new(), Vec::new(), Vec::new());
        let (mut cell_of, mut cell_count, mut cell_start, mut cursor, mut sorted) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (mut lists, mut list_count, mut slots, mut slots_next) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut replicas = Vec::new();
        self.total = states[0].steps + begun as u64;
        let mut control = Control {
            step: if begun { 0 } else { u32::MAX },
            // begin-step has counted this step when the state is "begun"
            total: self.device_total(states[0].steps) + begun as u32,
            ..Default::default()
        };
        for (r, s) in states.iter().enumerate() {
            assert_eq!(
                s.steps, states[0].steps,
                "the replicas share one step count"
            );
            let (id, cell) = ((r * n) as u32, (r * cells) as u32);
            frames.push(s.frame);
            particles.extend_from_slice(&s.particles);
            forces.extend_from_slice(&s.forces);
            built_at.extend_from_slice(&s.built_at);
            cell_of.extend(s.cell_of.iter().map(|c| c + cell));
            cell_count.extend(s.cell_count.iter().map(|c| c.load(Relaxed)));
            cell_start.extend(s.cell_start[..cells].iter().map(|c| c + id));
            cursor.extend(s.cell_cursor.iter().map(|c| c.load(Relaxed)));
            sorted.extend(s.sorted.iter().map(|k| k + id));
            lists.extend(s.neighbours.iter().map(|k| k.wrapping_add(id)));
            list_count.extend_from_slice(&s.neighbour_count);
            slots.extend(s.slots.iter().map(|x| renumber(*x, id, true)));
            slots_next.extend(s.slots_next.iter().map(|x| renumber(*x, id, true)));
            // begun: as the begin-step pass leaves it (a rebuilding step counts from zero)
            let stale = begun && s.lists_stale();
            replicas.push(ReplicaControl {
                max_moved: if stale { 0 } else { s.max_moved.load(Relaxed) },
                stale: stale as u32,
            });
            control.stale |= stale as u32;
            let offender = |k: u32| if k > 0 { k + id } else { 0 };
            control.list_needed = control
                .list_needed
                .max(s.neighbour_overflow[0].load(Relaxed));
            control.list_particle = control
                .list_particle
                .max(offender(s.neighbour_overflow[1].load(Relaxed)));
            control.slot_needed = control.slot_needed.max(s.overflow[0].load(Relaxed));
            control.slot_particle = control
                .slot_particle
                .max(offender(s.overflow[1].load(Relaxed)));
        }
        let last = states.len() - 1;
        cell_start.push(states[last].cell_start[cells] + (last * n) as u32);
        self.write(&self.frames, &frames);
        self.write(&self.particles, &particles);
        self.write(&self.forces, &forces);
        self.write(&self.cell_of, &cell_of);
        self.write(&self.cell_count, &cell_count);
        self.write(&self.cell_start, &cell_start);
        self.write(&self.cursor, &cursor);
        self.write(&self.sorted, &sorted);
        self.write(&self.lists, &lists);
        self.write(&self.list_count, &list_count);
        self.write(&self.built_at, &built_at);
        self.write(&self.slots[0], &slots);
        self.write(&self.slots[1], &slots_next);
        self.write_control(&control, &replicas);
        if let Some(g) = &self.gas {
            let gas: Vec<&GasState> = states.iter().filter_map(|s| s.gas.as_ref()).collect();
            if gas.len() == states.len() {
                g.upload(&self.ctx.queue, &gas);
                // the upload's solve counts start again from zero
                self.dispatched.solves = 0;
                self.gas_started = gas.iter().all(|s| s.started);
            }
        }
    }
}

impl GpuEngine {
    /// Clears the overflow flags (an ensemble's member whose bed overflowed has failed; the
    /// others go on, and a later overflow is theirs).
    pub fn clear_overflow(&self) {
        let at = std::mem::offset_of!(Control, list_needed) as u64;
        self.ctx.queue.write_buffer(&self.control, at, &[0u8; 16]);
    }
}
