//! The CPU's fast contact pass (each pair once, then a gather: core/src/cpu/pairs.rs) and its fused
//! tail (gather, gas force and integration in one sweep: core/src/cpu/tail.rs) give the bytes of
//! the per-side contact pass (the shader's shape, core/src/cpu/contacts.rs) and of the passes run
//! one after another.

use proptest::prelude::*;
use vibrobed::app::bench::{mixture_a, packed_fill};
use vibrobed::common::layout::Wall;
use vibrobed::common::layout::{Force, Slot, MAX_NEIGHBOURS, MAX_SLOTS};
use vibrobed::common::model::Model;
use vibrobed::common::passes::plan;
use vibrobed::cpu::contacts;
use vibrobed::cpu::engine::CpuEngine;
use vibrobed::cpu::law::{box_rejects, wall_boxes, ContactInputs};
use vibrobed::cpu::{pairs, CpuState};
use vibrobed::host::cpu::NATIVE;

/// Mixture A of 1000 particles (settled or shaken, in vacuum or with air) after `steps` steps.
fn bed(shaken: bool, air: bool, steps: u64) -> (Model, CpuState) {
    let mut model = mixture_a(1000, shaken);
    if air {
        model.scenario.gas.enabled = true;
        model = Model::new(&model.scenario);
    }
    let mut state = CpuEngine::new(&model, packed_fill(&model), &NATIVE).state;
    advance(&mut state, &model, 0, steps, true);
    (model, state)
}

/// `steps` steps from step `from`: `fused` with the CPU's own step, else the plan's passes
/// one after another with [`CpuState::run`].
fn advance(state: &mut CpuState, model: &Model, from: u64, steps: u64, fused: bool) {
    for k in from..from + steps {
        state.frame = model.frame(k);
        if fused {
            state.step();
        } else {
            for pass in plan(state.next_step()) {
                state.run(pass);
            }
            state.steps += 1;
        }
    }
}

/// The forces and the slots out of one contact pass on `state`: the per-side pass, or the
/// pair kernel and its gather.
fn contact_pass(state: &CpuState, by_pairs: bool) -> (Vec<Force>, Vec<Slot>, usize) {
    let s = state.duplicate();
    let boxes = wall_boxes(&s.walls);
    let inputs = ContactInputs {
        p: &s.params,
        frame: &s.frame,
        walls: &s.walls,
        wall_boxes: &boxes,
        particles: &s.particles,
        neighbours: &s.neighbours,
        neighbour_count: &s.neighbour_count,
        slots_in: &s.slots,
    };
    let mut forces = vec![Force::default(); s.particles.len()];
    let mut out = vec![Slot::default(); s.particles.len() * MAX_SLOTS];
    let mut touching = 0;
    if by_pairs {
        let mut p = pairs::Pairs::default();
        pairs::contacts(&NATIVE, &inputs, &mut p, &mut out, &mut forces, &s.overflow);
        touching = p.touching();
    } else {
        contacts::contacts(&NATIVE, &inputs, &mut out, &mut forces, &s.overflow);
    }
    (forces, out, touching)
}

fn same_contacts(state: &CpuState, what: &str) {
    let (f1, s1, _) = contact_pass(state, false);
    let (f2, s2, touching) = contact_pass(state, true);
    let lit: usize = f1.iter().filter(|f| f.force != [0.0, 0.0]).count();
    println!("{what}: {touching} touching pairs, {lit} particles with a force");
    assert!(touching > 0, "{what}: no contact to compare");
    let first = f1
        .iter()
        .zip(&f2)
        .position(|(a, b)| bytemuck::bytes_of(a) != bytemuck::bytes_of(b));
    assert!(
        first.is_none(),
        "{what}: forces differ first at particle {first:?}: {:?} against {:?}",
        first.map(|i| f1[i]),
        first.map(|i| f2[i])
    );
    assert!(
        bytemuck::cast_slice::<Slot, u8>(&s1) == bytemuck::cast_slice::<Slot, u8>(&s2),
        "{what}: slots differ"
    );
}

#[test]
fn each_pair_once_gives_the_per_side_contact_pass_bit_for_bit() {
    for (shaken, air) in [(false, false), (true, false), (true, true)] {
        let (model, mut state) = bed(shaken, air, 1500);
        for k in 0..6 {
            same_contacts(
                &state,
                &format!("shaken {shaken}, air {air}, step {}", 1500 + 500 * k),
            );
            advance(&mut state, &model, 1500 + 500 * k, 500, true);
        }
    }
}

/// Drops a particle i from its first partner's list: the pair is then listed by i alone, and
/// the pairs are built again at the next contact pass.
fn cut_one_list_short(state: &mut CpuState) {
    let n = state.particles.len();
    let i = (0..n).find(|&i| state.neighbour_count[i] > 2).unwrap();
    let j = state.neighbours[i * MAX_NEIGHBOURS] as usize;
    let list = &mut state.neighbours[j * MAX_NEIGHBOURS..(j + 1) * MAX_NEIGHBOURS];
    let m = state.neighbour_count[j] as usize;
    let at = list[..m].iter().position(|&k| k as usize == i).unwrap();
    list.copy_within(at + 1..m, at);
    state.neighbour_count[j] -= 1;
    state.pairs.fresh = false;
}

#[test]
fn a_list_cut_short_is_computed_from_its_own_side() {
    let (model, mut state) = bed(false, false, 4000);
    cut_one_list_short(&mut state);
    same_contacts(&state, "settled, one list cut short");
    // the CPU's step takes the unfused way then, and still gives the passes' bytes
    let mut by_passes = state.duplicate();
    state.frame = model.frame(4000);
    state.step();
    assert!(state.pairs.cut_short, "the cut-short list went unnoticed");
    by_passes.frame = model.frame(4000);
    for pass in plan(by_passes.next_step()) {
        by_passes.run(pass);
    }
    assert_eq!(
        bytemuck::cast_slice::<_, u8>(&state.particles),
        bytemuck::cast_slice::<_, u8>(&by_passes.particles)
    );
}

/// With a list cut short the team gathers inside its contact pass and adds the gas force
/// range by range (src/host/team/mod.rs): on uneven shares, a thread with a tenth of the
/// work and with the air on, its steps give the serial step's bytes. Mutation-checked: the
/// gathers of that branch skipping each range's last particle fail it.
#[test]
fn a_list_cut_short_on_the_team_with_uneven_shares_gives_the_serial_bytes() {
    for (air, shares) in [(false, [0.1, 0.9]), (true, [0.75, 0.25])] {
        let (model, mut state) = bed(false, air, 4000);
        cut_one_list_short(&mut state);
        let mut team = state.duplicate();
        // the step with the list cut short, then 29 more (past the next list build)
        for (k, steps) in [(4000u64, 1u64), (4001, 29)] {
            let frames: Vec<_> = (k..k + steps).map(|s| model.frame(s)).collect();
            for f in &frames {
                state.frame = *f;
                state.step();
            }
            team.team_shares = shares.to_vec();
            assert!(vibrobed::host::team::advance(&mut team, &frames, 2).is_none());
            println!(
                "air {air}, shares {shares:?}, steps {k} to {}: cut short: serial {}, team {}",
                k + steps,
                state.pairs.cut_short,
                team.pairs.cut_short
            );
            if k == 4000 {
                assert!(state.pairs.cut_short && team.pairs.cut_short);
            }
        }
        assert_eq!(
            bytemuck::cast_slice::<_, u8>(&state.particles),
            bytemuck::cast_slice::<_, u8>(&team.particles),
            "air {air}: particles"
        );
        assert_eq!(
            bytemuck::cast_slice::<_, u8>(&state.forces),
            bytemuck::cast_slice::<_, u8>(&team.forces),
            "air {air}: forces"
        );
        assert_eq!(
            bytemuck::cast_slice::<_, u8>(&state.slots),
            bytemuck::cast_slice::<_, u8>(&team.slots),
            "air {air}: slots"
        );
    }
}

#[test]
fn the_fused_tail_gives_the_passes_one_after_another() {
    for air in [false, true] {
        let (model, start) = bed(true, air, 100);
        let mut fused = start.duplicate();
        let mut passes = start.duplicate();
        advance(&mut fused, &model, 100, 3000, true);
        advance(&mut passes, &model, 100, 3000, false);
        println!(
            "air {air}: steps 100 to {}, fused and by passes, compared",
            fused.steps
        );
        assert!(
            bytemuck::cast_slice::<_, u8>(&fused.particles)
                == bytemuck::cast_slice::<_, u8>(&passes.particles),
            "air {air}: particles differ"
        );
        assert!(
            bytemuck::cast_slice::<_, u8>(&fused.forces)
                == bytemuck::cast_slice::<_, u8>(&passes.forces),
            "air {air}: forces differ"
        );
        assert!(
            bytemuck::cast_slice::<_, u8>(&fused.slots)
                == bytemuck::cast_slice::<_, u8>(&passes.slots),
            "air {air}: slots differ"
        );
    }
}

/// Whether a particle of radius `r` at `pc` lies inside the walls' interior rectangle, and
/// whether every wall's own bounding-box test rejects it: the wall loop's two tests.
fn inside_and_rejected(walls: &[Wall], pc: [f32; 2], r: f32) -> (bool, bool) {
    let boxes = wall_boxes(walls);
    let rejected = boxes.boxes.iter().all(|b| box_rejects(b, pc, r));
    (boxes.clear_of_all(pc, r), rejected)
}

#[test]
fn the_walls_interior_is_the_cell_inside_its_four_walls() {
    // the shipped cell of 25 mm x 50 mm with its lid, as the model lays its walls
    let model = mixture_a(1000, true);
    let state = CpuEngine::new(&model, packed_fill(&model), &NATIVE).state;
    let interior = wall_boxes(&state.walls).interior;
    println!("walls {:?}: interior {interior:?} m", state.walls);
    let (w, h) = (
        model.scenario.container.width as f32,
        model.scenario.container.height as f32,
    );
    assert_eq!(interior, [0.0, w, 0.0, h], "the interior is the cell");
    let r = 250e-6;
    // the centre is inside, a particle touching the floor or a side wall is not
    assert_eq!(
        inside_and_rejected(&state.walls, [0.5 * w, 0.5 * h], r),
        (true, true)
    );
    assert_eq!(
        inside_and_rejected(&state.walls, [0.5 * w, 0.9 * r], r),
        (false, false)
    );
    assert_eq!(
        inside_and_rejected(&state.walls, [w - 0.9 * r, 0.5 * h], r),
        (false, false)
    );
}

proptest! {
    /// Inside the walls' interior rectangle every wall's bounding box rejects the particle,
    /// for any walls: the one test the wall loop makes first decides as all of theirs.
    #[test]
    fn inside_the_walls_interior_every_wall_rejects(
        ends in proptest::collection::vec(
            (-0.05f32..0.05, -0.05f32..0.05, -0.05f32..0.05, -0.05f32..0.05), 0..7),
        box_walls in any::<bool>(),
        points in proptest::collection::vec((-0.06f32..0.06, -0.06f32..0.06, 1e-5f32..5e-3), 64),
    ) {
        let mut walls: Vec<Wall> = ends.iter().map(|&(ax, az, bx, bz)| Wall { a: [ax, az], b: [bx, bz] }).collect();
        if box_walls {
            let (w, h) = (0.025, 0.05);
            for (a, b) in [([0.0, 0.0], [w, 0.0]), ([0.0, 0.0], [0.0, h]), ([w, 0.0], [w, h]), ([0.0, h], [w, h])] {
                walls.push(Wall { a, b });
            }
        }
        for &(x, z, r) in &points {
            let (inside, rejected) = inside_and_rejected(&walls, [x, z], r);
            prop_assert!(!inside || rejected, "inside at ({x}, {z}) r {r} but a wall's box takes it");
        }
    }
}
