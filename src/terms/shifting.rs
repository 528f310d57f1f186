//! Particle shifting and free-surface classification (model.md eqs. 14–18; Sun et al. 2017,
//! CMAME 315:25, eqs. 23–27; Marrone et al. 2010, JCP 229:3652 for the scan-region detector).
//!
//! δr_i = −CFL·Ma·(2h)² Σ_j [1 + R (W_ij/W(Δx))ⁿ] ∇_iW_ij m_j/(ρ_i + ρ_j), CFL·Ma = U_max Δt/h
//! (the study plan's eq. 16 has c0 where U_max belongs). Applied once per time step, after the
//! integrator's step, to fluid particles only, and then by class (eq. 15):
//! free surface (λ < 0.4): none; near surface (0.4 ≤ λ ≤ 0.75): (I − n⊗n) δr; interior: δr.

use crate::math::Lanes;
use crate::particles::SurfaceClass;
use crate::V2;
use serde::{Deserialize, Serialize};

/// The shifting technique, chosen by name (`scheme.shifting`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shifting {
    /// No shifting: plain δ-SPH.
    None,
    /// Sun et al. 2017 (δ+-SPH).
    Sun2017,
}

/// The free-surface detector, chosen by name (`scheme.surface_detector`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SurfaceDetector {
    /// λ thresholds only (eq. 15). On a flat surface λ ≈ 0.5 (measured 0.4996 on a lattice at
    /// h = 2Δx), so this marks a flat surface's top row `near_surface`, not `free_surface`.
    Lambda,
    /// Marrone et al. 2010: λ < 0.2 free surface, λ > 0.75 interior, and in between free
    /// surface only if the scan region above the particle (along n) holds no neighbour,
    /// otherwise near surface. The default.
    Marrone2010,
}

/// λ below which Marrone et al. 2010 mark a particle free surface without the scan test.
pub const MARRONE_LAMBDA_FREE: f64 = 0.2;

/// Marrone 2010's scan-region test: true if some neighbour j lies in the umbrella-shaped
/// region around T = r_i + h n (|r_ij| ≥ √2 h: |r_j − T| < h; else |n·(r_j − T)| + |τ·(r_j − T)| < h).
/// `rel` holds the separations r_j − r_i of the neighbours.
#[inline]
pub fn scan_region_occupied(n: V2, h: f64, rel: impl Iterator<Item = V2>) -> bool {
    let t = n * h;
    let tau = V2::new(-n.y, n.x);
    let lim2 = 2.0 * h * h;
    for d in rel {
        let dt = d - t;
        if d.norm_squared() >= lim2 {
            if dt.norm_squared() < h * h {
                return true;
            }
        } else if n.dot(&dt).abs() + tau.dot(&dt).abs() < h {
            return true;
        }
    }
    false
}

/// λ below which a particle is on the free surface (eq. 15).
pub const LAMBDA_FREE: f64 = 0.4;
/// λ above which a particle is interior (eq. 15).
pub const LAMBDA_INTERIOR: f64 = 0.75;

/// Class of a particle from its λ (eq. 15).
#[inline]
pub fn classify(lambda: f64) -> SurfaceClass {
    if lambda < LAMBDA_FREE {
        SurfaceClass::FreeSurface
    } else if lambda <= LAMBDA_INTERIOR {
        SurfaceClass::NearSurface
    } else {
        SurfaceClass::Interior
    }
}

/// Class of a particle by Marrone et al. 2010: free surface below `MARRONE_LAMBDA_FREE`,
/// interior above `LAMBDA_INTERIOR`, and in between free surface unless the scan region round
/// r_i + h n_i holds a neighbour (`occupied`, asked only then: `scan_region_occupied`).
#[inline]
pub fn classify_marrone2010(lambda: f64, occupied: impl FnOnce() -> bool) -> SurfaceClass {
    if lambda < MARRONE_LAMBDA_FREE {
        SurfaceClass::FreeSurface
    } else if lambda > LAMBDA_INTERIOR {
        SurfaceClass::Interior
    } else if occupied() {
        SurfaceClass::NearSurface
    } else {
        SurfaceClass::FreeSurface
    }
}

/// Outward unit normal n = −∇λ/|∇λ| (λ falls towards the surface); zero where |∇λ| is too
/// small to give a direction (below `1e-6/h`).
#[inline]
pub fn normal(grad_lambda: V2, h: f64) -> V2 {
    let g = grad_lambda.norm();
    if g * h > 1e-6 {
        -grad_lambda / g
    } else {
        V2::zeros()
    }
}

/// Parameters of Sun 2017 shifting.
#[derive(Clone, Copy, Debug)]
pub struct Sun2017 {
    /// R (–), 0.2.
    pub r: f64,
    /// n (–), 4.
    pub n: i32,
    /// W(Δx) at the initial spacing (1/m²).
    pub w_dx: f64,
}

impl Sun2017 {
    /// (W_ij/W(Δx))ⁿ of eq. 16; n = 4 (the default) by two squarings, the bits of powi(4)
    /// without its library call.
    #[inline(always)]
    pub fn ratio_power<R: Lanes>(&self, w_ij: R) -> R {
        let ratio = w_ij * (1.0 / self.w_dx);
        if self.n == 4 {
            (ratio * ratio) * (ratio * ratio)
        } else {
            ratio.powi(self.n)
        }
    }

    /// One pair's weight F [1 + R (W_ij/W(Δx))ⁿ] m_j/(ρ_j + ρ_i) in eq. 16: times r_ji it is the
    /// pair's share of Σ_j [1 + R (W_ij/W(Δx))ⁿ] ∇_iW_ij m_j/(ρ_i + ρ_j), which is then
    /// multiplied by −(U_max Δt/h)(2h)².
    #[inline(always)]
    pub fn pair_weight<R: Lanes>(&self, f: R, w_ij: R, m_j: R, rho_j: R, rho_i: R) -> R {
        f * (self.ratio_power(w_ij) * self.r + 1.0) * m_j / (rho_j + rho_i)
    }
}

/// Apply the class rule of eq. 15 to a raw shift δr.
#[inline]
pub fn by_class(dr: V2, class: SurfaceClass, n: V2) -> V2 {
    match class {
        SurfaceClass::FreeSurface => V2::zeros(),
        SurfaceClass::NearSurface => dr - n * n.dot(&dr),
        SurfaceClass::Interior => dr,
    }
}

/// One pair's share of the λ gradient of eq. 18 before L_i, (λ_j − λ_i) ∇_iW_ij V_j with
/// ∇_iW_ij = f r_ji.
#[inline(always)]
pub fn lambda_gradient_pair<R: Lanes>(r_ji: [R; 2], lam_j: R, lam_i: R, f: R, v_j: R) -> [R; 2] {
    let w = f * (lam_j - lam_i) * v_j;
    [r_ji[0] * w, r_ji[1] * w]
}
