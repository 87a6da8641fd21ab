//! The host memory a run may take: `MemAvailable` of /proc/meminfo, or
//! `VIBROBED_HOST_MEMORY_LIMIT_MIB` when set (a limit of one's own, e.g. a share of a shared
//! machine); the core's [`resources`] weighs a bed against it.

use crate::common::model::Model;
use crate::sim::resources;
use crate::sim::resources::MIB;

/// The variable that sets the host memory a run may take, MiB.
pub const HOST_LIMIT_VAR: &str = "VIBROBED_HOST_MEMORY_LIMIT_MIB";

/// The host memory a run may take, bytes, and where the figure comes from; None where the
/// platform does not say. A `VIBROBED_HOST_MEMORY_LIMIT_MIB` that is not a positive number is
/// an error naming it.
pub fn host_available() -> Result<Option<(u64, String)>, String> {
    if let Ok(v) = std::env::var(HOST_LIMIT_VAR) {
        return match v.trim().parse::<f64>() {
            Ok(x) if x.is_finite() && x > 0.0 => {
                Ok(Some(((x * MIB) as u64, HOST_LIMIT_VAR.into())))
            }
            _ => Err(format!(
                "{HOST_LIMIT_VAR} = {v:?}: give a positive number of MiB (or unset it)"
            )),
        };
    }
    let Ok(text) = std::fs::read_to_string("/proc/meminfo") else {
        return Ok(None);
    };
    Ok(text
        .lines()
        .find_map(|l| l.strip_prefix("MemAvailable:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        .map(|kb| (kb * 1024, "MemAvailable in /proc/meminfo".to_string())))
}

/// [`resources::check_host`] against what this host has available.
pub fn check_host(model: &Model, need: u64, what: &str) -> Result<(), String> {
    resources::check_host(model, need, what, host_available()?)
}
