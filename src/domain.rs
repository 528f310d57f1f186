//! The computational domain: a box, periodic or not along each axis.
//!
//! Periodic wrap is x − L (model.md, Taylor–Green section: the study plan's "π − x" is a
//! reflection, not a wrap); distances use the minimum image.

use crate::V2;

/// Axis-aligned box with optional periodicity per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Domain {
    /// Lower corner (m).
    pub min: V2,
    /// Upper corner (m).
    pub max: V2,
    /// Periodic along x, y.
    pub periodic: [bool; 2],
}

impl Domain {
    pub fn size(&self) -> V2 {
        self.max - self.min
    }

    /// Minimum-image form of a separation vector `d` = r_j − r_i (see `MinImage`).
    #[inline(always)]
    pub fn min_image(&self, d: V2) -> V2 {
        self.images().apply(d)
    }

    /// The minimum-image map of this domain, for pair loops (hoists the divisions).
    #[inline(always)]
    pub fn images(&self) -> MinImage {
        let mut m = MinImage {
            l: [0.0; 2],
            inv_l: [0.0; 2],
        };
        for k in 0..2 {
            if self.periodic[k] {
                m.l[k] = self.max[k] - self.min[k];
                m.inv_l[k] = 1.0 / m.l[k];
            }
        }
        m
    }

    /// Bring a position back into [min, max) along periodic axes.
    #[inline(always)]
    pub fn wrap(&self, mut p: V2) -> V2 {
        for k in 0..2 {
            if self.periodic[k] {
                let (lo, hi) = (self.min[k], self.max[k]);
                let l = hi - lo;
                if p[k] < lo {
                    p[k] += l;
                    if p[k] >= hi {
                        p[k] = lo; // guards p = lo − ε rounding to hi
                    }
                } else if p[k] >= hi {
                    p[k] -= l;
                    if p[k] < lo {
                        p[k] = lo;
                    }
                }
            }
        }
        p
    }
}

/// d ↦ d − L·round(d/L) per periodic axis, without branches: rounding by adding and removing
/// 1.5·2⁵² (exact for |d/L| < 2⁵¹); on open axes L = 1/L = 0 and d is returned unchanged. Only a
/// separation of about ±L/2 may come out as either image.
#[derive(Clone, Copy, Debug)]
pub struct MinImage {
    l: [f64; 2],
    inv_l: [f64; 2],
}

impl MinImage {
    #[inline(always)]
    pub fn apply(&self, d: V2) -> V2 {
        const ROUND: f64 = 6_755_399_441_055_744.0;
        let nx = (d.x * self.inv_l[0] + ROUND) - ROUND;
        let ny = (d.y * self.inv_l[1] + ROUND) - ROUND;
        V2::new(d.x - nx * self.l[0], d.y - ny * self.l[1])
    }
}
