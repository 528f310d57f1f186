//! Builders: turn a case into particles and solver parameters.

use crate::body::fish::Undulation;
use crate::body::naca::Naca;
use crate::body::options::{Coupling, Dof, ThinBodyLayout};
use crate::body::{column, fill_columns, Body, BodyForce, Inertia};
use crate::case::BodyCfg;
use crate::case::{
    err, Case, CaseError, Derived, Flow, LoadError, NearBodyForm, Shape, Side, TensileSwitch, WallCondition,
};
use crate::domain::Domain;
use crate::exact::TaylorGreen;
use crate::kernel::WendlandC2;
use crate::particles::{Kind, Particles};
use crate::scheme::{Params, Solver};
use crate::terms::eos::LinearEos;
use crate::terms::shifting::Sun2017;
use crate::V2;
use rand::{Rng, SeedableRng};
use std::f64::consts::PI;

pub fn domain(case: &Case) -> Domain {
    Domain {
        min: V2::new(case.domain.min[0], case.domain.min[1]),
        max: V2::new(case.domain.max[0], case.domain.max[1]),
        periodic: case.domain.periodic,
    }
}

pub fn params(case: &Case) -> Params {
    let Derived { dx, h, .. } = case.derived();
    let kernel = WendlandC2::new(h);
    let s = &case.scheme;
    Params {
        kernel,
        eos: LinearEos {
            c0: case.c0(),
            rho0: case.fluid.rho0,
            p_b: case.fluid.background_pressure,
        },
        nu: case.fluid.nu,
        gravity: V2::new(case.fluid.gravity[0], case.fluid.gravity[1]),
        diffusion: s.diffusion.kind,
        delta: s.diffusion.delta,
        shifting: s.shifting.kind,
        sun: Sun2017 {
            r: s.shifting.r,
            n: s.shifting.n,
            w_dx: kernel.w(dx),
        },
        max_shift: s.shifting.max_shift * dx,
        shift_correction: s.shifting.correction,
        detector: s.surface_detector,
        tensile_switch: s.tensile_switch == TensileSwitch::Interior,
        ghost_lattice_volume: case.initial.equilibrium,
        near_body_difference: s.near_body_form == NearBodyForm::Difference,
        dx,
        h,
        skin: case.discretisation.skin * h,
        cfl: case.cfl(),
        integrator: case.time.integrator,
        closed: [
            [case.has_wall(Side::Left), case.has_wall(Side::Right)],
            [case.has_wall(Side::Bottom), case.has_wall(Side::Top)],
        ],
        absorbing_layer: case.domain.absorbing_layer,
    }
}

/// The exact Taylor–Green solution of the case, if its initial flow is one.
pub fn taylor_green(case: &Case) -> Option<TaylorGreen> {
    (case.initial.flow == Flow::TaylorGreen).then(|| TaylorGreen {
        u0: case.initial.u0,
        length: case.domain.max[0] - case.domain.min[0],
        origin: V2::new(case.domain.min[0], case.domain.min[1]),
        nu: case.fluid.nu,
        rho0: case.fluid.rho0,
    })
}

/// The particles of a case and its bodies: fluid (minus what lies inside a body's outline or
/// within `discretisation.body_clearance` of it), then wall ghosts, then each body's ghosts.
pub fn particles_and_bodies(case: &Case) -> (Particles, Vec<Body>) {
    let fluid = fluid_particles(case);
    let dx = case.discretisation.dx;
    let mut bodies: Vec<Body> = case
        .bodies
        .iter()
        .map(|b| body(b, case.fluid.rho0, dx, case.derived().support))
        .collect();
    let mut parts = Particles::default();
    let ghosts: Vec<Vec<(V2, V2, V2)>> = bodies
        .iter()
        .map(|b| (0..b.mat.len()).map(|k| b.ghost(k, 0.0)).collect())
        .collect();
    let clearance = case.discretisation.body_clearance * dx;
    // The outlines, only for a clearance (with none, "outside the outline" is the whole test).
    let outlines: Vec<Vec<V2>> = bodies
        .iter()
        .map(|b| {
            if clearance > 0.0 {
                b.outline(0.0, 400)
            } else {
                Vec::new()
            }
        })
        .collect();
    for i in 0..fluid.len() {
        let x = fluid.x[i];
        let clear = bodies.iter().zip(&outlines).all(|(b, outline)| {
            let q = b.to_body(x);
            let (lo, hi) = b.frame_box(dx + clearance);
            if q.x < lo.x || q.x > hi.x || q.y < lo.y || q.y > hi.y {
                return true;
            }
            let inside = (0.0..=b.length).contains(&q.x) && (q.y - b.midline(q.x, 0.0)).abs() < b.half_thickness(q.x);
            !inside && outline.windows(2).all(|w| segment_distance(x, w[0], w[1]) >= clearance)
        });
        if clear {
            parts.push(Kind::Fluid, x, fluid.u[i], fluid.rho[i], fluid.p[i], fluid.m[i]);
        }
    }
    add_walls(case, &mut parts);
    for (b, body) in bodies.iter_mut().enumerate() {
        body.first = parts.len();
        for &(x, u, _) in &ghosts[b] {
            parts.push(Kind::Body, x, u, case.fluid.rho0, 0.0, case.fluid.rho0 * dx * dx);
            let i = parts.len() - 1;
            parts.body[i] = b as u16;
            parts.no_slip[i] = body.no_slip;
        }
    }
    (parts, bodies)
}

/// The fluid lattice of the case's blocks, before bodies are cut out of it.
fn fluid_particles(case: &Case) -> Particles {
    let dx = case.discretisation.dx;
    let dom = domain(case);
    let eos = params(case).eos;
    let tg = taylor_green(case);
    let a = case.initial.perturb;
    let mut rng = rand::rngs::StdRng::seed_from_u64(case.initial.seed);
    let mut parts = Particles::default();
    let g = V2::new(case.fluid.gravity[0], case.fluid.gravity[1]);
    for blk in case.fluid_blocks() {
        let nx = ((blk[2] - blk[0]) / dx).round().max(1.0) as usize;
        let ny = ((blk[3] - blk[1]) / dx).round().max(1.0) as usize;
        let top = blk[3];
        for iy in 0..ny {
            for ix in 0..nx {
                let mut x = V2::new(blk[0] + (ix as f64 + 0.5) * dx, blk[1] + (iy as f64 + 0.5) * dx);
                if a > 0.0 {
                    x.x += rng.gen_range(-a..=a) * dx;
                    x.y += rng.gen_range(-a..=a) * dx;
                }
                let x = dom.wrap(x);
                let (u, p) = match &tg {
                    Some(tg) => (tg.velocity(x, 0.0), tg.pressure(x, 0.0)),
                    // Hydrostatic pressure below the block's top under gravity −g ŷ.
                    // At rest under gravity −g ŷ, at depth z below the block's top: ρ0 g z, or
                    // with `initial.equilibrium` the hydrostatics of eq. 1's fluid, dp/dz = ρ(p) g,
                    // p − p_b = ρ0 c0² (e^{gz/c0²} − 1) (model.md, "Initial state").
                    None => {
                        let depth = (top - x.y).max(0.0);
                        if case.initial.equilibrium {
                            let c2 = eos.c0 * eos.c0;
                            (V2::zeros(), case.fluid.rho0 * c2 * ((-g.y) * depth / c2).exp_m1())
                        } else {
                            (V2::zeros(), case.fluid.rho0 * (-g.y) * depth)
                        }
                    }
                };
                // Gauge pressure plus the background (`fluid.background_pressure`).
                let p = p + eos.p_b;
                let rho = eos.density(p);
                // With `initial.equilibrium` m = ρ Δx², each particle's volume its lattice cell
                // (model.md, "Initial state"); else m = ρ0 Δx².
                let m = if case.initial.equilibrium { rho } else { case.fluid.rho0 } * dx * dx;
                parts.push(Kind::Fluid, x, u, rho, p, m);
            }
        }
    }
    parts
}

/// Layers of ghost particles behind a wall: enough to fill the kernel support 2h.
pub fn wall_layers(case: &Case) -> usize {
    case.derived().layers
}

/// Append the fixed ghost particles of the case's walls (model.md eq. 19) on lattices of
/// spacing Δx aligned with each wall face, `wall_layers` deep. Left and right walls own the
/// corners they share with a bottom or top wall.
pub fn add_walls(case: &Case, parts: &mut Particles) {
    let dx = case.discretisation.dx;
    let nl = wall_layers(case) as i64;
    let d = &case.domain;
    let m = case.fluid.rho0 * dx * dx;
    let count = |lo: f64, hi: f64| (((hi - lo) / dx) - 1e-9).ceil().max(0.0) as i64;
    let nx = count(d.min[0], d.max[0]);
    let ny = count(d.min[1], d.max[1]);
    for w in &case.walls {
        let no_slip = w.condition == WallCondition::NoSlip;
        let mut pts = Vec::new();
        match w.side {
            Side::Left | Side::Right => {
                let j0 = if case.has_wall(Side::Bottom) { -nl } else { 0 };
                let j1 = if case.has_wall(Side::Top) { ny + nl } else { ny };
                for k in 0..nl {
                    let x = if w.side == Side::Left {
                        d.min[0] - (k as f64 + 0.5) * dx
                    } else {
                        d.max[0] + (k as f64 + 0.5) * dx
                    };
                    for j in j0..j1 {
                        let y = if j < 0 {
                            d.min[1] + (j as f64 + 0.5) * dx
                        } else if j >= ny {
                            d.max[1] + ((j - ny) as f64 + 0.5) * dx
                        } else {
                            d.min[1] + (j as f64 + 0.5) * dx
                        };
                        pts.push(V2::new(x, y));
                    }
                }
            }
            Side::Bottom | Side::Top => {
                for k in 0..nl {
                    let y = if w.side == Side::Bottom {
                        d.min[1] - (k as f64 + 0.5) * dx
                    } else {
                        d.max[1] + (k as f64 + 0.5) * dx
                    };
                    for i in 0..nx {
                        pts.push(V2::new(d.min[0] + (i as f64 + 0.5) * dx, y));
                    }
                }
            }
        }
        for x in pts {
            parts.push(Kind::Wall, x, V2::zeros(), case.fluid.rho0, 0.0, m);
            let i = parts.len() - 1;
            parts.no_slip[i] = no_slip;
        }
    }
}

/// Distance from p to the segment a–b (m).
fn segment_distance(p: V2, a: V2, b: V2) -> f64 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

/// Build the solver of a case.
pub fn build(case: &Case) -> Solver {
    let (parts, bodies) = particles_and_bodies(case);
    Solver::with_bodies(params(case), domain(case), parts, bodies)
}

/// The checks that need a built body, after the schema's (`Case::validate`): each body's swept
/// box, with the kernel support round it, must stay off the walls and inside the domain.
pub fn check(case: &Case) -> Result<(), CaseError> {
    let d = &case.domain;
    let dx = case.discretisation.dx;
    let support = case.derived().support;
    // Series columns must be unique: a probe may not take a built-in column's name.
    let columns = crate::diagnostics::columns_of(case);
    for (p, probe) in case.diagnostics.probes.iter().enumerate() {
        if columns.iter().filter(|c| c.name == probe.name).count() > 1 {
            return Err(err(
                &format!("diagnostics.probes[{p}].name"),
                format!("{:?}", probe.name),
                "is already a series column (docs/outputs.md lists them)",
            ));
        }
    }
    let built: Vec<Body> = case
        .bodies
        .iter()
        .map(|c| self::body(c, case.fluid.rho0, dx, support))
        .collect();
    // Two bodies must not overlap at the start: a ghost inside its own outline may not lie in
    // another's.
    for (a, ba) in built.iter().enumerate() {
        for (b, bb) in built.iter().enumerate().take(a) {
            let inside = (0..ba.mat.len())
                .map(|k| ba.ghost(k, 0.0).0)
                .find(|&x| ba.contains(x, 0.0) && bb.contains(x, 0.0));
            if let Some(x) = inside {
                return Err(err(
                    &format!("bodies[{a}].head"),
                    format!("{:?}", case.bodies[a].head),
                    &format!(
                        "body `{}` overlaps body `{}` (bodies[{b}]) at ({:.4}, {:.4}) m: bodies must start apart",
                        ba.name, bb.name, x.x, x.y
                    ),
                ));
            }
        }
    }
    for (b, body) in case.bodies.iter().enumerate() {
        let f = |k: &str| format!("bodies[{b}].{k}");
        // The body's swept box, with the kernel support around it, must stay off the walls.
        let (lo, hi) = built[b].bounding_box(0.0);
        for k in 0..2 {
            let wall_lo = case.has_wall([Side::Left, Side::Bottom][k]);
            let wall_hi = case.has_wall([Side::Right, Side::Top][k]);
            // A plate may reach into a wall by up to the kernel support (a partition across a
            // channel, sealed at both ends); any other body keeps the support clear of walls.
            let margin = if body.shape == Shape::Plate { -support } else { support };
            if (wall_lo && lo[k] < d.min[k] + margin - 1e-9) || (wall_hi && hi[k] > d.max[k] - margin + 1e-9) {
                return Err(err(
                    &f("head"),
                    format!("{:?}", body.head),
                    &format!(
                        "the body ({:?}–{:?} m) overlaps a wall or comes within the kernel support {support} m of it",
                        [lo[0], lo[1]],
                        [hi[0], hi[1]]
                    ),
                ));
            }
            let reach = if body.shape == Shape::Plate { support } else { 0.0 };
            if (!wall_lo && lo[k] < d.min[k] - 1e-9)
                || (!wall_hi && hi[k] > d.max[k] + 1e-9)
                || lo[k] < d.min[k] - reach - 1e-9
                || hi[k] > d.max[k] + reach + 1e-9
            {
                return Err(err(
                    &f("head"),
                    format!("{:?}", body.head),
                    &format!(
                        "the body ({:?}–{:?} m) must lie inside the domain {:?}–{:?} (m)",
                        [lo[0], lo[1]],
                        [hi[0], hi[1]],
                        d.min,
                        d.max
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Read, override and validate a case (`Case::load`), then make the checks that need built
/// bodies (`check`): what the command line runs before anything is written.
pub fn load(path: &std::path::Path, sets: &[String]) -> Result<Case, LoadError> {
    let case = Case::load(path, sets)?;
    check(&case)?;
    Ok(case)
}

/// As `load`, from text; `origin` names it in messages.
pub fn from_toml(text: &str, origin: &str, sets: &[String]) -> Result<Case, LoadError> {
    let case = Case::from_toml(text, origin, sets)?;
    check(&case)?;
    Ok(case)
}

/// Stations s (m) of the ghost columns of a cut body's part aft of `x_cut`: from the first fill
/// column at or aft of `x_cut` (the fill's lattice s = (i + ½)Δx, so the two parts join at one
/// spacing) to the tail tip s = L itself, evenly spaced as near Δx as fits, so that ghosts
/// reach the tip at every resolution. Empty when `x_cut` ≥ L (no cut).
pub fn cut_columns(x_cut: f64, l: f64, dx: f64) -> Vec<f64> {
    if x_cut >= l {
        return Vec::new();
    }
    let s0 = ((x_cut / dx - 0.5).ceil().max(0.0) + 0.5) * dx;
    if l - s0 <= 0.25 * dx {
        return vec![s0.min(l)];
    }
    let m = ((l - s0) / dx).round().max(1.0) as usize;
    (0..=m).map(|j| s0 + (l - s0) * j as f64 / m as f64).collect()
}

/// The body of a case entry, with its ghosts' material points on a lattice of spacing `dx`
/// (not yet placed in the particle arrays: `first` is set by the caller).
pub fn body(c: &BodyCfg, rho0: f64, dx: f64, support: f64) -> Body {
    let l = c.length;
    let (naca, plate_half) = match c.shape {
        Shape::Naca0012 => (Some(Naca::naca0012(l, c.trailing_edge)), 0.0),
        Shape::Plate => (None, 0.5 * c.thickness.unwrap_or(dx)),
    };
    let area = match &naca {
        Some(n) => n.area_and_centroid().0,
        None => 2.0 * plate_half * l,
    };
    let undulation = c.undulation.as_ref().map(|u| Undulation {
        length: l,
        period: u.period,
        wavelength: u.wavelength * l,
        h_max: u.h_max * l,
        t0: u.t0.unwrap_or(u.period),
    });
    let pts: Vec<(f64, f64)> = match &naca {
        Some(n) => n.fill(dx),
        None => fill_columns(l, dx, |_| plate_half),
    };
    let half = |x: f64| match &naca {
        Some(n) => n.half_thickness(x),
        None => plate_half,
    };
    // Where the cut starts: the given fraction of L; by default the thickest section (0.30 L
    // for NACA0012, the head of a plate), with `kernel` layout the first section aft of it
    // thinner than the kernel support 2h (so it moves with Δx), with `fixed` the thickest
    // section itself at every resolution. Ahead of the thickest section the round nose must not
    // be cut.
    let fixed = c.thin_body_layout == ThinBodyLayout::Fixed;
    let thickest = naca.as_ref().map_or(0.0, |n| n.thickest());
    let x_cut = match (c.thin_body_cut, c.thin_body_cut_from) {
        (false, _) => l,
        (true, Some(f)) => f * l,
        (true, None) if fixed => thickest,
        (true, None) => {
            let m = 2000;
            (0..=m)
                .map(|k| l * k as f64 / m as f64)
                .find(|&x| x >= thickest && 2.0 * half(x) < support)
                .unwrap_or(l)
        }
    };
    // Ghosts: ahead of x_cut the fill of the outline, seen from both sides; from x_cut aft
    // each side has its own `layers` of ghosts, stacked from its face of the outline inwards
    // (through the midline and beyond the other face where the body is thinner than the
    // kernel), and seen only by the fluid on that side: each side keeps a full kernel
    // support and the pressure jump across the body.
    let layers = (support / dx - 1e-9).ceil().max(1.0) as usize;
    let x_cut_end = if x_cut < l {
        c.thin_body_cut_to.map_or(l, |f| f * l)
    } else {
        l
    };
    let mut mat = Vec::with_capacity(pts.len());
    let mut side = Vec::with_capacity(pts.len());
    for &(s, n) in &pts {
        if s < x_cut {
            mat.push(V2::new(s, n));
            side.push(0);
        }
    }
    let stations = if fixed {
        cut_columns(x_cut, l, dx)
    } else {
        (0..(l / dx).ceil() as usize)
            .map(|i| (i as f64 + 0.5) * dx)
            .filter(|&s| s >= x_cut)
            .collect()
    };
    for s in stations {
        let yt = half(s);
        if fixed && s >= l {
            // The tip: one ghost on the midline, seen from both sides (no pressure jump at a
            // sharp trailing edge) and by the fluid behind the tail.
            mat.push(V2::new(s, 0.0));
            side.push(0);
            continue;
        }
        if s > x_cut_end {
            // Aft of the cut's end: the column's fill, at least one ghost on the midline,
            // seen from both sides (so the pressure jump falls to zero there).
            for (s, n) in column(s, ((2.0 * yt / dx).round() as usize).max(1), dx) {
                mat.push(V2::new(s, n));
                side.push(0);
            }
            continue;
        }
        for sd in [1i8, -1] {
            for k in 0..layers {
                mat.push(V2::new(s, sd as f64 * (yt - (k as f64 + 0.5) * dx)));
                side.push(sd);
            }
        }
    }
    let dm = dx.min(l / 100.0);
    let mass_pts: Vec<V2> = match &naca {
        Some(n) => n.fill(dm),
        None => fill_columns(l, dm, |_| plate_half),
    }
    .into_iter()
    .map(|(s, n)| V2::new(s, n))
    .collect();
    let x0 = V2::new(c.head[0], c.head[1]);
    let mut b = Body {
        name: c.name.clone(),
        length: l,
        naca,
        plate_half,
        undulation,
        phi: c.heading.to_radians() + PI,
        rot: (c.heading.to_radians() + PI).sin_cos(),
        omega: 0.0,
        alpha: 0.0,
        free: [
            c.free.contains(&Dof::X),
            c.free.contains(&Dof::Y),
            c.free.contains(&Dof::Yaw),
        ],
        rc: x0,
        vc: V2::zeros(),
        ac: V2::zeros(),
        rc0: x0,
        mass_pts,
        inertia: Inertia::default(),
        velocity: V2::new(c.velocity[0], c.velocity[1]),
        ramp: c.ramp,
        x0,
        mass: c.mass.unwrap_or(rho0 * area),
        area,
        no_slip: c.condition == WallCondition::NoSlip,
        x_cut,
        x_cut_end,
        tail_ghosts: c.tail_ghosts,
        fade: c.thin_body_fade * dx,
        x: x0,
        v: V2::zeros(),
        a: V2::zeros(),
        first: 0,
        mat,
        side,
        force: BodyForce::default(),
        step_force: BodyForce::default(),
        centroid: x0,
        coupling: c
            .coupling
            .unwrap_or(if c.free.contains(&Dof::Y) || c.free.contains(&Dof::Yaw) {
                Coupling::Implicit
            } else {
                Coupling::Explicit
            }),
        jac: [[0.0; 3]; 3],
        pressure_reference: c.pressure_reference,
        pressure_form: c.pressure_form,
    };
    b.inertia = b.inertia_at(0.0);
    b.rc0 = b.x0 + b.to_lab_vec(b.inertia.qc[0]);
    b.rc = b.rc0;
    b.prescribe(0.0);
    b.sync(0.0);
    b
}
