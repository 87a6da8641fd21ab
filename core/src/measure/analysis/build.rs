//! Nothing to build: the script exists so that `[build-dependencies]` in Cargo.toml, which turns
//! on the syn features the Python extension's macros need, takes part in the build (see there).
fn main() {
    println!("cargo::rerun-if-changed=build.rs");
}
