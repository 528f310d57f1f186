//! Exact checkpoints: everything a run needs to go on bit for bit as if it had never stopped.
//!
//! File layout (version 2): one line of JSON (format version, crate version, case name, the
//! resolved case TOML and its FNV-1a hash, t, step, Δt, counters, the run loop's next output
//! index, array lengths), then raw little-endian arrays in a fixed order: every particle field,
//! the neighbour lists' build positions (so the lists are rebuilt identical), each body's frame
//! state and forces, and the series rows written so far (series.csv and bodies.csv), so that a
//! resumed run writes the same files as an uninterrupted one; last, the FNV-1a 64 of every byte
//! before it (format 3). A file is checked before anything is built from it: its length against
//! the header's array sizes, the checksum, the embedded case (the same validation and particle
//! budget as a case file), the particle kinds and bodies against what that case builds, and the
//! range of every scalar.

use crate::case::Case;
use crate::particles::{Kind, SurfaceClass};
use crate::scheme::Solver;
use crate::timestep::DtLimit;
use crate::{M2, V2};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Checkpoint format version.
pub const FORMAT: u32 = 3;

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

/// Payload bytes per particle (five u64 fields, eleven f64 and six V2: `write`), per body, and
/// per neighbour-list build position.
const PARTICLE_BYTES: u64 = 200;
const BODY_BYTES: u64 = 264;
const BUILD_BYTES: u64 = 16;

#[derive(Serialize, Deserialize)]
struct Header {
    format: u32,
    deltafish_version: String,
    case_name: String,
    case_hash: String,
    case_toml: String,
    t: f64,
    step: u64,
    dt: f64,
    dt_stable: f64,
    dt_limit: String,
    clamped_shifts: u64,
    t_stage: f64,
    builds: u64,
    n: usize,
    n_fluid: usize,
    bodies: usize,
    next_output: u64,
    ke0: f64,
    series_rows: usize,
    series_cols: usize,
    body_rows: usize,
    body_cols: usize,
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

/// Write a checkpoint of the solver and the run loop to `path` (via a temporary file, so a
/// crash while writing never leaves a torn checkpoint).
pub fn write(path: &Path, case: &Case, s: &Solver, lp: &LoopState) -> std::io::Result<()> {
    let toml = case.to_toml();
    let p = &s.parts;
    let n = p.len();
    let width = |rows: &[Vec<f64>]| rows.first().map_or(0, |r| r.len());
    let h = Header {
        format: FORMAT,
        deltafish_version: crate::VERSION.into(),
        case_name: case.name.clone(),
        case_hash: hash(&toml),
        case_toml: toml,
        t: s.t,
        step: s.step,
        dt: s.dt,
        dt_stable: s.dt_stable,
        dt_limit: s.dt_limit.name().to_string(),
        clamped_shifts: s.clamped_shifts,
        t_stage: s.t_stage,
        builds: s.nl.builds,
        n,
        n_fluid: p.n_fluid,
        bodies: s.bodies.len(),
        next_output: lp.next_output,
        ke0: lp.ke0,
        series_rows: lp.rows.len(),
        series_cols: width(&lp.rows),
        body_rows: lp.body_rows.len(),
        body_cols: width(&lp.body_rows),
    };
    let mut w = W(serde_json::to_vec(&h).unwrap());
    w.0.push(b'\n');
    for i in 0..n {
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
    for x in s.nl.build_positions() {
        w.v(*x);
    }
    for b in &s.bodies {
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

/// Read a checkpoint: the case it belongs to, and a solver and loop state equal to those that
/// wrote it (neighbour lists rebuilt at their build positions, body masks recomputed).
/// `expect_case`: refuse the checkpoint unless its case is this one.
pub fn read(path: &Path, expect_case: Option<&Case>) -> Result<(Case, Solver, LoopState), CheckpointError> {
    let ps = path.display().to_string();
    let fmt = |msg: &str| CheckpointError::Format {
        path: ps.clone(),
        msg: msg.into(),
    };
    // No checkpoint within the particle budget is larger than this: refuse before reading.
    let largest = crate::case::max_particles().saturating_mul(PARTICLE_BYTES + BUILD_BYTES) + (4 << 30);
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
    let sizes = [
        h.n as u64,
        h.bodies as u64,
        h.series_rows as u64,
        h.series_cols as u64,
        h.body_rows as u64,
        h.body_cols as u64,
    ];
    let expect = (|| {
        let [n, b, sr, sc, br, bc] = sizes;
        let rows = sr.checked_mul(sc)?.checked_add(br.checked_mul(bc)?)?.checked_mul(8)?;
        n.checked_mul(PARTICLE_BYTES + BUILD_BYTES)?
            .checked_add(b.checked_mul(BODY_BYTES)?)?
            .checked_add(rows)?
            .checked_add(8)
    })();
    let have = (bytes.len() - nl - 1) as u64;
    if expect != Some(have) {
        return Err(fmt(&format!(
            "its header's sizes (n {}, bodies {}, series {}×{}, body rows {}×{}) need {} payload bytes; the file has {have} (truncated or damaged)",
            h.n, h.bodies, h.series_rows, h.series_cols, h.body_rows, h.body_cols,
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
        && h.dt.is_finite()
        && h.dt > 0.0
        && h.dt_stable.is_finite()
        && h.dt_stable > 0.0
        && h.t_stage.is_finite()
        && h.ke0.is_finite()
        && h.step <= case.time.max_steps
        && h.next_output as f64 <= case.time.t_end / every + 2.0
        && h.series_rows as u64 <= h.next_output + 1
        && h.body_rows as u64 <= h.step + 1;
    if !scalars_ok {
        return Err(fmt(&format!(
            "t = {}, Δt = {}, step {}, next output {} or its row counts lie outside what its case allows (0 ≤ t ≤ t_end = {}, step ≤ time.max_steps)",
            h.t, h.dt, h.step, h.next_output, case.time.t_end
        )));
    }
    if h.n as f64 > case.particle_estimate() {
        return Err(fmt(&format!("{} particles, more than its case builds", h.n)));
    }
    let mut s = crate::setup::build(&case);
    if s.parts.len() != h.n || s.parts.n_fluid != h.n_fluid || s.bodies.len() != h.bodies {
        return Err(fmt("particle counts differ from what its case builds"));
    }
    let built_kind = s.parts.kind.clone();
    let built_body = s.parts.body.clone();
    let mut seen = vec![false; h.n];
    // Where a particle of this case can be: the domain grown by ten kernel supports (wall
    // ghosts lie outside it, a fluid particle leaving it ends the run).
    let reach = 10.0 * case.derived().support;
    let lo = [case.domain.min[0] - reach, case.domain.min[1] - reach];
    let hi = [case.domain.max[0] + reach, case.domain.max[1] + reach];
    let mut r = R(&bytes[nl + 1..], 0);
    let e = |m: String| fmt(&m);
    {
        let p = &mut s.parts;
        for i in 0..h.n {
            let id = r.u().map_err(e)?;
            if id >= h.n as u64 || std::mem::replace(&mut seen[id as usize], true) {
                return Err(fmt(&format!("particle {i}: id {id} repeated or outside 0..{}", h.n)));
            }
            p.id[i] = id as u32;
            p.kind[i] = match r.u().map_err(e)? {
                0 => Kind::Fluid,
                1 => Kind::Wall,
                2 => Kind::Body,
                k => return Err(fmt(&format!("particle {i}: kind {k} (0 fluid, 1 wall, 2 body)"))),
            };
            let body = r.u().map_err(e)?;
            if p.kind[i] != built_kind[i] || body != built_body[i] as u64 {
                return Err(fmt(&format!(
                    "particle {i}: kind {:?}, body {body}; its case builds {:?}, body {} there",
                    p.kind[i], built_kind[i], built_body[i]
                )));
            }
            p.body[i] = body as u16;
            p.no_slip[i] = match r.u().map_err(e)? {
                0 => false,
                1 => true,
                v => return Err(fmt(&format!("particle {i}: no_slip {v} (0 or 1)"))),
            };
            p.class[i] = match r.u().map_err(e)? {
                0 => SurfaceClass::Interior,
                1 => SurfaceClass::NearSurface,
                2 => SurfaceClass::FreeSurface,
                c => return Err(fmt(&format!("particle {i}: class {c} (0, 1 or 2)"))),
            };
            p.x[i] = r.v().map_err(e)?;
            p.u[i] = r.v().map_err(e)?;
            p.rho[i] = r.f().map_err(e)?;
            p.p[i] = r.f().map_err(e)?;
            p.m[i] = r.f().map_err(e)?;
            p.u_visc[i] = r.v().map_err(e)?;
            p.a_ghost[i] = r.v().map_err(e)?;
            p.lambda[i] = r.f().map_err(e)?;
            let mut l = M2::zeros();
            for k in 0..4 {
                l[k] = r.f().map_err(e)?;
            }
            p.l[i] = l;
            p.normal[i] = r.v().map_err(e)?;
            p.grad_rho[i] = r.v().map_err(e)?;
            let (x, u) = (p.x[i], p.u[i]);
            let in_reach = x.x >= lo[0] && x.x <= hi[0] && x.y >= lo[1] && x.y <= hi[1];
            if !(in_reach && u.x.is_finite() && u.y.is_finite() && p.rho[i] > 0.0 && p.m[i] > 0.0 && p.p[i].is_finite())
            {
                return Err(fmt(&format!(
                    "particle {i}: x = ({:e}, {:e}), u = ({:e}, {:e}), ρ = {:e}, m = {:e}, p = {:e} outside what a run can reach",
                    x.x, x.y, u.x, u.y, p.rho[i], p.m[i], p.p[i]
                )));
            }
        }
    }
    let x_build: Vec<V2> = (0..h.n).map(|_| r.v()).collect::<Result<_, _>>().map_err(e)?;
    for b in &mut s.bodies {
        b.x = r.v().map_err(e)?;
        b.v = r.v().map_err(e)?;
        b.a = r.v().map_err(e)?;
        b.centroid = r.v().map_err(e)?;
        b.rc = r.v().map_err(e)?;
        b.vc = r.v().map_err(e)?;
        b.ac = r.v().map_err(e)?;
        b.phi = r.f().map_err(e)?;
        b.omega = r.f().map_err(e)?;
        b.alpha = r.f().map_err(e)?;
        for k in 0..2 {
            let f = if k == 0 { &mut b.force } else { &mut b.step_force };
            f.f = r.v().map_err(e)?;
            f.f_pressure = r.v().map_err(e)?;
            f.f_viscous = r.v().map_err(e)?;
            f.torque = r.f().map_err(e)?;
            f.power = r.f().map_err(e)?;
        }
    }
    let mut rows = |n: usize, c: usize| -> Result<Vec<Vec<f64>>, CheckpointError> {
        (0..n)
            .map(|_| (0..c).map(|_| r.f()).collect::<Result<Vec<f64>, String>>().map_err(e))
            .collect()
    };
    let series = rows(h.series_rows, h.series_cols)?;
    let body_rows = rows(h.body_rows, h.body_cols)?;
    s.t = h.t;
    s.step = h.step;
    s.dt = h.dt;
    s.dt_stable = h.dt_stable;
    s.dt_limit =
        DtLimit::from_name(&h.dt_limit).ok_or_else(|| fmt(&format!("unknown time-step limit `{}`", h.dt_limit)))?;
    s.clamped_shifts = h.clamped_shifts;
    s.t_stage = h.t_stage;
    for b in &mut s.bodies {
        b.restore_cached(h.t_stage);
    }
    s.build_lists_at(&x_build);
    s.nl.builds = h.builds;
    s.update_cut_mask();
    Ok((
        case,
        s,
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

    fn sampled(&mut self, s: &Solver, lp: &LoopState) -> std::io::Result<()> {
        let Some(case) = &self.case else { return Ok(()) };
        let last = s.t >= case.time.t_end - self.eps;
        if s.t >= self.next - self.eps || last {
            write(&self.dir.join(format!("step_{:08}.dfc", s.step)), case, s, lp)?;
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
            let s = end.solver;
            write(
                &self.dir.join(format!("step_{:08}.dfc", s.step)),
                case,
                s,
                end.loop_state,
            )?;
        }
        Ok(())
    }
}
