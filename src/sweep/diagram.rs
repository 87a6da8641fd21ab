//! The phase diagram: each point's majority state and the picture.

use super::*;

/// The majority state of each point (ties go to the earlier state in the order mixed,
/// heavy-on-top, sandwich, heavy-at-bottom).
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
            ];
            let (best, n) = order
                .iter()
                .map(|s| (*s, at.iter().filter(|x| *x == s).count()))
                .fold((State::Mixed, 0), |a, b| if b.1 > a.1 { b } else { a });
            (f, g, best, n, at.len())
        })
        .collect()
}

/// `phase-diagram.png`: one cell per point, f across, Γ up, coloured by the majority state,
/// with the agreement of the replicas written in it, and a legend.
pub fn phase_diagram(path: &Path, results: &[MemberResult], title: &str) -> Result<()> {
    use crate::render::{Canvas, BLACK, WHITE};
    let pts = point_states(results);
    let mut fs: Vec<f64> = pts.iter().map(|p| p.0).collect();
    let mut gs: Vec<f64> = pts.iter().map(|p| p.1).collect();
    fs.sort_by(f64::total_cmp);
    fs.dedup();
    gs.sort_by(f64::total_cmp);
    gs.dedup();
    let cell = 48i64;
    let (left, top, bottom) = (70i64, 40i64, 60i64);
    let w = (left + cell * fs.len() as i64 + 180).max(20 + 12 * title.chars().count() as i64);
    let h = top + cell * gs.len() as i64 + bottom;
    let mut c = Canvas::new(w as u32, h as u32, WHITE);
    c.text(10, 10, title, 2, BLACK);
    for (f, g, s, n, of) in &pts {
        let i = fs.iter().position(|x| x == f).unwrap_or(0) as i64;
        let j = gs.iter().position(|x| x == g).unwrap_or(0) as i64;
        let x0 = left + i * cell;
        let y0 = top + (gs.len() as i64 - 1 - j) * cell;
        c.rect(
            x0 as f64 + 1.0,
            y0 as f64 + 1.0,
            (x0 + cell) as f64 - 1.0,
            (y0 + cell) as f64 - 1.0,
            s.colour(),
        );
        c.text(x0 + 6, y0 + cell / 2 - 7, &format!("{n}/{of}"), 2, BLACK);
    }
    for (i, f) in fs.iter().enumerate() {
        c.text(
            left + i as i64 * cell + 4,
            top + cell * gs.len() as i64 + 8,
            &format!("{f}"),
            1,
            BLACK,
        );
    }
    c.text(left, top + cell * gs.len() as i64 + 30, "f (Hz)", 2, BLACK);
    for (j, g) in gs.iter().enumerate() {
        let y = top + (gs.len() as i64 - 1 - j as i64) * cell + cell / 2 - 4;
        c.text(8, y, &format!("G {g}"), 1, BLACK);
    }
    let lx = left + cell * fs.len() as i64 + 16;
    for (k, s) in [
        State::Mixed,
        State::HeavyOnTop,
        State::Sandwich,
        State::HeavyAtBottom,
    ]
    .iter()
    .enumerate()
    {
        let y = top + k as i64 * 24;
        c.rect(
            lx as f64,
            y as f64,
            (lx + 16) as f64,
            (y + 16) as f64,
            s.colour(),
        );
        c.text(lx + 22, y + 4, s.name(), 1, BLACK);
    }
    c.write_png(path)?;
    Ok(())
}
