//! The shaders without a device: every WGSL file parses and validates with naga, and the
//! records they share have the Rust layout byte for byte.

use std::mem::{offset_of, size_of};
use vibrobed::gpu::shaders::{source, struct_layout, validate, SHADERS};
use vibrobed::layout::*;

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
        ],
    );
    check(
        &module,
        "Frame",
        size_of::<Frame>(),
        &[
            ("base_z", 0),
            ("base_vz", 4),
            ("base_z_lo", offset_of!(Frame, base_z_lo)),
            ("base_az", offset_of!(Frame, base_az)),
        ],
    );
    check(
        &module,
        "Control",
        size_of::<Control>(),
        &[
            ("step", offset_of!(Control, step)),
            ("stale", offset_of!(Control, stale)),
            ("max_moved", offset_of!(Control, max_moved)),
            ("list_needed", offset_of!(Control, list_needed)),
            ("list_particle", offset_of!(Control, list_particle)),
            ("slot_needed", offset_of!(Control, slot_needed)),
            ("slot_particle", offset_of!(Control, slot_particle)),
            ("total", offset_of!(Control, total)),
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
