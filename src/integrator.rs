//! Explicit Runge–Kutta time integration of (r, u, ρ) of the fluid (model.md, "Time
//! integration"), with shifting after the step.
//!
//! Both schemes have a Butcher tableau with only a sub-diagonal, so a stage state is
//! y0 + a_s Δt k_{s−1}: classical RK4 (a = 0, ½, ½, 1; b = ⅙, ⅓, ⅓, ⅙) and the explicit midpoint
//! rule (a = 0, ½; b = 0, 1). Δt is chosen after the first right-hand side, from the
//! accelerations it gave (model.md's force limit) and the current U_max.

use crate::case::Integrator;
use crate::scheme::Solver;
use crate::timestep::{stable_dt, DtLimit};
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

fn tableau(i: Integrator) -> (&'static [f64], &'static [f64]) {
    match i {
        Integrator::Rk4 => (&[0.0, 0.5, 0.5, 1.0], &[1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0]),
        Integrator::Rk2 => (&[0.0, 0.5], &[0.0, 1.0]),
    }
}

/// Δt below this fraction of the acoustic limit is reported as a blow-up.
pub const DT_COLLAPSE: f64 = 1e-3;

/// Largest fluid speed (m/s).
pub fn max_speed(u: &[V2]) -> f64 {
    u.iter().fold(0.0f64, |m, v| m.max(v.norm()))
}

/// Advance one time step, never past `t_stop` (an output time). Returns Err on a blow-up, with
/// the state left as it was at the end of the failed step.
#[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN Δt must take the blow-up branch
pub fn step(s: &mut Solver, t_stop: f64) -> Result<(), BlowUp> {
    s.ensure_sorted_neighbours();
    let nf = s.parts.n_fluid;
    let (a, b) = tableau(s.params.integrator);
    // The stage copies reuse the solver's work arrays (handed back at the end of the step).
    let crate::scheme::StageCopies {
        mut x0,
        mut u0,
        mut r0,
        mut acc_x,
        mut acc_u,
        mut acc_r,
    } = std::mem::take(&mut s.work.stage);
    for (v, from) in [
        (&mut x0, &s.parts.x[..nf]),
        (&mut u0, &s.parts.u[..nf]),
        (&mut acc_x, &s.parts.x[..nf]),
        (&mut acc_u, &s.parts.u[..nf]),
    ] {
        v.clear();
        v.extend_from_slice(from);
    }
    for v in [&mut r0, &mut acc_r] {
        v.clear();
        v.extend_from_slice(&s.parts.rho[..nf]);
    }

    // Bodies: rigid state ([x, y, φ] and its rates, `Body::dofs`) integrated with the same
    // tableau from the forces of each stage (model.md eqs. 22–23, the paper's parallel staggered
    // coupling); ghosts are placed at each stage's time with the acceleration of the stage before.
    let t0 = s.t;
    let b0: Vec<([f64; 3], [f64; 3])> = s
        .bodies
        .iter()
        .map(|b| {
            let (p, v, _) = b.dofs();
            (p, v)
        })
        .collect();
    let (a_max, i_amax) = s.rhs();
    s.body_forces();
    s.body_accelerations();
    let u_max = max_speed(&u0);
    let p = &s.params;
    let (mut dt, mut limit) = stable_dt(p.cfl, p.h, p.eos.c0, u_max, p.nu, a_max);
    // A time step that collapsed far below the acoustic one means the accelerations ran away:
    // stop rather than crawl.
    let dt_acoustic = p.cfl * p.h / (p.eos.c0 + u_max);
    if !(dt >= DT_COLLAPSE * dt_acoustic) {
        return Err(BlowUp {
            step: s.step,
            t: s.t,
            id: s.parts.id[i_amax],
            what: format!(
                "has |du/dt| = {a_max:.3e} m/s², collapsing the time step to {dt:.3e} s ({} limit; acoustic {dt_acoustic:.3e} s)",
                limit.name()
            ),
        });
    }
    s.dt_stable = dt;
    if s.t + dt >= t_stop - 1e-9 * dt {
        if t_stop - s.t < dt {
            limit = DtLimit::Output;
        }
        dt = (t_stop - s.t).max(0.0);
    }
    s.dt = dt;
    s.dt_limit = limit;

    let mut acc_b = b0.clone();
    let mut mean_f = vec![crate::body::BodyForce::default(); s.bodies.len()];
    for st in 0..a.len() {
        if st > 0 {
            let c = a[st] * dt;
            for (k, b) in s.bodies.iter_mut().enumerate() {
                let (_, v, acc) = b.dofs();
                let (p0, v0) = b0[k];
                b.set_dofs(
                    std::array::from_fn(|d| p0[d] + c * v[d]),
                    std::array::from_fn(|d| v0[d] + c * acc[d]),
                );
                b.prescribe(t0 + c);
            }
            s.place_bodies(t0 + c);
            let dom = s.domain;
            let parts = &mut s.parts;
            parts.x[..nf]
                .par_iter_mut()
                .zip(x0.par_iter().zip(parts.u[..nf].par_iter()))
                .for_each(|(x, (x0, u))| *x = dom.wrap(x0 + u * c));
            parts.u[..nf]
                .par_iter_mut()
                .zip(u0.par_iter().zip(s.du.par_iter()))
                .for_each(|(u, (u0, du))| *u = u0 + du * c);
            parts.rho[..nf]
                .par_iter_mut()
                .zip(r0.par_iter().zip(s.drho.par_iter()))
                .for_each(|(r, (r0, dr))| *r = r0 + dr * c);
            s.rhs();
            s.body_forces();
            s.body_accelerations();
        }
        let w = b[st] * dt;
        if w != 0.0 {
            for (k, body) in s.bodies.iter().enumerate() {
                let (_, v, acc) = body.dofs();
                for d in 0..3 {
                    acc_b[k].0[d] += v[d] * w;
                    acc_b[k].1[d] += acc[d] * w;
                }
                mean_f[k].add_scaled(b[st], &body.force);
            }
            let parts = &s.parts;
            acc_x
                .par_iter_mut()
                .zip(parts.u[..nf].par_iter())
                .for_each(|(x, u)| *x += u * w);
            acc_u
                .par_iter_mut()
                .zip(s.du.par_iter())
                .for_each(|(u, du)| *u += du * w);
            acc_r
                .par_iter_mut()
                .zip(s.drho.par_iter())
                .for_each(|(r, dr)| *r += dr * w);
        }
    }
    let dom = s.domain;
    for (x, &xa) in s.parts.x[..nf].iter_mut().zip(&acc_x) {
        *x = dom.wrap(xa);
    }
    s.parts.u[..nf].copy_from_slice(&acc_u);
    s.parts.rho[..nf].copy_from_slice(&acc_r);
    s.work.stage = crate::scheme::StageCopies {
        x0,
        u0,
        r0,
        acc_x,
        acc_u,
        acc_r,
    };
    s.t += dt;
    s.step += 1;
    for (k, b) in s.bodies.iter_mut().enumerate() {
        b.set_dofs(acc_b[k].0, acc_b[k].1);
        b.prescribe(s.t);
        b.step_force = mean_f[k];
    }
    let t_new = s.t;
    s.place_bodies(t_new);
    check_finite(s)?;
    let u_max = max_speed(&s.parts.u[..nf]);
    s.apply_shifting(u_max);
    check_finite(s)?;
    Ok(())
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
