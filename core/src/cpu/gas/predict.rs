//! The CPU mirror of gas_predict: the drag-implicit predictor and the conductance on every face.

use super::*;

/// The drag coefficient on a face and the drag-weighted particle velocity term: each cell
/// gives half its deposited D and D·v to each of its two faces in a direction, so an empty
/// neighbour adds nothing (the face's solid velocity is the mean of its cells' weighted by
/// their drag, i.e. by their solid fraction for particles alike) and the faces together feel
/// what the particles feel.
#[inline]
pub fn face_drag(a: [f32; 3], b: Option<[f32; 3]>, axis: usize) -> (f32, f32) {
    match b {
        Some(b) => (0.5 * (a[0] + b[0]), 0.5 * (a[1 + axis] + b[1 + axis])),
        None => (0.5 * a[0], 0.5 * a[1 + axis]),
    }
}

/// One face's predictor: (predicted flux εû, conductance K) from the face's ε, its drag
/// coefficient β and drag term β v̄ (from [`face_drag`]), u and the body force per unit mass
/// `body`: ρ_g ε (û − u)/Δt_g = β (v̄ − û) + ε ρ_g body.
#[inline]
pub(crate) fn predict_face(
    g: &GasParams,
    eps_f: f32,
    (beta, beta_v): (f32, f32),
    u_f: f32,
    body: f32,
) -> (f32, f32) {
    let a = g.density * eps_f / g.delta_t + beta;
    let uhat = (g.density * eps_f * u_f / g.delta_t + beta_v + eps_f * g.density * body) / a;
    (eps_f * uhat, eps_f * eps_f / a)
}

/// gas_predict: the drag-implicit predictor on every face. Side walls, the base (unless a
/// distributor) and a lid carry no flux; an inflow base carries the imposed superficial flux.
pub fn gas_predict(g: &GasParams, frame: &BaseFrame, s: &mut GasState) {
    let (nx, nz) = (g.nx as usize, g.nz as usize);
    let body_z = -(g.gravity + frame.base_az);
    let d = |c: usize| drag_of(g, &s.drag, c);
    for j in 0..nz {
        for i in 0..=nx {
            let f = j * (nx + 1) + i;
            if i == 0 || i == nx {
                s.fx[f] = 0.0;
                s.kx[f] = 0.0;
                continue;
            }
            let (l, r) = (j * nx + i - 1, j * nx + i);
            let eps_f = 0.5 * (s.eps[l] + s.eps[r]);
            let drag = face_drag(d(l), Some(d(r)), 0);
            (s.fx[f], s.kx[f]) = predict_face(g, eps_f, drag, s.ux[f], 0.0);
        }
    }
    for j in 0..=nz {
        for i in 0..nx {
            let f = j * nx + i;
            if j == 0 {
                s.fz[f] = g.inflow;
                s.kz[f] = 0.0;
            } else if j == nz {
                if g.lid != 0 {
                    s.fz[f] = 0.0;
                    s.kz[f] = 0.0;
                } else {
                    let b = (nz - 1) * nx + i;
                    let drag = face_drag(d(b), None, 1);
                    (s.fz[f], s.kz[f]) = predict_face(g, s.eps[b], drag, s.uz[f], body_z);
                }
            } else {
                let (b, t) = ((j - 1) * nx + i, j * nx + i);
                let eps_f = 0.5 * (s.eps[b] + s.eps[t]);
                let drag = face_drag(d(b), Some(d(t)), 1);
                (s.fz[f], s.kz[f]) = predict_face(g, eps_f, drag, s.uz[f], body_z);
            }
        }
    }
}
