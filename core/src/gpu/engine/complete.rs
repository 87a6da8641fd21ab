//! Every dispatch proves it finished: the fused kernel counts each bed's invocation-steps
//! finished whole, the gas solve each bed's solves finished whole (both with the proof of
//! shaders/shared.wgsl `budget_left`), and the host checks the counts against what it
//! dispatched, at the read-back of the control record it makes at each record of a run.

use super::pending::ChecksRead;
use super::*;
use crate::gpu::describe;
use crate::gpu::fused::CUT_VARIABLE;
use crate::gpu::gas::GasControl;

impl GpuEngine {
    /// What the checks read: the control record, the fused kernel's counts and the gas
    /// solve's, as (buffer, first byte, bytes), in the order [`ChecksRead::parse`] reads them.
    pub(crate) fn checks_parts(&self) -> Vec<(&wgpu::Buffer, u64, u64)> {
        let r = self.replicas as u64;
        let mut parts = vec![(&self.control, 0, std::mem::size_of::<Control>() as u64)];
        if let Some(f) = &self.fused {
            parts.push((&f.done, 0, 4 * r));
        }
        if let Some(g) = &self.gas {
            parts.push((&g.control, 0, 16 * r));
        }
        parts
    }

    /// The control record of `checks` and whether every dispatch since the last check
    /// finished (the counts go on from here).
    pub(crate) fn judge_checks(&mut self, checks: &ChecksRead) -> (Control, Option<SimError>) {
        let failure = self.incomplete(checks.done.as_deref(), checks.gas.as_deref());
        (checks.control, failure)
    }

    /// The first bed whose counts fall short of what was dispatched, as an error.
    fn incomplete(&mut self, done: Option<&[u32]>, gas: Option<&[GasControl]>) -> Option<SimError> {
        let d = self.dispatched;
        self.dispatched = Dispatched {
            invocation_steps: d.invocation_steps,
            solves: d.solves,
            ..Dispatched::default()
        };
        let n = (self.n / self.replicas) as u32;
        let adapter = describe(&self.ctx.info);
        let cut = self.fused.as_ref().and_then(|f| f.opts.cut);
        let why = if let Some(c) = cut.filter(|_| done.is_some()) {
            format!(
                "the test knob {} = {c} stopped each dispatch after {c} steps",
                CUT_VARIABLE
            )
        } else if self.ctx.info.device_type == wgpu::DeviceType::Cpu {
            "a software adapter's loop budget ran out (docs/architecture.md: every dispatch proves it finished)"
                .to_string()
        } else {
            "the driver ended it early (a timeout?)".to_string()
        };
        if let Some(done) = done {
            let wg = self.fused.as_ref().map_or(0, |f| f.opts.workgroup);
            if let Some(bed) = done.iter().position(|&x| x != d.invocation_steps) {
                let short = d.invocation_steps.wrapping_sub(done[bed]);
                return Some(SimError::Incomplete {
                    message: format!(
                        "the GPU's fused step stopped short: bed {bed} finished {short} invocation-steps fewer \
                         than the {} of its last {} dispatches (of at most {} steps each, in workgroups of {wg}) \
                         on {adapter}; {why}. Its state is not trusted and the run stops; \
                         --gpu-step passes or --backend cpu runs this bed",
                        d.since,
                        d.fused,
                        d.longest,
                    ),
                    particle: bed as u32 * n,
                    t: 0.0,
                });
            }
        }
        if let Some(gas) = gas {
            if let Some(bed) = gas.iter().position(|g| g.solved != d.solves) {
                let short = d.solves.wrapping_sub(gas[bed].solved);
                return Some(SimError::Incomplete {
                    message: format!(
                        "the GPU's gas solve stopped short: bed {bed} finished {short} of its solves fewer than \
                         were dispatched over the last {} steps on {adapter}; {why}. Its state is not trusted \
                         and the run stops; --backend cpu runs this bed",
                        d.steps
                    ),
                    particle: bed as u32 * n,
                    t: 0.0,
                });
            }
        }
        None
    }
}
