//! Scenario files: TOML, SI units, unknown keys rejected.
//!
//! Every field is documented with its unit here and in `scenarios/README.md`. Parsing
//! ([`Scenario::from_toml`]) only checks the shape; [`Scenario::validate`] checks the values
//! and reports every problem it finds, each naming the field, the value and the reason.

use serde::{Deserialize, Serialize};
use std::fmt;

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
    /// The runtime health checks' limits; left out of the scenario as run where they are the
    /// defaults.
    #[serde(default, skip_serializing_if = "Health::is_default")]
    pub health: Health,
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

/// The initial fill (src/sim/fill.rs).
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

/// The limits of the runtime health checks (src/measure/health.rs).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Health {
    /// The largest overlap a run may show, as a fraction of the smaller diameter of a pair (of
    /// the particle's diameter against a wall), 0 < max_overlap ≤ 0.5; default 0.1. A linear
    /// spring of stiffness k_n stopping a mass m that meets it at speed v overlaps by
    /// v·√(m/k_n) at most (v times the contact time over π): at the shipped k_n = 250 N/m a
    /// 500 µm bronze particle landing at 0.3 m/s reaches 3 % of its diameter, a column of ten
    /// landing on it together about 10 %. Past that the linear spring no longer stands for
    /// the contact, and the run stops, saying so.
    #[serde(default = "defaults::max_overlap")]
    pub max_overlap: f64,
}

impl Default for Health {
    fn default() -> Self {
        Health {
            max_overlap: defaults::max_overlap(),
        }
    }
}

impl Health {
    /// Whether every limit is its default (the scenario as run then leaves the section out).
    pub fn is_default(&self) -> bool {
        *self == Health::default()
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
    /// Write `strobe/`: one snapshot a base cycle, at `strobe_phase` (default false).
    #[serde(default)]
    pub strobe: bool,
    /// The phase of the base cycle the strobe snapshots are taken at, as a fraction of a
    /// cycle, 0 ≤ φ < 1 (dimensionless): the base is at z = A sin(2π(f(t − t0))), so 0 is its
    /// rest height moving up, 0.25 its top, 0.5 its rest height moving down, 0.75 its bottom.
    /// Default 0.
    #[serde(default)]
    pub strobe_phase: f64,
}

impl Default for Output {
    fn default() -> Self {
        Output {
            series_interval: defaults::series_interval(),
            snapshot_interval: defaults::snapshot_interval(),
            series: true,
            snapshots: true,
            strobe: false,
            strobe_phase: 0.0,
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

mod defaults;
mod derived;
mod quantities;
mod sections;
mod validate;

pub use quantities::{
    damping_ratio_from_restitution, parse_colour, restitution_from_damping_ratio,
};
use validate::shorten_lines;
pub use validate::{
    FieldError, Num, ScenarioError, C_MAX, C_MIN, F32_FLOOR, F32_LIMIT, GRID_CELLS_FREE,
    GRID_CELLS_PER_PARTICLE, LOOSE_PACKING, MAX_GAS_CELLS, MAX_GRID_CELLS, MAX_SETTLE_TIME,
    MAX_STEPS, MIN_GAS_CELLS, MIN_SNAPSHOT_STEPS, MIN_STEPS_PER_PERIOD, OUTPUT_WARN_BYTES,
    RESIDUAL_RESOLUTION, SETTLE_CHUNK,
};

impl Scenario {
    /// Parses and validates a scenario's text (a file's, which the host read:
    /// `vibrobed::host::scenario::load`).
    pub fn parse(text: &str) -> Result<Scenario, ScenarioError> {
        let s = Scenario::from_toml(text)?;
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
}
