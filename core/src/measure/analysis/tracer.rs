//! The tracer's path: where the one marked particle (particle 0 of a scenario with a
//! `[tracer]`) spends its time. The seed follows a bronze tracer in Mixture A and finds "the
//! majority of the green tracer particle movements … very close to the container boundaries"
//! (its §5.3, Figures 7 and 8).

use super::Grain;

/// A centre within this many mean diameters of a side wall is near it.
pub const NEAR_WALL_D: f64 = 5.0;

/// Where the tracer spends its time across the cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    /// The share of the frames with the tracer's centre within `band` of a side wall.
    pub near_walls: f64,
    /// The same share for all the particles over all the frames: what a tracer that goes
    /// wherever the bed goes would show.
    pub baseline: f64,
    /// The frames read.
    pub frames: usize,
}

/// The tracer's [`Path`] over `frames` (each the particles in id order; the tracer first)
/// in a cell of `width` (m), near meaning within `band` (m) of x = 0 or x = width. None
/// without frames or particles.
pub fn path(frames: &[&[Grain]], width: f64, band: f64) -> Option<Path> {
    let near = |g: &Grain| g.x < band || g.x > width - band;
    let tracer: Vec<&Grain> = frames.iter().filter_map(|f| f.first()).collect();
    if tracer.is_empty() {
        return None;
    }
    let all = frames.iter().map(|f| f.len()).sum::<usize>();
    let all_near = frames
        .iter()
        .map(|f| f.iter().filter(|g| near(g)).count())
        .sum::<usize>();
    Some(Path {
        near_walls: tracer.iter().filter(|g| near(g)).count() as f64 / tracer.len() as f64,
        baseline: all_near as f64 / all as f64,
        frames: tracer.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grain(x: f64) -> Grain {
        Grain {
            x,
            z: 1e-3,
            r: 2.5e-4,
            species: 1,
        }
    }

    #[test]
    fn a_tracer_by_the_wall_is_near_it_and_one_that_goes_everywhere_is_not() {
        // 50 particles evenly across 25 mm; bands of 2.5 mm a side hold 10 of them
        let width = 25e-3;
        let band = 2.5e-3;
        let bed: Vec<Grain> = (0..50).map(|k| grain((k as f64 + 0.5) * 0.5e-3)).collect();
        // the tracer at the left wall in 3 frames of 4, in the middle in the other
        let frames: Vec<Vec<Grain>> = (0..4)
            .map(|k| {
                let mut f = bed.clone();
                f[0] = grain(if k < 3 { 0.4e-3 } else { 12.5e-3 });
                f
            })
            .collect();
        let refs: Vec<&[Grain]> = frames.iter().map(|f| f.as_slice()).collect();
        let p = path(&refs, width, band).unwrap();
        println!("by the wall: {p:?}");
        assert!((p.near_walls - 0.75).abs() < 1e-12);
        // the bed's 10 in 50 near the walls, but for the frame whose tracer left its place
        assert!((p.baseline - 39.0 / 200.0).abs() < 1e-12, "{}", p.baseline);
        // a tracer that sweeps the width frame by frame is near a wall a fifth of the time
        let sweep: Vec<Vec<Grain>> = (0..50)
            .map(|k| {
                let mut f = bed.clone();
                f[0] = grain((k as f64 + 0.5) * 0.5e-3);
                f
            })
            .collect();
        let refs: Vec<&[Grain]> = sweep.iter().map(|f| f.as_slice()).collect();
        let q = path(&refs, width, band).unwrap();
        println!("sweeping: {q:?}");
        assert!((q.near_walls - 0.2).abs() < 1e-12);
        assert_eq!(path(&[], width, band), None);
    }
}
