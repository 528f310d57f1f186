//! Unit tests of the scheme. The blocked pair loops against the one-pair-at-a-time form of the same terms (the
//! functions of `terms::*` through `PairCtx::pairs`): they differ only in the order of the
//! sums.
use super::passes::*;
use super::*;
use crate::case::Case;
use crate::terms::continuity::Diffusion;
use crate::terms::renormalisation as renorm;
use crate::terms::{continuity, momentum, shifting};

fn solver(path: &str, sets: &[&str]) -> Solver {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    crate::setup::build(&Case::load(&path, &sets).unwrap())
}

/// Largest |a − b| over all entries, relative to the largest |a|.
fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

fn rhs_reference(s: &Solver) -> (Vec<f64>, Vec<f64>) {
    let (ctx, parts, vol, p) = (s.ctx(), &s.parts, &s.vol, &s.params);
    let nf = parts.n_fluid;
    let k_mu = K_VISCOUS * p.eos.rho0 * p.nu;
    let (mut drho, mut du) = (vec![0.0; nf], vec![0.0; 2 * nf]);
    for i in 0..nf {
        let (pi, rhoi, ui, gi) = (parts.p[i], parts.rho[i], parts.u[i], parts.grad_rho[i]);
        let sum_form = takes_sum_form(parts, i, p, &s.cut_mask);
        let (mut div, mut diff, mut acc) = (0.0, 0.0, V2::zeros());
        ctx.pairs(i, s.nl.of(i), |j, d, _, f| {
            let gw = d * f;
            let u_ji = parts.u[j] - ui;
            div += continuity::divergence([u_ji.x, u_ji.y], [gw.x, gw.y], vol[j]);
            if j < nf {
                let (rho_j, g_j) = (parts.rho[j], parts.grad_rho[j]);
                let psi = match p.diffusion {
                    Diffusion::MolteniColagrossi2009 => continuity::psi_molteni_colagrossi(rho_j, rhoi),
                    Diffusion::Antuono2010 => {
                        continuity::psi_antuono(rho_j, rhoi, [g_j.x, g_j.y], [gi.x, gi.y], [d.x, d.y])
                    }
                };
                diff += continuity::diffusion(psi, f, vol[j]);
            }
            let (f_ij, visc) = momentum_pair_terms(parts, nf, k_mu, pi, ui, sum_form, j, d);
            acc += gw * momentum::pair_weight(f_ij, visc, vol[j]);
        });
        drho[i] = -rhoi * div + p.delta * p.h * p.eos.c0 * diff;
        let a = acc / rhoi + p.gravity;
        du[2 * i] = a.x;
        du[2 * i + 1] = a.y;
    }
    (drho, du)
}

fn check(path: &str, sets: &[&str]) {
    let mut s = solver(path, sets);
    // A few steps so the state is no longer a lattice (and, with bodies, the body moved).
    for _ in 0..3 {
        crate::integrator::step(&mut s, f64::INFINITY).unwrap();
    }
    s.rhs();
    // Antuono's ⟨∇ρ⟩^L (and λ) from the moment pass.
    let (ctx, nf) = (s.ctx(), s.parts.n_fluid);
    let (mut g_ref, mut lam_ref) = (vec![0.0; 2 * nf], vec![0.0; nf]);
    for i in 0..nf {
        let (b, g) = renorm::moment_matrix_and_gradient(&ctx, &s.vol, &s.parts.rho, i, s.nl.of(i));
        let (l, lam) = renorm::correction(&b);
        let g = l * g;
        (g_ref[2 * i], g_ref[2 * i + 1], lam_ref[i]) = (g.x, g.y, lam);
    }
    let g_b: Vec<f64> = s.parts.grad_rho[..nf].iter().flat_map(|v| [v.x, v.y]).collect();
    let (e_g, e_lam0) = if s.params.diffusion.needs_gradient() {
        (rel_diff(&g_ref, &g_b), rel_diff(&lam_ref, &s.parts.lambda[..nf]))
    } else {
        (0.0, 0.0)
    };
    let (drho, du) = rhs_reference(&s);
    let du_b: Vec<f64> = s.du.iter().flat_map(|v| [v.x, v.y]).collect();
    let (e_rho, e_u) = (rel_diff(&drho, &s.drho), rel_diff(&du, &du_b));
    // Shifting pass: B, λ, the raw shift and the normals.
    let u_max = crate::integrator::max_speed(&s.parts.u[..s.parts.n_fluid]);
    let c = u_max * s.dt / s.params.h;
    s.surface(Some(c));
    let (ctx, parts, vol, h) = (s.ctx(), &s.parts, &s.vol, s.params.h);
    let nf = parts.n_fluid;
    let (mut lam, mut sh, mut nrm) = (vec![0.0; nf], vec![0.0; 2 * nf], vec![0.0; 2 * nf]);
    for i in 0..nf {
        let nb = s.nl.of(i);
        lam[i] = renorm::correction(&renorm::moment_matrix(&ctx, vol, i, nb)).1;
        let mut r = V2::zeros();
        ctx.pairs(i, nb, |j, d, rr, f| {
            r += d * s
                .params
                .sun
                .pair_weight(f, s.params.kernel.w(rr), parts.m[j], parts.rho[j], parts.rho[i])
        });
        let r = r * (-c * (2.0 * h) * (2.0 * h));
        let n = shifting::normal(
            renorm::gradient_over(&ctx, vol, &parts.lambda, &parts.l[i], i, nb, nf),
            h,
        );
        (sh[2 * i], sh[2 * i + 1], nrm[2 * i], nrm[2 * i + 1]) = (r.x, r.y, n.x, n.y);
    }
    let sh_b: Vec<f64> = s.shift.iter().flat_map(|v| [v.x, v.y]).collect();
    let nrm_b: Vec<f64> = parts.normal[..nf].iter().flat_map(|v| [v.x, v.y]).collect();
    let (e_lam, e_sh, e_n) = (
        rel_diff(&lam, &parts.lambda[..nf]),
        rel_diff(&sh, &sh_b),
        rel_diff(&nrm, &nrm_b),
    );
    // Positions unchanged: the output pass must give the same λ.
    // The output pass (B, L, λ without the shift).
    s.surface(None);
    let lam_out = rel_diff(&lam, &s.parts.lambda[..nf]);
    // The frames' vorticity.
    let e_w = rel_diff(&s.vorticity_scalar(), &s.vorticity());
    eprintln!("{path}: relative differences dρ/dt {e_rho:.1e}, du/dt {e_u:.1e}, ∇ρ {e_g:.1e} (λ {e_lam0:.1e}), λ {e_lam:.1e} / {lam_out:.1e}, δr {e_sh:.1e}, n {e_n:.1e}, ω {e_w:.1e}");
    // Round-off of reordered sums of about 50 terms (measured at most 2.1e-14).
    for (what, e) in [
        ("drho", e_rho),
        ("du", e_u),
        ("grad_rho", e_g),
        ("lambda (rhs)", e_lam0),
        ("lambda", e_lam),
        ("lambda (output)", lam_out),
        ("shift", e_sh),
        ("normal", e_n),
        ("vorticity", e_w),
    ] {
        assert!(e < 1e-12, "{path}: {what} differs by {e:e}");
    }
}

/// The AVX2 and the portable builds of the pair loops give the same bits (same IEEE
/// operations in the same order). On a CPU without AVX2 both runs take the portable path.
#[test]
fn avx2_and_portable_builds_agree_bitwise() {
    use std::sync::atomic::Ordering;
    let run = |portable: bool| {
        block::PORTABLE_ONLY.store(portable, Ordering::Relaxed);
        let mut s = solver(
            "cases/dam_break.toml",
            &["discretisation.dx=0.04", "scheme.diffusion=\"antuono\""],
        );
        for _ in 0..3 {
            crate::integrator::step(&mut s, f64::INFINITY).unwrap();
        }
        block::PORTABLE_ONLY.store(false, Ordering::Relaxed);
        (
            s.parts.x.clone(),
            s.parts.u.clone(),
            s.parts.rho.clone(),
            s.parts.lambda.clone(),
        )
    };
    assert!(run(true) == run(false));
}

#[test]
fn blocked_loops_equal_pairwise_taylor_green() {
    check("cases/taylor_green.toml", &["discretisation.dx=0.04"]);
}

#[test]
fn blocked_loops_equal_pairwise_dam_break_with_walls_and_antuono() {
    check(
        "cases/dam_break.toml",
        &["discretisation.dx=0.04", "scheme.diffusion=\"antuono\""],
    );
}

#[test]
fn blocked_loops_equal_pairwise_fish_with_cut() {
    // The absorbing layer is no pair term (the reference has none of it): off here.
    check(
        "cases/fish.toml",
        &["discretisation.dx=0.0296", "domain.absorbing_layer=0.0"],
    );
}

#[test]
fn blocked_loops_equal_pairwise_fish_with_own_side_tail() {
    check(
        "cases/fish.toml",
        &[
            "discretisation.dx=0.0296",
            "domain.absorbing_layer=0.0",
            "bodies[0].tail_ghosts=\"own_side\"",
        ],
    );
}

#[test]
fn the_tensile_switch_acts_on_interior_fluid_in_tension_and_can_be_turned_off() {
    // Still fluid at a uniform −1 kPa on Taylor–Green's perturbed periodic lattice (every
    // particle interior): the difference form −(p_j − p_i) gives no force at all; the sum
    // form −(p_j + p_i) gives the lattice's disorder times 2|p| (the attraction behind the
    // tensile instability). `scheme.tensile_switch = "off"` must give the sum form.
    // Measured (Δx = 0.04): max |du/dt| exactly 0 with the switch, 26.4 m/s² without.
    let run = |switch: &str| {
        let set = format!("scheme.tensile_switch=\"{switch}\"");
        let mut s = solver("cases/taylor_green.toml", &["discretisation.dx=0.04", &set]);
        let eos = s.params.eos;
        for i in 0..s.parts.n_fluid {
            s.parts.rho[i] = eos.density(-1000.0);
            s.parts.u[i] = V2::zeros();
        }
        s.rhs();
        s.du[..s.parts.n_fluid].iter().fold(0.0f64, |m, a| m.max(a.norm()))
    };
    let (on, off) = (run("interior"), run("off"));
    eprintln!("max |du/dt| at −1 kPa: switch on {on:e}, off {off:e} m/s²");
    assert!(on < 1e-9, "difference form in uniform tension: |du/dt| = {on:e} m/s²");
    assert!(
        off > 1e3 * on.max(1e-12),
        "sum form in uniform tension should feel the disorder: {off:e} m/s²"
    );
}

#[test]
fn a_background_pressure_starts_still_water_at_rho0_and_its_ghosts_at_p_b() {
    // `fluid.background_pressure = 5 kPa` in the closed fish tank: p = c0²(ρ − ρ0) + p_b, so
    // water at rest starts at ρ0 with p = p_b, and the ghosts' extrapolated pressure
    // (eq. 19, still fluid, no gravity) is p_b, their density (inverse EOS) ρ0. Measured:
    // |p − p_b| ≤ 3.6·10⁻¹² Pa, ρ = ρ0 exactly.
    let mut s = solver("cases/fish.toml", &["fluid.background_pressure=5000.0"]);
    let (nf, eos) = (s.parts.n_fluid, s.params.eos);
    assert!(s.parts.rho[..nf].iter().all(|&r| r == eos.rho0) && s.parts.p[..nf].iter().all(|&p| p == 5000.0));
    s.rhs();
    let n = s.parts.rho.len();
    let (dp, drho) = (nf..n).fold((0.0f64, 0.0f64), |m, g| {
        (
            m.0.max((s.parts.p[g] - 5000.0).abs()),
            m.1.max((s.parts.rho[g] - eos.rho0).abs()),
        )
    });
    eprintln!("ghosts: max |p − p_b| {dp:e} Pa, max |ρ − ρ0| {drho:e} kg/m³");
    assert!(
        dp < 1e-6 && drho < 1e-9,
        "ghosts: |p − p_b| {dp:e} Pa, |ρ − ρ0| {drho:e} kg/m³"
    );
}

#[test]
fn a_background_pressure_stirs_still_water_round_a_body_unless_it_takes_the_difference_form() {
    // A uniform pressure exerts no force in the continuum. The still fish of `fish_towed`
    // (h_max = 0, not towed, lattice start) in water at p = p_b = 5 kPa: eq. 10's sum form
    // turns p_b into force wherever Σ_j ∇W_ij V_j ≠ 0 — round the body (a Cartesian fluid
    // lattice against body-fitted ghosts) and most behind the cut tail's tip — and the
    // water starts to move; the tank's walls stay still. Measured after 10 steps: max |u|
    // 0.621 m/s (behind the tail tip) with `eq10`, 0.038 with `difference`; 3·10⁻¹² at
    // p_b = 0. Bounds 0.3 and 0.1 m/s.
    let run = |form: &str, pb: f64| {
        let sets = [
            format!("scheme.near_body_form=\"{form}\""),
            format!("fluid.background_pressure={pb:?}"),
            "initial.perturb=0.0".to_string(),
            "bodies[0].undulation.h_max=0.0".to_string(),
            "bodies[0].velocity=[0.0, 0.0]".to_string(),
        ];
        let sets: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
        let mut s = solver("cases/fish_towed.toml", &sets);
        for _ in 0..10 {
            crate::integrator::step(&mut s, f64::INFINITY).unwrap();
        }
        crate::integrator::max_speed(&s.parts.u[..s.parts.n_fluid])
    };
    let (eq10, diff, still) = (run("eq10", 5000.0), run("difference", 5000.0), run("eq10", 0.0));
    eprintln!(
        "max |u| after 10 steps: eq10 {eq10:.4} m/s, difference {diff:.4} m/s at 5 kPa; eq10 at 0 Pa {still:e} m/s"
    );
    assert!(
        eq10 > 0.3,
        "the sum form's error at 5 kPa was measured to stir the water to 0.621 m/s: {eq10}"
    );
    assert!(diff < 0.1, "the difference form next to the body: {diff} m/s");
    assert!(still < 1e-6, "still water at p = 0 should stay still: {still:e} m/s");
}

/// The fish at t = 0 (perturbed lattice, body at rest, no acceleration) with the fluid's
/// density set to a pressure field `p(x)`; the body's force with each pressure reference.
fn force_of(sets: &[&str], p: impl Fn(V2) -> f64) -> [(V2, f64); 2] {
    ["ambient", "none"].map(|r| {
        let mut all: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        all.push(format!("bodies[0].pressure_reference=\"{r}\""));
        // The layer takes no part in the body force, and is refused with gravity.
        all.push("domain.absorbing_layer=0.0".to_string());
        let all: Vec<&str> = all.iter().map(|s| s.as_str()).collect();
        let mut s = solver("cases/fish.toml", &all);
        let eos = s.params.eos;
        for i in 0..s.parts.n_fluid {
            s.parts.rho[i] = eos.density(p(s.parts.x[i]));
        }
        s.rhs();
        s.body_forces();
        (s.bodies[0].force.f_pressure, s.bodies[0].force.per_pa.x)
    })
}

#[test]
fn a_body_feels_a_pressure_gradient_in_tension_as_in_compression() {
    // p = p0 + G (x − 1 m), G = 1 kPa/m, without gravity: −∮ p n dS = −G A x̂ whatever p0
    // (divergence theorem). With p0 = −3 kPa every fluid particle round the fish is in
    // tension, and an interior one takes eq. 10's difference form, whose share against the
    // ghosts misses its own pressure: summed in the fluid's own form the body feels the
    // gradient wrongly. Measured at L/Δx = 25 (t = 0, ambient reference, c0 = 100 m/s),
    // Fx/(−G A): sum form 0.9939 at +3 kPa, 0.9951 at −3 kPa; fluid form 0.9939 at +3 kPa
    // and −0.497 at −3 kPa (half the force, backwards). Tolerance 0.02 (0.6 % measured).
    let (g, a) = (1000.0, 0.08221 * 0.37 * 0.37);
    let mut got = vec![];
    for form in ["sum", "fluid"] {
        for p0 in [3000.0, -3000.0] {
            let set = format!("bodies[0].pressure_form=\"{form}\"");
            // c0 = 100 m/s: the density within 0.03 % of ρ0, the volumes alike at ±p0.
            let [(amb, _), _] = force_of(&[&set, "fluid.u_ref=10.0"], |x| p0 + g * (x.x - 1.0));
            got.push((form, p0, amb.x / (-g * a)));
        }
    }
    eprintln!("Fx/(−G A) by (form, p0): {got:?}");
    for &(form, p0, r) in &got {
        if form == "sum" || p0 > 0.0 {
            assert!((r - 1.0).abs() < 0.02, "{form} form at p0 = {p0} Pa: Fx = {r} of −G A");
        } else {
            assert!(r < 0.5, "the fluid form in tension was measured to feel −0.50 of the gradient (the reason for the sum form): {r} of −G A");
        }
    }
}

#[test]
fn a_uniform_pressure_pushes_no_body_and_a_hydrostatic_one_gives_the_buoyancy() {
    // Uniform 1 kPa: no force with the ambient reference (to round-off); eq. 20 summed over
    // the raw pressure gives 1 kPa × fx_per_pa. Measured at L/Δx = 25: fx_per_pa = −0.0102 m,
    // so F = (−10.2, +2.2) N/m; with the reference |F| = 5·10⁻¹⁴ N/m.
    let [(amb, _), (raw, per_pa)] = force_of(&[], |_| 1000.0);
    eprintln!("uniform 1 kPa: ambient {amb:?}, none {raw:?}, fx_per_pa {per_pa:e} m");
    assert!(amb.norm() < 1e-9, "ambient reference: {amb:?} N/m");
    assert!(
        (raw.x - 1000.0 * per_pa).abs() < 1e-9 * raw.norm().max(1.0),
        "raw force {raw:?} against p·fx_per_pa {}",
        1000.0 * per_pa
    );
    assert!(
        raw.norm() > 1.0,
        "the raw sum should feel the uniform pressure: {raw:?}"
    );
    // Hydrostatic with c0 = 100 m/s (density within 0.15 % of ρ0, so the field is linear):
    // the buoyancy ρ0 g A upward. Measured: ambient (1·10⁻⁶, 0.9996), none (−0.69, 1.31) of
    // ρ0 g A — the raw sum pushes the fish back by 76 N/m at 0.74 m depth.
    let g = 9.81;
    let sets = ["fluid.gravity=[0.0, -9.81]", "fluid.u_ref=10.0"];
    let [(amb, _), (raw, _)] = force_of(&sets, |x| 1000.0 * g * (1.48 - x.y));
    let b = 1000.0 * g * 0.08221 * 0.37 * 0.37;
    eprintln!("hydrostatic: ambient {:?}, none {:?} of ρ0 g A", amb / b, raw / b);
    assert!(
        (amb.y / b - 1.0).abs() < 0.005 && (amb.x / b).abs() < 0.005,
        "ambient reference: {:?} of ρ0 g A",
        amb / b
    );
}
