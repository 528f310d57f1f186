//! The blow-up guard: a run stops, naming the step, the time and the particle, on a NaN or an
//! infinity, on a particle through a closed side, or on a body run into a wall; the integrator
//! also stops it when the time step collapses (`integrator::DT_COLLAPSE`).

use crate::scheme::Solver;
use crate::V2;
use rayon::prelude::*;

/// Why a run stopped early.
#[derive(Debug, Clone, thiserror::Error)]
#[error("numerical blow-up at step {step}, t = {t:.6e} s: particle {id} {what}")]
pub struct BlowUp {
    pub step: u64,
    pub t: f64,
    /// The particle's stable id.
    pub id: u32,
    pub what: String,
}

/// Stop on NaN/∞, or a fluid particle more than the kernel support outside a side of the domain
/// that is closed by a wall, alongside that wall (through an open side, e.g. a tank's open top, a
/// splash may fly above the walls — measured: a spray particle of `dam_break` at 5.1 H at
/// t ≈ 1.4 s; one that comes down outside the tank stops the run; a case with no walls at all
/// treats every non-periodic side as closed), or farther than the domain's own size outside it.
pub fn check_finite(s: &Solver) -> Result<(), BlowUp> {
    let nf = s.parts.n_fluid;
    let margin = s.params.kernel.support();
    let d = &s.domain;
    let closed = |k: usize, side: usize| s.closed_side(k, side);
    let bad = (0..nf).into_par_iter().find_first(|&i| {
        let (x, u, r) = (s.parts.x[i], s.parts.u[i], s.parts.rho[i]);
        !(x.x.is_finite() && x.y.is_finite() && u.x.is_finite() && u.y.is_finite() && r.is_finite())
            || (0..2).any(|k| {
                let o = 1 - k;
                let beside = x[o] >= d.min[o] && x[o] <= d.max[o];
                let size = d.max[k] - d.min[k];
                (beside && ((closed(k, 0) && x[k] < d.min[k] - margin) || (closed(k, 1) && x[k] > d.max[k] + margin)))
                    || x[k] < d.min[k] - size
                    || x[k] > d.max[k] + size
            })
    });
    if let Some(i) = bad {
        let (x, u, r) = (s.parts.x[i], s.parts.u[i], s.parts.rho[i]);
        let what = if x.iter().chain(u.iter()).all(|v| v.is_finite()) && r.is_finite() {
            format!("left the domain at ({:.4e}, {:.4e}) m", x.x, x.y)
        } else {
            format!(
                "has a non-finite state: x = ({:e}, {:e}), u = ({:e}, {:e}), ρ = {:e}",
                x.x, x.y, u.x, u.y, r
            )
        };
        return Err(BlowUp {
            step: s.step,
            t: s.t,
            id: s.parts.id[i],
            what,
        });
    }
    // A body whose ghost passes the face of a closed side has run into that wall: the two ghost
    // sets overlap and the fluid between them is gone (measured: the fish at c0 = 40 m/s swam
    // through the far wall of its 8 L tank in period 9, and the run went on). Faces a body was
    // already past at the start (a plate held across a channel) are its own business.
    let sides = [["left", "right"], ["bottom", "top"]];
    for (b, body) in s.bodies.iter().enumerate() {
        let start = s.body_faces_at_start.get(b).copied().unwrap_or_default();
        let new_face = |x: V2| {
            s.faces_past(x)
                .into_iter()
                .flatten()
                .zip(start.iter().flatten())
                .position(|(now, before)| now && !before)
        };
        if let Some((g, f)) = body
            .range()
            .into_par_iter()
            .find_map_first(|g| new_face(s.parts.x[g]).map(|f| (g, f)))
        {
            let x = s.parts.x[g];
            let what = format!(
                "(a ghost of body `{}`) at ({:.4e}, {:.4e}) m is past the {} wall: the body ran into it (a larger tank, `domain.max`, or an earlier `time.t_end`)",
                body.name, x.x, x.y, sides[f / 2][f % 2]
            );
            return Err(BlowUp {
                step: s.step,
                t: s.t,
                id: s.parts.id[g],
                what,
            });
        }
    }
    Ok(())
}
