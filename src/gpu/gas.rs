//! The gas passes on the GPU: their buffers, pipelines and bind groups, beside the DEM's.

use super::bindings::{storage, Named, Over, Recorded};
use crate::base::gas::{GasCell, GasParams, DRAG_WORDS};
use crate::base::passes::Pass;
use crate::cpu::gas::GasState;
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
    pub vol: wgpu::Buffer,
    pub drag: wgpu::Buffer,
    pub eps: wgpu::Buffer,
    pub eps_old: wgpu::Buffer,
    pub ux: wgpu::Buffer,
    pub uz: wgpu::Buffer,
    pub fx: wgpu::Buffer,
    pub fz: wgpu::Buffer,
    pub kx: wgpu::Buffer,
    pub kz: wgpu::Buffer,
    pub p: wgpu::Buffer,
    pub rhs: wgpu::Buffer,
    pub coef: wgpu::Buffer,
    pub cells: wgpu::Buffer,
    pub reads: wgpu::Buffer,
    passes: Vec<(Pass, Recorded)>,
}

/// The gas grid's storage buffers as [`GpuGas::new`] allocates them, bytes, by their names:
/// every replica's grid of `g`, and `n` particles in all.
pub fn gas_buffers(g: &GasParams, n: usize) -> Vec<(&'static str, usize)> {
    let r = g.replicas.max(1) as usize;
    let (c, nfx, nfz) = (g.n_cells() * r, g.n_xfaces() * r, g.n_zfaces() * r);
    vec![
        ("gas_control", 16 * r),
        ("gas_vol", c * 4),
        ("gas_drag", DRAG_WORDS * c * 4),
        ("gas_eps", c * 4),
        ("gas_eps_old", c * 4),
        ("gas_ux", nfx * 4),
        ("gas_uz", nfz * 4),
        ("gas_fx", nfx * 4),
        ("gas_fz", nfz * 4),
        ("gas_kx", nfx * 4),
        ("gas_kz", nfz * 4),
        ("gas_p", c * 4),
        ("gas_rhs", c * 4),
        ("gas_coef", c * 20),
        ("gas_cells", c * 32),
        ("gas_reads", n * 20),
    ]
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
        let sizes = gas_buffers(&g, n);
        let b = |name: &str| {
            let bytes = sizes
                .iter()
                .find(|(k, _)| *k == name)
                .map_or(0, |(_, b)| *b);
            storage(device, &format!("vibrobed.{name}"), bytes)
        };
        let gas = GpuGas {
            g,
            params,
            control: b("gas_control"),
            vol: b("gas_vol"),
            drag: b("gas_drag"),
            eps: b("gas_eps"),
            eps_old: b("gas_eps_old"),
            ux: b("gas_ux"),
            uz: b("gas_uz"),
            fx: b("gas_fx"),
            fz: b("gas_fz"),
            kx: b("gas_kx"),
            kz: b("gas_kz"),
            p: b("gas_p"),
            rhs: b("gas_rhs"),
            coef: b("gas_coef"),
            cells: b("gas_cells"),
            reads: b("gas_reads"),
            passes: Vec::new(),
        };
        queue.write_buffer(&gas.eps, 0, bytemuck::cast_slice(&vec![1.0f32; c]));
        queue.write_buffer(&gas.eps_old, 0, bytemuck::cast_slice(&vec![1.0f32; c]));
        queue.write_buffer(
            &gas.cells,
            0,
            bytemuck::cast_slice(&vec![
                GasCell {
                    eps: 1.0,
                    ..Default::default()
                };
                c
            ]),
        );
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

    /// The DEM's buffers `dem` and the gas's, by the names the shaders give them.
    pub fn named<'a>(&'a self, dem: &Named<'a>) -> Named<'a> {
        dem.with(&[
            ("gas", &self.params),
            ("gas_control", &self.control),
            ("vol", &self.vol),
            ("drag", &self.drag),
            ("eps", &self.eps),
            ("eps_old", &self.eps_old),
            ("ux", &self.ux),
            ("uz", &self.uz),
            ("fx", &self.fx),
            ("fz", &self.fz),
            ("kx", &self.kx),
            ("kz", &self.kz),
            ("p", &self.p),
            ("rhs", &self.rhs),
            ("coef", &self.coef),
            ("cells", &self.cells),
            ("reads", &self.reads),
        ])
    }

    /// Records one gas pass.
    pub fn record(&self, pass: &mut wgpu::ComputePass, which: Pass) {
        if let Some((_, k)) = self.passes.iter().find(|(p, _)| *p == which) {
            k.record(pass, 0);
        }
    }

    /// Writes one CPU gas state per replica into the device buffers, one grid after another.
    pub fn upload(&self, queue: &wgpu::Queue, states: &[&GasState]) {
        use std::sync::atomic::Ordering::Relaxed;
        let w = |b: &wgpu::Buffer, bytes: &[u8]| {
            if !bytes.is_empty() {
                queue.write_buffer(b, 0, bytes)
            }
        };
        fn cat<T: Copy>(states: &[&GasState], f: impl Fn(&GasState) -> &[T]) -> Vec<T> {
            states.iter().flat_map(|s| f(s).iter().copied()).collect()
        }
        let vol: Vec<i32> = states
            .iter()
            .flat_map(|s| s.vol.iter().map(|a| a.load(Relaxed)))
            .collect();
        let drag: Vec<i32> = states
            .iter()
            .flat_map(|s| s.drag.iter().map(|a| a.load(Relaxed)))
            .collect();
        w(&self.vol, bytemuck::cast_slice(&vol));
        w(&self.drag, bytemuck::cast_slice(&drag));
        w(&self.eps, bytemuck::cast_slice(&cat(states, |s| &s.eps)));
        w(
            &self.eps_old,
            bytemuck::cast_slice(&cat(states, |s| &s.eps_old)),
        );
        w(&self.ux, bytemuck::cast_slice(&cat(states, |s| &s.ux)));
        w(&self.uz, bytemuck::cast_slice(&cat(states, |s| &s.uz)));
        w(&self.fx, bytemuck::cast_slice(&cat(states, |s| &s.fx)));
        w(&self.fz, bytemuck::cast_slice(&cat(states, |s| &s.fz)));
        w(&self.kx, bytemuck::cast_slice(&cat(states, |s| &s.kx)));
        w(&self.kz, bytemuck::cast_slice(&cat(states, |s| &s.kz)));
        w(&self.p, bytemuck::cast_slice(&cat(states, |s| &s.p)));
        w(&self.rhs, bytemuck::cast_slice(&cat(states, |s| &s.rhs)));
        w(&self.coef, bytemuck::cast_slice(&cat(states, |s| &s.coef)));
        w(
            &self.cells,
            bytemuck::cast_slice(&cat(states, |s| &s.cells)),
        );
        w(
            &self.reads,
            bytemuck::cast_slice(&cat(states, |s| &s.at_particles)),
        );
        let control: Vec<GasControl> = states
            .iter()
            .map(|s| GasControl {
                started: s.started as u32,
                sweeps: s.sweeps,
                residual: s.residual,
                solved: 0,
            })
            .collect();
        w(&self.control, bytemuck::cast_slice(&control));
    }
}
