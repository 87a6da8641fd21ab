//! The phase diagram: each point's majority state and the picture.

use super::*;

/// The majority state of each point (ties go to the earlier state in the order mixed,
/// heavy-on-top, sandwich, heavy-at-bottom, failed).
pub fn point_states(results: &[MemberResult]) -> Vec<(f64, f64, State, usize, usize)> {
    let mut points: Vec<(f64, f64)> = Vec::new();
    for r in results {
        let p = (r.member.frequency, r.member.gamma);
        if !points.contains(&p) {
            points.push(p);
        }
    }
    points
        .into_iter()
        .map(|(f, g)| {
            let at: Vec<State> = results
                .iter()
                .filter(|r| r.member.frequency == f && r.member.gamma == g)
                .map(|r| r.state)
                .collect();
            let order = [
                State::Mixed,
                State::HeavyOnTop,
                State::Sandwich,
                State::HeavyAtBottom,
                State::Failed,
            ];
            let (best, n) = order
                .iter()
                .map(|s| (*s, at.iter().filter(|x| *x == s).count()))
                .fold((State::Mixed, 0), |a, b| if b.1 > a.1 { b } else { a });
            (f, g, best, n, at.len())
        })
        .collect()
}

/// `phase-diagram.png` and `.svg`: an (f, Γ) map, a square per point in its majority state's
/// colour with how many of its replicas agree ("n/R"), axes in Hz and Γ, and a legend.
pub fn phase_diagram(path: &Path, results: &[MemberResult], title: &str) -> Result<()> {
    use crate::io::export::plots::{phase_map, MapPoint};
    let points: Vec<MapPoint> = point_states(results)
        .into_iter()
        .map(|(f, gamma, s, n, of)| MapPoint {
            f,
            gamma,
            colour: s.colour(),
            text: format!("{n}/{of}"),
        })
        .collect();
    let mut states = vec![
        State::Mixed,
        State::HeavyOnTop,
        State::Sandwich,
        State::HeavyAtBottom,
    ];
    // failed members in the legend only where there are some
    if results.iter().any(|r| r.state == State::Failed) {
        states.push(State::Failed);
    }
    let legend: Vec<(&str, [u8; 3])> = states.iter().map(|s| (s.name(), s.colour())).collect();
    phase_map(&points, &legend, title, path, &path.with_extension("svg"))
}
