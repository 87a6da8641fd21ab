//! The GPU backend: the same pass list as the CPU reference, as WGSL compute shaders run
//! through wgpu, headless. Vulkan is preferred; `WGPU_BACKEND` chooses others, and
//! `--adapter NAME` or `WGPU_ADAPTER_NAME` picks an adapter by (part of) its name.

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

/// The backends to search: `WGPU_BACKEND` when set, else Vulkan; in a browser, its WebGPU.
pub fn backends() -> wgpu::Backends {
    if cfg!(target_arch = "wasm32") {
        return wgpu::Backends::BROWSER_WEBGPU;
    }
    wgpu::Backends::from_env().unwrap_or(wgpu::Backends::VULKAN)
}

fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: backends(),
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

/// Every adapter wgpu sees on the searched backends.
#[cfg(feature = "native")]
pub fn adapters() -> Vec<wgpu::AdapterInfo> {
    pollster::block_on(instance().enumerate_adapters(backends()))
        .iter()
        .map(|a| a.get_info())
        .collect()
}

/// A device and its queue.
#[derive(Clone)]
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
}

impl GpuContext {
    /// Opens an adapter: the first whose name contains `name` (case-insensitive), else
    /// `WGPU_ADAPTER_NAME`'s, else the default one. The device gets the adapter's own limits
    /// (the contact pass binds more storage buffers than the portable default of 8).
    #[cfg(feature = "native")]
    pub fn open(name: Option<&str>) -> Result<GpuContext, GpuError> {
        GpuContext::open_with(name, |limits| limits)
    }

    /// [`GpuContext::open`] with the device's limits as `adjust` makes them of the adapter's
    /// (lower ones, e.g. to see a bed refused at a limit whatever the adapter).
    #[cfg(feature = "native")]
    pub fn open_with(
        name: Option<&str>,
        adjust: impl FnOnce(wgpu::Limits) -> wgpu::Limits,
    ) -> Result<GpuContext, GpuError> {
        let wanted = name
            .map(str::to_string)
            .or_else(|| std::env::var("WGPU_ADAPTER_NAME").ok());
        pollster::block_on(GpuContext::open_async(wanted.as_deref(), adjust))
    }

    /// [`GpuContext::open_with`] awaited (a browser cannot block): the adapter named like
    /// `wanted`, else the default one.
    pub async fn open_async(
        wanted: Option<&str>,
        adjust: impl FnOnce(wgpu::Limits) -> wgpu::Limits,
    ) -> Result<GpuContext, GpuError> {
        let instance = instance();
        let adapter = match wanted {
            Some(w) => {
                let all = instance.enumerate_adapters(backends()).await;
                let lw = w.to_lowercase();
                let names: Vec<String> = all.iter().map(|a| describe(&a.get_info())).collect();
                match all
                    .into_iter()
                    .find(|a| a.get_info().name.to_lowercase().contains(&lw))
                {
                    Some(a) => a,
                    None if names.is_empty() => {
                        return Err(GpuError::NoAdapter {
                            backends: format!("{:?}", backends()),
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
                    backends: format!("{:?}", backends()),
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
        })
    }
}

/// Submits `enc`, waits for the device and maps `staging` (MAP_READ) for reading: the copy
/// `enc` ends with is then on the host. `what` names the data in the messages.
pub(crate) fn submit_and_map(
    ctx: &GpuContext,
    enc: wgpu::CommandEncoder,
    staging: &wgpu::Buffer,
    what: &str,
) -> Vec<u8> {
    if cfg!(target_arch = "wasm32") {
        panic!(
            "the {what} was read back by waiting, which a browser cannot do; \
             the web build awaits GpuEngine::begin_read instead"
        );
    }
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

/// For tests: a context, or None with a printed reason — unless `VIBROBED_REQUIRE_GPU=1`,
/// under which a missing adapter is a failure.
#[cfg(feature = "native")]
pub fn test_context() -> Option<GpuContext> {
    match GpuContext::open(None) {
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
