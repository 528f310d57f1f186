//! Builders: turn a case into particles and solver parameters.

use crate::body::Body;
use crate::case::{Case, Flow, NearBodyForm, Side, TensileSwitch, WallCondition};
use crate::domain::Domain;
use crate::exact::TaylorGreen;
use crate::kernel::WendlandC2;
use crate::particles::{Kind, Particles};
use crate::scheme::{Params, Solver};
use crate::terms::eos::LinearEos;
use crate::terms::shifting::Sun2017;
use crate::V2;
use rand::{Rng, SeedableRng};

pub fn domain(case: &Case) -> Domain {
    Domain {
        min: V2::new(case.domain.min[0], case.domain.min[1]),
        max: V2::new(case.domain.max[0], case.domain.max[1]),
        periodic: case.domain.periodic,
    }
}

pub fn params(case: &Case) -> Params {
    let dx = case.discretisation.dx;
    let h = case.discretisation.h_over_dx * dx;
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
        diffusion: s.diffusion,
        delta: s.delta,
        shifting: s.shifting,
        sun: Sun2017 {
            r: s.shift_r,
            n: s.shift_n,
            w_dx: kernel.w(dx),
        },
        max_shift: s.max_shift * dx,
        shift_correction: s.shift_correction,
        detector: s.surface_detector,
        tensile_switch: s.tensile_switch == TensileSwitch::Interior,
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

/// Fluid particles on a lattice at cell centres of each block, perturbed by U(−a, a)·Δx per
/// coordinate from a seeded generator, with the initial flow's velocity and pressure.
pub fn particles(case: &Case) -> Particles {
    particles_and_bodies(case).0
}

/// The particles of a case and its bodies: fluid (minus what lies inside a body's outline or
/// within `discretisation.body_clearance` of it), then wall ghosts, then each body's ghosts.
pub fn particles_and_bodies(case: &Case) -> (Particles, Vec<Body>) {
    let fluid = fluid_particles(case);
    let dx = case.discretisation.dx;
    let mut bodies: Vec<Body> = case
        .bodies
        .iter()
        .map(|b| Body::from_cfg(b, case.fluid.rho0, dx, 2.0 * case.discretisation.h_over_dx * dx))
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
                    None => (V2::zeros(), case.fluid.rho0 * (-g.y) * (top - x.y).max(0.0)),
                };
                // Gauge pressure plus the background (`fluid.background_pressure`).
                let p = p + eos.p_b;
                let rho = eos.density(p);
                parts.push(Kind::Fluid, x, u, rho, p, case.fluid.rho0 * dx * dx);
            }
        }
    }
    parts
}

/// Layers of ghost particles behind a wall: enough to fill the kernel support 2h.
pub fn wall_layers(case: &Case) -> usize {
    (2.0 * case.discretisation.h_over_dx - 1e-9).ceil().max(1.0) as usize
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
