//! ParaView output (issue 6): the .vtp files parse with VTK's own XML reader (pip `vtk`, which
//! `.ci/run` installs), every field has one value per point, the values are the solver's, and
//! the .pvd times are the series' times.

use deltafish::case::Case;
use deltafish::run::{self, Options};

fn vtk_json(dir: &std::path::Path) -> serde_json::Value {
    let out = std::process::Command::new("python3")
        .arg("tests/vtk_check.py")
        .arg(dir.join("vtk"))
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "vtk_check.py failed (VTK missing? run the tests with scripts/test.sh, or pip install vtk==9.7.1): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Run `case` with `sets` into a fresh `dir`.
fn run_into(case: &str, sets: &[&str], dir: &std::path::Path) -> (Case, run::Summary) {
    let _ = std::fs::remove_dir_all(dir);
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let case = Case::load(std::path::Path::new(case), &sets).unwrap();
    let opts = Options {
        out_dir: Some(dir.to_path_buf()),
        progress: false,
        max_steps: None,
    };
    let s = run::run(&case, &opts).unwrap();
    (case, s)
}

fn col(cols: &[deltafish::diagnostics::Column], name: &str) -> usize {
    cols.iter().position(|c| c.name == name).unwrap()
}

#[test]
fn vtp_files_parse_with_vtk_and_hold_the_solvers_values_at_the_series_times() {
    let dir = std::env::temp_dir().join(format!("deltafish-vtk-{}", std::process::id()));
    let sets = ["time.t_end=0.03", "output.every=0.01", "output.vtk=true"];
    let (case, s) = run_into("cases/plate_channel.toml", &sets, &dir);
    let v = vtk_json(&dir);
    let fluid = v["particles"].as_array().unwrap();
    let body = v["body_plate"].as_array().unwrap();
    assert_eq!(fluid.len(), s.rows.len());
    assert_eq!(body.len(), s.rows.len());
    let built = deltafish::setup::build(&case);
    let n_wall = built
        .parts
        .kind
        .iter()
        .filter(|k| **k == deltafish::particles::Kind::Wall)
        .count();
    let n_body = built.bodies[0].mat.len();
    let (it, iu, ik, im, ifs) = (
        col(&s.columns, "t"),
        col(&s.columns, "max_speed"),
        col(&s.columns, "kinetic_energy"),
        col(&s.columns, "mass"),
        col(&s.columns, "free_surface_particles"),
    );
    for (k, row) in s.rows.iter().enumerate() {
        let f = &fluid[k];
        assert_eq!(f["t"].as_f64().unwrap(), row[it], "pvd time of frame {k}");
        assert_eq!(body[k]["t"].as_f64().unwrap(), row[it]);
        let n = f["n"].as_u64().unwrap() as usize;
        assert_eq!(n, s.n_fluid + n_wall);
        assert_eq!(f["verts"].as_u64().unwrap() as usize, n);
        for (name, len) in f["lengths"].as_object().unwrap() {
            assert_eq!(len.as_u64().unwrap() as usize, n, "{name}");
        }
        for name in [
            "velocity",
            "pressure",
            "density",
            "vorticity",
            "lambda",
            "class",
            "kind",
        ] {
            assert!(f["lengths"].get(name).is_some(), "field {name} missing");
        }
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-300);
        assert!(
            close(f["max_speed"].as_f64().unwrap(), row[iu]),
            "max speed {} vs {}",
            f["max_speed"],
            row[iu]
        );
        assert!(
            close(f["kinetic_energy"].as_f64().unwrap(), row[ik]),
            "KE {} vs {}",
            f["kinetic_energy"],
            row[ik]
        );
        assert!(close(f["mass"].as_f64().unwrap(), row[im]));
        assert_eq!(f["free_surface"].as_f64().unwrap(), row[ifs]);
        assert_eq!(body[k]["n"].as_u64().unwrap() as usize, n_body);
        assert!(
            (body[k]["mean_x"].as_f64().unwrap() - 0.2).abs() < 1e-9,
            "the held plate stays at x = 0.2 m"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_refined_run_writes_each_place_once_with_its_level() {
    // cases/taylor_green_refined.toml (level 1 at Δx 0.01 in [0.3, 0.7]²) for 0.06 s: the
    // particles file shows level 1 inside the box and level 0 outside it, no place twice, with
    // the series' energy and the view's mass within 0.5 % of the domain's ρ0 · 1 m² (the
    // partition's edge is a lattice line of each level, measured 0.13 % at most).
    let dir = std::env::temp_dir().join(format!("deltafish-vtk-refined-{}", std::process::id()));
    let sets = ["time.t_end=0.06", "output.every=0.02", "output.vtk=true"];
    let (_, s) = run_into("cases/taylor_green_refined.toml", &sets, &dir);
    assert_eq!(s.ending, run::Ending::Completed);
    let v = vtk_json(&dir);
    let fluid = v["particles"].as_array().unwrap();
    assert_eq!(fluid.len(), s.rows.len());
    let (ik, im) = (col(&s.columns, "kinetic_energy"), col(&s.columns, "mass"));
    for (k, row) in s.rows.iter().enumerate() {
        let f = &fluid[k];
        let levels: Vec<u64> = f["levels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_u64().unwrap())
            .collect();
        let b = &f["finest_box"];
        eprintln!("frame {k}: levels {levels:?}, finest box {b}, mass {}", row[im]);
        assert_eq!(levels.len(), 2, "two levels shown");
        // The box holds (0.4/0.01)² = 1600 fine sites and (1 − 0.16)/0.02² = 2100 coarse ones lie
        // outside it; particles move by under 0.01 m in 0.06 s.
        assert!(
            (levels[1] as f64 / 1600.0 - 1.0).abs() < 0.05,
            "level 1 shows {}",
            levels[1]
        );
        assert!(
            (levels[0] as f64 / 2100.0 - 1.0).abs() < 0.05,
            "level 0 shows {}",
            levels[0]
        );
        for (a, want) in [(0, 0.3), (1, 0.3)] {
            assert!((b[0][a].as_f64().unwrap() - want).abs() < 0.01, "finest box {b}");
            assert!(
                (b[1][a].as_f64().unwrap() - (want + 0.4)).abs() < 0.01,
                "finest box {b}"
            );
        }
        assert_eq!(
            f["coarser_in_finest_box"].as_u64(),
            Some(0),
            "a coarse particle inside the box"
        );
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
        assert!(close(f["kinetic_energy"].as_f64().unwrap(), row[ik]));
        assert!((row[im] - 1.0).abs() < 5e-3, "mass shown {}", row[im]);
    }
    std::fs::remove_dir_all(&dir).ok();
}
