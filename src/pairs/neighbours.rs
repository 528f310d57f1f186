//! Cell-list neighbour search with periodic images and a Verlet skin.
//!
//! Particles are binned into square cells no smaller than half the search radius (2h + skin);
//! each particle's candidates are the 5×5 block of cells around it (wrapped on periodic axes,
//! minimum-image separations only for particles near a periodic side), read as contiguous runs
//! of positions. Lists are kept while no particle has moved more than half the skin since they
//! were built. With the default skin of 0.02h that is about one build per integrator stage: the
//! lists then hold almost only pairs inside the support, which the blocked pair loops
//! (`pairs::block`) gain more from than they lose to the builds (docs/performance.md).
//!
//! Lists are built in fixed chunks of particles and each list is ordered by cell, then by
//! particle index, so every per-particle sum runs in the same order on any number of threads.

use crate::domain::Domain;
use crate::V2;
use rayon::prelude::*;

/// Particles per parallel work item.
pub const CHUNK: usize = 256;

/// Most particles in one parallel task (4 work items). Rayon cuts a range into a few pieces
/// per thread and splits a piece again only when another thread steals it, so a costly
/// stretch of the Morton order (the particles by a body, with its ghosts and the cut test)
/// would stay with one thread while the other idles; tasks this short let it take a share.
pub const TASK: usize = 4 * CHUNK;

/// A uniform grid of cells holding particle indices (counting sort).
#[derive(Clone, Debug)]
pub struct Grid {
    origin: V2,
    inv_cell: [f64; 2],
    n: [usize; 2],
    periodic: [bool; 2],
    start: Vec<u32>,
    items: Vec<u32>,
    /// Positions in `items` order (m), so a run of cells reads contiguous memory.
    xs: Vec<V2>,
    /// Cells scanned on each side of a particle's cell.
    reach: usize,
}

impl Grid {
    /// The cells (side ≥ `radius`) covering `domain` (periodic axes) or the particles' bounding
    /// box (open axes), with nothing binned: enough for `cell_index` and `morton_index`.
    pub fn layout(x: &[V2], domain: &Domain, radius: f64) -> Self {
        Self::cells(x, domain, radius, 1)
    }

    /// Bin `x` into cells of side ≥ `radius`/`reach`; a particle's neighbours within `radius`
    /// lie in the (2 reach + 1)² cells around it (reach 2: 6.25 r² of candidates instead of 9 r²
    /// for reach 1).
    pub fn with_reach(x: &[V2], domain: &Domain, radius: f64, reach: usize) -> Self {
        let mut g = Self::cells(x, domain, radius, reach);
        g.bin(x);
        g
    }

    fn cells(x: &[V2], domain: &Domain, radius: f64, reach: usize) -> Self {
        let radius = radius / reach as f64;
        let mut origin = V2::zeros();
        let mut inv_cell = [0.0; 2];
        let mut n = [1usize; 2];
        for k in 0..2 {
            if domain.periodic[k] {
                let l = domain.max[k] - domain.min[k];
                let nk = ((l / radius).floor() as usize).max(1);
                origin[k] = domain.min[k];
                n[k] = nk;
                inv_cell[k] = nk as f64 / l;
            } else {
                let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                for p in x {
                    lo = lo.min(p[k]);
                    hi = hi.max(p[k]);
                }
                if !lo.is_finite() {
                    lo = 0.0;
                    hi = 0.0;
                }
                origin[k] = lo;
                n[k] = (((hi - lo) / radius).floor() as usize + 1).min(1 << 20);
                inv_cell[k] = 1.0 / radius;
            }
        }
        Grid {
            origin,
            inv_cell,
            n,
            periodic: domain.periodic,
            start: vec![],
            items: vec![],
            xs: vec![],
            reach,
        }
    }

    /// Counting sort of `x` into the cells.
    fn bin(&mut self, x: &[V2]) {
        let ncell = self.n[0] * self.n[1];
        let mut count = vec![0u32; ncell + 1];
        let cells: Vec<u32> = x.iter().map(|p| self.cell_index(*p) as u32).collect();
        for &c in &cells {
            count[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            count[c + 1] += count[c];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; x.len()];
        for (i, &c) in cells.iter().enumerate() {
            items[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        self.xs = items.iter().map(|&i| x[i as usize]).collect();
        self.start = count;
        self.items = items;
    }

    /// Whether a particle in cell c may have neighbours across a periodic side (its block of
    /// cells wraps).
    #[inline]
    fn wraps(&self, c: [usize; 2]) -> bool {
        (0..2).any(|k| self.periodic[k] && (c[k] < self.reach || c[k] + self.reach >= self.n[k]))
    }

    /// Call `f(indices, positions)` for runs of particles covering the (2 reach + 1)² cells around
    /// cell c: one run per row of the block where its cells are consecutive (no wrap), else one
    /// per cell.
    #[inline]
    fn for_each_run(&self, c: [usize; 2], mut f: impl FnMut(&[u32], &[V2])) {
        let (mut ax, mut ay) = ([0usize; 5], [0usize; 5]);
        let nx = self.adjacent(0, c[0], &mut ax);
        let ny = self.adjacent(1, c[1], &mut ay);
        let consecutive = ax[..nx].windows(2).all(|w| w[1] == w[0] + 1);
        for &cy in &ay[..ny] {
            let row = cy * self.n[0];
            if consecutive {
                let (s, e) = (
                    self.start[row + ax[0]] as usize,
                    self.start[row + ax[nx - 1] + 1] as usize,
                );
                f(&self.items[s..e], &self.xs[s..e]);
            } else {
                for &cx in &ax[..nx] {
                    let (s, e) = (self.start[row + cx] as usize, self.start[row + cx + 1] as usize);
                    f(&self.items[s..e], &self.xs[s..e]);
                }
            }
        }
    }

    #[inline]
    fn cell_coords(&self, p: V2) -> [usize; 2] {
        let mut c = [0usize; 2];
        for k in 0..2 {
            let f = ((p[k] - self.origin[k]) * self.inv_cell[k]).floor();
            c[k] = if f <= 0.0 { 0 } else { (f as usize).min(self.n[k] - 1) };
        }
        c
    }

    /// `f(j, x_j − p)` for every binned particle j within `radius` of the point `p` (minimum
    /// image along periodic axes); `radius` at most the grid's search radius. A gather at points
    /// that are not particles of the grid (refinement's interpolation between levels).
    pub fn for_each_within(&self, p: V2, radius: f64, domain: &Domain, mut f: impl FnMut(usize, V2)) {
        let img = domain.images();
        let r2 = radius * radius;
        self.for_each_run(self.cell_coords(p), |items, xs| {
            for (&j, &xj) in items.iter().zip(xs) {
                let d = img.apply(xj - p);
                if d.norm_squared() < r2 {
                    f(j as usize, d);
                }
            }
        });
    }

    /// Linear cell index (row-major in y, then x).
    #[inline]
    pub fn cell_index(&self, p: V2) -> usize {
        let c = self.cell_coords(p);
        c[1] * self.n[0] + c[0]
    }

    /// Z-order (Morton) index of the cell holding p: cells close in the plane get close
    /// indices, so particles sorted by it keep a neighbourhood close in memory.
    #[inline]
    pub fn morton_index(&self, p: V2) -> u64 {
        fn spread(v: u64) -> u64 {
            let mut v = v & 0xffff_ffff;
            v = (v | (v << 16)) & 0x0000_ffff_0000_ffff;
            v = (v | (v << 8)) & 0x00ff_00ff_00ff_00ff;
            v = (v | (v << 4)) & 0x0f0f_0f0f_0f0f_0f0f;
            v = (v | (v << 2)) & 0x3333_3333_3333_3333;
            (v | (v << 1)) & 0x5555_5555_5555_5555
        }
        let c = self.cell_coords(p);
        spread(c[0] as u64) | (spread(c[1] as u64) << 1)
    }

    /// The distinct cells along axis k within `reach` of (and including) cell c, in increasing
    /// offset.
    fn adjacent(&self, k: usize, c: usize, out: &mut [usize; 5]) -> usize {
        let n = self.n[k];
        let r = self.reach as i64;
        let mut m = 0;
        for off in -r..=r {
            let mut cc = c as i64 + off;
            if self.periodic[k] {
                cc = cc.rem_euclid(n as i64);
            } else if cc < 0 || cc >= n as i64 {
                continue;
            }
            let cc = cc as usize;
            if !out[..m].contains(&cc) {
                out[m] = cc;
                m += 1;
            }
        }
        m
    }
}

/// Neighbour lists of one chunk of particles, compressed row storage.
#[derive(Clone, Debug, Default)]
struct Chunk {
    offsets: Vec<u32>,
    nbrs: Vec<u32>,
}

/// The neighbour list of one particle (or a run of it), whether it may hold periodic images,
/// and the particle count of the lists. Made only by `NeighbourList`, so every index in `list`
/// is below `n` — the pair loops rely on it to read neighbour fields without bounds checks.
#[derive(Clone, Copy)]
pub struct Nbrs<'a> {
    list: &'a [u32],
    /// The list may hold a neighbour across a periodic side (separations need the minimum image).
    pub wrap: bool,
    n: usize,
}

impl<'a> Nbrs<'a> {
    /// Neighbour indices.
    #[inline(always)]
    pub fn list(&self) -> &'a [u32] {
        self.list
    }

    /// Particle count of the lists: every index is below it.
    #[inline(always)]
    pub fn particles(&self) -> usize {
        self.n
    }

    /// The list in runs of at most `len` entries.
    #[inline(always)]
    pub fn runs(self, len: usize) -> impl Iterator<Item = Nbrs<'a>> {
        self.list.chunks(len).map(move |list| Nbrs {
            list,
            wrap: self.wrap,
            n: self.n,
        })
    }
}

/// Verlet neighbour lists for all particles.
#[derive(Clone, Debug, Default)]
pub struct NeighbourList {
    chunks: Vec<Chunk>,
    x_build: Vec<V2>,
    /// Search radius 2h + skin (m).
    radius: f64,
    skin: f64,
    /// How many times the lists were built.
    pub builds: u64,
    /// Per particle: whether its list may hold a neighbour across a periodic side, so that
    /// separations need the minimum image (else the plain difference is exact).
    wraps: Vec<bool>,
}

impl NeighbourList {
    /// `out[i]` = `f(scratch, i, neighbours of i)` for every particle, in parallel chunks with
    /// one scratch value per chunk (`block::par_fill_pass` runs the gather blocks on it); the
    /// result does not depend on the number of threads.
    pub fn par_for_each<S, O: Send>(
        &self,
        out: &mut [O],
        scratch: impl Fn() -> S + Sync,
        f: impl Fn(&mut S, usize, Nbrs) -> O + Sync,
    ) {
        out.par_chunks_mut(CHUNK)
            .enumerate()
            .with_max_len(TASK / CHUNK)
            .for_each(|(c, o)| {
                let ch = &self.chunks[c];
                let mut w = scratch();
                for (k, slot) in o.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    let list = &ch.nbrs[ch.offsets[k] as usize..ch.offsets[k + 1] as usize];
                    *slot = f(
                        &mut w,
                        i,
                        Nbrs {
                            list,
                            wrap: self.wraps[i],
                            n: self.x_build.len(),
                        },
                    );
                }
            });
    }

    /// Build lists for all of `x`. `accept(i, j)` says whether j may appear in i's list.
    pub fn build(
        x: &[V2],
        domain: &Domain,
        support: f64,
        skin: f64,
        accept: &(impl Fn(usize, usize) -> bool + Sync),
    ) -> Self {
        let mut nl = NeighbourList::default();
        nl.rebuild(x, domain, support, skin, accept);
        nl
    }

    /// Build the lists again in place, reusing their memory (the same lists `build` gives;
    /// `builds` counts up).
    #[allow(clippy::needless_range_loop)] // i is the particle's index, not only into x
    pub fn rebuild(
        &mut self,
        x: &[V2],
        domain: &Domain,
        support: f64,
        skin: f64,
        accept: &(impl Fn(usize, usize) -> bool + Sync),
    ) {
        let radius = support + skin;
        let grid = Grid::with_reach(x, domain, radius, 2);
        let r2 = radius * radius;
        let img = domain.images();
        self.chunks.resize_with(x.len().div_ceil(CHUNK), Chunk::default);
        self.chunks
            .par_iter_mut()
            .enumerate()
            .with_max_len(TASK / CHUNK)
            .for_each(|(c, ch)| {
                let lo = c * CHUNK;
                let hi = (lo + CHUNK).min(x.len());
                ch.offsets.clear();
                ch.nbrs.clear();
                ch.offsets.push(0);
                // Candidates of one particle, written unconditionally and kept by advancing the
                // count (about half of the 5×5 block of half cells is rejected, at random: a branch
                // there mispredicts).
                let mut buf: Vec<u32> = Vec::new();
                for i in lo..hi {
                    let xi = x[i];
                    let c = grid.cell_coords(xi);
                    let wrap = grid.wraps(c);
                    let mut n = 0usize;
                    grid.for_each_run(c, |items, xs| {
                        if buf.len() < n + items.len() {
                            buf.resize(2 * (n + items.len()), 0);
                        }
                        for (&j, &xj) in items.iter().zip(xs) {
                            let d = if wrap { img.apply(xj - xi) } else { xj - xi };
                            buf[n] = j;
                            n += (d.norm_squared() < r2 && j as usize != i) as usize;
                        }
                    });
                    ch.nbrs
                        .extend(buf[..n].iter().copied().filter(|&j| accept(i, j as usize)));
                    ch.offsets.push(ch.nbrs.len() as u32);
                }
            });
        // Lists that may hold a periodic image: i within radius + skin of a periodic side (it
        // and its neighbours each move less than skin/2 while the lists are kept).
        let margin = radius + skin;
        self.wraps.clear();
        self.wraps.par_extend(x.par_iter().map(|p| {
            (0..2).any(|k| domain.periodic[k] && (p[k] - domain.min[k] < margin || domain.max[k] - p[k] < margin))
        }));
        self.x_build.clear();
        self.x_build.extend_from_slice(x);
        self.radius = radius;
        self.skin = skin;
        self.builds += 1;
    }

    /// True when some particle moved more than half the skin since the lists were built
    /// (or the particle count changed), so the lists may miss a pair inside the support.
    pub fn stale(&self, x: &[V2], domain: &Domain) -> bool {
        if x.len() != self.x_build.len() {
            return true;
        }
        let lim2 = 0.25 * self.skin * self.skin;
        let img = domain.images();
        x.par_iter()
            .zip(self.x_build.par_iter())
            .any(|(a, b)| img.apply(a - b).norm_squared() > lim2)
    }

    /// Mark the lists stale, so that the next `stale` check rebuilds them (the particle set
    /// changed).
    pub fn invalidate(&mut self) {
        self.x_build.clear();
    }

    /// The positions the lists were built at (m): with the same particle order they rebuild the
    /// very same lists (a restart relies on it).
    pub fn build_positions(&self) -> &[V2] {
        &self.x_build
    }

    /// Search radius the lists were built with (m).
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Neighbours of particle i (candidates within 2h + skin at build time).
    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        let ch = &self.chunks[i / CHUNK];
        let k = i % CHUNK;
        &ch.nbrs[ch.offsets[k] as usize..ch.offsets[k + 1] as usize]
    }

    /// Total number of stored pairs.
    pub fn pairs(&self) -> usize {
        self.chunks.iter().map(|c| c.nbrs.len()).sum()
    }

    /// Fill `out[i] = f(i, neighbours of i)` for i in 0..out.len(), in parallel chunks. The
    /// result does not depend on the number of threads.
    pub fn par_fill<T: Send>(&self, out: &mut [T], f: impl Fn(usize, &[u32]) -> T + Sync) {
        out.par_chunks_mut(CHUNK)
            .enumerate()
            .with_max_len(TASK / CHUNK)
            .for_each(|(c, o)| {
                let ch = &self.chunks[c];
                for (k, slot) in o.iter_mut().enumerate() {
                    let nb = &ch.nbrs[ch.offsets[k] as usize..ch.offsets[k + 1] as usize];
                    *slot = f(c * CHUNK + k, nb);
                }
            });
    }
}

/// All j ≠ i with |r_j − r_i| < radius (minimum image), by brute force: the reference the cell
/// list is tested against.
///
/// Test oracle: the reference the fast form is tested against; not called by the solver.
#[doc(hidden)]
pub fn brute_force(x: &[V2], domain: &Domain, radius: f64, i: usize) -> Vec<usize> {
    (0..x.len())
        .filter(|&j| j != i && domain.min_image(x[j] - x[i]).norm() < radius)
        .collect()
}
