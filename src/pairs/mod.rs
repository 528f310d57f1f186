//! Who sees whom: the neighbour lists (`neighbours`), the pair context every pair sum runs on
//! (`PairCtx`: positions, the periodic box, the kernel and the thin-body cut), and the blocked
//! SIMD gather the fused passes use (`block`).

pub mod block;
pub mod neighbours;

use crate::domain::Domain;
use crate::kernel::WendlandC2;
use crate::V2;

/// What a pair loop needs to know about the particles.
#[derive(Clone, Copy)]
pub struct PairCtx<'a> {
    pub x: &'a [V2],
    pub domain: &'a Domain,
    pub kernel: &'a WendlandC2,
    /// Pairs cut by a thin body (model.md, "Bodies thinner than the kernel"); None without bodies.
    pub cut: Option<crate::body::Cut<'a>>,
}

impl PairCtx<'_> {
    /// Visit every neighbour j of i inside the kernel support with (j, r_ji, |r_ji|, F) where
    /// ∇_iW_ij = F r_ji. Self and coincident pairs are skipped.
    #[inline(always)]
    pub fn pairs(&self, i: usize, nbrs: &[u32], mut f: impl FnMut(usize, V2, f64, f64)) {
        self.weighted_pairs(i, nbrs, |j, d, r, fw, _| f(j, d, r, fw));
    }

    /// As `pairs`, with the pair's thin-body weight w in [0, 1] (`Cut::weight`) as a fifth
    /// argument; the fourth is then w F, so a gradient sum needs no change, and a sum of kernel
    /// values multiplies W by w.
    #[inline(always)]
    pub fn weighted_pairs(&self, i: usize, nbrs: &[u32], mut f: impl FnMut(usize, V2, f64, f64, f64)) {
        let xi = self.x[i];
        let s2 = self.kernel.support2;
        let img = self.domain.images();
        // Only a particle in a body's box (`Cut::mask`) has pairs the body can cut (`Cut::weight`).
        let cut = self.cut.as_ref().filter(|c| c.mask[i] != 0);
        for &j in nbrs {
            let j = j as usize;
            let d = img.apply(self.x[j] - xi);
            let r2 = d.norm_squared();
            if r2 >= s2 || r2 == 0.0 {
                continue;
            }
            let mut w = 1.0;
            if let Some(c) = cut {
                w = c.weight(i, j, xi, xi + d);
                if w == 0.0 {
                    continue;
                }
            }
            let r = r2.sqrt();
            f(j, d, r, self.kernel.grad_factor(r) * w, w);
        }
    }
}
