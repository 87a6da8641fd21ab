//! Frames drawn by a wgpu render pass off-screen: the same shapes as the CPU rasteriser
//! ([`crate::io::render::Scene::frame`]), as instanced capsules and rectangles
//! (`draw.wgsl` beside it); the label is added on the CPU.

use crate::gpu::submit_and_map;
use crate::gpu::GpuContext;
use crate::io::output::Snapshot;
use crate::io::render::ARROW;
use crate::io::render::{Canvas, GasFrame, GasShape, Rgb, Scene, BLACK, TRACER};
use wgpu::util::DeviceExt;

/// One capsule: segment a–b in pixels, radii [outer, inner], colour.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Shape {
    ab: [f32; 4],
    radii: [f32; 4],
    colour: [f32; 4],
}

fn shape(a: (f64, f64), b: (f64, f64), r_out: f64, r_in: f64, c: Rgb) -> Shape {
    Shape {
        ab: [a.0 as f32, a.1 as f32, b.0 as f32, b.1 as f32],
        radii: [r_out as f32, r_in as f32, 0.0, 0.0],
        colour: [
            c[0] as f32 / 255.0,
            c[1] as f32 / 255.0,
            c[2] as f32 / 255.0,
            1.0,
        ],
    }
}

/// The shapes of a frame in drawing order: gas overlay and arrows, walls, particles, the
/// tracer's trail, the tracer.
fn shapes(sc: &Scene, snap: &Snapshot, trail: &[[f64; 2]], gas: Option<&GasFrame>) -> Vec<Shape> {
    let base = snap.base_z;
    let mut out = Vec::new();
    if let Some(gf) = gas {
        for cell in sc.gas_cells(gf, base) {
            match cell {
                GasShape::Rect {
                    x0,
                    y0,
                    x1,
                    y1,
                    colour,
                } => {
                    let mut s = shape((x0, y0), (x1, y1), 0.0, 0.0, colour);
                    s.radii[2] = 1.0;
                    out.push(s);
                }
                GasShape::Arrow { x0, y0, x1, y1 } => {
                    out.push(shape((x0, y0), (x1, y1), 0.5, 0.0, ARROW))
                }
            }
        }
    }
    for w in &sc.walls {
        out.push(shape(
            sc.to_px(w.a[0] as f64, w.a[1] as f64 + base),
            sc.to_px(w.b[0] as f64, w.b[1] as f64 + base),
            1.0,
            0.0,
            BLACK,
        ));
    }
    for (k, q) in snap.particles.iter().enumerate() {
        if k == 0 && sc.tracer {
            continue;
        }
        let c = q.centre();
        let p = sc.to_px(c[0], c[1]);
        let col = sc
            .colours
            .get(q.species as usize)
            .copied()
            .unwrap_or([128, 128, 128]);
        out.push(shape(p, p, q.radius as f64 * sc.scale, 0.0, col));
    }
    if sc.tracer {
        for w2 in trail.windows(2) {
            out.push(shape(
                sc.to_px(w2[0][0], w2[0][1] + base),
                sc.to_px(w2[1][0], w2[1][1] + base),
                0.75,
                0.0,
                TRACER,
            ));
        }
        if let Some(q) = snap.particles.first() {
            let c = q.centre();
            let p = sc.to_px(c[0], c[1]);
            let r = q.radius as f64 * sc.scale;
            out.push(shape(p, p, r, 0.0, TRACER));
            out.push(shape(p, p, r + 2.25, r + 0.75, BLACK));
        }
    }
    out
}

/// Draws one frame on the GPU and reads it back.
pub fn frame(
    ctx: &GpuContext,
    sc: &Scene,
    snap: &Snapshot,
    trail: &[[f64; 2]],
    gas: Option<&GasFrame>,
) -> Canvas {
    let (w, h) = sc.size();
    let device = &ctx.device;
    let (texture, view) = target(device, w, h);
    let pipeline = pipeline(device);
    let size = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("vibrobed.frame_size"),
        contents: bytemuck::cast_slice(&[w as f32, h as f32, 0.0, 0.0]),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("vibrobed.draw"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: size.as_entire_binding(),
        }],
    });
    let list = shapes(sc, snap, trail, gas);
    let instances = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("vibrobed.shapes"),
        contents: bytemuck::cast_slice(if list.is_empty() {
            &[Shape {
                ab: [0.0; 4],
                radii: [0.0; 4],
                colour: [0.0; 4],
            }][..]
        } else {
            &list[..]
        }),
        usage: wgpu::BufferUsages::VERTEX,
    });
    let row = (4 * w).div_ceil(256) * 256;
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("vibrobed.frame_readback"),
        size: (row * h) as u64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc = device.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("vibrobed.frame"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::WHITE),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.set_vertex_buffer(0, instances.slice(..));
        pass.draw(0..6, 0..list.len() as u32);
    }
    copy_out(&mut enc, &texture, &readback, row, (w, h));
    let data = submit_and_map(ctx, enc, &readback, "frame");
    let mut c = Canvas::new(w, h, [255; 3]);
    for y in 0..h {
        for x in 0..w {
            let k = (y * row + 4 * x) as usize;
            c.px[(y * w + x) as usize] = [data[k], data[k + 1], data[k + 2]];
        }
    }
    sc.label(&mut c, snap, gas);
    c
}

/// The render pipeline of draw.wgsl: one instance a shape, into an RGBA8 target.
fn pipeline(device: &wgpu::Device) -> wgpu::RenderPipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("draw"),
        source: wgpu::ShaderSource::Wgsl(include_str!("draw.wgsl").into()),
    });
    let attributes = wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4, 2 => Float32x4];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("vibrobed.draw"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<Shape>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &attributes,
            })],
        },
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: wgpu::TextureFormat::Rgba8Unorm,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// The frame's texture, w × h, and its view.
fn target(device: &wgpu::Device, w: u32, h: u32) -> (wgpu::Texture, wgpu::TextureView) {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("vibrobed.frame"),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    (texture, view)
}

/// Copies the texture into `readback`, rows of `row` bytes.
fn copy_out(
    enc: &mut wgpu::CommandEncoder,
    texture: &wgpu::Texture,
    readback: &wgpu::Buffer,
    row: u32,
    (w, h): (u32, u32),
) {
    enc.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: readback,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(row),
                rows_per_image: Some(h),
            },
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
}
