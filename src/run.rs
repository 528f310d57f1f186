//! Drive a case from t = 0 to t_end: build, step, sample at output times, feed the sinks, and
//! leave a readable run directory whatever happens (blow-up, Ctrl-C).

use crate::case::Case;
use crate::checkpoint::LoopState;
use crate::diagnostics::{self, Column};
use crate::frame::{self, RunInfo, Sink};
use crate::integrator::{self, BlowUp};
use crate::scheme::Solver;
use crate::series::SeriesWriter;
use crate::setup;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Set by the Ctrl-C handler; the run loop stops cleanly at the next step.
pub static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Ending {
    Completed,
    Interrupted,
    BlowUp(String),
}

/// What a run produced.
#[derive(Debug, Clone)]
pub struct Summary {
    pub columns: Vec<Column>,
    pub rows: Vec<Vec<f64>>,
    pub ending: Ending,
    pub steps: u64,
    pub n_fluid: usize,
    pub wall_seconds: f64,
    /// Fluid particle-steps per second of wall time.
    pub particle_steps_per_second: f64,
}

impl Summary {
    /// Value of a column in the last row.
    pub fn last(&self, name: &str) -> Option<f64> {
        let k = self.columns.iter().position(|c| c.name == name)?;
        self.rows.last().map(|r| r[k])
    }

    /// Value of a column at the row closest to time t.
    pub fn at(&self, name: &str, t: f64) -> Option<f64> {
        let k = self.columns.iter().position(|c| c.name == name)?;
        self.rows
            .iter()
            .min_by(|a, b| (a[0] - t).abs().total_cmp(&(b[0] - t).abs()))
            .map(|r| r[k])
    }
}

/// Options of one run.
#[derive(Debug, Clone)]
pub struct Options {
    /// Output directory; nothing is written when None (tests).
    pub out_dir: Option<PathBuf>,
    /// Show progress on stderr.
    pub progress: bool,
    /// Stop after this many steps (tests); None = run to t_end.
    pub max_steps: Option<u64>,
}

/// Derived quantities of a case, for `explain` and run.json.
pub fn derived(case: &Case) -> serde_json::Value {
    let p = setup::params(case);
    let (parts, bodies) = setup::particles_and_bodies(case);
    let bodies: Vec<serde_json::Value> = bodies
        .iter()
        .map(|b| {
            let free: Vec<&str> = [
                b.free[0].then_some("x"),
                b.free[1].then_some("y"),
                b.free[2].then_some("yaw"),
            ]
            .into_iter()
            .flatten()
            .collect();
            json!({
                "name": b.name,
                "area_m2": b.area,
                "mass_kg_per_m": b.mass,
                "inertia_about_centroid_kg_m": b.inertia.ic,
                "ghosts": b.mat.len(),
                "thin_body_cut_from_x_over_l": b.x_cut / b.length,
                "thin_body_cut_to_x_over_l": b.x_cut_end / b.length,
                "tail_ghosts": if b.tail_own_side { "own_side" } else { "hidden" },
                "free": free,
                "coupling": if b.implicit { "implicit" } else { "explicit" },
                "pressure_reference": if b.ambient_reference { "ambient" } else { "none" },
                "pressure_form": if b.sum_form_force { "sum" } else { "fluid" },
                "l_over_dx": b.length / p.dx,
                "tail_peak_to_peak_m": b.undulation.map(|u| 2.0 * u.h_max),
                "tail_beat_frequency_hz": b.undulation.map(|u| 1.0 / u.period),
            })
        })
        .collect();
    let g = p.gravity.norm();
    let tank = closed_tank(case, &p).map(|size| {
        let mut modes = tank_modes(size, p.eos.c0, [6, 6]);
        modes.truncate(6);
        let near: Vec<serde_json::Value> = bodies_forcing(case)
            .map(|(name, f)| {
                let nearest: Vec<serde_json::Value> = (1..=3)
                    .map(|k| {
                        let fk = k as f64 * f;
                        // Every mode up to twice fk (indices m ≤ 4 fk Lx / c0).
                        let upto = |l: f64| (4.0 * fk * l / p.eos.c0).ceil() as u32 + 1;
                        let m = tank_modes(size, p.eos.c0, [upto(size[0]), upto(size[1])])
                            .into_iter()
                            .min_by(|a, b| (a.2 - fk).abs().total_cmp(&(b.2 - fk).abs()))
                            .unwrap();
                        json!({ "harmonic": k, "hz": fk, "nearest_mode": [m.0, m.1], "mode_hz": m.2, "detuning": m.2 / fk - 1.0 })
                    })
                    .collect();
                json!({ "body": name, "tail_beat_harmonics": nearest })
            })
            .collect();
        json!({
            "lowest_hz": modes.iter().map(|m| json!({ "mode": [m.0, m.1], "hz": m.2 })).collect::<Vec<_>>(),
            "bodies": near,
        })
    });
    let (dt, limit) = crate::timestep::stable_dt(p.cfl, p.h, p.eos.c0, case.fluid.u_ref, p.nu, g);
    json!({
        "n_fluid": parts.n_fluid,
        "n_ghost": parts.len() - parts.n_fluid,
        "dx_m": p.dx,
        "h_m": p.h,
        "support_radius_m": p.kernel.support(),
        "c0_m_per_s": p.eos.c0,
        "mach": case.fluid.u_ref / p.eos.c0,
        "reynolds": if p.nu > 0.0 { case.fluid.u_ref * case.l_ref() / p.nu } else { f64::INFINITY },
        "l_ref_m": case.l_ref(),
        "cfl": p.cfl,
        "dt_s": dt,
        "dt_limit": limit.name(),
        "steps_to_t_end": (case.time.t_end / dt).ceil(),
        "output_every_s": case.output_every(),
        "integrator": format!("{:?}", case.time.integrator).to_lowercase(),
        "bodies": bodies,
        "tank_acoustic_modes": tank,
    })
}

/// The size (m) of a case's domain if walls close all four sides (`p.closed`) and it is full of
/// fluid (no gravity, so no free surface): a rigid-walled acoustic box.
pub fn closed_tank(case: &Case, p: &crate::scheme::Params) -> Option<[f64; 2]> {
    let all = p.closed.iter().flatten().all(|&c| c);
    (all && p.gravity == crate::V2::zeros()).then(|| {
        [
            case.domain.max[0] - case.domain.min[0],
            case.domain.max[1] - case.domain.min[1],
        ]
    })
}

/// The acoustic modes (m, n, frequency in Hz), m ≤ max[0], n ≤ max[1], lowest first, of a
/// rigid-walled box of size (Lx, Ly) m filled with fluid of sound speed c0 (m/s):
/// f_mn = (c0/2) √((m/Lx)² + (n/Ly)²), (m, n) ≠ (0, 0). A weakly compressible tank rings in
/// these; a swimmer whose tail-beat frequency (or a harmonic) lies near one drives a standing sound wave across the tank that
/// the incompressible fish it models would not feel (README "The tank rings").
pub fn tank_modes(size: [f64; 2], c0: f64, max: [u32; 2]) -> Vec<(u32, u32, f64)> {
    let mut v = Vec::new();
    for m in 0..=max[0] {
        for n in 0..=max[1] {
            if m + n > 0 {
                let f = 0.5 * c0 * ((m as f64 / size[0]).powi(2) + (n as f64 / size[1]).powi(2)).sqrt();
                v.push((m, n, f));
            }
        }
    }
    v.sort_by(|a, b| a.2.total_cmp(&b.2));
    v
}

/// (name, tail-beat frequency in Hz) of each undulating body.
fn bodies_forcing(case: &Case) -> impl Iterator<Item = (String, f64)> + '_ {
    case.bodies
        .iter()
        .filter_map(|b| b.undulation.as_ref().map(|u| (b.name.clone(), 1.0 / u.period)))
}

fn git_revision() -> Option<String> {
    let out = std::process::Command::new("git")
        .args(["-C", env!("CARGO_MANIFEST_DIR"), "rev-parse", "HEAD"])
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn write_run_json(dir: &Path, case: &Case, summary: Option<&Summary>) -> std::io::Result<()> {
    let mut v = json!({
        "deltafish_version": crate::VERSION,
        "git_revision": git_revision(),
        "threads": rayon::current_num_threads(),
        "case": case.name,
        "derived": derived(case),
    });
    if let Some(s) = summary {
        v["ending"] = json!(match &s.ending {
            Ending::Completed => "completed".to_string(),
            Ending::Interrupted => "interrupted".to_string(),
            Ending::BlowUp(m) => format!("blow-up: {m}"),
        });
        v["steps"] = json!(s.steps);
        v["wall_seconds"] = json!(s.wall_seconds);
        v["particle_steps_per_second"] = json!(s.particle_steps_per_second);
        v["rows"] = json!(s.rows.len());
    }
    std::fs::write(dir.join("run.json"), serde_json::to_string_pretty(&v).unwrap() + "\n")
}

/// Build the solver of a case.
pub fn build(case: &Case) -> Solver {
    let (parts, bodies) = setup::particles_and_bodies(case);
    Solver::with_bodies(setup::params(case), setup::domain(case), parts, bodies)
}

/// Run a case to t_end (or `max_steps`), sampling every `output.every`.
pub fn run(case: &Case, opts: &Options) -> std::io::Result<Summary> {
    run_with(case, opts, &mut [])
}

/// Colour ranges from the first frame, with floors for a fluid at rest (ρ0 U_ref² for p,
/// U_ref/L_ref for ω, U_ref/(5Δx) with bodies) so colours mean something from the start.
#[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN range must take the fallback
fn run_info(case: &Case, s: &Solver, first: &crate::frame::Frame) -> RunInfo {
    let f = &first.fluid;
    let (mut p0, mut p1) = f
        .pressure
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &p| (a.min(p), b.max(p)));
    let floor = (case.fluid.rho0 * case.fluid.u_ref * case.fluid.u_ref) as f32;
    if !(p1 - p0 > 1e-3 * floor) {
        p0 = -floor;
        p1 = floor;
    }
    // A swimmer starts from rest and sheds vorticity of order U/δ, δ a few Δx: floor the range
    // there, not at U_ref/L_ref, or the wake is one saturated colour.
    let w_floor = if case.bodies.is_empty() {
        case.fluid.u_ref / case.l_ref()
    } else {
        case.fluid.u_ref / (5.0 * case.discretisation.dx)
    };
    let wmax = f
        .vorticity
        .iter()
        .fold(0.0f32, |m, w| m.max(w.abs()))
        .max(w_floor as f32);
    let nf = s.parts.n_fluid;
    let walls = (nf..s.parts.len())
        .filter(|&i| s.parts.kind[i] == crate::particles::Kind::Wall)
        .map(|i| [s.parts.x[i].x as f32, s.parts.x[i].y as f32])
        .collect();
    RunInfo {
        case_name: case.name.clone(),
        case_toml: case.to_toml(),
        columns: diagnostics::columns_of(case),
        walls,
        probes: case
            .diagnostics
            .probes
            .iter()
            .map(|p| {
                let ends = std::iter::once(p.at).chain(p.to);
                (p.name.clone(), ends.map(|x| [x[0] as f32, x[1] as f32]).collect())
            })
            .collect(),
        dx: case.discretisation.dx as f32,
        pressure_range: [p0, p1],
        vorticity_max: wmax,
        free_surface: !(case.domain.periodic[0] && case.domain.periodic[1]),
        domain: [
            [case.domain.min[0] as f32, case.domain.min[1] as f32],
            [case.domain.max[0] as f32, case.domain.max[1] as f32],
        ],
    }
}

/// As `run`, feeding every output frame to `sinks` (started before the first frame, finished
/// whatever the ending).
pub fn run_with(case: &Case, opts: &Options, sinks: &mut [Box<dyn Sink>]) -> std::io::Result<Summary> {
    run_from(case, opts, sinks, None)
}

/// As `run_with`, from a checkpoint's solver and loop state when `resume` is given: the series
/// files are written again with the rows the checkpoint carries, then the run goes on exactly as
/// the one that wrote it would have.
pub fn run_from(
    case: &Case,
    opts: &Options,
    sinks: &mut [Box<dyn Sink>],
    resume: Option<(Solver, LoopState)>,
) -> std::io::Result<Summary> {
    let resuming = resume.is_some();
    let (mut solver, mut lp) = match resume {
        Some(r) => r,
        None => {
            let s = build(case);
            let ke0 = diagnostics::kinetic_energy(&s);
            (
                s,
                LoopState {
                    next_output: 0,
                    ke0,
                    ..Default::default()
                },
            )
        }
    };
    let columns = diagnostics::columns_of(case);
    let mut writer = match &opts.out_dir {
        Some(dir) => {
            std::fs::create_dir_all(dir)?;
            std::fs::write(dir.join("case.toml"), case.to_toml())?;
            write_run_json(dir, case, None)?;
            let mut w = SeriesWriter::create(&dir.join("series.csv"), &columns)?;
            for r in &lp.rows {
                w.row(r)?;
            }
            Some(w)
        }
        None => None,
    };
    // bodies.csv: every step, t, step, dt and each body's columns (forces: the step's mean).
    let body_columns = {
        let mut c = vec![
            Column {
                name: "t".into(),
                unit: "s",
            },
            Column {
                name: "step".into(),
                unit: "-",
            },
            Column {
                name: "dt".into(),
                unit: "s",
            },
        ];
        for b in &case.bodies {
            c.extend(diagnostics::body_columns(&b.name));
        }
        c
    };
    let mut body_writer = match &opts.out_dir {
        Some(dir) if !case.bodies.is_empty() => {
            let mut w = SeriesWriter::create_buffered(&dir.join("bodies.csv"), &body_columns)?;
            for r in &lp.body_rows {
                w.row(r)?;
            }
            w.flush()?;
            Some(w)
        }
        _ => None,
    };
    let checkpoints = match (&opts.out_dir, case.output.checkpoint_every) {
        (Some(dir), Some(every)) => {
            std::fs::create_dir_all(dir.join("checkpoints"))?;
            Some((dir.join("checkpoints"), every))
        }
        _ => None,
    };
    let extras = diagnostics::Extras::of(case, lp.ke0);
    let every = case.output_every();
    let t_end = case.time.t_end;
    let mut started = false;
    let mut clamped_reported = 0u64;
    let mut vtk = match &opts.out_dir {
        Some(dir) if case.output.vtk => {
            let prior: Vec<f64> = lp.rows.iter().map(|r| r[0]).collect();
            Some(crate::vtk::VtkWriter::create(
                dir,
                &prior,
                &crate::vtk::VtkWriter::names(case),
            )?)
        }
        _ => None,
    };
    // Sample at an output time: series row (unless `record` is false: a resumed run's first
    // frame, whose row the checkpoint already holds), ParaView files, frames to the sinks.
    let mut sample_view =
        |s: &Solver, rows: &mut Vec<Vec<f64>>, sinks: &mut [Box<dyn Sink>], record: bool| -> std::io::Result<()> {
            let row = diagnostics::sample_all(s, &extras);
            if let Some(v) = vtk.as_mut() {
                if record {
                    v.frame(s)?;
                }
            }
            if let Some(w) = writer.as_mut() {
                if record {
                    w.row(&row)?;
                }
            }
            if !sinks.is_empty() {
                let mut log = Vec::new();
                if s.clamped_shifts > clamped_reported {
                    log.push(format!(
                        "shifting: {} shift(s) clamped to scheme.max_shift = {} Δx since the last frame",
                        s.clamped_shifts - clamped_reported,
                        case.scheme.max_shift
                    ));
                    clamped_reported = s.clamped_shifts;
                }
                let f = Arc::new(frame::capture(s, row.clone(), log));
                if !started {
                    let info = run_info(case, s, &f);
                    for k in sinks.iter_mut() {
                        k.start(&info);
                    }
                    started = true;
                }
                for k in sinks.iter_mut() {
                    k.frame(&f);
                }
            }
            if record {
                rows.push(row);
            }
            Ok(())
        };
    // The frame shows λ, classes and normals at the current positions (`Solver::output_view`),
    // and leaves the run's own untouched.
    let mut sample =
        |s: &mut Solver, rows: &mut Vec<Vec<f64>>, sinks: &mut [Box<dyn Sink>], record: bool| -> std::io::Result<()> {
            s.output_view(|s| sample_view(s, rows, sinks, record))
        };
    let mut next_checkpoint = match checkpoints {
        Some((_, e)) => ((solver.t / e + 1e-9).floor() + 1.0) * e,
        None => f64::INFINITY,
    };
    if resuming {
        sample(&mut solver, &mut lp.rows, sinks, false)?;
    } else {
        sample(&mut solver, &mut lp.rows, sinks, true)?;
        lp.next_output = 1;
    }
    let start = Instant::now();
    let progress = crate::run::Progress::new(opts.progress, t_end);
    let mut ending = Ending::Completed;
    let eps = 1e-9 * every;
    let steps0 = solver.step;
    while solver.t < t_end - eps {
        if INTERRUPTED.load(Ordering::SeqCst) {
            ending = Ending::Interrupted;
            break;
        }
        if opts.max_steps.is_some_and(|m| solver.step >= m) {
            break;
        }
        let t_out = (lp.next_output as f64 * every).min(t_end);
        match integrator::step(&mut solver, t_out) {
            Ok(()) => {}
            Err(BlowUp { step, t, id, what }) => {
                let msg = format!("numerical blow-up at step {step}, t = {t:.6e} s: particle {id} {what}");
                ending = Ending::BlowUp(msg);
                break;
            }
        }
        if !case.bodies.is_empty() {
            let mut row = vec![solver.t, solver.step as f64, solver.dt];
            for b in &solver.bodies {
                row.extend(diagnostics::body_values(b));
            }
            if let Some(w) = body_writer.as_mut() {
                w.row(&row)?;
            }
            lp.body_rows.push(row);
        }
        if solver.t >= t_out - eps {
            if let Some(w) = body_writer.as_mut() {
                w.flush()?;
            }
            sample(&mut solver, &mut lp.rows, sinks, true)?;
            lp.next_output += 1;
            let last = solver.t >= t_end - eps;
            if let Some((dir, e)) = &checkpoints {
                if solver.t >= next_checkpoint - eps || last {
                    crate::checkpoint::write(&dir.join(format!("step_{:08}.dfc", solver.step)), case, &solver, &lp)?;
                    while next_checkpoint <= solver.t + eps {
                        next_checkpoint += e;
                    }
                }
            }
        }
        progress.update(solver.t, solver.step, start.elapsed().as_secs_f64());
    }
    progress.finish();
    if let Some(w) = body_writer.as_mut() {
        w.flush()?;
    }
    let ending_text = match &ending {
        Ending::Completed => "completed".to_string(),
        Ending::Interrupted => format!("interrupted (Ctrl-C) at t = {:e} s, step {}", solver.t, solver.step),
        Ending::BlowUp(m) => m.clone(),
    };
    for k in sinks.iter_mut() {
        k.finish(&ending_text);
    }
    let wall = start.elapsed().as_secs_f64();
    let steps = solver.step - steps0;
    let summary = Summary {
        columns,
        rows: lp.rows,
        ending,
        steps: solver.step,
        n_fluid: solver.parts.n_fluid,
        wall_seconds: wall,
        particle_steps_per_second: steps as f64 * solver.parts.n_fluid as f64 / wall.max(1e-12),
    };
    if let Some(dir) = &opts.out_dir {
        write_run_json(dir, case, Some(&summary))?;
    }
    Ok(summary)
}

/// Progress on stderr: a bar on a terminal, a plain line every ~10 % otherwise.
pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
    plain: bool,
    t_end: f64,
    next_plain: std::cell::Cell<f64>,
}

impl Progress {
    pub fn new(enabled: bool, t_end: f64) -> Self {
        use std::io::IsTerminal;
        let tty = std::io::stderr().is_terminal();
        let bar = (enabled && tty).then(|| {
            let b = indicatif::ProgressBar::new(1000);
            b.set_style(indicatif::ProgressStyle::with_template("{bar:40} t = {msg} ETA {eta}").unwrap());
            b
        });
        Progress {
            bar,
            plain: enabled && !tty,
            t_end,
            next_plain: std::cell::Cell::new(0.1),
        }
    }

    pub fn update(&self, t: f64, step: u64, wall: f64) {
        let frac = (t / self.t_end).clamp(0.0, 1.0);
        if let Some(b) = &self.bar {
            b.set_position((frac * 1000.0) as u64);
            b.set_message(format!(
                "{t:.4} s / {:.4} s, step {step}, {:.1} steps/s",
                self.t_end,
                step as f64 / wall.max(1e-9)
            ));
        } else if self.plain && frac >= self.next_plain.get() {
            eprintln!(
                "t = {t:.4} s / {:.4} s ({:.0} %), step {step}, {:.1} steps/s, {wall:.1} s",
                self.t_end,
                frac * 100.0,
                step as f64 / wall.max(1e-9)
            );
            self.next_plain.set(self.next_plain.get() + 0.1);
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
