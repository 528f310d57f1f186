//! NACA 4-digit symmetric section (model.md; Abbott & von Doenhoff 1959, eq. 6.2):
//! y_t(x) = 5 τ c [0.2969 √(x/c) − 0.1260 (x/c) − 0.3516 (x/c)² + 0.2843 (x/c)³ + a4 (x/c)⁴],
//! a4 = −0.1015 (open trailing edge) or −0.1036 (closed), τ = 0.12 for NACA0012.

use serde::{Deserialize, Serialize};

/// Trailing-edge variant, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrailingEdge {
    /// a4 = −0.1015: a finite thickness 0.00252 c at x = c.
    Open,
    /// a4 = −0.1036: zero thickness at x = c.
    Closed,
}

/// A symmetric NACA section.
#[derive(Clone, Copy, Debug)]
pub struct Naca {
    /// Chord c (m).
    pub chord: f64,
    /// Thickness ratio τ (–), 0.12 for NACA0012.
    pub thickness: f64,
    pub edge: TrailingEdge,
}

impl Naca {
    pub fn naca0012(chord: f64, edge: TrailingEdge) -> Self {
        Naca {
            chord,
            thickness: 0.12,
            edge,
        }
    }

    /// Half-thickness y_t (m) at x (m) from the leading edge, 0 outside [0, c].
    pub fn half_thickness(&self, x: f64) -> f64 {
        let c = self.chord;
        if !(0.0..=c).contains(&x) {
            return 0.0;
        }
        let s = x / c;
        let a4 = match self.edge {
            TrailingEdge::Open => -0.1015,
            TrailingEdge::Closed => -0.1036,
        };
        (5.0 * self.thickness
            * c
            * (0.2969 * s.sqrt() - 0.1260 * s - 0.3516 * s * s + 0.2843 * s * s * s + a4 * s * s * s * s))
            .max(0.0)
    }

    /// x (m) of the thickest section (0.2998 c for NACA0012), on a grid of c/2000.
    pub fn thickest(&self) -> f64 {
        let m = 2000;
        let xs = |k: usize| self.chord * k as f64 / m as f64;
        (0..=m)
            .map(xs)
            .max_by(|&a, &b| self.half_thickness(a).total_cmp(&self.half_thickness(b)))
            .unwrap_or(0.0)
    }

    /// Whether the body-frame point (x, y) lies inside the section.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        (0.0..=self.chord).contains(&x) && y.abs() < self.half_thickness(x)
    }

    /// (area (m²), centroid x from the leading edge (m)) by composite Simpson in √x (the nose
    /// has a √x singularity in slope): x = c u², u ∈ [0, 1].
    pub fn area_and_centroid(&self) -> (f64, f64) {
        let n = 20_000;
        let c = self.chord;
        let f = |u: f64, m: i32| {
            let x = c * u * u;
            2.0 * self.half_thickness(x) * x.powi(m) * 2.0 * c * u
        };
        let simpson = |m: i32| {
            let h = 1.0 / n as f64;
            let mut s = f(0.0, m) + f(1.0, m);
            for k in 1..n {
                s += f(k as f64 * h, m) * if k % 2 == 1 { 4.0 } else { 2.0 };
            }
            s * h / 3.0
        };
        let a = simpson(0);
        (a, simpson(1) / a)
    }
}

impl Naca {
    /// Material points (s, n) filling the section on a lattice of spacing `dx`: columns at
    /// s = (i + ½)Δx, each holding k = round(2 y_t(s)/Δx) points spaced Δx and centred on the
    /// chord, so each column carries its true area to within ½Δx² (a fixed lattice in n, which
    /// keeps only the points with |n| < y_t, is biased at the thin nose and tail: +0.7 % area at
    /// L/Δx = 100).
    pub fn fill(&self, dx: f64) -> Vec<(f64, f64)> {
        super::fill_columns(self.chord, dx, |s| self.half_thickness(s))
    }
}
