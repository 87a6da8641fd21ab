//! Read-backs awaited instead of waited for. A browser cannot block its one thread on the GPU:
//! it maps a buffer and calls back when the copy is on the host. [`PendingRead`] is that map as
//! a future (natively, polling it waits for the device, so a blocking executor such as
//! pollster's completes it); [`GpuEngine::begin_read`] and [`GpuEngine::finish_read`] read a
//! bed's particles, forces, gas grid and the completion and overflow checks of
//! [`crate::cpu::engine::Engine::failure`] in one submission, judged exactly as the blocking read-backs judge them.

use super::*;
use crate::common::gas::{GasCell, GasReading};
use crate::common::reading::Reading;
use crate::gpu::gas::GasControl;
use std::future::Future;
use std::mem::size_of;
use std::pin::Pin;
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll, Waker};

/// `parts` (buffer, first byte, bytes) copied one after another into a new mappable buffer, by
/// the returned encoder (not yet submitted).
pub(crate) fn copy_parts(
    device: &wgpu::Device,
    parts: &[(&wgpu::Buffer, u64, u64)],
    label: &str,
) -> (wgpu::Buffer, wgpu::CommandEncoder) {
    let total: u64 = parts.iter().map(|p| p.2).sum();
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: total.max(4),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc =
        device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) });
    let mut at = 0;
    for &(b, from, size) in parts {
        enc.copy_buffer_to_buffer(b, from, &staging, at, size);
        at += size;
    }
    (staging, enc)
}

/// `bytes` cut into pieces of `sizes`.
pub(crate) fn split(bytes: &[u8], sizes: &[u64]) -> Vec<Vec<u8>> {
    let mut out = Vec::with_capacity(sizes.len());
    let mut at = 0;
    for &size in sizes {
        out.push(bytes[at..at + size as usize].to_vec());
        at += size as usize;
    }
    out
}

#[derive(Default)]
struct Mapping {
    result: Option<Result<(), String>>,
    waker: Option<Waker>,
}

/// A copy of some buffers on its way to the host: awaited, the bytes of each part.
pub struct PendingRead {
    staging: wgpu::Buffer,
    device: wgpu::Device,
    sizes: Vec<u64>,
    mapping: Arc<Mutex<Mapping>>,
}

impl PendingRead {
    /// Copies `parts` (buffer, first byte, bytes) and submits the copy; the map is asked for.
    pub(crate) fn start(ctx: &GpuContext, parts: &[(&wgpu::Buffer, u64, u64)]) -> PendingRead {
        let (staging, enc) = copy_parts(&ctx.device, parts, "vibrobed.pending");
        ctx.queue.submit([enc.finish()]);
        let mapping = Arc::new(Mutex::new(Mapping::default()));
        let m = mapping.clone();
        staging.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            let mut m = m.lock().expect("the map state");
            m.result = Some(r.map_err(|e| e.to_string()));
            if let Some(w) = m.waker.take() {
                w.wake();
            }
        });
        PendingRead {
            staging,
            device: ctx.device.clone(),
            sizes: parts.iter().map(|p| p.2).collect(),
            mapping,
        }
    }
}

impl Future for PendingRead {
    /// The bytes of each part, or why the buffer could not be mapped.
    type Output = Result<Vec<Vec<u8>>, String>;

    fn poll(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Self::Output> {
        let this = self.get_mut();
        loop {
            {
                let mut m = this.mapping.lock().expect("the map state");
                if let Some(r) = m.result.take() {
                    drop(m);
                    r.map_err(|e| format!("the read-back buffer does not map: {e}"))?;
                    let view = this
                        .staging
                        .slice(..)
                        .get_mapped_range()
                        .map_err(|e| format!("the read-back buffer is not readable: {e}"))?;
                    let out = split(&view, &this.sizes);
                    drop(view);
                    this.staging.unmap();
                    // a browser frees a dropped buffer only when its garbage collector runs
                    this.staging.destroy();
                    return Poll::Ready(Ok(out));
                }
                m.waker = Some(cx.waker().clone());
            }
            // a browser runs the callback from its own event loop; natively the device is
            // waited for here, which runs it
            if cfg!(target_arch = "wasm32") {
                return Poll::Pending;
            }
            if let Err(e) = this.device.poll(wgpu::PollType::wait_indefinitely()) {
                return Poll::Ready(Err(format!("the device does not answer: {e}")));
            }
        }
    }
}

impl GpuEngine {
    /// Starts reading back the bed's particles, forces and gas cells, and the checks of
    /// [`crate::cpu::engine::Engine::failure`], in one submission of everything the device has been given so far.
    pub fn begin_read(&self) -> PendingRead {
        let mut parts = self.checks_parts();
        let (n, p, f) = (self.n as u64, size_of::<Particle>(), size_of::<Force>());
        parts.push((&self.particles, 0, n * p as u64));
        parts.push((&self.forces, 0, n * f as u64));
        if let Some(g) = &self.gas {
            parts.push((
                g.buffer("cells"),
                0,
                (g.g.n_cells() * size_of::<GasCell>()) as u64,
            ));
        }
        PendingRead::start(&self.ctx, &parts)
    }

    /// What [`GpuEngine::begin_read`] read: the bed, or the error [`crate::cpu::engine::Engine::failure`] gives
    /// for the same bytes (a dispatch that stopped short, an overflow). The completion counts
    /// go on from here, as after `failure`.
    pub fn finish_read(&mut self, read: Vec<Vec<u8>>) -> Result<Reading, SimError> {
        let n = ChecksRead::parts(self);
        let checks = ChecksRead::parse(self, &read[..n]);
        let (control, incomplete) = self.judge_checks(&checks);
        if let Some(e) = failure_of(control, incomplete) {
            return Err(e);
        }
        // the bed's parts, as begin_read laid them out after the checks
        let mut bed = read[n..].iter();
        let mut next = || bed.next().expect("a part of the bed's read-back");
        let particles = bytemuck::pod_collect_to_vec(next());
        let forces = bytemuck::pod_collect_to_vec(next());
        // the residual of the last solve: the first bed's control record
        let gas = match (&self.gas, &checks.gas) {
            (Some(_), Some(control)) => Some(GasReading {
                cells: bytemuck::pod_collect_to_vec(next()),
                residual: control[0].residual,
            }),
            _ => None,
        };
        Ok(Reading {
            particles,
            forces: Some(forces),
            gas,
        })
    }
}

/// The checks' read-back by name: the parts of [`GpuEngine::checks_parts`] decoded.
pub(crate) struct ChecksRead {
    pub control: Control,
    /// Each bed's invocation-steps finished whole (with the fused step).
    pub done: Option<Vec<u32>>,
    /// Each bed's gas control record: its solves finished whole and the last residual (with
    /// air).
    pub gas: Option<Vec<GasControl>>,
}

impl ChecksRead {
    /// Decodes the first parts of `read` as [`GpuEngine::checks_parts`] laid them out; the
    /// count of parts it took is [`ChecksRead::parts`].
    pub(crate) fn parse(e: &GpuEngine, read: &[Vec<u8>]) -> ChecksRead {
        let mut parts = read.iter();
        let mut next = || parts.next().expect("a part of the checks' read-back");
        let control: Control = bytemuck::pod_read_unaligned(&next()[..]);
        let done = e
            .fused
            .as_ref()
            .map(|_| bytemuck::pod_collect_to_vec(next()));
        let gas = e.gas.as_ref().map(|_| bytemuck::pod_collect_to_vec(next()));
        ChecksRead { control, done, gas }
    }

    /// How many parts of a read-back the checks take (the bed's follow).
    pub(crate) fn parts(e: &GpuEngine) -> usize {
        1 + e.fused.is_some() as usize + e.gas.is_some() as usize
    }
}
