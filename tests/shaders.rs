//! The shaders without a device: every WGSL file parses and validates with naga, and the
//! records they share have the Rust layout byte for byte.

use std::mem::{offset_of, size_of};
use vibrobed::common::layout::*;
use vibrobed::gpu::shaders::{source, struct_layout, validate, SHADERS};

#[test]
fn every_shader_parses_and_validates() {
    for (name, _) in SHADERS {
        if let Err(e) = validate(name, &source(name)) {
            panic!("{e}");
        }
    }
}

fn check(module: &naga::Module, name: &str, size: usize, offsets: &[(&str, usize)]) {
    let (span, members) =
        struct_layout(module, name).unwrap_or_else(|| panic!("no struct {name} in the shaders"));
    assert_eq!(
        span as usize, size,
        "{name}: WGSL size {span}, Rust size {size}"
    );
    assert_eq!(
        members.len(),
        offsets.len(),
        "{name}: WGSL members {members:?}"
    );
    for ((wname, woff), (rname, roff)) in members.iter().zip(offsets) {
        assert_eq!(wname, rname, "{name}: member order");
        assert_eq!(
            *woff as usize, *roff,
            "{name}.{wname}: WGSL offset {woff}, Rust offset {roff}"
        );
    }
}

#[test]
fn shared_structs_match_the_rust_layout() {
    let module = validate("contacts", &source("contacts")).unwrap();
    check(
        &module,
        "Particle",
        size_of::<Particle>(),
        &[
            ("pos", offset_of!(Particle, pos)),
            ("vel", offset_of!(Particle, vel)),
            ("angle", offset_of!(Particle, angle)),
            ("omega", offset_of!(Particle, omega)),
            ("radius", offset_of!(Particle, radius)),
            ("species", offset_of!(Particle, species)),
            ("pos_lo", offset_of!(Particle, pos_lo)),
        ],
    );
    check(
        &module,
        "Slot",
        size_of::<Slot>(),
        &[("partner", 0), ("delta_t", offset_of!(Slot, delta_t))],
    );
    check(
        &module,
        "Force",
        size_of::<Force>(),
        &[
            ("force", 0),
            ("torque", offset_of!(Force, torque)),
            ("base_fz", offset_of!(Force, base_fz)),
        ],
    );
    check(
        &module,
        "Wall",
        size_of::<Wall>(),
        &[("a", 0), ("b", offset_of!(Wall, b))],
    );
    check(
        &module,
        "Law",
        size_of::<Law>(),
        &[
            ("k_n", 0),
            ("k_t", offset_of!(Law, k_t)),
            ("mu", offset_of!(Law, mu)),
            ("delta_r", offset_of!(Law, delta_r)),
            ("mu_roll", offset_of!(Law, mu_roll)),
            ("cohesion", offset_of!(Law, cohesion)),
            ("_pad0", offset_of!(Law, _pad)),
            ("_pad1", offset_of!(Law, _pad) + 4),
        ],
    );
    check(
        &module,
        "SpeciesConst",
        size_of::<SpeciesConst>(),
        &[("mass", 0), ("inertia", 4), ("radius", 8), ("_pad", 12)],
    );
    check(
        &module,
        "Params",
        size_of::<Params>(),
        &[
            ("n_particles", offset_of!(Params, n_particles)),
            ("n_walls", offset_of!(Params, n_walls)),
            ("grid_nx", offset_of!(Params, grid_nx)),
            ("grid_nz", offset_of!(Params, grid_nz)),
            ("cell", offset_of!(Params, cell)),
            ("delta_t", offset_of!(Params, delta_t)),
            ("gravity", offset_of!(Params, gravity)),
            ("integrator", offset_of!(Params, integrator)),
            ("n_species", offset_of!(Params, n_species)),
            ("skin", offset_of!(Params, skin)),
            ("one", offset_of!(Params, one)),
            ("particle", offset_of!(Params, particle)),
            ("wall", offset_of!(Params, wall)),
            ("species", offset_of!(Params, species)),
            ("c_n_pp", offset_of!(Params, c_n_pp)),
            ("c_t_pp", offset_of!(Params, c_t_pp)),
            ("c_n_pw", offset_of!(Params, c_n_pw)),
            ("c_t_pw", offset_of!(Params, c_t_pw)),
            ("replicas", offset_of!(Params, replicas)),
            ("replica_particles", offset_of!(Params, replica_particles)),
            ("_pad2", offset_of!(Params, _pad)),
            ("_pad3", offset_of!(Params, _pad) + 4),
        ],
    );
    check(
        &module,
        "BaseFrame",
        size_of::<BaseFrame>(),
        &[
            ("base_z", 0),
            ("base_vz", 4),
            ("base_z_lo", offset_of!(BaseFrame, base_z_lo)),
            ("base_az", offset_of!(BaseFrame, base_az)),
        ],
    );
    check(
        &module,
        "Control",
        // naga counts one element of the trailing runtime-sized array in the span
        size_of::<Control>() + size_of::<ReplicaControl>(),
        &[
            ("step", offset_of!(Control, step)),
            ("stale", offset_of!(Control, stale)),
            ("_reserved", offset_of!(Control, _reserved)),
            ("list_needed", offset_of!(Control, list_needed)),
            ("list_particle", offset_of!(Control, list_particle)),
            ("slot_needed", offset_of!(Control, slot_needed)),
            ("slot_particle", offset_of!(Control, slot_particle)),
            ("total", offset_of!(Control, total)),
            ("replica", size_of::<Control>()),
        ],
    );
    check(
        &module,
        "ReplicaControl",
        size_of::<ReplicaControl>(),
        &[
            ("max_moved", 0),
            ("stale", offset_of!(ReplicaControl, stale)),
        ],
    );
}

#[test]
fn shader_constants_match_the_rust_ones() {
    let module = validate("contacts", &source("contacts")).unwrap();
    let constant = |name: &str| -> u32 {
        let (_, c) = module
            .constants
            .iter()
            .find(|(_, c)| c.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("no const {name}"));
        match module.global_expressions[c.init] {
            naga::Expression::Literal(naga::Literal::U32(v)) => v,
            ref e => panic!("const {name} is {e:?}"),
        }
    };
    assert_eq!(constant("MAX_SLOTS") as usize, MAX_SLOTS);
    assert_eq!(constant("MAX_NEIGHBOURS") as usize, MAX_NEIGHBOURS);
    assert_eq!(constant("MAX_SPECIES") as usize, MAX_SPECIES);
    assert_eq!(constant("EMPTY"), EMPTY);
    assert_eq!(constant("WALL_ID"), WALL_ID);
}

#[test]
fn gas_structs_match_the_rust_layout() {
    use vibrobed::common::gas::{GasCell, GasParams};
    let module = validate("gas_solve", &source("gas_solve")).unwrap();
    check(
        &module,
        "GasParams",
        size_of::<GasParams>(),
        &[
            ("nx", offset_of!(GasParams, nx)),
            ("nz", offset_of!(GasParams, nz)),
            ("lid", offset_of!(GasParams, lid)),
            ("n_particles", offset_of!(GasParams, n_particles)),
            ("h", offset_of!(GasParams, h)),
            ("slab", offset_of!(GasParams, slab)),
            ("viscosity", offset_of!(GasParams, viscosity)),
            ("density", offset_of!(GasParams, density)),
            ("wen_yu_exponent", offset_of!(GasParams, wen_yu_exponent)),
            ("delta_t", offset_of!(GasParams, delta_t)),
            ("inflow", offset_of!(GasParams, inflow)),
            ("drag_scale", offset_of!(GasParams, drag_scale)),
            ("gravity", offset_of!(GasParams, gravity)),
            ("omega_sor", offset_of!(GasParams, omega_sor)),
            ("eps_min", offset_of!(GasParams, eps_min)),
            ("every", offset_of!(GasParams, every)),
            ("max_sweeps", offset_of!(GasParams, max_sweeps)),
            ("tolerance", offset_of!(GasParams, tolerance)),
            ("replicas", offset_of!(GasParams, replicas)),
        ],
    );
    check(
        &module,
        "GasCell",
        size_of::<GasCell>(),
        &[
            ("u", offset_of!(GasCell, u)),
            ("grad_p", offset_of!(GasCell, grad_p)),
            ("eps", offset_of!(GasCell, eps)),
            ("p", offset_of!(GasCell, p)),
            ("beta_s", offset_of!(GasCell, beta_s)),
            ("_pad", offset_of!(GasCell, _pad)),
        ],
    );
    check(
        &module,
        "Coef",
        size_of::<[f32; 5]>(),
        &[("w", 0), ("e", 4), ("s", 8), ("n", 12), ("diag", 16)],
    );
    check(
        &module,
        "Read",
        size_of::<[f32; 5]>(),
        &[("ux", 0), ("uz", 4), ("gx", 8), ("gz", 12), ("beta_s", 16)],
    );
    check(
        &module,
        "GasControl",
        size_of::<vibrobed::gpu::gas::GasControl>(),
        &[
            ("started", 0),
            ("sweeps", 4),
            ("residual", 8),
            ("solved", 12),
        ],
    );
}

#[test]
fn the_frame_drawing_shader_validates() {
    if let Err(e) = validate("draw", include_str!("../src/io/draw.wgsl")) {
        panic!("{e}");
    }
}

#[test]
fn the_fused_kernel_composes_and_validates_with_and_without_gas() {
    for gas in [false, true] {
        let src = vibrobed::gpu::fused::source(gas);
        if let Err(e) = vibrobed::gpu::shaders::validate("fused", &src) {
            panic!("gas {gas}: {e}");
        }
        let binds = vibrobed::gpu::bindings::bindings_in("fused", &src, "main");
        println!(
            "fused kernel (gas {gas}): {} lines, {} bindings, {} storage buffers",
            src.lines().count(),
            binds.len(),
            vibrobed::gpu::fused::storage_buffers(&src, &binds)
        );
    }
}
