//! Explicit Runge–Kutta time integration of (r, u, ρ) of the fluid (model.md, "Time
//! integration"), with shifting after the step.
//!
//! Both schemes have a Butcher tableau with only a sub-diagonal, so a stage state is
//! y0 + a_s Δt k_{s−1}: classical RK4 (a = 0, ½, ½, 1; b = ⅙, ⅓, ⅓, ⅙) and the explicit midpoint
//! rule (a = 0, ½; b = 0, 1). Δt is chosen after the first right-hand side, from the
//! accelerations it gave (model.md's force limit) and the current U_max.

use crate::case::Integrator;
pub use crate::guard::{check_finite, BlowUp};
use crate::scheme::Solver;
use crate::timestep::{stable_dt, DtLimit};
use crate::V2;
use rayon::prelude::*;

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

    // The bodies' free degrees of freedom go through the same tableau (`Solver::body_stage`,
    // model.md eqs. 22–23); each stage's right-hand side includes their forces (`evaluate`).
    let t0 = s.t;
    s.begin_body_stages();
    let (a_max, i_amax) = s.evaluate();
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

    for st in 0..a.len() {
        if st > 0 {
            let c = a[st] * dt;
            s.body_stage(c, t0 + c);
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
            s.evaluate();
        }
        let w = b[st] * dt;
        if w != 0.0 {
            s.accumulate_body_stage(w, b[st]);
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
    let t_new = s.t;
    s.end_body_stages(t_new);
    check_finite(s)?;
    let u_max = max_speed(&s.parts.u[..nf]);
    s.apply_shifting(u_max);
    check_finite(s)?;
    Ok(())
}
