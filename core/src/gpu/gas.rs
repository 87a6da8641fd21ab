//! The gas passes on the GPU: their buffers, pipelines and bind groups, beside the DEM's.

use super::bindings::{storage, Named, Over, Recorded};
use crate::common::gas::GasParams;
use crate::common::passes::Pass;
use crate::cpu::gas::{GasState, Per, GAS_BUFFERS};
use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

/// The device's gas bookkeeping (shaders/gas_shared.wgsl `GasControl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GasControl {
    pub started: u32,
    pub sweeps: u32,
    pub residual: f32,
    /// Solves that ran whole (the proof at the end of shaders/gas_solve.wgsl).
    pub solved: u32,
}

/// The gas passes in plan order, with what one invocation covers. Each binds, to every
/// variable its shader declares, the buffer of that name: the gas's below or the DEM's.
const KERNELS: [(Pass, Over); 10] = [
    (Pass::GasDeposit, Over::Particles),
    (Pass::GasFields, Over::GasCells),
    (Pass::GasBeta, Over::Particles),
    (Pass::GasPredict, Over::GasFaces),
    (Pass::GasRhs, Over::GasCells),
    (Pass::GasSolve, Over::Replicas),
    (Pass::GasCorrect, Over::GasFaces),
    (Pass::GasCells, Over::GasCells),
    (Pass::GasDrag, Over::Particles),
    (Pass::GasForce, Over::Particles),
];

pub struct GpuGas {
    pub g: GasParams,
    /// `g` on the device (the shaders' `gas`).
    pub params: wgpu::Buffer,
    pub control: wgpu::Buffer,
    /// The buffers of [`GAS_BUFFERS`], in its order, every replica's grid one after another.
    buffers: Vec<wgpu::Buffer>,
    passes: Vec<(Pass, Recorded)>,
}

/// The gas grid's storage buffers as [`GpuGas::new`] allocates them, bytes, by their names:
/// every replica's grid of `g`, and `n` particles in all.
pub fn gas_buffers(g: &GasParams, n: usize) -> Vec<(&'static str, usize)> {
    let r = g.replicas.max(1) as usize;
    let mut v = vec![("gas_control", 16 * r)];
    for b in GAS_BUFFERS {
        // the particles' records are of all replicas already
        let records = match b.per {
            Per::Particle => b.records(g, n),
            _ => b.records(g, 0) * r,
        };
        v.push((b.device, records * b.bytes));
    }
    v
}

impl GpuGas {
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        g: GasParams,
        n: usize,
        dem: &Named,
    ) -> GpuGas {
        // every replica's grid, one after another
        let r = g.replicas.max(1) as usize;
        let (c, nfx, nfz) = (g.n_cells() * r, g.n_xfaces() * r, g.n_zfaces() * r);
        let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vibrobed.gas_params"),
            contents: bytemuck::bytes_of(&g),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let mut made = gas_buffers(&g, n)
            .into_iter()
            .map(|(name, bytes)| storage(device, &format!("vibrobed.{name}"), bytes));
        let control = made.next().expect("the gas control buffer");
        let gas = GpuGas {
            g,
            params,
            control,
            buffers: made.collect(),
            passes: Vec::new(),
        };
        // a new grid as a new CPU state holds it, every replica's
        let fresh = GasState::new(g);
        for (b, buffer) in GAS_BUFFERS.iter().zip(&gas.buffers) {
            let one = fresh.bytes(b.name);
            if b.per != Per::Particle && one.iter().any(|&x| x != 0) {
                queue.write_buffer(buffer, 0, &one.repeat(r));
            }
        }
        let named = gas.named(dem);
        let per = |k: usize| (k as u32).div_ceil(64).max(1);
        let passes = KERNELS
            .iter()
            .map(|&(pass, over)| {
                let workgroups = match over {
                    Over::Particles => per(n),
                    Over::GasCells => per(c),
                    Over::GasFaces => per(nfx + nfz),
                    Over::Replicas => r as u32,
                    Over::Cells => unreachable!("the gas passes cover no list-build cell"),
                };
                let named = std::slice::from_ref(&named);
                (pass, Recorded::new(device, pass.name(), named, workgroups))
            })
            .collect();
        GpuGas { passes, ..gas }
    }

    /// The device buffer of [`GAS_BUFFERS`]'s `name`.
    pub fn buffer(&self, name: &str) -> &wgpu::Buffer {
        let k = GAS_BUFFERS
            .iter()
            .position(|b| b.name == name)
            .expect("a gas buffer of that name");
        &self.buffers[k]
    }

    /// The DEM's buffers `dem` and the gas's, by the names the shaders give them.
    pub fn named<'a>(&'a self, dem: &Named<'a>) -> Named<'a> {
        let mut v: Vec<(&'static str, &wgpu::Buffer)> =
            vec![("gas", &self.params), ("gas_control", &self.control)];
        v.extend(
            GAS_BUFFERS
                .iter()
                .zip(&self.buffers)
                .map(|(b, x)| (b.shader, x)),
        );
        dem.with(&v)
    }

    /// Records one gas pass.
    pub fn record(&self, pass: &mut wgpu::ComputePass, which: Pass) {
        if let Some((_, k)) = self.passes.iter().find(|(p, _)| *p == which) {
            k.record(pass, 0);
        }
    }

    /// Writes one CPU gas state per replica into the device buffers, one grid after another.
    pub fn upload(&self, queue: &wgpu::Queue, states: &[&GasState]) {
        for (b, buffer) in GAS_BUFFERS.iter().zip(&self.buffers) {
            let bytes: Vec<u8> = states.iter().flat_map(|s| s.bytes(b.name)).collect();
            if !bytes.is_empty() {
                queue.write_buffer(buffer, 0, &bytes);
            }
        }
        let control: Vec<GasControl> = states
            .iter()
            .map(|s| GasControl {
                started: s.started as u32,
                sweeps: s.sweeps,
                residual: s.residual,
                solved: 0,
            })
            .collect();
        queue.write_buffer(&self.control, 0, bytemuck::cast_slice(&control));
    }
}
