//! The δ+-SPH scheme: the one place that knows the order of the terms (model.md).
//!
//! Right-hand side at a stage: EOS (eq. 1) → ghost pressure and velocity (eq. 19) →
//! renormalisation B, L, λ (eqs. 2–3) → renormalised density gradient (eq. 8) → continuity with
//! δ-diffusion (eqs. 4–7) and momentum (eqs. 9–12) in one fused pair loop.
//! After each step: λ and normals at the new positions, then shifting (eqs. 14–18).

use crate::body::{Body, BodyForce, Cut};
use crate::case::Integrator;
use crate::domain::Domain;
use crate::kernel::WendlandC2;
use crate::math::{F4, LANES};
use crate::pairs::block::{self, Block, Ghosts};
use crate::pairs::neighbours::NeighbourList;
use crate::pairs::PairCtx;
use crate::particles::{Kind, Particles, SurfaceClass};
use crate::terms::continuity::{self, Diffusion};
use crate::terms::eos::LinearEos;
use crate::terms::momentum::{self, K_VISCOUS};
use crate::terms::renormalisation as renorm;
use crate::terms::shifting::{self, Shifting, Sun2017, SurfaceDetector};
use crate::terms::{vorticity, wall};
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
    /// Eq. 10's tensile switch acts on interior particles (`case::TensileSwitch::Interior`);
    /// false: the sum form everywhere.
    pub tensile_switch: bool,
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

/// F_ij and K μ π_ij (Pa) of the momentum equation (eqs. 10–12) between fluid particle i
/// (pressure p_i, velocity u_i, taking eq. 10's sum form or not: `takes_sum_form`) and particle j at r_ji = d, |d| = r:
/// fluid–fluid with the tensile switch, fluid–ghost with eq. 10 on the ghost's extrapolated
/// pressure (`momentum::wall_pressure_term`) and, for no-slip, u*_g.
/// `rhs` and the tests' reference use it; `body_forces` shares its viscous term and eq. 10 (in
/// the sum form for the pressure by default: `case::PressureForm`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn momentum_pair_terms(
    parts: &Particles,
    nf: usize,
    k_mu: f64,
    p_i: f64,
    u_i: V2,
    sum_form: bool,
    j: usize,
    d: V2,
    r: f64,
) -> (f64, f64) {
    if j < nf {
        (
            momentum::pressure_term_in(sum_form, p_i, parts.p[j]),
            k_mu * momentum::pi_ij(parts.u[j] - u_i, d, r * r),
        )
    } else {
        (
            momentum::wall_pressure_term(sum_form, p_i, parts.p[j]),
            ghost_viscous_term(parts, k_mu, u_i, j, d, r),
        )
    }
}

/// Whether fluid particle i takes eq. 10's sum form in the momentum equation: the tensile
/// switch (`momentum::sum_form`, interior particles only when `tensile_switch`), and the
/// difference form next to a body with `near_body_difference` unless i is classed free surface.
#[inline(always)]
fn takes_sum_form(parts: &Particles, i: usize, params: &Params, cut_mask: &[u32]) -> bool {
    let class = parts.class[i];
    if params.near_body_difference && class != SurfaceClass::FreeSurface && cut_mask.get(i).is_some_and(|&m| m != 0) {
        return false;
    }
    momentum::sum_form(parts.p[i], params.tensile_switch && class == SurfaceClass::Interior)
}

/// K μ π_ig (Pa) between fluid particle i (velocity u_i) and ghost j at r_ji = d, |d| = r: with
/// u*_g for a no-slip ghost, none for free slip (eq. 12, Adami et al. 2012).
#[inline(always)]
fn ghost_viscous_term(parts: &Particles, k_mu: f64, u_i: V2, j: usize, d: V2, r: f64) -> f64 {
    if parts.no_slip[j] {
        k_mu * momentum::pi_ij(parts.u_visc[j] - u_i, d, r * r)
    } else {
        0.0
    }
}

/// The fluid neighbours' share of the right-hand side of fluid particle i, one gathered block
/// (`S` = [V_j, p_j, ρ_j], `V` = [u_j] or [u_j, ⟨∇ρ⟩_j^L] for Antuono's ψ): lane sums of
/// Σ u_ji·∇_iW_ij V_j (eq. 4), Σ ψ_ij F V_j (eqs. 5–7) and Σ [F_ij + K μ π_ij] ∇_iW_ij V_j
/// (eqs. 9–12) with F_ij = −(p_j + s_p). The same terms as `continuity::divergence_pair`,
/// `Diffusion::psi`, `momentum::pair`; `tests` check the two forms agree.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn rhs_fluid_block<const V: usize>(
    b: &Block<3, V>,
    kernel: &WendlandC2,
    ui: V2,
    rhoi: f64,
    gi: V2,
    s_p: f64,
    k_mu: f64,
    acc: &mut [F4; 4],
) {
    let mut c = 0;
    while c < b.n {
        let (dx, dy, r2) = (F4::at(&b.dx, c), F4::at(&b.dy, c), F4::at(&b.r2, c));
        let (vol, p, rho) = (F4::at(&b.s[0], c), F4::at(&b.s[1], c), F4::at(&b.s[2], c));
        let f = kernel.grad_factor4(r2.sqrt());
        let (gx, gy) = (dx * f, dy * f);
        let (ujx, ujy) = (F4::at(&b.vx[0], c) - ui.x, F4::at(&b.vy[0], c) - ui.y);
        acc[0] += (ujx * gx + ujy * gy) * vol;
        let mut psi = (rho - rhoi) * 2.0;
        if V == 2 {
            let (gx_j, gy_j) = (F4::at(&b.vx[V - 1], c), F4::at(&b.vy[V - 1], c));
            psi = psi - ((gx_j + gi.x) * dx + (gy_j + gi.y) * dy);
        }
        acc[1] += psi * f * vol;
        let visc = (ujx * dx + ujy * dy) * k_mu / r2;
        let m = (visc - (p + s_p)) * vol;
        acc[2] += gx * m;
        acc[3] += gy * m;
        c += LANES;
    }
}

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

/// The right-hand side's pair loop (`Solver::rhs_pairs`).
struct RhsPass<'a, const V: usize> {
    ctx: PairCtx<'a>,
    parts: &'a Particles,
    vol: &'a [f64],
    /// K μ (Pa·s).
    k_mu: f64,
    /// δ h c0 (m²/s).
    diff_coef: f64,
    gravity: V2,
    params: &'a Params,
    cut_mask: &'a [u32],
}

impl<const V: usize> block::PairPass for RhsPass<'_, V> {
    type Scratch = Box<Block<3, V>>;
    type Out = (f64, V2);

    fn scratch(&self) -> Self::Scratch {
        Block::new()
    }

    #[inline(always)]
    fn particle(&self, blk: &mut Self::Scratch, i: usize, nb: crate::pairs::neighbours::Nbrs) -> (f64, V2) {
        let (parts, vol, k_mu) = (self.parts, self.vol, self.k_mu);
        let nf = parts.n_fluid;
        let (pi, rhoi, ui, gi) = (parts.p[i], parts.rho[i], parts.u[i], parts.grad_rho[i]);
        // The classes of the end of the last step (`apply_shifting`, which refreshes them with or
        // without shifting; the output pass leaves them alone).
        let sum_form = takes_sum_form(parts, i, self.params, self.cut_mask);
        // Fluid–fluid F_ij = −(p_j + s_p) (eq. 10: s_p = p_i, or −p_i for an interior particle
        // in tension, and next to a body with `scheme.near_body_form = "difference"`).
        let s_p = if sum_form { pi } else { -pi };
        let vecs: [&[V2]; V] = std::array::from_fn(|c| if c == 0 { &parts.u[..] } else { &parts.grad_rho[..] });
        let kernel = self.ctx.kernel;
        let mut acc = [F4::default(); 4];
        let (mut gdiv, mut gacc) = (0.0, V2::zeros());
        for run in block::runs(nb) {
            block::fill(
                &self.ctx,
                i,
                run,
                nf,
                Ghosts::Apart,
                [vol, &parts.p, &parts.rho],
                vecs,
                blk,
                |j, d, r, f| {
                    // Ghosts: divergence, and momentum with `wall_pressure_term` and u*_g; no
                    // δ-diffusion (ghosts carry the extrapolated, hydrostatically consistent density).
                    let gw = d * f;
                    gdiv += continuity::divergence_pair(parts.u[j] - ui, gw, vol[j]);
                    let (f_ij, visc) = momentum_pair_terms(parts, nf, k_mu, pi, ui, sum_form, j, d, r);
                    gacc += momentum::pair(f_ij, visc, gw, vol[j]);
                },
            );
            rhs_fluid_block(blk, kernel, ui, rhoi, gi, s_p, k_mu, &mut acc);
        }
        let div = acc[0].sum() + gdiv;
        let diff = acc[1].sum();
        let a = V2::new(acc[2].sum(), acc[3].sum()) + gacc;
        (-rhoi * div + self.diff_coef * diff, a / rhoi + self.gravity)
    }
}

/// The shifting pass's pair loop; `V` = 1 gathers u_j for ⟨∇u⟩^L.
struct ShiftPass<'a, const V: usize> {
    ctx: PairCtx<'a>,
    vol: &'a [f64],
    parts: &'a Particles,
    vecs: [&'a [V2]; V],
    sun: Sun2017,
    /// −(U_max Δt/h)(2h)² (m²).
    scale: f64,
}

impl<const V: usize> block::PairPass for ShiftPass<'_, V> {
    type Scratch = Box<Block<3, V>>;
    type Out = (M2, f64, V2, M2);

    fn scratch(&self) -> Self::Scratch {
        Block::new()
    }

    /// (L_i, λ_i) from B_i (eqs. 2–3, ghosts in the block as in B), the raw Sun 2017 shift
    /// `scale` Σ [1 + R (W/W(Δx))ⁿ] ∇_iW_ij m_j/(ρ_i + ρ_j) (eq. 16; `Sun2017::pair`), and with
    /// `V` = 1 (u_j gathered) the renormalised ⟨∇u⟩^L over the fluid for the Taylor correction;
    /// zero with `V` = 0.
    #[inline(always)]
    fn particle(&self, blk: &mut Self::Scratch, i: usize, nb: crate::pairs::neighbours::Nbrs) -> Self::Out {
        let (ctx, p, vecs, sun, kernel) = (&self.ctx, self.parts, self.vecs, &self.sun, self.ctx.kernel);
        let (rhoi, ui) = (p.rho[i], p.u[i]);
        let inv_wdx = 1.0 / sun.w_dx;
        let mut a = [F4::default(); 9];
        for run in block::runs(nb) {
            block::fill(
                ctx,
                i,
                run,
                p.n_fluid,
                Ghosts::InBlock,
                [self.vol, &p.m, &p.rho],
                vecs,
                blk,
                |_, _, _, _| {},
            );
            let b = &**blk;
            let mut c = 0;
            while c < b.n {
                let (dx, dy) = (F4::at(&b.dx, c), F4::at(&b.dy, c));
                let (v, m, rho) = (F4::at(&b.s[0], c), F4::at(&b.s[1], c), F4::at(&b.s[2], c));
                let r = F4::at(&b.r2, c).sqrt();
                let f = kernel.grad_factor4(r);
                let wv = f * v;
                a[0] += dx * dx * wv;
                a[1] += dx * dy * wv;
                a[2] += dy * dy * wv;
                // (W/W(Δx))ⁿ; n = 4 (the default) by two squarings, the bits of powi(4) without its
                // library call.
                let ratio = kernel.w4(r) * inv_wdx;
                let pw = if sun.n == 4 {
                    (ratio * ratio) * (ratio * ratio)
                } else {
                    F4(ratio.0.map(|x| x.powi(sun.n)))
                };
                let k = f * (pw * sun.r + 1.0) * m / (rho + rhoi);
                a[3] += dx * k;
                a[4] += dy * k;
                if V == 1 {
                    let t = wv * F4::at(&b.fluid, c);
                    let (ujx, ujy) = (F4::at(&b.vx[0], c) - ui.x, F4::at(&b.vy[0], c) - ui.y);
                    a[5] += ujx * dx * t;
                    a[6] += ujx * dy * t;
                    a[7] += ujy * dx * t;
                    a[8] += ujy * dy * t;
                }
                c += LANES;
            }
        }
        let t = a.map(F4::sum);
        let (l, lam) = renorm::correction(&M2::new(t[0], t[1], t[1], t[2]));
        let gu = M2::new(t[5], t[6], t[7], t[8]);
        (l, lam, V2::new(t[3], t[4]) * self.scale, gu * l.transpose())
    }
}

/// B_i, (L_i, λ_i) (eqs. 2–3) and the renormalised density gradient ⟨∇ρ⟩^L = L_i Σ_j (ρ_j − ρ_i)
/// ∇_iW_ij V_j (eq. 8) of each fluid particle, ghosts included (as
/// `renorm::moment_matrix_and_gradient`).
struct MomentPass<'a> {
    ctx: PairCtx<'a>,
    vol: &'a [f64],
    rho: &'a [f64],
    nf: usize,
}

impl block::PairPass for MomentPass<'_> {
    type Scratch = Box<Block<2, 0>>;
    type Out = (M2, f64, V2);

    fn scratch(&self) -> Self::Scratch {
        Block::new()
    }

    #[inline(always)]
    fn particle(&self, blk: &mut Self::Scratch, i: usize, nb: crate::pairs::neighbours::Nbrs) -> Self::Out {
        let kernel = self.ctx.kernel;
        let rho_i = self.rho[i];
        let mut a = [F4::default(); 5];
        for run in block::runs(nb) {
            block::fill(
                &self.ctx,
                i,
                run,
                self.nf,
                Ghosts::InBlock,
                [self.vol, self.rho],
                [],
                blk,
                |_, _, _, _| {},
            );
            let b = &**blk;
            let mut c = 0;
            while c < b.n {
                let (dx, dy) = (F4::at(&b.dx, c), F4::at(&b.dy, c));
                let w = kernel.grad_factor4(F4::at(&b.r2, c).sqrt()) * F4::at(&b.s[0], c);
                a[0] += dx * dx * w;
                a[1] += dx * dy * w;
                a[2] += dy * dy * w;
                let g = (F4::at(&b.s[1], c) - rho_i) * w;
                a[3] += dx * g;
                a[4] += dy * g;
                c += LANES;
            }
        }
        let t = a.map(F4::sum);
        let (l, lam) = renorm::correction(&M2::new(t[0], t[1], t[1], t[2]));
        (l, lam, l * V2::new(t[3], t[4]))
    }
}

/// Normals n = −∇λ/|∇λ| (eq. 18) and the surface class (eq. 15, or Marrone 2010's scan) of
/// each fluid particle, after λ and L are known.
struct NormalPass<'a> {
    ctx: PairCtx<'a>,
    parts: &'a Particles,
    vol: &'a [f64],
    /// h (m).
    h: f64,
    detector: SurfaceDetector,
}

impl block::PairPass for NormalPass<'_> {
    type Scratch = Box<Block<2, 0>>;
    type Out = (V2, SurfaceClass);

    fn scratch(&self) -> Self::Scratch {
        Block::new()
    }

    #[inline(always)]
    fn particle(&self, blk: &mut Self::Scratch, i: usize, nb: crate::pairs::neighbours::Nbrs) -> Self::Out {
        let (ctx, parts, vol, h, detector) = (&self.ctx, self.parts, self.vol, self.h, self.detector);
        let nf = parts.n_fluid;
        let kernel = ctx.kernel;
        // ∇λ over the fluid only (eq. 18): ghosts carry no λ of their own.
        let lam_i = parts.lambda[i];
        let mut g = [F4::default(); 2];
        for run in block::runs(nb) {
            block::fill(
                ctx,
                i,
                run,
                nf,
                Ghosts::Skip,
                [vol, &parts.lambda[..]],
                [],
                blk,
                |_, _, _, _| {},
            );
            let b = &**blk;
            let mut c = 0;
            while c < b.n {
                let w =
                    kernel.grad_factor4(F4::at(&b.r2, c).sqrt()) * (F4::at(&b.s[1], c) - lam_i) * F4::at(&b.s[0], c);
                g[0] += F4::at(&b.dx, c) * w;
                g[1] += F4::at(&b.dy, c) * w;
                c += LANES;
            }
        }
        let grad = parts.l[i] * V2::new(g[0].sum(), g[1].sum());
        let n = shifting::normal(grad, h);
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
                    let mut rel = Vec::with_capacity(nb.list().len());
                    ctx.pairs(i, nb.list(), |j, d, _, _| {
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
    /// Per ghost (index i − n_fluid), s_g = −∂p_g/∂a_g from the last extrapolation (kg/m²;
    /// `wall::adami2012`): the implicit body coupling's Jacobian.
    pub(crate) ghost_s: Vec<V2>,
    /// The closed sides each body's ghosts lay beyond when it was built (a plate across a
    /// channel); passing any other stops the run (`integrator::check_finite`).
    pub(crate) body_faces_at_start: Vec<[[bool; 2]; 2]>,
    /// Work arrays kept between calls (their memory is reused, not reallocated).
    pub(crate) work: Work,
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
}

/// The integrator's copies of the fluid state: at the start of the step (`x0`, `u0`, `r0`) and
/// the running Runge–Kutta sums (`acc_*`).
#[derive(Clone, Default)]
pub(crate) struct StageCopies {
    pub(crate) x0: Vec<V2>,
    pub(crate) u0: Vec<V2>,
    pub(crate) r0: Vec<f64>,
    pub(crate) acc_x: Vec<V2>,
    pub(crate) acc_u: Vec<V2>,
    pub(crate) acc_r: Vec<f64>,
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
            ghost_s: Vec::new(),
            body_faces_at_start: Vec::new(),
            work: Work::default(),
        };
        s.place_bodies(0.0);
        s.body_faces_at_start = s.body_faces();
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
            let implicit = body.implicit;
            let sum_form_force = body.sum_form_force;
            // p̂(x) = a + ρ0 g·(x − r_c) (`PressureReference::Ambient`), else 0.
            let pg = if body.ambient_reference {
                self.params.gravity * self.params.eos.rho0
            } else {
                V2::zeros()
            };
            let pa = if body.ambient_reference {
                ambient_pressure(parts, vol, body, self.params.kernel.support(), pg)
            } else {
                0.0
            };
            let phat = |x: V2| pa + pg.dot(&(x - rc));
            let per: Vec<(BodyForce, [[f64; 3]; 3])> = (0..nf)
                .into_par_iter()
                .with_min_len(256)
                .filter(|&i| mask[i] & (1 << b) != 0)
                .map(|i| {
                    let (pi, ui) = (parts.p[i], parts.u[i]);
                    // Eq. 10's sum form (`PressureForm::Sum`), or the one the fluid particle
                    // takes from its own pressure; the pressures are those less p̂.
                    let sum_form = sum_form_force || takes_sum_form(parts, i, &self.params, mask);
                    let pi_r = pi - phat(parts.x[i]);
                    let mut f = BodyForce::default();
                    let mut jac = [[0.0; 3]; 3];
                    ctx.pairs(i, nl.of(i), |j, d, r, fw| {
                        if !range.contains(&j) {
                            return;
                        }
                        let gw = d * fw;
                        let visc = ghost_viscous_term(parts, k_mu, ui, j, d, r);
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
        let (vol, m, rho) = (&mut self.vol, &self.parts.m, &self.parts.rho);
        vol.par_iter_mut()
            .zip(m.par_iter().zip(rho.par_iter()))
            .for_each(|(v, (m, r))| *v = m / r);
    }

    /// B, L and λ of the fluid particles (eqs. 2–3); ghosts keep L = I, λ = 1.
    fn renormalise(&mut self) {
        self.moments(false);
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
        for (i, &(l, lam, g)) in out.iter().enumerate() {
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
            None => self.renormalise(),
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
        for (i, &(n, class)) in out.iter().enumerate() {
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

#[cfg(test)]
mod tests {
    //! The blocked pair loops against the one-pair-at-a-time form of the same terms (the
    //! functions of `terms::*` through `PairCtx::pairs`): they differ only in the order of the
    //! sums.
    use super::*;
    use crate::case::Case;

    fn solver(path: &str, sets: &[&str]) -> Solver {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
        crate::setup::build(&Case::load(&path, &sets).unwrap())
    }

    /// Largest |a − b| over all entries, relative to the largest |a|.
    fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
        let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
        a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
    }

    fn rhs_reference(s: &Solver) -> (Vec<f64>, Vec<f64>) {
        let (ctx, parts, vol, p) = (s.ctx(), &s.parts, &s.vol, &s.params);
        let nf = parts.n_fluid;
        let k_mu = K_VISCOUS * p.eos.rho0 * p.nu;
        let (mut drho, mut du) = (vec![0.0; nf], vec![0.0; 2 * nf]);
        for i in 0..nf {
            let (pi, rhoi, ui, gi) = (parts.p[i], parts.rho[i], parts.u[i], parts.grad_rho[i]);
            let sum_form = takes_sum_form(parts, i, p, &s.cut_mask);
            let (mut div, mut diff, mut acc) = (0.0, 0.0, V2::zeros());
            ctx.pairs(i, s.nl.of(i), |j, d, r, f| {
                let gw = d * f;
                div += continuity::divergence_pair(parts.u[j] - ui, gw, vol[j]);
                if j < nf {
                    let psi = p.diffusion.psi(rhoi, parts.rho[j], gi, parts.grad_rho[j], d);
                    diff += continuity::diffusion_pair(psi, f, vol[j]);
                }
                let (f_ij, visc) = momentum_pair_terms(parts, nf, k_mu, pi, ui, sum_form, j, d, r);
                acc += momentum::pair(f_ij, visc, gw, vol[j]);
            });
            drho[i] = -rhoi * div + p.delta * p.h * p.eos.c0 * diff;
            let a = acc / rhoi + p.gravity;
            du[2 * i] = a.x;
            du[2 * i + 1] = a.y;
        }
        (drho, du)
    }

    fn check(path: &str, sets: &[&str]) {
        let mut s = solver(path, sets);
        // A few steps so the state is no longer a lattice (and, with bodies, the body moved).
        for _ in 0..3 {
            crate::integrator::step(&mut s, f64::INFINITY).unwrap();
        }
        s.rhs();
        // Antuono's ⟨∇ρ⟩^L (and λ) from the moment pass.
        let (ctx, nf) = (s.ctx(), s.parts.n_fluid);
        let (mut g_ref, mut lam_ref) = (vec![0.0; 2 * nf], vec![0.0; nf]);
        for i in 0..nf {
            let (b, g) = renorm::moment_matrix_and_gradient(&ctx, &s.vol, &s.parts.rho, i, s.nl.of(i));
            let (l, lam) = renorm::correction(&b);
            let g = l * g;
            (g_ref[2 * i], g_ref[2 * i + 1], lam_ref[i]) = (g.x, g.y, lam);
        }
        let g_b: Vec<f64> = s.parts.grad_rho[..nf].iter().flat_map(|v| [v.x, v.y]).collect();
        let (e_g, e_lam0) = if s.params.diffusion.needs_gradient() {
            (rel_diff(&g_ref, &g_b), rel_diff(&lam_ref, &s.parts.lambda[..nf]))
        } else {
            (0.0, 0.0)
        };
        let (drho, du) = rhs_reference(&s);
        let du_b: Vec<f64> = s.du.iter().flat_map(|v| [v.x, v.y]).collect();
        let (e_rho, e_u) = (rel_diff(&drho, &s.drho), rel_diff(&du, &du_b));
        // Shifting pass: B, λ, the raw shift and the normals.
        let u_max = crate::integrator::max_speed(&s.parts.u[..s.parts.n_fluid]);
        let c = u_max * s.dt / s.params.h;
        s.surface(Some(c));
        let (ctx, parts, vol, h) = (s.ctx(), &s.parts, &s.vol, s.params.h);
        let nf = parts.n_fluid;
        let (mut lam, mut sh, mut nrm) = (vec![0.0; nf], vec![0.0; 2 * nf], vec![0.0; 2 * nf]);
        for i in 0..nf {
            let nb = s.nl.of(i);
            lam[i] = renorm::correction(&renorm::moment_matrix(&ctx, vol, i, nb)).1;
            let mut r = V2::zeros();
            ctx.pairs(i, nb, |j, d, rr, f| {
                r += s
                    .params
                    .sun
                    .pair(s.params.kernel.w(rr), d * f, parts.m[j], parts.rho[i], parts.rho[j])
            });
            let r = r * (-c * (2.0 * h) * (2.0 * h));
            let n = shifting::normal(
                renorm::gradient_over(&ctx, vol, &parts.lambda, &parts.l[i], i, nb, nf),
                h,
            );
            (sh[2 * i], sh[2 * i + 1], nrm[2 * i], nrm[2 * i + 1]) = (r.x, r.y, n.x, n.y);
        }
        let sh_b: Vec<f64> = s.shift.iter().flat_map(|v| [v.x, v.y]).collect();
        let nrm_b: Vec<f64> = parts.normal[..nf].iter().flat_map(|v| [v.x, v.y]).collect();
        let (e_lam, e_sh, e_n) = (
            rel_diff(&lam, &parts.lambda[..nf]),
            rel_diff(&sh, &sh_b),
            rel_diff(&nrm, &nrm_b),
        );
        // Positions unchanged: the output pass must give the same λ.
        // The output pass (B, L, λ without the shift).
        s.surface(None);
        let lam_out = rel_diff(&lam, &s.parts.lambda[..nf]);
        eprintln!("{path}: relative differences dρ/dt {e_rho:.1e}, du/dt {e_u:.1e}, ∇ρ {e_g:.1e} (λ {e_lam0:.1e}), λ {e_lam:.1e} / {lam_out:.1e}, δr {e_sh:.1e}, n {e_n:.1e}");
        // Round-off of reordered sums of about 50 terms (measured at most 2.1e-14).
        for (what, e) in [
            ("drho", e_rho),
            ("du", e_u),
            ("grad_rho", e_g),
            ("lambda (rhs)", e_lam0),
            ("lambda", e_lam),
            ("lambda (output)", lam_out),
            ("shift", e_sh),
            ("normal", e_n),
        ] {
            assert!(e < 1e-12, "{path}: {what} differs by {e:e}");
        }
    }

    /// The AVX2 and the portable builds of the pair loops give the same bits (same IEEE
    /// operations in the same order). On a CPU without AVX2 both runs take the portable path.
    #[test]
    fn avx2_and_portable_builds_agree_bitwise() {
        use std::sync::atomic::Ordering;
        let run = |portable: bool| {
            block::PORTABLE_ONLY.store(portable, Ordering::Relaxed);
            let mut s = solver(
                "cases/dam_break.toml",
                &["discretisation.dx=0.04", "scheme.diffusion=\"antuono\""],
            );
            for _ in 0..3 {
                crate::integrator::step(&mut s, f64::INFINITY).unwrap();
            }
            block::PORTABLE_ONLY.store(false, Ordering::Relaxed);
            (
                s.parts.x.clone(),
                s.parts.u.clone(),
                s.parts.rho.clone(),
                s.parts.lambda.clone(),
            )
        };
        assert!(run(true) == run(false));
    }

    #[test]
    fn blocked_loops_equal_pairwise_taylor_green() {
        check("cases/taylor_green.toml", &["discretisation.dx=0.04"]);
    }

    #[test]
    fn blocked_loops_equal_pairwise_dam_break_with_walls_and_antuono() {
        check(
            "cases/dam_break.toml",
            &["discretisation.dx=0.04", "scheme.diffusion=\"antuono\""],
        );
    }

    #[test]
    fn blocked_loops_equal_pairwise_fish_with_cut() {
        // The absorbing layer is no pair term (the reference has none of it): off here.
        check(
            "cases/fish.toml",
            &["discretisation.dx=0.0296", "domain.absorbing_layer=0.0"],
        );
    }

    #[test]
    fn blocked_loops_equal_pairwise_fish_with_own_side_tail() {
        check(
            "cases/fish.toml",
            &[
                "discretisation.dx=0.0296",
                "domain.absorbing_layer=0.0",
                "bodies[0].tail_ghosts=\"own_side\"",
            ],
        );
    }

    #[test]
    fn the_tensile_switch_acts_on_interior_fluid_in_tension_and_can_be_turned_off() {
        // Still fluid at a uniform −1 kPa on Taylor–Green's perturbed periodic lattice (every
        // particle interior): the difference form −(p_j − p_i) gives no force at all; the sum
        // form −(p_j + p_i) gives the lattice's disorder times 2|p| (the attraction behind the
        // tensile instability). `scheme.tensile_switch = "off"` must give the sum form.
        // Measured (Δx = 0.04): max |du/dt| exactly 0 with the switch, 26.4 m/s² without.
        let run = |switch: &str| {
            let set = format!("scheme.tensile_switch=\"{switch}\"");
            let mut s = solver("cases/taylor_green.toml", &["discretisation.dx=0.04", &set]);
            let eos = s.params.eos;
            for i in 0..s.parts.n_fluid {
                s.parts.rho[i] = eos.density(-1000.0);
                s.parts.u[i] = V2::zeros();
            }
            s.rhs();
            s.du[..s.parts.n_fluid].iter().fold(0.0f64, |m, a| m.max(a.norm()))
        };
        let (on, off) = (run("interior"), run("off"));
        eprintln!("max |du/dt| at −1 kPa: switch on {on:e}, off {off:e} m/s²");
        assert!(on < 1e-9, "difference form in uniform tension: |du/dt| = {on:e} m/s²");
        assert!(
            off > 1e3 * on.max(1e-12),
            "sum form in uniform tension should feel the disorder: {off:e} m/s²"
        );
    }

    #[test]
    fn a_background_pressure_starts_still_water_at_rho0_and_its_ghosts_at_p_b() {
        // `fluid.background_pressure = 5 kPa` in the closed fish tank: p = c0²(ρ − ρ0) + p_b, so
        // water at rest starts at ρ0 with p = p_b, and the ghosts' extrapolated pressure
        // (eq. 19, still fluid, no gravity) is p_b, their density (inverse EOS) ρ0. Measured:
        // |p − p_b| ≤ 3.6·10⁻¹² Pa, ρ = ρ0 exactly.
        let mut s = solver("cases/fish.toml", &["fluid.background_pressure=5000.0"]);
        let (nf, eos) = (s.parts.n_fluid, s.params.eos);
        assert!(s.parts.rho[..nf].iter().all(|&r| r == eos.rho0) && s.parts.p[..nf].iter().all(|&p| p == 5000.0));
        s.rhs();
        let n = s.parts.rho.len();
        let (dp, drho) = (nf..n).fold((0.0f64, 0.0f64), |m, g| {
            (
                m.0.max((s.parts.p[g] - 5000.0).abs()),
                m.1.max((s.parts.rho[g] - eos.rho0).abs()),
            )
        });
        eprintln!("ghosts: max |p − p_b| {dp:e} Pa, max |ρ − ρ0| {drho:e} kg/m³");
        assert!(
            dp < 1e-6 && drho < 1e-9,
            "ghosts: |p − p_b| {dp:e} Pa, |ρ − ρ0| {drho:e} kg/m³"
        );
    }

    #[test]
    fn a_background_pressure_stirs_still_water_round_a_body_unless_it_takes_the_difference_form() {
        // A uniform pressure exerts no force in the continuum. The still fish of `fish_towed`
        // (h_max = 0, not towed, lattice start) in water at p = p_b = 5 kPa: eq. 10's sum form
        // turns p_b into force wherever Σ_j ∇W_ij V_j ≠ 0 — round the body (a Cartesian fluid
        // lattice against body-fitted ghosts) and most behind the cut tail's tip — and the
        // water starts to move; the tank's walls stay still. Measured after 10 steps: max |u|
        // 0.621 m/s (behind the tail tip) with `eq10`, 0.038 with `difference`; 3·10⁻¹² at
        // p_b = 0. Bounds 0.3 and 0.1 m/s.
        let run = |form: &str, pb: f64| {
            let sets = [
                format!("scheme.near_body_form=\"{form}\""),
                format!("fluid.background_pressure={pb:?}"),
                "initial.perturb=0.0".to_string(),
                "bodies[0].undulation.h_max=0.0".to_string(),
                "bodies[0].velocity=[0.0, 0.0]".to_string(),
            ];
            let sets: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
            let mut s = solver("cases/fish_towed.toml", &sets);
            for _ in 0..10 {
                crate::integrator::step(&mut s, f64::INFINITY).unwrap();
            }
            crate::integrator::max_speed(&s.parts.u[..s.parts.n_fluid])
        };
        let (eq10, diff, still) = (run("eq10", 5000.0), run("difference", 5000.0), run("eq10", 0.0));
        eprintln!(
            "max |u| after 10 steps: eq10 {eq10:.4} m/s, difference {diff:.4} m/s at 5 kPa; eq10 at 0 Pa {still:e} m/s"
        );
        assert!(
            eq10 > 0.3,
            "the sum form's error at 5 kPa was measured to stir the water to 0.621 m/s: {eq10}"
        );
        assert!(diff < 0.1, "the difference form next to the body: {diff} m/s");
        assert!(still < 1e-6, "still water at p = 0 should stay still: {still:e} m/s");
    }

    /// The fish at t = 0 (perturbed lattice, body at rest, no acceleration) with the fluid's
    /// density set to a pressure field `p(x)`; the body's force with each pressure reference.
    fn force_of(sets: &[&str], p: impl Fn(V2) -> f64) -> [(V2, f64); 2] {
        ["ambient", "none"].map(|r| {
            let mut all: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            all.push(format!("bodies[0].pressure_reference=\"{r}\""));
            // The layer takes no part in the body force, and is refused with gravity.
            all.push("domain.absorbing_layer=0.0".to_string());
            let all: Vec<&str> = all.iter().map(|s| s.as_str()).collect();
            let mut s = solver("cases/fish.toml", &all);
            let eos = s.params.eos;
            for i in 0..s.parts.n_fluid {
                s.parts.rho[i] = eos.density(p(s.parts.x[i]));
            }
            s.rhs();
            s.body_forces();
            (s.bodies[0].force.f_pressure, s.bodies[0].force.per_pa.x)
        })
    }

    #[test]
    fn a_body_feels_a_pressure_gradient_in_tension_as_in_compression() {
        // p = p0 + G (x − 1 m), G = 1 kPa/m, without gravity: −∮ p n dS = −G A x̂ whatever p0
        // (divergence theorem). With p0 = −3 kPa every fluid particle round the fish is in
        // tension, and an interior one takes eq. 10's difference form, whose share against the
        // ghosts misses its own pressure: summed in the fluid's own form the body feels the
        // gradient wrongly. Measured at L/Δx = 25 (t = 0, ambient reference, c0 = 100 m/s),
        // Fx/(−G A): sum form 0.9939 at +3 kPa, 0.9951 at −3 kPa; fluid form 0.9939 at +3 kPa
        // and −0.497 at −3 kPa (half the force, backwards). Tolerance 0.02 (0.6 % measured).
        let (g, a) = (1000.0, 0.08221 * 0.37 * 0.37);
        let mut got = vec![];
        for form in ["sum", "fluid"] {
            for p0 in [3000.0, -3000.0] {
                let set = format!("bodies[0].pressure_form=\"{form}\"");
                // c0 = 100 m/s: the density within 0.03 % of ρ0, the volumes alike at ±p0.
                let [(amb, _), _] = force_of(&[&set, "fluid.u_ref=10.0"], |x| p0 + g * (x.x - 1.0));
                got.push((form, p0, amb.x / (-g * a)));
            }
        }
        eprintln!("Fx/(−G A) by (form, p0): {got:?}");
        for &(form, p0, r) in &got {
            if form == "sum" || p0 > 0.0 {
                assert!((r - 1.0).abs() < 0.02, "{form} form at p0 = {p0} Pa: Fx = {r} of −G A");
            } else {
                assert!(r < 0.5, "the fluid form in tension was measured to feel −0.50 of the gradient (the reason for the sum form): {r} of −G A");
            }
        }
    }

    #[test]
    fn a_uniform_pressure_pushes_no_body_and_a_hydrostatic_one_gives_the_buoyancy() {
        // Uniform 1 kPa: no force with the ambient reference (to round-off); eq. 20 summed over
        // the raw pressure gives 1 kPa × fx_per_pa. Measured at L/Δx = 25: fx_per_pa = −0.0102 m,
        // so F = (−10.2, +2.2) N/m; with the reference |F| = 5·10⁻¹⁴ N/m.
        let [(amb, _), (raw, per_pa)] = force_of(&[], |_| 1000.0);
        eprintln!("uniform 1 kPa: ambient {amb:?}, none {raw:?}, fx_per_pa {per_pa:e} m");
        assert!(amb.norm() < 1e-9, "ambient reference: {amb:?} N/m");
        assert!(
            (raw.x - 1000.0 * per_pa).abs() < 1e-9 * raw.norm().max(1.0),
            "raw force {raw:?} against p·fx_per_pa {}",
            1000.0 * per_pa
        );
        assert!(
            raw.norm() > 1.0,
            "the raw sum should feel the uniform pressure: {raw:?}"
        );
        // Hydrostatic with c0 = 100 m/s (density within 0.15 % of ρ0, so the field is linear):
        // the buoyancy ρ0 g A upward. Measured: ambient (1·10⁻⁶, 0.9996), none (−0.69, 1.31) of
        // ρ0 g A — the raw sum pushes the fish back by 76 N/m at 0.74 m depth.
        let g = 9.81;
        let sets = ["fluid.gravity=[0.0, -9.81]", "fluid.u_ref=10.0"];
        let [(amb, _), (raw, _)] = force_of(&sets, |x| 1000.0 * g * (1.48 - x.y));
        let b = 1000.0 * g * 0.08221 * 0.37 * 0.37;
        eprintln!("hydrostatic: ambient {:?}, none {:?} of ρ0 g A", amb / b, raw / b);
        assert!(
            (amb.y / b - 1.0).abs() < 0.005 && (amb.x / b).abs() < 0.005,
            "ambient reference: {:?} of ρ0 g A",
            amb / b
        );
    }
}
