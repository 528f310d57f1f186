//! Walls and free surfaces (issue 4): fixed ghost particles, the hydrostatic tank, the dam
//! break, and the free-surface classification.

use deltafish::particles::{Kind, SurfaceClass};
use deltafish::run::{self, Options};

mod common;
use common::load;

#[test]
fn hydrostatic_tank_settles_to_rho_g_d() {
    let case = load("cases/hydrostatic.toml", &[]);
    let mut s = deltafish::setup::build(&case);
    let n0 = s.parts.n_fluid;
    let by_id = |s: &deltafish::scheme::Solver| {
        let mut m = vec![0.0; s.parts.n_fluid];
        for i in 0..s.parts.n_fluid {
            m[s.parts.id[i] as usize] = s.parts.m[i];
        }
        m
    };
    let m0 = by_id(&s);
    let every = case.output_every();
    let mut t_out = every;
    while s.t < case.time.t_end - 1e-9 {
        deltafish::integrator::step(&mut s, t_out).unwrap();
        if s.t >= t_out - 1e-12 {
            t_out += every;
        }
        // No fluid particle crosses a wall (the tank is [0, 0.5] wide, floor at 0).
        for i in 0..s.parts.n_fluid {
            let x = s.parts.x[i];
            assert!(
                x.x > 0.0 && x.x < 0.5 && x.y > 0.0,
                "particle {} at {x:?}, t = {}",
                s.parts.id[i],
                s.t
            );
        }
    }
    s.surface(None);
    let nf = s.parts.n_fluid;
    assert_eq!(nf, n0);
    assert!(by_id(&s) == m0, "every particle keeps its mass");
    let (g, rho0, dx): (f64, f64, f64) = (9.81, 1000.0, case.discretisation.dx);
    // Max |u| below 1 % of √(g d_max) (measured: 0.0155 m/s = 0.70 %, with water's ν;
    // worst row 0.744 % off ρ0 g d).
    let umax = (0..nf).map(|i| s.parts.u[i].norm()).fold(0.0, f64::max);
    let depth: f64 = 0.5;
    assert!(umax < 0.01 * (g * depth).sqrt(), "max |u| = {umax}");
    // Row means of p against ρ0 g d over the lower 80 % of the column, d from the surface
    // (top row + Δx/2).
    let top = (0..nf).map(|i| s.parts.x[i].y).fold(f64::MIN, f64::max) + 0.5 * dx;
    let rows = (0.8 * depth / dx) as usize;
    let mut worst: f64 = 0.0;
    for r in 0..rows {
        let (lo, hi) = (r as f64 * dx, (r + 1) as f64 * dx);
        let ids: Vec<usize> = (0..nf).filter(|&i| (lo..hi).contains(&s.parts.x[i].y)).collect();
        assert!(!ids.is_empty());
        let p: f64 = ids.iter().map(|&i| s.parts.p[i]).sum::<f64>() / ids.len() as f64;
        let y: f64 = ids.iter().map(|&i| s.parts.x[i].y).sum::<f64>() / ids.len() as f64;
        let exact = rho0 * g * (top - y);
        worst = worst.max((p - exact).abs() / exact);
    }
    eprintln!(
        "hydrostatic: max |u| = {umax:.3e} m/s, worst row error {:.3} %",
        100.0 * worst
    );
    assert!(worst < 0.02, "worst row-mean pressure error {worst}");
}

/// Particles with at least 90 % of a full disc of radius R = two kernel radii of fluid or ghosts
/// around them: deep inside the fluid, or beside a wall but away from the surface.
fn deep(s: &deltafish::scheme::Solver, r: f64, dx: f64) -> Vec<usize> {
    let full = std::f64::consts::PI * r * r / (dx * dx);
    (0..s.parts.n_fluid)
        .filter(|&i| {
            let xi = s.parts.x[i];
            let n = s.parts.x.iter().filter(|x| (**x - xi).norm() < r).count() as f64;
            n >= 0.9 * full
        })
        .collect()
}

#[test]
fn dam_break_classification_at_rest_and_during_the_run() {
    let case = load("cases/dam_break_column.toml", &["time.t_end=0.1"]);
    let dx = case.discretisation.dx;
    let h = case.discretisation.h_over_dx * dx;
    let mut s = deltafish::setup::build(&case);
    s.surface(None);
    let top_y = 0.292 - 0.5 * dx;
    let top: Vec<usize> = (0..s.parts.n_fluid)
        .filter(|&i| (s.parts.x[i].y - top_y).abs() < 0.25 * dx)
        .collect();
    assert_eq!(top.len(), 40);
    for &i in &top {
        assert_eq!(
            s.parts.class[i],
            SurfaceClass::FreeSurface,
            "top row at {:?}, λ = {}",
            s.parts.x[i],
            s.parts.lambda[i]
        );
        // Normals point up within 10°, away from the column's free right side (its corner
        // normal points diagonally by construction).
        if s.parts.x[i].x < 0.146 - 2.0 * h {
            let n = s.parts.normal[i];
            assert!(n.y >= 10f64.to_radians().cos(), "normal {n:?} at {:?}", s.parts.x[i]);
        }
    }
    let check_deep = |s: &deltafish::scheme::Solver, when: &str| {
        let d = deep(s, 2.0 * 2.0 * h, dx);
        assert!(d.len() > 500, "{when}: only {} deep particles", d.len());
        for &i in &d {
            assert_ne!(
                s.parts.class[i],
                SurfaceClass::FreeSurface,
                "{when}: deep particle at {:?} is free surface",
                s.parts.x[i]
            );
        }
    };
    check_deep(&s, "t = 0");
    let m0: f64 = s.parts.m[..s.parts.n_fluid].iter().sum();
    let mut t_out = 0.005;
    while s.t < 0.1 - 1e-9 {
        deltafish::integrator::step(&mut s, t_out).unwrap();
        if s.t >= t_out - 1e-12 {
            t_out += 0.005;
        }
        // No particle centre passes a wall face. Measured: the closest comes within 0.30 Δx of
        // a face by t = 0.1 s (0.04 Δx by the impact at t = 0.27 s). (With the full body force in
        // the walls' ghost extrapolation, `wall::normal_part`, the contact-line particle on the
        // left wall went 0.35 Δx past the face by t = 0.1 s.)
        let tol = 0.0;
        for i in 0..s.parts.n_fluid {
            let x = s.parts.x[i];
            assert!(
                x.x > -tol && x.x < 0.584 + tol && x.y > -tol,
                "particle {} crossed a wall: {x:?} at t = {}",
                s.parts.id[i],
                s.t
            );
        }
    }
    s.surface(None);
    check_deep(&s, "t = 0.1 s");
    // The free surface is still marked: the collapsing column's top and its front.
    assert!(s.class_counts()[2] > 60, "{:?}", s.class_counts());
    assert_eq!(s.parts.m[..s.parts.n_fluid].iter().sum::<f64>(), m0);
    assert!(s.parts.kind[s.parts.n_fluid..].iter().all(|k| *k == Kind::Wall));
}

#[test]
fn dam_break_front_against_koshizuka_oka_and_martin_moyce() {
    // Issue 4 asks for 5 %; measured (L/Δx = 40): 21.0 % (KO) and 19.6 % (MM) largest relative
    // error, the front running ahead of both experiments from t√(2g/L) ≈ 1 on (docs/validation/dam_break.md). With the
    // earlier wall form that never pulled, an instability at the toe kicked it further ahead
    // (30.0 % / 20.0 %) and round-off moved the KO figure by ±1.5 %. This test holds the
    // measured gap (< 24 %), so a regression shows; it does not meet the 5 % target.
    let case = load("cases/dam_break_column.toml", &[]);
    let s = run::run(
        &case,
        &Options {
            out_dir: None,
            progress: false,
            max_steps: None,
        },
    )
    .unwrap();
    assert_eq!(s.ending, run::Ending::Completed);
    let outcomes = deltafish::check::evaluate(&case, std::path::Path::new("cases"), &s);
    for o in &outcomes {
        let e = o.value.expect("curve covered");
        eprintln!("front vs {}: {:.3}", o.what, e);
        assert!(e < 0.24, "{}: {e}", o.what);
    }
    // Early on the front is close to Koshizuka & Oka (measured +5.9 % at t√(2g/L) = 0.769).
    let k = s.columns.iter().position(|c| c.name == "front_x").unwrap();
    let v = deltafish::check::interpolate(&s.rows, k, 0.769 / 11.593).unwrap() / 0.146;
    assert!(((v - 1.252) / 1.252).abs() < 0.08, "t* = 0.769: x* = {v} vs 1.252");
}

/// The reference readings of `assets/reference/dam_break_wall_pressure.csv` for one source and
/// height: (t√(g/H), p/(ρ0 g H)).
fn wall_pressure_reference(source: &str, y_over_h: &str) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string("assets/reference/dam_break_wall_pressure.csv").unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|v| v[0] == source && v[1] == y_over_h)
        .map(|v| (v[2].parse().unwrap(), v[3].parse().unwrap()))
        .collect()
}

#[test]
fn dam_break_wall_pressure_against_de_courcy_2024() {
    // cases/dam_break.toml at H/Δx = 50 and c0 = 14 √(gH) (`fluid.c0_factor = 10`; the case's
    // default is the references' 50 √(gH), 3.5 times the steps: `deltafish check` compares it
    // with them, docs/validation/dam_break.md), to t√(g/H) = 5.6. The pressure on the far
    // wall at three heights against the δ-SPH of De Courcy et al. (2024, CMAME 420:116700) at
    // H/Δx = 400, the mean of each probe over t√(g/H) ± 0.05 (the impact rings acoustically)
    // at t√(g/H) = 3.0 … 5.5. Measured here, ours − theirs in ρ0 g H: at 0.010 H
    // +0.02 … +0.09, at 0.100 H +0.05 … +0.13, at 0.267 H (P1) +0.02 … +0.05; H/Δx = 100 is
    // within 0.04 of these (docs/validation/dam_break.md). Tolerances: 0.15 near the floor (the probe's 2h half-disc
    // there reaches 0.09 H up, where the pressure falls), 0.08 at P1. P1 stays below Buchner's
    // plateau (0.54) to 5.5 in this run (0.07 at 2.8, 0.25 at 3.4, asserted below those two): the
    // issue's first peak (0.69 at 2.77) is not there (docs/validation/dam_break.md).
    let (g, h) = (9.81f64, 0.6);
    let ts = (g / h).sqrt();
    let case = load("cases/dam_break.toml", &["time.t_end=1.385", "fluid.c0_factor=10.0"]);
    let s = run::run(
        &case,
        &Options {
            out_dir: None,
            progress: false,
            max_steps: None,
        },
    )
    .unwrap();
    assert_eq!(s.ending, run::Ending::Completed);
    let window_mean = |col: &str, tstar: f64| {
        let k = s.columns.iter().position(|c| c.name == col).unwrap();
        let v: Vec<f64> = s
            .rows
            .iter()
            .filter(|r| (r[0] * ts - tstar).abs() <= 0.05)
            .map(|r| r[k] / (1000.0 * g * h))
            .collect();
        assert!(v.len() >= 5, "{col} at {tstar}: {} samples", v.len());
        v.iter().sum::<f64>() / v.len() as f64
    };
    for (col, y, tol) in [
        ("pw_010", "0.010", 0.15),
        ("pw_100", "0.100", 0.15),
        ("p1", "0.267", 0.08),
    ] {
        let refs = wall_pressure_reference("de_courcy_2024", y);
        assert_eq!(refs.len(), 7);
        for (tstar, p_ref) in refs.into_iter().filter(|(t, _)| *t >= 3.0) {
            let p = window_mean(col, tstar);
            eprintln!("y = {y} H, t√(g/H) = {tstar}: {p:.3} vs De Courcy {p_ref:.3}");
            assert!(
                (p - p_ref).abs() < tol,
                "y = {y} H, t√(g/H) = {tstar}: {p:.3} vs {p_ref:.3} (± {tol})"
            );
        }
    }
    // Lower on the wall is higher pressure (the corner's stagnation flow), at every time.
    for tstar in [3.0, 3.4, 4.0, 4.5, 5.0, 5.5] {
        let (a, b, c, d) = (
            window_mean("pw_010", tstar),
            window_mean("pw_100", tstar),
            window_mean("pw_200", tstar),
            window_mean("p1", tstar),
        );
        assert!(
            a > b && b > c && c > d,
            "t√(g/H) = {tstar}: {a:.3} {b:.3} {c:.3} {d:.3}"
        );
    }
    assert!(window_mean("p1", 2.8) < 0.3 && window_mean("p1", 3.4) < 0.54);
    // `p1_shifted`: P1 as the δ-SPH validations that reproduce Buchner's first peak sample it, the
    // mean over a 0.09 m sensor whose top is at P1's centre (docs/validation/dam_break.md), against Marrone et al. (2011)'s P1 record. Measured, ours − theirs:
    // −0.12, −0.09, −0.03, +0.07, +0.09, +0.11, +0.12 at t√(g/H) = 2.8 … 5.5 (H/Δx = 100: −0.08 …
    // +0.13). Tolerance 0.15. The first rise is there: 0.53 at 2.77, 0.59 at 2.9–3.0.
    let refs = wall_pressure_reference("marrone_2011", "");
    assert_eq!(refs.len(), 7);
    for (tstar, p_ref) in refs {
        let p = window_mean("p1_shifted", tstar);
        eprintln!("p1_shifted, t√(g/H) = {tstar}: {p:.3} vs Marrone 2011 {p_ref:.3}");
        assert!(
            (p - p_ref).abs() < 0.15,
            "p1_shifted at {tstar}: {p:.3} vs {p_ref:.3} (± 0.15)"
        );
    }
    assert!(
        window_mean("p1_shifted", 2.8) > 0.45,
        "no first rise on the shifted sensor"
    );
}

#[test]
fn plain_delta_sph_keeps_its_classes_current_and_survives_the_contact_line() {
    // `scheme.shifting = "none"` (plain δ-SPH) used to keep the classes of t = 0 for the whole
    // run, so the tensile switch (eq. 10's difference form, interior particles only) acted on
    // stale classes: the particle below the column's top beside the left wall (interior at t = 0,
    // λ = 0.78 with the wall's ghosts in its support) was sucked onto the wall (pressure
    // −1.3 kPa at t = 0.060 s, −59 kPa at 0.066 s) and through it at t = 0.079 s. With the classes
    // refreshed after every step the run goes on; measured to t = 0.12 s: closest approach to a
    // wall face 0.169 Δx, front x* = 1.326 at t√(2g/L) = 0.769 (Koshizuka & Oka 1.252: +5.9 %, the
    // same as with shifting). The whole case to t = 0.27 s: 21.2 % / 19.4 % against KO / MM
    // (with shifting 21.0 % / 19.6 %).
    let case = load(
        "cases/dam_break_column.toml",
        &["time.t_end=0.12", "scheme.shifting=\"none\""],
    );
    let dx = case.discretisation.dx;
    let mut s = deltafish::setup::build(&case);
    let nf = s.parts.n_fluid;
    let mut closest = f64::INFINITY;
    let mut front_at = None;
    while s.t < 0.12 - 1e-9 {
        deltafish::integrator::step(&mut s, 0.12).unwrap();
        for i in 0..nf {
            let x = s.parts.x[i];
            closest = closest.min(x.x).min(0.584 - x.x).min(x.y);
        }
        if front_at.is_none() && s.t >= 0.769 / 11.593 {
            front_at = Some(s.parts.x[..nf].iter().map(|x| x.x).fold(f64::MIN, f64::max) / 0.146);
        }
        // The run's classes are those of the current positions (the output pass computes the same).
        // (Compared by particle id: a frame may re-sort the particles as the next step would.)
        if s.step.is_multiple_of(50) {
            let by_id = |v: &deltafish::scheme::Solver| {
                let mut c: Vec<_> = (0..v.parts.n_fluid)
                    .map(|i| (v.parts.id[i], v.parts.class[i]))
                    .collect();
                c.sort_by_key(|&(id, _)| id);
                c
            };
            let run_classes = by_id(&s);
            let frame = s.output_view(|v| by_id(v));
            assert!(run_classes == frame, "classes stale at t = {}", s.t);
        }
    }
    let front = front_at.unwrap();
    eprintln!(
        "plain δ-SPH: closest approach {:.3} Δx, front x* {front:.4} at t* 0.769",
        closest / dx
    );
    assert!(
        closest > 0.1 * dx,
        "a particle came within {:.3} Δx of a wall face",
        closest / dx
    );
    assert!(((front - 1.252) / 1.252).abs() < 0.08, "front x* = {front}");
}

#[test]
fn taking_a_frame_leaves_no_trace_in_the_run() {
    // The output pass recomputes λ, classes and normals at the current positions for the frame;
    // `Solver::output_view` puts back the run's own, so a run sampled after every step and one
    // never sampled take bitwise the same steps (same step end times: t_stop = t_end for both).
    let case = load("cases/dam_break_column.toml", &["time.t_end=0.05"]);
    let mut a = deltafish::setup::build(&case);
    let mut b = deltafish::setup::build(&case);
    let mut seen = 0;
    for _ in 0..60 {
        deltafish::integrator::step(&mut a, 0.05).unwrap();
        deltafish::integrator::step(&mut b, 0.05).unwrap();
        seen += b.output_view(|v| v.class_counts()[2]);
    }
    assert!(seen > 0, "the frames saw free-surface particles");
    // Compared particle by particle (by id): a frame that finds the neighbour list due rebuilds
    // it sorted, as the next step would, so the two runs may hold their particles in another
    // order. (Fails with the frame's classes left in place: positions differ after 60 steps.)
    let nf = a.parts.n_fluid;
    let order = |s: &deltafish::scheme::Solver| {
        let mut k: Vec<usize> = (0..nf).collect();
        k.sort_by_key(|&i| s.parts.id[i]);
        k
    };
    let (ka, kb) = (order(&a), order(&b));
    let same = |f: &dyn Fn(&deltafish::scheme::Solver, usize) -> [f64; 2]| {
        ka.iter().zip(&kb).all(|(&i, &j)| f(&a, i) == f(&b, j))
    };
    assert!(same(&|s, i| [s.parts.x[i].x, s.parts.x[i].y]), "positions differ");
    assert!(same(&|s, i| [s.parts.u[i].x, s.parts.u[i].y]), "velocities differ");
    assert!(same(&|s, i| [s.parts.rho[i], s.parts.m[i]]), "densities differ");
    assert!(same(&|s, i| [s.parts.class[i] as u8 as f64, 0.0]), "classes differ");
}

#[test]
fn a_splash_above_the_walls_is_not_a_blow_up_but_a_particle_through_one_is() {
    // dam_break_column: walls left, right and below, open above (the domain is 0.584 m square).
    let case = load("cases/dam_break_column.toml", &[]);
    let mut s = deltafish::setup::build(&case);
    let check = |s: &deltafish::scheme::Solver| deltafish::integrator::check_finite(s).is_ok();
    assert!(check(&s));
    let x0 = s.parts.x[0];
    for (at, ok) in [
        ((0.3, 0.7), true),   // above the tank, inside the open top's span
        ((-0.1, 0.7), true),  // above the top of the left wall
        ((-0.1, 0.2), false), // through the left wall
        ((0.3, -0.1), false), // through the floor
        ((0.3, 1.3), false),  // more than the domain's size above it
    ] {
        s.parts.x[0] = deltafish::V2::new(at.0, at.1);
        assert_eq!(check(&s), ok, "particle at {at:?}");
    }
    s.parts.x[0] = x0;
}

/// Kinetic energy (J/m) of a closed, gravity-free 0.5 m box whose water starts moving upwards at
/// 0.1 m/s and rings (c0 = 10 m/s: a crossing in 0.05 s), after 0.5 s, with an absorbing layer
/// of the given thickness (m) along all four walls; and its initial value.
fn ringing_box_energy(layer: f64) -> (f64, f64) {
    let case = load(
        "cases/hydrostatic.toml",
        &[
            "fluid.gravity=[0.0, 0.0]",
            "fluid.u_ref=1.0",
            "fluid.blocks=[[0.0, 0.0, 0.5, 0.5]]",
            "domain.max=[0.5, 0.5]",
            "walls=[{name=\"l\", side=\"left\"}, {name=\"r\", side=\"right\"}, {name=\"b\", side=\"bottom\"}, {name=\"t\", side=\"top\"}]",
            &format!("domain.absorbing_layer={layer}"),
        ],
    );
    let mut s = deltafish::setup::build(&case);
    let nf = s.parts.n_fluid;
    for i in 0..nf {
        s.parts.u[i] = deltafish::V2::new(0.0, 0.1);
    }
    let ke = |s: &deltafish::scheme::Solver| {
        (0..nf)
            .map(|i| 0.5 * s.parts.m[i] * s.parts.u[i].norm_squared())
            .sum::<f64>()
    };
    let e0 = ke(&s);
    while s.t < 0.5 - 1e-9 {
        deltafish::integrator::step(&mut s, 0.5).unwrap();
    }
    (ke(&s), e0)
}

#[test]
fn an_absorbing_layer_takes_the_sound_out_of_a_closed_tank() {
    // The walls stop the water at once and the box rings in its (0, n) modes. Measured after
    // 0.5 s (ten crossings): without a layer 14.6 % of the initial kinetic energy is in the
    // water's motion (the rest sloshes into compression and back, or went into δ-diffusion and
    // viscosity); with a 0.1 m layer, 0.004 %.
    let (bare, e0) = ringing_box_energy(0.0);
    let (damped, _) = ringing_box_energy(0.1);
    eprintln!(
        "kinetic energy after 0.5 s: {:.3e} (no layer), {:.3e} (0.1 m layer) of {e0:.3e} J/m",
        bare, damped
    );
    assert!(bare > 0.05 * e0, "the bare box rings: {bare} of {e0}");
    assert!(damped < 1e-3 * e0, "the layer absorbs: {damped} of {e0}");
}

#[test]
fn a_held_gate_carries_the_columns_hydrostatic_thrust() {
    // The dam_break_column's column held by a plate body at its face (4 Δx thick, free-slip, from
    // inside the floor to above the water): eq. 20's force on it is the hydrostatic thrust
    // ½ ρ0 g h² = 418.2 N/m (h = 0.292 m). The fluid is on one side only, so the force is summed
    // over the pressure as it is (`pressure_reference = "none"`); the default ambient reference
    // assumes fluid all round (measured with it: fx ≈ 0, fy = ρ0 g A = 59.4 N/m, the exact
    // buoyancy it adds). Measured: 412.6, 415.0, 419.3, 417.6 N/m at t = 0.005 …
    // 0.02 s (the start's sound rings ±1 %), mean −0.5 %; tolerance 2 %. The column stays put.
    let gate = r#"bodies=[{name="gate",shape="plate",length=0.4146,thickness=0.0146,head=[0.1533,0.40],heading=90.0,condition="free_slip",thin_body_cut=false,pressure_reference="none"}]"#;
    let case = load("cases/dam_break_column.toml", &["time.t_end=0.02", gate]);
    let s = run::run(
        &case,
        &Options {
            out_dir: None,
            progress: false,
            max_steps: None,
        },
    )
    .unwrap();
    assert_eq!(s.ending, run::Ending::Completed);
    let col = |n: &str| s.columns.iter().position(|c| c.name == n).unwrap();
    let (kf, kx) = (col("body.gate.fx"), col("front_x"));
    let fx: Vec<f64> = s.rows.iter().skip(1).map(|r| r[kf]).collect();
    let mean = fx.iter().sum::<f64>() / fx.len() as f64;
    let exact = 0.5 * 1000.0 * 9.81 * 0.292_f64.powi(2);
    eprintln!("gate thrust {fx:?} N/m, mean {mean:.1} against {exact:.1}");
    assert_eq!(fx.len(), 4);
    assert!((mean / exact - 1.0).abs() < 0.02, "{mean} N/m against {exact}");
    let front = s.rows.iter().map(|r| r[kx]).fold(0.0, f64::max);
    assert!(front < 0.146, "water passed the gate: front at {front} m");
}

/// `fish_near_surface`'s tank without the fish: water 0.74 m deep (D) under a free surface, on
/// the lattice at rest, c0 = 27 m/s (g D/c0² = 1.0 %).
fn still_tank(equilibrium: bool) -> deltafish::scheme::Solver {
    let e = format!("initial.equilibrium={equilibrium}");
    deltafish::setup::build(&load("cases/fish_near_surface.toml", &["bodies=[]", &e]))
}

/// Worst row-mean vertical acceleration at t = 0 over the rows more than a kernel support from
/// the floor and the surface (m/s²).
fn start_imbalance(equilibrium: bool) -> f64 {
    let mut s = still_tank(equilibrium);
    s.rhs();
    let dx = s.params.dx;
    let (floor, top) = (2.0 * s.params.h, 0.74 - 2.0 * s.params.h);
    let mut rows: std::collections::BTreeMap<i64, (f64, usize)> = Default::default();
    for i in 0..s.parts.n_fluid {
        let y = s.parts.x[i].y;
        if y > floor && y < top {
            let e = rows.entry((y / dx).floor() as i64).or_default();
            e.0 += s.du[i].y;
            e.1 += 1;
        }
    }
    assert!(rows.len() > 30);
    rows.values().map(|(a, n)| (a / *n as f64).abs()).fold(0.0, f64::max)
}

#[test]
fn the_equilibrium_start_is_the_discrete_equilibrium() {
    // Eq. 9 on the starting lattice (model.md, "Initial state"). With `initial.equilibrium`
    // (each volume its lattice cell, the compressible hydrostatic pressure of eq. 1) the interior
    // rows start with a mean vertical acceleration of at most 0.081 % of g (measured), the
    // lattice's own quadrature error; with the default start (m = ρ0 Δx², p = ρ0 g z) 3.6 %.
    let g = 9.81;
    let (eq, lin) = (start_imbalance(true), start_imbalance(false));
    eprintln!(
        "worst interior row-mean |a_y| at t = 0: {:.3} % of g, default start {:.2} %",
        100.0 * eq / g,
        100.0 * lin / g
    );
    assert!(eq < 0.002 * g, "{eq} m/s²");
    assert!(lin > 10.0 * eq, "the default start is not in equilibrium: {lin} m/s²");
}

#[test]
fn a_still_tank_started_in_equilibrium_stays_hydrostatic() {
    // The far-field criterion of docs/validation/fish.md ("Near the surface") on the tank alone,
    // with `initial.equilibrium`: the rms departure of p from ρ0 g (D − y) over the water 0.05–0.6 m
    // above the floor, every 0.05 s from the end of the first tail-beat period (0.278 s) to 0.6 s.
    // Measured: at most 0.52 % of ρ0 g D (the default start rings at up to 1.9 %).
    let mut s = still_tank(true);
    let (rho0, g, d) = (1000.0, 9.81, 0.74);
    let mut worst: f64 = 0.0;
    for k in 1..=12 {
        let t = 0.05 * k as f64;
        while s.t < t - 1e-9 {
            deltafish::integrator::step(&mut s, t).unwrap();
        }
        if t < 0.278 {
            continue;
        }
        let dev: Vec<f64> = (0..s.parts.n_fluid)
            .filter(|&i| (0.05..0.6).contains(&s.parts.x[i].y))
            .map(|i| (s.parts.p[i] - rho0 * g * (d - s.parts.x[i].y)) / (rho0 * g * d))
            .collect();
        let rms = (dev.iter().map(|e| e * e).sum::<f64>() / dev.len() as f64).sqrt();
        eprintln!("t = {t:.2} s: rms departure {:.3} % of ρ0 g D", 100.0 * rms);
        worst = worst.max(rms);
    }
    assert!(worst < 0.01, "rms departure {:.3} % of ρ0 g D", 100.0 * worst);
}
