//! Frames: what the solver hands to its sinks at each output time. Plain data (f32 for what is
//! drawn), so the solver does not depend on any viewer.

use crate::diagnostics::Column;
use crate::scheme::Solver;
use std::sync::Arc;

/// Per-particle fluid data of one frame, in particle-id order.
#[derive(Clone, Debug, Default)]
pub struct FluidFrame {
    /// Positions (m).
    pub positions: Vec<[f32; 2]>,
    /// Pressure (Pa).
    pub pressure: Vec<f32>,
    /// Vorticity ω_z (1/s).
    pub vorticity: Vec<f32>,
    /// λ (–).
    pub lambda: Vec<f32>,
    /// Surface class id (0 interior, 1 near surface, 2 free surface).
    pub class: Vec<u8>,
    /// |u| (m/s).
    pub speed: Vec<f32>,
    /// Outward normals of free- and near-surface particles: (origin, unit vector).
    pub normals: Vec<([f32; 2], [f32; 2])>,
}

/// A body in one frame.
#[derive(Clone, Debug, Default)]
pub struct BodyFrame {
    pub name: String,
    /// The closed, deformed outline (m).
    pub outline: Vec<[f32; 2]>,
    /// Ghost particle positions (m).
    pub particles: Vec<[f32; 2]>,
}

/// One output frame.
#[derive(Clone, Debug)]
pub struct Frame {
    pub step: u64,
    /// Simulated time (s).
    pub t: f64,
    /// The series row, in the order of `RunInfo::columns`.
    pub row: Vec<f64>,
    pub fluid: FluidFrame,
    pub bodies: Vec<BodyFrame>,
    /// Messages for `/log` (warnings, diagnostics).
    pub log: Vec<String>,
}

/// What every sink gets once, before the first frame.
#[derive(Clone, Debug)]
pub struct RunInfo {
    pub case_name: String,
    /// The resolved case (TOML).
    pub case_toml: String,
    pub columns: Vec<Column>,
    /// Fixed wall particles (m).
    pub walls: Vec<[f32; 2]>,
    /// Pressure probes: (name, [at] for a point probe or [at, to] for a segment sensor (m)).
    pub probes: Vec<(String, Vec<[f32; 2]>)>,
    /// Initial spacing Δx (m): points are drawn with radius Δx/2.
    pub dx: f32,
    /// Colour ranges fixed for the run: pressure [min, max] (Pa), vorticity ±max (1/s).
    pub pressure_range: [f32; 2],
    pub vorticity_max: f32,
    /// Whether the case has a free surface (normals are drawn).
    pub free_surface: bool,
    /// Domain box (m) for the view bounds.
    pub domain: [[f32; 2]; 2],
}

/// Build a frame from the solver (after `Solver::surface`, so λ, classes and L are current).
pub fn capture(s: &Solver, row: Vec<f64>, log: Vec<String>) -> Frame {
    let nf = s.parts.n_fluid;
    let w = s.vorticity();
    // Particle-id order: ids of fluid particles are 0..nf.
    let mut order = vec![0usize; nf];
    for i in 0..nf {
        order[s.parts.id[i] as usize] = i;
    }
    let mut f = FluidFrame {
        positions: Vec::with_capacity(nf),
        pressure: Vec::with_capacity(nf),
        vorticity: Vec::with_capacity(nf),
        lambda: Vec::with_capacity(nf),
        class: Vec::with_capacity(nf),
        speed: Vec::with_capacity(nf),
        normals: Vec::new(),
    };
    for &i in &order {
        let x = s.parts.x[i];
        f.positions.push([x.x as f32, x.y as f32]);
        f.pressure.push(s.parts.p[i] as f32);
        f.vorticity.push(w[i] as f32);
        f.lambda.push(s.parts.lambda[i] as f32);
        let c = s.parts.class[i] as u8;
        f.class.push(c);
        f.speed.push(s.parts.u[i].norm() as f32);
        let n = s.parts.normal[i];
        if c != 0 && n.norm() > 0.0 {
            f.normals.push(([x.x as f32, x.y as f32], [n.x as f32, n.y as f32]));
        }
    }
    let p32 = |x: crate::V2| [x.x as f32, x.y as f32];
    let bodies = s
        .bodies
        .iter()
        .map(|b| BodyFrame {
            name: b.name.clone(),
            outline: b.outline(s.t, 60).into_iter().map(p32).collect(),
            particles: b.range().map(|i| p32(s.parts.x[i])).collect(),
        })
        .collect();
    Frame {
        step: s.step,
        t: s.t,
        row,
        fluid: f,
        bodies,
        log,
    }
}

/// A consumer of frames. `finish` is called once, whatever the ending, and must leave what it
/// wrote readable.
pub trait Sink {
    fn start(&mut self, info: &RunInfo);
    fn frame(&mut self, frame: &Arc<Frame>);
    fn finish(&mut self, ending: &str);
}
