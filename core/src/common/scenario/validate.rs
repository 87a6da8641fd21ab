//! Validation: every field on its own ([`Scenario::validate`]), the errors it reports, the
//! limits it applies; the checks that need the derived model are in `derived.rs`.

use super::*;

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
/// The settling's chunk, s: the bed is checked for rest every chunk (rounded up to whole
/// steps), so it settles for at least one chunk.
pub const SETTLE_CHUNK: f64 = 2e-3;
/// A gas cell (h × h) may cover at most 1/MIN_GAS_CELLS of the container: a coarser grid
/// carries no pressure field worth the name (one cell's gauge pressure is always 0).
pub const MIN_GAS_CELLS: f64 = 4.0;
/// f32 resolves a continuity residual down to about this fraction of its scale U/h (its
/// relative precision is 1.2e-7).
pub const RESIDUAL_RESOLUTION: f64 = 1e-7;
/// `check` warns above this projected output size, bytes.
pub const OUTPUT_WARN_BYTES: f64 = 10e9;
/// Area fraction at which the container is taken as full ("loose packing").
pub const LOOSE_PACKING: f64 = 0.55;

impl Scenario {
    /// Checks every value; reports all problems at once.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let mut v = Checker::default();
        self.check_container(&mut v);
        self.check_segment_overlaps(&mut v);
        self.check_species(&mut v);
        self.check_particles(&mut v);
        self.check_contacts(&mut v);
        self.check_vibration(&mut v);
        self.check_gas(&mut v);
        self.check_time(&mut v);
        self.check_health_and_output(&mut v);
        self.check_tracer(&mut v);
        self.check_model(&mut v);
        if v.errors.is_empty() {
            Ok(())
        } else {
            Err(ScenarioError::Invalid(v.errors))
        }
    }
}

impl Scenario {
    /// Two wall segments on one line that overlap are one wall counted twice (its contacts
    /// twice as stiff), and two partitions (vertical segments) at one x bound an empty
    /// chamber that renumbers the real ones in series.csv: both are refused.
    fn check_segment_overlaps(&self, v: &mut Checker) {
        let segs = &self.container.segments;
        let finite = |s: &Segment| [s.x0, s.z0, s.x1, s.z1].iter().all(|x| x.is_finite());
        for (j, b) in segs.iter().enumerate() {
            for (i, a) in segs[..j].iter().enumerate() {
                if !(finite(a) && finite(b)) {
                    continue;
                }
                let field = format!("container.segments[{j}]");
                let value = format!(
                    "({}, {}) to ({}, {}) m",
                    Num(b.x0),
                    Num(b.z0),
                    Num(b.x1),
                    Num(b.z1)
                );
                if a.x0 == a.x1 && b.x0 == b.x1 && a.x0 == b.x0 {
                    v.fail(
                        &field,
                        value,
                        &format!(
                            "a second partition at x = {} m (container.segments[{i}] is one): \
                             chambers lie between partitions at distinct x; make them one segment",
                            Num(a.x0)
                        ),
                    );
                } else if collinear_overlap(a, b) {
                    v.fail(
                        &field,
                        value,
                        &format!(
                            "lies along container.segments[{i}] and overlaps it: one wall \
                             counted twice; make them one segment"
                        ),
                    );
                }
            }
        }
    }
}

/// Whether segments `a` and `b` lie on one line and share more than an end point.
fn collinear_overlap(a: &Segment, b: &Segment) -> bool {
    let (dx, dz) = (a.x1 - a.x0, a.z1 - a.z0);
    let len2 = dx * dx + dz * dz;
    if len2 == 0.0 {
        return false;
    }
    let len = len2.sqrt();
    // distance of b's ends from a's line, and their places along it
    let off = |x: f64, z: f64| ((x - a.x0) * dz - (z - a.z0) * dx).abs() / len;
    let along = |x: f64, z: f64| ((x - a.x0) * dx + (z - a.z0) * dz) / len;
    let tol = 1e-9 * (len + (b.x1 - b.x0).hypot(b.z1 - b.z0));
    if off(b.x0, b.z0) > tol || off(b.x1, b.z1) > tol {
        return false;
    }
    let (p, q) = (along(b.x0, b.z0), along(b.x1, b.z1));
    p.max(q).min(len) - p.min(q).max(0.0) > tol
}

/// `text` with every line cut to at most `max` characters (a parse error quotes the line it
/// is about, and a one-line file of megabytes must not be echoed whole).
pub(super) fn shorten_lines(text: &str, max: usize) -> String {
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
pub struct Num(pub f64);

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
pub(super) struct Checker {
    pub(super) errors: Vec<FieldError>,
}

impl Checker {
    pub(super) fn fail(&mut self, field: &str, value: impl fmt::Display, reason: &str) {
        self.errors.push(FieldError {
            field: field.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        });
    }
    pub(super) fn positive(&mut self, field: &str, x: f64, unit: &str) {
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
    pub(super) fn non_negative(&mut self, field: &str, x: f64, unit: &str) {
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
    pub(super) fn in_f32(&mut self, field: &str, x: f64, unit: &str) {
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
    pub(super) fn derived(&mut self, field: &str, value: f64, what: &str, x: f64, zero_ok: bool) {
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
