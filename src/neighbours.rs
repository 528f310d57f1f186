//! Cell-list neighbour search with periodic images and a Verlet skin.
//!
//! Particles are binned into square cells no smaller than the search radius (2h + skin); each
//! particle's neighbours are gathered from the 3×3 block of cells around it (wrapped on periodic
//! axes, minimum-image separations). Lists are kept while no particle has moved more than half
//! the skin since they were built, so one build usually serves several integrator stages.
//!
//! Lists are built in fixed chunks of particles and each list is ordered by cell, then by
//! particle index, so every per-particle sum runs in the same order on any number of threads.

use crate::domain::Domain;
use crate::V2;
use rayon::prelude::*;

/// Particles per parallel work item.
pub const CHUNK: usize = 256;

/// A uniform grid of cells holding particle indices (counting sort).
#[derive(Clone, Debug)]
pub struct Grid {
    origin: V2,
    inv_cell: [f64; 2],
    n: [usize; 2],
    periodic: [bool; 2],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    /// Bin `x` into cells of side ≥ `radius` covering `domain` (periodic axes) or the particles'
    /// bounding box (open axes).
    pub fn new(x: &[V2], domain: &Domain, radius: f64) -> Self {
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
        let mut g = Grid { origin, inv_cell, n, periodic: domain.periodic, start: vec![], items: vec![] };
        let ncell = n[0] * n[1];
        let mut count = vec![0u32; ncell + 1];
        let cells: Vec<u32> = x.iter().map(|p| g.cell_index(*p) as u32).collect();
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
        g.start = count;
        g.items = items;
        g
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

    /// Linear cell index (row-major in y, then x).
    #[inline]
    pub fn cell_index(&self, p: V2) -> usize {
        let c = self.cell_coords(p);
        c[1] * self.n[0] + c[0]
    }

    /// The distinct cells along axis k adjacent to (and including) cell c, in increasing offset.
    fn adjacent(&self, k: usize, c: usize, out: &mut [usize; 3]) -> usize {
        let n = self.n[k];
        let mut m = 0;
        for off in [-1i64, 0, 1] {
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

    /// Call `f(j)` for every particle in the cells around `p`.
    #[inline]
    pub fn for_each_candidate(&self, p: V2, mut f: impl FnMut(usize)) {
        let c = self.cell_coords(p);
        let (mut ax, mut ay) = ([0usize; 3], [0usize; 3]);
        let nx = self.adjacent(0, c[0], &mut ax);
        let ny = self.adjacent(1, c[1], &mut ay);
        for &cy in &ay[..ny] {
            for &cx in &ax[..nx] {
                let cell = cy * self.n[0] + cx;
                let (s, e) = (self.start[cell] as usize, self.start[cell + 1] as usize);
                for &j in &self.items[s..e] {
                    f(j as usize);
                }
            }
        }
    }
}

/// Neighbour lists of one chunk of particles, compressed row storage.
#[derive(Clone, Debug, Default)]
struct Chunk {
    offsets: Vec<u32>,
    nbrs: Vec<u32>,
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
}

impl NeighbourList {
    /// Build lists for all of `x`. `accept(i, j)` says whether j may appear in i's list.
    pub fn build(
        x: &[V2],
        domain: &Domain,
        support: f64,
        skin: f64,
        accept: &(dyn Fn(usize, usize) -> bool + Sync),
    ) -> Self {
        let radius = support + skin;
        let grid = Grid::new(x, domain, radius);
        let r2 = radius * radius;
        let chunks: Vec<Chunk> = (0..x.len().div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let lo = c * CHUNK;
                let hi = (lo + CHUNK).min(x.len());
                let mut ch = Chunk { offsets: Vec::with_capacity(hi - lo + 1), nbrs: Vec::new() };
                ch.offsets.push(0);
                for i in lo..hi {
                    let xi = x[i];
                    grid.for_each_candidate(xi, |j| {
                        if j != i && accept(i, j) {
                            let d = domain.min_image(x[j] - xi);
                            if d.norm_squared() < r2 {
                                ch.nbrs.push(j as u32);
                            }
                        }
                    });
                    ch.offsets.push(ch.nbrs.len() as u32);
                }
                ch
            })
            .collect();
        NeighbourList { chunks, x_build: x.to_vec(), radius, skin, builds: 1 }
    }

    /// True when some particle moved more than half the skin since the lists were built
    /// (or the particle count changed), so the lists may miss a pair inside the support.
    pub fn stale(&self, x: &[V2], domain: &Domain) -> bool {
        if x.len() != self.x_build.len() {
            return true;
        }
        let lim2 = 0.25 * self.skin * self.skin;
        x.par_iter()
            .zip(self.x_build.par_iter())
            .any(|(a, b)| domain.min_image(a - b).norm_squared() > lim2)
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
        out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, o)| {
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
pub fn brute_force(x: &[V2], domain: &Domain, radius: f64, i: usize) -> Vec<usize> {
    (0..x.len())
        .filter(|&j| j != i && domain.min_image(x[j] - x[i]).norm() < radius)
        .collect()
}
