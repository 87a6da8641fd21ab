//! Shared helpers for the physics tests.
#![allow(dead_code)]

use vibrobed::layout::Particle;
use vibrobed::model::Model;
use vibrobed::scenario::Scenario;
use vibrobed::sim::Simulation;

/// One 500 µm glass species in the seed's 25 mm × 50 mm cell, Table 1 contacts, no shaking.
pub const BASE: &str = r#"
seed = 7
[container]
width = 0.025
height = 0.05
[[species]]
name = "glass"
diameter = 500e-6
density = 2500.0
fraction = 1.0
[particles]
count = 1
[contact.particle]
k_n = 250.0
k_t = 250.0
damping_ratio = 0.3
friction = 0.3
delta_r = 0.36
[contact.wall]
k_n = 250.0
k_t = 250.0
damping_ratio = 0.3
friction = 0.3
delta_r = 0.36
[vibration]
frequency = 30.0
gamma = 0.0
[time]
duration = 1.0
c = 0.1
"#;

pub fn scenario() -> Scenario {
    Scenario::from_toml(BASE).unwrap()
}

/// A validated model of `s`.
pub fn model(s: &Scenario) -> Model {
    if let Err(e) = s.validate() {
        panic!("test scenario invalid: {e}");
    }
    Model::new(s)
}

pub fn particle(x: f32, z: f32, vx: f32, vz: f32, m: &Model) -> Particle {
    Particle {
        pos: [x, z],
        vel: [vx, vz],
        radius: (m.scenario.species[0].diameter / 2.0) as f32,
        ..Default::default()
    }
}

/// A CPU simulation with gravity switched off when `gravity` is false.
pub fn sim(mut m: Model, particles: Vec<Particle>, gravity: bool) -> Simulation {
    if !gravity {
        m.params.gravity = 0.0;
    }
    Simulation::cpu(m, particles)
}

/// Relative error |a − b|/|b|.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}
