//! The Wendland C2 smoothing kernel in two dimensions (model.md, "Kernel and discretisation";
//! Wendland 1995, Adv. Comput. Math. 4:389; the 2-D normalisation of Dehnen & Aly 2012,
//! MNRAS 425:1068).
//!
//! W(r, h) = 7/(4πh²) (1 − q/2)⁴ (2q + 1) for q = r/h ≤ 2, else 0. The support radius is 2h.

use crate::math::F4;
use crate::V2;

/// Wendland C2 kernel for a fixed smoothing length `h` (m).
#[derive(Clone, Copy, Debug)]
pub struct WendlandC2 {
    /// Smoothing length h (m).
    pub h: f64,
    alpha: f64,
    inv_h: f64,
    /// 5α/h², the constant of F.
    c_grad: f64,
    /// Support radius 2h (m), squared.
    pub support2: f64,
}

impl WendlandC2 {
    pub fn new(h: f64) -> Self {
        Self {
            h,
            alpha: 7.0 / (4.0 * std::f64::consts::PI * h * h),
            inv_h: 1.0 / h,
            c_grad: 5.0 * 7.0 / (4.0 * std::f64::consts::PI * h * h) / (h * h),
            support2: 4.0 * h * h,
        }
    }

    /// Support radius 2h (m).
    pub fn support(&self) -> f64 {
        2.0 * self.h
    }

    /// W(r) (1/m²).
    #[inline(always)]
    pub fn w(&self, r: f64) -> f64 {
        let q = r * self.inv_h;
        if q >= 2.0 {
            return 0.0;
        }
        let a = 1.0 - 0.5 * q;
        let a2 = a * a;
        self.alpha * a2 * a2 * (2.0 * q + 1.0)
    }

    /// The scalar F(r) ≥ 0 such that ∇_i W_ij = F(r) r_ji, with r_ji = r_j − r_i
    /// (dW/dr = −5 α q (1 − q/2)³ / h, so F = −W'(r)/r = 5 α (1 − q/2)³ / h²) (1/m⁴).
    #[inline(always)]
    pub fn grad_factor(&self, r: f64) -> f64 {
        let q = r * self.inv_h;
        if q >= 2.0 {
            return 0.0;
        }
        let a = 1.0 - 0.5 * q;
        5.0 * self.alpha * a * a * a * self.inv_h * self.inv_h
    }

    /// W(r) on `LANES` distances at once, for the blocked pair loops (1/m²): the same formula
    /// without a branch, zero from q = 2 on (1 − q/2 clamped at 0), so padding entries beyond
    /// the support contribute nothing.
    #[inline(always)]
    pub fn w4(&self, r: F4) -> F4 {
        let q = r * self.inv_h;
        let a = (F4::splat(1.0) - q * 0.5).max0();
        let a2 = a * a;
        a2 * a2 * (q * 2.0 + 1.0) * self.alpha
    }

    /// F(r) on `LANES` distances at once (1/m⁴), as `grad_factor` without a branch.
    #[inline(always)]
    pub fn grad_factor4(&self, r: F4) -> F4 {
        let a = (F4::splat(1.0) - r * 0.5 * self.inv_h).max0();
        a * a * a * self.c_grad
    }

    /// ∇_i W_ij = ∂W(|r_i − r_j|)/∂r_i for r_ji = r_j − r_i (1/m³). It points from i to j.
    #[inline(always)]
    pub fn grad(&self, r_ji: V2) -> V2 {
        r_ji * self.grad_factor(r_ji.norm())
    }

    /// dW/dr (1/m³), ≤ 0.
    ///
    /// Test oracle: the reference the fast form is tested against; not called by the solver.
    #[doc(hidden)]
    pub fn dw_dr(&self, r: f64) -> f64 {
        -self.grad_factor(r) * r
    }
}
