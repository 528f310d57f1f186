//! Fluid and bodies (model.md eqs. 19–23): placing the bodies' ghosts, the force and torque of
//! the fluid on each body, the bodies' accelerations, and the domain faces a body must not pass.

use super::*;
use crate::body::options::{Coupling, PressureForm, PressureReference};
use crate::body::{Body, BodyForce};
use crate::particles::Particles;
use crate::terms::momentum::{self, K_VISCOUS};
use crate::V2;

/// The ambient level a (Pa) of the reference p̂(x) = a + ρ0 g·(x − r_c) round `body`: the
/// volume-weighted mean of p − ρ0 g·(x − r_c) over the fluid particles now inside its
/// body-frame box grown by the kernel support `margin` (which holds every particle that
/// interacts with it; from the current positions, not the cut mask of the last neighbour
/// rebuild, so that a resumed run uses the same set); 0 with none there.
/// `bodies.pressure_reference = "ambient"` (`case::PressureReference`).
fn ambient_pressure(parts: &Particles, vol: &[f64], body: &Body, margin: f64, rho0_g: V2) -> f64 {
    let rc = body.centroid;
    let (lo, hi) = body.frame_box(margin);
    // Gathered in parallel, summed in particle order: the same bits on any number of threads.
    let terms: Vec<(f64, f64)> = (0..parts.n_fluid)
        .into_par_iter()
        .with_min_len(1024)
        .filter(|&i| body.in_frame_box(parts.x[i], (lo, hi)))
        .map(|i| (vol[i], vol[i] * (parts.p[i] - rho0_g.dot(&(parts.x[i] - rc)))))
        .collect();
    let (sv, svp) = terms.iter().fold((0.0, 0.0), |a, c| (a.0 + c.0, a.1 + c.1));
    if sv > 0.0 {
        svp / sv
    } else {
        0.0
    }
}

impl Solver {
    /// Whether side `side` (0 low, 1 high) of axis k is closed: a wall there, or, in a case with no
    /// walls at all, any side that is not periodic.
    pub fn closed_side(&self, k: usize, side: usize) -> bool {
        let any_wall = self.params.closed.iter().flatten().any(|&c| c);
        !self.domain.periodic[k] && (!any_wall || self.params.closed[k][side])
    }

    /// Which closed sides of the domain ([[left, right], [bottom, top]]) point x lies beyond.
    pub fn faces_past(&self, x: V2) -> [[bool; 2]; 2] {
        let d = &self.domain;
        std::array::from_fn(|k| {
            [
                self.closed_side(k, 0) && x[k] < d.min[k],
                self.closed_side(k, 1) && x[k] > d.max[k],
            ]
        })
    }

    /// The closed sides each body's ghosts lie beyond, [[left, right], [bottom, top]] (at the start:
    /// `Solver::body_faces_at_start`).
    pub fn body_faces(&self) -> Vec<[[bool; 2]; 2]> {
        self.bodies
            .iter()
            .map(|b| {
                b.range().fold([[false; 2]; 2], |acc, g| {
                    let f = self.faces_past(self.parts.x[g]);
                    std::array::from_fn(|k| [acc[k][0] || f[k][0], acc[k][1] || f[k][1]])
                })
            })
            .collect()
    }

    /// Move every body's ghosts to time t with the bodies' current frame state (X, V, A):
    /// positions, velocities and accelerations from the analytic kinematics (model.md, "The
    /// fish"); then the centroids and the cut masks.
    pub fn place_bodies(&mut self, t: f64) {
        self.t_stage = t;
        if self.bodies.is_empty() {
            return;
        }
        for b in &mut self.bodies {
            b.sync(t);
            let r = b.range();
            let placed: Vec<(V2, V2, V2)> = (0..b.mat.len()).into_par_iter().map(|k| b.ghost(k, t)).collect();
            for (k, (x, u, a)) in placed.into_iter().enumerate() {
                let i = r.start + k;
                self.parts.x[i] = x;
                self.parts.u[i] = u;
                self.parts.a_ghost[i] = a;
            }
        }
        self.update_cut_mask();
    }

    /// Recompute the per-particle body masks (after the bodies moved or the fluid was reordered).
    pub(crate) fn update_cut_mask(&mut self) {
        if self.bodies.is_empty() {
            return;
        }
        let support = self.params.kernel.support();
        let boxes: Vec<(V2, V2)> = self.bodies.iter().map(|b| b.frame_box(support)).collect();
        let bodies = &self.bodies;
        let x = &self.parts.x;
        self.cut_mask.resize(x.len(), 0);
        self.cut_mask.par_iter_mut().zip(x.par_iter()).for_each(|(m, &xi)| {
            let mut bits = 0u32;
            for (b, (body, &bx)) in bodies.iter().zip(&boxes).enumerate() {
                if body.in_frame_box(xi, bx) {
                    bits |= 1 << b;
                }
            }
            *m = bits;
        });
    }

    /// Force, torque and power of the fluid on each body (model.md eqs. 20–21, the corrected
    /// sign and K): F = −Σ_{i∈fluid} Σ_{j∈body} [F_ij + K μ π_ij] ∇_iW_ij V_i V_j, with the
    /// momentum equation's viscous term and, for the pressure, eq. 10's sum form on the
    /// pressures less p̂ for every pair (`PressureForm::Sum`, default; `Fluid`: the form the fluid
    /// particle takes, which misses the pressure of interior fluid in tension); torque about the
    /// deformed body's centroid.
    /// Call right after `rhs`.
    pub fn body_forces(&mut self) {
        if self.bodies.is_empty() {
            return;
        }
        let nf = self.parts.n_fluid;
        let ctx = self.ctx();
        let parts = &self.parts;
        let vol = &self.vol;
        let gs = &self.ghost_s;
        let k_mu = K_VISCOUS * self.params.eos.rho0 * self.params.nu;
        let mask = &self.cut_mask;
        let nl = &self.nl;
        let mut forces = vec![(BodyForce::default(), [[0.0; 3]; 3]); self.bodies.len()];
        for (b, body) in self.bodies.iter().enumerate() {
            let range = body.range();
            let (first, length) = (body.first, body.length);
            let mat = &body.mat;
            let rc = body.centroid;
            let implicit = body.coupling == Coupling::Implicit;
            let sum_form_force = body.pressure_form == PressureForm::Sum;
            // p̂(x) = a + ρ0 g·(x − r_c) (`PressureReference::Ambient`), else 0.
            let ambient = body.pressure_reference == PressureReference::Ambient;
            let pg = if ambient {
                self.params.gravity * self.params.eos.rho0
            } else {
                V2::zeros()
            };
            let pa = if ambient {
                ambient_pressure(parts, vol, body, self.params.kernel.support(), pg)
            } else {
                0.0
            };
            let phat = |x: V2| pa + pg.dot(&(x - rc));
            let per: Vec<(BodyForce, [[f64; 3]; 3])> = (0..nf)
                .into_par_iter()
                .with_min_len(256)
                .with_max_len(crate::pairs::neighbours::TASK)
                .filter(|&i| mask[i] & (1 << b) != 0)
                .map(|i| {
                    let (pi, ui) = (parts.p[i], parts.u[i]);
                    // Eq. 10's sum form (`PressureForm::Sum`), or the one the fluid particle
                    // takes from its own pressure; the pressures are those less p̂.
                    let sum_form = sum_form_force || takes_sum_form(parts, i, &self.params, mask);
                    let pi_r = pi - phat(parts.x[i]);
                    let mut f = BodyForce::default();
                    let mut jac = [[0.0; 3]; 3];
                    ctx.pairs(i, nl.of(i), |j, d, _, fw| {
                        if !range.contains(&j) {
                            return;
                        }
                        let gw = d * fw;
                        let visc = ghost_viscous_term(parts, k_mu, ui, j, d);
                        let f_ij = momentum::pressure_term_in(sum_form, pi_r, parts.p[j] - phat(parts.x[i] + d));
                        let vv = vol[i] * vol[j];
                        // Force on the fluid particle i from ghost j; the body feels minus it.
                        let fp = gw * (f_ij * vv);
                        let fv = gw * (visc * vv);
                        f.f_pressure -= fp;
                        let q = ((mat[j - first].x / length * 4.0).floor().max(0.0) as usize).min(3);
                        f.fx_pressure_quarters[q] -= fp.x;
                        f.f_viscous -= fv;
                        let rj = parts.x[j] - rc;
                        f.torque -= rj.x * (fp + fv).y - rj.y * (fp + fv).x;
                        f.power += (fp + fv).dot(&parts.u[j]);
                        f.per_pa += gw * (2.0 * vv);
                        if implicit {
                            // ∂F_ij/∂p_j = −1 in both forms of eq. 10, so the body's
                            // [F, T] moves with p_j by g = [∇W, r_j × ∇W] V_i V_j, and p_j with
                            // the body's [a, α] by −s_j·[1, k̂ × r_j] (eq. 19, a_g = a + α k̂ × r_j + …).
                            let g = [gw.x * vv, gw.y * vv, (rj.x * gw.y - rj.y * gw.x) * vv];
                            let s = gs[j - nf];
                            let dp = [-s.x, -s.y, s.x * rj.y - s.y * rj.x];
                            for (row, gr) in jac.iter_mut().zip(g) {
                                for (e, dc) in row.iter_mut().zip(dp) {
                                    *e += gr * dc;
                                }
                            }
                        }
                    });
                    (f, jac)
                })
                .collect();
            let mut tot = BodyForce::default();
            let mut jac = [[0.0; 3]; 3];
            for (f, jf) in per {
                tot.add_scaled(1.0, &f);
                for (r, rf) in jac.iter_mut().zip(jf) {
                    for (e, ef) in r.iter_mut().zip(rf) {
                        *e += ef;
                    }
                }
            }
            // p̂'s exact share: −∮ p̂ n dS = −A ρ0 g on the body (the buoyancy), no torque about
            // r_c, and the power A ρ0 g·v_c its force on the fluid takes (the area's own small
            // change, which a uniform a would work on, left out).
            tot.f_pressure -= pg * body.area;
            let vc = if body.free[2] { body.vc } else { body.v };
            tot.power += body.area * pg.dot(&vc);
            tot.f = tot.f_pressure + tot.f_viscous;
            forces[b] = (tot, jac);
        }
        for (b, (f, jac)) in forces.into_iter().enumerate() {
            self.bodies[b].force = f;
            self.bodies[b].jac = jac;
        }
    }

    /// Accelerations of the bodies' free degrees of freedom from their last forces and torques
    /// (model.md eqs. 22–23, `Body::accelerate`); the held ones were set by `Body::prescribe`
    /// when the stage's bodies were placed.
    pub fn body_accelerations(&mut self) {
        let g = self.params.gravity;
        for b in &mut self.bodies {
            b.accelerate(g);
        }
    }
}

/// The bodies' share of one step of the integrator's tableau: the rigid state ([x, y, φ] and
/// its rates, `Body::dofs`) at the step's start, the running Runge–Kutta sums, and the
/// weighted sum of the stages' forces (the step's mean force).
#[derive(Clone, Default)]
pub(crate) struct BodyStages {
    start: Vec<([f64; 3], [f64; 3])>,
    sum: Vec<([f64; 3], [f64; 3])>,
    mean_force: Vec<BodyForce>,
}

impl Solver {
    /// The right-hand side of a stage (`rhs`), then the fluid's force on every body (eqs.
    /// 20–21) and the bodies' accelerations (eqs. 22–23): the paper's parallel staggered
    /// coupling. Returns `rhs`'s largest |du/dt| and its particle.
    pub fn evaluate(&mut self) -> (f64, usize) {
        let r = self.rhs();
        self.body_forces();
        self.body_accelerations();
        r
    }

    /// At a step's start: the rigid state the stages start from.
    pub(crate) fn begin_body_stages(&mut self) {
        let start: Vec<([f64; 3], [f64; 3])> = self
            .bodies
            .iter()
            .map(|b| {
                let (p, v, _) = b.dofs();
                (p, v)
            })
            .collect();
        self.work.bodies = BodyStages {
            sum: start.clone(),
            start,
            mean_force: vec![BodyForce::default(); self.bodies.len()],
        };
    }

    /// The rigid state of the stage at offset `c` (s) from the step's start: position and rate
    /// advanced by c times the last stage's rates, the held degrees of freedom prescribed at
    /// `t`, the ghosts placed there (with the acceleration of the stage before).
    pub(crate) fn body_stage(&mut self, c: f64, t: f64) {
        for (k, b) in self.bodies.iter_mut().enumerate() {
            let (_, v, acc) = b.dofs();
            let (p0, v0) = self.work.bodies.start[k];
            b.set_dofs(
                std::array::from_fn(|d| p0[d] + c * v[d]),
                std::array::from_fn(|d| v0[d] + c * acc[d]),
            );
            b.prescribe(t);
        }
        self.place_bodies(t);
    }

    /// Add this stage's rates times `w` (s) to the running sums, and its force with the
    /// tableau's weight `b`.
    pub(crate) fn accumulate_body_stage(&mut self, w: f64, b: f64) {
        let st = &mut self.work.bodies;
        for (k, body) in self.bodies.iter().enumerate() {
            let (_, v, acc) = body.dofs();
            for d in 0..3 {
                st.sum[k].0[d] += v[d] * w;
                st.sum[k].1[d] += acc[d] * w;
            }
            st.mean_force[k].add_scaled(b, &body.force);
        }
    }

    /// At a step's end (time `t`): the summed rigid state, the held degrees of freedom
    /// prescribed, the step's mean force (`Body::step_force`), the ghosts placed.
    pub(crate) fn end_body_stages(&mut self, t: f64) {
        let st = std::mem::take(&mut self.work.bodies);
        for (k, b) in self.bodies.iter_mut().enumerate() {
            b.set_dofs(st.sum[k].0, st.sum[k].1);
            b.prescribe(t);
            b.step_force = st.mean_force[k];
        }
        self.place_bodies(t);
    }
}
