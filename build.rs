//! The fingerprint of the engine's results (`vibrobed::app::RESULTS`): FNV-1a of
//! scripts/identity.md5, the sums of what every shipped scenario's run writes on each
//! executor. The file is recorded again whenever a change changes a result, and CI checks the
//! engine against it, so the fingerprint changes exactly with the results (a refactor that
//! keeps every byte keeps it). Run records name it, and a sweep's run cache keys on it.
//! (`[build-dependencies]` in Cargo.toml, which turns on the syn features the Python
//! extension's macros need, takes part in the build through this script; see there.)
fn main() {
    const FILE: &str = "scripts/identity.md5";
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-changed={FILE}");
    // a source tree without the file (a package cut down to the crate) has no fingerprint
    let fingerprint = match std::fs::read(FILE) {
        Ok(bytes) => format!("{:016x}", fnv1a(&bytes)),
        Err(_) => "unknown".to_string(),
    };
    println!("cargo::rustc-env=VIBROBED_RESULTS={fingerprint}");
}

/// FNV-1a (64 bits) of `bytes`.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}
