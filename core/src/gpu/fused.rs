//! The fused executor of the step plan: one workgroup advances one bed through K steps in
//! one dispatch (an ensemble of R beds is R workgroups of that dispatch). Its kernel is
//! composed from the per-pass shaders — the item code of each (between `// @item` and
//! `// @entry`: the functions the pass's own entry point calls) and shaders/fused.wgsl —
//! with the plan's passes written out from [`PLAN`] as loops of the workgroup's invocations
//! over the bed's particles, cells or faces, a barrier after each. So no physics is written
//! twice and the step's order stays in the plan.

use super::shaders::{GAS_SHARED, SHADERS, SHARED};
use crate::common::passes::{Gate, Pass, PLAN};

/// Invocations of a fused workgroup unless `--gpu-workgroup` says otherwise (written into the
/// kernel as FUSED_WG, and the gas solve's SOLVE_WG within it). The kernel is written for any
/// size: the gas solve's sums are cut into 256 lanes whatever the size, and every other pass is
/// a loop over items, so the results do not depend on it (tests/fused.rs checks 32 to 256).
/// On a software adapter a smaller workgroup gives each invocation more items, and so more loop
/// trips a step, and shorter dispatches ([`super::budget`]).
pub const FUSED_WG: u32 = 256;

/// The workgroup sizes `--gpu-workgroup` takes (where the adapter allows them).
pub const WORKGROUPS: [u32; 5] = [64, 128, 256, 512, 1024];

/// Which item of each pass an invocation takes: `lid` as it comes (the kernel's own), or
/// permuted (for the tests, which show that the results do not depend on it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mapping {
    #[default]
    Identity,
    /// Invocation `lid` takes what `FUSED_WG - 1 - lid` would.
    Reversed,
    /// Invocation `lid` takes what `(lid + 13) % FUSED_WG` would.
    Rotated,
}

impl Mapping {
    fn expression(self) -> &'static str {
        match self {
            Mapping::Identity => "lid3.x",
            Mapping::Reversed => "FUSED_WG - 1u - lid3.x",
            Mapping::Rotated => "(lid3.x + 13u) % FUSED_WG",
        }
    }
}

/// How the GPU executors are built and dispatched: the fused kernel's workgroups, and
/// whether a software adapter's loop budget holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepOptions {
    /// Invocations of a workgroup (a bed).
    pub workgroup: u32,
    /// Which items an invocation takes (tests only; the identity otherwise).
    pub mapping: Mapping,
    /// Whether a software adapter's loop budget holds ([`super::budget`]): the fused step's
    /// dispatches are cut to it, and a gas grid whose first solve cannot fit one dispatch of
    /// the passes is refused. Only a test turns this off, to show that the completion check
    /// then stops the run.
    pub budget: bool,
    /// The most steps a dispatch takes before any cut (None: [`FUSED_PARTICLE_STEPS`] over a
    /// bed's particles, at most a batch); tests set it to measure the budget.
    pub dispatch: Option<usize>,
    /// A test knob: each dispatch of the fused kernel stops after this many steps, as a spent
    /// loop budget stops it on a software adapter, on any adapter, so that the completion
    /// check (`SimError::Incomplete`) must fire and stop the run. None unless a test sets it,
    /// or the device's context has one ([`crate::gpu::GpuContext::fused_cut`]: the native host
    /// reads the environment variable [`CUT_VARIABLE`], a whole number of steps).
    pub cut: Option<u32>,
}

/// The environment variable of [`StepOptions::cut`], for tests and scripts/gpu-check.sh.
pub const CUT_VARIABLE: &str = "VIBROBED_TEST_FUSED_CUT";

impl Default for StepOptions {
    fn default() -> StepOptions {
        StepOptions {
            workgroup: FUSED_WG,
            mapping: Mapping::Identity,
            budget: true,
            dispatch: None,
            cut: None,
        }
    }
}

impl StepOptions {
    /// The options with `--gpu-workgroup` (None: [`FUSED_WG`]).
    pub fn with_workgroup(workgroup: Option<u32>) -> StepOptions {
        StepOptions {
            workgroup: workgroup.unwrap_or(FUSED_WG),
            ..StepOptions::default()
        }
    }
}

/// The largest bed (particles) the fused executor takes: a bed is one workgroup, whose
/// invocations each carry about `n / 256` particles; beyond this the passes executor, which
/// spreads a bed over many workgroups, is the faster.
pub const FUSED_MAX_PARTICLES: usize = 16384;

/// Particle-steps the first fused dispatch of an engine may advance (K = this / particles of
/// a bed, at most the host's batch): about 2–20 ms on a hardware GPU.
pub const FUSED_PARTICLE_STEPS: usize = 2_000_000;

/// Wall time a fused dispatch should take at most, s: the first dispatch is timed and the
/// steps of the later ones cut to this, so that a desktop GPU stays responsive.
pub const FUSED_BUDGET_S: f64 = 0.05;

/// The fewest steps a fused dispatch is cut to (at most one dispatch per 20 steps).
pub const FUSED_MIN_STEPS: usize = 20;

const FUSED: &str = include_str!("../../shaders/fused.wgsl");

/// A shader's item code: between `// @item` and `// @entry`.
fn item_code(name: &str, src: &str) -> String {
    let a = src
        .find("// @item\n")
        .unwrap_or_else(|| panic!("{name}.wgsl has no `// @item` line"));
    let b = src
        .find("// @entry\n")
        .unwrap_or_else(|| panic!("{name}.wgsl has no `// @entry` line"));
    src[a + "// @item\n".len()..b].to_string()
}

/// A shader's binding declarations: (name, declaration without its `@group @binding`).
fn declarations(src: &str) -> Vec<(String, String)> {
    src.lines()
        .filter_map(|l| {
            let rest = l.strip_prefix("@group(0) @binding(")?;
            let decl = rest[rest.find(") ")? + 2..].trim().to_string();
            // var<…> NAME: TYPE;
            let name = decl[decl.find('>')? + 1..decl.find(':')?]
                .trim()
                .to_string();
            Some((name, decl))
        })
        .collect()
}

/// How the fused kernel runs one pass over bed `r` at step `k` (its invocation `lid`).
fn pass_code(pass: Pass) -> String {
    let over = |var: &str, from: &str, to: &str, call: &str| {
        format!(
            "for (var {var} = {from} + lid; {var} < {to}; {var} = {var} + FUSED_WG) {{ {call}; }}"
        )
    };
    let particles = |call: &str| over("i", "p0", "p1", call);
    let cells = |call: &str| over("c", "c0", "c1", call);
    let gas_cells = |call: &str| over("c", "g0", "g1", call);
    let faces = |call: &str| over("f", "f0", "f1", call);
    match pass {
        Pass::Count => particles("count_item(i, k)"),
        Pass::Scan => "fused_scan(r, lid);".into(),
        Pass::Scatter => particles("scatter_item(i)"),
        Pass::SortCells => cells("sort_cells_item(c)"),
        Pass::Neighbours => particles("neighbours_item(i, k)"),
        Pass::Contacts => particles("contacts_item(i, k)"),
        Pass::GasDeposit => particles("gas_deposit_item(i, k)"),
        Pass::GasFields => gas_cells("gas_fields_item(c)"),
        Pass::GasBeta => particles("gas_beta_item(i, k)"),
        Pass::GasPredict => faces("gas_predict_item(f, k)"),
        Pass::GasRhs => gas_cells("gas_rhs_item(c)"),
        Pass::GasSolve => "gas_solve_item(r, lid);".into(),
        Pass::GasCorrect => faces("gas_correct_item(f)"),
        Pass::GasCells => gas_cells("gas_cells_item(c)"),
        Pass::GasDrag => particles("gas_drag_item(i, k)"),
        Pass::GasForce => particles("gas_force_item(i, k)"),
        Pass::Integrate => format!(
            "{}\nworkgroupBarrier();\nfused_moved(r, lid);",
            particles("atomicMax(&wg_moved_max, integrate_item(i))")
        ),
    }
}

/// After each pass: a control barrier for the storage it wrote (the passes that share
/// workgroup memory synchronise it themselves).
const BARRIER: &str = "storageBarrier();";

/// The condition a gate puts on a pass inside the step loop (None: always).
fn condition(gate: Gate) -> Option<&'static str> {
    match gate {
        Gate::Always | Gate::Gas => None,
        Gate::Rebuild => Some("stale != 0u"),
        Gate::GasUpdate => Some("gas_step_now(fused.total + k, gas)"),
    }
}

/// The fused kernel's WGSL: with the gas passes when `gas`, for workgroups and mappings as
/// `opts` says. `drop_barrier_after` leaves out the barrier after that pass (for the test that
/// shows a barrier is needed).
pub fn source_with(gas: bool, opts: &StepOptions, drop_barrier_after: Option<Pass>) -> String {
    let passes: Vec<(Pass, Gate)> = PLAN
        .iter()
        .copied()
        .filter(|(p, _)| gas || !p.is_gas())
        .collect();
    let (items, decls) = items_and_declarations(&passes);
    let plan = plan_code(&passes, drop_barrier_after);
    let indent = |code: &str, by: &str| {
        code.lines()
            .map(|l| format!("{by}{l}"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    let ranges = if gas {
        "// the bed's gas cells and faces\n\
         let g0 = r * gas.nx * gas.nz;\n\
         let g1 = g0 + gas.nx * gas.nz;\n\
         let f0 = r * gas_faces(gas);\n\
         let f1 = f0 + gas_faces(gas);"
    } else {
        ""
    };
    let bindings: String = decls
        .iter()
        .enumerate()
        .map(|(k, (_, d))| format!("@group(0) @binding({k}) {d}\n"))
        .collect();
    let fused = item_code("fused", FUSED).replace(
        "const FUSED_WG: u32 = 256u;",
        &format!("const FUSED_WG: u32 = {}u;", opts.workgroup),
    ) + &FUSED[FUSED.find("// @entry\n").unwrap()..]
        .replace(
            "let lid = lid3.x; // @lid",
            &format!("let lid = {};", opts.mapping.expression()),
        )
        .replace("    // @ranges", &indent(ranges, "    "))
        .replace("        // @plan", &indent(&plan, "        "));
    let shared = if gas {
        format!("{SHARED}\n{GAS_SHARED}")
    } else {
        SHARED.to_string()
    };
    format!("{shared}\n// ---- bindings\n{bindings}\n{items}// ---- fused\n{fused}")
}

/// The item code of every pass the kernel runs (the scan's are its own), and their binding
/// declarations with the fused frame's (by name; a read-write declaration stands for a
/// read-only one; the contact pass's own slot bindings give way to the fused slots).
fn items_and_declarations(passes: &[(Pass, Gate)]) -> (String, Vec<(String, String)>) {
    let mut items = String::new();
    let mut decls: Vec<(String, String)> = Vec::new();
    let mut add_decls = |src: &str| {
        for (name, decl) in declarations(src) {
            match decls.iter_mut().find(|(n, _)| *n == name) {
                None => decls.push((name, decl)),
                // a read-write declaration stands for a read-only one
                Some((_, d)) if *d != decl && decl.contains("read_write") => {
                    assert!(
                        !d.contains("read_write"),
                        "two passes declare `{name}` differently: {d} / {decl}"
                    );
                    *d = decl;
                }
                Some(_) => {}
            }
        }
    };
    for (pass, _) in passes {
        if *pass == Pass::Scan {
            continue;
        }
        let (name, src) = SHADERS
            .iter()
            .find(|(n, _)| *n == pass.name())
            .expect("every pass has a shader");
        add_decls(src);
        let code = item_code(name, src).replace(
            "const SOLVE_WG: u32 = 256u;",
            "const SOLVE_WG: u32 = FUSED_WG;",
        );
        items.push_str(&format!("// ---- {name}\n{code}\n"));
    }
    add_decls(FUSED);
    // the contact pass's own slot bindings give way to the fused slots
    decls.retain(|(n, _)| n != "slots_in" && n != "slots_out");
    (items, decls)
}

/// The step: the plan's passes, a barrier after each (but after `drop_barrier_after`), grouped
/// under their gates.
fn plan_code(passes: &[(Pass, Gate)], drop_barrier_after: Option<Pass>) -> String {
    let mut plan = String::new();
    let mut open: Option<&str> = None;
    for (pass, gate) in passes {
        let cond = condition(*gate);
        if cond != open {
            if open.is_some() {
                plan.push_str("}\n");
            }
            if let Some(c) = cond {
                plan.push_str(&format!("if ({c}) {{\n"));
            }
            open = cond;
        }
        plan.push_str(&format!("// {}\n{}\n", pass.name(), pass_code(*pass)));
        if drop_barrier_after != Some(*pass) {
            plan.push_str(BARRIER);
            plan.push('\n');
        }
    }
    if open.is_some() {
        plan.push_str("}\n");
    }
    plan
}

/// The fused kernel's WGSL, as it runs by default.
pub fn source(gas: bool) -> String {
    source_with(gas, &StepOptions::default(), None)
}

/// Whether the fused executor takes a bed of `particles` particles, its kernel binding
/// `needed` storage buffers ([`storage_buffers`]) in workgroups of `workgroup`, on an adapter
/// with `limits`: why not, if not.
pub fn fits(
    particles: usize,
    needed: u32,
    workgroup: u32,
    limits: &wgpu::Limits,
) -> Result<(), String> {
    if particles == 0 {
        return Err("the bed is empty".into());
    }
    if particles > FUSED_MAX_PARTICLES {
        return Err(format!(
            "{particles} particles a bed is more than the fused step's {FUSED_MAX_PARTICLES}"
        ));
    }
    let storage = limits.max_storage_buffers_per_shader_stage;
    if storage < needed {
        return Err(format!(
            "the adapter allows {storage} storage buffers per shader stage; the fused step binds {needed}"
        ));
    }
    let most = limits
        .max_compute_invocations_per_workgroup
        .min(limits.max_compute_workgroup_size_x);
    if workgroup > most {
        return Err(format!(
            "--gpu-workgroup {workgroup}: the adapter allows at most {most} invocations a workgroup"
        ));
    }
    Ok(())
}

/// Storage buffers among `binds`, the bindings ([`super::bindings::bindings_in`]) of the
/// kernel source `src`.
pub fn storage_buffers(src: &str, binds: &[(u32, String)]) -> u32 {
    let decls = declarations(src);
    binds
        .iter()
        .filter(|(_, name)| {
            decls
                .iter()
                .any(|(n, d)| n == name && d.starts_with("var<storage"))
        })
        .count() as u32
}

/// Which GPU executor advances the beds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GpuStep {
    /// One workgroup a bed, many steps a dispatch (shaders/fused.wgsl).
    Fused,
    /// A dispatch a pass (several per step), the plan recorded step by step.
    Passes,
}

impl GpuStep {
    pub fn name(self) -> &'static str {
        match self {
            GpuStep::Fused => "fused",
            GpuStep::Passes => "passes",
        }
    }
}

/// The device's share of a dispatch of the fused kernel (shaders/fused.wgsl FusedControl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FusedControl {
    pub steps: u32,
    pub parity: u32,
    pub total: u32,
    /// The most steps the dispatch runs ([`StepOptions::cut`]; u32::MAX: every one).
    pub cut: u32,
}

/// The fused kernel of one engine: its pipeline, bind group and control buffer.
pub struct FusedKernel {
    pub pipe: wgpu::ComputePipeline,
    pub group: wgpu::BindGroup,
    pub control: wgpu::Buffer,
    /// Each bed's invocation-steps finished whole (the kernel's `fused_done`).
    pub done: wgpu::Buffer,
    pub opts: StepOptions,
    /// Steps a dispatch advances at most.
    pub steps: usize,
    /// Whether a dispatch has been timed (and `steps` cut to [`FUSED_BUDGET_S`]).
    pub timed: bool,
    /// On a software adapter, the bound on a dispatch's loop trips that cuts its steps.
    pub trips: Option<super::budget::Trips>,
}
