//! (For the tests: tests/gpu.rs and tests/coupling.rs.) Cross-checking the shaders against their CPU mirrors, pass by pass: the same input state
//! goes to both, each runs one pass, and the outputs are compared — exactly for the integer
//! passes, within stated float tolerances for the others. [`hybrid`] runs the CPU up to a
//! pass and the GPU from it on, which finds the first pass that disagrees.
#![allow(dead_code)]

use std::sync::atomic::Ordering::Relaxed;
use vibrobed::common::layout::{EMPTY, MAX_NEIGHBOURS, MAX_SLOTS};
use vibrobed::common::passes::{Pass, DEM};
use vibrobed::cpu::contacts::for_each_contact;
use vibrobed::cpu::law::ContactInputs;
use vibrobed::cpu::CpuState;
use vibrobed::gpu::engine::GpuEngine;

/// Relative tolerance for float outputs.
pub const REL: f64 = 1e-5;

/// Float tolerances: relative [`REL`] plus an absolute floor, each in the unit of the value.
#[derive(Debug, Clone, Copy)]
pub struct Floors {
    /// N: a millionth of the lightest particle's weight.
    pub force: f64,
    /// N·m: that force on the smallest radius.
    pub torque: f64,
    /// m: for tangential springs, positions.
    pub length: f64,
    /// m/s.
    pub speed: f64,
}

impl Floors {
    pub fn for_state(s: &CpuState) -> Floors {
        let p = &s.params;
        let k = (p.n_species as usize).max(1);
        let m_min = p.species[..k]
            .iter()
            .map(|x| x.mass)
            .fold(f32::INFINITY, f32::min) as f64;
        let r_min = p.species[..k]
            .iter()
            .map(|x| x.radius)
            .fold(f32::INFINITY, f32::min) as f64;
        let force = 1e-6 * m_min * p.gravity.max(9.8) as f64;
        Floors {
            force,
            torque: force * r_min,
            length: 1e-7 * r_min,
            speed: 1e-7,
        }
    }
}

fn close(a: f32, b: f32, floor: f64) -> bool {
    let (a, b) = (a as f64, b as f64);
    (a - b).abs() <= REL * b.abs() + floor
}

/// Compares the outputs of `pass` (GPU state `g` against CPU state `c`); the error names the
/// pass, the first offending index and both values.
pub fn compare(pass: Pass, c: &CpuState, g: &CpuState) -> Result<(), String> {
    let f = Floors::for_state(c);
    let name = pass.name();
    let n = c.particles.len();
    match pass {
        Pass::Count => {
            if let Some(i) = (0..n).find(|&i| c.cell_of[i] != g.cell_of[i]) {
                return Err(format!(
                    "{name}: cell of particle {i}: cpu {} gpu {}",
                    c.cell_of[i], g.cell_of[i]
                ));
            }
            for (k, (a, b)) in c.cell_count.iter().zip(&g.cell_count).enumerate() {
                if a.load(Relaxed) != b.load(Relaxed) {
                    return Err(format!(
                        "{name}: count of cell {k}: cpu {} gpu {}",
                        a.load(Relaxed),
                        b.load(Relaxed)
                    ));
                }
            }
        }
        Pass::Scan => {
            if let Some(k) = (0..c.cell_start.len()).find(|&k| c.cell_start[k] != g.cell_start[k]) {
                return Err(format!(
                    "{name}: start of cell {k}: cpu {} gpu {}",
                    c.cell_start[k], g.cell_start[k]
                ));
            }
        }
        Pass::Scatter => {
            for k in 0..c.cell_start.len() - 1 {
                let r = c.cell_start[k] as usize..c.cell_start[k + 1] as usize;
                let (mut a, mut b) = (c.sorted[r.clone()].to_vec(), g.sorted[r].to_vec());
                a.sort_unstable();
                b.sort_unstable();
                if a != b {
                    return Err(format!("{name}: ids in cell {k}: cpu {a:?} gpu {b:?}"));
                }
            }
        }
        Pass::SortCells => {
            if let Some(k) = (0..n).find(|&k| c.sorted[k] != g.sorted[k]) {
                return Err(format!(
                    "{name}: sorted[{k}]: cpu {} gpu {}",
                    c.sorted[k], g.sorted[k]
                ));
            }
            if let Some(k) = (0..g.cell_count.len()).find(|&k| {
                g.cell_count[k].load(Relaxed) != 0 || g.cell_cursor[k].load(Relaxed) != 0
            }) {
                return Err(format!(
                    "{name}: cell {k}: count and cursor not left at zero"
                ));
            }
        }
        Pass::Neighbours => {
            for i in 0..n {
                let m = c.neighbour_count[i] as usize;
                let l = i * MAX_NEIGHBOURS;
                if g.neighbour_count[i] as usize != m
                    || c.neighbours[l..l + m] != g.neighbours[l..l + m]
                {
                    return Err(format!(
                        "{name}: list of particle {i}: cpu {:?} gpu {:?}",
                        &c.neighbours[l..l + m],
                        &g.neighbours[l..l + g.neighbour_count[i] as usize]
                    ));
                }
                if c.built_at[i] != g.built_at[i] {
                    return Err(format!(
                        "{name}: built_at of particle {i}: cpu {:?} gpu {:?}",
                        c.built_at[i], g.built_at[i]
                    ));
                }
            }
        }
        Pass::Contacts => {
            for i in 0..n {
                let (a, b) = (c.forces[i], g.forces[i]);
                // the net force is a sum of contact forces that may nearly cancel (a particle
                // under a column of others): its rounding scales with the terms, so the
                // tolerance is relative to the sum of their magnitudes
                let (scale, torque_scale) = contact_scales(c, i);
                let diff =
                    ((b.force[0] - a.force[0]) as f64).hypot((b.force[1] - a.force[1]) as f64);
                let ok = diff <= REL * scale + f.force
                    && ((b.base_fz - a.base_fz) as f64).abs() <= REL * scale + f.force
                    && ((b.torque - a.torque) as f64).abs() <= REL * torque_scale + f.torque;
                if !ok {
                    return Err(format!(
                        "{name}: force on particle {i}: cpu {a:?} gpu {b:?} (tolerance {REL} of Σ|F| = {scale:.3e} N \
                         plus {:.3e} N; {REL} of Σ|M| = {torque_scale:.3e} N·m plus {:.3e} N·m)",
                        f.force, f.torque
                    ));
                }
                // the new history is what the pass wrote: `slots` after the CPU's swap
                for k in 0..MAX_SLOTS {
                    let (x, y) = (c.slots[i * MAX_SLOTS + k], g.slots[i * MAX_SLOTS + k]);
                    if x.partner != y.partner || !close(y.delta_t, x.delta_t, f.length) {
                        return Err(format!(
                            "{name}: history slot {k} of particle {i}: cpu {x:?} gpu {y:?}"
                        ));
                    }
                    if x.partner == EMPTY {
                        break;
                    }
                }
            }
            let (a, b) = (c.overflow[0].load(Relaxed), g.overflow[0].load(Relaxed));
            if a != b {
                return Err(format!("{name}: overflow flag: cpu {a} gpu {b}"));
            }
        }
        Pass::Integrate => {
            for i in 0..n {
                let (a, b) = (c.particles[i], g.particles[i]);
                // positions to 1e-15 m: the two-part position must keep its low part
                let (x, y) = (a.centre(), b.centre());
                let ok = (0..2)
                    .all(|k| (x[k] - y[k]).abs() <= 1e-15 && close(b.vel[k], a.vel[k], f.speed))
                    && close(b.omega, a.omega, f.speed / a.radius as f64)
                    && close(b.angle, a.angle, 1e-7);
                if !ok {
                    return Err(format!("{name}: particle {i}: cpu {a:?} gpu {b:?}"));
                }
            }
            let (a, b) = (
                f32::from_bits(c.max_moved.load(Relaxed)),
                f32::from_bits(g.max_moved.load(Relaxed)),
            );
            if !close(b, a, f.length * f.length) {
                return Err(format!(
                    "{name}: largest displacement²: cpu {a:e} gpu {b:e}"
                ));
            }
        }
        // the rest are the gas's
        gas => return compare_gas(gas, c, g),
    }
    Ok(())
}

/// Float tolerance of the gas passes, relative to the largest magnitude of each field (the
/// pressure solve stops on a residual, so its fields agree to about its tolerance).
pub const GAS_REL: f64 = 1e-4;

fn close_field(name: &str, pass: &str, a: &[f32], b: &[f32], rel: f64) -> Result<(), String> {
    if a.len() != b.len() {
        return Err(format!(
            "{pass}: {name}: {} values on the cpu, {} on the gpu",
            a.len(),
            b.len()
        ));
    }
    let scale = a.iter().map(|x| x.abs() as f64).fold(0.0, f64::max);
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        // written so that a NaN on either side fails (unless both hold the same bits)
        let agree = x.to_bits() == y.to_bits() || ((x - y) as f64).abs() <= rel * scale + 1e-30;
        if !agree {
            return Err(format!("{pass}: {name}[{k}]: cpu {x:e} gpu {y:e} (tolerance {rel} of max |{name}| = {scale:.3e})"));
        }
    }
    Ok(())
}

/// The fields gas_cells writes, each on its own: u (both components), ∇p (both), ε, p and
/// β/(1 − ε). Each is compared at [`GAS_REL`] of its own largest magnitude: one scale for all
/// would be β's (~1.4e4 in a packed bed), under which any u (≤ 0.3 m/s), ε (≤ 1) or p (to
/// ±1.4 Pa) passes whatever the shader writes.
pub fn cell_fields(s: &vibrobed::cpu::gas::GasState) -> [(&'static str, Vec<f32>); 5] {
    let c = &s.cells;
    [
        ("cells.u", c.iter().flat_map(|x| x.u).collect()),
        ("cells.grad_p", c.iter().flat_map(|x| x.grad_p).collect()),
        ("cells.eps", c.iter().map(|x| x.eps).collect()),
        ("cells.p", c.iter().map(|x| x.p).collect()),
        ("cells.beta_s", c.iter().map(|x| x.beta_s).collect()),
    ]
}

/// What gas_drag leaves each particle reading, each field on its own (as [`cell_fields`]): u,
/// ∇p and β/(1 − ε).
pub fn read_fields(s: &vibrobed::cpu::gas::GasState) -> [(&'static str, Vec<f32>); 3] {
    let r = &s.at_particles;
    [
        ("reads.u", r.iter().flat_map(|x| [x[0], x[1]]).collect()),
        (
            "reads.grad_p",
            r.iter().flat_map(|x| [x[2], x[3]]).collect(),
        ),
        ("reads.beta_s", r.iter().map(|x| x[4]).collect()),
    ]
}

/// The largest |b − a| of a field over its largest |a| (what [`close_field`] holds to its
/// `rel`), and that largest |a|.
pub fn field_error(a: &[f32], b: &[f32]) -> (f64, f64) {
    let scale = a.iter().map(|x| x.abs() as f64).fold(0.0, f64::max);
    let worst = a
        .iter()
        .zip(b)
        .map(|(x, y)| ((x - y) as f64).abs())
        .map(|d| if d.is_nan() { f64::INFINITY } else { d })
        .fold(0.0, f64::max);
    (worst / scale.max(1e-30), scale)
}

fn compare_gas(pass: Pass, c: &CpuState, g: &CpuState) -> Result<(), String> {
    let (Some(a), Some(b)) = (&c.gas, &g.gas) else {
        return Ok(());
    };
    let name = pass.name();
    match pass {
        Pass::GasDeposit => {
            // fixed-point sums are exact and order-independent, but each contribution is
            // rounded from an f32 product, and the GPU's division need not be correctly
            // rounded: a cell may differ by a unit per contribution (of 2^29 per unit volume)
            let units = 4 * c.particles.len() as i64 + 4;
            for (k, (x, y)) in a.vol.iter().zip(&b.vol).enumerate() {
                if (x.load(Relaxed) as i64 - y.load(Relaxed) as i64).abs() > units {
                    return Err(format!(
                        "{name}: volume of cell {k}: cpu {} gpu {}",
                        x.load(Relaxed),
                        y.load(Relaxed)
                    ));
                }
            }
        }
        Pass::GasFields => {
            close_field("eps", name, &a.eps, &b.eps, 1e-6)?;
        }
        Pass::GasBeta => {
            // each term keeps its f32 precision in the (hi, lo) sums; the GPU's products and
            // divisions need not be correctly rounded
            let drag = |s: &vibrobed::cpu::gas::GasState| {
                (0..s.g.n_cells())
                    .flat_map(|c| s.cell_drag(c))
                    .collect::<Vec<f32>>()
            };
            close_field("drag", name, &drag(a), &drag(b), 1e-5)?;
            let beta = |s: &vibrobed::cpu::gas::GasState| {
                s.at_particles.iter().map(|x| x[4]).collect::<Vec<f32>>()
            };
            close_field("beta", name, &beta(a), &beta(b), 1e-5)?;
        }
        Pass::GasPredict => {
            close_field("fx", name, &a.fx, &b.fx, GAS_REL)?;
            close_field("fz", name, &a.fz, &b.fz, GAS_REL)?;
            close_field("kx", name, &a.kx, &b.kx, GAS_REL)?;
            close_field("kz", name, &a.kz, &b.kz, GAS_REL)?;
        }
        Pass::GasRhs => {
            let coef = |s: &vibrobed::cpu::gas::GasState| {
                s.coef
                    .iter()
                    .flat_map(|x| x.iter().copied())
                    .collect::<Vec<f32>>()
            };
            close_field("coef", name, &coef(a), &coef(b), GAS_REL)?;
            close_field("rhs", name, &a.rhs, &b.rhs, GAS_REL)?;
        }
        Pass::GasSolve => {
            close_field("p", name, &a.p, &b.p, 1e-3)?;
            if b.residual >= a.g.tolerance && b.sweeps < 10 * a.g.max_sweeps {
                return Err(format!(
                    "{name}: gpu residual {} after {} sweeps (cpu {} after {})",
                    b.residual, b.sweeps, a.residual, a.sweeps
                ));
            }
        }
        Pass::GasCorrect => {
            close_field("ux", name, &a.ux, &b.ux, GAS_REL)?;
            close_field("uz", name, &a.uz, &b.uz, GAS_REL)?;
        }
        Pass::GasCells => {
            for ((field, x), (_, y)) in cell_fields(a).into_iter().zip(cell_fields(b)) {
                close_field(field, name, &x, &y, GAS_REL)?;
            }
        }
        Pass::GasDrag => {
            for ((field, x), (_, y)) in read_fields(a).into_iter().zip(read_fields(b)) {
                close_field(field, name, &x, &y, GAS_REL)?;
            }
        }
        Pass::GasForce => {
            let f = |s: &CpuState| s.forces.iter().flat_map(|x| x.force).collect::<Vec<f32>>();
            close_field("force", name, &f(c), &f(g), 1e-5)?;
        }
        _ => {}
    }
    Ok(())
}

/// Σ(|F_N| + T) over the contacts of particle `i`, N, and Σ(R T + |M_roll|), N·m, from the
/// state before the contact pass (whose history is `slots_next` after the CPU's swap). T is the
/// size of the terms the tangential force is computed from: |F_T|, the old spring K_T|δ_T,old|,
/// and the stretch and dashpot (K_T Δt + C_T)(|v_rel| + |spin|) — the tangential slip is a
/// difference of products of the relative velocity's size, so a contact that slips little
/// rounds with that size, not with its small F_T.
fn contact_scales(c: &CpuState, i: usize) -> (f64, f64) {
    let (mut f, mut m) = (0.0f64, 0.0f64);
    let me = c.particles[i];
    let r = me.radius as f64;
    let sp = me.species as usize;
    let dt = c.params.delta_t as f64;
    let inputs = ContactInputs {
        p: &c.params,
        frame: &c.frame,
        walls: &c.walls,
        wall_boxes: &vibrobed::cpu::law::wall_boxes(&c.walls),
        particles: &c.particles,
        neighbours: &c.neighbours,
        neighbour_count: &c.neighbour_count,
        slots_in: &c.slots_next,
    };
    for_each_contact(&inputs, i, |partner, _, k| {
        let (law, c_t, v_rel, spin) = if partner >= vibrobed::common::layout::WALL_ID {
            (
                &c.params.wall,
                c.params.c_t_pw[sp],
                [me.vel[0], me.vel[1] - c.frame.base_vz],
                me.radius * me.omega,
            )
        } else {
            let o = c.particles[partner as usize];
            (
                &c.params.particle,
                c.params.c_t_pp[sp * vibrobed::common::layout::MAX_SPECIES + o.species as usize],
                [me.vel[0] - o.vel[0], me.vel[1] - o.vel[1]],
                me.radius * me.omega + o.radius * o.omega,
            )
        };
        let old = c.slots_next[i * MAX_SLOTS..(i + 1) * MAX_SLOTS]
            .iter()
            .find(|s| s.partner == partner)
            .map_or(0.0, |s| s.delta_t as f64);
        let speed = (v_rel[0] as f64).hypot(v_rel[1] as f64) + (spin as f64).abs();
        let k_t = law.k_t as f64;
        let t = (k.f_t as f64).abs() + k_t * old.abs() + (k_t * dt + c_t as f64) * speed;
        f += (k.f_n as f64).abs() + t;
        m += r * t + (k.torque_roll as f64).abs();
    });
    (f, m)
}

/// A copy of a CPU state (the atomics by value).
pub fn clone_state(s: &CpuState) -> CpuState {
    s.duplicate()
}

/// A copy of a gas state (the atomics by value).
pub fn clone_gas(s: &vibrobed::cpu::gas::GasState) -> vibrobed::cpu::gas::GasState {
    s.duplicate()
}

/// One step's passes, each run on both from the CPU's state before it; stops at the first
/// pass that disagrees. `cpu` ends after the step.
pub fn each_pass(gpu: &mut GpuEngine, cpu: &mut CpuState, passes: &[Pass]) -> Result<(), String> {
    for &pass in passes {
        gpu.upload_begun(cpu);
        gpu.run_passes(&[pass]);
        cpu.run(pass);
        let mut g = clone_state(cpu);
        gpu.download(&mut g);
        compare(pass, cpu, &g)?;
    }
    Ok(())
}

/// [`each_pass`] on an ensemble: one CPU state per replica (the same step count), each pass
/// run on the GPU for all replicas at once and on the CPU for each replica's own state, from
/// the CPU's states before it. As in a step, the list build runs only for the replicas whose
/// lists are stale, and only their build outputs are compared (the others must keep their
/// lists). Stops at the first pass and replica that disagree; `cpus` end after the step.
pub fn each_pass_replicas(
    gpu: &mut GpuEngine,
    cpus: &mut [CpuState],
    passes: &[Pass],
) -> Result<(), String> {
    let stale: Vec<bool> = cpus.iter().map(|c| c.lists_stale()).collect();
    for &pass in passes {
        let build = vibrobed::common::passes::BUILD.contains(&pass);
        gpu.upload_replicas(cpus, true);
        gpu.run_passes(&[pass]);
        for (c, &st) in cpus.iter_mut().zip(&stale) {
            if st || !build {
                c.run(pass);
            }
        }
        let mut g: Vec<CpuState> = cpus.iter().map(clone_state).collect();
        gpu.download_replicas(&mut g);
        for (r, (c, g)) in cpus.iter().zip(&g).enumerate() {
            let skip = build && !stale[r] && !matches!(pass, Pass::Count | Pass::Neighbours);
            if !skip {
                compare(pass, c, g).map_err(|e| format!("replica {r}: {e}"))?;
            }
        }
    }
    Ok(())
}

/// Runs the CPU for the passes before `k` and the GPU for the rest of the step, and returns
/// the GPU's state at the end.
pub fn hybrid(gpu: &mut GpuEngine, start: &CpuState, k: usize) -> CpuState {
    let mut cpu = clone_state(start);
    for &p in &DEM[..k] {
        cpu.run(p);
    }
    gpu.upload_begun(&cpu);
    gpu.run_passes(&DEM[k..]);
    let mut g = clone_state(&cpu);
    gpu.download(&mut g);
    g
}

/// The first pass whose GPU run makes a step disagree with the CPU's: scanning the splits
/// from the end, the first k at which CPU-up-to-k then GPU disagrees (while CPU-up-to-(k+1)
/// then GPU agreed) names pass k. None when every split agrees (compared on the step's end:
/// forces, history and particles). `start` must be at a step that rebuilds the lists.
pub fn first_disagreeing_pass(gpu: &mut GpuEngine, start: &CpuState) -> Option<(Pass, String)> {
    assert!(
        start.lists_stale(),
        "the cross-check starts at a step that rebuilds the lists"
    );
    let mut reference = clone_state(start);
    for p in DEM {
        reference.run(p);
    }
    for k in (0..DEM.len()).rev() {
        let g = hybrid(gpu, start, k);
        let verdict = compare(Pass::Contacts, &reference, &g)
            .and_then(|_| compare(Pass::Integrate, &reference, &g));
        if let Err(e) = verdict {
            return Some((DEM[k], e));
        }
    }
    None
}
