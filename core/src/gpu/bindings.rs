//! Bind groups from the shaders' own declarations. Each pass's binding table — which buffer
//! at which binding — is declared once, in its shader's header
//! (`@group(0) @binding(k) var<…> name: …`); the engine binds, to every variable an entry
//! point uses, its buffer of that name ([`Named`]). No Rust code restates a binding order.

use super::shaders::source;

/// The device buffers by the name the shaders give them.
#[derive(Clone, Default)]
pub struct Named<'a>(Vec<(&'static str, &'a wgpu::Buffer)>);

impl<'a> Named<'a> {
    pub fn new(buffers: &[(&'static str, &'a wgpu::Buffer)]) -> Named<'a> {
        Named(buffers.to_vec())
    }

    /// These buffers, with `more` added (or standing in for those of the same name).
    pub fn with<'b>(&self, more: &[(&'static str, &'b wgpu::Buffer)]) -> Named<'b>
    where
        'a: 'b,
    {
        let mut all = more.to_vec();
        all.extend(
            self.0
                .iter()
                .filter(|(n, _)| more.iter().all(|(m, _)| m != n))
                .map(|&(n, b)| (n, b as &'b wgpu::Buffer)),
        );
        Named(all)
    }

    fn get(&self, name: &str) -> Option<&'a wgpu::Buffer> {
        self.0.iter().find(|(n, _)| *n == name).map(|(_, b)| *b)
    }
}

/// The variables entry point `entry` of shader `shader` binds, as (binding, name) in binding
/// order: those of group 0 the entry point (or a function it calls) uses — what the
/// pipeline's derived layout holds.
pub fn bindings(shader: &str, entry: &str) -> Vec<(u32, String)> {
    bindings_in(shader, &source(shader), entry)
}

/// [`bindings`] of the WGSL source `src` (named `shader` in messages).
pub fn bindings_in(shader: &str, src: &str, entry: &str) -> Vec<(u32, String)> {
    let module = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("{shader}.wgsl: {}", e.emit_to_string(src)));
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{shader}.wgsl: {}", e.emit_to_string(src)));
    let ep = module
        .entry_points
        .iter()
        .position(|e| e.name == entry)
        .unwrap_or_else(|| panic!("{shader}.wgsl has no entry point {entry}"));
    let uses = info.get_entry_point(ep);
    let mut out: Vec<(u32, String)> = module
        .global_variables
        .iter()
        .filter_map(|(h, v)| {
            let b = v.binding.as_ref()?;
            (b.group == 0 && !uses[h].is_empty())
                .then(|| (b.binding, v.name.clone().unwrap_or_default()))
        })
        .collect();
    out.sort();
    out
}

/// A compute pipeline of `shader`'s `entry` with the layout derived from the shader.
pub fn pipeline(device: &wgpu::Device, shader: &str, entry: &str) -> wgpu::ComputePipeline {
    pipeline_of(device, shader, &source(shader), entry)
}

/// [`pipeline`] of the WGSL source `src` (named `shader` in labels).
pub fn pipeline_of(
    device: &wgpu::Device,
    shader: &str,
    src: &str,
    entry: &str,
) -> wgpu::ComputePipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(shader),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(&format!("vibrobed.{shader}.{entry}")),
        layout: None,
        module: &module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    })
}

/// The bind group of `pipe` (made of `shader`'s `entry`, whose bindings are `binds`:
/// [`bindings`], [`bindings_in`]): to each variable, the buffer of its name.
pub fn bind_group_of(
    device: &wgpu::Device,
    pipe: &wgpu::ComputePipeline,
    shader: &str,
    binds: &[(u32, String)],
    entry: &str,
    buffers: &Named,
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = binds
        .iter()
        .map(|(binding, name)| wgpu::BindGroupEntry {
            binding: *binding,
            resource: buffers
                .get(name)
                .unwrap_or_else(|| panic!("{shader}.wgsl binds `{name}`, which the engine lacks"))
                .as_entire_binding(),
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(&format!("vibrobed.{shader}.{entry}")),
        layout: &pipe.get_bind_group_layout(0),
        entries: &entries,
    })
}

/// What one invocation of a pass covers: with the bed's size, how many workgroups it takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Over {
    /// A particle (of all replicas).
    Particles,
    /// A cell of the list-build grid (of all replicas).
    Cells,
    /// A cell of the gas grid (of all replicas).
    GasCells,
    /// A face of the gas grid (of all replicas).
    GasFaces,
    /// A whole replica (one workgroup each).
    Replicas,
}

/// A recorded kernel: its pipeline, bind groups (two where it alternates the history slots,
/// chosen by the step's parity) and workgroups.
pub struct Recorded {
    pub pipe: wgpu::ComputePipeline,
    pub groups: Vec<wgpu::BindGroup>,
    pub workgroups: u32,
}

impl Recorded {
    /// Builds a kernel's pipeline and, per entry of `alternates`, a bind group.
    pub fn new(
        device: &wgpu::Device,
        shader: &str,
        alternates: &[Named],
        workgroups: u32,
    ) -> Recorded {
        let pipe = pipeline(device, shader, "main");
        let binds = bindings(shader, "main");
        let groups = alternates
            .iter()
            .map(|b| bind_group_of(device, &pipe, shader, &binds, "main", b))
            .collect();
        Recorded {
            pipe,
            groups,
            workgroups,
        }
    }

    pub fn record(&self, pass: &mut wgpu::ComputePass, parity: usize) {
        pass.set_pipeline(&self.pipe);
        pass.set_bind_group(0, &self.groups[parity % self.groups.len()], &[]);
        pass.dispatch_workgroups(self.workgroups, 1, 1);
    }
}

/// A storage buffer of `bytes` (at least 256: a binding may not be empty) that can be
/// written and read back.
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
