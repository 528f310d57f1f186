//! The fish (issue 5): NACA0012 geometry and the travelling wave of model.md eqs. 24–26; then the
//! body in the fluid: the thin-body cut, the force on a still foil, self-propulsion.

use deltafish::body::fish::Undulation;
use deltafish::body::naca::{Naca, TrailingEdge};
use std::f64::consts::PI;

const L: f64 = 0.37;

#[test]
fn foil_area_and_centroid() {
    // reference-data.md: open edge 0.08221 c², centroid 0.4204 c; closed 0.08171 c², 0.4179 c.
    for (edge, area, xc) in [
        (TrailingEdge::Open, 0.08221, 0.4204),
        (TrailingEdge::Closed, 0.08171, 0.4179),
    ] {
        let foil = Naca::naca0012(L, edge);
        let (a, x) = foil.area_and_centroid();
        assert!(
            (a / (L * L) / area - 1.0).abs() < 1e-3,
            "{edge:?}: exact area {} c²",
            a / (L * L)
        );
        assert!((x / L / xc - 1.0).abs() < 1e-3, "{edge:?}: exact centroid {} c", x / L);
        // The ghost-particle fill at L/Δx = 100 carries the same area and centroid within 0.5 %.
        let dx = L / 100.0;
        let pts = foil.fill(dx);
        let a_fill = pts.len() as f64 * dx * dx;
        let x_fill = pts.iter().map(|p| p.0).sum::<f64>() / pts.len() as f64;
        assert!(
            (a_fill / (L * L) / area - 1.0).abs() < 5e-3,
            "{edge:?}: fill area {} c²",
            a_fill / (L * L)
        );
        assert!(
            (x_fill / L / xc - 1.0).abs() < 5e-3,
            "{edge:?}: fill centroid {} c",
            x_fill / L
        );
    }
    let open = Naca::naca0012(L, TrailingEdge::Open);
    assert!((open.half_thickness(L) / L - 0.00126).abs() < 1e-5);
    assert!(Naca::naca0012(L, TrailingEdge::Closed).half_thickness(L).abs() < 1e-6 * L);
}

#[test]
fn midline_follows_eq_24_and_the_envelopes() {
    let k = Undulation::sun2018(L);
    let (t_p, lam, hmax) = (0.278, 1.04 * L, 0.083 * L);
    for &t in &[0.05, 0.139, 0.278, 0.3, 0.77, 1.234] {
        for i in 0..=50 {
            let x = L * i as f64 / 50.0;
            let a1 = if x <= 0.2 * L {
                0.0
            } else {
                ((x / L - 0.2) / 0.8).powi(2)
            };
            let a2 = if t <= t_p {
                t / t_p - (2.0 * PI * t / t_p).sin() / (2.0 * PI)
            } else {
                1.0
            };
            let h = hmax * a1 * a2 * (2.0 * PI * (x / lam - t / t_p)).sin();
            let (r, _, _) = k.point(x, 0.0, t);
            assert!((r.y - h).abs() < 1e-15, "x = {x}, t = {t}: {} vs {h}", r.y);
            assert_eq!(r.x, x);
        }
    }
    // a2 is C¹ at t0: value 1 and slope 0 from both sides.
    let e = 1e-7;
    let (a_m, d_m, _) = k.a2(k.t0 - e);
    let (a_p, d_p, _) = k.a2(k.t0 + e);
    assert!((a_m - 1.0).abs() < 1e-6 && (a_p - 1.0).abs() < 1e-12);
    assert!(d_m.abs() < 1e-5 && d_p == 0.0, "slopes {d_m} {d_p}");
    // The tail's peak-to-peak excursion once the ramp is over is 2 h_max.
    let ys: Vec<f64> = (0..1000)
        .map(|m| k.point(L, 0.0, 1.0 + m as f64 * t_p / 1000.0).0.y)
        .collect();
    let pp = ys.iter().cloned().fold(f64::MIN, f64::max) - ys.iter().cloned().fold(f64::MAX, f64::min);
    assert!((pp - 2.0 * hmax).abs() < 1e-4 * hmax, "peak-to-peak {pp}");
    // The wave runs from head to tail: the crest moves to larger x.
    let crest = |t: f64| {
        (0..2000)
            .map(|i| L * i as f64 / 2000.0)
            .filter(|&x| x > 0.6 * L)
            .max_by(|&a, &b| k.point(a, 0.0, t).0.y.total_cmp(&k.point(b, 0.0, t).0.y))
            .unwrap()
    };
    assert!(crest(1.0 + 0.02) > crest(1.0) || crest(1.0) > 0.99 * L);
}

#[test]
fn velocities_and_accelerations_are_the_time_derivatives_of_positions() {
    let k = Undulation::sun2018(L);
    let foil = Naca::naca0012(L, TrailingEdge::Open);
    let pts = foil.fill(L / 50.0);
    let e = 1e-5;
    for &t in &[0.07, 0.2, 0.278 - 1e-3, 0.5, 0.9] {
        for &(s, n) in pts.iter().step_by(7) {
            let (_, v, a) = k.point(s, n, t);
            let (rm, vm, _) = k.point(s, n, t - e);
            let (rp, vp, _) = k.point(s, n, t + e);
            let v_fd = (rp - rm) / (2.0 * e);
            let a_fd = (vp - vm) / (2.0 * e);
            assert!(
                (v - v_fd).norm() < 1e-6 * (1.0 + v.norm()),
                "v {v:?} vs {v_fd:?} at s = {s}, n = {n}, t = {t}"
            );
            assert!(
                (a - a_fd).norm() < 1e-4 * (1.0 + a.norm()),
                "a {a:?} vs {a_fd:?} at s = {s}, n = {n}, t = {t}"
            );
        }
    }
}

#[test]
fn the_deformed_body_keeps_its_area() {
    // Area of the deformed body = ∫ det(∂r/∂(s, n)) ds dn over the material section, with the
    // Jacobian from central differences (in the test only).
    let k = Undulation::sun2018(L);
    let foil = Naca::naca0012(L, TrailingEdge::Open);
    let dx = L / 200.0;
    let pts = foil.fill(dx);
    let a0 = pts.len() as f64 * dx * dx;
    let e = 1e-6;
    let mut worst: f64 = 0.0;
    for m in 0..8 {
        let t = 1.0 + m as f64 * 0.278 / 8.0;
        let a: f64 = pts
            .iter()
            .map(|&(s, n)| {
                let rs = (k.point(s + e, n, t).0 - k.point(s - e, n, t).0) / (2.0 * e);
                let rn = (k.point(s, n + e, t).0 - k.point(s, n - e, t).0) / (2.0 * e);
                (rs.x * rn.y - rs.y * rn.x) * dx * dx
            })
            .sum();
        worst = worst.max((a / a0 - 1.0).abs());
    }
    // Measured: see the assertion message; issue 5 asks for 1 %.
    assert!(worst < 0.01, "area changes by {:.3} %", 100.0 * worst);
    eprintln!("deformed area: worst change {:.3} %", 100.0 * worst);
}

// ---- The body in the fluid (issue 5, second part) ----

mod common;
use common::load;

/// Left and right mean fluid pressure (Pa) and the fluid particles on the wrong side of a plate
/// at x = 0.2 m that started on the other.
fn plate_run(cut: bool) -> (f64, f64, usize) {
    let case = load("cases/plate_channel.toml", &[&format!("bodies[0].thin_body_cut={cut}")]);
    let mut s = deltafish::setup::build(&case);
    let nf = s.parts.n_fluid;
    let p_left = 2000.0;
    let left: Vec<bool> = (0..nf).map(|i| s.parts.x[i].x < 0.2).collect();
    for (rho, &l) in s.parts.rho.iter_mut().zip(&left) {
        if l {
            *rho = s.params.eos.density(p_left);
        }
    }
    let by_id: Vec<bool> = {
        let mut v = vec![false; nf];
        for i in 0..nf {
            v[s.parts.id[i] as usize] = left[i];
        }
        v
    };
    while s.t < case.time.t_end - 1e-12 {
        deltafish::integrator::step(&mut s, case.time.t_end).unwrap();
    }
    let (mut pl, mut nl, mut pr, mut nr, mut crossed) = (0.0, 0, 0.0, 0, 0);
    for i in 0..nf {
        let was_left = by_id[s.parts.id[i] as usize];
        let x = s.parts.x[i].x;
        if was_left != (x < 0.2) {
            crossed += 1;
        }
        if x < 0.2 {
            pl += s.parts.p[i];
            nl += 1;
        } else {
            pr += s.parts.p[i];
            nr += 1;
        }
    }
    (pl / nl as f64, pr / nr as f64, crossed)
}

#[test]
fn a_thin_plate_keeps_a_pressure_difference_and_lets_no_fluid_through() {
    // 2000 Pa put on the left of a plate 2 Δx thick (the kernel reaches 4 Δx), 0.2 s = 10
    // acoustic crossings of the channel. Measured: with the cut 1.034 of the difference is
    // kept (left 2068 Pa, right 0 Pa) and no particle crosses; without it 0.127 (1349 / 1095 Pa).
    let (pl, pr, crossed) = plate_run(true);
    let kept = (pl - pr) / 2000.0;
    eprintln!("cut: left {pl:.1} Pa, right {pr:.1} Pa, kept {kept:.3}, crossed {crossed}");
    assert_eq!(crossed, 0, "fluid went through the plate");
    assert!(
        kept > 0.9 && kept < 1.1,
        "pressure difference kept: {kept:.3} of the initial"
    );
    // Without the cut the two sides talk through the plate and the difference leaks away.
    let (pl0, pr0, _) = plate_run(false);
    let kept0 = (pl0 - pr0) / 2000.0;
    eprintln!("no cut: left {pl0:.1} Pa, right {pr0:.1} Pa, kept {kept0:.3}");
    assert!(
        kept0 < kept - 0.1,
        "the cut should matter: {kept0:.3} without vs {kept:.3} with"
    );
}

/// The Δt-weighted mean of a bodies.csv column over steps ending in (t0, t1].
fn window_mean(dir: &std::path::Path, column: &str, t0: f64, t1: f64) -> f64 {
    let (names, rows) = deltafish::output::csv::read(&dir.join("bodies.csv")).unwrap();
    let (idt, ic) = (
        names.iter().position(|n| n == "dt").unwrap(),
        names.iter().position(|n| n == column).unwrap(),
    );
    let sel: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] > t0 && r[0] <= t1).collect();
    let w: f64 = sel.iter().map(|r| r[idt]).sum();
    sel.iter().map(|r| r[ic] * r[idt]).sum::<f64>() / w
}

/// Cycle means of a bodies.csv column over each whole period T of the run.
fn cycle_means(dir: &std::path::Path, column: &str, period: f64) -> Vec<f64> {
    let (_, rows) = deltafish::output::csv::read(&dir.join("bodies.csv")).unwrap();
    let n = (rows.last().unwrap()[0] / period + 1e-6) as usize;
    (0..n)
        .map(|k| window_mean(dir, column, k as f64 * period, (k + 1) as f64 * period + 1e-9))
        .collect()
}

#[test]
fn ghost_velocities_and_accelerations_include_the_frame_motion() {
    // A towed, undulating body: ghost velocity = d/dt of its position with the frame moving
    // (prescribed velocity with its ramp), by central differences in the test only.
    let case = load("cases/fish_towed.toml", &["bodies[0].heading=30"]);
    let (_, bodies) = deltafish::setup::particles_and_bodies(&case);
    let mut b = bodies[0].clone();
    let at = |b: &mut deltafish::body::Body, t: f64, k: usize| {
        b.prescribe(t);
        b.ghost(k, t)
    };
    for &t in &[0.05, 0.2, 0.31, 0.9] {
        assert_time_derivatives(&mut b, t, 37, at);
    }
}

#[test]
fn behind_the_tail_fluid_sees_one_side_s_ghosts_or_none() {
    // The rigid towed fish (heading 30°, so the frames differ), points given in the body frame
    // (x from the head to the tail, y across) at t = 0: a fluid particle 1.5 Δx behind the tail
    // and 0.3 Δx above the midline, the tail's last column of per-side ghosts (side +1 stacked
    // downward from the upper face, so its layers lie below the midline here; side −1 above),
    // and fluid beside the tail on each face.
    for mode in ["hidden", "own_side"] {
        let case = load(
            "cases/fish_towed.toml",
            &[
                "bodies[0].heading=30",
                "bodies[0].undulation.h_max=0.0",
                &format!("bodies[0].tail_ghosts=\"{mode}\""),
            ],
        );
        let dx = case.discretisation.dx;
        let (_, bodies) = deltafish::setup::particles_and_bodies(&case);
        let b = &bodies[0];
        let lab = |x: f64, y: f64| b.x + b.to_lab_vec(deltafish::V2::new(x, y));
        let cut = |p: deltafish::V2, sp: i8, q: deltafish::V2, sq: i8| {
            let c = b.crosses(p, q, sp, sq, 0.0);
            assert_eq!(c, b.crosses(q, p, sq, sp, 0.0), "a pair is cut both ways or neither");
            c
        };
        let e = lab(L + 1.5 * dx, 0.3 * dx);
        let ghost_up = lab(L - 0.5 * dx, -0.5 * dx); // side +1's first layer at the tail
        let ghost_down = lab(L - 0.5 * dx, 0.5 * dx); // side −1's
        let beside_up = lab(L - dx, 1.2 * dx);
        let beside_down = lab(L - dx, -1.2 * dx);
        let behind_down = lab(L + 1.5 * dx, -0.3 * dx);
        assert!(!cut(e, 0, behind_down, 0), "{mode}: behind the tail nothing is cut");
        assert!(
            !cut(e, 0, beside_up, 0),
            "{mode}: fluid above the tail sees fluid above it"
        );
        assert!(
            cut(e, 0, ghost_down, -1),
            "{mode}: the lower side's ghosts lie above the midline"
        );
        match mode {
            // Hidden: no per-side ghost at all (a hole where side +1's layers would stand).
            "hidden" => assert!(cut(e, 0, ghost_up, 1), "hidden: no per-side ghost is seen"),
            // Own side: the upper side's ghosts, and not the lower fluid they overlap.
            _ => {
                assert!(!cut(e, 0, ghost_up, 1), "own_side: the upper side's ghosts are seen");
                assert!(
                    cut(e, 0, beside_down, 0),
                    "own_side: fluid below the tail is not, its ghosts stand there"
                );
            }
        }
    }
}

#[test]
fn the_same_body_is_cut_at_every_resolution_and_ghosts_reach_the_tail_tip() {
    // A resolution study must refine one geometry: with `thin_body_layout = "fixed"` the cut
    // starts at the thickest section (0.30 L) whatever Δx (with `kernel`, the default, it moves
    // with 2h: 0.30, 0.665, 0.855 L at L/Δx 25, 50, 100), and the ghost columns run to the tail
    // tip itself (with `kernel` they stop Δx/2 short), spaced
    // within a few percent of Δx and joining the nose's fill at one spacing; the tip column is
    // one ghost on the midline, seen from both sides.
    let case = load("cases/fish.toml", &["bodies[0].thin_body_layout=\"fixed\""]);
    let mut cuts = Vec::new();
    for n in [25.0, 37.0, 50.0, 100.0, 200.0, 400.0] {
        let dx = L / n;
        let b = deltafish::setup::body(&case.bodies[0], case.fluid.rho0, dx, 4.0 * dx);
        cuts.push(b.x_cut / L);
        let tip = b.mat.iter().map(|m| m.x).fold(0.0, f64::max);
        assert!(
            L - tip <= 0.25 * dx,
            "L/Δx {n}: the last ghost is {:.3} Δx short of the tip",
            (L - tip) / dx
        );
        let at_tip: Vec<_> = (0..b.mat.len())
            .filter(|&k| b.mat[k].x == tip)
            .map(|k| (b.side[k], b.mat[k].y))
            .collect();
        assert_eq!(at_tip, vec![(0, 0.0)], "L/Δx {n}: one midline ghost at the tip");
        let mut cols: Vec<f64> = (0..b.mat.len())
            .filter(|&k| b.side[k] != 0)
            .map(|k| b.mat[k].x)
            .collect();
        cols.dedup();
        cols.push(tip);
        for sd in [1i8, -1] {
            let last = (0..b.mat.len())
                .filter(|&k| b.side[k] == sd && b.mat[k].x == cols[cols.len() - 2])
                .count();
            assert_eq!(last, 4, "L/Δx {n}: side {sd} has its four layers next to the tip");
        }
        for w in cols.windows(2) {
            let gap = (w[1] - w[0]) / dx;
            assert!((0.95..=1.05).contains(&gap), "L/Δx {n}: columns {gap:.3} Δx apart");
        }
        let fill_end = (0..b.mat.len())
            .filter(|&k| b.side[k] == 0 && b.mat[k].x < b.x_cut)
            .map(|k| b.mat[k].x)
            .fold(0.0, f64::max);
        let join = (cols[0] - fill_end) / dx;
        assert!(
            (join - 1.0).abs() < 1e-9,
            "L/Δx {n}: fill and cut columns {join:.3} Δx apart"
        );
    }
    for c in &cuts {
        assert!(
            (c - 0.30).abs() < 1e-3 && (c - cuts[0]).abs() < 1e-12,
            "cut starts {cuts:?} × L"
        );
    }
}

#[test]
fn a_cut_that_ends_ahead_of_the_tail_lets_the_last_part_be_seen_from_both_sides() {
    // `thin_body_cut_to = 0.9`: fluid pairs crossing the midline are cut at 0.6 L but not at
    // 0.95 L, and aft of 0.9 L the columns are one fill on the midline (side 0), seen from both
    // sides; without it the last columns carry per-side layers only.
    for to in [None, Some(0.9)] {
        let mut sets = vec!["bodies[0].undulation.h_max=0.0".to_string()];
        if let Some(f) = to {
            sets.push(format!("bodies[0].thin_body_cut_to={f}"));
        }
        let sets: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
        let case = load("cases/fish_towed.toml", &sets);
        let dx = case.discretisation.dx;
        let (_, bodies) = deltafish::setup::particles_and_bodies(&case);
        let b = &bodies[0];
        let lab = |x: f64, y: f64| b.x + b.to_lab_vec(deltafish::V2::new(x, y));
        let across = |x: f64| b.crosses(lab(x * L, 1.5 * dx), lab(x * L, -1.5 * dx), 0, 0, 0.0);
        assert!(across(0.6), "{to:?}: a pair across the midline at 0.6 L is cut");
        let aft: Vec<i8> = (0..b.mat.len())
            .filter(|&k| b.mat[k].x > 0.9 * L)
            .map(|k| b.side[k])
            .collect();
        match to {
            None => {
                assert!(across(0.95), "the cut reaches the tail by default");
                assert!(
                    !aft.is_empty() && aft.iter().all(|&sd| sd != 0),
                    "per-side layers to the tail: {aft:?}"
                );
            }
            Some(_) => {
                assert!(!across(0.95), "no cut aft of thin_body_cut_to");
                assert!(
                    !aft.is_empty() && aft.iter().all(|&sd| sd == 0),
                    "one fill aft of the cut's end: {aft:?}"
                );
            }
        }
    }
}

/// Ghost k's velocity and acceleration from `at(body, t, k)` against central differences of
/// its position and velocity, for every `stride`-th ghost.
fn assert_time_derivatives(
    b: &mut deltafish::body::Body,
    t: f64,
    stride: usize,
    at: impl Fn(&mut deltafish::body::Body, f64, usize) -> (deltafish::V2, deltafish::V2, deltafish::V2),
) {
    let eps = 1e-5;
    for k in (0..b.mat.len()).step_by(stride) {
        let (_, v, a) = at(b, t, k);
        let (xp, vp, _) = at(b, t + eps, k);
        let (xm, vm, _) = at(b, t - eps, k);
        let v_fd = (xp - xm) / (2.0 * eps);
        let a_fd = (vp - vm) / (2.0 * eps);
        assert!(
            (v - v_fd).norm() < 1e-6 * (1.0 + v.norm()),
            "t = {t}, ghost {k}: v {v:?} vs {v_fd:?}"
        );
        assert!(
            (a - a_fd).norm() < 1e-4 * (1.0 + a.norm()),
            "t = {t}, ghost {k}: a {a:?} vs {a_fd:?}"
        );
    }
}

#[test]
fn a_turning_body_moves_its_ghosts_with_the_rotation() {
    // Yaw free: the frame turns about the centroid. Give the centroid and the heading a
    // prescribed quadratic motion (ω, α ≠ 0) and check that the ghosts' velocities and
    // accelerations are the time derivatives of their positions (central differences, test only),
    // i.e. that the head's X, V, A derived from the centroid and the rotation terms agree.
    let case = load("cases/fish.toml", &["bodies[0].free=[\"x\", \"y\", \"yaw\"]"]);
    let (_, bodies) = deltafish::setup::particles_and_bodies(&case);
    let mut b = bodies[0].clone();
    let (phi0, w0, a0) = (b.phi, 1.3, -2.1);
    let (r0, v0, acc0) = (b.rc, deltafish::V2::new(0.2, -0.1), deltafish::V2::new(-0.4, 0.7));
    let at = |b: &mut deltafish::body::Body, t: f64, k: usize| {
        b.phi = phi0 + w0 * t + 0.5 * a0 * t * t;
        b.omega = w0 + a0 * t;
        b.alpha = a0;
        b.rc = r0 + v0 * t + acc0 * (0.5 * t * t);
        b.vc = v0 + acc0 * t;
        b.ac = acc0;
        b.sync(t);
        b.ghost(k, t)
    };
    for &t in &[0.05, 0.2, 0.31, 0.9] {
        assert_time_derivatives(&mut b, t, 23, at);
        // The centroid of the placed body is the state's r_c.
        at(&mut b, t, 0);
        let n = b.mass_pts.len() as f64;
        let c = b
            .mass_pts
            .iter()
            .map(|&m| b.material_point(m, t).0)
            .sum::<deltafish::V2>()
            / n;
        assert!((c - b.rc).norm() < 1e-12, "t = {t}: centroid {c:?} vs r_c {:?}", b.rc);
    }
}

/// fish.toml's body with `free` dofs and no fluid force or torque, integrated over two periods
/// with the solver's RK4 weights (Δt = T/400): (max |H| about the centroid, max |H − I_c ω| (the
/// deformation's own), max |ω|, max distance the lab centroid of the mass points moved).
fn in_a_vacuum(free: &str) -> (f64, f64, f64, f64) {
    let case = load("cases/fish.toml", &[&format!("bodies[0].free={free}")]);
    let (_, bodies) = deltafish::setup::particles_and_bodies(&case);
    let mut b = bodies[0].clone();
    let g = deltafish::V2::zeros();
    let (period, n) = (0.278, 800);
    let dt = 2.0 * period / n as f64;
    let (ca, cb) = ([0.0, 0.5, 0.5, 1.0], [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0]);
    let (mut h_worst, mut w_max, mut h_def_max, mut rc_off) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let centroid = |b: &deltafish::body::Body, t: f64| {
        b.mass_pts
            .iter()
            .map(|&m| b.material_point(m, t).0)
            .sum::<deltafish::V2>()
            / b.mass_pts.len() as f64
    };
    let mut t = 0.0;
    b.sync(t);
    let rc0 = centroid(&b, t);
    for _ in 0..n {
        let (p0, v0, _) = b.dofs();
        let (mut pa, mut va) = (p0, v0);
        for st in 0..4 {
            if st > 0 {
                let (_, v, a) = b.dofs();
                b.set_dofs(
                    std::array::from_fn(|d| p0[d] + ca[st] * dt * v[d]),
                    std::array::from_fn(|d| v0[d] + ca[st] * dt * a[d]),
                );
                b.sync(t + ca[st] * dt);
            }
            b.accelerate(g);
            let (_, v, a) = b.dofs();
            for d in 0..3 {
                pa[d] += cb[st] * dt * v[d];
                va[d] += cb[st] * dt * a[d];
            }
        }
        b.set_dofs(pa, va);
        t += dt;
        b.sync(t);
        b.accelerate(g);
        let h = b.angular_momentum(t);
        h_worst = h_worst.max(h.abs());
        h_def_max = h_def_max.max((h - b.inertia.ic * b.omega).abs());
        w_max = w_max.max(b.omega.abs());
        rc_off = rc_off.max((centroid(&b, t) - rc0).norm());
    }
    eprintln!("vacuum, free {free}: max |H| {h_worst:.3e}, max |H_def| {h_def_max:.3e} N m s/m, max |ω| {w_max:.4} rad/s, centroid moved {rc_off:.2e} m");
    (h_worst, h_def_max, w_max, rc_off)
}

#[test]
fn an_undulating_body_in_a_vacuum_keeps_zero_momentum() {
    // Free in x, y and yaw with no fluid: the centroid must not move and the angular momentum
    // about it, from the mass points' lab velocities, must stay zero — the yaw recoil
    // I_c ω = −Σ m (q − q_c) × (q̇ − q̇_c), with İ_c in the balance. Measured: max |H| = 1.1e-11
    // against the deformation's own max |Σ m d × ḋ| = 0.102 N m s/m, recoil up to |ω| = 1.19 rad/s;
    // without the İ_c ω term |H| reaches 2.6e-4 and the test fails.
    let (h, h_def, w, rc) = in_a_vacuum("[\"x\", \"y\", \"yaw\"]");
    assert!(w > 0.05, "the body recoils in yaw: max |ω| = {w}");
    assert!(
        h < 1e-6 * h_def,
        "angular momentum {h:e} vs the deformation's {h_def:e}"
    );
    assert!(rc < 1e-9, "centroid moved {rc:e} m");
    // Yaw held, free in x and y: the head moves so that the centroid stays (A = −R q̈_c).
    // Measured: the centroid moves 8.4e-13 m; with A = F/M alone (the head, not the centroid,
    // obeying Newton) it moves 3.0 mm and the test fails.
    let (_, _, w, rc) = in_a_vacuum("[\"x\", \"y\"]");
    assert_eq!(w, 0.0);
    assert!(rc < 1e-9, "centroid moved {rc:e} m with yaw held");
}

#[test]
fn the_fish_accelerates_head_first_from_rest() {
    // fish.toml at its default L/Δx = 25 for four periods. Measured (cycle-mean surge speed,
    // periods 1–4): 0.048, 0.239, 0.345, 0.370 m/s, head first (+x), the head 0.278 m forward,
    // with the body's pressure force in eq. 10's sum form (a68f5ab, `bodies.pressure_form`;
    // in the fluid's own form, which lost the pressure of fluid in tension: 0.071, 0.272, 0.387,
    // 0.457 and 0.330 m), with the tank's absorbing layer (3ee945f; without it 0.069, 0.277, 0.365, 0.414 and
    // 0.312 m), the force summed over the pressure less its ambient reference (1ab4543; 0.071, 0.287,
    // 0.370, 0.399 and 0.313 m over the raw pressure, which felt the closed tank's mean pressure
    // as a drag; 0.066, 0.266, 0.349, 0.339 and 0.283 m with the fluid cleared Δx/2 round the body).
    // (0.069, 0.323, 0.485, 0.562 before the ghosts could pull, when the body felt no suction;
    // 0.066, 0.280, 0.379, 0.399 with the ghosts pulling but output refreshing the classes.)
    let case = load("cases/fish.toml", &["time.t_end=1.112"]);
    let dir = std::env::temp_dir().join(format!("deltafish-selfprop-{}", std::process::id()));
    let opts = deltafish::run::Options {
        out_dir: Some(dir.clone()),
        progress: false,
        max_steps: None,
    };
    let s = deltafish::run::run(&case, &opts).unwrap();
    assert_eq!(s.ending, deltafish::run::Ending::Completed);
    let v = cycle_means(&dir, "body.fish.vx", 0.278);
    let fx = cycle_means(&dir, "body.fish.fx", 0.278);
    eprintln!("cycle-mean vx {v:?}, fx {fx:?}");
    assert_eq!(v.len(), 4);
    assert!(
        v[0] > 0.0 && v[1] > v[0] && v[2] > v[1],
        "accelerates head first: {v:?}"
    );
    assert!(fx[0] > 0.0 && fx[1] > 0.0, "thrust while accelerating: {fx:?}");
    assert!(
        v[3] > 0.25 && v[3] < 0.6,
        "period-4 speed {:.3} m/s (measured 0.370)",
        v[3]
    );
    // The pressure thrust split by quarters of the body adds up to fx_pressure, period by period.
    let fp = cycle_means(&dir, "body.fish.fx_pressure", 0.278);
    let q: Vec<Vec<f64>> = (1..=4)
        .map(|k| cycle_means(&dir, &format!("body.fish.fx_pressure_q{k}"), 0.278))
        .collect();
    for p in 0..4 {
        let sum: f64 = q.iter().map(|qk| qk[p]).sum();
        eprintln!(
            "period {}: fx_pressure {:.4} = quarters {:.4} {:.4} {:.4} {:.4}",
            p + 1,
            fp[p],
            q[0][p],
            q[1][p],
            q[2][p],
            q[3][p]
        );
        assert!(
            (sum - fp[p]).abs() < 1e-9 * fp[p].abs().max(1.0),
            "period {}: quarters sum to {sum}, fx_pressure {}",
            p + 1,
            fp[p]
        );
    }
    let x = s.last("body.fish.x").unwrap();
    eprintln!("head at {x:.4} m");
    assert!(x > 0.74 + 0.2, "the head moved forward to {x:.3} m (measured 1.018)");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_fish_free_to_recoil_swims_with_a_bounded_yaw() {
    // fish.toml free in x, y and yaw (two periods, L/Δx = 25, implicit coupling: the default
    // here): the fluid's torque turns the body about its centroid. Measured (with the
    // body's pressure force in eq. 10's sum form): max |θ| 0.059 rad, max |ω| 1.46 rad/s,
    // cycle-mean head speed 0.012 then 0.028 m/s. Earlier (the fluid's own form, before the
    // tank's absorbing layer): max |θ| 0.087 rad,
    // max |ω| 1.51 rad/s (in a vacuum the same undulation recoils at up to 1.19 rad/s: the fluid
    // pushing back on the tail adds to the recoil), cycle-mean head speed 0.015 then 0.070 m/s
    // (surge only: 0.071, 0.287). With the explicit coupling: 0.058 rad, 1.40 rad/s, 0.015 and
    // 0.059 m/s. With the torque's sign flipped the yaw runs away and the run blows up at
    // t = 0.077 s (measured with the explicit coupling and the earlier Δx/2 fluid clearance).
    let case = load(
        "cases/fish.toml",
        &["time.t_end=0.556", "bodies[0].free=[\"x\", \"y\", \"yaw\"]"],
    );
    let dir = std::env::temp_dir().join(format!("deltafish-yaw-{}", std::process::id()));
    let opts = deltafish::run::Options {
        out_dir: Some(dir.clone()),
        progress: false,
        max_steps: None,
    };
    let s = deltafish::run::run(&case, &opts).unwrap();
    assert_eq!(s.ending, deltafish::run::Ending::Completed);
    let (h, rows) = deltafish::output::csv::read(&dir.join("bodies.csv")).unwrap();
    let col = |name: &str| h.iter().position(|c| c.starts_with(name)).unwrap();
    let theta = rows.iter().map(|r| r[col("body.fish.theta")].abs()).fold(0.0, f64::max);
    let omega = rows.iter().map(|r| r[col("body.fish.omega")].abs()).fold(0.0, f64::max);
    let v = cycle_means(&dir, "body.fish.vx", 0.278);
    eprintln!("free yaw: max |θ| {theta:.4} rad, max |ω| {omega:.3} rad/s, cycle-mean vx {v:?}");
    assert!(theta > 0.01 && theta < 0.2, "max |θ| = {theta:.4} rad (measured 0.087)");
    assert!(omega > 0.5 && omega < 3.0, "max |ω| = {omega:.3} rad/s (measured 1.51)");
    assert!(v[0] > 0.0 && v[1] > v[0], "head first: {v:?}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_implicit_coupling_jacobian_is_the_force_s_derivative() {
    // K = ∂[Fx, Fy, T]/∂[a_x, a_y, α] from the ghost–fluid pairs (`Body::jac`) against central
    // differences of the force with the body's placed acceleration moved by ±δ, after 20 steps of
    // the three-dof fish at L/Δx = 20 (a developed pressure field). The force is linear in the
    // placed acceleration through eq. 19 (the ghosts' densities move too, by p/c0², which K
    // leaves out). Measured: worst error 2.5e-4 of the largest entry; −K_xx = 0.024 M (surge),
    // −K_yy = 0.67 M (heave), −K_θθ = 1.05 I_c (yaw): the added mass of the ghost layers, which the
    // explicit loop multiplies by −K/M every stage (unstable once it passes 1; K scales with Δx).
    let case = load(
        "cases/fish.toml",
        &["discretisation.dx=0.0185", "bodies[0].free=[\"x\", \"y\", \"yaw\"]"],
    );
    let mut s = deltafish::setup::build(&case);
    for _ in 0..20 {
        deltafish::integrator::step(&mut s, case.time.t_end).unwrap();
    }
    let t = s.t;
    let eval = |s: &mut deltafish::scheme::Solver, da: [f64; 3]| {
        let b = &mut s.bodies[0];
        let (ac, al) = (b.ac, b.alpha);
        b.ac += deltafish::V2::new(da[0], da[1]);
        b.alpha += da[2];
        s.place_bodies(t);
        s.rhs();
        s.body_forces();
        let b = &mut s.bodies[0];
        let out = ([b.force.f.x, b.force.f.y, b.force.torque], b.jac);
        b.ac = ac;
        b.alpha = al;
        out
    };
    let (_, k) = eval(&mut s, [0.0; 3]);
    let kmax = k.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut worst = 0.0f64;
    for c in 0..3 {
        let d = if c == 2 { 1e-2 } else { 1e-3 };
        let mut e = [0.0; 3];
        e[c] = d;
        let (fp, _) = eval(&mut s, e);
        e[c] = -d;
        let (fm, _) = eval(&mut s, e);
        for r in 0..3 {
            let fd = (fp[r] - fm[r]) / (2.0 * d);
            worst = worst.max((fd - k[r][c]).abs() / kmax);
        }
    }
    let b = &s.bodies[0];
    eprintln!(
        "K: {k:?}; −K_xx/M {:.3}, −K_yy/M {:.3}, −K_θθ/I_c {:.3}; worst FD error {:.2e} of max |K|",
        -k[0][0] / b.mass,
        -k[1][1] / b.mass,
        -k[2][2] / b.inertia.ic,
        worst
    );
    assert!(
        worst < 1e-3,
        "K differs from the force's finite differences by {worst:.2e} of its largest entry"
    );
    assert!(
        k[0][0] < 0.0 && k[1][1] < 0.0 && k[2][2] < 0.0,
        "the ghosts add mass: {k:?}"
    );
}

#[test]
fn a_light_fish_free_in_heave_and_yaw_stays_bounded_at_coarse_resolution() {
    // The three-dof fish at L/Δx = 15 for 0.3 s. With the explicit coupling (the ghosts placed
    // with the stage before's acceleration) the yaw runs away: measured here, max |θ| 2.54 rad,
    // |ω| 121 rad/s, |Fy| 8.7e4 N/m by t = 0.3 s (a `deltafish run` blows up at t = 0.036 s).
    // Implicit (the default with heave or yaw free) runs it: measured max |θ| 0.060 rad,
    // |ω| 1.72 rad/s, |Fy| 21.8 N/m. (With the
    // body's pressure force in the fluid's own form, before a68f5ab, of eq. 10, the explicit loop already
    // ran away at L/Δx = 20, at t = 0.20 s here; with the sum form it runs 0.3 s there: max |θ|
    // 0.057 rad, |ω| 1.41 rad/s, |Fy| 12.9 N/m, measured.)
    for (coupling, bounded) in [("explicit", false), ("implicit", true)] {
        let case = load(
            "cases/fish.toml",
            &[
                "discretisation.dx=0.0247",
                "time.t_end=0.3",
                "bodies[0].free=[\"x\", \"y\", \"yaw\"]",
                &format!("bodies[0].coupling=\"{coupling}\""),
            ],
        );
        let mut s = deltafish::setup::build(&case);
        let (mut theta, mut omega, mut fy) = (0.0f64, 0.0f64, 0.0f64);
        let mut ok = true;
        while s.t < case.time.t_end - 1e-12 {
            if deltafish::integrator::step(&mut s, case.time.t_end).is_err() {
                ok = false;
                break;
            }
            let b = &s.bodies[0];
            theta = theta.max((b.phi - std::f64::consts::PI).abs());
            omega = omega.max(b.omega.abs());
            fy = fy.max(b.step_force.f.y.abs());
        }
        eprintln!("{coupling}: completed {ok} at t = {:.4} s, max |θ| {theta:.4} rad, max |ω| {omega:.3} rad/s, max |Fy| {fy:.3} N/m", s.t);
        if bounded {
            assert!(ok, "{coupling} coupling blew up at t = {:.4} s", s.t);
            assert!(theta < 0.2 && omega < 3.0 && fy < 50.0, "θ {theta}, ω {omega}, Fy {fy}");
        } else {
            assert!(
                !ok || fy > 1e3,
                "the explicit loop was expected to run away (it ran to {:.3} s, max |Fy| {fy:.3})",
                s.t
            );
        }
    }
}

#[test]
fn a_body_that_runs_into_a_wall_stops_the_run_and_says_so() {
    // fish_towed at 1 m/s in a tank only 3.5 L long: the head (0.74 m) reaches the right wall
    // (1.3 m) at t ≈ 0.7 s. The run stops there with a message naming the body and the wall,
    // and keeps the series up to that point (before, the body went on through the wall).
    let case = load(
        "cases/fish_towed.toml",
        &[
            "domain.max=[1.3, 1.48]",
            "bodies[0].velocity=[1.0, 0.0]",
            "time.t_end=1.5",
        ],
    );
    let dir = std::env::temp_dir().join(format!("deltafish-wallhit-{}", std::process::id()));
    let opts = deltafish::run::Options {
        out_dir: Some(dir.clone()),
        progress: false,
        max_steps: None,
    };
    let s = deltafish::run::run(&case, &opts).unwrap();
    let deltafish::run::Ending::BlowUp(m) = &s.ending else {
        panic!("the run should stop: {:?}", s.ending)
    };
    eprintln!("{m}");
    assert!(m.contains("body `fish`") && m.contains("right wall"), "{m}");
    let t = s.last("t").unwrap();
    assert!(t > 0.5 && t < 0.8, "stopped at t = {t} s");
    assert!(std::fs::read_to_string(dir.join("bodies.csv")).unwrap().lines().count() > 10);
    std::fs::remove_dir_all(&dir).ok();
}
