//! vibrobed in the browser: the library's scenarios, fill, settling and GPU executor (the fused
//! step where a bed fits it, else the passes) on the page's WebGPU, with every read-back
//! awaited. Nothing of the physics is here: this module chooses the base's motion for the
//! page's sliders, settles and shakes the bed as `vibrobed run` does, and hands the page what
//! it draws. See web/README.md.

use js_sys::{Float32Array, Object, Reflect};
use std::cell::RefCell;
use std::rc::Rc;
use std::sync::{Arc, Mutex};
use vibrobed_core::common::cadence::Cadence;
use vibrobed_core::common::layout::BaseFrame;
use vibrobed_core::common::model::Model;
use vibrobed_core::common::scenario::Scenario;
use vibrobed_core::gpu::engine::GpuEngine;
use vibrobed_core::gpu::{default_backends, describe, GpuContext};
use vibrobed_core::measure::diagnostics::series_row_now;
use vibrobed_core::sim::backend::{gpu_engine, GpuChoice};
use vibrobed_core::sim::driver::{Driver, Reading, Want};
use vibrobed_core::sim::fill::fill;
use vibrobed_core::sim::live::{driven_at, LiveMotion};
use vibrobed_core::sim::resources;
use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::future_to_promise;

include!(concat!(env!("OUT_DIR"), "/scenarios.rs"));

/// A panic (a bug) is said on the console in the page's error line, which the test reads:
/// a wasm trap alone would leave the page waiting on a promise that never settles.
#[wasm_bindgen(start)]
pub fn start() {
    std::panic::set_hook(Box::new(|info| {
        let text = serde_json::json!({ "error": format!("panic: {info}") });
        web_sys::console::log_1(&format!("vibrobed-web-error {text}").into());
    }));
}

/// The names of the shipped scenarios, as the page lists them.
#[wasm_bindgen]
pub fn scenario_names() -> Vec<String> {
    SCENARIOS.iter().map(|(n, _)| n.to_string()).collect()
}

/// Every WGSL module the GPU executor can build, as (name, source) pairs: the passes' and the
/// fused kernel's with and without air (the page's `?shaders` mode compiles each with the
/// browser's own compiler, whose uniformity analysis is stricter than naga's).
#[wasm_bindgen]
pub fn shader_sources() -> js_sys::Array {
    use vibrobed_core::gpu::{fused, shaders};
    let out = js_sys::Array::new();
    let push = |name: String, src: String| {
        out.push(&js_sys::Array::of2(&name.into(), &src.into()));
    };
    for (name, _) in shaders::SHADERS {
        push(name.to_string(), shaders::source(name));
    }
    for wg in fused::WORKGROUPS {
        for gas in [false, true] {
            let opts = fused::StepOptions::with_workgroup(Some(wg));
            push(
                format!("fused wg {wg} gas {gas}"),
                fused::source_with(gas, &opts, None),
            );
        }
    }
    out
}

/// The shipped scenario `name` as it stands: whether it has air, its f (Hz) and Γ.
#[wasm_bindgen]
pub fn shipped(name: &str) -> Result<JsValue, JsValue> {
    let s = scenario(name, 1, None).map_err(js)?;
    let m = Model::new(&s);
    let o = Object::new();
    Reflect::set(&o, &"air".into(), &s.gas.enabled.into())?;
    Reflect::set(&o, &"frequency".into(), &s.vibration.frequency.into())?;
    Reflect::set(&o, &"gamma".into(), &m.gamma.into())?;
    Ok(o.into())
}

/// The shipped scenario `name` with `seed` and the air on or off (`air` None: as shipped),
/// validated.
pub fn scenario(name: &str, seed: u64, air: Option<bool>) -> Result<Scenario, String> {
    let (_, text) = SCENARIOS
        .iter()
        .find(|(n, _)| *n == name)
        .ok_or_else(|| format!("no shipped scenario named {name:?}"))?;
    let mut s = Scenario::from_toml(text).map_err(|e| format!("{name}: {e}"))?;
    s.seed = seed;
    if let Some(air) = air {
        s.gas.enabled = air;
    }
    s.validate().map_err(|e| format!("{name}: {e}"))?;
    Ok(s)
}

struct Inner {
    model: Model,
    engine: GpuEngine,
    /// The bed's driver: its settling, health checks and step (it records nothing here).
    driver: Driver,
    /// The base's motion: the scenario's, or f and Γ from the sliders from the end of a cycle.
    motion: LiveMotion,
    adapter: String,
    executor: String,
    /// The first error the device raised that no call returned (a browser only logs those
    /// on its console): the next step rejects with it.
    device_error: Arc<Mutex<Option<String>>>,
}

/// A bed the page lets go of gives its device back at once: in a browser a dropped device
/// is only freed when the garbage collector comes to it.
impl Drop for Inner {
    fn drop(&mut self) {
        self.engine.ctx.device.destroy();
    }
}

/// What the page's host does next for the driver.
enum Turn {
    /// Read the bed back (the driver asked, or the page's frame is due).
    Read,
    /// Hand the reading the host has to the driver (it shows the bed as it stands).
    Judge,
    /// The page's frame is the reading it has.
    Frame,
}

impl Inner {
    /// Base frames for the next `k` steps: at rest while settling, else the motion's.
    fn frames(&mut self, k: u64, at_rest: bool) -> Vec<BaseFrame> {
        if at_rest {
            return vec![BaseFrame::default(); k as usize];
        }
        self.motion
            .frames(self.driver.step(), k, self.model.delta_t)
    }

    /// The base's height now, m (0 while settling).
    fn base_height(&self) -> f64 {
        if self.driver.settles() {
            return 0.0;
        }
        self.motion.height(self.driver.time())
    }

    /// Does what the driver wants until it needs a reading or the page's frame is due: one
    /// advance of at most `k` steps a call (the GPU engine only records and submits it;
    /// failures come with the read-back). `fresh`: the reading the host has shows the bed as
    /// it stands.
    fn turn(&mut self, k: u64, advanced: &mut u64, fresh: bool) -> Turn {
        loop {
            match self.driver.poll() {
                Want::Advance { steps, at_rest } if *advanced == 0 && k > 0 => {
                    let j = steps.min(k);
                    let frames = self.frames(j, at_rest);
                    self.engine.submit(&frames);
                    self.driver.advanced(j);
                    *advanced = j;
                    return Turn::Read;
                }
                Want::Read { .. } if !fresh => return Turn::Read,
                Want::Read { .. } => return Turn::Judge,
                // the page writes no records
                Want::Record(_) => self.driver.recorded(),
                Want::Advance { .. } | Want::Flow(_) => {
                    return if fresh { Turn::Frame } else { Turn::Read };
                }
            }
        }
    }

    /// A reading of the bed as it stands: to the driver where it asked for one (the settling
    /// rule at a chunk's end, the health checks at a record), else the health checks `vibrobed
    /// run` makes at its records, on every frame the page reads while shaking.
    fn judge(&mut self, read: &Reading) -> Result<(), String> {
        let base = self.base_height();
        let asked = matches!(self.driver.poll(), Want::Read { .. });
        let r = match asked {
            true => self.driver.read(&self.model, base, read),
            false => self.driver.look(&self.model, base, read),
        };
        r.map_err(|e| e.to_string())
    }

    /// The page's frame of the bed as `read` shows it.
    fn frame(&self, read: &Reading, advanced: u64) -> JsValue {
        let settling = self.driver.settling.as_ref();
        let t = self.driver.time();
        let base_z = self.base_height();
        let forces = read.forces.as_deref().unwrap_or_default();
        let row = series_row_now(
            &self.model,
            t,
            base_z,
            &read.particles,
            forces,
            read.gas.as_ref(),
        );
        let mut xs = Vec::with_capacity(4 * read.particles.len());
        let mut state = Vec::with_capacity(5 * read.particles.len());
        for p in &read.particles {
            let c = p.centre();
            xs.extend([c[0] as f32, c[1] as f32, p.radius, p.species as f32]);
            state.extend([c[0], c[1], p.vel[0] as f64, p.vel[1] as f64, p.omega as f64]);
        }
        let o = Object::new();
        let set = |k: &str, v: JsValue| {
            Reflect::set(&o, &k.into(), &v).expect("an object takes a field");
        };
        set("settling", settling.is_some().into());
        set("advanced", (advanced as f64).into());
        let settle_time = settling.map_or(self.driver.settle_time, |s| s.time);
        set("settle_time", settle_time.into());
        set("t", t.into());
        set("steps", (self.driver.step() as f64).into());
        set("delta", row.segregation_index.into());
        set("kinetic_energy", row.kinetic_energy.into());
        set("bed_height", row.bed_height.into());
        set("base_z", base_z.into());
        set(
            "frequency",
            self.motion.now.scenario.vibration.frequency.into(),
        );
        set("gamma", self.motion.now.gamma.into());
        set("xs", Float32Array::from(xs.as_slice()).into());
        set("state", js_sys::Float64Array::from(state.as_slice()).into());
        o.into()
    }
}

/// One bed on the page's GPU.
#[wasm_bindgen]
pub struct Bed {
    inner: Rc<RefCell<Inner>>,
}

fn js(e: impl std::fmt::Display) -> JsValue {
    JsValue::from_str(&e.to_string())
}

#[wasm_bindgen]
impl Bed {
    /// Fills the shipped scenario `name` with `seed` (air on or off; absent: as shipped) on the
    /// page's GPU: the error says why not (no WebGPU, a bed the adapter cannot hold). For the
    /// test mode: `settle` false starts shaking from the fill (`settle.max_time = 0`), and
    /// `buffer_limit` (bytes) lowers the largest storage buffer binding the bed is checked
    /// against, to see a bed refused at a limit whatever the adapter.
    pub async fn create(
        name: String,
        seed: u32,
        air: Option<bool>,
        settle: Option<bool>,
        buffer_limit: Option<u32>,
    ) -> Result<Bed, JsValue> {
        let mut s = scenario(&name, seed as u64, air).map_err(js)?;
        if settle == Some(false) {
            s.settle.max_time = 0.0;
        }
        let model = Model::new(&s);
        let ctx = GpuContext::open_async(default_backends(), None, |l| l)
            .await
            .map_err(js)?;
        // (a browser gives no device a limit below WebGPU's default, so the lower one is the
        // check's alone)
        let mut limits = ctx.device.limits();
        if let Some(b) = buffer_limit {
            let b = b as u64;
            limits.max_storage_buffer_binding_size = limits.max_storage_buffer_binding_size.min(b);
        }
        let adapter = describe(&ctx.info);
        let name = match ctx.info.name.as_str() {
            "" => "the browser's adapter",
            n => n,
        };
        resources::check_device(&model, &limits, name).map_err(js)?;
        let particles = fill(&model).map_err(js)?;
        let mut driver = Driver::new(&model, &particles);
        // the page's frames are its records: the driver keeps the bed healthy and settles it,
        // one advance a call at most to a settling chunk's end
        driver.cadence = Cadence::watched();
        driver.piece = u64::MAX;
        let device_error = Arc::new(Mutex::new(None::<String>));
        let first = device_error.clone();
        ctx.device
            .on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                let mut slot = first.lock().unwrap_or_else(|p| p.into_inner());
                slot.get_or_insert_with(|| format!("the GPU device raised an error: {e}"));
            }));
        let (engine, executor) = gpu_engine(ctx, &model, &particles, GpuChoice::default())
            .await
            .map_err(js)?;
        let motion = LiveMotion::new(&model);
        Ok(Bed {
            inner: Rc::new(RefCell::new(Inner {
                model,
                engine,
                driver,
                motion,
                adapter,
                executor,
                device_error,
            })),
        })
    }

    /// What the page draws around the bed and says of it: the adapter, the executor, the
    /// container's walls (m, in the base's frame), the species' colours, Δt, the particles.
    pub fn info(&self) -> JsValue {
        let b = self.inner.borrow();
        let s = &b.model.scenario;
        let walls: Vec<f32> = b
            .model
            .walls
            .iter()
            .flat_map(|w| [w.a[0], w.a[1], w.b[0], w.b[1]])
            .collect();
        let colours = js_sys::Array::new();
        for sp in &s.species {
            colours.push(&sp.colour.clone().into());
        }
        let o = Object::new();
        let set = |k: &str, v: JsValue| {
            Reflect::set(&o, &k.into(), &v).expect("an object takes a field");
        };
        set("adapter", b.adapter.clone().into());
        set("executor", b.executor.clone().into());
        set("description", s.description.clone().into());
        set("particles", s.particles.count.into());
        set("width", s.container.width.into());
        set("height", s.container.height.into());
        set("walls", Float32Array::from(walls.as_slice()).into());
        set("colours", colours.into());
        let counts: Vec<f32> = s.species_counts().iter().map(|&c| c as f32).collect();
        let diameters: Vec<f32> = s.species.iter().map(|sp| sp.diameter as f32).collect();
        set("counts", Float32Array::from(counts.as_slice()).into());
        set("diameters", Float32Array::from(diameters.as_slice()).into());
        set("tracer", s.tracer.is_some().into());
        set("air", s.gas.enabled.into());
        set("dt", b.model.delta_t.into());
        set("frequency", s.vibration.frequency.into());
        set("gamma", b.model.gamma.into());
        set("seed", (s.seed as f64).into());
        o.into()
    }

    /// Advances up to `k` steps (while settling, to the end of the settling chunk at most),
    /// then reads the bed back: resolves to the frame (settling, t, steps, Δ, kinetic energy,
    /// bed height, base_z, `xs` = x, z, radius, species of every particle, `state` = x, z (m,
    /// the whole centre), vx, vz (m/s), ω (rad/s) of every particle), or rejects with
    /// the error that stops the run (a dispatch that stopped short, an overflow, a health check).
    pub fn step(&self, k: u32) -> js_sys::Promise {
        let inner = self.inner.clone();
        future_to_promise(async move {
            let mut advanced = 0;
            let mut read: Option<Reading> = None;
            loop {
                let turn = inner
                    .borrow_mut()
                    .turn(k as u64, &mut advanced, read.is_some());
                match (turn, &read) {
                    (Turn::Frame, Some(r)) => return Ok(inner.borrow().frame(r, advanced)),
                    (Turn::Judge, Some(r)) => {
                        inner.borrow_mut().judge(r).map_err(js)?;
                        continue;
                    }
                    _ => {}
                }
                let pending = inner.borrow().engine.begin_read();
                let bytes = pending.await.map_err(js)?;
                let mut b = inner.borrow_mut();
                let raised = b.device_error.lock().map(|e| e.clone()).unwrap_or(None);
                if let Some(e) = raised {
                    return Err(js(e));
                }
                let r = b.engine.finish_read(bytes).map_err(js)?;
                b.judge(&r).map_err(js)?;
                read = Some(r);
            }
        })
    }

    /// Shakes at frequency `f`, Hz, and Γ from the end of the base's current cycle on (the
    /// base at its rest height there, so it does not jump).
    pub fn set_drive(&self, f: f64, gamma: f64) -> Result<(), JsValue> {
        let mut b = self.inner.borrow_mut();
        let m = driven_at(&b.model.scenario, f, gamma).map_err(js)?;
        b.motion.pending = Some(m);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_scenario_is_embedded_and_valid() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
        let on_disk = std::fs::read_dir(dir)
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .path()
                    .extension()
                    .is_some_and(|x| x == "toml")
            })
            .count();
        println!("{} embedded, {on_disk} in scenarios/", SCENARIOS.len());
        assert_eq!(SCENARIOS.len(), on_disk);
        for (n, _) in SCENARIOS {
            scenario(n, 7, Some(false)).unwrap();
        }
    }
}
