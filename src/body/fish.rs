//! The fish's prescribed undulation (model.md eqs. 24–26; Yan et al. 2008, CPL 25:597):
//! h(x, t) = h_max a1(x) a2(t) sin[2π(x/λ − t/T)],
//! a1 = 0 for x ≤ 0.2L, ((x/L − 0.2)/0.8)² above; a2 = t/t0 − sin(2πt/t0)/(2π) for t ≤ t0, then 1.
//!
//! A body point with material coordinates (s, n) — s along the chord from the head, n across —
//! sits at r = P(s, t) + n N(s, t) in the body frame, P = (s, h(s, t)) the deformed midline and
//! N = (−h_s, 1)/√(1 + h_s²) its unit normal, so the body keeps its thickness. Velocities and
//! accelerations are the analytic time derivatives of r (never finite differences).

use crate::V2;
use std::f64::consts::PI;

/// The travelling-wave kinematics.
#[derive(Clone, Copy, Debug)]
pub struct Undulation {
    /// Body length L (m), 0.37.
    pub length: f64,
    /// Period T (s), 0.278.
    pub period: f64,
    /// Wavelength λ (m), 1.04 L.
    pub wavelength: f64,
    /// Tail half-amplitude h_max (m), 0.083 L.
    pub h_max: f64,
    /// Ramp time t0 (s), T.
    pub t0: f64,
}

impl Undulation {
    /// The paper's values for a body of length L (model.md).
    pub fn sun2018(length: f64) -> Self {
        Undulation {
            length,
            period: 0.278,
            wavelength: 1.04 * length,
            h_max: 0.083 * length,
            t0: 0.278,
        }
    }

    /// a1(x) and da1/dx.
    pub fn a1(&self, x: f64) -> (f64, f64) {
        let l = self.length;
        let s = x / l;
        if s <= 0.2 {
            (0.0, 0.0)
        } else {
            let q = (s - 0.2) / 0.8;
            (q * q, 2.0 * q / (0.8 * l))
        }
    }

    /// a2(t) and its first two time derivatives (C¹ at t0).
    pub fn a2(&self, t: f64) -> (f64, f64, f64) {
        let t0 = self.t0;
        if t <= 0.0 {
            (0.0, 0.0, 0.0)
        } else if t <= t0 {
            let w = 2.0 * PI / t0;
            (
                t / t0 - (w * t).sin() / (2.0 * PI),
                (1.0 - (w * t).cos()) / t0,
                w * (w * t).sin() / t0,
            )
        } else {
            (1.0, 0.0, 0.0)
        }
    }

    /// h(x, t) alone (m).
    #[inline]
    pub fn h(&self, x: f64, t: f64) -> f64 {
        let a1 = self.a1(x).0;
        if a1 == 0.0 {
            return 0.0;
        }
        let a2 = self.a2(t).0;
        self.h_max * a1 * a2 * (2.0 * PI * (x / self.wavelength - t / self.period)).sin()
    }

    /// h and its derivatives at (x, t): [h, h_t, h_tt, h_x, h_xt, h_xtt] (m, m/s, m/s², –, 1/s, 1/s²).
    pub fn deflection(&self, x: f64, t: f64) -> [f64; 6] {
        let (a1, a1x) = self.a1(x);
        let (a2, a2t, a2tt) = self.a2(t);
        let k = 2.0 * PI / self.wavelength;
        let w = 2.0 * PI / self.period;
        let ph = k * x - w * t;
        let (s, c) = ph.sin_cos();
        let hm = self.h_max;
        // g = a2 sin(ph): g_t = a2t s − a2 w c, g_tt = a2tt s − 2 a2t w c − a2 w² s.
        let g = a2 * s;
        let gt = a2t * s - a2 * w * c;
        let gtt = a2tt * s - 2.0 * a2t * w * c - a2 * w * w * s;
        // ∂/∂x of (a1 g): a1x g + a1 a2 k c, and its time derivatives.
        let gx = a2 * k * c;
        let gxt = a2t * k * c + a2 * k * w * s;
        let gxtt = a2tt * k * c + 2.0 * a2t * k * w * s - a2 * k * w * w * c;
        [
            hm * a1 * g,
            hm * a1 * gt,
            hm * a1 * gtt,
            hm * (a1x * g + a1 * gx),
            hm * (a1x * gt + a1 * gxt),
            hm * (a1x * gtt + a1 * gxtt),
        ]
    }

    /// Body-frame position, velocity and acceleration of material point (s, n) at time t.
    pub fn point(&self, s: f64, n: f64, t: f64) -> (V2, V2, V2) {
        let [h, ht, htt, hx, hxt, hxtt] = self.deflection(s, t);
        // N = (−h_x, 1)/q, q = √(1 + h_x²). With m = (−h_x, 1): N = m/q,
        // N_t = m_t/q − m q_t/q², N_tt = m_tt/q − 2 m_t q_t/q² − m q_tt/q² + 2 m q_t²/q³,
        // q_t = h_x h_xt/q, q_tt = (h_xt² + h_x h_xtt)/q − h_x² h_xt²/q³.
        let q = (1.0 + hx * hx).sqrt();
        let m = V2::new(-hx, 1.0);
        let mt = V2::new(-hxt, 0.0);
        let mtt = V2::new(-hxtt, 0.0);
        let qt = hx * hxt / q;
        let qtt = (hxt * hxt + hx * hxtt) / q - hx * hx * hxt * hxt / (q * q * q);
        let nrm = m / q;
        let nrm_t = mt / q - m * (qt / (q * q));
        let nrm_tt = mtt / q - mt * (2.0 * qt / (q * q)) - m * (qtt / (q * q)) + m * (2.0 * qt * qt / (q * q * q));
        let r = V2::new(s, h) + nrm * n;
        let v = V2::new(0.0, ht) + nrm_t * n;
        let a = V2::new(0.0, htt) + nrm_tt * n;
        (r, v, a)
    }
}
