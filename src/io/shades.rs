//! The pictures' colour maps and the figures their keys write: the species-free greys of the
//! void fraction, the pressure's diverging teal–ochre, the blue–red ramp of the averaged maps,
//! and three significant digits.

pub type Rgb = [u8; 3];

/// Three significant digits, without an exponent in the range a key shows.
pub fn sig3(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = (2 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

/// Blue (0) to red (1).
pub fn ramp(s: f64) -> Rgb {
    let s = s.clamp(0.0, 1.0);
    [
        (40.0 + 215.0 * s) as u8,
        (80.0 + 120.0 * (1.0 - (2.0 * s - 1.0).abs())) as u8,
        (255.0 - 215.0 * s) as u8,
    ]
}

/// The void-fraction overlay's greys: white at ε = 1 (particle-free gas) to mid grey at
/// ε ≤ 0.3 (a packed bed), so that no shade can be taken for a species' colour.
pub fn void_shade(eps: f64) -> Rgb {
    let s = ((eps - 0.3) / 0.7).clamp(0.0, 1.0);
    let v = (140.0 + 115.0 * s).round() as u8;
    [v, v, v]
}

/// The pressure overlay's diverging map, pale: teal (−1), white (0), ochre (+1) — hues
/// that no species' blue or red resembles.
pub fn pressure_shade(s: f64) -> Rgb {
    let s = s.clamp(-1.0, 1.0);
    let end: [f64; 3] = if s < 0.0 {
        [90.0, 180.0, 172.0]
    } else {
        [216.0, 179.0, 101.0]
    };
    let a = s.abs();
    end.map(|e| (255.0 + (e - 255.0) * a).round() as u8)
}
