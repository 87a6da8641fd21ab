//! Scenario files: TOML, SI units, unknown keys rejected.
//!
//! Every field is documented with its unit here and in `scenarios/README.md`. Parsing
//! ([`Scenario::from_toml`]) only checks the shape; [`Scenario::validate`] checks the values
//! and reports every problem it finds, each naming the field, the value and the reason.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

/// A whole scenario file.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Free text describing the case.
    #[serde(default)]
    pub description: String,
    /// Random seed for the initial fill (any unsigned 64-bit integer).
    #[serde(default = "defaults::seed")]
    pub seed: u64,
    pub container: Container,
    /// One entry per species, `[[species]]`.
    pub species: Vec<Species>,
    pub particles: Particles,
    /// How the initial fill places the particles and mixes the species.
    #[serde(default)]
    pub fill: Fill,
    pub contact: Contact,
    pub vibration: Vibration,
    #[serde(default)]
    pub gas: Gas,
    pub time: Time,
    #[serde(default)]
    pub settle: Settle,
    #[serde(default)]
    pub output: Output,
    /// The optional tracer particle; absent means none.
    #[serde(default)]
    pub tracer: Option<Tracer>,
}

/// The closed rectangular cell. Its origin is the bottom-left corner of the base.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Container {
    /// Inner width, m.
    pub width: f64,
    /// Inner height, m.
    pub height: f64,
    /// Whether the top is closed by a wall (a lid), default true.
    #[serde(default = "defaults::yes")]
    pub lid: bool,
    /// Extra wall segments (partitions), `[[container.segments]]`, in container coordinates.
    #[serde(default)]
    pub segments: Vec<Segment>,
}

/// A straight wall segment from (x0, z0) to (x1, z1), m, in container coordinates.
/// It moves with the base like every wall.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    pub x0: f64,
    pub z0: f64,
    pub x1: f64,
    pub z1: f64,
}

/// One particle species.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Species {
    /// Name used in outputs (letters, digits, '-' and '_').
    pub name: String,
    /// Diameter, m.
    pub diameter: f64,
    /// Material density, kg/m³.
    pub density: f64,
    /// Fraction of the particle count, 0..1; the fractions sum to 1.
    pub fraction: f64,
    /// Colour for pictures, "#rrggbb".
    #[serde(default = "defaults::colour")]
    pub colour: String,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Particles {
    /// Total number of particles (the tracer included).
    pub count: u32,
    /// The fill's horizontal extent as fractions of the width (e.g. one chamber of a
    /// partitioned cell), default 0 to 1.
    #[serde(default)]
    pub x_min: f64,
    #[serde(default = "defaults::one")]
    pub x_max: f64,
}

/// The initial fill (src/fill.rs).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct Fill {
    /// How the species are spread over the bed: `layered` (default) gives every layer the
    /// scenario's fractions, species random within a layer; `random` draws every particle's
    /// place independently of its species.
    #[serde(default)]
    pub mix: Mix,
    /// Where the particles start: `dense` (default) drops them row by row onto the base and
    /// each other, close to their settled packing; `loose` places them at random, not
    /// overlapping, at an area fraction of 0.35 (the fill of vibrobed before 0.2).
    #[serde(default)]
    pub packing: Packing,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Mix {
    #[default]
    Layered,
    Random,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Packing {
    #[default]
    Dense,
    Loose,
}

/// Contact parameters for particle–particle and particle–wall contacts.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Contact {
    pub particle: ContactLaw,
    pub wall: ContactLaw,
}

/// Linear spring–dashpot with tangential history (SPEC §2).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactLaw {
    /// Normal stiffness K_N, N/m.
    pub k_n: f64,
    /// Tangential stiffness K_T, N/m.
    pub k_t: f64,
    /// Coefficient of restitution e, in (0, 1]. Give exactly one of this and `damping_ratio`.
    #[serde(default)]
    pub restitution: Option<f64>,
    /// Damping ratio γ, in [0, 1). Give exactly one of this and `restitution`.
    #[serde(default)]
    pub damping_ratio: Option<f64>,
    /// Coulomb friction coefficient μ, ≥ 0.
    pub friction: f64,
    /// δ_R of δ_Tmax = δ_R δ_N, ≥ 0. Give at most one of this and `poisson_ratio`;
    /// with neither, ν = 0.3 is assumed.
    #[serde(default)]
    pub delta_r: Option<f64>,
    /// Poisson ratio ν in [0, 0.5], giving δ_R = μ(2−ν)/(2(1−ν)) (Mindlin).
    #[serde(default)]
    pub poisson_ratio: Option<f64>,
    /// Rolling friction coefficient μ_r (torque μ_r R_eff F_N), dimensionless, ≥ 0.
    #[serde(default)]
    pub rolling_friction: f64,
    /// Constant cohesive (attractive) force while in contact, N, ≥ 0.
    #[serde(default)]
    pub cohesion: f64,
}

/// Sinusoidal vertical vibration of the whole container: z = A sin(ω(t − t_start)).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Vibration {
    /// Frequency f, Hz (ω = 2πf).
    pub frequency: f64,
    /// Dimensionless peak acceleration Γ = Aω²/g. Give exactly one of this and `amplitude`.
    #[serde(default)]
    pub gamma: Option<f64>,
    /// Amplitude A, m. Give exactly one of this and `gamma`.
    #[serde(default)]
    pub amplitude: Option<f64>,
    /// Time at which shaking starts, s (after the settling phase), ≥ 0.
    #[serde(default)]
    pub start: f64,
}

/// Interstitial air (SPEC §4). Parsed and validated; used by the gas passes.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gas {
    /// false means vacuum.
    #[serde(default)]
    pub enabled: bool,
    /// Dynamic viscosity μ_g, Pa·s.
    #[serde(default = "defaults::air_viscosity")]
    pub viscosity: f64,
    /// Density ρ_g, kg/m³.
    #[serde(default = "defaults::air_density")]
    pub density: f64,
    /// Gas cell size, m; absent: 4 largest diameters.
    #[serde(default)]
    pub cell_size: Option<f64>,
    /// Slab thickness for the void fraction, m; absent: the largest diameter.
    #[serde(default)]
    pub slab_thickness: Option<f64>,
    /// Exponent of ε in Wen–Yu drag (standard −2.65; the seed prints −2.7).
    #[serde(default = "defaults::wen_yu_exponent")]
    pub wen_yu_exponent: f64,
    /// The gas advances every `every` DEM steps, ≥ 1.
    #[serde(default = "defaults::gas_every")]
    pub every: u32,
    /// Pressure relaxation sweeps per gas update, ≥ 1.
    #[serde(default = "defaults::gas_sweeps")]
    pub sweeps: u32,
    /// Continuity residual at which the sweeps stop early, 1/s, > 0.
    #[serde(default = "defaults::gas_tolerance")]
    pub tolerance: f64,
    /// Imposed superficial inflow through the base (a distributor), m/s; 0 = closed base.
    #[serde(default)]
    pub inflow: f64,
}

impl Default for Gas {
    fn default() -> Self {
        Gas {
            enabled: false,
            viscosity: defaults::air_viscosity(),
            density: defaults::air_density(),
            cell_size: None,
            slab_thickness: None,
            wen_yu_exponent: defaults::wen_yu_exponent(),
            every: defaults::gas_every(),
            sweeps: defaults::gas_sweeps(),
            tolerance: defaults::gas_tolerance(),
            inflow: 0.0,
        }
    }
}

/// Time integration.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Time {
    /// Simulated duration after settling, s.
    pub duration: f64,
    /// Explicit time step Δt, s. Absent: Δt = c·√(m_min/K_max).
    #[serde(default)]
    pub delta_t: Option<f64>,
    /// Factor c of Δt = c·√(m_min/K_max), default 0.1.
    #[serde(default)]
    pub c: Option<f64>,
    /// "symplectic-euler" (default; kick then drift, the Störmer–Verlet trajectory) or
    /// "explicit-euler" (the seed's eqs 30–31).
    #[serde(default)]
    pub integrator: Integrator,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    #[default]
    SymplecticEuler,
    ExplicitEuler,
}

/// Settling under gravity before shaking.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Settle {
    /// Longest settling time, s, ≥ 0 (0 skips settling).
    #[serde(default = "defaults::settle_time")]
    pub max_time: f64,
    /// Settling ends once the root-mean-square particle speed falls below this, m/s.
    #[serde(default = "defaults::settle_speed")]
    pub speed: f64,
}

impl Default for Settle {
    fn default() -> Self {
        Settle {
            max_time: defaults::settle_time(),
            speed: defaults::settle_speed(),
        }
    }
}

/// What the run writes, and how often (simulated seconds).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Interval between rows of `series.csv`, s.
    #[serde(default = "defaults::series_interval")]
    pub series_interval: f64,
    /// Interval between files in `snapshots/`, s.
    #[serde(default = "defaults::snapshot_interval")]
    pub snapshot_interval: f64,
    /// Write `series.csv`.
    #[serde(default = "defaults::yes")]
    pub series: bool,
    /// Write `snapshots/`.
    #[serde(default = "defaults::yes")]
    pub snapshots: bool,
}

impl Default for Output {
    fn default() -> Self {
        Output {
            series_interval: defaults::series_interval(),
            snapshot_interval: defaults::snapshot_interval(),
            series: true,
            snapshots: true,
        }
    }
}

/// One heavy particle placed in the bottom layer whose path is recorded.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Tracer {
    /// Species of the tracer (one of the particles of that species); absent: the densest.
    #[serde(default)]
    pub species: Option<String>,
    /// Horizontal position as a fraction of the width, 0..1, default 0.5.
    #[serde(default = "defaults::half")]
    pub x: f64,
}

mod defaults {
    pub fn seed() -> u64 {
        1
    }
    pub fn yes() -> bool {
        true
    }
    pub fn half() -> f64 {
        0.5
    }
    pub fn one() -> f64 {
        1.0
    }
    pub fn colour() -> String {
        "#808080".into()
    }
    pub fn air_viscosity() -> f64 {
        1.8e-5
    }
    pub fn air_density() -> f64 {
        1.2
    }
    pub fn wen_yu_exponent() -> f64 {
        -2.65
    }
    pub fn gas_every() -> u32 {
        20
    }
    pub fn gas_sweeps() -> u32 {
        200
    }
    pub fn gas_tolerance() -> f64 {
        1e-2
    }
    pub fn settle_time() -> f64 {
        0.5
    }
    pub fn settle_speed() -> f64 {
        1e-3
    }
    pub fn series_interval() -> f64 {
        1e-3
    }
    pub fn snapshot_interval() -> f64 {
        1e-2
    }
}

/// One problem with a scenario: the field, its value and why it is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    pub field: String,
    pub value: String,
    pub reason: String,
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}: {}", self.field, self.value, self.reason)
    }
}

/// Everything wrong with a scenario, or why it could not be read.
#[derive(Debug)]
pub enum ScenarioError {
    Io(String, std::io::Error),
    Parse(String),
    Invalid(Vec<FieldError>),
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScenarioError::Io(path, e) => write!(f, "cannot read scenario {path}: {e}"),
            ScenarioError::Parse(msg) => {
                write!(f, "scenario is not valid TOML of the expected form:\n{msg}")
            }
            ScenarioError::Invalid(errors) => {
                writeln!(f, "scenario has {} invalid field(s):", errors.len())?;
                for e in errors {
                    writeln!(f, "  {e}")?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for ScenarioError {}

/// Largest allowed factor c in Δt = c·√(m_min/K_max). Above it a contact is resolved in fewer
/// than ~10 steps and dense packs (several contacts per particle) go unstable.
pub const C_MAX: f64 = 0.3;
/// Smallest allowed c: a step below it is ~300× shorter than accuracy needs.
pub const C_MIN: f64 = 1e-3;
/// Most steps one run may take.
pub const MAX_STEPS: f64 = 1e12;
/// Most cells of one largest diameter the container may span (the neighbour grid), 2²⁴: a
/// step visits every cell when it rebuilds the lists, so an emptier grid only burns time.
pub const MAX_GRID_CELLS: f64 = 16_777_216.0;
/// Below this many neighbour-grid cells any container is allowed; above it at most
/// [`GRID_CELLS_PER_PARTICLE`] per particle.
pub const GRID_CELLS_FREE: f64 = 1_048_576.0;
pub const GRID_CELLS_PER_PARTICLE: f64 = 256.0;
/// Most gas cells (and, above 2¹⁸, at most 64 per particle).
pub const MAX_GAS_CELLS: f64 = 4e6;
/// Largest magnitude of an input the engine's f32 arithmetic takes (f32 holds 3.4e38; the
/// passes multiply inputs together, so a margin is kept), and the smallest nonzero one.
pub const F32_LIMIT: f64 = 1e30;
pub const F32_FLOOR: f64 = 1e-30;
/// Fewest steps per base period: a coarser step misses the base's motion.
pub const MIN_STEPS_PER_PERIOD: f64 = 50.0;
/// Fewest steps between two snapshots.
pub const MIN_SNAPSHOT_STEPS: f64 = 10.0;
/// Longest settling, s.
pub const MAX_SETTLE_TIME: f64 = 10.0;
/// f32 resolves a continuity residual down to about this fraction of its scale U/h (its
/// relative precision is 1.2e-7).
pub const RESIDUAL_RESOLUTION: f64 = 1e-7;
/// `check` warns above this projected output size, bytes.
pub const OUTPUT_WARN_BYTES: f64 = 10e9;
/// Area fraction at which the container is taken as full ("loose packing").
pub const LOOSE_PACKING: f64 = 0.55;

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ScenarioError::Io(path.display().to_string(), e))?;
        let s = Scenario::from_toml(&text)?;
        s.validate()?;
        Ok(s)
    }

    /// Parses TOML without checking values.
    pub fn from_toml(text: &str) -> Result<Scenario, ScenarioError> {
        toml::from_str(text).map_err(|e| ScenarioError::Parse(shorten_lines(&e.to_string(), 200)))
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a scenario always serialises")
    }

    /// Checks every value; reports all problems at once.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let mut v = Checker::default();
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

        if self.species.is_empty() {
            v.fail("species", "[]", "give at least one [[species]]");
        }
        if self.species.len() > crate::layout::MAX_SPECIES {
            v.fail(
                "species",
                format!("{} entries", self.species.len()),
                &format!(
                    "at most {} species are supported",
                    crate::layout::MAX_SPECIES
                ),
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
        } else if g.enabled && g.inflow != 0.0 && c.lid {
            v.fail(
                "gas.inflow",
                g.inflow,
                "gas fed through the base needs an open top: set container.lid = false",
            );
        }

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
        v.positive("output.series_interval", self.output.series_interval, "s");
        v.positive(
            "output.snapshot_interval",
            self.output.snapshot_interval,
            "s",
        );

        if let Some(tr) = &self.tracer {
            if let Some(name) = &tr.species {
                if !self.species.iter().any(|s| &s.name == name) {
                    let names: Vec<_> = self.species.iter().map(|s| s.name.as_str()).collect();
                    v.fail(
                        "tracer.species",
                        format!("{name:?}"),
                        &format!("no such species (have {})", names.join(", ")),
                    );
                }
            }
            if !(tr.x.is_finite() && (0.0..=1.0).contains(&tr.x)) {
                v.fail("tracer.x", tr.x, "must lie in 0..1 (fraction of the width)");
            }
        }

        // Checks that need the derived model: only once the basic values are sane.
        if v.errors.is_empty() {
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
            let d_max = self.species.iter().map(|s| s.diameter).fold(0.0, f64::max);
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
            // grids a step can afford: the neighbour grid of one diameter, the gas grid
            let d_max = self.species.iter().map(|s| s.diameter).fold(0.0, f64::max);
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
                let h = self.gas.cell_size.unwrap_or(4.0 * d_max);
                let gas_cells = (c.width / h).round().max(1.0) * (c.height / h).round().max(1.0);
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
            self.check_derived(&mut v);
        }
        if v.errors.is_empty() {
            // a step far below the contact time only burns time (and a tiny one underflows)
            let scale = self.time_scale();
            let dt = t
                .delta_t
                .unwrap_or(t.c.unwrap_or(crate::model::C_DEFAULT) * scale);
            let field = if t.delta_t.is_some() {
                "time.delta_t"
            } else {
                "time.c"
            };
            let value = t.delta_t.or(t.c).unwrap_or(crate::model::C_DEFAULT);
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
        if v.errors.is_empty() {
            Ok(())
        } else {
            Err(ScenarioError::Invalid(v.errors))
        }
    }

    /// The checks on quantities derived from several fields (only run once every field is
    /// sane on its own): what the engine computes in f32, the step against the base's period,
    /// the snapshot cadence, the gas solve's tolerance.
    fn check_derived(&self, v: &mut Checker) {
        let m = crate::model::Model::new(self);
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
            let u = m.amplitude * m.omega + (crate::model::G * h).sqrt();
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

    /// About how many bytes a run's outputs take: snapshots (and their gas grids), series
    /// rows; with the counts of each.
    pub fn projected_output(&self) -> (f64, u64, u64) {
        let m = crate::model::Model::new(self);
        let o = &self.output;
        let d = self.time.duration;
        let steps = (d / m.delta_t).ceil().max(1.0);
        let every = |interval: f64| ((interval / m.delta_t).round()).max(1.0);
        // every `every` steps from the first, and at the last
        let snaps = if o.snapshots {
            (steps / every(o.snapshot_interval)).ceil() + 1.0
        } else {
            0.0
        };
        let rows = if o.series {
            (steps / every(o.series_interval)).ceil() + 1.0
        } else {
            0.0
        };
        let per_snap = 140.0 * self.particles.count as f64
            + m.gas.map_or(0.0, |g| 110.0 * (g.nx * g.nz) as f64);
        let per_row = 14.0 * (12 + 3 * self.species.len()) as f64;
        (snaps * per_snap + rows * per_row, snaps as u64, rows as u64)
    }

    /// Particles per species: the fractions rounded, the remainder given to the largest fraction.
    pub fn species_counts(&self) -> Vec<u32> {
        let n = self.particles.count as f64;
        let mut counts: Vec<u32> = self
            .species
            .iter()
            .map(|s| (s.fraction * n).round() as u32)
            .collect();
        let total: i64 = counts.iter().map(|&c| c as i64).sum();
        let diff = self.particles.count as i64 - total;
        if let Some(k) = (0..self.species.len()).max_by(|&a, &b| {
            self.species[a]
                .fraction
                .total_cmp(&self.species[b].fraction)
        }) {
            counts[k] = (counts[k] as i64 + diff).max(0) as u32;
        }
        counts
    }

    /// Index of the tracer's species: the named one, or the densest.
    pub fn tracer_species(&self, tracer: &Tracer) -> usize {
        match &tracer.species {
            Some(name) => self
                .species
                .iter()
                .position(|s| &s.name == name)
                .unwrap_or(0),
            None => self.densest_species(),
        }
    }

    pub fn densest_species(&self) -> usize {
        (0..self.species.len())
            .max_by(|&a, &b| self.species[a].density.total_cmp(&self.species[b].density))
            .unwrap_or(0)
    }

    pub fn lightest_species(&self) -> usize {
        (0..self.species.len())
            .min_by(|&a, &b| self.species[a].density.total_cmp(&self.species[b].density))
            .unwrap_or(0)
    }

    /// Mass of one particle of species k, kg.
    pub fn mass(&self, k: usize) -> f64 {
        let s = &self.species[k];
        s.density * std::f64::consts::PI / 6.0 * s.diameter.powi(3)
    }

    /// √(m_min/K_max), s: the time scale of eq 35.
    pub fn time_scale(&self) -> f64 {
        let m_min = (0..self.species.len())
            .map(|k| self.mass(k))
            .fold(f64::INFINITY, f64::min);
        let laws = [&self.contact.particle, &self.contact.wall];
        let k_max = laws.iter().map(|l| l.k_n.max(l.k_t)).fold(0.0, f64::max);
        (m_min / k_max).sqrt()
    }

    /// The shortest contact time over particle–particle and particle–wall pairs, s.
    pub fn contact_time_min(&self) -> f64 {
        let mut t = f64::INFINITY;
        for a in 0..self.species.len() {
            for b in 0..self.species.len() {
                let (ma, mb) = (self.mass(a), self.mass(b));
                t = t.min(self.contact.particle.contact_time(ma * mb / (ma + mb)));
            }
            t = t.min(self.contact.wall.contact_time(self.mass(a)));
        }
        t
    }
}

impl ContactLaw {
    /// γ, from whichever of restitution and damping ratio is given.
    pub fn gamma(&self) -> f64 {
        match (self.damping_ratio, self.restitution) {
            (Some(g), _) => g,
            (None, Some(e)) => damping_ratio_from_restitution(e),
            (None, None) => 0.0,
        }
    }

    /// δ_R, given or from the Poisson ratio (ν = 0.3 when neither is given).
    pub fn delta_r(&self) -> f64 {
        match self.delta_r {
            Some(d) => d,
            None => {
                let nu = self.poisson_ratio.unwrap_or(0.3);
                self.friction * (2.0 - nu) / (2.0 * (1.0 - nu))
            }
        }
    }

    /// Contact time t_c = π/(ω₀√(1−γ²)) for reduced mass m, s.
    pub fn contact_time(&self, m: f64) -> f64 {
        let g = self.gamma();
        let w0 = (self.k_n / m).sqrt();
        std::f64::consts::PI / (w0 * (1.0 - g * g).sqrt())
    }
}

/// γ = −ln e/√(π² + ln² e).
pub fn damping_ratio_from_restitution(e: f64) -> f64 {
    let l = e.ln();
    -l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// e = exp(−πγ/√(1−γ²)).
pub fn restitution_from_damping_ratio(g: f64) -> f64 {
    (-std::f64::consts::PI * g / (1.0 - g * g).sqrt()).exp()
}

/// "#rrggbb" → [r, g, b].
pub fn parse_colour(s: &str) -> Option<[u8; 3]> {
    let h = s.strip_prefix('#')?;
    if h.len() != 6 || !h.chars().all(|c| c.is_ascii_hexdigit()) {
        return None;
    }
    let b = |i: usize| u8::from_str_radix(&h[i..i + 2], 16).ok();
    Some([b(0)?, b(2)?, b(4)?])
}

/// `text` with every line cut to at most `max` characters (a parse error quotes the line it
/// is about, and a one-line file of megabytes must not be echoed whole).
fn shorten_lines(text: &str, max: usize) -> String {
    text.lines()
        .map(|l| {
            if l.chars().count() > max {
                let cut: String = l.chars().take(max).collect();
                format!("{cut}… ({} characters in all)", l.chars().count())
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// A number as a message prints it: plainly in 1e-4..1e7, else in e-notation (1e300 is not
/// three hundred digits).
struct Num(f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || !a.is_finite() || (1e-4..1e7).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

#[derive(Default)]
struct Checker {
    errors: Vec<FieldError>,
}

impl Checker {
    fn fail(&mut self, field: &str, value: impl fmt::Display, reason: &str) {
        self.errors.push(FieldError {
            field: field.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        });
    }
    fn positive(&mut self, field: &str, x: f64, unit: &str) {
        if !(x.is_finite() && x > 0.0) {
            self.fail(
                field,
                Num(x),
                &format!("must be positive{}", unit_suffix(unit)),
            );
        } else {
            self.in_f32(field, x, unit);
        }
    }
    fn non_negative(&mut self, field: &str, x: f64, unit: &str) {
        if !(x.is_finite() && x >= 0.0) {
            self.fail(
                field,
                Num(x),
                &format!("must be zero or positive{}", unit_suffix(unit)),
            );
        } else {
            self.in_f32(field, x, unit);
        }
    }
    /// A finite value must also be one the engine's f32 arithmetic holds.
    fn in_f32(&mut self, field: &str, x: f64, unit: &str) {
        if x.abs() > F32_LIMIT || (x != 0.0 && x.abs() < F32_FLOOR) {
            self.fail(
                field,
                Num(x),
                &format!(
                    "outside what the engine's f32 arithmetic holds: give a magnitude between \
                     {F32_FLOOR:e} and {F32_LIMIT:e}{}",
                    unit_suffix(unit)
                ),
            );
        }
    }
    /// A quantity derived from `field` must be a normal f32 (the passes compute with it).
    fn derived(&mut self, field: &str, value: f64, what: &str, x: f64, zero_ok: bool) {
        let ok = x.is_finite()
            && x.abs() <= F32_LIMIT
            && (x.abs() >= F32_FLOOR || (zero_ok && x == 0.0));
        if !ok {
            self.fail(
                field,
                Num(value),
                &format!(
                    "gives {what} = {x:.4e}, outside what the engine's f32 arithmetic holds \
                     ({F32_FLOOR:e} to {F32_LIMIT:e})"
                ),
            );
        }
    }
}

fn unit_suffix(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" ({unit})")
    }
}
