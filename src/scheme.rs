//! The δ+-SPH scheme: the one place that knows the order of the terms (model.md).
//!
//! Right-hand side at a stage: EOS (eq. 1) → ghost pressure and velocity (eq. 19) →
//! renormalisation B, L, λ (eqs. 2–3) → renormalised density gradient (eq. 8) → continuity with
//! δ-diffusion (eqs. 4–7) and momentum (eqs. 9–12) in one fused pair loop.
//! After each step: λ and normals at the new positions, then shifting (eqs. 14–18).

use crate::case::Integrator;
use crate::domain::Domain;
use crate::kernel::WendlandC2;
use crate::neighbours::NeighbourList;
use crate::particles::{Particles, SurfaceClass};
use crate::terms::continuity::{self, Diffusion};
use crate::terms::eos::LinearEos;
use crate::terms::momentum::{self, K_VISCOUS};
use crate::terms::renormalisation as renorm;
use crate::terms::shifting::{self, Shifting, Sun2017, SurfaceDetector};
use crate::terms::{vorticity, wall, PairCtx};
use crate::body::{Body, BodyForce, Cut};
use crate::{M2, V2};
use rayon::prelude::*;

/// Everything the scheme needs that does not change during a run.
#[derive(Clone, Debug)]
pub struct Params {
    pub kernel: WendlandC2,
    pub eos: LinearEos,
    /// ν (m²/s).
    pub nu: f64,
    /// Body force per unit mass (m/s²).
    pub gravity: V2,
    pub diffusion: Diffusion,
    /// δ (–).
    pub delta: f64,
    pub shifting: Shifting,
    pub sun: Sun2017,
    /// Largest shift per step (m).
    pub max_shift: f64,
    /// Correct the shifted particle's velocity to first order, u += ⟨∇u⟩^L·δr.
    pub shift_correction: bool,
    pub detector: SurfaceDetector,
    /// Initial spacing Δx (m).
    pub dx: f64,
    /// Smoothing length h (m).
    pub h: f64,
    /// Verlet skin (m).
    pub skin: f64,
    /// Acoustic CFL number (–).
    pub cfl: f64,
    pub integrator: Integrator,
    /// Which sides of the domain are closed by a wall: [[left, right], [bottom, top]]. Leaving
    /// through a closed side is a blow-up; an open side (a tank's open top) lets splashes fly.
    pub closed: [[bool; 2]; 2],
}

/// F_ij and K μ π_ij (Pa) of the momentum equation (eqs. 10–12) between fluid particle i
/// (pressure p_i, velocity u_i, classed interior or not) and particle j at r_ji = d, |d| = r:
/// fluid–fluid with the tensile switch, fluid–ghost with the wall form and, for no-slip, u*_g.
/// `rhs` and `body_forces` share it, so a body feels exactly what its fluid feels.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn momentum_pair_terms(parts: &Particles, nf: usize, k_mu: f64, p_i: f64, u_i: V2, interior: bool, j: usize, d: V2, r: f64) -> (f64, f64) {
    if j < nf {
        (momentum::pressure_term(p_i, parts.p[j], interior), k_mu * momentum::pi_ij(parts.u[j] - u_i, d, r * r))
    } else {
        let visc = if parts.no_slip[j] { k_mu * momentum::pi_ij(parts.u_visc[j] - u_i, d, r * r) } else { 0.0 };
        (momentum::wall_pressure_term(p_i, parts.p[j], interior), visc)
    }
}

/// The state of a run and the work arrays of the scheme.
pub struct Solver {
    pub params: Params,
    pub domain: Domain,
    pub parts: Particles,
    pub nl: NeighbourList,
    /// Simulated time (s).
    pub t: f64,
    /// Steps taken.
    pub step: u64,
    /// Last time step (s).
    pub dt: f64,
    /// The step the stability limits allowed for the last step, before shortening to land on
    /// an output time (s).
    pub dt_stable: f64,
    pub dt_limit: crate::timestep::DtLimit,
    /// Shifts clamped to `max_shift` so far.
    pub clamped_shifts: u64,
    /// Particle volumes m/ρ (m²), all particles.
    pub(crate) vol: Vec<f64>,
    pub(crate) drho: Vec<f64>,
    pub(crate) du: Vec<V2>,
    pub(crate) shift: Vec<V2>,
    /// ⟨∇u⟩^L at the shift pass (for the Taylor correction of the shifted velocity).
    pub(crate) grad_u: Vec<M2>,
    /// Moving bodies; their ghosts are particles `bodies[b].range()`.
    pub bodies: Vec<Body>,
    /// Per particle, the bit mask of the bodies whose frame box (grown by the kernel support)
    /// holds it: only such pairs are tested against the thin-body cut.
    pub(crate) cut_mask: Vec<u32>,
    /// Time (s) of the integrator stage the bodies are placed at.
    pub t_stage: f64,
}

impl Solver {
    pub fn new(params: Params, domain: Domain, parts: Particles) -> Self {
        Self::with_bodies(params, domain, parts, Vec::new())
    }

    /// A solver whose particles include the ghosts of `bodies` (see `setup::particles_and_bodies`).
    pub fn with_bodies(params: Params, domain: Domain, parts: Particles, bodies: Vec<Body>) -> Self {
        let n = parts.len();
        let nf = parts.n_fluid;
        let mut s = Solver {
            params,
            domain,
            parts,
            nl: NeighbourList::default(),
            t: 0.0,
            step: 0,
            dt: 0.0,
            dt_stable: 0.0,
            dt_limit: crate::timestep::DtLimit::Acoustic,
            clamped_shifts: 0,
            vol: vec![0.0; n],
            drho: vec![0.0; nf],
            du: vec![V2::zeros(); nf],
            shift: vec![V2::zeros(); nf],
            grad_u: vec![M2::zeros(); nf],
            bodies,
            cut_mask: Vec::new(),
            t_stage: 0.0,
        };
        s.place_bodies(0.0);
        s.rebuild_neighbours(true);
        // Classes (and λ, normals) of the initial state: the pressure term needs them.
        s.surface(None);
        s
    }

    /// Whether the stage needs B, L and λ.
    fn needs_renormalisation(&self) -> bool {
        self.params.diffusion.needs_gradient()
    }

    /// Rebuild the neighbour lists; with `sort`, first reorder the fluid particles by cell so
    /// that neighbours sit close in memory (only between steps, never inside one).
    pub fn rebuild_neighbours(&mut self, sort: bool) {
        let nf = self.parts.n_fluid;
        let radius = self.params.kernel.support() + self.params.skin;
        if sort && nf > 1 {
            let grid = crate::neighbours::Grid::new(&self.parts.x[..nf], &self.domain, radius);
            let mut keyed: Vec<(usize, usize)> =
                (0..nf).map(|i| (grid.cell_index(self.parts.x[i]), i)).collect();
            keyed.sort_unstable();
            let perm: Vec<usize> = keyed.into_iter().map(|(_, i)| i).collect();
            if perm.iter().enumerate().any(|(k, &i)| k != i) {
                self.parts.permute_fluid(&perm);
                self.update_cut_mask();
            }
        }
        let x = self.parts.x.clone();
        self.build_lists_at(&x);
    }

    /// Build the neighbour lists at positions `x` (the current ones, or a checkpoint's build
    /// positions) without reordering.
    pub fn build_lists_at(&mut self, x: &[V2]) {
        let nf = self.parts.n_fluid;
        // Fluid particles see everyone; ghosts need only fluid neighbours.
        let accept = move |i: usize, j: usize| i < nf || j < nf;
        let builds = self.nl.builds;
        self.nl = NeighbourList::build(
            x,
            &self.domain,
            self.params.kernel.support(),
            self.params.skin,
            &accept,
        );
        self.nl.builds += builds;
    }

    fn ensure_neighbours(&mut self) {
        if self.nl.stale(&self.parts.x, &self.domain) {
            self.rebuild_neighbours(false);
        }
    }

    fn ctx(&self) -> PairCtx<'_> {
        let cut = (!self.bodies.is_empty()).then_some(Cut { mask: &self.cut_mask, bodies: &self.bodies, t: self.t_stage });
        PairCtx { x: &self.parts.x, domain: &self.domain, kernel: &self.params.kernel, cut }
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
            let r = b.range();
            let placed: Vec<(V2, V2, V2)> = (0..b.mat.len()).into_par_iter().map(|k| b.ghost(k, t)).collect();
            for (k, (x, u, a)) in placed.into_iter().enumerate() {
                let i = r.start + k;
                self.parts.x[i] = x;
                self.parts.u[i] = u;
                self.parts.a_ghost[i] = a;
            }
            b.centroid = b.centroid_at(t);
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
            for (b, (body, (lo, hi))) in bodies.iter().zip(&boxes).enumerate() {
                let q = body.to_body(xi);
                if q.x >= lo.x && q.x <= hi.x && q.y >= lo.y && q.y <= hi.y {
                    bits |= 1 << b;
                }
            }
            *m = bits;
        });
    }

    /// Force, torque and power of the fluid on each body (model.md eqs. 20–21, the corrected
    /// sign and K): F = −Σ_{i∈fluid} Σ_{j∈body} [F_ij + K μ π_ij] ∇_iW_ij V_i V_j, with the same
    /// pair terms as the momentum equation; torque about the deformed body's centroid.
    /// Call right after `rhs`.
    pub fn body_forces(&mut self) {
        if self.bodies.is_empty() {
            return;
        }
        let nf = self.parts.n_fluid;
        let ctx = self.ctx();
        let parts = &self.parts;
        let vol = &self.vol;
        let k_mu = K_VISCOUS * self.params.eos.rho0 * self.params.nu;
        let mask = &self.cut_mask;
        let nl = &self.nl;
        let mut forces = vec![BodyForce::default(); self.bodies.len()];
        for (b, body) in self.bodies.iter().enumerate() {
            let range = body.range();
            let rc = body.centroid;
            let per: Vec<BodyForce> = (0..nf)
                .into_par_iter()
                .with_min_len(256)
                .filter(|&i| mask[i] & (1 << b) != 0)
                .map(|i| {
                    let (pi, ui) = (parts.p[i], parts.u[i]);
                    let interior = parts.class[i] == SurfaceClass::Interior;
                    let mut f = BodyForce::default();
                    ctx.pairs(i, nl.of(i), |j, d, r, fw| {
                        if !range.contains(&j) {
                            return;
                        }
                        let gw = d * fw;
                        let (f_ij, visc) = momentum_pair_terms(parts, nf, k_mu, pi, ui, interior, j, d, r);
                        let vv = vol[i] * vol[j];
                        // Force on the fluid particle i from ghost j; the body feels minus it.
                        let fp = gw * (f_ij * vv);
                        let fv = gw * (visc * vv);
                        f.f_pressure -= fp;
                        f.f_viscous -= fv;
                        let rj = parts.x[j] - rc;
                        f.torque -= rj.x * (fp + fv).y - rj.y * (fp + fv).x;
                        f.power += (fp + fv).dot(&parts.u[j]);
                    });
                    f
                })
                .collect();
            let mut tot = BodyForce::default();
            for f in per {
                tot.f_pressure += f.f_pressure;
                tot.f_viscous += f.f_viscous;
                tot.torque += f.torque;
                tot.power += f.power;
            }
            tot.f = tot.f_pressure + tot.f_viscous;
            forces[b] = tot;
        }
        for (b, f) in forces.into_iter().enumerate() {
            self.bodies[b].force = f;
        }
    }

    /// Accelerations of the bodies' free degrees of freedom from their last forces (model.md
    /// eq. 22: M dV/dt = M f + F); the held ones were set by `Body::prescribe` when the stage's
    /// bodies were placed.
    pub fn body_accelerations(&mut self) {
        let g = self.params.gravity;
        for b in &mut self.bodies {
            for k in 0..2 {
                if b.free[k] {
                    b.a[k] = g[k] + b.force.f[k] / b.mass;
                }
            }
        }
    }

    /// EOS for the fluid, ghost extrapolation, volumes.
    fn update_pressure_and_ghosts(&mut self) {
        let nf = self.parts.n_fluid;
        let eos = self.params.eos;
        {
            let (p, rho) = (&mut self.parts.p[..nf], &self.parts.rho[..nf]);
            p.par_iter_mut().zip(rho.par_iter()).for_each(|(p, r)| *p = eos.pressure(*r));
        }
        let n = self.parts.len();
        if n > nf {
            let ctx = self.ctx();
            let parts = &self.parts;
            let g = self.params.gravity;
            let nl = &self.nl;
            let out: Vec<(f64, V2)> = (nf..n)
                .into_par_iter()
                .with_min_len(64)
                .map(|i| {
                    wall::adami2012(
                        &ctx, &parts.p, &parts.rho, &parts.u, i, nl.of(i), g,
                        parts.a_ghost[i], parts.u[i], parts.no_slip[i],
                    )
                })
                .collect();
            for (k, (p, us)) in out.into_iter().enumerate() {
                let i = nf + k;
                self.parts.p[i] = p;
                self.parts.rho[i] = eos.density(p);
                self.parts.u_visc[i] = us;
            }
        }
        let (vol, m, rho) = (&mut self.vol, &self.parts.m, &self.parts.rho);
        vol.par_iter_mut().zip(m.par_iter().zip(rho.par_iter())).for_each(|(v, (m, r))| *v = m / r);
    }

    /// B, L and λ of the fluid particles (eqs. 2–3); ghosts keep L = I, λ = 1.
    fn renormalise(&mut self) {
        let nf = self.parts.n_fluid;
        let ctx = self.ctx();
        let vol = &self.vol;
        let mut out = vec![(M2::identity(), 1.0); nf];
        self.nl.par_fill(&mut out, |i, nb| renorm::correction(&renorm::moment_matrix(&ctx, vol, i, nb)));
        for (i, (l, lam)) in out.into_iter().enumerate() {
            self.parts.l[i] = l;
            self.parts.lambda[i] = lam;
        }
    }

    /// The right-hand side at the particles' current state: fills `drho`, `du` of the fluid.
    /// Returns the largest |du/dt| (m/s²) and the fluid particle that has it.
    pub fn rhs(&mut self) -> (f64, usize) {
        self.ensure_neighbours();
        self.update_pressure_and_ghosts();
        let nf = self.parts.n_fluid;
        if self.needs_renormalisation() {
            // B, L, λ and ⟨∇ρ⟩^L in one pair loop (eqs. 2, 3, 8).
            let ctx = self.ctx();
            let (vol, rho) = (&self.vol, &self.parts.rho);
            let mut out = vec![(M2::identity(), 1.0, V2::zeros()); nf];
            self.nl.par_fill(&mut out, |i, nb| {
                let (b, g) = renorm::moment_matrix_and_gradient(&ctx, vol, rho, i, nb);
                let (l, lam) = renorm::correction(&b);
                (l, lam, l * g)
            });
            for (i, (l, lam, g)) in out.into_iter().enumerate() {
                self.parts.l[i] = l;
                self.parts.lambda[i] = lam;
                self.parts.grad_rho[i] = g;
            }
        }
        let ctx = self.ctx();
        let p = &self.params;
        let parts = &self.parts;
        let vol = &self.vol;
        let mu = p.eos.rho0 * p.nu;
        let k_mu = K_VISCOUS * mu;
        let diff_coef = p.delta * p.h * p.eos.c0;
        let diffusion = p.diffusion;
        let gravity = p.gravity;
        let mut out = vec![(0.0, V2::zeros()); nf];
        self.nl.par_fill(&mut out, |i, nb| {
            let (pi, rhoi, ui, gi) = (parts.p[i], parts.rho[i], parts.u[i], parts.grad_rho[i]);
            // The latest classification (from the last shifting or output pass).
            let interior = parts.class[i] == SurfaceClass::Interior;
            let mut div = 0.0;
            let mut diff = 0.0;
            let mut acc = V2::zeros();
            ctx.pairs(i, nb, |j, d, r, f| {
                let gw = d * f;
                let vj = vol[j];
                let fluid_j = j < nf;
                div += continuity::divergence_pair(parts.u[j] - ui, gw, vj);
                // δ-diffusion between fluid particles only (see README: ghosts carry the
                // extrapolated, hydrostatically consistent density already).
                if fluid_j {
                    let psi = diffusion.psi(rhoi, parts.rho[j], gi, parts.grad_rho[j], d);
                    diff += continuity::diffusion_pair(psi, f, vj);
                }
                let (f_ij, visc) = momentum_pair_terms(parts, nf, k_mu, pi, ui, interior, j, d, r);
                acc += momentum::pair(f_ij, visc, gw, vj);
            });
            (-rhoi * div + diff_coef * diff, acc / rhoi + gravity)
        });
        let (mut amax, mut imax) = (0.0f64, 0);
        for (i, (dr, du)) in out.into_iter().enumerate() {
            self.drho[i] = dr;
            self.du[i] = du;
            let a = du.norm();
            if !(a <= amax) {
                amax = a;
                imax = i;
            }
        }
        (amax, imax)
    }

    /// λ, L, classes and normals of the fluid at the current positions (for shifting and for
    /// output). Also fills `shift` with the raw Sun 2017 δr when `with_shift` is given as
    /// Some(U_max Δt / h).
    pub fn surface(&mut self, cfl_ma: Option<f64>) {
        self.ensure_neighbours();
        self.update_pressure_and_ghosts();
        let nf = self.parts.n_fluid;
        let h = self.params.h;
        match cfl_ma {
            None => self.renormalise(),
            Some(c) => {
                // B, L, λ and the raw Sun 2017 shift in one pair loop (the shift needs no λ), with
                // ⟨∇u⟩^L for the optional Taylor correction.
                let ctx = self.ctx();
                let (parts, vol) = (&self.parts, &self.vol);
                let (sun, kernel, correct) = (self.params.sun, self.params.kernel, self.params.shift_correction);
                let mut out = vec![(M2::identity(), 1.0, V2::zeros(), M2::zeros()); nf];
                self.nl.par_fill(&mut out, |i, nb| {
                    let (rhoi, ui) = (parts.rho[i], parts.u[i]);
                    let mut b = renorm::MomentSum::default();
                    let mut s = V2::zeros();
                    let mut gu = M2::zeros();
                    ctx.pairs(i, nb, |j, d, r, f| {
                        let gw = d * f;
                        b.add(d, f * vol[j]);
                        s += sun.pair(kernel.w(r), gw, parts.m[j], rhoi, parts.rho[j]);
                        if correct && j < nf {
                            gu += (parts.u[j] - ui) * (gw * vol[j]).transpose();
                        }
                    });
                    let (l, lam) = renorm::correction(&b.matrix());
                    (l, lam, -c * (2.0 * h) * (2.0 * h) * s, gu * l.transpose())
                });
                for (i, (l, lam, dr, gu)) in out.into_iter().enumerate() {
                    self.parts.l[i] = l;
                    self.parts.lambda[i] = lam;
                    self.shift[i] = dr;
                    self.grad_u[i] = gu;
                }
            }
        }
        let ctx = self.ctx();
        let parts = &self.parts;
        let vol = &self.vol;
        let detector = self.params.detector;
        let mut out = vec![(V2::zeros(), SurfaceClass::Interior); nf];
        self.nl.par_fill(&mut out, |i, nb| {
            // ∇λ over the fluid only (eq. 18): ghosts carry no λ of their own.
            let n = shifting::normal(renorm::gradient_over(&ctx, vol, &parts.lambda, &parts.l[i], i, nb, nf), h);
            let lam = parts.lambda[i];
            let class = match detector {
                SurfaceDetector::Lambda => shifting::classify(lam),
                SurfaceDetector::Marrone2010 => {
                    if lam < shifting::MARRONE_LAMBDA_FREE {
                        SurfaceClass::FreeSurface
                    } else if lam > shifting::LAMBDA_INTERIOR {
                        SurfaceClass::Interior
                    } else {
                        // Fluid and body ghosts: a wall above the waterline is not fluid, so the
                        // contact line stays on the free surface, but a submerged body is matter.
                        let mut rel = Vec::with_capacity(nb.len());
                        ctx.pairs(i, nb, |j, d, _, _| {
                            if j < nf || parts.kind[j] == crate::particles::Kind::Body {
                                rel.push(d)
                            }
                        });
                        if shifting::scan_region_occupied(n, h, rel.into_iter()) {
                            SurfaceClass::NearSurface
                        } else {
                            SurfaceClass::FreeSurface
                        }
                    }
                }
            };
            (n, class)
        });
        for (i, (n, class)) in out.into_iter().enumerate() {
            self.parts.normal[i] = n;
            self.parts.class[i] = class;
        }
    }

    /// Shift the fluid after a step (eqs. 14–18), by class, clamped to `max_shift`.
    pub fn apply_shifting(&mut self, u_max: f64) {
        if self.params.shifting == Shifting::None {
            return;
        }
        let cfl_ma = u_max * self.dt / self.params.h;
        self.surface(Some(cfl_ma));
        let nf = self.parts.n_fluid;
        let lim = self.params.max_shift;
        let mut clamped = 0;
        for i in 0..nf {
            let mut dr = shifting::by_class(self.shift[i], self.parts.class[i], self.parts.normal[i]);
            let len = dr.norm();
            if len > lim {
                dr *= lim / len;
                clamped += 1;
            }
            if self.params.shift_correction {
                // First-order Taylor correction: the particle carries u(r + δr) ≈ u + ∇u·δr.
                self.parts.u[i] += self.grad_u[i] * dr;
            }
            self.parts.x[i] = self.domain.wrap(self.parts.x[i] + dr);
        }
        self.clamped_shifts += clamped;
    }

    /// Vorticity ω_z of the fluid (1/s); call after `surface` so L is current.
    pub fn vorticity(&self) -> Vec<f64> {
        let nf = self.parts.n_fluid;
        let ctx = self.ctx();
        let (vol, u, l) = (&self.vol, &self.parts.u, &self.parts.l);
        let mut w = vec![0.0; nf];
        self.nl.par_fill(&mut w, |i, nb| vorticity::vorticity(&ctx, vol, u, &l[i], i, nb));
        w
    }

    /// Count of fluid particles in each class.
    pub fn class_counts(&self) -> [usize; 3] {
        let mut c = [0; 3];
        for k in &self.parts.class[..self.parts.n_fluid] {
            c[*k as usize] += 1;
        }
        c
    }
}
