//! The δ+-SPH scheme: the one place that knows the order of the terms (model.md).
//!
//! Right-hand side at a stage: EOS (eq. 1) → ghost pressure and velocity (eq. 19) →
//! renormalisation B, L, λ (eqs. 2–3) → renormalised density gradient (eq. 8) → continuity with
//! δ-diffusion (eqs. 4–7) and momentum (eqs. 9–12) in one fused pair loop.
//! After each step: λ and normals at the new positions, then shifting (eqs. 14–18).

use crate::body::{Body, Cut};
use crate::case::Integrator;
use crate::domain::Domain;
use crate::kernel::WendlandC2;
use crate::pairs::block::{self};
use crate::pairs::neighbours::NeighbourList;
use crate::pairs::PairCtx;
use crate::particles::{Kind, Particles, Role, SurfaceClass};
use crate::terms::continuity::Diffusion;
use crate::terms::eos::LinearEos;
use crate::terms::momentum::K_VISCOUS;
use crate::terms::shifting::{self, Shifting, Sun2017, SurfaceDetector};
use crate::terms::{vorticity, wall};
use crate::{M2, V2};
use rayon::prelude::*;

mod coupling;
mod passes;
#[cfg(test)]
mod tests;

use passes::*;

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
    /// Eq. 10's tensile switch acts on interior particles (`case::TensileSwitch::Interior`);
    /// false: the sum form everywhere.
    pub tensile_switch: bool,
    /// Ghosts counted at V_g = m_g/ρ0 = Δx² instead of m_g/ρ_g (`initial.equilibrium`; model.md,
    /// "Initial state").
    pub ghost_lattice_volume: bool,
    /// Fluid next to a body takes eq. 10's difference form (`case::NearBodyForm::Difference`).
    pub near_body_difference: bool,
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
    /// Absorbing layer's thickness inside each closed side (m); 0 = none (`absorbing_rate`).
    pub absorbing_layer: f64,
}

/// σ_max ξ² (1/s) of the absorbing layer (case field `domain.absorbing_layer`) at x: ξ the
/// depth into the layer of thickness `d` inside the closed sides, over d (the deepest of the
/// sides at a corner); σ_max = 3.45 c0/d, so that ∫σ dx/c0 over the layer and back is
/// 2·3.45/3 = ln 10 — a normally incident sound wave returns with a tenth of its amplitude
/// (quadratic profile: it rises slowly enough from zero not to reflect much itself).
#[inline]
pub fn absorbing_rate(x: V2, domain: &Domain, closed: [[bool; 2]; 2], d: f64, c0: f64) -> f64 {
    let mut xi = 0.0f64;
    for k in 0..2 {
        if closed[k][0] {
            xi = xi.max(1.0 - (x[k] - domain.min[k]) / d);
        }
        if closed[k][1] {
            xi = xi.max(1.0 - (domain.max[k] - x[k]) / d);
        }
    }
    let xi = xi.clamp(0.0, 1.0);
    3.45 * c0 / d * xi * xi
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
    /// Particle volumes (m²), all particles: m/ρ, or m/ρ0 for ghosts with `initial.equilibrium`.
    pub(crate) vol: Vec<f64>,
    pub(crate) drho: Vec<f64>,
    /// du/dt of each fluid particle at the last right-hand side (m/s²).
    pub du: Vec<V2>,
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
    /// Per ghost (index i − n_fluid), s_g = −∂p_g/∂a_g from the last extrapolation (kg/m²;
    /// `wall::adami2012`): the implicit body coupling's Jacobian.
    pub(crate) ghost_s: Vec<V2>,
    /// The closed sides each body's ghosts lay beyond when it was built (a plate across a
    /// channel); passing any other stops the run (`integrator::check_finite`).
    pub(crate) body_faces_at_start: Vec<[[bool; 2]; 2]>,
    /// Work arrays kept between calls (their memory is reused, not reallocated).
    pub(crate) work: Work,
    /// What a refined run's output view carries from its levels (`refine::Hierarchy::view`);
    /// None for a solver that steps.
    pub shown: Option<Shown>,
}

/// Per fluid particle of a refined run's output view, what each level computed at its own
/// resolution (λ, the classes, L and the normals are in `parts` as their level left them).
#[derive(Clone, Debug, Default)]
pub struct Shown {
    /// ω_z from the particle's own level (1/s).
    pub vorticity: Vec<f64>,
    /// Refinement level, 0 the case's own Δx, k at Δx/2^k (–).
    pub level: Vec<u8>,
}

/// Per-particle outputs of the pair passes and the integrator's stage copies, kept so that
/// each step reuses their memory (fresh multi-megabyte vectors cost page faults every stage).
#[derive(Clone, Default)]
pub(crate) struct Work {
    rhs: Vec<(f64, V2)>,
    moments: Vec<(M2, f64, V2)>,
    shift: Vec<(M2, f64, V2, M2)>,
    normal: Vec<(V2, SurfaceClass)>,
    pub(crate) stage: StageCopies,
    bodies: coupling::BodyStages,
}

/// The integrator's copies of the fluid state: at the start of the step (`x0`, `u0`, `r0`, at
/// time `t0`) and the running Runge–Kutta sums (`acc_*`).
#[derive(Clone, Default)]
pub struct StageCopies {
    pub(crate) x0: Vec<V2>,
    pub(crate) u0: Vec<V2>,
    pub(crate) r0: Vec<f64>,
    pub(crate) acc_x: Vec<V2>,
    pub(crate) acc_u: Vec<V2>,
    pub(crate) acc_r: Vec<f64>,
    pub(crate) t0: f64,
}

impl Solver {
    pub fn new(params: Params, domain: Domain, parts: Particles) -> Self {
        Self::with_bodies(params, domain, parts, Vec::new())
    }

    /// A solver whose particles include the ghosts of `bodies` (see `setup::particles_and_bodies`).
    pub fn with_bodies(params: Params, domain: Domain, parts: Particles, bodies: Vec<Body>) -> Self {
        let mut s = Self::unplaced(params, domain, parts, bodies);
        s.place_bodies(0.0);
        s.body_faces_at_start = s.body_faces();
        s.rebuild_neighbours(true);
        // Classes (and λ, normals) of the initial state: the pressure term needs them.
        s.surface(None);
        s
    }

    /// A solver that only shows `parts` (a refined run's output view, `refine::Hierarchy::view`):
    /// no neighbour list, the particles' λ, classes and normals kept as given, ω_z and the level
    /// from `shown`. Not for stepping.
    pub fn showing(params: Params, domain: Domain, parts: Particles, shown: Shown) -> Self {
        let mut s = Self::unplaced(params, domain, parts, Vec::new());
        s.shown = Some(shown);
        s
    }

    /// The solver's fields at t = 0 round `parts`, before bodies are placed and neighbours built.
    fn unplaced(params: Params, domain: Domain, parts: Particles, bodies: Vec<Body>) -> Self {
        let n = parts.len();
        let nf = parts.n_fluid;
        Solver {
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
            ghost_s: Vec::new(),
            body_faces_at_start: Vec::new(),
            work: Work::default(),
            shown: None,
        }
    }

    /// Replace the particles (refinement creates and deletes them): the work arrays follow the
    /// new counts and the neighbour lists are rebuilt before they are next used.
    pub fn set_particles(&mut self, parts: Particles) {
        let (n, nf) = (parts.len(), parts.n_fluid);
        self.parts = parts;
        self.vol.resize(n, 0.0);
        self.drho.resize(nf, 0.0);
        self.du.resize(nf, V2::zeros());
        self.shift.resize(nf, V2::zeros());
        self.grad_u.resize(nf, M2::zeros());
        self.nl.invalidate();
        if !self.bodies.is_empty() {
            self.update_cut_mask();
        }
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
            let grid = crate::pairs::neighbours::Grid::layout(&self.parts.x[..nf], &self.domain, radius);
            let mut keyed: Vec<(u64, usize)> = (0..nf).map(|i| (grid.morton_index(self.parts.x[i]), i)).collect();
            keyed.sort_unstable();
            let perm: Vec<usize> = keyed.into_iter().map(|(_, i)| i).collect();
            if perm.iter().enumerate().any(|(k, &i)| k != i) {
                self.parts.permute_fluid(&perm);
                self.update_cut_mask();
            }
        }
        Self::lists_at(
            &mut self.nl,
            &self.parts.x,
            self.parts.n_fluid,
            &self.domain,
            &self.params,
        );
    }

    /// Build the neighbour lists at positions `x` (the current ones, or a checkpoint's build
    /// positions) without reordering.
    pub fn build_lists_at(&mut self, x: &[V2]) {
        Self::lists_at(&mut self.nl, x, self.parts.n_fluid, &self.domain, &self.params);
    }

    /// Rebuild `nl` at positions `x` (fields apart, so `x` may be the particles' own).
    fn lists_at(nl: &mut NeighbourList, x: &[V2], nf: usize, domain: &Domain, p: &Params) {
        // Fluid particles see everyone; ghosts need only fluid neighbours.
        let accept = move |i: usize, j: usize| i < nf || j < nf;
        nl.rebuild(x, domain, p.kernel.support(), p.skin, &accept);
    }

    /// Rebuild the lists if they are stale, without reordering (within a step).
    fn ensure_neighbours(&mut self) {
        if self.nl.stale(&self.parts.x, &self.domain) {
            self.rebuild_neighbours(false);
        }
    }

    /// Rebuild the lists if they are stale, sorting the fluid first: what a step does before
    /// its first stage, and what the output pass does so that it leaves the step nothing else.
    pub fn ensure_sorted_neighbours(&mut self) {
        if self.nl.stale(&self.parts.x, &self.domain) {
            self.rebuild_neighbours(true);
        }
    }

    fn ctx(&self) -> PairCtx<'_> {
        let cut = (!self.bodies.is_empty()).then_some(Cut {
            mask: &self.cut_mask,
            bodies: &self.bodies,
            t: self.t_stage,
        });
        PairCtx {
            x: &self.parts.x,
            domain: &self.domain,
            kernel: &self.params.kernel,
            cut,
        }
    }

    /// EOS for the fluid, ghost extrapolation, volumes.
    fn update_pressure_and_ghosts(&mut self) {
        let nf = self.parts.n_fluid;
        let eos = self.params.eos;
        {
            let (p, rho) = (&mut self.parts.p[..nf], &self.parts.rho[..nf]);
            p.par_iter_mut()
                .zip(rho.par_iter())
                .for_each(|(p, r)| *p = eos.pressure(*r));
        }
        let n = self.parts.len();
        if n > nf {
            let ctx = self.ctx();
            let parts = &self.parts;
            let g = self.params.gravity;
            let nl = &self.nl;
            let out: Vec<(f64, V2, V2)> = (nf..n)
                .into_par_iter()
                .with_min_len(64)
                // Shorter tasks than the fluid's: a case has a few thousand ghosts, and a body's
                // (their pairs tested against the cut) each cost several times a wall's.
                .with_max_len(crate::pairs::neighbours::TASK / 4)
                .map(|i| {
                    let f = if parts.kind[i] == Kind::Wall {
                        wall::normal_part(g - parts.a_ghost[i], parts.x[i], &self.domain)
                    } else {
                        g - parts.a_ghost[i]
                    };
                    wall::adami2012(
                        &ctx,
                        &parts.p,
                        &parts.rho,
                        &parts.u,
                        i,
                        nl.of(i),
                        f,
                        parts.u[i],
                        parts.no_slip[i],
                        eos.p_b,
                    )
                })
                .collect();
            self.ghost_s.resize(n - nf, V2::zeros());
            for (k, (p, us, sg)) in out.into_iter().enumerate() {
                let i = nf + k;
                self.parts.p[i] = p;
                self.parts.rho[i] = eos.density(p);
                self.parts.u_visc[i] = us;
                self.ghost_s[k] = sg;
            }
        }
        // V = m/ρ; with `initial.equilibrium` a ghost's volume is its lattice cell, m/ρ0 = Δx²,
        // whatever its extrapolated pressure (model.md, "Initial state").
        let (vol, m, rho) = (&mut self.vol, &self.parts.m, &self.parts.rho);
        vol.par_iter_mut()
            .zip(m.par_iter().zip(rho.par_iter()))
            .for_each(|(v, (m, r))| *v = m / r);
        if self.params.ghost_lattice_volume {
            let (nf, rho0) = (self.parts.n_fluid, self.params.eos.rho0);
            for (v, m) in vol[nf..].iter_mut().zip(&m[nf..]) {
                *v = m / rho0;
            }
        }
    }

    /// The moment pass: L and λ of the fluid (eqs. 2–3) and, with `gradient`, ⟨∇ρ⟩^L (eq. 8).
    fn moments(&mut self, gradient: bool) {
        let nf = self.parts.n_fluid;
        let mut out = std::mem::take(&mut self.work.moments);
        out.resize(nf, (M2::identity(), 1.0, V2::zeros()));
        block::par_fill_pass(
            &self.nl,
            &mut out,
            &MomentPass {
                ctx: self.ctx(),
                vol: &self.vol,
                rho: &self.parts.rho,
                nf,
            },
        );
        let refined = !self.parts.role.is_empty();
        for (i, &(l, lam, g)) in out.iter().enumerate() {
            if refined && self.parts.passive(i) {
                // A passive particle's support may be cut by its level's edge: it takes no part
                // in the surface classes and keeps its interpolated ⟨∇ρ⟩ (`refine`).
                self.parts.l[i] = M2::identity();
                self.parts.lambda[i] = 1.0;
                continue;
            }
            self.parts.l[i] = l;
            self.parts.lambda[i] = lam;
            if gradient {
                self.parts.grad_rho[i] = g;
            }
        }
        self.work.moments = out;
    }

    /// The right-hand side at the particles' current state: fills `drho`, `du` of the fluid.
    /// Returns the largest |du/dt| (m/s²) and the fluid particle that has it.
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN acceleration must be the one reported
    pub fn rhs(&mut self) -> (f64, usize) {
        self.ensure_neighbours();
        self.update_pressure_and_ghosts();
        let nf = self.parts.n_fluid;
        if self.needs_renormalisation() {
            // B, L, λ and ⟨∇ρ⟩^L in one pair loop (eqs. 2, 3, 8).
            self.moments(true);
        }
        let mut out = std::mem::take(&mut self.work.rhs);
        out.resize(nf, (0.0, V2::zeros()));
        if self.params.diffusion.needs_gradient() {
            self.rhs_pairs::<2>(&mut out);
        } else {
            self.rhs_pairs::<1>(&mut out);
        }
        let (mut amax, mut imax) = (0.0f64, 0);
        let layer = self.params.absorbing_layer;
        // The fluid's mean density Σm/Σ(m/ρ), summed in particle order (thread-count independent).
        let rho_mean = if layer > 0.0 {
            let (m, v) = (0..nf).fold((0.0, 0.0), |(m, v), i| {
                (m + self.parts.m[i], v + self.parts.m[i] / self.parts.rho[i])
            });
            m / v
        } else {
            0.0
        };
        for (i, &(dr, du)) in out.iter().enumerate() {
            let (mut dr, mut du) = (dr, du);
            if layer > 0.0 {
                // The absorbing layer: −σ(ρ − ρ̄), −σu (the case field's doc).
                let s = absorbing_rate(
                    self.parts.x[i],
                    &self.domain,
                    self.params.closed,
                    layer,
                    self.params.eos.c0,
                );
                if s > 0.0 {
                    dr -= s * (self.parts.rho[i] - rho_mean);
                    du -= self.parts.u[i] * s;
                }
            }
            if self.parts.passive(i) {
                // Passive particles are not integrated: their values come from another level.
                self.drho[i] = 0.0;
                self.du[i] = V2::zeros();
                continue;
            }
            self.drho[i] = dr;
            self.du[i] = du;
            let a = du.norm();
            if !(a <= amax) {
                amax = a;
                imax = i;
            }
        }
        self.work.rhs = out;
        (amax, imax)
    }

    /// The pair sums of `rhs` for every fluid particle: (Dρ/Dt, Du/Dt). `V` = 1 gathers u_j,
    /// `V` = 2 also ⟨∇ρ⟩_j^L for Antuono's ψ.
    fn rhs_pairs<const V: usize>(&self, out: &mut [(f64, V2)]) {
        let p = &self.params;
        let pass = RhsPass::<V> {
            ctx: self.ctx(),
            parts: &self.parts,
            vol: &self.vol,
            k_mu: K_VISCOUS * p.eos.rho0 * p.nu,
            diff_coef: p.delta * p.h * p.eos.c0,
            gravity: p.gravity,
            params: p,
            cut_mask: &self.cut_mask,
        };
        block::par_fill_pass(&self.nl, out, &pass);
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
            None => self.moments(false),
            Some(c) => {
                // B, L, λ and the raw Sun 2017 shift in one pair loop (the shift needs no λ), with
                // ⟨∇u⟩^L for the optional Taylor correction.
                let parts = &self.parts;
                let mut out = std::mem::take(&mut self.work.shift);
                out.resize(nf, (M2::identity(), 1.0, V2::zeros(), M2::zeros()));
                let scale = -c * (2.0 * h) * (2.0 * h);
                let (ctx, vol, sun) = (self.ctx(), &self.vol[..], self.params.sun);
                if self.params.shift_correction {
                    block::par_fill_pass(
                        &self.nl,
                        &mut out,
                        &ShiftPass::<1> {
                            ctx,
                            vol,
                            parts,
                            vecs: [&parts.u[..]],
                            sun,
                            scale,
                        },
                    );
                } else {
                    block::par_fill_pass(
                        &self.nl,
                        &mut out,
                        &ShiftPass::<0> {
                            ctx,
                            vol,
                            parts,
                            vecs: [],
                            sun,
                            scale,
                        },
                    );
                }
                for (i, &(l, lam, dr, gu)) in out.iter().enumerate() {
                    self.parts.l[i] = l;
                    self.parts.lambda[i] = lam;
                    self.shift[i] = dr;
                    self.grad_u[i] = gu;
                }
                if !self.parts.role.is_empty() {
                    for i in 0..nf {
                        match self.parts.role[i] {
                            Role::Active => {}
                            // A shadow particle has its whole coarse support: the full shift.
                            Role::Shadow => {
                                self.parts.l[i] = M2::identity();
                                self.parts.lambda[i] = 1.0;
                            }
                            // A band particle's support is cut by the level's edge: no shift.
                            Role::Band => {
                                self.parts.l[i] = M2::identity();
                                self.parts.lambda[i] = 1.0;
                                self.shift[i] = V2::zeros();
                                self.grad_u[i] = M2::zeros();
                            }
                        }
                    }
                }
                self.work.shift = out;
            }
        }
        let mut out = std::mem::take(&mut self.work.normal);
        out.resize(nf, (V2::zeros(), SurfaceClass::Interior));
        let pass = NormalPass {
            ctx: self.ctx(),
            parts: &self.parts,
            vol: &self.vol,
            h,
            detector: self.params.detector,
        };
        block::par_fill_pass(&self.nl, &mut out, &pass);
        let refined = !self.parts.role.is_empty();
        for (i, &(n, class)) in out.iter().enumerate() {
            if refined && self.parts.passive(i) {
                self.parts.normal[i] = V2::zeros();
                self.parts.class[i] = SurfaceClass::Interior;
                continue;
            }
            self.parts.normal[i] = n;
            self.parts.class[i] = class;
        }
        self.work.normal = out;
    }

    /// Call `f` with λ, L, classes and normals of the fluid at the current positions (the frame a
    /// viewer or a series shows), then put back the run's own — those of the last step's surface pass,
    /// which the next step's tensile switch uses — so taking a frame leaves no trace in the run
    /// (the steps that land on output times are the only way `output.every` reaches it). Before,
    /// output refreshed the classes as a side effect. A neighbour list due for rebuilding is
    /// rebuilt as the next step would (sorted); the ghost pressures and volumes it recomputes are
    /// the ones the next right-hand side starts from.
    pub fn output_view<R>(&mut self, f: impl FnOnce(&Solver) -> R) -> R {
        self.ensure_sorted_neighbours();
        let saved = (
            self.parts.l.clone(),
            self.parts.lambda.clone(),
            self.parts.class.clone(),
            self.parts.normal.clone(),
        );
        self.surface(None);
        let r = f(self);
        (self.parts.l, self.parts.lambda, self.parts.class, self.parts.normal) = saved;
        r
    }

    /// Shift the fluid after a step (eqs. 14–18), by class, clamped to `max_shift`. Without
    /// shifting the classes are still refreshed here: the next step's tensile switch (eq. 10)
    /// reads them. Before, plain δ-SPH kept the classes of t = 0 for the whole run, so a particle
    /// that was interior at the start took the difference form in tension wherever it went (on
    /// `dam_break_column` the one below the column's top beside the left wall, interior at t = 0
    /// because the wall's ghosts fill its support: it was sucked to the wall and the run blew up
    /// at t = 0.079 s).
    pub fn apply_shifting(&mut self, u_max: f64) {
        if self.params.shifting == Shifting::None {
            self.surface(None);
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
        if let Some(v) = &self.shown {
            return v.vorticity.clone();
        }
        let mut w = vec![0.0; self.parts.n_fluid];
        let pass = VorticityPass {
            ctx: self.ctx(),
            vol: &self.vol,
            parts: &self.parts,
        };
        block::par_fill_pass(&self.nl, &mut w, &pass);
        w
    }

    /// `vorticity` one pair at a time (`vorticity::vorticity`): the reference the blocked pass
    /// is tested against.
    pub fn vorticity_scalar(&self) -> Vec<f64> {
        let nf = self.parts.n_fluid;
        let ctx = self.ctx();
        let (vol, u, l) = (&self.vol, &self.parts.u, &self.parts.l);
        let mut w = vec![0.0; nf];
        self.nl
            .par_fill(&mut w, |i, nb| vorticity::vorticity(&ctx, vol, u, &l[i], i, nb));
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
