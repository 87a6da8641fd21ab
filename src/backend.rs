//! Choosing where the passes run.

use crate::gpu::engine::GpuEngine;
use crate::gpu::{GpuContext, GpuError};
use crate::layout::Particle;
use crate::model::Model;
use crate::sim::{CpuEngine, Engine};

/// `--backend`: a GPU adapter when there is one (auto), a GPU or fail (gpu), the CPU (cpu).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Backend {
    #[default]
    Auto,
    Gpu,
    Cpu,
}

impl std::str::FromStr for Backend {
    type Err = String;
    fn from_str(s: &str) -> Result<Backend, String> {
        match s {
            "auto" => Ok(Backend::Auto),
            "gpu" => Ok(Backend::Gpu),
            "cpu" => Ok(Backend::Cpu),
            other => Err(format!("--backend = {other:?}: use auto, gpu or cpu")),
        }
    }
}

/// An engine for `particles` on the chosen backend. With `auto` and no hardware adapter (none,
/// or only a software one, unless named) it prints a one-line notice and takes the CPU.
pub fn engine(
    model: &Model,
    particles: Vec<Particle>,
    backend: Backend,
    adapter: Option<&str>,
) -> Result<Box<dyn Engine>, GpuError> {
    match backend {
        Backend::Cpu => Ok(Box::new(CpuEngine::new(model, particles))),
        Backend::Gpu => Ok(Box::new(GpuEngine::new(
            GpuContext::open(adapter)?,
            model,
            &particles,
        ))),
        Backend::Auto => match GpuContext::open(adapter) {
            // a software rasteriser (lavapipe) is slower than the CPU backend on the same cores
            Ok(ctx) if ctx.info.device_type == wgpu::DeviceType::Cpu && adapter.is_none() => {
                eprintln!(
                    "note: running on the CPU backend; the only adapter is the software one ({}), \
                     which is slower (--backend gpu uses it anyway)",
                    ctx.info.name
                );
                Ok(Box::new(CpuEngine::new(model, particles)))
            }
            Ok(ctx) => Ok(Box::new(GpuEngine::new(ctx, model, &particles))),
            Err(e) => {
                eprintln!("note: running on the CPU backend ({e})");
                Ok(Box::new(CpuEngine::new(model, particles)))
            }
        },
    }
}
