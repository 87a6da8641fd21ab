//! The scenario's sections checked one by one ([`Scenario::validate`] calls each in turn):
//! every field on its own, with its unit and its limits.

use super::validate::{Checker, Num, C_MAX, MAX_SETTLE_TIME};
use super::*;
use crate::common::layout::MAX_SPECIES;

impl Scenario {
    /// The container: its size and its wall segments.
    pub(super) fn check_container(&self, v: &mut Checker) {
        let c = &self.container;
        v.positive("container.width", c.width, "m");
        v.positive("container.height", c.height, "m");
        for (i, s) in c.segments.iter().enumerate() {
            for (name, val, lim) in [
                ("x0", s.x0, c.width),
                ("x1", s.x1, c.width),
                ("z0", s.z0, c.height),
                ("z1", s.z1, c.height),
            ] {
                let field = format!("container.segments[{i}].{name}");
                if !val.is_finite() || val < 0.0 || val > lim {
                    v.fail(
                        &field,
                        val,
                        &format!("wall lies outside the container (0 to {lim} m)"),
                    );
                }
            }
            if s.x0 == s.x1 && s.z0 == s.z1 {
                v.fail(
                    &format!("container.segments[{i}]"),
                    "(zero length)",
                    "a segment needs two distinct end points",
                );
            }
        }
    }

    /// The species: names, sizes, densities, fractions, colours.
    pub(super) fn check_species(&self, v: &mut Checker) {
        if self.species.is_empty() {
            v.fail("species", "[]", "give at least one [[species]]");
        }
        if self.species.len() > MAX_SPECIES {
            v.fail(
                "species",
                format!("{} entries", self.species.len()),
                &format!("at most {} species are supported", MAX_SPECIES),
            );
        }
        let mut sum = 0.0;
        for (i, s) in self.species.iter().enumerate() {
            let f = |n: &str| format!("species[{i}].{n}");
            if s.name.is_empty()
                || !s
                    .name
                    .chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_')
            {
                v.fail(
                    &f("name"),
                    format!("{:?}", s.name),
                    "use letters, digits, '-' and '_' only",
                );
            }
            if self.species[..i].iter().any(|o| o.name == s.name) {
                v.fail(
                    &f("name"),
                    format!("{:?}", s.name),
                    "species names must be unique",
                );
            }
            v.positive(&f("diameter"), s.diameter, "m");
            v.positive(&f("density"), s.density, "kg/m³");
            if !(s.fraction.is_finite() && (0.0..=1.0).contains(&s.fraction)) {
                v.fail(&f("fraction"), s.fraction, "must lie in 0..1");
            }
            sum += s.fraction;
            if parse_colour(&s.colour).is_none() {
                v.fail(&f("colour"), format!("{:?}", s.colour), "use \"#rrggbb\"");
            }
        }
        if !self.species.is_empty() && (sum - 1.0).abs() > 1e-6 {
            v.fail(
                "species[].fraction",
                format!("sum {sum}"),
                "fractions must sum to 1",
            );
        }
    }

    /// The particles: their count and the fill's span.
    pub(super) fn check_particles(&self, v: &mut Checker) {
        if self.particles.count == 0 {
            v.fail("particles.count", 0, "must be at least 1");
        }
        let (x_min, x_max) = (self.particles.x_min, self.particles.x_max);
        if !(x_min.is_finite() && (0.0..1.0).contains(&x_min)) {
            v.fail(
                "particles.x_min",
                x_min,
                "must lie in [0, 1) (fraction of the width)",
            );
        }
        if !(x_max.is_finite() && x_max > x_min && x_max <= 1.0) {
            v.fail(
                "particles.x_max",
                x_max,
                "must lie in (x_min, 1] (fraction of the width)",
            );
        }
    }

    /// The contact laws, between particles and against the walls.
    pub(super) fn check_contacts(&self, v: &mut Checker) {
        for (name, law) in [
            ("contact.particle", &self.contact.particle),
            ("contact.wall", &self.contact.wall),
        ] {
            v.positive(&format!("{name}.k_n"), law.k_n, "N/m");
            v.positive(&format!("{name}.k_t"), law.k_t, "N/m");
            match (law.restitution, law.damping_ratio) {
                (Some(e), None) => {
                    if !(e > 0.0 && e <= 1.0) {
                        v.fail(&format!("{name}.restitution"), e, "must lie in (0, 1]");
                    }
                }
                (None, Some(g)) => {
                    if !(g.is_finite() && (0.0..1.0).contains(&g)) {
                        v.fail(&format!("{name}.damping_ratio"), g, "must lie in [0, 1)");
                    }
                }
                (Some(e), Some(g)) => v.fail(
                    &format!("{name}.restitution"),
                    format!("{e} (and damping_ratio = {g})"),
                    "give exactly one of restitution and damping_ratio",
                ),
                (None, None) => v.fail(
                    &format!("{name}.restitution"),
                    "(missing)",
                    "give exactly one of restitution and damping_ratio",
                ),
            }
            v.non_negative(&format!("{name}.friction"), law.friction, "");
            v.non_negative(
                &format!("{name}.rolling_friction"),
                law.rolling_friction,
                "",
            );
            v.non_negative(&format!("{name}.cohesion"), law.cohesion, "N");
            match (law.delta_r, law.poisson_ratio) {
                (Some(d), None) => v.non_negative(&format!("{name}.delta_r"), d, ""),
                (None, Some(nu)) => {
                    if !(nu.is_finite() && (0.0..=0.5).contains(&nu)) {
                        v.fail(&format!("{name}.poisson_ratio"), nu, "must lie in [0, 0.5]");
                    }
                }
                (Some(d), Some(nu)) => v.fail(
                    &format!("{name}.delta_r"),
                    format!("{d} (and poisson_ratio = {nu})"),
                    "give at most one of delta_r and poisson_ratio",
                ),
                (None, None) => {}
            }
        }
    }

    /// The base's vibration.
    pub(super) fn check_vibration(&self, v: &mut Checker) {
        let vib = &self.vibration;
        v.positive("vibration.frequency", vib.frequency, "Hz");
        match (vib.gamma, vib.amplitude) {
            (Some(g), None) => v.non_negative("vibration.gamma", g, ""),
            (None, Some(a)) => v.non_negative("vibration.amplitude", a, "m"),
            (Some(g), Some(a)) => v.fail(
                "vibration.gamma",
                format!("{g} (and amplitude = {a})"),
                "give exactly one of gamma and amplitude",
            ),
            (None, None) => v.fail(
                "vibration.gamma",
                "(missing)",
                "give exactly one of gamma and amplitude",
            ),
        }
        v.non_negative("vibration.start", vib.start, "s");
    }

    /// The gas.
    pub(super) fn check_gas(&self, v: &mut Checker) {
        let g = &self.gas;
        v.positive("gas.viscosity", g.viscosity, "Pa·s");
        v.positive("gas.density", g.density, "kg/m³");
        if let Some(x) = g.cell_size {
            v.positive("gas.cell_size", x, "m");
        }
        if let Some(x) = g.slab_thickness {
            v.positive("gas.slab_thickness", x, "m");
        }
        if !g.wen_yu_exponent.is_finite() {
            v.fail("gas.wen_yu_exponent", g.wen_yu_exponent, "must be finite");
        } else {
            v.in_f32("gas.wen_yu_exponent", g.wen_yu_exponent, "");
        }
        if g.every == 0 {
            v.fail("gas.every", 0, "must be at least 1");
        }
        if g.sweeps == 0 {
            v.fail("gas.sweeps", 0, "must be at least 1");
        }
        v.positive("gas.tolerance", g.tolerance, "1/s");
        if !g.inflow.is_finite() {
            v.fail("gas.inflow", g.inflow, "must be finite");
        } else {
            v.in_f32("gas.inflow", g.inflow, "m/s");
            if g.enabled && g.inflow != 0.0 && self.container.lid {
                v.fail(
                    "gas.inflow",
                    g.inflow,
                    "gas fed through the base needs an open top: set container.lid = false",
                );
            }
        }
    }

    /// The time step, the duration and the settling.
    pub(super) fn check_time(&self, v: &mut Checker) {
        let t = &self.time;
        v.positive("time.duration", t.duration, "s");
        if let Some(c) = t.c {
            v.positive("time.c", c, "");
            if c > C_MAX {
                v.fail(
                    "time.c",
                    c,
                    &format!("above the stability limit c = {C_MAX}"),
                );
            }
        }
        if let Some(dt) = t.delta_t {
            v.positive("time.delta_t", dt, "s");
            if t.c.is_some() {
                v.fail("time.delta_t", dt, "give at most one of delta_t and c");
            }
        }
        v.non_negative("settle.max_time", self.settle.max_time, "s");
        if self.settle.max_time > 0.0 && self.settle.max_time < SETTLE_CHUNK {
            v.fail(
                "settle.max_time",
                Num(self.settle.max_time),
                &format!(
                    "below the settling's chunk of {} s (the bed is checked for rest every \
                     chunk, so it would settle for a whole chunk): give at least {SETTLE_CHUNK} s, \
                     or 0 for no settling",
                    SETTLE_CHUNK
                ),
            );
        }
        if self.settle.max_time > MAX_SETTLE_TIME {
            v.fail(
                "settle.max_time",
                self.settle.max_time,
                &format!(
                    "at most {MAX_SETTLE_TIME} s (a bed settles in well under a second; a longer \
                     settling only hides a bed that does not come to rest)"
                ),
            );
        }
        v.positive("settle.speed", self.settle.speed, "m/s");
    }

    /// The health checks' limit and the output's cadence.
    pub(super) fn check_health_and_output(&self, v: &mut Checker) {
        let o = self.health.max_overlap;
        if !(o.is_finite() && o > 0.0 && o <= 0.5) {
            v.fail(
                "health.max_overlap",
                Num(o),
                "a fraction of a diameter above 0 and at most 0.5 (two disks overlapping by half \
                 a diameter are no longer two contacts of a linear spring)",
            );
        }
        v.positive("output.series_interval", self.output.series_interval, "s");
        v.positive(
            "output.snapshot_interval",
            self.output.snapshot_interval,
            "s",
        );
        let phase = self.output.strobe_phase;
        if !(phase.is_finite() && (0.0..1.0).contains(&phase)) {
            v.fail(
                "output.strobe_phase",
                phase,
                "must lie in 0 ≤ φ < 1 (a fraction of the base cycle: 0.25 is the base's top)",
            );
        }
    }

    /// The tracer.
    pub(super) fn check_tracer(&self, v: &mut Checker) {
        if let Some(tr) = &self.tracer {
            if let Some(name) = &tr.species {
                if !self.species.iter().any(|s| &s.name == name) {
                    let names: Vec<_> = self.species.iter().map(|s| s.name.as_str()).collect();
                    v.fail(
                        "tracer.species",
                        format!("{name:?}"),
                        &format!(
                            "no such species: no species[].name is {name:?} (have {})",
                            names.join(", ")
                        ),
                    );
                }
            }
            if !(tr.x.is_finite() && (0.0..=1.0).contains(&tr.x)) {
                v.fail("tracer.x", tr.x, "must lie in 0..1 (fraction of the width)");
            }
        }
    }
}
