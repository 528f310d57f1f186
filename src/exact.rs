//! Exact solutions the solver is validated against.

use crate::V2;
use std::f64::consts::PI;

/// The Taylor–Green vortex in PySPH's form (model.md, section 8): on [0, L]², periodic,
/// u = −U e^{bt} cos 2πx sin 2πy, v = U e^{bt} sin 2πx cos 2πy,
/// p = −(ρ0 U²/4) e^{2bt} (cos 4πx + cos 4πy), b = −8π²ν/(U L)·(U/L) = −8π²ν/L² (x, y in units of L).
#[derive(Clone, Copy, Debug)]
pub struct TaylorGreen {
    /// Amplitude U (m/s).
    pub u0: f64,
    /// Period L (m).
    pub length: f64,
    /// Lower corner of the period (m).
    pub origin: V2,
    /// ν (m²/s).
    pub nu: f64,
    /// ρ0 (kg/m³).
    pub rho0: f64,
}

impl TaylorGreen {
    /// Decay rate b (1/s): −8π²/Re in units U = L = 1.
    pub fn b(&self) -> f64 {
        -8.0 * PI * PI * self.nu / (self.length * self.length)
    }

    pub fn velocity(&self, x: V2, t: f64) -> V2 {
        let s = (x - self.origin) / self.length;
        let e = self.u0 * (self.b() * t).exp();
        let (a, b) = (2.0 * PI * s.x, 2.0 * PI * s.y);
        V2::new(-e * a.cos() * b.sin(), e * a.sin() * b.cos())
    }

    pub fn pressure(&self, x: V2, t: f64) -> f64 {
        let s = (x - self.origin) / self.length;
        -0.25
            * self.rho0
            * self.u0
            * self.u0
            * (2.0 * self.b() * t).exp()
            * ((4.0 * PI * s.x).cos() + (4.0 * PI * s.y).cos())
    }

    /// Exact max |u| (m/s).
    pub fn max_speed(&self, t: f64) -> f64 {
        self.u0 * (self.b() * t).exp()
    }

    /// Exact KE(t)/KE(0).
    pub fn ke_ratio(&self, t: f64) -> f64 {
        (2.0 * self.b() * t).exp()
    }
}
