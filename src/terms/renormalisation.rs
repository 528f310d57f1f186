//! Renormalisation matrix, its inverse and λ (model.md eqs. 2–3; Randles & Libersky 1996;
//! Marrone et al. 2010, JCP 229:3652).
//!
//! B_i = Σ_j r_ji ⊗ ∇_iW_ij V_j (≈ I inside the fluid, dimensionless), L_i = B_i⁻¹, and
//! λ_i = the smallest eigenvalue of B_i (of the moment matrix, not of L_i).

use crate::math::Lanes;
use crate::pairs::PairCtx;
use crate::{M2, V2};

/// Below this λ the matrix B is treated as ill conditioned (a particle with a nearly empty
/// half-support: splashes, isolated particles); L falls back to the identity there, which
/// gives the plain, uncorrected SPH gradient.
pub const L_FALLBACK_LAMBDA: f64 = 0.1;

/// The smallest eigenvalue of the symmetric 2×2 matrix B.
#[inline(always)]
pub fn min_eigenvalue(b: &M2) -> f64 {
    let (a, c, d) = (b[(0, 0)], 0.5 * (b[(0, 1)] + b[(1, 0)]), b[(1, 1)]);
    let m = 0.5 * (a + d);
    let r = (0.25 * (a - d) * (a - d) + c * c).sqrt();
    m - r
}

/// The running sum B_i = Σ_j r_ji ⊗ ∇_iW_ij V_j = Σ_j (r_ji ⊗ r_ji) F V_j (symmetric), shared
/// by every pair loop that needs B.
#[derive(Clone, Copy, Default)]
pub struct MomentSum {
    xx: f64,
    xy: f64,
    yy: f64,
}

impl MomentSum {
    /// Add one pair: r_ji and w = F V_j (`moment_pair`).
    #[inline(always)]
    pub fn add(&mut self, d: V2, w: f64) {
        let [xx, xy, yy] = moment_pair([d.x, d.y], w);
        self.xx += xx;
        self.xy += xy;
        self.yy += yy;
    }

    pub fn matrix(&self) -> M2 {
        M2::new(self.xx, self.xy, self.xy, self.yy)
    }
}

/// B_i (eq. 2). `vol[j]` = m_j/ρ_j (m²).
///
/// Test oracle: the one-pair-at-a-time form the fused pass in `scheme::passes` is tested
/// against (to 1e-12); the solver runs the fused form.
#[doc(hidden)]
#[inline]
pub fn moment_matrix(ctx: &PairCtx, vol: &[f64], i: usize, nbrs: &[u32]) -> M2 {
    let mut b = MomentSum::default();
    ctx.pairs(i, nbrs, |j, d, _r, f| b.add(d, f * vol[j]));
    b.matrix()
}

/// B_i and, in the same pair loop, the raw gradient Σ_j (f_j − f_i) ∇_iW_ij V_j of a scalar f;
/// the renormalised gradient (eq. 8) is then L_i times the raw one, since L_i does not depend
/// on j.
///
/// Test oracle: the one-pair-at-a-time form the fused pass in `scheme::passes` is tested
/// against (to 1e-12); the solver runs the fused form.
#[doc(hidden)]
#[inline]
pub fn moment_matrix_and_gradient(ctx: &PairCtx, vol: &[f64], f: &[f64], i: usize, nbrs: &[u32]) -> (M2, V2) {
    let mut b = MomentSum::default();
    let mut g = V2::zeros();
    let fi = f[i];
    ctx.pairs(i, nbrs, |j, d, _r, gf| {
        let w = gf * vol[j];
        b.add(d, w);
        let [gx, gy] = density_gradient_pair([d.x, d.y], f[j], fi, w);
        g += V2::new(gx, gy);
    });
    (b.matrix(), g)
}

/// (L_i, λ_i) from B_i: L = B⁻¹ where λ ≥ `L_FALLBACK_LAMBDA`, else the identity.
#[inline]
pub fn correction(b: &M2) -> (M2, f64) {
    let lambda = min_eigenvalue(b);
    let l = if lambda >= L_FALLBACK_LAMBDA {
        b.try_inverse().unwrap_or_else(M2::identity)
    } else {
        M2::identity()
    };
    (l, lambda)
}

/// Renormalised gradient of a scalar field f over neighbours j < `n_only` (the fluid):
/// ⟨∇f⟩_i^L = Σ_j (f_j − f_i) L_i ∇_iW_ij V_j (model.md eq. 18 for f = λ; eq. 8 has the same form
/// for ρ, computed fused with B in `moment_matrix_and_gradient`). Ghosts (λ = 1 by convention)
/// are left out: they would tilt the normals of the fluid beside a wall.
///
/// Test oracle: the one-pair-at-a-time form the fused pass in `scheme::passes` is tested
/// against (to 1e-12); the solver runs the fused form.
#[doc(hidden)]
#[inline]
pub fn gradient_over(ctx: &PairCtx, vol: &[f64], f: &[f64], l_i: &M2, i: usize, nbrs: &[u32], n_only: usize) -> V2 {
    let fi = f[i];
    let mut g = V2::zeros();
    ctx.pairs(i, nbrs, |j, d, _r, gf| {
        if j < n_only {
            let [gx, gy] = crate::terms::shifting::lambda_gradient_pair([d.x, d.y], f[j], fi, gf, vol[j]);
            g += V2::new(gx, gy);
        }
    });
    l_i * g
}

/// One pair's share of B_i (eq. 2), r_ji ⊗ ∇_iW_ij V_j with ∇_iW_ij V_j = w r_ji (w = F V_j):
/// the entries [xx, xy, yy].
#[inline(always)]
pub fn moment_pair<R: Lanes>(r_ji: [R; 2], w: R) -> [R; 3] {
    [r_ji[0] * r_ji[0] * w, r_ji[0] * r_ji[1] * w, r_ji[1] * r_ji[1] * w]
}

/// One pair's share of the density gradient of eq. 8 before L_i, (ρ_j − ρ_i) ∇_iW_ij V_j with
/// ∇_iW_ij V_j = w r_ji.
#[inline(always)]
pub fn density_gradient_pair<R: Lanes>(r_ji: [R; 2], rho_j: R, rho_i: R, w: R) -> [R; 2] {
    let g = (rho_j - rho_i) * w;
    [r_ji[0] * g, r_ji[1] * g]
}
