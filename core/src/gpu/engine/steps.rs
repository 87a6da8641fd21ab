//! Recording the steps: the plan's passes with their pipelines and bind groups.

use super::*;
use crate::common::passes::gas_update_due;
use crate::common::passes::plan;
use crate::common::passes::Step;
use crate::gpu::{bindings, budget, fused};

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

    /// Chooses the executor that advances the beds, with the fused kernel as it runs by
    /// default ([`GpuEngine::set_step_with`]).
    pub fn set_step(&mut self, kind: GpuStep) -> Result<(), String> {
        self.set_step_with(kind, StepOptions::default())
    }

    /// Chooses the executor that advances the beds. The fused kernel is built on first use
    /// (again when `opts` differ); the error says why a bed does not fit the executor (then
    /// the one before stays). On a software adapter both executors are held to its loop
    /// budget ([`crate::gpu::budget`]): the fused step's dispatches are cut to it, and a bed
    /// that cannot fit one step (or a gas grid whose first solve cannot fit one dispatch of
    /// the passes) is refused.
    pub fn set_step_with(&mut self, kind: GpuStep, mut opts: StepOptions) -> Result<(), String> {
        opts.cut = opts.cut.or(self.ctx.fused_cut);
        let software = self.ctx.info.device_type == wgpu::DeviceType::Cpu;
        let shape = budget::BedShape::of(&self.params, self.gas.as_ref().map(|g| &g.g));
        let adapter = &self.ctx.info.name;
        if kind == GpuStep::Passes && software && opts.budget {
            if let Some(g) = &shape.gas {
                let trips = budget::solve_trips(g.cells, 10 * g.max_sweeps, 256);
                if trips > budget::allowed() {
                    return Err(format!(
                        "the first gas solve of a grid of {} cells ({} sweeps) needs up to {trips} loop trips \
                         in one dispatch, more than the {} a software adapter ({adapter}) runs whole \
                         (with a margin of {}); --backend cpu runs it",
                        g.cells,
                        10 * g.max_sweeps,
                        budget::SOFTWARE_LOOP_BUDGET,
                        budget::SAFETY
                    ));
                }
            }
        }
        if kind == GpuStep::Fused && self.fused.as_ref().is_none_or(|f| f.opts != opts) {
            let device = &self.ctx.device;
            let per_bed = self.n / self.replicas;
            let src = fused::source_with(self.gas.is_some(), &opts, None);
            let binds = bindings::bindings_in("fused", &src, "main");
            fused::fits(
                per_bed,
                fused::storage_buffers(&src, &binds),
                opts.workgroup,
                &device.limits(),
            )?;
            let trips =
                (software && opts.budget).then(|| budget::Trips::fused(&shape, opts.workgroup));
            if let Some(t) = &trips {
                if t.steps_within(1, shape.gas.as_ref(), false) == 0 {
                    return Err(format!(
                        "a fused step of this bed ({per_bed} particles, workgroups of {}) needs up to {} loop \
                         trips in its first dispatch, more than the {} a software adapter ({adapter}) runs \
                         whole (with a margin of {})",
                        opts.workgroup,
                        t.of_steps(1, shape.gas.as_ref(), false),
                        budget::SOFTWARE_LOOP_BUDGET,
                        budget::SAFETY
                    ));
                }
            }
            let pipe = bindings::pipeline_of(device, "fused", &src, "main");
            let control = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("vibrobed.fused_control"),
                size: std::mem::size_of::<fused::FusedControl>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let done = storage(device, "vibrobed.fused_done", 4 * self.replicas);
            let named = self.named().with(&[
                ("fused", &control),
                ("slots_a", &self.slots[0]),
                ("slots_b", &self.slots[1]),
                ("fused_done", &done),
            ]);
            let group = bindings::bind_group_of(device, &pipe, "fused", &binds, "main", &named);
            let steps = opts
                .dispatch
                .unwrap_or(fused::FUSED_PARTICLE_STEPS / per_bed.max(1))
                .clamp(1, BATCH);
            // a new kernel counts from zero
            self.dispatched.invocation_steps = 0;
            self.fused = Some(fused::FusedKernel {
                pipe,
                group,
                control,
                done,
                opts,
                steps,
                timed: false,
                trips,
            });
        }
        self.step_kind = kind;
        Ok(())
    }

    /// The fused kernel's options, once it is built.
    pub fn fused_options(&self) -> Option<StepOptions> {
        self.fused.as_ref().map(|f| f.opts)
    }

    /// The most steps the next fused dispatch may take (its loop budget on a software
    /// adapter, else [`crate::gpu::fused::FusedKernel::steps`]); None before the fused kernel
    /// is built.
    pub fn fused_dispatch_steps(&self) -> Option<usize> {
        let f = self.fused.as_ref()?;
        Some(match &f.trips {
            None => f.steps,
            Some(t) => {
                let gas = budget::BedShape::of(&self.params, self.gas.as_ref().map(|g| &g.g)).gas;
                t.steps_within(f.steps as u64, gas.as_ref(), self.gas_started) as usize
            }
        })
    }

    /// The executor that advances the beds.
    pub fn step_kind(&self) -> GpuStep {
        self.step_kind
    }

    /// Dispatches (and command submissions) per step of the executor in use, on average over
    /// a batch of `steps` steps with or without gas.
    pub fn dispatches_per_step(&self, steps: usize) -> f64 {
        match (self.fused_dispatch_steps(), self.step_kind) {
            (Some(k), GpuStep::Fused) => steps.div_ceil(k.max(1)) as f64 / steps as f64,
            _ => {
                let gas = self.gas.as_ref();
                let per = |pass: Pass| match pass {
                    Pass::Scan => (2 * self.scan.len() - 1) as f64,
                    _ => 1.0,
                };
                let mut total = 0.0;
                for k in 0..steps as u64 {
                    let step = Step {
                        rebuild: true,
                        gas: gas.is_some(),
                        gas_update: gas.is_some_and(|g| gas_update_due(self.total + k, g.g.every)),
                    };
                    total += 1.0 + plan(step).map(per).sum::<f64>();
                }
                total / steps.max(1) as f64
            }
        }
    }

    /// The fused executor's batch: each dispatch advances every bed (a workgroup each) by
    /// as many steps as [`GpuEngine::fused_dispatch_steps`] allows.
    fn submit_fused(&mut self, frames: &[BaseFrame]) {
        let mut at = 0;
        while at < frames.len() {
            let k = self
                .fused_dispatch_steps()
                .expect("the fused kernel is built")
                .max(1);
            let chunk = &frames[at..(at + k * self.replicas).min(frames.len())];
            at += chunk.len();
            let steps = chunk.len() / self.replicas;
            self.write(&self.frames, chunk);
            let f = self.fused.as_ref().unwrap();
            let control = fused::FusedControl {
                steps: steps as u32,
                parity: self.parity as u32,
                total: self.device_total(self.total),
                cut: f.opts.cut.unwrap_or(u32::MAX),
            };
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
            // on the host's clock (a browser neither waits for its device nor lends a clock:
            // its page chooses the steps a frame, which the budget's bound caps)
            let clock = self
                .ctx
                .clock
                .filter(|_| !f.timed && steps >= fused::FUSED_MIN_STEPS);
            let wg = f.opts.workgroup;
            let t0 = clock.map(|now| now());
            self.ctx.queue.submit([enc.finish()]);
            if let (Some(t0), Some(now)) = (t0, clock) {
                use crate::gpu::fused::{FUSED_BUDGET_S, FUSED_MIN_STEPS};
                self.ctx
                    .device
                    .poll(wgpu::PollType::wait_indefinitely())
                    .expect("the device answers");
                let per_step = (now() - t0) / steps as f64;
                let f = self.fused.as_mut().unwrap();
                f.timed = true;
                f.steps = ((FUSED_BUDGET_S / per_step) as usize).clamp(FUSED_MIN_STEPS, f.steps);
            }
            let d = &mut self.dispatched;
            d.invocation_steps = d
                .invocation_steps
                .wrapping_add(wg.wrapping_mul(steps as u32));
            d.fused += 1;
            d.longest = d.longest.max(steps);
            d.since += wg as u64 * steps as u64;
            self.count_steps(steps as u64);
            self.parity ^= steps % 2;
        }
    }

    /// Counts `steps` steps from `self.total` as dispatched: the host's step count, and the
    /// gas updates among them, whose solves the device must prove.
    fn count_steps(&mut self, steps: u64) {
        if let Some(g) = &self.gas {
            let every = g.g.every;
            let updates = (self.total..self.total + steps)
                .filter(|&t| gas_update_due(t, every))
                .count() as u32;
            self.dispatched.solves = self.dispatched.solves.wrapping_add(updates);
            self.gas_started |= updates > 0;
        }
        self.dispatched.steps += steps;
        self.total += steps;
    }

    /// Records and submits one step per `replicas` frames (at most [`BATCH`] steps); no
    /// read-back.
    pub(crate) fn submit_steps(&mut self, frames: &[BaseFrame]) {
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
                let step = Step {
                    rebuild: true,
                    gas: self.gas.is_some(),
                    gas_update: self
                        .gas
                        .as_ref()
                        .is_some_and(|g| gas_update_due(self.total, g.g.every)),
                };
                self.count_steps(1);
                for p in plan(step) {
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
