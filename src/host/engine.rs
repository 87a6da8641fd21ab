//! The engine a run gets on this host: the backend asked for, the adapter opened (or the CPU
//! with a notice), the bed weighed against the machine, the GPU engine awaited by blocking.

use super::cpu;
use super::gpu::open;
use super::memory::check_host;
use crate::common::layout::Particle;
use crate::common::model::Model;
use crate::cpu::engine::Engine;
use crate::gpu::{GpuContext, GpuError};
use crate::sim::backend::{gpu_engine, Backend, GpuChoice};
use crate::sim::resources;

/// The GPU the chosen backend runs on, or None for the CPU. With `auto` and no hardware
/// adapter (none, or only a software one, unless named) it prints a one-line notice and
/// takes the CPU.
pub fn context(backend: Backend, adapter: Option<&str>) -> Result<Option<GpuContext>, GpuError> {
    match backend {
        Backend::Cpu => Ok(None),
        Backend::Gpu => Ok(Some(open(adapter)?)),
        Backend::Auto => match open(adapter) {
            // a software rasteriser (lavapipe) is slower than the CPU backend on the same cores
            Ok(ctx) if ctx.info.device_type == wgpu::DeviceType::Cpu && adapter.is_none() => {
                eprintln!(
                    "note: running on the CPU backend; the only adapter is the software one ({}), \
                     which is slower (--backend gpu uses it anyway)",
                    ctx.info.name
                );
                Ok(None)
            }
            Ok(ctx) => Ok(Some(ctx)),
            Err(e) => {
                eprintln!("note: running on the CPU backend ({e})");
                Ok(None)
            }
        },
    }
}

/// An engine for `particles` on the chosen backend (see [`context`]), on the GPU with the
/// executor `gpu` asks for ([`crate::sim::backend::choose_step`]).
pub fn engine(
    model: &Model,
    particles: Vec<Particle>,
    backend: Backend,
    adapter: Option<&str>,
    gpu: GpuChoice,
) -> Result<Box<dyn Engine>, GpuError> {
    let ctx = context(backend, adapter)?;
    fits(model, ctx.as_ref()).map_err(GpuError::Memory)?;
    engine_on(ctx, model, particles, backend, gpu)
}

/// Refuses a bed of `model` the machine cannot hold on `ctx` (the CPU when None): the host's
/// available memory, and on a GPU the adapter's buffer limits ([`resources`]).
pub fn fits(model: &Model, ctx: Option<&GpuContext>) -> Result<(), String> {
    match ctx {
        None => check_host(
            model,
            resources::cpu_host_bytes(model),
            "the CPU backend's arrays and a record's copies",
        ),
        Some(ctx) => {
            resources::check_device(model, &ctx.device.limits(), &ctx.info.name)?;
            check_host(
                model,
                resources::gpu_host_bytes(model),
                "the fill and a record's copies",
            )
        }
    }
}

/// An engine for `particles` on `ctx` (the CPU when None) with the GPU executor `gpu` asks
/// for; `backend` is the one asked for (auto prints where the bed runs). An error the device
/// raises while it takes the bed (its buffers, their bindings) comes back as
/// [`GpuError::Memory`], not as wgpu's panic.
pub fn engine_on(
    ctx: Option<GpuContext>,
    model: &Model,
    particles: Vec<Particle>,
    backend: Backend,
    gpu: GpuChoice,
) -> Result<Box<dyn Engine>, GpuError> {
    Ok(match ctx {
        None => Box::new(cpu::engine(model, particles)),
        Some(ctx) => {
            let name = ctx.info.name.clone();
            let (engine, how) = pollster::block_on(gpu_engine(ctx, model, &particles, gpu))?;
            if backend == Backend::Auto {
                eprintln!("note: running on the GPU ({name}), {how}; --backend cpu takes the CPU");
            }
            Box::new(engine)
        }
    })
}
