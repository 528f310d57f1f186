//! What a case derives without running it (`deltafish explain`, and run.json's `derived`):
//! particle counts, Δx, h, c0, Ma, Re, Δt and its limit, each body's figures, and a closed
//! tank's acoustic modes against the swimmers' tail-beat harmonics.

use crate::case::Case;
use crate::setup;
use serde_json::json;

/// Derived quantities of a case, for `explain` and run.json.
pub fn derived(case: &Case) -> serde_json::Value {
    let p = setup::params(case);
    let (parts, bodies) = setup::particles_and_bodies(case);
    // A refined run's bodies are carried by its finest level (docs/model.md, "Refinement").
    let finest = case.refinement.as_ref().map(|r| {
        let mut c = case.clone();
        c.discretisation.dx /= f64::powi(2.0, r.boxes.len() as i32);
        c
    });
    let bodies = finest.as_ref().map_or(bodies, |c| {
        let d = c.derived();
        c.bodies
            .iter()
            .map(|b| setup::body(b, c.fluid.rho0, d.dx, d.support))
            .collect()
    });
    let body_dx = finest.as_ref().map_or(p.dx, |c| c.discretisation.dx);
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
                "tail_ghosts": b.tail_ghosts,
                "free": free,
                "coupling": b.coupling,
                "pressure_reference": b.pressure_reference,
                "pressure_form": b.pressure_form,
                "l_over_dx": b.length / body_dx,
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
                        // (At most 512 each: the case's checks keep fk within a few hundred modes.)
                        let upto = |l: f64| ((4.0 * fk * l / p.eos.c0).ceil() as u32 + 1).min(512);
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
    let d = case.derived();
    let stable = |h: f64| crate::timestep::stable_dt(p.cfl, h, p.eos.c0, case.fluid.u_ref, p.nu, g);
    // A refined run steps every level at the finest level's Δt (docs/model.md, "Refinement").
    let levels = case.refinement.as_ref().map_or(0, |r| r.boxes.len());
    let (dt, limit) = stable(p.h / f64::powi(2.0, levels as i32));
    let refinement = case.refinement.as_ref().map(|r| {
        let hr = case.discretisation.h_over_dx;
        r.boxes
            .iter()
            .enumerate()
            .map(|(k, b)| {
                let dx = d.dx / f64::powi(2.0, k as i32 + 1);
                let band = 2.0 * hr * dx + dx;
                let cells = |a: usize| ((b.max[a] - b.min[a] + 2.0 * band) / dx).round();
                json!({
                    "level": k + 1,
                    "dx_m": dx,
                    "h_m": hr * dx,
                    "box_m": [b.min, b.max],
                    "band_m": band,
                    "n_fluid_about": (cells(0) * cells(1)) as u64,
                    "own_dt_s": stable(hr * dx).0,
                    "follows_body": r.follow,
                })
            })
            .collect::<Vec<_>>()
    });
    json!({
        "n_fluid": parts.n_fluid,
        "n_ghost": parts.len() - parts.n_fluid,
        "dx_m": d.dx,
        "h_m": d.h,
        "support_radius_m": d.support,
        "c0_m_per_s": d.c0,
        "mach": d.mach,
        "reynolds": d.reynolds,
        "l_ref_m": case.l_ref(),
        "cfl": p.cfl,
        "dt_s": dt,
        "dt_limit": limit.name(),
        "steps_to_t_end": (case.time.t_end / dt).ceil(),
        "output_every_s": case.output_every(),
        "integrator": format!("{:?}", case.time.integrator).to_lowercase(),
        "bodies": bodies,
        "tank_acoustic_modes": tank,
        "refinement_levels": refinement,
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
/// the incompressible fish it models would not feel (docs/model.md, "Absorbing layer").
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
