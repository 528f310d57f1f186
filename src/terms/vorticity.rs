//! Vorticity ω_z from the renormalised SPH velocity gradient (Randles & Libersky 1996):
//! ⟨∇u⟩_i^L = Σ_j (u_j − u_i) ⊗ (L_i ∇_iW_ij) V_j, ω_z = ∂v/∂x − ∂u/∂y (1/s).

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
