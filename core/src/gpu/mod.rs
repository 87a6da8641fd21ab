//! The GPU backend: the same pass list as the CPU reference, as WGSL compute shaders run
//! through wgpu, headless. Vulkan is preferred; the native host lets `WGPU_BACKEND` choose
//! others and `--adapter NAME` or `WGPU_ADAPTER_NAME` pick an adapter by (part of) its name
//! (`vibrobed::host::gpu`).

pub mod bindings;
pub mod budget;
pub mod engine;
pub mod fused;
pub mod gas;
pub mod shaders;

use std::fmt;

/// Storage buffers the contact pass binds (the portable default limit is 8).
pub const STORAGE_BUFFERS_NEEDED: u32 = 9;

/// What the user should install when there is no adapter.
pub const INSTALL_HINT: &str =
    "install a Vulkan driver: on Debian/Ubuntu `apt-get install mesa-vulkan-drivers` \
     gives the lavapipe software adapter; on a machine with a GPU, its vendor's Vulkan driver";

#[derive(Debug, Clone)]
pub enum GpuError {
    /// No adapter at all.
    NoAdapter { backends: String },
    /// Adapters exist but none matches the requested name.
    NoSuchAdapter {
        wanted: String,
        available: Vec<String>,
    },
    /// The adapter would not give a device.
    Device(String),
    /// The bed does not fit the GPU executor asked for (the reason).
    Executor(String),
    /// The device could not hold the bed: a limit it exceeds, or an error creating its
    /// buffers (the reason).
    Memory(String),
}

impl fmt::Display for GpuError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GpuError::NoAdapter { backends } => {
                write!(
                    f,
                    "no GPU adapter found (backends searched: {backends}); {INSTALL_HINT}"
                )
            }
            GpuError::NoSuchAdapter { wanted, available } => write!(
                f,
                "no GPU adapter named like {wanted:?}; available: {}",
                if available.is_empty() {
                    "none".to_string()
                } else {
                    available.join("; ")
                }
            ),
            GpuError::Device(e) => write!(f, "the GPU adapter gave no device: {e}"),
            GpuError::Executor(e) => write!(f, "{e}"),
            GpuError::Memory(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for GpuError {}

/// The backends to search when the host names none: Vulkan; in a browser, its WebGPU.
pub fn default_backends() -> wgpu::Backends {
    if cfg!(target_arch = "wasm32") {
        return wgpu::Backends::BROWSER_WEBGPU;
    }
    wgpu::Backends::VULKAN
}

/// An instance on `backends`.
pub fn instance(backends: wgpu::Backends) -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    })
}

/// One line describing an adapter.
pub fn describe(info: &wgpu::AdapterInfo) -> String {
    format!(
        "{} ({:?}, {:?}, driver {} {})",
        info.name, info.backend, info.device_type, info.driver, info.driver_info
    )
}

/// A device and its queue, and what the host lends beside them.
#[derive(Clone)]
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// The host's clock, seconds since a moment of its choosing: the fused step times its
    /// first dispatch on it to size the later ones (the results do not depend on it). None
    /// where the host has none it can wait on (a browser): the page chooses the steps a frame.
    pub clock: Option<fn() -> f64>,
    /// A test knob ([`fused::StepOptions::cut`]) for every fused step on this device, which the
    /// host read from its environment ([`fused::CUT_VARIABLE`]); None but in tests.
    pub fused_cut: Option<u32>,
}

impl GpuContext {
    /// Opens an adapter on `backends`, awaited (a browser cannot block; the native host blocks
    /// on it: `vibrobed::host::gpu::open`): the first whose name contains `wanted`
    /// (case-insensitive), else the default one. The device gets the adapter's limits as
    /// `adjust` makes them (the contact pass binds more storage buffers than the portable
    /// default of 8; a test lowers some to see a bed refused at a limit). The context has no
    /// clock and no knob; its host adds its own.
    pub async fn open_async(
        backends: wgpu::Backends,
        wanted: Option<&str>,
        adjust: impl FnOnce(wgpu::Limits) -> wgpu::Limits,
    ) -> Result<GpuContext, GpuError> {
        let instance = instance(backends);
        let adapter = match wanted {
            Some(w) => {
                let all = instance.enumerate_adapters(backends).await;
                let lw = w.to_lowercase();
                let names: Vec<String> = all.iter().map(|a| describe(&a.get_info())).collect();
                match all
                    .into_iter()
                    .find(|a| a.get_info().name.to_lowercase().contains(&lw))
                {
                    Some(a) => a,
                    None if names.is_empty() => {
                        return Err(GpuError::NoAdapter {
                            backends: format!("{backends:?}"),
                        })
                    }
                    None => {
                        return Err(GpuError::NoSuchAdapter {
                            wanted: w.to_string(),
                            available: names,
                        })
                    }
                }
            }
            None => instance
                .request_adapter(&wgpu::RequestAdapterOptions {
                    power_preference: wgpu::PowerPreference::HighPerformance,
                    ..Default::default()
                })
                .await
                .map_err(|_| GpuError::NoAdapter {
                    backends: format!("{backends:?}"),
                })?,
        };
        let info = adapter.get_info();
        let limits = adapter.limits();
        if limits.max_storage_buffers_per_shader_stage < STORAGE_BUFFERS_NEEDED {
            return Err(GpuError::Device(format!(
                "{} allows {} storage buffers per shader stage; the contact pass binds {STORAGE_BUFFERS_NEEDED}",
                info.name, limits.max_storage_buffers_per_shader_stage
            )));
        }
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("vibrobed.device"),
                required_limits: adjust(adapter.limits()),
                ..Default::default()
            })
            .await
            .map_err(|e| GpuError::Device(e.to_string()))?;
        Ok(GpuContext {
            device,
            queue,
            info,
            clock: None,
            fused_cut: None,
        })
    }
}

/// Submits `enc`, waits for the device and maps `staging` (MAP_READ) for reading: the copy
/// `enc` ends with is then on the host. `what` names the data in the messages.
///
/// Only where a thread may block: the browser's build has no such function (and so no
/// blocking read-back of the engine's), it awaits [`engine::GpuEngine::begin_read`].
#[cfg(not(target_arch = "wasm32"))]
pub fn submit_and_map(
    ctx: &GpuContext,
    enc: wgpu::CommandEncoder,
    staging: &wgpu::Buffer,
    what: &str,
) -> Vec<u8> {
    ctx.queue.submit([enc.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    staging.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("the device answers");
    rx.recv()
        .expect("the map callback ran")
        .unwrap_or_else(|e| panic!("the {what} maps: {e}"));
    let view = staging
        .slice(..)
        .get_mapped_range()
        .unwrap_or_else(|e| panic!("the {what} is readable: {e}"));
    let out = view.to_vec();
    drop(view);
    staging.unmap();
    out
}
