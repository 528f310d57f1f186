//! Exact checkpoints: everything a run needs to go on bit for bit as if it had never stopped.
//!
//! File layout (format 4): one line of JSON (format version, crate version, case name, the
//! resolved case TOML and its FNV-1a hash, t, step, Δt, counters, the run loop's next output
//! index, array lengths; for a refined run each finer level's counts and counters and the
//! refinement's), then raw little-endian arrays in a fixed order: every particle field, the
//! neighbour lists' build positions (so the lists are rebuilt identical), each body's frame
//! state and forces; for a refined run level 0's roles, then per finer level its particles,
//! roles, build positions, bodies and per-parent flags; then the series rows written so far
//! (series.csv and bodies.csv), so that a resumed run writes the same files as an
//! uninterrupted one; last, the FNV-1a 64 of every byte before it. A file is checked before
//! anything is built from it: its length against the header's array sizes, the checksum, the
//! embedded case (the same validation and particle budget as a case file), the particle kinds
//! and bodies against what that case builds, and the range of every scalar and position.

use crate::case::Case;
use crate::particles::{Kind, Particles, Role, SurfaceClass};
use crate::refine::{RefineStats, Stepper};
use crate::scheme::Solver;
use crate::timestep::DtLimit;
use crate::{M2, V2};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Checkpoint format version.
pub const FORMAT: u32 = 4;

/// FNV-1a 64 of bytes.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// FNV-1a 64 of a text (the resolved case).
pub fn hash(text: &str) -> String {
    format!("{:016x}", fnv1a(text.as_bytes()))
}

/// Payload bytes per particle (five u64 fields, eleven f64 and six V2: `write_level`), per
/// body, per neighbour-list build position, per role (a refined run's fluid) and per parent
/// flag (a finer level's `parents_inside`).
const PARTICLE_BYTES: u64 = 200;
const BODY_BYTES: u64 = 264;
const BUILD_BYTES: u64 = 16;
const ROLE_BYTES: u64 = 8;
const PARENT_BYTES: u64 = 1;

#[derive(Serialize, Deserialize)]
struct Header {
    format: u32,
    deltafish_version: String,
    case_name: String,
    case_hash: String,
    case_toml: String,
    t: f64,
    step: u64,
    #[serde(flatten)]
    s: SolverFields,
    bodies: usize,
    next_output: u64,
    ke0: f64,
    series_rows: usize,
    series_cols: usize,
    body_rows: usize,
    body_cols: usize,
    /// A refined run: level 0's roles (its n_fluid; 0 for one solver), the finer levels, and
    /// the refinement's counters.
    roles: usize,
    finer: Vec<LevelHeader>,
    refine_stats: RefineStats,
}

/// A solver's state beside its particles (its time and step are the run's).
#[derive(Serialize, Deserialize)]
struct SolverFields {
    dt: f64,
    dt_stable: f64,
    dt_limit: String,
    clamped_shifts: u64,
    t_stage: f64,
    builds: u64,
    n: usize,
    n_fluid: usize,
    /// Build positions stored: n, or 0 when the particle set changed after the lists were built.
    built: usize,
}

impl SolverFields {
    fn of(s: &Solver) -> SolverFields {
        SolverFields {
            dt: s.dt,
            dt_stable: s.dt_stable,
            dt_limit: s.dt_limit.name().to_string(),
            clamped_shifts: s.clamped_shifts,
            t_stage: s.t_stage,
            builds: s.nl.builds,
            n: s.parts.len(),
            n_fluid: s.parts.n_fluid,
            built: s.nl.build_positions().len(),
        }
    }

    fn scalars_ok(&self) -> bool {
        self.dt.is_finite()
            && self.dt > 0.0
            && self.dt_stable.is_finite()
            && self.dt_stable > 0.0
            && self.t_stage.is_finite()
    }
}

/// A finer level's header.
#[derive(Serialize, Deserialize)]
struct LevelHeader {
    #[serde(flatten)]
    s: SolverFields,
    next_id: u64,
    parents: usize,
}

/// The run loop's state beside the solver's.
#[derive(Clone, Debug, Default)]
pub struct LoopState {
    /// Index of the next output time (t = k · output.every).
    pub next_output: u64,
    /// series.csv rows so far.
    pub rows: Vec<Vec<f64>>,
    /// bodies.csv rows so far.
    pub body_rows: Vec<Vec<f64>>,
    /// Kinetic energy at t = 0 (J/m), for `ke_ratio`.
    pub ke0: f64,
}

/// Why a checkpoint cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("cannot read checkpoint {path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{path} is not a deltafish checkpoint: {msg}")]
    Format { path: String, msg: String },
    #[error("{path} was written by deltafish {found} (checkpoint format {format}); this is deltafish {ours}: a checkpoint is only resumed by the version that wrote it")]
    Version {
        path: String,
        found: String,
        format: u32,
        ours: String,
    },
    #[error("{path} is from case `{found}` (case hash {found_hash}), not from {case} (case hash {hash}): resume it without --case, or start that case afresh")]
    Case {
        path: String,
        found: String,
        found_hash: String,
        case: String,
        hash: String,
    },
    #[error("{path}: the case stored in the checkpoint no longer loads: {msg}")]
    BadCase { path: String, msg: String },
}

struct W(Vec<u8>);
impl W {
    fn f(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn v(&mut self, v: V2) {
        self.f(v.x);
        self.f(v.y);
    }
    fn u(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
}

struct R<'a>(&'a [u8], usize);
impl R<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let s = self.0.get(self.1..self.1 + n).ok_or("truncated")?;
        self.1 += n;
        Ok(s)
    }
    fn f(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn v(&mut self) -> Result<V2, String> {
        Ok(V2::new(self.f()?, self.f()?))
    }
    fn u(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
}

/// One solver's particles, and its bodies' frame state and forces.
fn write_particles(w: &mut W, p: &Particles) {
    for i in 0..p.len() {
        w.u(p.id[i] as u64);
        w.u(p.kind[i] as u64);
        w.u(p.body[i] as u64);
        w.u(p.no_slip[i] as u64);
        w.u(p.class[i] as u64);
        w.v(p.x[i]);
        w.v(p.u[i]);
        w.f(p.rho[i]);
        w.f(p.p[i]);
        w.f(p.m[i]);
        w.v(p.u_visc[i]);
        w.v(p.a_ghost[i]);
        w.f(p.lambda[i]);
        for k in 0..4 {
            w.f(p.l[i][k]);
        }
        w.v(p.normal[i]);
        w.v(p.grad_rho[i]);
    }
}

fn write_bodies(w: &mut W, bodies: &[crate::body::Body]) {
    for b in bodies {
        for v in [b.x, b.v, b.a, b.centroid, b.rc, b.vc, b.ac] {
            w.v(v);
        }
        for f in [b.phi, b.omega, b.alpha] {
            w.f(f);
        }
        for f in [&b.force, &b.step_force] {
            for v in [f.f, f.f_pressure, f.f_viscous] {
                w.v(v);
            }
            w.f(f.torque);
            w.f(f.power);
        }
    }
}

/// Write a checkpoint of the run (one solver, or every level of a refined run) and the run
/// loop to `path` (via a temporary file, so a crash while writing never leaves a torn
/// checkpoint).
pub fn write(path: &Path, case: &Case, st: &Stepper, lp: &LoopState) -> std::io::Result<()> {
    let toml = case.to_toml();
    let s = st.base();
    let p = &s.parts;
    let width = |rows: &[Vec<f64>]| rows.first().map_or(0, |r| r.len());
    let (finer, stats) = match st {
        Stepper::One(_) => (Vec::new(), RefineStats::default()),
        Stepper::Levels(hy) => (
            hy.levels[1..]
                .iter()
                .map(|l| {
                    let (s, (next_id, parents)) = (&l.solver, l.bookkeeping());
                    LevelHeader {
                        s: SolverFields::of(s),
                        next_id: next_id as u64,
                        parents: parents.len(),
                    }
                })
                .collect(),
            hy.stats,
        ),
    };
    let h = Header {
        format: FORMAT,
        deltafish_version: crate::VERSION.into(),
        case_name: case.name.clone(),
        case_hash: hash(&toml),
        case_toml: toml,
        t: s.t,
        step: s.step,
        s: SolverFields::of(s),
        bodies: s.bodies.len(),
        next_output: lp.next_output,
        ke0: lp.ke0,
        series_rows: lp.rows.len(),
        series_cols: width(&lp.rows),
        body_rows: lp.body_rows.len(),
        body_cols: width(&lp.body_rows),
        roles: p.role.len(),
        finer,
        refine_stats: stats,
    };
    let mut w = W(serde_json::to_vec(&h).unwrap());
    w.0.push(b'\n');
    write_particles(&mut w, p);
    for x in s.nl.build_positions() {
        w.v(*x);
    }
    write_bodies(&mut w, &s.bodies);
    for &r in &p.role {
        w.u(r as u64);
    }
    if let Stepper::Levels(hy) = st {
        for l in &hy.levels[1..] {
            let s = &l.solver;
            write_particles(&mut w, &s.parts);
            for &r in &s.parts.role {
                w.u(r as u64);
            }
            for x in s.nl.build_positions() {
                w.v(*x);
            }
            write_bodies(&mut w, &s.bodies);
            w.0.extend(l.bookkeeping().1.iter().map(|&b| b as u8));
        }
    }
    for r in lp.rows.iter().chain(&lp.body_rows) {
        for &v in r {
            w.f(v);
        }
    }
    let sum = fnv1a(&w.0);
    w.u(sum);
    let tmp = path.with_extension("tmp");
    // A failed write (disk full) leaves no .tmp behind and names the file.
    std::fs::write(&tmp, &w.0)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| {
            std::fs::remove_file(&tmp).ok();
            super::csv::at(path, e)
        })
}

/// Where a particle of a case can be (m): the domain grown by ten kernel supports (wall ghosts
/// lie outside it, a fluid particle leaving it ends the run).
struct Reach {
    lo: V2,
    hi: V2,
}

impl Reach {
    fn holds(&self, x: V2) -> bool {
        x.x >= self.lo.x && x.x <= self.hi.x && x.y >= self.lo.y && x.y <= self.hi.y
    }
}

/// Read `n` particles (`n_fluid` of them fluid) of a solver whose case builds `built`: the
/// fluid first, then the ghosts, kind and body equal to the built ghosts in order (a finer
/// level's fluid count is its own; level 0's is the case's). Ids are unique and below
/// `id_limit`; with `permutation` (level 0, whose particles never change) the fluid count is
/// the case's too, and `id_limit` = n makes the ids a permutation of 0..n.
fn read_particles(
    r: &mut R,
    n: usize,
    n_fluid: usize,
    built: &Particles,
    permutation: bool,
    id_limit: u64,
    reach: &Reach,
) -> Result<Particles, String> {
    let ghosts = built.len() - built.n_fluid;
    if n_fluid > n || n - n_fluid != ghosts || (permutation && n_fluid != built.n_fluid) {
        return Err(format!(
            "{n} particles of which {n_fluid} fluid; its case builds {} ghosts{}",
            ghosts,
            if permutation {
                format!(" and {} fluid", built.n_fluid)
            } else {
                String::new()
            }
        ));
    }
    let mut p = Particles::default();
    let mut ids = Vec::with_capacity(n);
    for i in 0..n {
        let id = r.u()?;
        let kind = match r.u()? {
            0 => Kind::Fluid,
            1 => Kind::Wall,
            2 => Kind::Body,
            k => return Err(format!("particle {i}: kind {k} (0 fluid, 1 wall, 2 body)")),
        };
        let body = r.u()?;
        let (bk, bb) = if i < n_fluid {
            (Kind::Fluid, 0)
        } else {
            let j = built.n_fluid + i - n_fluid;
            (built.kind[j], built.body[j])
        };
        if kind != bk || body != bb as u64 {
            return Err(format!(
                "particle {i}: kind {kind:?}, body {body}; its case builds {bk:?}, body {bb} there"
            ));
        }
        if id >= id_limit {
            return Err(format!("particle {i}: id {id} outside 0..{id_limit}"));
        }
        ids.push(id);
        p.push(kind, V2::zeros(), V2::zeros(), 0.0, 0.0, 0.0);
        p.id[i] = id as u32;
        p.body[i] = body as u16;
        p.no_slip[i] = match r.u()? {
            0 => false,
            1 => true,
            v => return Err(format!("particle {i}: no_slip {v} (0 or 1)")),
        };
        p.class[i] = match r.u()? {
            0 => SurfaceClass::Interior,
            1 => SurfaceClass::NearSurface,
            2 => SurfaceClass::FreeSurface,
            c => return Err(format!("particle {i}: class {c} (0, 1 or 2)")),
        };
        p.x[i] = r.v()?;
        p.u[i] = r.v()?;
        p.rho[i] = r.f()?;
        p.p[i] = r.f()?;
        p.m[i] = r.f()?;
        p.u_visc[i] = r.v()?;
        p.a_ghost[i] = r.v()?;
        p.lambda[i] = r.f()?;
        let mut l = M2::zeros();
        for k in 0..4 {
            l[k] = r.f()?;
        }
        p.l[i] = l;
        p.normal[i] = r.v()?;
        p.grad_rho[i] = r.v()?;
        let (x, u) = (p.x[i], p.u[i]);
        if !(reach.holds(x)
            && u.x.is_finite()
            && u.y.is_finite()
            && p.rho[i] > 0.0
            && p.m[i] > 0.0
            && p.p[i].is_finite())
        {
            return Err(format!(
                "particle {i}: x = ({:e}, {:e}), u = ({:e}, {:e}), ρ = {:e}, m = {:e}, p = {:e} outside what a run can reach",
                x.x, x.y, u.x, u.y, p.rho[i], p.m[i], p.p[i]
            ));
        }
    }
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
        return Err(format!("id {} repeated", w[0]));
    }
    Ok(p)
}

fn read_bodies(r: &mut R, bodies: &mut [crate::body::Body]) -> Result<(), String> {
    for b in bodies {
        b.x = r.v()?;
        b.v = r.v()?;
        b.a = r.v()?;
        b.centroid = r.v()?;
        b.rc = r.v()?;
        b.vc = r.v()?;
        b.ac = r.v()?;
        b.phi = r.f()?;
        b.omega = r.f()?;
        b.alpha = r.f()?;
        for k in 0..2 {
            let f = if k == 0 { &mut b.force } else { &mut b.step_force };
            f.f = r.v()?;
            f.f_pressure = r.v()?;
            f.f_viscous = r.v()?;
            f.torque = r.f()?;
            f.power = r.f()?;
        }
    }
    Ok(())
}

/// `n` neighbour-list build positions, each where a particle can be.
fn read_build_positions(r: &mut R, n: usize, reach: &Reach) -> Result<Vec<V2>, String> {
    (0..n)
        .map(|i| {
            let x = r.v()?;
            if reach.holds(x) {
                Ok(x)
            } else {
                Err(format!(
                    "build position {i}: ({:e}, {:e}) outside what a run can reach",
                    x.x, x.y
                ))
            }
        })
        .collect()
}

fn read_roles(r: &mut R, n: usize) -> Result<Vec<Role>, String> {
    (0..n)
        .map(|i| match r.u()? {
            0 => Ok(Role::Active),
            1 => Ok(Role::Shadow),
            2 => Ok(Role::Band),
            v => Err(format!("particle {i}: role {v} (0 active, 1 shadow, 2 band)")),
        })
        .collect()
}

/// Put `parts`, the bodies read into `bodies` and `state` into `s` (built from the case), and
/// rebuild its neighbour lists at `x_build` (none: stale, rebuilt at the next step).
fn restore(
    s: &mut Solver,
    parts: Particles,
    bodies: Vec<crate::body::Body>,
    state: &SolverFields,
    t: f64,
    step: u64,
    x_build: &[V2],
) -> Result<(), String> {
    let (old_nf, new_nf) = (s.parts.n_fluid, parts.n_fluid);
    s.bodies = bodies;
    for b in &mut s.bodies {
        b.first = b.first - old_nf + new_nf;
    }
    s.set_particles(parts);
    s.t = t;
    s.step = step;
    s.dt = state.dt;
    s.dt_stable = state.dt_stable;
    s.dt_limit =
        DtLimit::from_name(&state.dt_limit).ok_or_else(|| format!("unknown time-step limit `{}`", state.dt_limit))?;
    s.clamped_shifts = state.clamped_shifts;
    s.t_stage = state.t_stage;
    for b in &mut s.bodies {
        b.restore_cached(state.t_stage);
    }
    if !x_build.is_empty() {
        s.build_lists_at(x_build);
    }
    s.nl.builds = state.builds;
    s.update_cut_mask();
    Ok(())
}

/// Read a checkpoint: the case it belongs to, and a run (one solver, or a refined run's
/// levels) and loop state equal to those that wrote it (neighbour lists rebuilt at their build
/// positions, body masks recomputed). `expect_case`: refuse the checkpoint unless its case is
/// this one.
pub fn read(path: &Path, expect_case: Option<&Case>) -> Result<(Case, Stepper, LoopState), CheckpointError> {
    let ps = path.display().to_string();
    let fmt = |msg: &str| CheckpointError::Format {
        path: ps.clone(),
        msg: msg.into(),
    };
    // No checkpoint within the particle budget is larger than this: refuse before reading.
    let largest =
        crate::case::max_particles().saturating_mul(PARTICLE_BYTES + BUILD_BYTES + ROLE_BYTES + 8) + (4 << 30);
    let len = std::fs::metadata(path)
        .map_err(|e| CheckpointError::Io {
            path: ps.clone(),
            source: e,
        })?
        .len();
    if len > largest {
        return Err(fmt(&format!(
            "{len} bytes, more than a checkpoint within the particle budget can be ({largest})"
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| CheckpointError::Io {
        path: ps.clone(),
        source: e,
    })?;
    let nl = bytes
        .iter()
        .position(|&b| b == b'\n')
        .ok_or_else(|| fmt("no header line"))?;
    let h: Header = serde_json::from_slice(&bytes[..nl]).map_err(|e| fmt(&format!("bad header: {e}")))?;
    if h.format != FORMAT || h.deltafish_version != crate::VERSION {
        return Err(CheckpointError::Version {
            path: ps,
            found: h.deltafish_version,
            format: h.format,
            ours: crate::VERSION.into(),
        });
    }
    if hash(&h.case_toml) != h.case_hash {
        return Err(fmt("the stored case does not match its hash (the file is damaged)"));
    }
    // The payload's length from the header's sizes, in checked arithmetic, against the file.
    let expect = (|| {
        let m = |a: usize, b: u64| (a as u64).checked_mul(b);
        let bodies = m(h.bodies, BODY_BYTES)?;
        let rows = m(h.series_rows, 8)?
            .checked_mul(h.series_cols as u64)?
            .checked_add(m(h.body_rows, 8)?.checked_mul(h.body_cols as u64)?)?;
        let mut total = m(h.s.n, PARTICLE_BYTES)?
            .checked_add(m(h.s.built, BUILD_BYTES)?)?
            .checked_add(bodies)?
            .checked_add(m(h.roles, ROLE_BYTES)?)?
            .checked_add(rows)?
            .checked_add(8)?;
        for l in &h.finer {
            let level = m(l.s.n, PARTICLE_BYTES)?
                .checked_add(m(l.s.n_fluid, ROLE_BYTES)?)?
                .checked_add(m(l.s.built, BUILD_BYTES)?)?
                .checked_add(bodies)?
                .checked_add(m(l.parents, PARENT_BYTES)?)?;
            total = total.checked_add(level)?;
        }
        Some(total)
    })();
    let have = (bytes.len() - nl - 1) as u64;
    if expect != Some(have) {
        return Err(fmt(&format!(
            "its header's sizes (n {}, bodies {}, series {}×{}, body rows {}×{}, {} finer levels) need {} payload bytes; the file has {have} (truncated or damaged)",
            h.s.n, h.bodies, h.series_rows, h.series_cols, h.body_rows, h.body_cols, h.finer.len(),
            expect.map_or("more than 2⁶⁴".to_string(), |e| e.to_string())
        )));
    }
    let (body, tail) = bytes.split_at(bytes.len() - 8);
    if fnv1a(body) != u64::from_le_bytes(tail.try_into().unwrap()) {
        return Err(fmt("its checksum does not match its contents (the file is damaged)"));
    }
    if let Some(c) = expect_case {
        let ours = hash(&c.to_toml());
        if ours != h.case_hash {
            return Err(CheckpointError::Case {
                path: ps,
                found: h.case_name,
                found_hash: h.case_hash,
                case: format!("case `{}`", c.name),
                hash: ours,
            });
        }
    }
    let case = crate::setup::from_toml(&h.case_toml, &ps, &[]).map_err(|e| CheckpointError::BadCase {
        path: ps.clone(),
        msg: e.to_string(),
    })?;
    let every = case.output_every();
    let scalars_ok = h.t.is_finite()
        && (0.0..=case.time.t_end * (1.0 + 1e-9)).contains(&h.t)
        && h.s.scalars_ok()
        && h.ke0.is_finite()
        && h.step <= case.time.max_steps
        && h.next_output as f64 <= case.time.t_end / every + 2.0
        && h.series_rows as u64 <= h.next_output + 1
        && h.body_rows as u64 <= h.step + 1
        && h.finer.iter().all(|l| l.s.scalars_ok());
    if !scalars_ok {
        return Err(fmt(&format!(
            "t = {}, Δt = {}, step {}, next output {} or its row counts lie outside what its case allows (0 ≤ t ≤ t_end = {}, step ≤ time.max_steps)",
            h.t, h.s.dt, h.step, h.next_output, case.time.t_end
        )));
    }
    let total = h.s.n as f64 + h.finer.iter().map(|l| l.s.n as f64).sum::<f64>();
    let allowed = case.particle_estimate() * if h.finer.is_empty() { 1.0 } else { 2.0 };
    if total > allowed {
        return Err(fmt(&format!(
            "{total} particles, more than its case builds ({allowed:.0})"
        )));
    }
    let mut st = crate::refine::Stepper::build(&case).map_err(|e| fmt(&e))?;
    let levels = match &st {
        Stepper::One(_) => 0,
        Stepper::Levels(hy) => hy.levels.len() - 1,
    };
    if h.finer.len() != levels
        || st.base().bodies.len() != h.bodies
        || h.roles != if levels > 0 { h.s.n_fluid } else { 0 }
        || std::iter::once(&h.s)
            .chain(h.finer.iter().map(|l| &l.s))
            .any(|s| s.built != 0 && s.built != s.n)
    {
        return Err(fmt(&format!(
            "{} finer levels, {} bodies and {} roles (or build positions neither 0 nor n); its case builds {levels} finer levels and {} bodies",
            h.finer.len(),
            h.bodies,
            h.roles,
            st.base().bodies.len()
        )));
    }
    let reach = 10.0 * case.derived().support;
    let reach = Reach {
        lo: V2::new(case.domain.min[0] - reach, case.domain.min[1] - reach),
        hi: V2::new(case.domain.max[0] + reach, case.domain.max[1] + reach),
    };
    let mut r = R(&bytes[nl + 1..], 0);
    let e = |m: String| fmt(&m);
    {
        let s0 = match &mut st {
            Stepper::One(s) => &mut **s,
            Stepper::Levels(hy) => &mut hy.levels[0].solver,
        };
        let mut parts = read_particles(&mut r, h.s.n, h.s.n_fluid, &s0.parts, true, h.s.n as u64, &reach).map_err(e)?;
        let x_build = read_build_positions(&mut r, h.s.built, &reach).map_err(e)?;
        let mut bodies = s0.bodies.clone();
        read_bodies(&mut r, &mut bodies).map_err(e)?;
        parts.role = read_roles(&mut r, h.roles).map_err(e)?;
        restore(s0, parts, bodies, &h.s, h.t, h.step, &x_build).map_err(e)?;
    }
    if let Stepper::Levels(hy) = &mut st {
        hy.stats = h.refine_stats;
        for (k, lh) in h.finer.iter().enumerate() {
            let l = &mut hy.levels[k + 1];
            let at = |m: String| fmt(&format!("level {}: {m}", k + 1));
            if lh.next_id > u32::MAX as u64 {
                return Err(at(format!("next id {} beyond 2³²", lh.next_id)));
            }
            let s = &mut l.solver;
            let mut parts =
                read_particles(&mut r, lh.s.n, lh.s.n_fluid, &s.parts, false, lh.next_id, &reach).map_err(at)?;
            parts.role = read_roles(&mut r, lh.s.n_fluid).map_err(at)?;
            let x_build = read_build_positions(&mut r, lh.s.built, &reach).map_err(at)?;
            let mut bodies = s.bodies.clone();
            read_bodies(&mut r, &mut bodies).map_err(at)?;
            restore(s, parts, bodies, &lh.s, h.t, h.step, &x_build).map_err(at)?;
            let parents = r.take(lh.parents).map_err(at)?.iter().map(|&b| b != 0).collect();
            l.restore_bookkeeping(lh.next_id as u32, parents);
        }
    }
    let mut rows = |n: usize, c: usize| -> Result<Vec<Vec<f64>>, CheckpointError> {
        (0..n)
            .map(|_| (0..c).map(|_| r.f()).collect::<Result<Vec<f64>, String>>().map_err(e))
            .collect()
    };
    let series = rows(h.series_rows, h.series_cols)?;
    let body_rows = rows(h.body_rows, h.body_cols)?;
    Ok((
        case,
        st,
        LoopState {
            next_output: h.next_output,
            rows: series,
            body_rows,
            ke0: h.ke0,
        },
    ))
}

/// Checkpoints as a sink: `OUT/checkpoints/step_NNNNNNNN.dfc` at the first output time after
/// every multiple of `every` seconds, and at the end (`output.checkpoint_every`).
pub struct CheckpointSink {
    dir: std::path::PathBuf,
    every: f64,
    next: f64,
    eps: f64,
    case: Option<Case>,
}

impl CheckpointSink {
    pub fn new(run_dir: &Path, every: f64) -> Self {
        CheckpointSink {
            dir: run_dir.join("checkpoints"),
            every,
            next: f64::INFINITY,
            eps: 0.0,
            case: None,
        }
    }
}

impl super::Sink for CheckpointSink {
    fn start(&mut self, run: &super::Start<'_>) -> std::io::Result<()> {
        std::fs::create_dir_all(&self.dir)?;
        self.next = ((run.solver.t / self.every + 1e-9).floor() + 1.0) * self.every;
        self.eps = 1e-9 * run.case.output_every();
        self.case = Some(run.case.clone());
        Ok(())
    }

    fn sample(&mut self, _sample: &super::Sample<'_>) -> std::io::Result<()> {
        Ok(())
    }

    fn sampled(&mut self, st: &Stepper, lp: &LoopState) -> std::io::Result<()> {
        let Some(case) = &self.case else { return Ok(()) };
        let s = st.base();
        let last = s.t >= case.time.t_end - self.eps;
        if s.t >= self.next - self.eps || last {
            write(&self.dir.join(format!("step_{:08}.dfc", s.step)), case, st, lp)?;
            while self.next <= s.t + self.eps {
                self.next += self.every;
            }
        }
        Ok(())
    }

    /// An interrupted run (a signal) leaves a checkpoint of the step it stopped at, so that
    /// `resume` goes on from there as if it had never stopped.
    fn finish(&mut self, end: &super::Finish<'_>) -> std::io::Result<()> {
        let Some(case) = &self.case else { return Ok(()) };
        if matches!(end.summary.ending, super::Ending::Interrupted(_)) {
            write(
                &self.dir.join(format!("step_{:08}.dfc", end.run.base().step)),
                case,
                end.run,
                end.loop_state,
            )?;
        }
        Ok(())
    }
}
