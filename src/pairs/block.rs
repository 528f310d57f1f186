//! Blocked pair loops: the neighbours of one particle that lie inside the kernel support are
//! first gathered into short contiguous columns (separation, |r|², and the neighbour fields a
//! sum needs), then the sum's arithmetic runs over the columns `LANES` pairs at a time, each lane
//! with its own partial sum, so the compiler can keep it on SIMD registers. The partial sums are
//! added in a fixed order at the end: the result is deterministic and independent of the number
//! of threads, but rounds differently from a one-pair-at-a-time loop.
//!
//! Padding entries (up to the next multiple of `LANES`) sit at twice the kernel support with all
//! fields zero, so every kernel factor — and every term — of a padding entry is exactly zero.

use super::neighbours::{Nbrs, NeighbourList};
use super::PairCtx;
use crate::math::{F4, LANES};
use crate::V2;

/// Pairs gathered before the arithmetic runs (a multiple of `LANES`).
pub const CAP: usize = 64;

/// One gathered block: `S` scalar and `V` vector neighbour fields.
pub struct Block<const S: usize, const V: usize> {
    /// Entries in use, a multiple of `LANES` (padding included).
    pub n: usize,
    /// r_ji = r_j − r_i (m).
    pub dx: [f64; CAP],
    pub dy: [f64; CAP],
    /// |r_ji|² (m²).
    pub r2: [f64; CAP],
    /// 1 for a fluid neighbour, 0 for a ghost or padding (filled with `Ghosts::InBlock` only).
    pub fluid: [f64; CAP],
    pub s: [[f64; CAP]; S],
    pub vx: [[f64; CAP]; V],
    pub vy: [[f64; CAP]; V],
}

impl<const S: usize, const V: usize> Block<S, V> {
    pub fn new() -> Box<Self> {
        Box::new(Block {
            n: 0,
            dx: [0.0; CAP],
            dy: [0.0; CAP],
            r2: [0.0; CAP],
            fluid: [0.0; CAP],
            s: [[0.0; CAP]; S],
            vx: [[0.0; CAP]; V],
            vy: [[0.0; CAP]; V],
        })
    }

    /// Fill entries n.. up to the next multiple of `LANES` with padding at distance `far`.
    #[inline(always)]
    fn pad(&mut self, far: f64) {
        let end = self.n.div_ceil(LANES) * LANES;
        for k in self.n..end {
            self.dx[k] = far;
            self.dy[k] = 0.0;
            self.r2[k] = far * far;
            self.fluid[k] = 0.0;
            for c in 0..S {
                self.s[c][k] = 0.0;
            }
            for c in 0..V {
                self.vx[c][k] = 0.0;
                self.vy[c][k] = 0.0;
            }
        }
        self.n = end;
    }
}

/// `LANES` consecutive entries of a column, from entry `k` (a multiple of `LANES`).
#[inline(always)]
pub fn lanes(col: &[f64; CAP], k: usize) -> &[f64; LANES] {
    col[k..k + LANES].try_into().unwrap()
}

/// Where ghost neighbours go.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Ghosts {
    /// Into the block with `fluid` = 0, like the fluid.
    InBlock,
    /// To the scalar callback, one pair at a time, with (j, r_ji, |r_ji|, F).
    Apart,
    /// Nowhere: the sum is over fluid neighbours only.
    Skip,
}

/// Gather the neighbours of i in `run` (at most `CAP` entries of its list; see `runs`) that lie
/// inside the support — the same pairs as `PairCtx::pairs`: self, coincident and cut pairs left
/// out — into `blk`, padded to a multiple of `LANES`. Ghost neighbours (index ≥ `nf`) go as
/// `ghosts` says. `scal` and `vecs` are the neighbour fields gathered into `blk.s` and
/// `blk.vx`/`blk.vy`; the first `weighted` scalar columns (the neighbour's volume, or mass: what
/// every term of the sum is proportional to) are multiplied by the pair's thin-body weight
/// (`Cut::weight`, 1 but near a thin body's tail), and so is the kernel factor `on_ghost` gets.
/// The caller runs its arithmetic on `blk` after each run (a plain call, not
/// a callback, so it is inlined with the SIMD features of `run`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn fill<const S: usize, const V: usize>(
    ctx: &PairCtx,
    i: usize,
    run: Nbrs,
    nf: usize,
    ghosts: Ghosts,
    scal: [&[f64]; S],
    weighted: usize,
    vecs: [&[V2]; V],
    blk: &mut Block<S, V>,
    on_ghost: impl FnMut(usize, V2, f64, f64),
) {
    let n = ctx.x.len();
    // Every index of `run` is below its particle count (`Nbrs` is made only by the neighbour
    // lists); with every column that long, the reads below need no bounds checks.
    assert!(run.particles() == n && run.list().len() <= CAP);
    assert!(
        scal.iter().all(|c| c.len() == n) && vecs.iter().all(|c| c.len() == n),
        "gathered columns must have one entry per particle"
    );
    // One loop per combination of the per-particle switches, so none is tested per pair. A pair
    // can be cut only where both particles lie in one body's box (`Cut::mask`, `Cut::weight`),
    // so the many particles outside every box take the loop without the cut test.
    let cut = ctx.cut.as_ref().is_some_and(|c| c.mask[i] != 0);
    match (run.wrap, cut) {
        (false, false) => {
            fill_run::<S, V, false, false>(ctx, i, run.list(), nf, ghosts, scal, weighted, vecs, blk, on_ghost)
        }
        (true, false) => {
            fill_run::<S, V, true, false>(ctx, i, run.list(), nf, ghosts, scal, weighted, vecs, blk, on_ghost)
        }
        (false, true) => {
            fill_run::<S, V, false, true>(ctx, i, run.list(), nf, ghosts, scal, weighted, vecs, blk, on_ghost)
        }
        (true, true) => {
            fill_run::<S, V, true, true>(ctx, i, run.list(), nf, ghosts, scal, weighted, vecs, blk, on_ghost)
        }
    }
    blk.pad(2.0 * ctx.kernel.support());
}

/// `out[i]` = `pass`'s result for particle i over its neighbours in `list`, in parallel chunks
/// with one scratch value per chunk; the result does not depend on the number of threads.
pub fn par_fill_pass<P: PairPass>(list: &NeighbourList, out: &mut [P::Out], pass: &P) {
    list.par_for_each(out, || pass.scratch(), |w, i, nb| run(pass, w, i, nb));
}

/// The loop of `fill` for one combination of periodic images (`WRAP`) and a thin-body cut
/// (`CUT`). Callers guarantee every index of `run` is below the length of `ctx.x` and of every
/// column.
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)] // c indexes two arrays
#[inline(always)]
fn fill_run<const S: usize, const V: usize, const WRAP: bool, const CUT: bool>(
    ctx: &PairCtx,
    i: usize,
    run: &[u32],
    nf: usize,
    ghosts: Ghosts,
    scal: [&[f64]; S],
    weighted: usize,
    vecs: [&[V2]; V],
    blk: &mut Block<S, V>,
    mut on_ghost: impl FnMut(usize, V2, f64, f64),
) {
    let x = ctx.x;
    let xi = x[i];
    let s2 = ctx.kernel.support2;
    let img = ctx.domain.images();
    blk.n = 0;
    for &j in run {
        let j = j as usize;
        // SAFETY: j < x.len() (the caller's guarantee, from `Nbrs`).
        let xj = unsafe { *x.get_unchecked(j) };
        let d = if WRAP { img.apply(xj - xi) } else { xj - xi };
        let r2 = d.norm_squared();
        let mut keep = r2 < s2 && r2 != 0.0;
        let mut w = 1.0;
        if CUT && keep {
            if let Some(c) = &ctx.cut {
                w = c.weight(i, j, xi, xi + d);
                keep = w > 0.0;
            }
        }
        let is_fluid = j < nf;
        if !is_fluid {
            match ghosts {
                Ghosts::Skip => continue,
                Ghosts::Apart => {
                    if keep {
                        let r = r2.sqrt();
                        on_ghost(j, d, r, ctx.kernel.grad_factor(r) * w);
                    }
                    continue;
                }
                Ghosts::InBlock => {}
            }
        }
        // Written whether kept or not (no unpredictable branch); only kept entries advance.
        let k = blk.n;
        blk.dx[k] = d.x;
        blk.dy[k] = d.y;
        blk.r2[k] = r2;
        if ghosts == Ghosts::InBlock {
            blk.fluid[k] = if is_fluid { 1.0 } else { 0.0 };
        }
        for c in 0..S {
            // SAFETY: as above; every column has x.len() entries.
            let v = unsafe { *scal[c].get_unchecked(j) };
            blk.s[c][k] = if CUT && c < weighted { v * w } else { v };
        }
        for c in 0..V {
            // SAFETY: as above.
            let v = unsafe { *vecs[c].get_unchecked(j) };
            blk.vx[c][k] = v.x;
            blk.vy[c][k] = v.y;
        }
        blk.n += keep as usize;
    }
}

/// The runs of at most `CAP` entries of a neighbour list, for `fill`.
#[inline(always)]
pub fn runs(nb: Nbrs) -> impl Iterator<Item = Nbrs> {
    nb.runs(CAP)
}

/// A pair loop over every particle: `particle` computes one particle's result from its
/// neighbours, with scratch `W`. Implementations mark `particle` `#[inline(always)]`, so `run`
/// can compile it for AVX2 (4 lanes per instruction instead of SSE2's 2) on CPUs that have it.
pub trait PairPass: Sync {
    type Scratch;
    type Out: Send;
    fn scratch(&self) -> Self::Scratch;
    fn particle(&self, w: &mut Self::Scratch, i: usize, nb: Nbrs) -> Self::Out;
}

/// Run every pass with the portable (SSE2) build even on an AVX2 CPU: for the test that the two
/// builds give the same bits.
pub(crate) static PORTABLE_ONLY: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// One particle of `pass`, built for AVX2 where the CPU has it. The arithmetic is the same IEEE
/// operations either way (no fused multiply-add is formed), so the results are bitwise equal.
#[inline(always)]
pub fn run<P: PairPass>(pass: &P, w: &mut P::Scratch, i: usize, nb: Nbrs) -> P::Out {
    #[cfg(target_arch = "x86_64")]
    {
        if !PORTABLE_ONLY.load(std::sync::atomic::Ordering::Relaxed) && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { particle_avx2(pass, w, i, nb) };
        }
    }
    pass.particle(w, i, nb)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn particle_avx2<P: PairPass>(pass: &P, w: &mut P::Scratch, i: usize, nb: Nbrs) -> P::Out {
    pass.particle(w, i, nb)
}

impl F4 {
    /// Entries k..k + LANES of a block column.
    #[inline(always)]
    pub fn at(col: &[f64; CAP], k: usize) -> Self {
        F4(*lanes(col, k))
    }
}
