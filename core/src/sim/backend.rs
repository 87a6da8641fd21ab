//! Choosing where the passes run.

use crate::common::layout::Particle;
use crate::common::model::Model;
use crate::gpu::engine::GpuEngine;
use crate::gpu::fused::WORKGROUPS;
use crate::gpu::{GpuContext, GpuError};

/// `--backend`: a GPU adapter when there is one (auto), a GPU or fail (gpu), the CPU (cpu).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Backend {
    /// A GPU adapter when there is one, else the CPU (with a notice).
    #[default]
    Auto,
    /// A GPU adapter, or an error saying what to install.
    Gpu,
    /// The CPU reference path.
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

/// `--gpu-step`: which GPU executor advances the beds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GpuStepArg {
    /// The fused step where a bed fits it (at most 16384 particles a bed and the storage
    /// buffers it binds within the adapter's limit), else the passes.
    #[default]
    Auto,
    /// One workgroup a bed, many steps a dispatch; an error where a bed does not fit.
    Fused,
    /// A dispatch a pass, several a step (any bed size).
    Passes,
}

/// The GPU executor and the fused step's workgroup: `--gpu-step` and `--gpu-workgroup`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GpuChoice {
    pub step: GpuStepArg,
    /// Invocations of a fused workgroup (None: [`crate::gpu::fused::FUSED_WG`]).
    pub workgroup: Option<u32>,
}

impl From<GpuStepArg> for GpuChoice {
    fn from(step: GpuStepArg) -> GpuChoice {
        GpuChoice {
            step,
            workgroup: None,
        }
    }
}

/// `--gpu-workgroup N`: one of [`crate::gpu::fused::WORKGROUPS`].
pub fn parse_workgroup(s: &str) -> Result<u32, String> {
    let allowed = WORKGROUPS;
    s.trim()
        .parse::<u32>()
        .ok()
        .filter(|w| allowed.contains(w))
        .ok_or_else(|| {
            let list: Vec<String> = allowed.iter().map(u32::to_string).collect();
            format!(
                "--gpu-workgroup {s:?}: use one of {} (invocations of a fused workgroup)",
                list.join(", ")
            )
        })
}

/// Puts `engine` on the executor `choice` asks for: auto takes the fused step where the bed
/// fits it and the passes otherwise; fused fails with the reason where the bed does not fit.
/// Returns the choice in words ("fused step", or "passes step" and why not fused).
pub fn choose_step(engine: &mut GpuEngine, choice: GpuChoice) -> Result<String, GpuError> {
    use crate::gpu::fused::{GpuStep, StepOptions};
    let opts = StepOptions::with_workgroup(choice.workgroup);
    let wg = opts.workgroup;
    match choice.step {
        GpuStepArg::Passes => {
            engine
                .set_step_with(GpuStep::Passes, opts)
                .map_err(|e| GpuError::Executor(format!("--gpu-step passes: {e}")))?;
            Ok("passes step".into())
        }
        GpuStepArg::Fused => {
            engine.set_step_with(GpuStep::Fused, opts).map_err(|e| {
                GpuError::Executor(format!(
                    "--gpu-step fused: {e} (--gpu-step passes or auto takes the passes)"
                ))
            })?;
            Ok(format!("fused step, workgroups of {wg}"))
        }
        GpuStepArg::Auto => match engine.set_step_with(GpuStep::Fused, opts) {
            Ok(()) => Ok(format!("fused step, workgroups of {wg}")),
            Err(why) => {
                engine
                    .set_step_with(GpuStep::Passes, opts)
                    .map_err(|e| GpuError::Executor(format!("{why}; and the passes: {e}")))?;
                Ok(format!("passes step ({why})"))
            }
        },
    }
}

/// A GPU engine for `particles` on `ctx` with the executor `gpu` asks for, and that choice in
/// words ([`choose_step`]); awaited, for a browser. An error the device raises while it takes
/// the bed (its buffers, their bindings) comes back as [`GpuError::Memory`], not as wgpu's
/// panic.
pub async fn gpu_engine(
    ctx: GpuContext,
    model: &Model,
    particles: &[Particle],
    gpu: GpuChoice,
) -> Result<(GpuEngine, String), GpuError> {
    let name = ctx.info.name.clone();
    let device = ctx.device.clone();
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let memory = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let mut engine = GpuEngine::new(ctx, model, particles);
    let how = choose_step(&mut engine, gpu);
    let raised = [memory.pop().await, validation.pop().await];
    if let Some(e) = raised.into_iter().flatten().next() {
        return Err(GpuError::Memory(format!(
            "{name} could not take the bed of {} particles: {e}",
            particles.len()
        )));
    }
    Ok((engine, how?))
}
