//! What a bed needs of the machine: host memory on the CPU backend, device memory and the
//! largest buffer binding on a GPU, from the arrays and buffers the engines allocate; and the
//! refusal, before the fill, of a bed the machine cannot hold.
//!
//! The host figure counts the CPU engine's arrays (particles, forces, cells, neighbour lists,
//! the two slot arrays, the pair arrays at their most — every list entry a pair — and the gas
//! grid) and the copies a record reads back (particles and forces, and the snapshot's
//! particles). The device figure is the sum of the storage buffers [`dem_buffers`] and
//! [`gas_buffers`] list, the ones [`crate::gpu::engine::GpuEngine`] creates. The available
//! host memory is the host's to say (`vibrobed::host::memory`).

use crate::common::gas::{GasCell, DRAG_WORDS};
use crate::common::layout::{Force, Particle, Slot, MAX_NEIGHBOURS, MAX_SLOTS};
use crate::common::model::Model;
use crate::cpu::pairs::PairForce;
use crate::gpu::engine::dem_buffers;
use crate::gpu::gas::gas_buffers;
use std::mem::size_of;

pub const MIB: f64 = 1024.0 * 1024.0;

/// Bytes as MiB: one decimal from 1 MiB on, three below (so that 96 000 and 65 536 bytes read
/// 0.092 and 0.062 MiB, not both 0.1).
pub fn mib(bytes: u64) -> String {
    let m = bytes as f64 / MIB;
    if m >= 1.0 || m == 0.0 {
        format!("{m:.1} MiB")
    } else {
        format!("{m:.3} MiB")
    }
}

/// The copies of a bed a record reads back: its particles and forces, and the snapshot's
/// particles, bytes.
fn record_bytes(n: u64) -> u64 {
    n * (2 * size_of::<Particle>() + size_of::<Force>()) as u64
}

/// Host memory a bed of `model` takes on the CPU backend, bytes.
pub fn cpu_host_bytes(model: &Model) -> u64 {
    let n = model.params.n_particles as u64;
    let cells = model.params.n_cells() as u64;
    let per_particle = size_of::<Particle>()
        + size_of::<Force>()
        + 4 // cell_of
        + 4 // sorted
        + MAX_NEIGHBOURS * 4 // the lists
        + 4 // list counts
        + 8 // built_at
        + 2 * MAX_SLOTS * size_of::<Slot>()
        + MAX_NEIGHBOURS * 8 // links
        + 8; // pair and link starts
             // each pair once: at most half the list entries
    let pairs = n * MAX_NEIGHBOURS as u64 / 2;
    let per_pair = 8 + 4 + 1 + size_of::<PairForce>() as u64;
    let gas = model.gas.map_or(0, |g| {
        let (c, f) = (g.n_cells() as u64, (g.n_xfaces() + g.n_zfaces()) as u64);
        c * (4 + DRAG_WORDS as u64 * 4 + 4 * 4 + 20 + size_of::<GasCell>() as u64)
            + f * 3 * 4
            + n * 20
    });
    n * per_particle as u64 + pairs * per_pair + cells * 12 + gas + record_bytes(n)
}

/// Host memory a bed of `model` takes on a GPU: its fill and the copies a record reads back,
/// bytes.
pub fn gpu_host_bytes(model: &Model) -> u64 {
    let n = model.params.n_particles as u64;
    n * size_of::<Particle>() as u64 + record_bytes(n)
}

/// The storage buffers of a bed of `model` on a GPU, bytes each (as allocated: at least 256).
pub fn device_buffers(model: &Model) -> Vec<(&'static str, u64)> {
    let n = model.params.n_particles as usize;
    let mut v = dem_buffers(model.walls.len(), n, model.params.n_cells(), 1);
    if let Some(g) = model.gas {
        v.extend(gas_buffers(&g, n));
    }
    v.into_iter().map(|(k, b)| (k, b.max(256) as u64)).collect()
}

/// Device memory of a bed of `model`, bytes, and its largest buffer (name, bytes).
pub fn device_bytes(model: &Model) -> (u64, (&'static str, u64)) {
    let v = device_buffers(model);
    let total = v.iter().map(|(_, b)| b).sum();
    let largest = v.into_iter().max_by_key(|(_, b)| *b).unwrap_or(("none", 0));
    (total, largest)
}

/// Refuses a bed that needs `need` bytes of host memory (`what` says for what) when the host
/// has less `available` (bytes, and where the figure comes from; None where the host does not
/// say).
pub fn check_host(
    model: &Model,
    need: u64,
    what: &str,
    available: Option<(u64, String)>,
) -> Result<(), String> {
    if let Some((have, from)) = available {
        if need > have {
            return Err(format!(
                "the bed of {} particles needs about {} of host memory ({what}), more than the {} \
                 available ({from}): fewer particles, or a machine with more memory",
                model.params.n_particles,
                mib(need),
                mib(have)
            ));
        }
    }
    Ok(())
}

/// Refuses a bed whose buffers exceed the adapter's limits: its largest storage buffer against
/// `max_storage_buffer_binding_size` and `max_buffer_size`.
pub fn check_device(model: &Model, limits: &wgpu::Limits, adapter: &str) -> Result<(), String> {
    let (_, (name, bytes)) = device_bytes(model);
    for (limit, value) in [
        (
            "max_storage_buffer_binding_size",
            limits.max_storage_buffer_binding_size,
        ),
        ("max_buffer_size", limits.max_buffer_size),
    ] {
        if bytes > value {
            return Err(format!(
                "the bed of {} particles needs a storage buffer of {} bytes ({}, its {name} buffer), \
                 more than {adapter}'s {limit} of {value} bytes ({}): fewer particles, --backend cpu, \
                 or an adapter with larger limits",
                model.params.n_particles,
                bytes,
                mib(bytes),
                mib(value)
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn small_sizes_read_apart_in_mib() {
        let (a, b) = (super::mib(96_000), super::mib(65_536));
        println!(
            "96000 bytes: {a}, 65536 bytes: {b}, 128 MiB: {}",
            super::mib(128 << 20)
        );
        assert_eq!((a.as_str(), b.as_str()), ("0.092 MiB", "0.062 MiB"));
        assert_eq!(super::mib(128 << 20), "128.0 MiB");
    }
}
