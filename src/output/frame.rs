//! Frames: what a viewer sink takes from the solver at each output time. Plain data (f32 for
//! what is drawn), so the solver does not depend on any viewer.

use crate::case::Case;
use crate::diagnostics::{self, Column};
use crate::scheme::Solver;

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
    /// Refinement level of each particle (0 the case's Δx, k at Δx/2^k); empty without
    /// refinement.
    pub level: Vec<u8>,
}

/// A body in one frame.
#[derive(Clone, Debug, Default)]
pub struct BodyFrame {
    pub name: String,
    /// The closed, deformed outline (m).
    pub outline: Vec<[f32; 2]>,
    /// Ghost particle positions (m).
    pub particles: Vec<[f32; 2]>,
    /// The box round the body and its near wake, [lower-left, upper-right] (m): the outline's
    /// bounding box, stretched `FOLLOW_WAKE` L downstream and widened by `FOLLOW_MARGIN` L each
    /// way. The view that follows the body shows the fluid inside it (`BodyFrame::follows`).
    pub follow_box: [[f32; 2]; 2],
}

impl BodyFrame {
    /// Whether a point lies in the following view's box.
    pub fn follows(&self, p: &[f32; 2]) -> bool {
        let [lo, hi] = self.follow_box;
        p[0] >= lo[0] && p[0] <= hi[0] && p[1] >= lo[1] && p[1] <= hi[1]
    }
}

/// Margin of the following view's box round the body and its near wake (× body length).
pub const FOLLOW_MARGIN: f64 = 0.3;
/// How far behind the tail the following view's box reaches (× body length).
pub const FOLLOW_WAKE: f64 = 1.0;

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
    /// Whether a side of the domain is neither periodic nor a wall: the fluid has a free
    /// surface there (then each body gets a following view of the classes).
    pub open_side: bool,
    /// Domain box (m) for the view bounds.
    pub domain: [[f32; 2]; 2],
}

impl RunInfo {
    /// Colour ranges from the first frame, with floors for a fluid at rest (ρ0 U_ref² for p,
    /// U_ref/L_ref for ω, U_ref/(5Δx) with bodies) so colours mean something from the start.
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN range must take the fallback
    pub fn new(case: &Case, s: &Solver, first: &Frame) -> RunInfo {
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
            open_side: {
                use crate::case::Side;
                let walled = |side: Side| case.walls.iter().any(|w| w.side == side);
                let [px, py] = case.domain.periodic;
                let closed_x = px || (walled(Side::Left) && walled(Side::Right));
                let closed_y = py || (walled(Side::Bottom) && walled(Side::Top));
                !(closed_x && closed_y)
            },
            domain: [
                [case.domain.min[0] as f32, case.domain.min[1] as f32],
                [case.domain.max[0] as f32, case.domain.max[1] as f32],
            ],
        }
    }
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
        level: Vec::new(),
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
        if let Some(v) = &s.shown {
            f.level.push(v.level[i]);
        }
    }
    let p32 = |x: crate::V2| [x.x as f32, x.y as f32];
    let bodies = s
        .bodies
        .iter()
        .map(|b| {
            let outline = b.outline(s.t, 60);
            // The box: the outline's, and the same moved one wake length along the body's axis
            // from head to tail (φ), widened by the margin.
            let (mut lo, mut hi) = (crate::V2::repeat(f64::INFINITY), crate::V2::repeat(f64::NEG_INFINITY));
            let wake = crate::V2::new(b.phi.cos(), b.phi.sin()) * (FOLLOW_WAKE * b.length);
            for p in outline.iter().flat_map(|&p| [p, p + wake]) {
                lo = lo.inf(&p);
                hi = hi.sup(&p);
            }
            let m = crate::V2::repeat(FOLLOW_MARGIN * b.length);
            let (lo, hi) = (lo - m, hi + m);
            let follow_box = [[lo.x as f32, lo.y as f32], [hi.x as f32, hi.y as f32]];
            BodyFrame {
                name: b.name.clone(),
                outline: outline.into_iter().map(p32).collect(),
                particles: b.range().map(|i| p32(s.parts.x[i])).collect(),
                follow_box,
            }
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
