//! Vorticity ω_z from the renormalised SPH velocity gradient (Randles & Libersky 1996):
//! ⟨∇u⟩_i^L = Σ_j (u_j − u_i) ⊗ (L_i ∇_iW_ij) V_j, ω_z = ∂v/∂x − ∂u/∂y (1/s).

use crate::math::Lanes;
use crate::pairs::PairCtx;
use crate::{M2, V2};

#[inline]
pub fn vorticity(ctx: &PairCtx, vol: &[f64], u: &[V2], l_i: &M2, i: usize, nbrs: &[u32]) -> f64 {
    let ui = u[i];
    let mut g = M2::zeros();
    ctx.pairs(i, nbrs, |j, d, _r, f| {
        let gw = l_i * (d * (f * vol[j]));
        g += (u[j] - ui) * gw.transpose();
    });
    g[(1, 0)] - g[(0, 1)]
}

/// One pair's share of the raw velocity gradient Σ_j (u_j − u_i) ⊗ ∇_iW_ij V_j before L_i, with
/// ∇_iW_ij V_j = t r_ji: the entries [∂u/∂x, ∂u/∂y, ∂v/∂x, ∂v/∂y] (the renormalised gradient is
/// the sum times L_iᵀ).
#[inline(always)]
pub fn velocity_gradient_pair<R: Lanes>(u_ji: [R; 2], r_ji: [R; 2], t: R) -> [R; 4] {
    [
        u_ji[0] * r_ji[0] * t,
        u_ji[0] * r_ji[1] * t,
        u_ji[1] * r_ji[0] * t,
        u_ji[1] * r_ji[1] * t,
    ]
}
