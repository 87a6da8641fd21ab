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

    /// Chooses the executor that advances the beds. The fused kernel is built on first use;
    /// the error says why a bed does not fit it (then the passes executor stays).
    pub fn set_step(&mut self, kind: GpuStep) -> Result<(), String> {
        if kind == GpuStep::Fused && self.fused.is_none() {
            use crate::gpu::{bindings, fused};
            let device = &self.ctx.device;
            let per_bed = self.n / self.replicas;
            let src = fused::source(self.gas.is_some());
            let binds = bindings::bindings_in("fused", &src, "main");
            fused::fits(
                per_bed,
                fused::storage_buffers(&src, &binds),
                device.limits().max_storage_buffers_per_shader_stage,
            )?;
            let pipe = bindings::pipeline_of(device, "fused", &src, "main");
            let control = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("vibrobed.fused_control"),
                size: std::mem::size_of::<fused::FusedControl>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let named = self.named().with(&[
                ("fused", &control),
                ("slots_a", &self.slots[0]),
                ("slots_b", &self.slots[1]),
            ]);
            let group = bindings::bind_group_of(device, &pipe, "fused", &binds, "main", &named);
            let steps = (fused::FUSED_PARTICLE_STEPS / per_bed.max(1)).clamp(1, BATCH);
            self.fused = Some(fused::FusedKernel {
                pipe,
                group,
                control,
                steps,
                timed: false,
            });
        }
        self.step_kind = kind;
        Ok(())
    }

    /// The executor that advances the beds.
    pub fn step_kind(&self) -> GpuStep {
        self.step_kind
    }

    /// Dispatches (and command submissions) per step of the executor in use, on average over
    /// a batch of `steps` steps with or without gas.
    pub fn dispatches_per_step(&self, steps: usize) -> f64 {
        match (&self.fused, self.step_kind) {
            (Some(f), GpuStep::Fused) => steps.div_ceil(f.steps) as f64 / steps as f64,
            _ => {
                let gas = self.gas.as_ref();
                let per = |pass: Pass| match pass {
                    Pass::Scan => (2 * self.scan.len() - 1) as f64,
                    _ => 1.0,
                };
                let mut total = 0.0;
                for k in 0..steps as u64 {
                    let step = crate::passes::Step {
                        rebuild: true,
                        gas: gas.is_some(),
                        gas_update: gas.is_some_and(|g| {
                            crate::passes::gas_update_due(self.total + k, g.g.every)
                        }),
                    };
                    total += 1.0 + crate::passes::plan(step).map(per).sum::<f64>();
                }
                total / steps.max(1) as f64
            }
        }
    }

    /// The fused executor's batch: each dispatch advances every bed (a workgroup each) by
    /// as many steps as [`crate::gpu::fused::FusedKernel::steps`] allows.
    fn submit_fused(&mut self, frames: &[Frame]) {
        let k = self
            .fused
            .as_ref()
            .expect("the fused kernel is built")
            .steps;
        for chunk in frames.chunks(k * self.replicas) {
            let steps = chunk.len() / self.replicas;
            self.write(&self.frames, chunk);
            let control = crate::gpu::fused::FusedControl {
                steps: steps as u32,
                parity: self.parity as u32,
                total: self.device_total(self.total),
                _pad: 0,
            };
            let f = self.fused.as_ref().unwrap();
            self.ctx
                .queue
                .write_buffer(&f.control, 0, bytemuck::bytes_of(&control));
            let mut enc = self
                .ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("vibrobed.fused"),
                });
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("vibrobed.fused"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&f.pipe);
                pass.set_bind_group(0, &f.group, &[]);
                pass.dispatch_workgroups(self.replicas as u32, 1, 1);
            }
            // the first dispatch is timed (the device is waited for once): the later ones take
            // as many steps as fit the wall-time budget (the results do not depend on it)
            let time_it = !f.timed && steps >= crate::gpu::fused::FUSED_MIN_STEPS;
            let t0 = std::time::Instant::now();
            self.ctx.queue.submit([enc.finish()]);
            if time_it {
                use crate::gpu::fused::{FUSED_BUDGET_S, FUSED_MIN_STEPS};
                self.ctx
                    .device
                    .poll(wgpu::PollType::wait_indefinitely())
                    .expect("the device answers");
                let per_step = t0.elapsed().as_secs_f64() / steps as f64;
                let f = self.fused.as_mut().unwrap();
                f.timed = true;
                f.steps = ((FUSED_BUDGET_S / per_step) as usize).clamp(FUSED_MIN_STEPS, f.steps);
            }
            self.total += steps as u64;
            self.parity ^= steps % 2;
        }
    }

    /// Records and submits one step per `replicas` frames (at most [`BATCH`] steps); no
    /// read-back.
    pub(crate) fn submit_steps(&mut self, frames: &[Frame]) {
        assert!(
            frames.len() <= BATCH * self.replicas && frames.len().is_multiple_of(self.replicas)
        );
        if self.step_kind == GpuStep::Fused {
            return self.submit_fused(frames);
        }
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
                if let Some(b) = &self.begin {
                    b.record(&mut pass, 0);
                }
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
