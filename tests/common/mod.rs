//! Shared helpers for the physics tests.
#![allow(dead_code)]

use vibrobed::common::layout::Particle;
use vibrobed::common::model::Model;
use vibrobed::common::scenario::Scenario;
use vibrobed::host::cpu::NATIVE;
use vibrobed::sim::Simulation;

/// A test's own folder under the system's temporary one, removed when the test ends well; a
/// failing test (a panic) keeps it and names it on stderr, to be looked into. Derefs to its
/// path.
pub struct Scratch(std::path::PathBuf);

impl Scratch {
    /// A fresh empty folder `vibrobed-NAME-PID` (what a previous run left there cleared).
    pub fn new(name: &str) -> Scratch {
        let s = Scratch::path(name);
        std::fs::create_dir_all(&s.0).unwrap();
        s
    }

    /// The path alone, cleared and not created (for a command that must create it).
    pub fn path(name: &str) -> Scratch {
        let d = std::env::temp_dir().join(format!("vibrobed-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        Scratch(d)
    }
}

impl std::ops::Deref for Scratch {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::path::Path> for Scratch {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("the failed test's files are kept in {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// The shipped scenario files (scenarios/*.toml), in name order.
pub fn shipped_scenarios() -> Vec<std::path::PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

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
    Simulation::cpu(m, particles, &NATIVE)
}

/// The words of `text` that spell a number that is not finite (NaN, inf, infinity), each a
/// word of its own: a key such as "inflow" is no infinity.
pub fn non_finite_words(text: &str) -> Vec<&str> {
    text.split(|c: char| !(c.is_alphanumeric() || c == '_'))
        .filter(|w| ["NaN", "nan", "inf", "Infinity", "infinity"].contains(w))
        .collect()
}

/// Relative error |a − b|/|b|.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The binary, started in the crate's root, with `$VIBROBED` naming it (for emitted jobs).
pub fn command() -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_vibrobed"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("VIBROBED", env!("CARGO_BIN_EXE_vibrobed"));
    c
}

/// Runs the binary in `dir` (None: the crate's root): (exit code, stdout, stderr).
pub fn vibrobed_in(dir: Option<&std::path::Path>, args: &[&str]) -> (i32, String, String) {
    let mut c = command();
    if let Some(d) = dir {
        c.current_dir(d);
    }
    let out = c.args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs the binary in the crate's root: (exit code, stdout, stderr).
pub fn vibrobed(args: &[&str]) -> (i32, String, String) {
    vibrobed_in(None, args)
}

/// `vibrobed args`, killed after `limit` (a guard against a hang, far above the seconds the
/// command takes): Some((exit code, its stdout and stderr)), or None when it had to be killed.
pub fn bounded(args: &[&str], limit: std::time::Duration) -> Option<(i32, String)> {
    use std::io::Read;
    let mut child = command()
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // read both beside the wait, so that a command that writes much cannot block on them
    let read = |mut pipe: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut text = String::new();
            let _ = pipe.read_to_string(&mut text);
            text
        })
    };
    let out = read(Box::new(child.stdout.take().unwrap()));
    let err = read(Box::new(child.stderr.take().unwrap()));
    let start = std::time::Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let text = out.join().unwrap() + &err.join().unwrap();
            return Some((status.code().unwrap_or(-1), text));
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}
