//! The defaults of the scenario's optional fields (serde's `default = "defaults::…"`).

pub fn seed() -> u64 {
    1
}
pub fn yes() -> bool {
    true
}
pub fn half() -> f64 {
    0.5
}
pub fn one() -> f64 {
    1.0
}
pub fn colour() -> String {
    "#808080".into()
}
pub fn air_viscosity() -> f64 {
    1.8e-5
}
pub fn air_density() -> f64 {
    1.2
}
pub fn wen_yu_exponent() -> f64 {
    -2.65
}
pub fn gas_every() -> u32 {
    20
}
pub fn gas_sweeps() -> u32 {
    200
}
pub fn gas_tolerance() -> f64 {
    1e-2
}
pub fn settle_time() -> f64 {
    0.5
}
pub fn settle_speed() -> f64 {
    1e-3
}
pub fn max_overlap() -> f64 {
    0.10
}
pub fn series_interval() -> f64 {
    1e-3
}
pub fn snapshot_interval() -> f64 {
    1e-2
}
