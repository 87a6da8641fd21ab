//! The checks that need the derived model (the fill's area, grid budgets, the step, what the
//! engine computes in f32) and the projected output.

use super::validate::{Checker, Num};
use super::*;
use crate::common::cadence::Cadence;
use crate::common::model::Model;
use crate::common::model::C_DEFAULT;
use crate::common::model::G;
use crate::common::motion::cycles_since;

impl Scenario {
    /// The checks of [`Scenario::validate`] that need the derived model (once every field is
    /// sane on its own).
    pub(super) fn check_model(&self, v: &mut Checker) {
        // Checks that need the derived model: only once the basic values are sane.
        if v.errors.is_empty() {
            self.check_fit(v);
            self.check_step_limit(v);
            self.check_grids(v);
            self.check_derived(v);
        }
        if v.errors.is_empty() {
            self.check_step_length(v);
        }
    }

    /// The particles fit the container at a loose packing, each is smaller than it, and the
    /// tracer's species has particles.
    fn check_fit(&self, v: &mut Checker) {
        let c = &self.container;
        let counts = self.species_counts();
        let area: f64 = self
            .species
            .iter()
            .zip(&counts)
            .map(|(s, &n)| n as f64 * std::f64::consts::PI * s.diameter * s.diameter / 4.0)
            .sum();
        let capacity =
            LOOSE_PACKING * c.width * (self.particles.x_max - self.particles.x_min) * c.height;
        if area > capacity {
            v.fail(
                "particles.count",
                self.particles.count,
                &format!(
                    "more particles than fit the container at a loose packing: they cover {:.3e} m² \
                     but {} × the fill's width × height = {:.3e} m²",
                    area, LOOSE_PACKING, capacity
                ),
            );
        }
        let d_max = self.d_max();
        if d_max >= c.width || d_max >= c.height {
            v.fail(
                "species[].diameter",
                d_max,
                "a particle must be smaller than the container",
            );
        }
        if let Some(tr) = &self.tracer {
            let k = self.tracer_species(tr);
            if counts[k] == 0 {
                v.fail(
                    "tracer.species",
                    format!("{:?}", self.species[k].name),
                    "that species has no particles at this count",
                );
            }
        }
    }

    /// A Δt given is within the stability limit.
    fn check_step_limit(&self, v: &mut Checker) {
        let t = &self.time;
        if let Some(dt) = t.delta_t {
            let limit = C_MAX * self.time_scale();
            if dt > limit {
                v.fail(
                    "time.delta_t",
                    Num(dt),
                    &format!(
                        "above the stability limit {:.4e} s (= {} √(m_min/K_max); the contact time is {:.4e} s)",
                        limit,
                        C_MAX,
                        self.contact_time_min()
                    ),
                );
            }
        }
    }

    /// The grids a step can afford: the neighbour grid of one diameter, the gas grid.
    fn check_grids(&self, v: &mut Checker) {
        let c = &self.container;
        let d_max = self.d_max();
        let n = self.particles.count as f64;
        let cells = (c.width / d_max) * (c.height / d_max);
        let budget = MAX_GRID_CELLS.min(GRID_CELLS_FREE.max(GRID_CELLS_PER_PARTICLE * n));
        if cells > budget {
            v.fail(
                "container.width",
                format!("{} m (height {} m)", c.width, c.height),
                &format!(
                    "the container is {:.3e} × {:.3e} diameters ({cells:.3e} cells of one diameter) \
                     for {n} particles; the budget is {budget:.3e} cells (at most 2^24, and above \
                     2^20 at most {GRID_CELLS_PER_PARTICLE} per particle): a step visits every cell, \
                     so a container mostly empty runs for a long time doing nothing",
                    c.width / d_max,
                    c.height / d_max
                ),
            );
        }
        if self.gas.enabled {
            let h = self.gas_cell();
            let largest = (c.width * c.height / MIN_GAS_CELLS).sqrt();
            if h > largest {
                let given = if self.gas.cell_size.is_some() {
                    String::new()
                } else {
                    " (unset: 4 × the largest diameter)".to_string()
                };
                v.fail(
                    "gas.cell_size",
                    format!("{}{given}", Num(h)),
                    &format!(
                        "a gas cell larger than a quarter of the container ({} m × {} m): the \
                         grid would be {} × {} cells; at most {:.4e} m (a cell of at most \
                         1/{MIN_GAS_CELLS} of the container's area)",
                        Num(c.width),
                        Num(c.height),
                        self.gas_grid().0,
                        self.gas_grid().1,
                        largest
                    ),
                );
            }
            let gas_cells = self.gas_grid().0 * self.gas_grid().1;
            let budget = MAX_GAS_CELLS.min(262_144f64.max(64.0 * n));
            if gas_cells > budget {
                v.fail(
                    "gas.cell_size",
                    h,
                    &format!(
                        "{gas_cells:.3e} gas cells for {n} particles; the budget is {budget:.3e} \
                         (at most {MAX_GAS_CELLS:.0e}, and above 2^18 at most 64 per particle)"
                    ),
                );
            }
        }
    }

    /// The step is not far below the contact time (it only burns time, and a tiny one
    /// underflows), and the run takes at most [`MAX_STEPS`] of them.
    fn check_step_length(&self, v: &mut Checker) {
        let t = &self.time;
        let scale = self.time_scale();
        let dt = t.delta_t.unwrap_or(t.c.unwrap_or(C_DEFAULT) * scale);
        let field = if t.delta_t.is_some() {
            "time.delta_t"
        } else {
            "time.c"
        };
        let value = t.delta_t.or(t.c).unwrap_or(C_DEFAULT);
        if !(dt > 0.0 && dt >= C_MIN * scale) {
            v.fail(
                field,
                Num(value),
                &format!(
                    "a step of {dt:.4e} s is below {C_MIN} √(m_min/K_max) = {:.4e} s, far shorter than accuracy needs",
                    C_MIN * scale
                ),
            );
        } else if dt > 0.0 && t.duration / dt > MAX_STEPS {
            // a step below a nanosecond is the stiffness's doing, not the duration's
            let (k_field, k) = self.stiffest();
            let (field, value) = if dt < 1e-9 {
                (k_field.clone(), k)
            } else {
                ("time.duration".to_string(), t.duration)
            };
            v.fail(
                &field,
                Num(value),
                &format!(
                    "time.duration = {} s would take {:.3e} steps of Δt = {dt:.4e} s (Δt = c·√(m_min/K_max), \
                     K_max = {k:e} N/m from {k_field}); at most {MAX_STEPS:.0e} steps in one run",
                    t.duration,
                    t.duration / dt
                ),
            );
        }
    }

    /// The checks on quantities derived from several fields (only run once every field is
    /// sane on its own): what the engine computes in f32, the step against the base's period,
    /// the snapshot cadence, the gas solve's tolerance.
    fn check_derived(&self, v: &mut Checker) {
        let m = Model::new(self);
        for (k, sp) in self.species.iter().enumerate() {
            let field = format!("species[{k}].density");
            let r = sp.diameter / 2.0;
            v.derived(
                &field,
                sp.density,
                "a particle mass (kg)",
                m.masses[k],
                false,
            );
            v.derived(
                &field,
                sp.density,
                "a moment of inertia (kg·m²)",
                0.4 * m.masses[k] * r * r,
                false,
            );
        }
        for (name, law) in [
            ("contact.particle", &self.contact.particle),
            ("contact.wall", &self.contact.wall),
        ] {
            let gamma = law.gamma();
            for (a, ma) in m.masses.iter().enumerate() {
                let m_ij = if name == "contact.wall" {
                    *ma
                } else {
                    m.masses
                        .iter()
                        .map(|mb| ma * mb / (ma + mb))
                        .fold(f64::MAX, f64::min)
                };
                let what = format!("a damping coefficient 2γ√(m·K) (kg/s) for species {a}");
                v.derived(
                    &format!("{name}.k_n"),
                    law.k_n,
                    &what,
                    2.0 * gamma * (m_ij * law.k_n.max(law.k_t)).sqrt(),
                    true,
                );
            }
        }
        let field = if self.vibration.amplitude.is_some() {
            "vibration.amplitude"
        } else {
            "vibration.gamma"
        };
        let value = self
            .vibration
            .amplitude
            .or(self.vibration.gamma)
            .unwrap_or(0.0);
        v.derived(field, value, "an amplitude A (m)", m.amplitude, true);
        v.derived(
            field,
            value,
            "a peak base speed Aω (m/s)",
            m.amplitude * m.omega,
            true,
        );
        if let Some(g) = m.gas {
            v.derived(
                "gas.viscosity",
                self.gas.viscosity,
                "a drag scale 2^30/β_ref (m³·s/kg)",
                g.drag_scale as f64,
                false,
            );
        }
        self.check_step_fits(v, &m);
    }

    /// The step `m` derives fits the base's period and the snapshots' interval, and the gas
    /// solve's tolerance is one its f32 resolves.
    fn check_step_fits(&self, v: &mut Checker, m: &Model) {
        let dt = m.delta_t;
        if dt as f32 <= 0.0 || dt.is_nan() {
            return; // the step checks below say why
        }
        let per_period = 1.0 / (self.vibration.frequency * dt);
        if per_period < MIN_STEPS_PER_PERIOD {
            v.fail(
                "vibration.frequency",
                Num(self.vibration.frequency),
                &format!(
                    "a base period of {:.4e} s is {per_period:.3} steps of Δt = {dt:.4e} s; at least \
                     {MIN_STEPS_PER_PERIOD} steps per period are needed, so at this Δt f ≤ {:.4e} Hz",
                    1.0 / self.vibration.frequency,
                    1.0 / (MIN_STEPS_PER_PERIOD * dt)
                ),
            );
        }
        let snap = self.output.snapshot_interval;
        if self.output.snapshots && snap < MIN_SNAPSHOT_STEPS * dt {
            v.fail(
                "output.snapshot_interval",
                Num(snap),
                &format!(
                    "shorter than {MIN_SNAPSHOT_STEPS} steps (Δt = {dt:.4e} s): give at least {:.4e} s, \
                     or set output.snapshots = false",
                    MIN_SNAPSHOT_STEPS * dt
                ),
            );
        }
        if self.gas.enabled {
            let h = m.gas.map_or(1.0, |g| g.h[0].min(g.h[1]) as f64);
            let u = m.amplitude * m.omega + (G * h).sqrt();
            let floor = RESIDUAL_RESOLUTION * u / h;
            if self.gas.tolerance < floor {
                v.fail(
                    "gas.tolerance",
                    Num(self.gas.tolerance),
                    &format!(
                        "below what the f32 gas solve resolves: {RESIDUAL_RESOLUTION:e} × U/h = {floor:.3e} 1/s \
                         (U = Aω + √(g h) = {u:.3e} m/s, h = {h:.3e} m, the gas cell); give at least that"
                    ),
                );
            }
        }
    }

    /// The field that sets K_max of Δt = c·√(m_min/K_max), and its value.
    pub fn stiffest(&self) -> (String, f64) {
        let mut best = (
            String::from("contact.particle.k_n"),
            self.contact.particle.k_n,
        );
        for (name, law) in [
            ("contact.particle", &self.contact.particle),
            ("contact.wall", &self.contact.wall),
        ] {
            for (k, x) in [("k_n", law.k_n), ("k_t", law.k_t)] {
                if x > best.1 {
                    best = (format!("{name}.{k}"), x);
                }
            }
        }
        best
    }

    /// About how many bytes a run's outputs take: snapshots (and their gas grids), strobe
    /// snapshots, series rows; with the counts of snapshots and rows.
    pub fn projected_output(&self) -> (f64, u64, u64) {
        let m = Model::new(self);
        let o = &self.output;
        // the records of sim::Cadence: every so many steps from the first, and at the last
        let c = Cadence::new(&m);
        let snaps = if o.snapshots {
            c.total.div_ceil(c.snap_every) + 1 - c.snap_skipped.is_some() as u64
        } else {
            0
        };
        let rows = if o.series {
            c.total.div_ceil(c.series_every) + 1
        } else {
            0
        };
        let per_snap = 140.0 * self.particles.count as f64
            + m.gas.map_or(0.0, |g| 110.0 * (g.nx * g.nz) as f64);
        let per_row = 14.0 * (12 + 3 * self.species.len()) as f64;
        // one strobe snapshot (particles only) a base cycle whose phase point lies in the run
        let strobes = if o.strobe {
            let v = &self.vibration;
            (cycles_since(self.time.duration, v.start, v.frequency) - o.strobe_phase)
                .floor()
                .max(-1.0)
                + 1.0
        } else {
            0.0
        };
        let per_strobe = 140.0 * self.particles.count as f64;
        (
            snaps as f64 * per_snap + strobes * per_strobe + rows as f64 * per_row,
            snaps,
            rows,
        )
    }
}
