//! The CPU mirror of gas_fields: the void fraction of each cell.

use super::*;

/// gas_fields: ε = clamp(1 − deposited volume, ε_min, 1) per cell; clears the volume and
/// drag accumulators.
pub fn gas_fields(g: &GasParams, vol: &[AtomicI32], drag: &[AtomicI32], eps: &mut [f32]) {
    for c in 0..g.n_cells() {
        // a load and a store, not a swap (a locked exchange): the deposition has finished
        let v = vol[c].load(Relaxed) as f32 / VOLUME_SCALE;
        vol[c].store(0, Relaxed);
        eps[c] = (1.0 - v).clamp(g.eps_min, 1.0);
        for a in &drag[DRAG_WORDS * c..DRAG_WORDS * (c + 1)] {
            a.store(0, Relaxed);
        }
    }
}
