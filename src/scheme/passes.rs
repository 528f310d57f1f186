//! The fused pair passes (blocked SIMD loops) the solver runs: the right-hand side of continuity
//! and momentum, the moments B, L, λ and ⟨∇ρ⟩, the shifting pass and the normal pass.

use super::*;
use crate::kernel::WendlandC2;
use crate::math::{F4, LANES};
use crate::pairs::block::{self, Block, Ghosts};
use crate::pairs::PairCtx;
use crate::particles::{Particles, SurfaceClass};
use crate::terms::continuity::{self};
use crate::terms::momentum::{self};
use crate::terms::renormalisation as renorm;
use crate::terms::shifting::{self, Sun2017, SurfaceDetector};
use crate::{M2, V2};

/// F_ij and K μ π_ij (Pa) of the momentum equation (eqs. 10–12) between fluid particle i
/// (pressure p_i, velocity u_i, taking eq. 10's sum form or not: `takes_sum_form`) and particle j at r_ji = d:
/// fluid–fluid with the tensile switch, fluid–ghost with eq. 10 on the ghost's extrapolated
/// pressure (`momentum::pressure_term_in`) and, for no-slip, u*_g.
/// `rhs` and the tests' reference use it; `body_forces` shares its viscous term and eq. 10 (in
/// the sum form for the pressure by default: `case::PressureForm`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn momentum_pair_terms(
    parts: &Particles,
    nf: usize,
    k_mu: f64,
    p_i: f64,
    u_i: V2,
    sum_form: bool,
    j: usize,
    d: V2,
) -> (f64, f64) {
    let f_ij = momentum::pressure_term_in(sum_form, p_i, parts.p[j]);
    if j < nf {
        let u_ji = parts.u[j] - u_i;
        (
            f_ij,
            momentum::viscous([u_ji.x, u_ji.y], [d.x, d.y], k_mu, d.norm_squared()),
        )
    } else {
        (f_ij, ghost_viscous_term(parts, k_mu, u_i, j, d))
    }
}

/// Whether fluid particle i takes eq. 10's sum form in the momentum equation: the tensile
/// switch (`momentum::sum_form`, interior particles only when `tensile_switch`), and the
/// difference form next to a body with `near_body_difference` unless i is classed free surface.
#[inline(always)]
pub(super) fn takes_sum_form(parts: &Particles, i: usize, params: &Params, cut_mask: &[u32]) -> bool {
    let class = parts.class[i];
    if params.near_body_difference && class != SurfaceClass::FreeSurface && cut_mask.get(i).is_some_and(|&m| m != 0) {
        return false;
    }
    momentum::sum_form(parts.p[i], params.tensile_switch && class == SurfaceClass::Interior)
}

/// K μ π_ig (Pa) between fluid particle i (velocity u_i) and ghost j at r_ji = d: with u*_g for a
/// no-slip ghost, none for free slip (eq. 12, Adami et al. 2012).
#[inline(always)]
pub(super) fn ghost_viscous_term(parts: &Particles, k_mu: f64, u_i: V2, j: usize, d: V2) -> f64 {
    if parts.no_slip[j] {
        let u_ji = parts.u_visc[j] - u_i;
        momentum::viscous([u_ji.x, u_ji.y], [d.x, d.y], k_mu, d.norm_squared())
    } else {
        0.0
    }
}

/// The fluid neighbours' share of the right-hand side of fluid particle i, one gathered block
/// (`S` = [V_j, p_j, ρ_j], `V` = [u_j] or [u_j, ⟨∇ρ⟩_j^L] for Antuono's ψ): lane sums of
/// Σ u_ji·∇_iW_ij V_j (eq. 4), Σ ψ_ij F V_j (eqs. 5–7) and Σ [F_ij + K μ π_ij] ∇_iW_ij V_j
/// (eqs. 9–12) with F_ij = −(p_j + s_p): the term functions of `continuity` and `momentum`
/// on four pairs at a time; `tests` check them against the same functions one pair at a time.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn rhs_fluid_block<const V: usize>(
    b: &Block<3, V>,
    kernel: &WendlandC2,
    ui: V2,
    rhoi: f64,
    gi: V2,
    s_p: f64,
    k_mu: f64,
    acc: &mut [F4; 4],
) {
    let s = |x: f64| F4::splat(x);
    let (rhoi, s_p, k_mu) = (s(rhoi), s(s_p), s(k_mu));
    let mut c = 0;
    while c < b.n {
        let (dx, dy, r2) = (F4::at(&b.dx, c), F4::at(&b.dy, c), F4::at(&b.r2, c));
        let (vol, p, rho) = (F4::at(&b.s[0], c), F4::at(&b.s[1], c), F4::at(&b.s[2], c));
        let f = kernel.grad_factor4(r2.sqrt());
        let (gx, gy) = (dx * f, dy * f);
        let u_ji = [F4::at(&b.vx[0], c) - ui.x, F4::at(&b.vy[0], c) - ui.y];
        acc[0] += continuity::divergence(u_ji, [gx, gy], vol);
        let psi = if V == 2 {
            let grad_j = [F4::at(&b.vx[V - 1], c), F4::at(&b.vy[V - 1], c)];
            continuity::psi_antuono(rho, rhoi, grad_j, [s(gi.x), s(gi.y)], [dx, dy])
        } else {
            continuity::psi_molteni_colagrossi(rho, rhoi)
        };
        acc[1] += continuity::diffusion(psi, f, vol);
        let visc = momentum::viscous(u_ji, [dx, dy], k_mu, r2);
        let m = momentum::pair_weight(momentum::pressure_term(p, s_p), visc, vol);
        acc[2] += gx * m;
        acc[3] += gy * m;
        c += LANES;
    }
}

/// The right-hand side's pair loop (`Solver::rhs_pairs`).
pub(super) struct RhsPass<'a, const V: usize> {
    pub(super) ctx: PairCtx<'a>,
    pub(super) parts: &'a Particles,
    pub(super) vol: &'a [f64],
    /// K μ (Pa·s).
    pub(super) k_mu: f64,
    /// δ h c0 (m²/s).
    pub(super) diff_coef: f64,
    pub(super) gravity: V2,
    pub(super) params: &'a Params,
    pub(super) cut_mask: &'a [u32],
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
                1,
                vecs,
                blk,
                |j, d, _, f| {
                    // Ghosts: divergence, and momentum with eq. 10 on the ghost pressure and u*_g; no
                    // δ-diffusion (ghosts carry the extrapolated, hydrostatically consistent density).
                    let gw = d * f;
                    let u_ji = parts.u[j] - ui;
                    gdiv += continuity::divergence([u_ji.x, u_ji.y], [gw.x, gw.y], vol[j]);
                    let (f_ij, visc) = momentum_pair_terms(parts, nf, k_mu, pi, ui, sum_form, j, d);
                    gacc += gw * momentum::pair_weight(f_ij, visc, vol[j]);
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
pub(super) struct ShiftPass<'a, const V: usize> {
    pub(super) ctx: PairCtx<'a>,
    pub(super) vol: &'a [f64],
    pub(super) parts: &'a Particles,
    pub(super) vecs: [&'a [V2]; V],
    pub(super) sun: Sun2017,
    /// −(U_max Δt/h)(2h)² (m²).
    pub(super) scale: f64,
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
        let (rhoi, ui) = (F4::splat(p.rho[i]), p.u[i]);
        let mut a = [F4::default(); 9];
        for run in block::runs(nb) {
            block::fill(
                ctx,
                i,
                run,
                p.n_fluid,
                Ghosts::InBlock,
                [self.vol, &p.m, &p.rho],
                2,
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
                let bm = renorm::moment_pair([dx, dy], wv);
                a[0] += bm[0];
                a[1] += bm[1];
                a[2] += bm[2];
                let k = sun.pair_weight(f, kernel.w4(r), m, rho, rhoi);
                a[3] += dx * k;
                a[4] += dy * k;
                if V == 1 {
                    let t = wv * F4::at(&b.fluid, c);
                    let u_ji = [F4::at(&b.vx[0], c) - ui.x, F4::at(&b.vy[0], c) - ui.y];
                    let gu = vorticity::velocity_gradient_pair(u_ji, [dx, dy], t);
                    a[5] += gu[0];
                    a[6] += gu[1];
                    a[7] += gu[2];
                    a[8] += gu[3];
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
pub(super) struct MomentPass<'a> {
    pub(super) ctx: PairCtx<'a>,
    pub(super) vol: &'a [f64],
    pub(super) rho: &'a [f64],
    pub(super) nf: usize,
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
        let rho_i = F4::splat(self.rho[i]);
        let mut a = [F4::default(); 5];
        for run in block::runs(nb) {
            block::fill(
                &self.ctx,
                i,
                run,
                self.nf,
                Ghosts::InBlock,
                [self.vol, self.rho],
                1,
                [],
                blk,
                |_, _, _, _| {},
            );
            let b = &**blk;
            let mut c = 0;
            while c < b.n {
                let (dx, dy) = (F4::at(&b.dx, c), F4::at(&b.dy, c));
                let w = kernel.grad_factor4(F4::at(&b.r2, c).sqrt()) * F4::at(&b.s[0], c);
                let bm = renorm::moment_pair([dx, dy], w);
                a[0] += bm[0];
                a[1] += bm[1];
                a[2] += bm[2];
                let g = renorm::density_gradient_pair([dx, dy], F4::at(&b.s[1], c), rho_i, w);
                a[3] += g[0];
                a[4] += g[1];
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
pub(super) struct NormalPass<'a> {
    pub(super) ctx: PairCtx<'a>,
    pub(super) parts: &'a Particles,
    pub(super) vol: &'a [f64],
    /// h (m).
    pub(super) h: f64,
    pub(super) detector: SurfaceDetector,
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
        let lam_i = F4::splat(parts.lambda[i]);
        let mut g = [F4::default(); 2];
        for run in block::runs(nb) {
            block::fill(
                ctx,
                i,
                run,
                nf,
                Ghosts::Skip,
                [vol, &parts.lambda[..]],
                1,
                [],
                blk,
                |_, _, _, _| {},
            );
            let b = &**blk;
            let mut c = 0;
            while c < b.n {
                let f = kernel.grad_factor4(F4::at(&b.r2, c).sqrt());
                let r_ji = [F4::at(&b.dx, c), F4::at(&b.dy, c)];
                let gl = shifting::lambda_gradient_pair(r_ji, F4::at(&b.s[1], c), lam_i, f, F4::at(&b.s[0], c));
                g[0] += gl[0];
                g[1] += gl[1];
                c += LANES;
            }
        }
        let grad = parts.l[i] * V2::new(g[0].sum(), g[1].sum());
        let n = shifting::normal(grad, h);
        let lam = parts.lambda[i];
        let class = match detector {
            SurfaceDetector::Lambda => shifting::classify(lam),
            SurfaceDetector::Marrone2010 => shifting::classify_marrone2010(lam, || {
                // Fluid and body ghosts: a wall above the waterline is not fluid, so the contact
                // line stays on the free surface, but a submerged body is matter.
                let mut rel = Vec::with_capacity(nb.list().len());
                ctx.pairs(i, nb.list(), |j, d, _, _| {
                    if j < nf || parts.kind[j] == crate::particles::Kind::Body {
                        rel.push(d)
                    }
                });
                shifting::scan_region_occupied(n, h, rel.into_iter())
            }),
        };
        (n, class)
    }
}

/// Vorticity ω_z = ∂v/∂x − ∂u/∂y of each fluid particle from the renormalised gradient
/// ⟨∇u⟩^L = [Σ_j (u_j − u_i) ⊗ ∇_iW_ij V_j] L_iᵀ (model.md, "Vorticity"), ghosts included: the
/// blocked form of `vorticity::vorticity`, the same sum in another order.
pub(super) struct VorticityPass<'a> {
    pub(super) ctx: PairCtx<'a>,
    pub(super) vol: &'a [f64],
    pub(super) parts: &'a Particles,
}

impl block::PairPass for VorticityPass<'_> {
    type Scratch = Box<Block<1, 1>>;
    type Out = f64;

    fn scratch(&self) -> Self::Scratch {
        Block::new()
    }

    #[inline(always)]
    fn particle(&self, blk: &mut Self::Scratch, i: usize, nb: crate::pairs::neighbours::Nbrs) -> Self::Out {
        let (p, kernel) = (self.parts, self.ctx.kernel);
        let ui = p.u[i];
        let mut a = [F4::default(); 4];
        for run in block::runs(nb) {
            block::fill(
                &self.ctx,
                i,
                run,
                p.n_fluid,
                Ghosts::InBlock,
                [self.vol],
                1,
                [&p.u[..]],
                blk,
                |_, _, _, _| {},
            );
            let b = &**blk;
            let mut c = 0;
            while c < b.n {
                let (dx, dy) = (F4::at(&b.dx, c), F4::at(&b.dy, c));
                let t = kernel.grad_factor4(F4::at(&b.r2, c).sqrt()) * F4::at(&b.s[0], c);
                let u_ji = [F4::at(&b.vx[0], c) - ui.x, F4::at(&b.vy[0], c) - ui.y];
                let gu = vorticity::velocity_gradient_pair(u_ji, [dx, dy], t);
                a[0] += gu[0];
                a[1] += gu[1];
                a[2] += gu[2];
                a[3] += gu[3];
                c += LANES;
            }
        }
        let t = a.map(F4::sum);
        let g = M2::new(t[0], t[1], t[2], t[3]) * p.l[i].transpose();
        g[(1, 0)] - g[(0, 1)]
    }
}
