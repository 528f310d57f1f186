//! Momentum equation (model.md eqs. 9–12; Sun et al. 2017, CMAME 315:25, eq. 3; Monaghan &
//! Gingold 1983 for the viscous term).
//!
//! Du_i/Dt = (1/ρ_i) Σ_j [F_ij + K μ π_ij] ∇_iW_ij V_j + f_i (m/s²), with
//! F_ij = −(p_j + p_i) if p_i ≥ 0, −(p_j − p_i) if p_i < 0 (tensile-instability control),
//! the difference form only for particles classed interior: at and near a free surface the sum
//! form is what imposes p = 0 on the missing side of the kernel (Sun et al. 2018, APOR 72:60,
//! apply the switch away from the free surface; with it everywhere, a dam-break toe runs away
//! with an ever more negative pressure — measured: blow-up at t = 0.014 s on `dam_break_column`),
//! K = 2(dim + 2) = 8, π_ij = u_ji·r_ji/|r_ji|², μ = ρ0 ν.

use crate::math::Lanes;

/// K = 2(dim + 2) for two dimensions (eq. 11).
pub const K_VISCOUS: f64 = 8.0;

/// F_ij (Pa) in the given form of eq. 10: −(p_j + p_i) (sum) or −(p_j − p_i) (difference); which
/// form particle i takes is `sum_form` (the tensile switch) or, with a body near,
/// `scheme::takes_sum_form`. The body force applies it to pressures less a reference
/// (`Solver::body_forces`). Between a fluid particle and a wall or body ghost g it is the same,
/// with the ghost's extrapolated pressure p_g (eq. 19): the wall is seen as the fluid it stands
/// for, hydrostatically consistent, and may pull as well as push (walls that only push fed an
/// instability at a dam-break toe: docs/validation/walls.md, "Tried").
#[inline(always)]
pub fn pressure_term_in(sum_form: bool, p_i: f64, p_j: f64) -> f64 {
    pressure_term(p_j, if sum_form { p_i } else { -p_i })
}

/// Whether eq. 10 takes the sum form for particle i (pressure p_i, classed interior or not).
#[inline(always)]
pub fn sum_form(p_i: f64, interior: bool) -> bool {
    p_i >= 0.0 || !interior
}

/// F_ij of eq. 10 (Pa), −(p_j + s): s = p_i in the sum form, −p_i in the difference form.
#[inline(always)]
pub fn pressure_term<R: Lanes>(p_j: R, s: R) -> R {
    -(p_j + s)
}

/// K μ π_ij (Pa), π_ij = u_ji·r_ji/|r_ji|² (eqs. 11–12), as (u_ji·r_ji) K μ / |r_ji|².
#[inline(always)]
pub fn viscous<R: Lanes>(u_ji: [R; 2], r_ji: [R; 2], k_mu: R, r2: R) -> R {
    (u_ji[0] * r_ji[0] + u_ji[1] * r_ji[1]) * k_mu / r2
}

/// One pair's weight (F_ij + K μ π_ij) V_j (Pa m²) in eq. 9: times ∇_iW_ij it is the pair's
/// share of the sum, which is then divided by ρ_i.
#[inline(always)]
pub fn pair_weight<R: Lanes>(f_ij: R, k_mu_pi: R, v_j: R) -> R {
    (k_mu_pi + f_ij) * v_j
}
