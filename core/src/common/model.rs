//! Derived parameters: everything a run computes from its scenario before the first step.

use crate::common::gas::GasParams;
use crate::common::gas::EPS_MIN;
use crate::common::gas::OMEGA_SOR;
use crate::common::layout::BaseFrame;
use crate::common::layout::{Law, Params, SpeciesConst, Wall, MAX_SPECIES};
use crate::common::motion::sine;
pub use crate::common::motion::Motion;
use crate::common::scenario::{ContactLaw, Integrator, Scenario, C_MAX};
use std::f64::consts::PI;

/// Standard gravity used throughout (the seed's 9.8 m/s²).
pub const G: f64 = 9.8;
/// Neighbour-list skin as a fraction of the largest diameter.
pub const SKIN: f64 = 0.1;
/// Default factor c of Δt = c·√(m_min/K_max).
pub const C_DEFAULT: f64 = 0.1;

/// A scenario with its derived quantities.
#[derive(Debug, Clone)]
pub struct Model {
    pub scenario: Scenario,
    /// Angular frequency ω = 2πf, rad/s.
    pub omega: f64,
    /// Amplitude A, m.
    pub amplitude: f64,
    /// Γ = Aω²/g.
    pub gamma: f64,
    /// Particles per species.
    pub counts: Vec<u32>,
    /// Particle mass per species, kg.
    pub masses: Vec<f64>,
    /// Δt, s.
    pub delta_t: f64,
    /// The stability limit on Δt, s.
    pub delta_t_limit: f64,
    pub walls: Vec<Wall>,
    pub params: Params,
    /// The gas grid's constants; None in vacuum.
    pub gas: Option<GasParams>,
    /// The base's earlier motions, oldest first, each until the next one starts (a resume
    /// that changed the vibration, [`Motion`]); empty for a run that kept its scenario's.
    /// The scenario's own motion starts where the last of them ends.
    pub earlier: Vec<Motion>,
}

/// The container's walls: the base, the two sides, the lid where there is one, and the
/// scenario's segments.
fn walls_of(s: &Scenario) -> Vec<Wall> {
    let (w, h) = (s.container.width as f32, s.container.height as f32);
    let mut walls = vec![
        Wall {
            a: [0.0, 0.0],
            b: [w, 0.0],
        },
        Wall {
            a: [0.0, 0.0],
            b: [0.0, h],
        },
        Wall {
            a: [w, 0.0],
            b: [w, h],
        },
    ];
    if s.container.lid {
        walls.push(Wall {
            a: [0.0, h],
            b: [w, h],
        });
    }
    for seg in &s.container.segments {
        walls.push(Wall {
            a: [seg.x0 as f32, seg.z0 as f32],
            b: [seg.x1 as f32, seg.z1 as f32],
        });
    }
    walls
}

/// The contacts' damping coefficients 2γ√(m k) for each pair of species and each species
/// against a wall (normal and tangential), into `params`; `masses` per species, kg.
fn damping(params: &mut Params, s: &Scenario, masses: &[f64]) {
    let (gp, gw) = (s.contact.particle.gamma(), s.contact.wall.gamma());
    for a in 0..s.species.len().min(MAX_SPECIES) {
        for b in 0..s.species.len().min(MAX_SPECIES) {
            let m_ij = masses[a] * masses[b] / (masses[a] + masses[b]);
            params.c_n_pp[a * MAX_SPECIES + b] =
                (2.0 * gp * (m_ij * s.contact.particle.k_n).sqrt()) as f32;
            params.c_t_pp[a * MAX_SPECIES + b] =
                (2.0 * gp * (m_ij * s.contact.particle.k_t).sqrt()) as f32;
        }
        params.c_n_pw[a] = (2.0 * gw * (masses[a] * s.contact.wall.k_n).sqrt()) as f32;
        params.c_t_pw[a] = (2.0 * gw * (masses[a] * s.contact.wall.k_t).sqrt()) as f32;
    }
}

/// The gas grid's parameters of a scenario with air, at the particles' time step `delta_t` (s).
fn gas_params(s: &Scenario, delta_t: f64) -> GasParams {
    let (nx, nz) = s.gas_grid();
    let (nx, nz) = (nx as u32, nz as u32);
    GasParams {
        nx,
        nz,
        lid: s.container.lid as u32,
        n_particles: s.particles.count,
        h: [
            (s.container.width / nx as f64) as f32,
            (s.container.height / nz as f64) as f32,
        ],
        slab: s.gas.slab_thickness.unwrap_or(s.d_max()) as f32,
        viscosity: s.gas.viscosity as f32,
        density: s.gas.density as f32,
        wen_yu_exponent: s.gas.wen_yu_exponent as f32,
        delta_t: (s.gas.every as f64 * delta_t) as f32,
        inflow: s.gas.inflow as f32,
        drag_scale: {
            // β/(1 − ε) of a packed bed (ε = 0.4) of the smallest particles at rest
            let d_min = s
                .species
                .iter()
                .map(|sp| sp.diameter)
                .fold(f64::MAX, f64::min);
            let beta_ref = 150.0 * 0.6 * s.gas.viscosity / (0.4 * d_min * d_min);
            (1073741824.0 / beta_ref) as f32
        },
        gravity: G as f32,
        omega_sor: OMEGA_SOR,
        eps_min: EPS_MIN,
        every: s.gas.every,
        max_sweeps: s.gas.sweeps,
        tolerance: s.gas.tolerance as f32,
        replicas: 1,
    }
}

impl Model {
    /// Builds the model of a scenario that has passed [`Scenario::validate`].
    pub fn new(scenario: &Scenario) -> Model {
        let s = scenario.clone();
        let omega = 2.0 * PI * s.vibration.frequency;
        let (amplitude, gamma) = match (s.vibration.amplitude, s.vibration.gamma) {
            (Some(a), _) => (a, a * omega * omega / G),
            (None, Some(g)) => (g * G / (omega * omega), g),
            (None, None) => (0.0, 0.0),
        };
        let counts = s.species_counts();
        let masses: Vec<f64> = (0..s.species.len()).map(|k| s.mass(k)).collect();
        let delta_t_limit = C_MAX * s.time_scale();
        let delta_t = s
            .time
            .delta_t
            .unwrap_or_else(|| s.time.c.unwrap_or(C_DEFAULT) * s.time_scale());

        let walls = walls_of(&s);

        let d_max = s.d_max();
        let skin = SKIN * d_max;
        let grid_nx = ((s.container.width / (d_max + skin)).floor() as u32).max(1);
        let grid_nz = ((s.container.height / (d_max + skin)).floor() as u32).max(1);

        let mut species = [SpeciesConst::default(); MAX_SPECIES];
        for (k, sp) in s.species.iter().enumerate().take(MAX_SPECIES) {
            let r = sp.diameter / 2.0;
            species[k] = SpeciesConst {
                mass: masses[k] as f32,
                inertia: (0.4 * masses[k] * r * r) as f32,
                radius: r as f32,
                _pad: 0.0,
            };
        }
        let mut params = Params {
            n_particles: s.particles.count,
            n_walls: walls.len() as u32,
            grid_nx,
            grid_nz,
            cell: [
                (s.container.width / grid_nx as f64) as f32,
                (s.container.height / grid_nz as f64) as f32,
            ],
            delta_t: delta_t as f32,
            gravity: G as f32,
            integrator: match s.time.integrator {
                Integrator::SymplecticEuler => 0,
                Integrator::ExplicitEuler => 1,
            },
            n_species: s.species.len() as u32,
            skin: skin as f32,
            one: 1.0,
            particle: law(&s.contact.particle),
            wall: law(&s.contact.wall),
            species,
            c_n_pp: [0.0; MAX_SPECIES * MAX_SPECIES],
            c_t_pp: [0.0; MAX_SPECIES * MAX_SPECIES],
            c_n_pw: [0.0; MAX_SPECIES],
            c_t_pw: [0.0; MAX_SPECIES],
            replicas: 1,
            replica_particles: s.particles.count.max(1),
            _pad: [0; 2],
        };
        damping(&mut params, &s, &masses);
        let gas = s.gas.enabled.then(|| gas_params(&s, delta_t));
        Model {
            gas,
            scenario: s,
            omega,
            amplitude,
            gamma,
            counts,
            masses,
            delta_t,
            delta_t_limit,
            walls,
            params,
            earlier: Vec::new(),
        }
    }

    /// The earlier motion the base follows at `t`, if `t` is before the scenario's own.
    fn earlier_at(&self, t: f64) -> Option<&Motion> {
        self.earlier.iter().find(|m| t < m.until_s)
    }

    /// The run's count of base cycles when the scenario's own motion starts (0 unless a
    /// resume changed the vibration).
    pub fn first_cycle(&self) -> u64 {
        self.earlier
            .last()
            .map_or(0, |m| m.first_cycle + m.cycles())
    }

    /// Every motion of the run, the scenario's own last (until infinity).
    pub fn motions(&self) -> Vec<Motion> {
        let v = &self.scenario.vibration;
        let mut all = self.earlier.clone();
        all.push(Motion {
            frequency_hz: v.frequency,
            amplitude_m: self.amplitude,
            start_s: v.start,
            until_s: f64::INFINITY,
            first_cycle: self.first_cycle(),
        });
        all
    }

    /// Base displacement and velocity at simulated time t (s) after settling.
    pub fn base(&self, t: f64) -> (f64, f64) {
        let (z, v, _) = self.base_motion(t);
        (z, v)
    }

    /// Base displacement, velocity and acceleration at simulated time t (s) after settling:
    /// from t0 on (t0 included) z = A sin(ω(t − t0)), or an earlier motion's before its end.
    fn base_motion(&self, t: f64) -> (f64, f64, f64) {
        if let Some(m) = self.earlier_at(t) {
            return m.at(t);
        }
        sine(
            self.amplitude,
            self.omega,
            t - self.scenario.vibration.start,
        )
    }

    /// The base state at the start of step `step` after settling.
    pub fn frame(&self, step: u64) -> BaseFrame {
        self.frame_at_time(step as f64 * self.delta_t)
    }

    /// The base state at simulated time `t` after settling, s.
    pub fn frame_at_time(&self, t: f64) -> BaseFrame {
        let (z, vz) = self.base(t);
        let hi = z as f32;
        BaseFrame {
            base_z: hi,
            base_vz: vz as f32,
            base_z_lo: (z - hi as f64) as f32,
            base_az: self.base_accel(t) as f32,
        }
    }

    /// Base vertical acceleration at time t, m/s².
    pub fn base_accel(&self, t: f64) -> f64 {
        self.base_motion(t).2
    }

    /// Steps per simulated second.
    pub fn steps_per_second(&self) -> f64 {
        1.0 / self.delta_t
    }

    /// Largest particle diameter, m.
    pub fn d_max(&self) -> f64 {
        self.scenario.d_max()
    }

    /// Total particle mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.counts
            .iter()
            .zip(&self.masses)
            .map(|(&n, &m)| n as f64 * m)
            .sum()
    }

    /// The derived quantities as run.json gives them (units in the keys).
    pub fn derived_json(&self) -> serde_json::Value {
        serde_json::json!({
            "omega_rad_per_s": self.omega,
            "amplitude_m": self.amplitude,
            "gamma": self.gamma,
            "delta_t_s": self.delta_t,
            "delta_t_limit_s": self.delta_t_limit,
            "steps_per_second": self.steps_per_second(),
            "species_counts": self.counts,
            "species_masses_kg": self.masses,
            "contact_time_min_s": self.scenario.contact_time_min(),
            "grid": [self.params.grid_nx, self.params.grid_nz],
            "cell_m": self.params.cell,
        })
    }

    /// Human-readable derived quantities (`vibrobed check`).
    pub fn report(&self) -> String {
        let s = &self.scenario;
        let mut out = String::new();
        let mut line = |k: &str, v: String| out.push_str(&format!("{k:<34} {v}\n"));
        line(
            "container (width × height)",
            format!(
                "{} m × {} m, lid: {}",
                s.container.width, s.container.height, s.container.lid
            ),
        );
        line(
            "walls",
            format!(
                "{} (base, sides{}, {} extra segments)",
                self.walls.len(),
                if s.container.lid { ", lid" } else { "" },
                s.container.segments.len()
            ),
        );
        line("frequency f", format!("{} Hz", s.vibration.frequency));
        line("angular frequency ω", format!("{:.4} rad/s", self.omega));
        line("amplitude A", format!("{:.4e} m", self.amplitude));
        line("Γ = Aω²/g", format!("{:.4}", self.gamma));
        line("particles", format!("{}", s.particles.count));
        for (k, sp) in s.species.iter().enumerate() {
            line(
                &format!("  species {}", sp.name),
                format!(
                    "{} particles, d = {:e} m, ρ = {} kg/m³, m = {:.4e} kg",
                    self.counts[k], sp.diameter, sp.density, self.masses[k]
                ),
            );
        }
        let t_c_min = self.contact_lines(&mut line);
        line("shortest contact time", format!("{:.4e} s", t_c_min));
        line(
            "time step Δt",
            format!(
                "{:.4e} s ({:.1} steps per contact)",
                self.delta_t,
                t_c_min / self.delta_t
            ),
        );
        line(
            "stability limit on Δt",
            format!("{:.4e} s", self.delta_t_limit),
        );
        line(
            "steps per simulated second",
            format!("{:.0}", self.steps_per_second()),
        );
        line(
            "steps for the run",
            format!("{:.0}", (s.time.duration / self.delta_t).ceil()),
        );
        line(
            "cell grid",
            format!(
                "{} × {} cells of {:.4e} m × {:.4e} m",
                self.params.grid_nx, self.params.grid_nz, self.params.cell[0], self.params.cell[1]
            ),
        );
        self.gas_lines(&mut line);
        out
    }

    /// The report's lines of each pair's reduced mass and contact time (and against the
    /// walls); returns the shortest contact time, s.
    fn contact_lines(&self, line: &mut impl FnMut(&str, String)) -> f64 {
        let s = &self.scenario;
        let mut t_c_min = f64::INFINITY;
        for a in 0..s.species.len() {
            for b in a..s.species.len() {
                let m_ij = self.masses[a] * self.masses[b] / (self.masses[a] + self.masses[b]);
                let t_c = s.contact.particle.contact_time(m_ij);
                t_c_min = t_c_min.min(t_c);
                line(
                    &format!("  m_ij {}–{}", s.species[a].name, s.species[b].name),
                    format!("{:.4e} kg, contact time {:.4e} s", m_ij, t_c),
                );
            }
            let t_c = s.contact.wall.contact_time(self.masses[a]);
            t_c_min = t_c_min.min(t_c);
            line(
                &format!("  m_ij {}–wall", s.species[a].name),
                format!("{:.4e} kg, contact time {:.4e} s", self.masses[a], t_c),
            );
        }
        line(
            "damping ratio γ (particle, wall)",
            format!(
                "{:.5}, {:.5}",
                s.contact.particle.gamma(),
                s.contact.wall.gamma()
            ),
        );
        line(
            "δ_R (particle, wall)",
            format!(
                "{:.4}, {:.4}",
                s.contact.particle.delta_r(),
                s.contact.wall.delta_r()
            ),
        );
        t_c_min
    }

    /// The report's lines of the gas grid, its step and its top.
    fn gas_lines(&self, line: &mut impl FnMut(&str, String)) {
        let s = &self.scenario;
        match &self.gas {
            None => line("gas", "off (vacuum)".into()),
            Some(g) => {
                line(
                    "gas grid",
                    format!(
                        "{} × {} cells of {:.4e} m × {:.4e} m, slab {:.4e} m",
                        g.nx, g.nz, g.h[0], g.h[1], g.slab
                    ),
                );
                line(
                    "gas step Δt_g",
                    format!(
                        "{:.4e} s (every {} steps), up to {} sweeps",
                        g.delta_t, s.gas.every, s.gas.sweeps
                    ),
                );
                line(
                    "gas top",
                    if g.lid != 0 {
                        "closed (lid)".into()
                    } else {
                        "open (p = 0)".into()
                    },
                );
            }
        }
    }
}

fn law(l: &ContactLaw) -> Law {
    Law {
        k_n: l.k_n as f32,
        k_t: l.k_t as f32,
        mu: l.friction as f32,
        delta_r: l.delta_r() as f32,
        mu_roll: l.rolling_friction as f32,
        cohesion: l.cohesion as f32,
        _pad: [0.0; 2],
    }
}
