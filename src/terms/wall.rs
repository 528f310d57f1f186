//! Fixed ghost particles: pressure and velocity extrapolated from the fluid (model.md eq. 19;
//! Adami, Hu & Adams 2012, JCP 231:7057, eqs. 27–28).
//!
//! p_g = [Σ_f p_f W_gf + (f − a_g)·Σ_f ρ_f r_gf W_gf] / Σ_f W_gf, r_gf = r_g − r_f;
//! for the ghosts of a tank's walls, only the wall-normal part of f − a_g (`normal_part`);
//! ρ_g = ρ0 + p_g/c0²; ũ_g = Σ_f u_f W_gf / Σ_f W_gf and, for no-slip, u*_g = 2u_g − ũ_g in the
//! viscous term. A ghost with no fluid neighbour keeps p = 0 and u* = u_g.

use crate::domain::Domain;
use crate::pairs::PairCtx;
use crate::V2;

/// The part of f − a_g (m/s²) that the extrapolation of a tank-wall ghost at `x` uses: the
/// components normal to the walls it lies behind (x beyond a side in that axis; both at a
/// corner). Eq. 19 comes from the fluid's momentum balance across the wall, where the fluid
/// moves with the wall; along the wall it need not (a film falls down a vertical wall while the
/// wall stays put), and there the full vector gave the ghosts beside a film a hydrostatic
/// gradient that held the film up. Measured on `dam_break` (H/Δx = 50) with eq. 10 between fluid
/// and ghosts: with the full vector a particle of the run-up jet hung on the far wall at 3.3 H
/// and crept up over its top (t = 1.29 s); on `dam_break_column` the contact-line particle went
/// 0.45 Δx past the left wall's face, with the normal part none passes the face.
#[inline]
pub fn normal_part(f: V2, x: V2, domain: &Domain) -> V2 {
    let mut n = V2::zeros();
    for k in 0..2 {
        if x[k] < domain.min[k] || x[k] > domain.max[k] {
            n[k] = f[k];
        }
    }
    n
}

/// Extrapolated (p_g, u*_g, s_g) for ghost g, whose neighbour list holds fluid particles only;
/// `f_rel` = f − a_g, the body force less the ghost's own acceleration (m/s²).
/// s_g = Σ_f ρ_f r_gf W_gf / Σ_f W_gf (kg/m²) is −∂p_g/∂a_g: how the ghost's pressure answers its
/// own acceleration (the implicit body coupling, `Solver::body_forces`). A ghost with no fluid
/// within reach takes `p_none` (the background pressure p_b; no fluid sees it).
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn adami2012(
    ctx: &PairCtx,
    p: &[f64],
    rho: &[f64],
    u: &[V2],
    g: usize,
    nbrs: &[u32],
    f_rel: V2,
    u_g: V2,
    no_slip: bool,
    p_none: f64,
) -> (f64, V2, V2) {
    let (mut sw, mut spw) = (0.0, 0.0);
    let mut srw = V2::zeros();
    let mut suw = V2::zeros();
    ctx.weighted_pairs(g, nbrs, |f, d, r, _, cut_w| {
        let w = ctx.kernel.w(r) * cut_w;
        sw += w;
        spw += p[f] * w;
        srw -= d * (rho[f] * w); // r_gf = −d
        suw += u[f] * w;
    });
    if sw <= 0.0 {
        return (p_none, u_g, V2::zeros());
    }
    let p_g = (spw + f_rel.dot(&srw)) / sw;
    let u_star = if no_slip { 2.0 * u_g - suw / sw } else { u_g };
    (p_g, u_star, srw / sw)
}
