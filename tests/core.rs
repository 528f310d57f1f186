//! Tests of the δ+-SPH core on periodic domains (issue 2). Run in the optimised test profile.

use deltafish::case::Case;
use deltafish::domain::Domain;
use deltafish::kernel::WendlandC2;
use deltafish::pairs::neighbours::{brute_force, NeighbourList};
use deltafish::pairs::PairCtx;
use deltafish::particles::{Kind, Particles, SurfaceClass};
use deltafish::run::{self, Options};
use deltafish::scheme::Solver;
use deltafish::terms::renormalisation as renorm;
use deltafish::{setup, M2, V2};

fn lattice(n: usize, dx: f64) -> Vec<V2> {
    let mut x = Vec::new();
    for j in 0..n {
        for i in 0..n {
            x.push(V2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx));
        }
    }
    x
}

fn periodic_unit() -> Domain {
    Domain {
        min: V2::new(0.0, 0.0),
        max: V2::new(1.0, 1.0),
        periodic: [true, true],
    }
}

mod common;

fn tg_case(sets: &[&str]) -> Case {
    common::load("cases/taylor_green.toml", sets)
}

#[test]
fn kernel_normalisation_and_gradient_moments_on_a_lattice() {
    // A particle in the middle of a periodic lattice: Σ W V = 1, Σ ∇W V = 0, Σ r ⊗ ∇W V = I.
    // Wendland C2 at h = 2Δx reproduces these to about 1e-3 on a square lattice (measured
    // 4e-4 for the zeroth moment); the first moment vanishes by symmetry to round-off.
    let dx = 0.02;
    let x = lattice(50, dx);
    let dom = periodic_unit();
    let k = WendlandC2::new(2.0 * dx);
    let vol = vec![dx * dx; x.len()];
    let i = 25 * 50 + 25;
    let nl = NeighbourList::build(&x, &dom, k.support(), 0.0, &|_, _| true);
    let ctx = PairCtx {
        x: &x,
        domain: &dom,
        kernel: &k,
        cut: None,
    };
    let mut sw = k.w(0.0) * dx * dx;
    let mut sg = V2::zeros();
    ctx.pairs(i, nl.of(i), |j, d, r, f| {
        sw += k.w(r) * vol[j];
        sg += d * f * vol[j];
    });
    assert!((sw - 1.0).abs() < 2e-3, "Σ W V = {sw}");
    assert!(sg.norm() < 1e-10, "Σ ∇W V = {sg:?}");
    let b = renorm::moment_matrix(&ctx, &vol, i, nl.of(i));
    assert!((b - M2::identity()).abs().max() < 2e-3, "B = {b}");
    // The gradient factor is −W'(r)/r: compare with a finite difference of W.
    for r in [0.1, 0.5, 1.0, 1.5, 1.9].map(|q| q * k.h) {
        let e = 1e-7 * k.h;
        let fd = (k.w(r + e) - k.w(r - e)) / (2.0 * e);
        assert!(
            (fd - k.dw_dr(r)).abs() < 1e-6 * fd.abs().max(1.0),
            "W'({r}) = {} vs fd {fd}",
            k.dw_dr(r)
        );
    }
    // ∫ W dA = 1 on a fine polar grid.
    let (nr, nt) = (4000, 1);
    let dr = k.support() / nr as f64;
    let integral: f64 = (0..nr)
        .map(|m| {
            let r = (m as f64 + 0.5) * dr;
            k.w(r) * 2.0 * std::f64::consts::PI * r * dr * nt as f64
        })
        .sum();
    assert!((integral - 1.0).abs() < 1e-6, "∫W = {integral}");
}

#[test]
fn neighbour_search_equals_brute_force_with_periodic_wrap_and_cell_edges() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let dom = periodic_unit();
    let radius = 0.1;
    let mut x: Vec<V2> = (0..1500).map(|_| V2::new(rng.gen::<f64>(), rng.gen::<f64>())).collect();
    // Points exactly on cell edges and on the periodic boundary.
    for k in 0..=10 {
        x.push(V2::new(k as f64 * 0.1 % 1.0, 0.5));
        x.push(V2::new(0.0, k as f64 * 0.1 % 1.0));
        x.push(V2::new(0.999999999, k as f64 * 0.1 % 1.0));
    }
    let nl = NeighbourList::build(&x, &dom, radius, 0.0, &|_, _| true);
    for i in 0..x.len() {
        let mut got: Vec<usize> = nl.of(i).iter().map(|&j| j as usize).collect();
        got.sort();
        assert_eq!(got, brute_force(&x, &dom, radius, i), "particle {i} at {:?}", x[i]);
    }
    // An open domain (grid from the bounding box) as well.
    let open = Domain {
        periodic: [false, false],
        ..dom
    };
    let nl = NeighbourList::build(&x, &open, radius, 0.0, &|_, _| true);
    for i in (0..x.len()).step_by(7) {
        let mut got: Vec<usize> = nl.of(i).iter().map(|&j| j as usize).collect();
        got.sort();
        assert_eq!(got, brute_force(&x, &open, radius, i));
    }
}

#[test]
fn renormalisation_is_identity_and_lambda_one_inside_a_full_lattice() {
    let case = tg_case(&["initial.perturb=0"]);
    let mut s = deltafish::setup::build(&case);
    s.surface(None);
    for i in 0..s.parts.n_fluid {
        // Volumes m/ρ vary by ±0.5 % with the initial Taylor–Green pressure (p/(ρ0 c0²));
        // measured max |λ − 1| = 3.8e-3.
        assert!((s.parts.lambda[i] - 1.0).abs() < 6e-3, "λ = {}", s.parts.lambda[i]);
        assert!((s.parts.l[i] - M2::identity()).abs().max() < 6e-3);
        assert_eq!(s.parts.class[i], SurfaceClass::Interior);
    }
}

#[test]
fn classes_of_a_half_filled_periodic_strip() {
    // Periodic in x, fluid in the lower half of [0,1]² (a flat free surface on top at y = 0.5).
    let dx = 0.02;
    let dom = Domain {
        min: V2::new(0.0, 0.0),
        max: V2::new(1.0, 1.0),
        periodic: [true, false],
    };
    let mut parts = Particles::default();
    for j in 0..25 {
        for i in 0..50 {
            let x = V2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
            parts.push(Kind::Fluid, x, V2::zeros(), 1.0, 0.0, dx * dx);
        }
    }
    let case = tg_case(&[]);
    let params = setup::params(&case);
    let mut s = Solver::new(params.clone(), dom, parts.clone());
    s.surface(None);
    // Rows by position (the solver reorders particles by cell).
    let rows = |s: &Solver, j: usize| -> Vec<usize> {
        (0..s.parts.n_fluid)
            .filter(|&i| ((s.parts.x[i].y / dx) - 0.5).round() as usize == j)
            .collect()
    };
    let row = |j: usize| rows(&s, j);
    assert_eq!(row(24).len(), 50);
    for i in row(24) {
        assert_eq!(
            s.parts.class[i],
            SurfaceClass::FreeSurface,
            "top row, λ = {}",
            s.parts.lambda[i]
        );
        let n = s.parts.normal[i];
        assert!(n.y > (10f64).to_radians().cos(), "top-row normal {n:?} not up");
    }
    // The row below (λ measured 0.70) is near surface; from the third row down λ > 0.75
    // (measured 0.94) and the rest is interior, down to the bottom surface's own layers.
    for i in row(23) {
        assert_eq!(s.parts.class[i], SurfaceClass::NearSurface, "λ = {}", s.parts.lambda[i]);
    }
    for j in 3..=22 {
        for i in row(j) {
            assert_eq!(
                s.parts.class[i],
                SurfaceClass::Interior,
                "row {j}: λ = {}",
                s.parts.lambda[i]
            );
        }
    }
    // With λ alone (eq. 15's thresholds) the flat surface's top row has λ ≈ 0.5: near surface.
    let mut p2 = params;
    p2.detector = deltafish::terms::shifting::SurfaceDetector::Lambda;
    let mut s = Solver::new(p2, dom, parts);
    s.surface(None);
    for i in rows(&s, 24) {
        assert!((s.parts.lambda[i] - 0.5).abs() < 0.01, "λ = {}", s.parts.lambda[i]);
        assert_eq!(s.parts.class[i], SurfaceClass::NearSurface);
    }
}

fn run_rows(case: &Case, steps: Option<u64>) -> run::Summary {
    run::run(
        case,
        &Options {
            out_dir: None,
            progress: false,
            max_steps: steps,
        },
    )
    .unwrap()
}

#[test]
fn one_and_two_threads_give_bitwise_identical_series() {
    let case = tg_case(&["time.t_end=0.1", "output.every=0.01"]);
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let a = one.install(|| run_rows(&case, None));
    let b = two.install(|| run_rows(&case, None));
    assert_eq!(a.rows.len(), 11);
    for (ra, rb) in a.rows.iter().zip(&b.rows) {
        let ba: Vec<u64> = ra.iter().map(|v| v.to_bits()).collect();
        let bb: Vec<u64> = rb.iter().map(|v| v.to_bits()).collect();
        assert_eq!(ba, bb);
    }
}

#[test]
fn every_case_file_loads_and_runs_two_steps() {
    let mut n = 0;
    for e in std::fs::read_dir("cases").unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_some_and(|x| x == "toml") {
            let case = Case::load(&path, &[]).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let s = run_rows(&case, Some(2));
            assert_eq!(s.steps, 2, "{}", path.display());
            assert_eq!(s.ending, run::Ending::Completed);
            n += 1;
        }
    }
    assert!(n >= 1);
}

#[test]
fn taylor_green_re100_nx50_matches_the_exact_solution() {
    // Issue 2: linf ≤ 3 %, l1 ≤ 3 %, KE/KE_exact in [0.95, 1.06] at t = 2, nx = 50, default
    // perturbed lattice. Measured (seed 1): docs/validation/taylor_green.md.
    let case = tg_case(&[]);
    let s = run_rows(&case, None);
    let (linf, l1, ke) = (
        s.last("linf").unwrap(),
        s.last("l1").unwrap(),
        s.last("ke_ratio").unwrap(),
    );
    assert!((s.last("t").unwrap() - 2.0).abs() < 1e-12);
    assert!(linf <= 0.03, "linf = {linf}");
    assert!(l1 <= 0.03, "l1 = {l1}");
    assert!((0.95..=1.06).contains(&ke), "KE/KE_exact = {ke}");
    // Mass is conserved exactly (equal, fixed particle masses).
    let m0 = s.rows[0][5];
    assert_eq!(s.last("mass").unwrap(), m0);
}

#[test]
fn shifting_rescues_the_perfect_lattice() {
    // On a perfect lattice the strain squeezes particles into lines that break up and dump
    // energy. δ+-SPH keeps KE/KE_exact ≥ 0.75 (measured 0.789); δ-SPH loses most of it (0.138).
    let plus = run_rows(&tg_case(&["initial.perturb=0"]), None)
        .last("ke_ratio")
        .unwrap();
    let plain = run_rows(&tg_case(&["initial.perturb=0", "scheme.shifting=\"none\""]), None)
        .last("ke_ratio")
        .unwrap();
    assert!(plus >= 0.75, "δ+-SPH KE/KE_exact = {plus}");
    assert!(plain < 0.5, "δ-SPH KE/KE_exact = {plain}");
}

#[test]
fn lane_kernels_equal_the_scalar_ones_and_vanish_beyond_the_support() {
    use deltafish::math::F4;
    let k = WendlandC2::new(0.02);
    let (mut ew, mut ef) = (0.0f64, 0.0f64);
    for n in 0..300 {
        let r = n as f64 * 2.5 * k.h / 299.0;
        let (w, f) = (k.w4(F4::splat(r)).0[0], k.grad_factor4(F4::splat(r)).0[0]);
        ew = ew.max((w - k.w(r)).abs() / k.w(0.0));
        ef = ef.max((f - k.grad_factor(r)).abs() / k.grad_factor(0.0));
        // Same formula, products in another order: measured at most 2.1e-16 of W(0), F(0).
        assert!(
            (w - k.w(r)).abs() <= 1e-14 * k.w(0.0),
            "W at r = {r}: {w} vs {}",
            k.w(r)
        );
        assert!(
            (f - k.grad_factor(r)).abs() <= 1e-14 * k.grad_factor(0.0),
            "F at r = {r}: {f} vs {}",
            k.grad_factor(r)
        );
        if r >= 2.0 * k.h {
            assert_eq!((w, f), (0.0, 0.0));
        }
    }
    eprintln!("largest differences relative to W(0), F(0): {ew:.1e}, {ef:.1e}");
}
