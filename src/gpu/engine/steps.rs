//! Recording the steps: the plan's passes with their pipelines and bind groups.

use super::*;

impl GpuEngine {
    pub(crate) fn record(&self, pass: &mut wgpu::ComputePass, which: Pass, parity: usize) {
        if which == Pass::Scan {
            let mut run = |pipe: &wgpu::ComputePipeline, bg: &wgpu::BindGroup, g: u32| {
                pass.set_pipeline(pipe);
                pass.set_bind_group(0, bg, &[]);
                pass.dispatch_workgroups(g, 1, 1);
            };
            for (k, level) in self.scan.iter().enumerate() {
                let pipe = if k == 0 {
                    &self.scan_pipes.counts
                } else {
                    &self.scan_pipes.in_place
                };
                run(pipe, &level.up, level.groups);
            }
            for level in self.scan.iter().rev().skip(1) {
                run(&self.scan_pipes.add, &level.add, level.add_groups);
            }
        } else if let Some((_, k)) = self.kernels.iter().find(|(p, _)| *p == which) {
            k.record(pass, parity);
        } else if let Some(g) = &self.gas {
            g.record(pass, which);
        }
    }

    /// Records and submits one step per `replicas` frames (at most [`BATCH`] steps); no
    /// read-back.
    pub(crate) fn submit_steps(&mut self, frames: &[Frame]) {
        assert!(
            frames.len() <= BATCH * self.replicas && frames.len().is_multiple_of(self.replicas)
        );
        self.write(&self.frames, frames);
        // the begin-step pass advances this to 0 on the batch's first step
        self.ctx
            .queue
            .write_buffer(&self.control, 0, bytemuck::bytes_of(&u32::MAX));
        // the device counts steps from the host's u64 count modulo gas.every (all the gas
        // passes ask of it), so the two agree past 2^32 steps
        self.ctx.queue.write_buffer(
            &self.control,
            std::mem::offset_of!(Control, total) as u64,
            bytemuck::bytes_of(&self.device_total(self.total)),
        );
        let mut enc = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("vibrobed.steps"),
            });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("vibrobed.steps"),
                timestamp_writes: None,
            });
            let mut parity = self.parity;
            for _ in frames.chunks(self.replicas) {
                self.begin.record(&mut pass, 0);
                // the plan's passes: the rebuild is decided on the device (the begin-step
                // pass), so the list build is recorded and skips there; the gas update is due
                // on steps the host knows (the passes check it themselves too)
                let step = crate::passes::Step {
                    rebuild: true,
                    gas: self.gas.is_some(),
                    gas_update: self
                        .gas
                        .as_ref()
                        .is_some_and(|g| crate::passes::gas_update_due(self.total, g.g.every)),
                };
                self.total += 1;
                for p in crate::passes::plan(step) {
                    self.record(&mut pass, p, parity);
                }
                parity = 1 - parity;
            }
            self.parity = parity;
        }
        self.ctx.queue.submit([enc.finish()]);
    }

    /// Runs the given passes once on the uploaded state (no begin-step pass: the frame and the
    /// rebuild decision are the ones `upload_begun` wrote).
    pub fn run_passes(&mut self, passes: &[Pass]) {
        let mut enc = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("vibrobed.passes"),
            });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("vibrobed.passes"),
                timestamp_writes: None,
            });
            for &p in passes {
                self.record(&mut pass, p, self.parity);
                if p == Pass::Contacts {
                    self.parity = 1 - self.parity;
                }
            }
        }
        self.ctx.queue.submit([enc.finish()]);
    }
}
