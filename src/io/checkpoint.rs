//! Checkpoints: every buffer of a bed and where its run stood, in one file.
//!
//! `RUN_DIR/checkpoint.bin` is written atomically (a temporary file, synced, then renamed over
//! the old one), so at any moment it holds the last good checkpoint whole. Layout, all
//! little-endian: the 16-byte magic `vibrobed-ckpt\0\0\0`, a u32 format version, a u64 length
//! and that many bytes of JSON ([`RunPoint`]: the scenario, the step, the outputs' lengths),
//! then named sections (u32 name length, name, u64 byte length, bytes) holding the engine's
//! buffers exactly as [`CpuState`] holds them, and last a u64 FNV-1a hash of everything before
//! it, so that a damaged or truncated file is refused with a message instead of resumed.

use crate::common::layout::MAX_NEIGHBOURS;
use crate::common::layout::MAX_SLOTS;
use crate::common::layout::{BaseFrame, Force, Params, Particle, Slot};
use crate::common::model::{Model, Motion};
use crate::common::scenario::Scenario;
use crate::cpu::gas::{GasState, GAS_BUFFERS};
use crate::cpu::CpuState;
use crate::io::output;
use crate::measure::diagnostics::Settled;
use crate::sim::Settling;
use bytemuck::Pod;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering::Relaxed};

/// The checkpoint's file name inside a run's folder.
pub const FILE: &str = "checkpoint.bin";
const MAGIC: &[u8; 16] = b"vibrobed-ckpt\0\0\0";
const VERSION: u32 = 2;

/// Where a run stood at its checkpoint.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RunPoint {
    /// The scenario as the run used it (overrides applied).
    pub scenario: Scenario,
    /// "cpu" or "gpu".
    pub backend: String,
    /// The device in words (the GPU adapter, or the CPU threads).
    pub device: String,
    /// Steps since the end of settling.
    pub step: u64,
    /// Simulated time since the end of settling, s.
    pub t: f64,
    /// Settling time before the shaking started, s.
    pub settle_time: f64,
    /// The settled bed's segregation index and enrichments.
    #[serde(default)]
    pub settled: Settled,
    /// Snapshots written so far.
    pub snapshots: usize,
    /// Strobe snapshots written so far (`output.strobe`; 0 in a checkpoint from before it).
    #[serde(default)]
    pub strobes: usize,
    /// Length of `series.csv` at the checkpoint, bytes (a resumed run cuts it there).
    pub series_bytes: u64,
    /// Wall time spent on the shaking so far, s.
    pub wall_seconds: f64,
    /// `--checkpoint-every`, simulated s.
    pub checkpoint_every: Option<f64>,
    /// Where the settling stood when the run stopped while settling (`step` and `t` are 0
    /// then, and there is no series yet); None once the bed shakes.
    #[serde(default)]
    pub settling: Option<Settling>,
    /// The base's earlier motions (a resume changed the vibration; [`Model::earlier`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub earlier: Vec<Motion>,
    /// The fingerprint of the results of the engine that wrote the checkpoint (the app's
    /// `RESULTS`: run.json's `vibrobed_results`); None in a checkpoint from before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub results: Option<String>,
}

/// A checkpoint: the run's place and the engine's buffers.
pub struct Checkpoint {
    pub run: RunPoint,
    pub state: CpuState,
}

/// The checkpoint path of a run's folder.
pub fn path(dir: &Path) -> PathBuf {
    dir.join(FILE)
}

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

struct Writer(Vec<u8>);

impl Writer {
    fn section<T: Pod>(&mut self, name: &str, data: &[T]) {
        self.0.extend_from_slice(&(name.len() as u32).to_le_bytes());
        self.0.extend_from_slice(name.as_bytes());
        let bytes: &[u8] = bytemuck::cast_slice(data);
        self.0
            .extend_from_slice(&(bytes.len() as u64).to_le_bytes());
        self.0.extend_from_slice(bytes);
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if self.bytes.len() - self.at < n {
            return Err(format!("ends early at byte {}", self.at));
        }
        let s = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    /// The next section, which must be `name` with `count` records (any count when None).
    fn section<T: Pod>(&mut self, name: &str, count: Option<usize>) -> Result<Vec<T>, String> {
        let raw = self.records(name, count, std::mem::size_of::<T>())?;
        let mut out = vec![T::zeroed(); raw.len() / std::mem::size_of::<T>()];
        bytemuck::cast_slice_mut::<T, u8>(&mut out).copy_from_slice(raw);
        Ok(out)
    }

    /// The bytes of the next section, which must be `name` with `count` records (any count
    /// when None) of `size` bytes.
    fn records(
        &mut self,
        name: &str,
        count: Option<usize>,
        size: usize,
    ) -> Result<&'a [u8], String> {
        let len = self.u32()? as usize;
        let got = self.take(len)?;
        if got != name.as_bytes() {
            return Err(format!(
                "section {:?} where {name:?} belongs",
                String::from_utf8_lossy(got)
            ));
        }
        let bytes = self.u64()? as usize;
        if !bytes.is_multiple_of(size) || count.is_some_and(|c| c * size != bytes) {
            return Err(format!(
                "section {name:?} holds {bytes} bytes, expected {} records of {size}",
                count.map_or("whole".to_string(), |c| c.to_string())
            ));
        }
        self.take(bytes)
    }
    fn one<T: Pod>(&mut self, name: &str) -> Result<T, String> {
        Ok(self.section::<T>(name, Some(1))?[0])
    }
}

fn u32s(a: &[AtomicU32]) -> Vec<u32> {
    a.iter().map(|x| x.load(Relaxed)).collect()
}

impl Checkpoint {
    /// The checkpoint as bytes (layout in the module's documentation).
    pub fn to_bytes(&self) -> Vec<u8> {
        let s = &self.state;
        let mut w = Writer(Vec::with_capacity(64 + 200 * s.particles.len()));
        w.0.extend_from_slice(MAGIC);
        w.0.extend_from_slice(&VERSION.to_le_bytes());
        let json = serde_json::to_vec(&self.run).expect("a run point serialises");
        w.0.extend_from_slice(&(json.len() as u64).to_le_bytes());
        w.0.extend_from_slice(&json);
        w.section("params", &[s.params]);
        w.section("frame", &[s.frame]);
        w.section("steps", &[s.steps]);
        w.section("particles", &s.particles);
        w.section("forces", &s.forces);
        w.section("cell_of", &s.cell_of);
        w.section("cell_count", &u32s(&s.cell_count));
        w.section("cell_start", &s.cell_start);
        w.section("cell_cursor", &u32s(&s.cell_cursor));
        w.section("sorted", &s.sorted);
        w.section("neighbours", &s.neighbours);
        w.section("neighbour_count", &s.neighbour_count);
        w.section("built_at", &s.built_at);
        let flags = [
            s.max_moved.load(Relaxed),
            s.neighbour_overflow[0].load(Relaxed),
            s.neighbour_overflow[1].load(Relaxed),
            s.overflow[0].load(Relaxed),
            s.overflow[1].load(Relaxed),
        ];
        w.section("flags", &flags);
        w.section("slots", &s.slots);
        w.section("slots_next", &s.slots_next);
        w.section("gas", &[s.gas.is_some() as u32]);
        if let Some(g) = &s.gas {
            for b in GAS_BUFFERS {
                w.section(&format!("gas.{}", b.name), &g.bytes(b.name));
            }
            w.section(
                "gas.scalars",
                &[
                    g.residual.to_bits(),
                    g.flux_residual.to_bits(),
                    g.sweeps,
                    g.started as u32,
                ],
            );
        }
        let hash = fnv1a(&w.0);
        w.0.extend_from_slice(&hash.to_le_bytes());
        w.0
    }

    /// Reads a checkpoint back; `model` gives the walls and the gas grid's parameters, and
    /// must be the model of the checkpoint's own scenario ([`RunPoint::scenario`]).
    pub fn from_bytes(bytes: &[u8], model: &Model) -> Result<Checkpoint, String> {
        let (run, mut r) = Self::header(bytes)?;
        let params: Params = r.one("params")?;
        let mut expected = model.params;
        let frame: BaseFrame = r.one("frame")?;
        let steps: u64 = r.one("steps")?;
        let particles: Vec<Particle> = r.section("particles", None)?;
        let n = particles.len();
        expected.n_particles = n as u32;
        if bytemuck::bytes_of(&params) != bytemuck::bytes_of(&expected) {
            return Err(
                "its parameters differ from those its scenario gives (written by another \
                 version of vibrobed?)"
                    .into(),
            );
        }
        let mut s = CpuState::new(params, model.walls.clone(), particles);
        let cells = params.n_cells();
        s.frame = frame;
        s.steps = steps;
        s.forces = r.section::<Force>("forces", Some(n))?;
        s.cell_of = r.section("cell_of", Some(n))?;
        let atomics = |v: Vec<u32>| v.into_iter().map(AtomicU32::new).collect::<Vec<_>>();
        s.cell_count = atomics(r.section("cell_count", Some(cells))?);
        s.cell_start = r.section("cell_start", Some(cells + 1))?;
        s.cell_cursor = atomics(r.section("cell_cursor", Some(cells))?);
        s.sorted = r.section("sorted", Some(n))?;
        s.neighbours = r.section("neighbours", Some(n * MAX_NEIGHBOURS))?;
        s.neighbour_count = r.section("neighbour_count", Some(n))?;
        s.built_at = r.section("built_at", Some(n))?;
        let flags: Vec<u32> = r.section("flags", Some(5))?;
        s.max_moved.store(flags[0], Relaxed);
        s.neighbour_overflow[0].store(flags[1], Relaxed);
        s.neighbour_overflow[1].store(flags[2], Relaxed);
        s.overflow[0].store(flags[3], Relaxed);
        s.overflow[1].store(flags[4], Relaxed);
        s.slots = r.section::<Slot>("slots", Some(n * MAX_SLOTS))?;
        s.slots_next = r.section::<Slot>("slots_next", Some(n * MAX_SLOTS))?;
        let has_gas = r.one::<u32>("gas")? != 0;
        if has_gas != model.gas.is_some() {
            return Err(
                "it has a gas grid where its scenario has none, or none where it has".into(),
            );
        }
        if let Some(gp) = model.gas {
            let mut g = GasState::new(gp);
            for b in GAS_BUFFERS {
                let name = format!("gas.{}", b.name);
                let bytes = r.records(&name, Some(b.records(&gp, n)), b.bytes)?;
                g.set_bytes(b.name, bytes);
            }
            let k: Vec<u32> = r.section("gas.scalars", Some(4))?;
            g.residual = f32::from_bits(k[0]);
            g.flux_residual = f32::from_bits(k[1]);
            g.sweeps = k[2];
            g.started = k[3] != 0;
            s.gas = Some(g);
        }
        if r.at != bytes.len() - 8 {
            return Err(format!(
                "{} unexpected bytes after the last section",
                bytes.len() - 8 - r.at
            ));
        }
        Ok(Checkpoint { run, state: s })
    }

    /// Checks the magic, version and hash, and reads the run point.
    fn header(bytes: &[u8]) -> Result<(RunPoint, Reader<'_>), String> {
        if bytes.len() < MAGIC.len() + 4 + 8 + 8 || &bytes[..MAGIC.len()] != MAGIC {
            return Err("it is not a vibrobed checkpoint".into());
        }
        let (body, tail) = bytes.split_at(bytes.len() - 8);
        if fnv1a(body) != u64::from_le_bytes(tail.try_into().unwrap()) {
            return Err("its checksum does not match: the file is damaged or was cut short".into());
        }
        let mut r = Reader {
            bytes,
            at: MAGIC.len(),
        };
        let version = r.u32()?;
        if version != VERSION {
            return Err(format!(
                "it is of format version {version}; this vibrobed reads version {VERSION}"
            ));
        }
        let len = r.u64()? as usize;
        let run: RunPoint = serde_json::from_slice(r.take(len)?)
            .map_err(|e| format!("its run record does not parse: {e}"))?;
        Ok((run, r))
    }

    /// The run point alone (to build the model that [`Checkpoint::from_bytes`] needs).
    pub fn run_point(bytes: &[u8]) -> Result<RunPoint, String> {
        Ok(Self::header(bytes)?.0)
    }

    /// Writes the checkpoint atomically: a synced temporary file renamed over `path`.
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        use std::io::Write;
        let bytes = self.to_bytes();
        output::atomic(path, |f| {
            f.write_all(&bytes)?;
            f.flush()?;
            f.get_ref().sync_all()
        })
    }

    /// Reads `RUN_DIR/checkpoint.bin` and builds its model. Errors name the file and what is
    /// wrong with it.
    pub fn read(path: &Path) -> anyhow::Result<(Checkpoint, Model)> {
        Self::read_with(path, |_| Ok(()))
    }

    /// [`Checkpoint::read`] with the checkpoint's scenario changed by `change` before it is
    /// validated (`resume --duration` and `--set`: a change can mend a scenario that no
    /// longer validates). The checkpoint's `run.scenario` stays as it was written.
    pub fn read_with(
        path: &Path,
        change: impl FnOnce(&mut Scenario) -> anyhow::Result<()>,
    ) -> anyhow::Result<(Checkpoint, Model)> {
        use anyhow::Context;
        let bytes = std::fs::read(path)
            .with_context(|| format!("cannot read checkpoint {}", path.display()))?;
        let bad = |e: String| anyhow::anyhow!("checkpoint {}: {e}", path.display());
        let run = Self::run_point(&bytes).map_err(bad)?;
        let mut scenario = run.scenario.clone();
        change(&mut scenario)?;
        scenario
            .validate()
            .map_err(|e| bad(format!("its scenario is not valid: {e}")))?;
        let mut model = Model::new(&scenario);
        model.earlier = run.earlier.clone();
        let ck = Self::from_bytes(&bytes, &model).map_err(bad)?;
        Ok((ck, model))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::engine::{CpuEngine, Engine};
    use crate::cpu::gas::GasBuffer;
    use crate::host::cpu::NATIVE;
    use crate::sim::fill::fill;

    /// A bed of Mixture A of 200 with air, a few gas updates into its shaking.
    fn shaken_with_air() -> (Model, CpuState) {
        let mut s = Scenario::from_toml(include_str!("../../scenarios/mixture-a.toml")).unwrap();
        s.container.width *= 200.0 / s.particles.count as f64;
        s.particles.count = 200;
        let model = Model::new(&s);
        let fill = fill(&model).unwrap();
        let mut engine = CpuEngine::new(&model, fill, &NATIVE);
        let frames: Vec<BaseFrame> = (0..40).map(|k| model.frame(k)).collect();
        engine.advance(&frames).unwrap();
        (model, engine.state())
    }

    #[test]
    fn every_gas_buffer_of_the_table_goes_through_a_checkpoint_whole() {
        // Mutation-checked: one buffer left out of from_bytes (its set_bytes skipped) reads
        // back as a new grid's and this fails.
        let (model, state) = shaken_with_air();
        let gas = state.gas.as_ref().expect("a gas grid").duplicate();
        let n = state.particles.len();
        let ck = Checkpoint {
            run: RunPoint {
                scenario: model.scenario.clone(),
                backend: "cpu".into(),
                device: String::new(),
                step: 40,
                t: 40.0 * model.delta_t,
                settle_time: 0.0,
                settled: Settled::default(),
                snapshots: 0,
                strobes: 0,
                series_bytes: 0,
                wall_seconds: 0.0,
                checkpoint_every: None,
                settling: None,
                earlier: Vec::new(),
                results: None,
            },
            state,
        };
        let bytes = ck.to_bytes();
        let back = Checkpoint::from_bytes(&bytes, &model).unwrap();
        let got = back.state.gas.as_ref().unwrap();
        let fresh = GasState::new(gas.g);
        let mut changed = 0;
        for b in GAS_BUFFERS {
            let want = gas.bytes(b.name);
            assert_eq!(want.len(), b.records(&gas.g, n) * b.bytes, "{}", b.name);
            assert!(
                got.bytes(b.name) == want,
                "gas.{} differs after a checkpoint",
                b.name
            );
            changed += (fresh.bytes(b.name) != want) as usize;
        }
        println!(
            "{} gas buffers through a checkpoint of {} bytes, {changed} of them no longer a new grid's",
            GAS_BUFFERS.len(),
            bytes.len()
        );
        assert!(
            changed >= 10,
            "the bed's gas hardly moved: {changed} buffers changed"
        );
        assert_eq!(GasBuffer::named("at_particles").shader, "reads");
        assert!(
            back.to_bytes() == bytes,
            "a checkpoint read back writes other bytes"
        );
    }
}
