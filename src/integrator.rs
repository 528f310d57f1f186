//! Explicit Runge–Kutta time integration of (r, u, ρ) of the fluid (model.md, "Time
//! integration"), with shifting after the step.
//!
//! Both schemes have a Butcher tableau with only a sub-diagonal, so a stage state is
//! y0 + a_s Δt k_{s−1}: classical RK4 (a = 0, ½, ½, 1; b = ⅙, ⅓, ⅓, ⅙) and the explicit midpoint
//! rule (a = 0, ½; b = 0, 1). Δt is chosen after the first right-hand side, from the
//! accelerations it gave (model.md's force limit) and the current U_max.

use crate::case::Integrator;
pub use crate::guard::{check_finite, BlowUp};
use crate::scheme::{Solver, StageCopies};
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
pub fn step(s: &mut Solver, t_stop: f64) -> Result<(), BlowUp> {
    s.ensure_sorted_neighbours();
    let (a, b) = weights(s);
    let mut st = begin(s);
    let (a_max, i_amax) = s.evaluate();
    let (dt, limit) = stable_step(s, a_max, i_amax)?;
    let dt = land_on(s, dt, limit, t_stop);
    for k in 0..a.len() {
        if k > 0 {
            stage_state(s, &st, a[k] * dt);
            s.evaluate();
        }
        accumulate(s, &mut st, b[k] * dt, b[k]);
    }
    finish(s, st, dt)?;
    let u_max = max_speed(&s.parts.u[..s.parts.n_fluid]);
    s.apply_shifting(u_max);
    check_finite(s)
}

/// The tableau of the solver's integrator: stage offsets a and weights b.
pub fn weights(s: &Solver) -> (&'static [f64], &'static [f64]) {
    tableau(s.params.integrator)
}

/// At a step's start: the integrator's copies of the fluid state (the solver's work arrays,
/// handed back by `finish`) and the bodies' rigid state.
pub fn begin(s: &mut Solver) -> StageCopies {
    let nf = s.parts.n_fluid;
    let mut st = std::mem::take(&mut s.work.stage);
    for (v, from) in [
        (&mut st.x0, &s.parts.x[..nf]),
        (&mut st.u0, &s.parts.u[..nf]),
        (&mut st.acc_x, &s.parts.x[..nf]),
        (&mut st.acc_u, &s.parts.u[..nf]),
    ] {
        v.clear();
        v.extend_from_slice(from);
    }
    for v in [&mut st.r0, &mut st.acc_r] {
        v.clear();
        v.extend_from_slice(&s.parts.rho[..nf]);
    }
    st.t0 = s.t;
    // The bodies' free degrees of freedom go through the same tableau (`Solver::body_stage`,
    // model.md eqs. 22–23); each stage's right-hand side includes their forces (`evaluate`).
    s.begin_body_stages();
    st
}

/// The stable Δt (s) and its limit after the step's first right-hand side, whose largest
/// |du/dt| is `a_max` at fluid particle `i_amax`; Err if it collapsed (a blow-up).
#[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN Δt must take the blow-up branch
pub fn stable_step(s: &Solver, a_max: f64, i_amax: usize) -> Result<(f64, DtLimit), BlowUp> {
    let u_max = max_speed(&s.parts.u[..s.parts.n_fluid]);
    let p = &s.params;
    let (dt, limit) = stable_dt(p.cfl, p.h, p.eos.c0, u_max, p.nu, a_max);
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
    Ok((dt, limit))
}

/// The step to take (s): the stable `dt` (with its `limit`), shortened to land on `t_stop`
/// when that is near; records both on the solver.
pub fn land_on(s: &mut Solver, mut dt: f64, mut limit: DtLimit, t_stop: f64) -> f64 {
    s.dt_stable = dt;
    if s.t + dt >= t_stop - 1e-9 * dt {
        if t_stop - s.t < dt {
            limit = DtLimit::Output;
        }
        dt = (t_stop - s.t).max(0.0);
    }
    s.dt = dt;
    s.dt_limit = limit;
    dt
}

/// The state of the stage at offset `c` (s) from the step's start: y0 + c k of the last
/// stage's rates, for the fluid and the bodies.
pub fn stage_state(s: &mut Solver, st: &StageCopies, c: f64) {
    let nf = s.parts.n_fluid;
    s.body_stage(c, st.t0 + c);
    let dom = s.domain;
    let parts = &mut s.parts;
    parts.x[..nf]
        .par_iter_mut()
        .zip(st.x0.par_iter().zip(parts.u[..nf].par_iter()))
        .for_each(|(x, (x0, u))| *x = dom.wrap(x0 + u * c));
    parts.u[..nf]
        .par_iter_mut()
        .zip(st.u0.par_iter().zip(s.du.par_iter()))
        .for_each(|(u, (u0, du))| *u = u0 + du * c);
    parts.rho[..nf]
        .par_iter_mut()
        .zip(st.r0.par_iter().zip(s.drho.par_iter()))
        .for_each(|(r, (r0, dr))| *r = r0 + dr * c);
}

/// Add the stage's rates times `w` = b Δt (s) to the running sums (nothing when b = 0).
pub fn accumulate(s: &mut Solver, st: &mut StageCopies, w: f64, b: f64) {
    if w == 0.0 {
        return;
    }
    s.accumulate_body_stage(w, b);
    let parts = &s.parts;
    let nf = parts.n_fluid;
    st.acc_x
        .par_iter_mut()
        .zip(parts.u[..nf].par_iter())
        .for_each(|(x, u)| *x += u * w);
    st.acc_u
        .par_iter_mut()
        .zip(s.du.par_iter())
        .for_each(|(u, du)| *u += du * w);
    st.acc_r
        .par_iter_mut()
        .zip(s.drho.par_iter())
        .for_each(|(r, dr)| *r += dr * w);
}

/// The step's end: the sums become the state, time advances by `dt`, the bodies take their
/// new state; Err if the state is not finite.
pub fn finish(s: &mut Solver, st: StageCopies, dt: f64) -> Result<(), BlowUp> {
    let nf = s.parts.n_fluid;
    let dom = s.domain;
    for (x, &xa) in s.parts.x[..nf].iter_mut().zip(&st.acc_x) {
        *x = dom.wrap(xa);
    }
    s.parts.u[..nf].copy_from_slice(&st.acc_u);
    s.parts.rho[..nf].copy_from_slice(&st.acc_r);
    s.work.stage = st;
    s.t += dt;
    s.step += 1;
    let t_new = s.t;
    s.end_body_stages(t_new);
    check_finite(s)
}
