//! The GPU engine: every buffer of a bed lives on the device for the whole run; the host
//! writes a batch of base frames, records many steps into one submission and reads buffers
//! back only for snapshots, series rows and the health check.

use super::bindings::{bind_group_of, pipeline, storage, Named, Over, Recorded};
pub use super::fused::{GpuStep, Mapping, StepOptions};
use super::GpuContext;
use crate::common::error::SimError;
use crate::common::layout::{
    BaseFrame, Control, Force, Params, Particle, ReplicaControl, Slot, MAX_NEIGHBOURS, MAX_SLOTS,
};
use crate::common::model::Model;
use crate::common::passes::Pass;
use crate::cpu::CpuState;
use bytemuck::Pod;
use wgpu::util::DeviceExt;

/// Steps recorded per submission (and frames the frame buffer holds).
pub const BATCH: usize = 256;
const WG: u32 = 64;
const SCAN_WG: u32 = 256;
/// Elements a scan workgroup covers (shaders/scan.wgsl SCAN_BLOCK).
const SCAN_BLOCK: u32 = 4096;

/// The DEM passes dispatched as one kernel each (the scan, with its levels, apart), with what
/// one invocation covers. Each binds, to every variable its shader declares, the engine's
/// buffer of that name (`super::bindings`).
const KERNELS: [(Pass, Over); 6] = [
    (Pass::Count, Over::Particles),
    (Pass::Scatter, Over::Particles),
    (Pass::SortCells, Over::Cells),
    (Pass::Neighbours, Over::Particles),
    (Pass::Contacts, Over::Particles),
    (Pass::Integrate, Over::Particles),
];

/// The scan's three entry points.
struct ScanPipes {
    counts: wgpu::ComputePipeline,
    in_place: wgpu::ComputePipeline,
    add: wgpu::ComputePipeline,
}

impl ScanPipes {
    fn new(device: &wgpu::Device) -> ScanPipes {
        ScanPipes {
            counts: pipeline(device, "scan", "scan_counts"),
            in_place: pipeline(device, "scan", "scan_in_place"),
            add: pipeline(device, "scan", "scan_add"),
        }
    }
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
    params_buf: wgpu::Buffer,
    walls: wgpu::Buffer,
    begin: Option<Recorded>,
    scan_pipes: ScanPipes,
    scan: Vec<ScanLevel>,
    /// The passes of [`KERNELS`], in its order.
    kernels: Vec<(Pass, Recorded)>,
    /// The fused kernel, once built ([`GpuEngine::set_step`]).
    fused: Option<super::fused::FusedKernel>,
    /// Which executor advances the beds.
    step_kind: GpuStep,
    /// The gas passes, when the gas is on.
    pub gas: Option<super::gas::GpuGas>,
    /// What the dispatches since the last check must have finished ([`GpuEngine::incomplete`]).
    dispatched: Dispatched,
    /// Whether the gas grid has had its first update (which takes ten times the sweeps).
    gas_started: bool,
}

/// What the device must have finished since the last completion check: every step of every
/// bed (the fused kernel's count) and every gas solve. The counts on the device wrap at 2³²;
/// so do these.
#[derive(Debug, Clone, Copy, Default)]
struct Dispatched {
    /// Invocation-steps each bed's fused workgroup must have finished, in all.
    invocation_steps: u32,
    /// Pressure solves each bed's grid must have finished, in all.
    solves: u32,
    /// Dispatches of the fused kernel since the last check, the most steps one took and the
    /// invocation-steps of a bed they held.
    fused: u32,
    longest: usize,
    since: u64,
    /// Steps since the last check.
    steps: u64,
}

fn groups(n: usize, wg: u32) -> u32 {
    (n as u32).div_ceil(wg).max(1)
}

/// The bed's storage buffers as [`GpuEngine::ensemble`] allocates them, bytes, by the names
/// the shaders give them: `replicas` beds of `n` particles in all, with `n_cells` neighbour
/// cells in all and `walls` walls (the gas grid's are [`super::gas::gas_buffers`]).
pub fn dem_buffers(
    walls: usize,
    n: usize,
    n_cells: usize,
    replicas: usize,
) -> Vec<(&'static str, usize)> {
    vec![
        ("walls", walls * 16),
        ("frames", BATCH * replicas * 16),
        ("control", 32 + 8 * replicas),
        ("particles", n * 40),
        ("forces", n * 16),
        ("cell_of", n * 4),
        ("cell_count", n_cells * 4),
        ("cell_start", (n_cells + 1) * 4),
        ("cursor", n_cells * 4),
        ("sorted", n * 4),
        ("lists", n * MAX_NEIGHBOURS * 4),
        ("list_count", n * 4),
        ("built_at", n * 8),
        ("slots_a", n * MAX_SLOTS * 8),
        ("slots_b", n * MAX_SLOTS * 8),
    ]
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
    /// frames (`replicas` per step in [`crate::cpu::engine::Engine::advance`]); the walls and constants are shared.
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
        let scan_pipes = ScanPipes::new(device);

        let params_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vibrobed.params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let sizes = dem_buffers(model.walls.len(), n, n_cells, replicas);
        let buf = |name: &str| {
            let bytes = sizes
                .iter()
                .find(|(k, _)| *k == name)
                .map_or(0, |(_, b)| *b);
            storage(device, &format!("vibrobed.{name}"), bytes)
        };
        let walls = buf("walls");
        ctx.queue
            .write_buffer(&walls, 0, bytemuck::cast_slice(&model.walls));
        let frames = buf("frames");
        let control = buf("control");
        let particles_buf = buf("particles");
        let forces = buf("forces");
        let cell_of = buf("cell_of");
        let cell_count = buf("cell_count");
        let cell_start = buf("cell_start");
        let cursor = buf("cursor");
        let sorted = buf("sorted");
        let lists = buf("lists");
        let list_count = buf("list_count");
        let built_at = buf("built_at");
        let slots = [buf("slots_a"), buf("slots_b")];

        let mut engine = GpuEngine {
            gas: None,
            params_buf,
            walls,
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
            begin: None,
            scan_pipes,
            scan: Vec::new(),
            kernels: Vec::new(),
            fused: None,
            step_kind: GpuStep::Passes,
            dispatched: Dispatched::default(),
            gas_started: false,
            ctx,
        };
        let gas = model.gas.map(|g| {
            let mut g = g;
            g.n_particles = n as u32;
            g.replicas = replicas as u32;
            let ctx = &engine.ctx;
            super::gas::GpuGas::new(&ctx.device, &ctx.queue, g, n, &engine.named())
        });
        engine.gas = gas;
        engine.build_kernels();
        engine.start(particles);
        engine
    }

    /// The beds' first contents: the particles, empty history slots, and a control record
    /// whose first step rebuilds every replica's lists.
    fn start(&self, particles: &[Particle]) {
        self.write(&self.particles, particles);
        self.write(&self.slots[0], &vec![Slot::default(); self.n * MAX_SLOTS]);
        let control = Control {
            step: u32::MAX,
            ..Default::default()
        };
        let stale = ReplicaControl {
            max_moved: f32::INFINITY.to_bits(),
            stale: 0,
        };
        self.write_control(&control, &vec![stale; self.replicas]);
    }

    /// The engine's buffers by the names the shaders give them (the gas's too).
    pub(crate) fn named(&self) -> Named<'_> {
        let dem = Named::new(&[
            ("params", &self.params_buf),
            ("walls", &self.walls),
            ("frames", &self.frames),
            ("control", &self.control),
            ("particles", &self.particles),
            ("forces", &self.forces),
            ("cell_of", &self.cell_of),
            ("cell_count", &self.cell_count),
            ("cell_start", &self.cell_start),
            ("cursor", &self.cursor),
            ("sorted", &self.sorted),
            ("lists", &self.lists),
            ("list_count", &self.list_count),
            ("built_at", &self.built_at),
        ]);
        match &self.gas {
            Some(g) => g.named(&dem),
            None => dem,
        }
    }

    /// The passes executor's pipelines' bind groups: the scan's levels, the begin-step pass
    /// and [`KERNELS`].
    fn build_kernels(&mut self) {
        let device = &self.ctx.device;
        let (n, n_cells, replicas) = (self.n, self.n_cells, self.replicas);
        let named = self.named();
        let scan = self.scan_levels(&named);

        let begin = Recorded::new(
            device,
            "begin_step",
            std::slice::from_ref(&named),
            groups(replicas, WG),
        );
        let kernels = KERNELS
            .iter()
            .map(|&(pass, over)| {
                let workgroups = match over {
                    Over::Particles => groups(n, WG),
                    Over::Cells => groups(n_cells, WG),
                    _ => unreachable!("the DEM kernels cover particles or cells"),
                };
                // the contact pass reads slots[parity] and writes the other
                let alternates: Vec<Named> = if pass == Pass::Contacts {
                    (0..2)
                        .map(|from| {
                            named.with(&[
                                ("slots_in", &self.slots[from]),
                                ("slots_out", &self.slots[1 - from]),
                            ])
                        })
                        .collect()
                } else {
                    vec![named.clone()]
                };
                (
                    pass,
                    Recorded::new(device, pass.name(), &alternates, workgroups),
                )
            })
            .collect();

        self.begin = Some(begin);
        self.scan = scan;
        self.kernels = kernels;
    }

    /// The multi-level scan's levels, each with its bind groups: level 0 holds the n_cells + 1
    /// starts, each higher level the block totals of the one below, up to a level that fits one
    /// workgroup.
    fn scan_levels(&self, named: &Named) -> Vec<ScanLevel> {
        let device = &self.ctx.device;
        let scan_pipes = &self.scan_pipes;
        let mut sizes = vec![self.n_cells + 1];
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
        // each entry point's bindings, the same at every level
        let binds = |entry: &str| super::bindings::bindings("scan", entry);
        let (b_counts, b_in_place, b_add) = (
            binds("scan_counts"),
            binds("scan_in_place"),
            binds("scan_add"),
        );
        sizes
            .iter()
            .enumerate()
            .map(|(k, &m)| {
                let lvl = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("vibrobed.scan_level"),
                    contents: bytemuck::cast_slice(&[m as u32, 0, 0, 0]),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
                let data = if k == 0 {
                    &self.cell_start
                } else {
                    &scan_sums[k - 1]
                };
                let sums = &scan_sums[k];
                let level = named.with(&[
                    ("level", &lvl),
                    ("data", data),
                    ("sums", sums),
                    ("counts", &self.cell_count),
                ]);
                let (up_pipe, up_entry, up_binds) = if k == 0 {
                    (&scan_pipes.counts, "scan_counts", &b_counts)
                } else {
                    (&scan_pipes.in_place, "scan_in_place", &b_in_place)
                };
                let up = bind_group_of(device, up_pipe, "scan", up_binds, up_entry, &level);
                let add =
                    bind_group_of(device, &scan_pipes.add, "scan", &b_add, "scan_add", &level);
                ScanLevel {
                    groups: groups(m, SCAN_BLOCK),
                    add_groups: groups(m, SCAN_WG),
                    up,
                    add,
                }
            })
            .collect()
    }
}

#[cfg(not(target_arch = "wasm32"))]
mod blocking;
mod complete;
mod pending;
mod readback;
pub use pending::PendingRead;
use readback::failure_of;
mod replicas;
mod steps;
