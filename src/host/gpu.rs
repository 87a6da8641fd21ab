//! The GPU as this host opens it: the backends and the adapter the environment names, the
//! device opened by blocking on the core's awaited opener, the host's clock and the test knob
//! lent to the context, and the Vulkan loader's runtime folder.

use super::cpu::seconds;
use crate::gpu::fused::CUT_VARIABLE;
use crate::gpu::{default_backends, instance, GpuContext, GpuError};

/// Gives the Vulkan loader and Mesa's drivers a runtime folder when the environment has none
/// (a headless machine, a container): without one they print `error: XDG_RUNTIME_DIR is
/// invalid or not set in the environment.` on a run that succeeds. The folder is made private
/// (0700) in the temporary folder. Call it before any thread starts (it sets the environment).
pub fn give_loader_a_runtime_dir() {
    let valid = std::env::var_os("XDG_RUNTIME_DIR")
        .map(std::path::PathBuf::from)
        .is_some_and(|d| d.is_absolute() && d.is_dir());
    if valid {
        return;
    }
    let user = std::env::var("USER").unwrap_or_else(|_| "user".into());
    let dir = std::env::temp_dir().join(format!("vibrobed-runtime-{user}"));
    if std::fs::create_dir_all(&dir).is_ok() {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    }
}

/// The backends to search: `WGPU_BACKEND` when set, else Vulkan.
pub fn backends() -> wgpu::Backends {
    wgpu::Backends::from_env().unwrap_or(default_backends())
}

/// Every adapter wgpu sees on the searched backends.
pub fn adapters() -> Vec<wgpu::AdapterInfo> {
    pollster::block_on(instance(backends()).enumerate_adapters(backends()))
        .iter()
        .map(|a| a.get_info())
        .collect()
}

/// Opens an adapter: the first whose name contains `name` (case-insensitive), else
/// `WGPU_ADAPTER_NAME`'s, else the default one. The device gets the adapter's own limits
/// (the contact pass binds more storage buffers than the portable default of 8).
pub fn open(name: Option<&str>) -> Result<GpuContext, GpuError> {
    open_with(name, |limits| limits)
}

/// [`open`] with the device's limits as `adjust` makes them of the adapter's (lower ones,
/// e.g. to see a bed refused at a limit whatever the adapter).
pub fn open_with(
    name: Option<&str>,
    adjust: impl FnOnce(wgpu::Limits) -> wgpu::Limits,
) -> Result<GpuContext, GpuError> {
    let wanted = name
        .map(str::to_string)
        .or_else(|| std::env::var("WGPU_ADAPTER_NAME").ok());
    let mut ctx = pollster::block_on(GpuContext::open_async(
        backends(),
        wanted.as_deref(),
        adjust,
    ))?;
    ctx.clock = Some(seconds);
    ctx.fused_cut = cut_from_env();
    Ok(ctx)
}

/// [`CUT_VARIABLE`]'s steps, when it is set to a whole number.
pub fn cut_from_env() -> Option<u32> {
    std::env::var(CUT_VARIABLE).ok()?.trim().parse().ok()
}

/// For tests: a context, or None with a printed reason — unless `VIBROBED_REQUIRE_GPU=1`,
/// under which a missing adapter is a failure.
pub fn test_context() -> Option<GpuContext> {
    match open(None) {
        Ok(c) => Some(c),
        Err(e) => {
            if std::env::var("VIBROBED_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("VIBROBED_REQUIRE_GPU=1 but {e}");
            }
            eprintln!("skipping GPU test: {e}");
            None
        }
    }
}
