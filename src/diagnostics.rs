//! Scalar diagnostics written to series.csv (one row per output time) and to `/plots`.

use crate::case::Case;
use crate::exact::TaylorGreen;
use crate::scheme::Solver;
use crate::V2;

/// A series column: name (also the `/plots/<name>` entity) and unit.
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    pub name: String,
    pub unit: &'static str,
}

fn col(name: &str, unit: &'static str) -> Column {
    Column {
        name: name.into(),
        unit,
    }
}

/// What a case samples beyond the basic columns.
#[derive(Clone, Debug)]
pub struct Extras {
    pub tg: Option<TaylorGreen>,
    /// (column name, the points whose probe pressures the column averages, whether a negative
    /// pressure counts as 0).
    pub probes: Vec<(String, Vec<V2>, bool)>,
    /// Left wall position for `front_x` (m), if the case asks for the front.
    pub front_from: Option<f64>,
    /// KE at t = 0 (J/m).
    pub ke0: f64,
}

impl Extras {
    pub fn of(case: &Case, ke0: f64) -> Self {
        Extras {
            tg: crate::setup::taylor_green(case),
            probes: case
                .diagnostics
                .probes
                .iter()
                .map(|p| {
                    (
                        p.name.clone(),
                        p.points().into_iter().map(|x| V2::new(x[0], x[1])).collect(),
                        p.clip,
                    )
                })
                .collect(),
            front_from: case.diagnostics.front.then_some(case.domain.min[0]),
            ke0,
        }
    }
}

/// The columns of a case's series.
pub fn columns_of(case: &Case) -> Vec<Column> {
    let mut c = columns(crate::setup::taylor_green(case).is_some());
    if case.diagnostics.front {
        c.push(col("front_x", "m"));
    }
    for p in &case.diagnostics.probes {
        c.push(Column {
            name: p.name.clone(),
            unit: "Pa",
        });
    }
    for b in &case.bodies {
        c.extend(body_columns(&b.name));
    }
    c
}

/// The columns of bodies.csv, one row per step: `t`, `step`, `dt`, then every body's.
pub fn step_columns(case: &Case) -> Vec<Column> {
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
        c.extend(body_columns(&b.name));
    }
    c
}

/// The row of bodies.csv after a step, in the order of `step_columns`.
pub fn step_row(s: &Solver) -> Vec<f64> {
    let mut row = vec![s.t, s.step as f64, s.dt];
    for b in &s.bodies {
        row.extend(body_values(b));
    }
    row
}

/// The columns of one body, `body.<name>.<quantity>` (docs/outputs.md lists them): the head's position
/// and velocity, heading and its rate, the fluid's force (total, and x split into pressure and
/// viscous parts), torque about the centroid, and the power the body spends on the fluid.
pub fn body_columns(name: &str) -> Vec<Column> {
    BODY_QUANTITIES
        .iter()
        .map(|(q, unit)| Column {
            name: format!("body.{name}.{q}"),
            unit,
        })
        .collect()
}

/// (quantity, unit) of each body column, in order.
pub const BODY_QUANTITIES: [(&str, &str); 17] = [
    ("x", "m"),
    ("y", "m"),
    ("vx", "m/s"),
    ("vy", "m/s"),
    ("theta", "rad"),
    ("omega", "rad/s"),
    ("fx", "N/m"),
    ("fy", "N/m"),
    ("torque", "N"),
    ("fx_pressure", "N/m"),
    ("fx_viscous", "N/m"),
    ("power", "W/m"),
    ("fx_per_pa", "m"),
    ("fx_pressure_q1", "N/m"),
    ("fx_pressure_q2", "N/m"),
    ("fx_pressure_q3", "N/m"),
    ("fx_pressure_q4", "N/m"),
];

/// One body's values, in the order of `BODY_QUANTITIES` (forces: the mean over the last step).
pub fn body_values(b: &crate::body::Body) -> [f64; 17] {
    let f = &b.step_force;
    [
        b.x.x,
        b.x.y,
        b.v.x,
        b.v.y,
        b.phi - std::f64::consts::PI,
        b.omega,
        f.f.x,
        f.f.y,
        f.torque,
        f.f_pressure.x,
        f.f_viscous.x,
        f.power,
        f.per_pa.x,
        f.fx_pressure_quarters[0],
        f.fx_pressure_quarters[1],
        f.fx_pressure_quarters[2],
        f.fx_pressure_quarters[3],
    ]
}

/// The Shepard-weighted fluid pressure around a point (Pa): Σ p_j W_j V_j / Σ W_j V_j over the
/// fluid within 2h; 0 if no fluid is there.
pub fn probe_pressure(s: &Solver, at: V2) -> f64 {
    let k = &s.params.kernel;
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..s.parts.n_fluid {
        let r = (s.parts.x[i] - at).norm();
        if r < k.support() {
            let wv = k.w(r) * s.parts.m[i] / s.parts.rho[i];
            num += s.parts.p[i] * wv;
            den += wv;
        }
    }
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

/// The basic columns (+ Taylor–Green errors).
pub fn columns(tg: bool) -> Vec<Column> {
    let mut c = vec![
        col("t", "s"),
        col("step", "-"),
        col("dt", "s"),
        col("kinetic_energy", "J/m"),
        col("max_speed", "m/s"),
        col("mass", "kg/m"),
        col("shifts_clamped", "-"),
        col("free_surface_particles", "-"),
    ];
    if tg {
        c.extend([col("linf", "-"), col("l1", "-"), col("p_l1", "-"), col("ke_ratio", "-")]);
    }
    c
}

/// Σ ½ m |u|² over the fluid (J per metre of span), summed in index order.
pub fn kinetic_energy(s: &Solver) -> f64 {
    let nf = s.parts.n_fluid;
    (0..nf).map(|i| 0.5 * s.parts.m[i] * s.parts.u[i].norm_squared()).sum()
}

/// Taylor–Green errors as PySPH reports them (docs/outputs.md): (linf, l1, p_l1).
pub fn taylor_green_errors(s: &Solver, tg: &TaylorGreen) -> (f64, f64, f64) {
    let nf = s.parts.n_fluid;
    let t = s.t;
    let umax_exact = tg.max_speed(t);
    let umax = crate::integrator::max_speed(&s.parts.u[..nf]);
    let linf = (umax - umax_exact).abs() / umax_exact;
    // Per particle; a refined run's view weights each by its volume m/ρ, so that a finer
    // level's four particles per coarse one count for the area they cover.
    let wt = |i: usize| match s.shown {
        Some(_) => s.parts.m[i] / s.parts.rho[i],
        None => 1.0,
    };
    let (mut num, mut den) = (0.0, 0.0);
    let (mut pmean, mut wsum) = (0.0, 0.0);
    for i in 0..nf {
        let ue = tg.velocity(s.parts.x[i], t).norm();
        let w = wt(i);
        num += w * (s.parts.u[i].norm() - ue).abs();
        den += w * ue;
        pmean += w * s.parts.p[i];
        wsum += w;
    }
    pmean /= wsum;
    let l1 = num / den;
    let (mut perr, mut pmax) = (0.0, 0.0f64);
    for i in 0..nf {
        let pe = tg.pressure(s.parts.x[i], t);
        perr += wt(i) * (s.parts.p[i] - pmean - pe).abs();
        pmax = pmax.max(pe.abs());
    }
    let p_l1 = perr / wsum / pmax;
    (linf, l1, p_l1)
}

/// One row of the series, in the order of `columns_of`.
pub fn sample_all(s: &Solver, x: &Extras) -> Vec<f64> {
    let mut row = sample(s, x.tg.as_ref(), x.ke0);
    if let Some(x0) = x.front_from {
        let front = (0..s.parts.n_fluid).fold(f64::NEG_INFINITY, |m, i| m.max(s.parts.x[i].x));
        row.push(front - x0);
    }
    for (_, pts, clip) in &x.probes {
        let p = |at| {
            let p = probe_pressure(s, at);
            if *clip {
                p.max(0.0)
            } else {
                p
            }
        };
        row.push(pts.iter().map(|&at| p(at)).sum::<f64>() / pts.len() as f64);
    }
    for b in &s.bodies {
        row.extend(body_values(b));
    }
    row
}

/// The basic row, in the order of `columns`.
pub fn sample(s: &Solver, tg: Option<&TaylorGreen>, ke0: f64) -> Vec<f64> {
    let nf = s.parts.n_fluid;
    let ke = kinetic_energy(s);
    let mass: f64 = s.parts.m[..nf].iter().sum();
    let umax = crate::integrator::max_speed(&s.parts.u[..nf]);
    let free = s.class_counts()[2];
    let mut row = vec![
        s.t,
        s.step as f64,
        s.dt_stable,
        ke,
        umax,
        mass,
        s.clamped_shifts as f64,
        free as f64,
    ];
    if let Some(tg) = tg {
        let (linf, l1, p_l1) = taylor_green_errors(s, tg);
        row.extend([linf, l1, p_l1, ke / (ke0 * tg.ke_ratio(s.t))]);
    }
    row
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_segment_sensor_reads_the_mean_pressure_over_its_face() {
        // The hydrostatic tank at t = 0 (lattice start, p = ρ0 g (0.5 m − y)): a sensor on the left
        // wall from y = 0.1 to 0.3 m reads the pressure at its middle, ρ0 g 0.3 m = 2943 Pa, as a
        // linear field must average; a point probe at y = 0.2 m reads the same. Measured: all
        // three 2943.0 Pa (the Shepard sum at a wall sees fluid on one side only, but the field
        // does not vary along x). Tolerance 0.5 %.
        let sets = vec![
            r#"diagnostics.probes=[{name="s",at=[0.0,0.1],to=[0.0,0.3]},{name="m",at=[0.0,0.2]},{name="s3",at=[0.0,0.1],to=[0.0,0.3],points=3}]"#.to_string(),
        ];
        let case = Case::load(std::path::Path::new("cases/hydrostatic.toml"), &sets).unwrap();
        assert_eq!(
            case.diagnostics.probes[2].points(),
            vec![[0.0, 0.1 + 0.2 / 6.0], [0.0, 0.2], [0.0, 0.3 - 0.2 / 6.0]]
        );
        let s = crate::setup::build(&case);
        let x = Extras::of(&case, 0.0);
        let cols = columns_of(&case);
        let row = sample_all(&s, &x);
        let get = |n: &str| row[cols.iter().position(|c| c.name == n).unwrap()];
        let exact = 1000.0 * 9.81 * 0.3;
        let pts: Vec<f64> = case.diagnostics.probes[0]
            .points()
            .iter()
            .map(|p| probe_pressure(&s, V2::new(p[0], p[1])))
            .collect();
        eprintln!(
            "sensor {:.1} Pa, point {:.1} Pa, 3-point {:.1} Pa, exact {exact:.1} Pa",
            get("s"),
            get("m"),
            get("s3")
        );
        assert_eq!(pts.len(), crate::case::SENSOR_POINTS);
        assert!((get("s") - pts.iter().sum::<f64>() / pts.len() as f64).abs() < 1e-9);
        for n in ["s", "m", "s3"] {
            assert!(
                (get(n) / exact - 1.0).abs() < 0.005,
                "{n}: {} Pa against {exact} Pa",
                get(n)
            );
        }
        // The ends of the segment read the pressure there, not the mean.
        assert!((probe_pressure(&s, V2::new(0.0, 0.1)) / (1000.0 * 9.81 * 0.4) - 1.0).abs() < 0.005);
    }

    #[test]
    fn a_clipped_sensor_reads_suction_as_zero_and_a_point_without_fluid_as_zero() {
        // The hydrostatic tank with its pressure field shifted by −5 kPa: the unclipped sensor
        // reads ρ0 g (0.5 − 0.2) − 5000 = −2057 Pa, the clipped one counts each point's negative
        // pressure as 0; a clipped sensor straddling the free surface (y = 0.45 … 0.6 m, two thirds
        // of it in air) averages the fluid half's positive pressure with zeros for the points with
        // no fluid in reach.
        let sets = vec![
            r#"diagnostics.probes=[{name="raw",at=[0.0,0.1],to=[0.0,0.3]},{name="clipped",at=[0.0,0.1],to=[0.0,0.3],clip=true},{name="top",at=[0.0,0.45],to=[0.0,0.6],clip=true}]"#.to_string(),
        ];
        let case = Case::load(std::path::Path::new("cases/hydrostatic.toml"), &sets).unwrap();
        let mut s = crate::setup::build(&case);
        let x = Extras::of(&case, 0.0);
        let cols = columns_of(&case);
        let get = |row: &[f64], n: &str| row[cols.iter().position(|c| c.name == n).unwrap()];
        let row = sample_all(&s, &x);
        let top = get(&row, "top");
        let pts = case.diagnostics.probes[2].points();
        let by_point: Vec<f64> = pts
            .iter()
            .map(|p| probe_pressure(&s, V2::new(p[0], p[1])).max(0.0))
            .collect();
        assert!(by_point.iter().filter(|&&p| p == 0.0).count() >= 3, "{by_point:?}");
        assert!((top - by_point.iter().sum::<f64>() / 10.0).abs() < 1e-9);
        let nf = s.parts.n_fluid;
        for p in &mut s.parts.p[..nf] {
            *p -= 5000.0;
        }
        let row = sample_all(&s, &x);
        let raw = get(&row, "raw");
        assert!(
            (raw - (1000.0 * 9.81 * 0.3 - 5000.0)).abs() < 0.005 * 5000.0,
            "raw {raw} Pa"
        );
        assert_eq!(get(&row, "clipped"), 0.0);
    }
}
