//! Continuity equation with δ-diffusion (model.md eqs. 4–8; Molteni & Colagrossi 2009,
//! CPC 180:861; Antuono et al. 2010, CPC 181:532).
//!
//! Dρ_i/Dt = −ρ_i Σ_j u_ji·∇_iW_ij V_j + δ h c0 Σ_j ψ_ij (r_ji·∇_iW_ij)/|r_ji|² V_j (kg/m³/s).
//! With ∇_iW_ij = F r_ji the diffusive factor (r_ji·∇_iW_ij)/|r_ji|² is just F.

use crate::math::Lanes;
use serde::{Deserialize, Serialize};

/// The density-diffusion variant, chosen by name in the case (`scheme.diffusion`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Diffusion {
    /// ψ_ij = 2(ρ_j − ρ_i) (eq. 5; Molteni & Colagrossi 2009). Also read as `molteni_colagrossi`.
    #[serde(alias = "molteni_colagrossi")]
    MolteniColagrossi2009,
    /// ψ_ij = 2(ρ_j − ρ_i) − (⟨∇ρ⟩_i^L + ⟨∇ρ⟩_j^L)·r_ji (eqs. 7–8; Antuono et al. 2010), the
    /// δ-SPH default: it vanishes for a linear (e.g. hydrostatic) density field. Also read as
    /// `antuono`.
    #[serde(alias = "antuono")]
    Antuono2010,
}

impl Diffusion {
    /// Whether ψ needs the renormalised density gradients.
    pub fn needs_gradient(self) -> bool {
        matches!(self, Diffusion::Antuono2010)
    }
}

/// One pair's share of Σ_j u_ji·∇_iW_ij V_j (eq. 4, 1/s); multiply the sum by −ρ_i.
#[inline(always)]
pub fn divergence<R: Lanes>(u_ji: [R; 2], grad_w: [R; 2], v_j: R) -> R {
    (u_ji[0] * grad_w[0] + u_ji[1] * grad_w[1]) * v_j
}

/// ψ_ij of Molteni & Colagrossi 2009 (eq. 5): 2(ρ_j − ρ_i) (kg/m³).
#[inline(always)]
pub fn psi_molteni_colagrossi<R: Lanes>(rho_j: R, rho_i: R) -> R {
    (rho_j - rho_i) * 2.0
}

/// ψ_ij of Antuono et al. 2010 (eq. 7): eq. 5's less (⟨∇ρ⟩_j^L + ⟨∇ρ⟩_i^L)·r_ji (kg/m³).
#[inline(always)]
pub fn psi_antuono<R: Lanes>(rho_j: R, rho_i: R, grad_j: [R; 2], grad_i: [R; 2], r_ji: [R; 2]) -> R {
    psi_molteni_colagrossi(rho_j, rho_i) - ((grad_j[0] + grad_i[0]) * r_ji[0] + (grad_j[1] + grad_i[1]) * r_ji[1])
}

/// One pair's share of the diffusive sum Σ_j ψ_ij F V_j (eq. 4, with
/// (r_ji·∇_iW_ij)/|r_ji|² = F); multiply the sum by δ h c0.
#[inline(always)]
pub fn diffusion<R: Lanes>(psi: R, f: R, v_j: R) -> R {
    psi * f * v_j
}
