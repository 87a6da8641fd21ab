//! The seed's phenomena measured from a run's records (docs/analysis.md gives each figure's
//! definition, unit and grid): segregation and its local concentrates ([`segregation`]),
//! convection rolls from strobe snapshots ([`convection`]), the free surface's heap and tilt
//! ([`surface`]), the bed's flight and void layers ([`flight`]), the chambers of a
//! partitioned cell ([`chambers`]), the air near the surface ([`gas`]) and the tracer's path
//! ([`tracer`]).
//!
//! Every function here works on plain numbers (positions above the base, series columns, gas
//! cells), so the tests can give it known answers; src/io/analysis reads a run's files into
//! them. A figure that cannot be formed (no particles, one species, too few cycles) is None,
//! never NaN.

pub mod chambers;
pub mod concentrates;
pub mod convection;
pub mod flight;
pub mod gas;
pub mod segregation;
pub mod strobe;
pub mod surface;
pub mod tracer;

/// A particle as the analysis reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grain {
    /// Centre across the cell, m (0 at the left wall).
    pub x: f64,
    /// Centre height above the base, m.
    pub z: f64,
    /// Radius, m.
    pub r: f64,
    pub species: u32,
}

/// The bed at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Time since the end of settling, s.
    pub t: f64,
    /// The particles in id order (the same order in every frame of a run).
    pub grains: Vec<Grain>,
}

/// The mean of finite values; None when there are none.
pub fn mean(v: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v.into_iter().filter(|x| x.is_finite()) {
        s += x;
        n += 1;
    }
    (n > 0).then(|| s / n as f64)
}

/// A finite value, else None.
pub fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}
