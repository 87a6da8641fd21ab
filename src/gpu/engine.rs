//! The GPU engine: every buffer of a bed lives on the device for the whole run; the host
//! writes a batch of base frames, records many steps into one submission and reads buffers
//! back only for snapshots, series rows and the health check.

use super::shaders::source;
use super::GpuContext;
use crate::cpu::CpuState;
use crate::layout::{
    Control, Force, Frame, Params, Particle, ReplicaControl, Slot, MAX_NEIGHBOURS, MAX_SLOTS,
};
use crate::model::Model;
use crate::passes::Pass;
use crate::sim::{Engine, SimError};
use bytemuck::Pod;
use std::sync::mpsc;
use wgpu::util::DeviceExt;

/// Steps recorded per submission (and frames the frame buffer holds).
pub const BATCH: usize = 256;
const WG: u32 = 64;
const SCAN_WG: u32 = 256;
/// Elements a scan workgroup covers (shaders/scan.wgsl SCAN_BLOCK).
const SCAN_BLOCK: u32 = 4096;

struct Pipes {
    begin: wgpu::ComputePipeline,
    count: wgpu::ComputePipeline,
    scan_counts: wgpu::ComputePipeline,
    scan_in_place: wgpu::ComputePipeline,
    scan_add: wgpu::ComputePipeline,
    scatter: wgpu::ComputePipeline,
    sort_cells: wgpu::ComputePipeline,
    neighbours: wgpu::ComputePipeline,
    contacts: wgpu::ComputePipeline,
    integrate: wgpu::ComputePipeline,
}

/// One level of the multi-level scan.
struct ScanLevel {
    /// workgroups of the up-sweep (a block each)
    groups: u32,
    /// workgroups of scan_add (an element per thread)
    add_groups: u32,
    /// scan_counts (level 0) or scan_in_place
    up: wgpu::BindGroup,
    /// scan_add on this level's data with its scanned block sums
    add: wgpu::BindGroup,
}

pub struct GpuEngine {
    pub ctx: GpuContext,
    pub params: Params,
    n: usize,
    /// Beds advanced together (1 for a single run).
    replicas: usize,
    /// Cells of all replicas together.
    n_cells: usize,
    pub frames: wgpu::Buffer,
    pub control: wgpu::Buffer,
    pub particles: wgpu::Buffer,
    pub forces: wgpu::Buffer,
    pub cell_of: wgpu::Buffer,
    pub cell_count: wgpu::Buffer,
    pub cell_start: wgpu::Buffer,
    pub cursor: wgpu::Buffer,
    pub sorted: wgpu::Buffer,
    pub lists: wgpu::Buffer,
    pub list_count: wgpu::Buffer,
    pub built_at: wgpu::Buffer,
    /// Steps begun since the start, as the device counts them (`Control::total`).
    total: u64,
    /// History slots; the contact pass reads `slots[parity]` and writes the other.
    pub slots: [wgpu::Buffer; 2],
    parity: usize,
    pipes: Pipes,
    begin: wgpu::BindGroup,
    count: wgpu::BindGroup,
    scan: Vec<ScanLevel>,
    scatter: wgpu::BindGroup,
    sort_cells: wgpu::BindGroup,
    neighbours: wgpu::BindGroup,
    contacts: [wgpu::BindGroup; 2],
    integrate: wgpu::BindGroup,
    /// The gas passes, when the gas is on.
    pub gas: Option<super::gas::GpuGas>,
}

pub(crate) fn storage(device: &wgpu::Device, label: &str, bytes: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        // a binding may not be empty
        size: bytes.max(256) as u64,
        usage: wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_DST
            | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    })
}

pub(crate) fn pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    label: &str,
    entry: &str,
) -> wgpu::ComputePipeline {
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(label),
        layout: None,
        module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    })
}

pub(crate) fn bind(
    device: &wgpu::Device,
    pipe: &wgpu::ComputePipeline,
    label: &str,
    buffers: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = buffers
        .iter()
        .enumerate()
        .map(|(k, b)| wgpu::BindGroupEntry {
            binding: k as u32,
            resource: b.as_entire_binding(),
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout: &pipe.get_bind_group_layout(0),
        entries: &entries,
    })
}

/// A history slot's partner moved into (`into`) or out of the ensemble's numbering by `id`
/// (walls and empty slots keep theirs).
fn renumber(mut s: Slot, id: u32, into: bool) -> Slot {
    if s.partner != crate::layout::EMPTY && s.partner < crate::layout::WALL_ID {
        s.partner = if into {
            s.partner.wrapping_add(id)
        } else {
            s.partner.wrapping_sub(id)
        };
    }
    s
}

fn groups(n: usize, wg: u32) -> u32 {
    (n as u32).div_ceil(wg).max(1)
}

impl GpuEngine {
    /// Puts a bed on the device. Lists start stale (built on the first step), slots empty.
    pub fn new(ctx: GpuContext, model: &Model, particles: &[Particle]) -> GpuEngine {
        GpuEngine::ensemble(ctx, model, particles, 1)
    }

    /// Puts `replicas` beds of the same model on the device, to advance in the same
    /// dispatches: `particles` holds them one after another (`particles.len() / replicas`
    /// each, ids local to nothing: replica r's particle k has id `r * n + k`). Each replica
    /// has its own block of cells, its own gas grid, its own rebuild decisions and its own
    /// frames (`replicas` per step in [`Engine::advance`]); the walls and constants are shared.
    pub fn ensemble(
        ctx: GpuContext,
        model: &Model,
        particles: &[Particle],
        replicas: usize,
    ) -> GpuEngine {
        let device = &ctx.device;
        let replicas = replicas.max(1);
        assert_eq!(
            particles.len() % replicas,
            0,
            "every replica holds the same number of particles"
        );
        let mut params = model.params;
        params.n_particles = particles.len() as u32;
        params.replicas = replicas as u32;
        params.replica_particles = ((particles.len() / replicas) as u32).max(1);
        let n = particles.len();
        let n_cells = params.n_cells() * replicas;
        let module = |name: &str| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(name),
                source: wgpu::ShaderSource::Wgsl(source(name).into()),
            })
        };
        let (m_begin, m_count, m_scan, m_scatter, m_sort, m_neigh, m_contacts, m_integrate) = (
            module("begin_step"),
            module("count"),
            module("scan"),
            module("scatter"),
            module("sort_cells"),
            module("neighbours"),
            module("contacts"),
            module("integrate"),
        );
        let pipes = Pipes {
            begin: pipeline(device, &m_begin, "vibrobed.begin_step", "main"),
            count: pipeline(device, &m_count, "vibrobed.count", "main"),
            scan_counts: pipeline(device, &m_scan, "vibrobed.scan_counts", "scan_counts"),
            scan_in_place: pipeline(device, &m_scan, "vibrobed.scan_in_place", "scan_in_place"),
            scan_add: pipeline(device, &m_scan, "vibrobed.scan_add", "scan_add"),
            scatter: pipeline(device, &m_scatter, "vibrobed.scatter", "main"),
            sort_cells: pipeline(device, &m_sort, "vibrobed.sort_cells", "main"),
            neighbours: pipeline(device, &m_neigh, "vibrobed.neighbours", "main"),
            contacts: pipeline(device, &m_contacts, "vibrobed.contacts", "main"),
            integrate: pipeline(device, &m_integrate, "vibrobed.integrate", "main"),
        };

        let params_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vibrobed.params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let walls = storage(device, "vibrobed.walls", model.walls.len() * 16);
        ctx.queue
            .write_buffer(&walls, 0, bytemuck::cast_slice(&model.walls));
        let frames = storage(device, "vibrobed.frames", BATCH * replicas * 16);
        let control = storage(device, "vibrobed.control", 32 + 8 * replicas);
        let particles_buf = storage(device, "vibrobed.particles", n * 40);
        let forces = storage(device, "vibrobed.forces", n * 16);
        let cell_of = storage(device, "vibrobed.cell_of", n * 4);
        let cell_count = storage(device, "vibrobed.cell_count", n_cells * 4);
        let cell_start = storage(device, "vibrobed.cell_start", (n_cells + 1) * 4);
        let cursor = storage(device, "vibrobed.cursor", n_cells * 4);
        let sorted = storage(device, "vibrobed.sorted", n * 4);
        let lists = storage(device, "vibrobed.lists", n * MAX_NEIGHBOURS * 4);
        let list_count = storage(device, "vibrobed.list_count", n * 4);
        let built_at = storage(device, "vibrobed.built_at", n * 8);
        let slots = [
            storage(device, "vibrobed.slots_a", n * MAX_SLOTS * 8),
            storage(device, "vibrobed.slots_b", n * MAX_SLOTS * 8),
        ];

        // the scan's levels: level 0 holds the n_cells + 1 starts, each higher level the block
        // totals of the one below, up to a level that fits one workgroup
        let mut sizes = vec![n_cells + 1];
        while groups(*sizes.last().unwrap(), SCAN_BLOCK) > 1 {
            sizes.push(groups(*sizes.last().unwrap(), SCAN_BLOCK) as usize);
        }
        let scan_sums: Vec<wgpu::Buffer> = sizes
            .iter()
            .map(|&m| {
                storage(
                    device,
                    "vibrobed.scan_sums",
                    groups(m, SCAN_BLOCK) as usize * 4,
                )
            })
            .collect();
        let scan: Vec<ScanLevel> = sizes
            .iter()
            .enumerate()
            .map(|(k, &m)| {
                let lvl = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("vibrobed.scan_level"),
                    contents: bytemuck::cast_slice(&[m as u32, 0, 0, 0]),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
                let data = if k == 0 {
                    &cell_start
                } else {
                    &scan_sums[k - 1]
                };
                let sums = &scan_sums[k];
                let up = if k == 0 {
                    bind(
                        device,
                        &pipes.scan_counts,
                        "vibrobed.scan_counts",
                        &[&lvl, &control, data, sums, &cell_count],
                    )
                } else {
                    bind(
                        device,
                        &pipes.scan_in_place,
                        "vibrobed.scan_in_place",
                        // the shared block code names the counts too (unread here)
                        &[&lvl, &control, data, sums, &cell_count],
                    )
                };
                let add = bind(
                    device,
                    &pipes.scan_add,
                    "vibrobed.scan_add",
                    &[&lvl, &control, data, sums],
                );
                ScanLevel {
                    groups: groups(m, SCAN_BLOCK),
                    add_groups: groups(m, SCAN_WG),
                    up,
                    add,
                }
            })
            .collect();

        let begin = bind(
            device,
            &pipes.begin,
            "vibrobed.begin_step",
            &[&params_buf, &control],
        );
        let count = bind(
            device,
            &pipes.count,
            "vibrobed.count",
            &[
                &params_buf,
                &frames,
                &control,
                &particles_buf,
                &cell_of,
                &cell_count,
            ],
        );
        let scatter = bind(
            device,
            &pipes.scatter,
            "vibrobed.scatter",
            &[
                &params_buf,
                &control,
                &cell_of,
                &cell_start,
                &cursor,
                &sorted,
            ],
        );
        let sort_cells = bind(
            device,
            &pipes.sort_cells,
            "vibrobed.sort_cells",
            &[
                &params_buf,
                &control,
                &cell_start,
                &sorted,
                &cell_count,
                &cursor,
            ],
        );
        let neighbours = bind(
            device,
            &pipes.neighbours,
            "vibrobed.neighbours",
            &[
                &params_buf,
                &frames,
                &control,
                &particles_buf,
                &cell_start,
                &sorted,
                &lists,
                &list_count,
                &built_at,
            ],
        );
        let contacts_bg = |from: usize| {
            bind(
                device,
                &pipes.contacts,
                "vibrobed.contacts",
                &[
                    &params_buf,
                    &frames,
                    &control,
                    &walls,
                    &particles_buf,
                    &lists,
                    &list_count,
                    &slots[from],
                    &slots[1 - from],
                    &forces,
                ],
            )
        };
        let contacts = [contacts_bg(0), contacts_bg(1)];
        let integrate = bind(
            device,
            &pipes.integrate,
            "vibrobed.integrate",
            &[&params_buf, &control, &forces, &particles_buf, &built_at],
        );

        let gas = model.gas.map(|g| {
            let mut g = g;
            g.n_particles = n as u32;
            g.replicas = replicas as u32;
            super::gas::GpuGas::new(
                device,
                &ctx.queue,
                g,
                n,
                super::gas::DemBuffers {
                    frames: &frames,
                    control: &control,
                    particles: &particles_buf,
                    forces: &forces,
                },
            )
        });
        let engine = GpuEngine {
            gas,
            params,
            n,
            replicas,
            n_cells,
            frames,
            control,
            particles: particles_buf,
            forces,
            cell_of,
            cell_count,
            cell_start,
            cursor,
            sorted,
            lists,
            list_count,
            built_at,
            slots,
            total: 0,
            parity: 0,
            pipes,
            begin,
            count,
            scan,
            scatter,
            sort_cells,
            neighbours,
            contacts,
            integrate,
            ctx,
        };
        engine.write(&engine.particles, particles);
        engine.write(&engine.slots[0], &vec![Slot::default(); n * MAX_SLOTS]);
        let control = Control {
            step: u32::MAX,
            ..Default::default()
        };
        engine.write_control(
            &control,
            &vec![
                ReplicaControl {
                    max_moved: f32::INFINITY.to_bits(),
                    stale: 0,
                };
                replicas
            ],
        );
        engine
    }

    /// The device's step count for the host's `total`: its remainder modulo gas.every (a
    /// batch adds at most a few thousand to it, far from u32's end).
    fn device_total(&self, total: u64) -> u32 {
        let every = self.gas.as_ref().map_or(1, |g| g.g.every.max(1)) as u64;
        (total % every) as u32
    }

    fn write_control(&self, control: &Control, replicas: &[ReplicaControl]) {
        let mut bytes = bytemuck::bytes_of(control).to_vec();
        bytes.extend_from_slice(bytemuck::cast_slice(replicas));
        self.ctx.queue.write_buffer(&self.control, 0, &bytes);
    }

    fn write<T: Pod>(&self, buffer: &wgpu::Buffer, data: &[T]) {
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
        let device = &self.ctx.device;
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("vibrobed.readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("vibrobed.readback"),
        });
        enc.copy_buffer_to_buffer(buffer, offset, &staging, 0, size);
        self.ctx.queue.submit([enc.finish()]);
        let (tx, rx) = mpsc::channel();
        staging.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("the device answers");
        rx.recv()
            .expect("the map callback ran")
            .expect("the readback buffer maps");
        let view = staging
            .slice(..)
            .get_mapped_range()
            .expect("the mapped range is readable");
        let out = bytemuck::cast_slice(&view).to_vec();
        drop(view);
        staging.unmap();
        out
    }

    fn record(&self, pass: &mut wgpu::ComputePass, which: Pass, parity: usize) {
        let np = groups(self.n, WG);
        let mut run = |pipe: &wgpu::ComputePipeline, bg: &wgpu::BindGroup, g: u32| {
            pass.set_pipeline(pipe);
            pass.set_bind_group(0, bg, &[]);
            pass.dispatch_workgroups(g, 1, 1);
        };
        match which {
            Pass::Count => run(&self.pipes.count, &self.count, np),
            Pass::Scan => {
                for (k, level) in self.scan.iter().enumerate() {
                    let pipe = if k == 0 {
                        &self.pipes.scan_counts
                    } else {
                        &self.pipes.scan_in_place
                    };
                    run(pipe, &level.up, level.groups);
                }
                for level in self.scan.iter().rev().skip(1) {
                    run(&self.pipes.scan_add, &level.add, level.add_groups);
                }
            }
            Pass::Scatter => run(&self.pipes.scatter, &self.scatter, np),
            Pass::SortCells => run(
                &self.pipes.sort_cells,
                &self.sort_cells,
                groups(self.n_cells, WG),
            ),
            Pass::Neighbours => run(&self.pipes.neighbours, &self.neighbours, np),
            Pass::Contacts => run(&self.pipes.contacts, &self.contacts[parity], np),
            Pass::Integrate => run(&self.pipes.integrate, &self.integrate, np),
            gas_pass => {
                if let Some(g) = &self.gas {
                    g.record(pass, gas_pass);
                }
            }
        }
    }

    /// Records and submits one step per `replicas` frames (at most [`BATCH`] steps); no
    /// read-back.
    fn submit_steps(&mut self, frames: &[Frame]) {
        assert!(
            frames.len() <= BATCH * self.replicas && frames.len().is_multiple_of(self.replicas)
        );
        self.write(&self.frames, frames);
        // the begin-step pass advances this to 0 on the batch's first step
        self.ctx
            .queue
            .write_buffer(&self.control, 0, bytemuck::bytes_of(&u32::MAX));
        // the device counts steps from the host's u64 count modulo gas.every (all the gas
        // passes ask of it), so the two agree past 2^32 steps
        self.ctx.queue.write_buffer(
            &self.control,
            std::mem::offset_of!(Control, total) as u64,
            bytemuck::bytes_of(&self.device_total(self.total)),
        );
        let mut enc = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("vibrobed.steps"),
            });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("vibrobed.steps"),
                timestamp_writes: None,
            });
            let mut parity = self.parity;
            for _ in frames.chunks(self.replicas) {
                pass.set_pipeline(&self.pipes.begin);
                pass.set_bind_group(0, &self.begin, &[]);
                pass.dispatch_workgroups(groups(self.replicas, WG), 1, 1);
                // the plan's passes: the rebuild is decided on the device (the begin-step
                // pass), so the list build is recorded and skips there; the gas update is due
                // on steps the host knows (the passes check it themselves too)
                let step = crate::passes::Step {
                    rebuild: true,
                    gas: self.gas.is_some(),
                    gas_update: self
                        .gas
                        .as_ref()
                        .is_some_and(|g| crate::passes::gas_update_due(self.total, g.g.every)),
                };
                self.total += 1;
                for p in crate::passes::plan(step) {
                    self.record(&mut pass, p, parity);
                }
                parity = 1 - parity;
            }
            self.parity = parity;
        }
        self.ctx.queue.submit([enc.finish()]);
    }

    /// Writes a CPU state into the device buffers, to go on with [`Engine::advance`] (whose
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

    fn upload_state(&mut self, s: &CpuState, begun: bool) {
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
            let gas: Vec<&crate::cpu::gas::GasState> =
                states.iter().filter_map(|s| s.gas.as_ref()).collect();
            if gas.len() == states.len() {
                g.upload(&self.ctx.queue, &gas);
            }
        }
    }

    /// Runs the given passes once on the uploaded state (no begin-step pass: the frame and the
    /// rebuild decision are the ones `upload_begun` wrote).
    pub fn run_passes(&mut self, passes: &[Pass]) {
        let mut enc = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("vibrobed.passes"),
            });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("vibrobed.passes"),
                timestamp_writes: None,
            });
            for &p in passes {
                self.record(&mut pass, p, self.parity);
                if p == Pass::Contacts {
                    self.parity = 1 - self.parity;
                }
            }
        }
        self.ctx.queue.submit([enc.finish()]);
    }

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
        let mut gas: Vec<&mut crate::cpu::gas::GasState> =
            states.iter_mut().filter_map(|s| s.gas.as_mut()).collect();
        if self.gas.is_some() && gas.len() == self.replicas {
            self.download_gas_replicas(&mut gas);
        }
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
        super::describe(&self.ctx.info)
    }
    /// One step per frame; an ensemble takes `replicas` frames per step (step-major:
    /// `frames[step * replicas + r]`).
    fn advance(&mut self, frames: &[Frame]) -> Result<(), (SimError, usize)> {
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
    fn gas(&mut self) -> Option<(Vec<crate::gas::GasCell>, f32)> {
        let g = self.gas.as_ref()?;
        let cells = self.read(&g.cells, g.g.n_cells());
        let control = self.read::<super::gas::GasControl>(&g.control, 1)[0];
        Some((cells, control.residual))
    }
    fn state(&mut self) -> CpuState {
        let mut s = CpuState::new(self.params, Vec::new(), Vec::new());
        // download fills the gas state too
        s.gas = self
            .gas
            .as_ref()
            .map(|g| crate::cpu::gas::GasState::new(g.g));
        self.download(&mut s);
        s.steps = self.total;
        s
    }
    fn restore(&mut self, s: &CpuState) {
        self.upload(s);
    }
    fn failure(&mut self) -> Option<SimError> {
        let c = self.control();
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
}
