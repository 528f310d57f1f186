//! The Rerun pipeline (issue 3): a recorded run decodes with Rerun's own reader and holds every
//! path and timeline of shared/spec/recording.md, every frame, and the solver's positions.

use deltafish::case::Case;
use deltafish::output::frame::{self, Frame};
use deltafish::output::rerun::RerunSink;
use deltafish::output::{Sample, Sink};
use deltafish::run::{self, Options};
use std::sync::{Arc, Mutex};

/// Keeps the frames the solver produced, to compare with what was decoded.
struct Keep(Arc<Mutex<Vec<Arc<Frame>>>>);
impl Sink for Keep {
    fn sample(&mut self, s: &Sample<'_>) -> std::io::Result<()> {
        self.0
            .lock()
            .unwrap()
            .push(Arc::new(frame::capture(s.solver, s.row.to_vec(), Vec::new())));
        Ok(())
    }
}

mod common;

fn tmp(name: &str) -> std::path::PathBuf {
    common::tmp("rec", name)
}

/// Run `case` with `sets`, recording to `rrd` (and writing the files into `dir`): the summary
/// and the frames the solver produced.
fn record(case: &str, sets: &[&str], rrd: &std::path::Path, dir: &std::path::Path) -> (run::Summary, Vec<Arc<Frame>>) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let case = Case::load(std::path::Path::new(case), &sets).unwrap();
    let kept = Arc::new(Mutex::new(Vec::new()));
    let mut sinks: Vec<Box<dyn Sink>> = vec![
        Box::new(RerunSink::new(Some(rrd), None).unwrap()),
        Box::new(Keep(kept.clone())),
    ];
    let opts = Options {
        out_dir: Some(dir.to_path_buf()),
        progress: false,
        max_steps: None,
    };
    let s = run::run_with(&case, &opts, &mut sinks).unwrap();
    drop(sinks);
    let frames = kept.lock().unwrap().clone();
    (s, frames)
}

#[test]
fn a_recorded_run_decodes_with_every_path_timeline_and_frame() {
    let dir = tmp("tg");
    let rrd = dir.join("tg.rrd");
    let (s, frames) = record(
        "cases/taylor_green.toml",
        &["time.t_end=0.05", "output.every=0.01"],
        &rrd,
        &dir,
    );
    assert_eq!(s.rows.len(), 6);
    let d = deltafish::output::rerun::read::read(&rrd).unwrap();
    let paths = d.entity_paths();
    for p in [
        "/case",
        "/fluid/surface",
        "/fluid/vorticity",
        "/fluid/pressure",
        "/log",
        "/plots/kinetic_energy",
        "/plots/max_speed",
        "/plots/dt",
        "/plots/linf",
        "/plots/l1",
    ] {
        assert!(paths.contains(p), "{p} missing from {paths:?}");
    }
    assert_eq!(
        d.timelines(),
        ["sim_time", "step"].map(String::from).into_iter().collect()
    );
    assert!(d.archetypes("/case").contains("rerun.archetypes.TextDocument"));
    assert!(d.is_static("/case"));
    assert!(d
        .archetypes("/fluid/surface")
        .contains("rerun.archetypes.AnnotationContext"));
    assert!(d.archetypes("/fluid/surface").contains("rerun.archetypes.Points2D"));
    assert!(d.archetypes("/fluid/vorticity").contains("rerun.archetypes.Points2D"));
    assert!(d.archetypes("/log").contains("rerun.archetypes.TextLog"));
    assert!(d.archetypes("/plots/linf").contains("rerun.archetypes.Scalars"));
    assert!(d.blueprint_chunks > 0, "no blueprint sent");
    assert_eq!(frames.len(), 6);
    for e in [
        "/fluid/vorticity",
        "/fluid/pressure",
        "/fluid/surface",
        "/plots/kinetic_energy",
    ] {
        let steps = d.steps(e);
        assert_eq!(steps.len(), frames.len(), "{e}");
        assert_eq!(steps, frames.iter().map(|f| f.step as i64).collect(), "{e}");
    }
    // The decoded positions of a frame are the solver's, to f32 precision (bit for bit).
    let f = &frames[3];
    let got = d.positions("/fluid/vorticity", f.step as i64).unwrap();
    assert_eq!(got.len(), f.fluid.positions.len());
    assert_eq!(got, f.fluid.positions);
    // The series on disk has the same rows.
    let (_, rows) = deltafish::output::csv::read(&dir.join("series.csv")).unwrap();
    assert_eq!(rows.len(), 6);
}

#[test]
fn a_viewer_that_never_answers_does_not_hold_up_the_run() {
    // A live stream to an address where nothing listens: Rerun's gRPC client gives up on the
    // connection and discards (its queue is bounded); the solver finishes and the recording has
    // every frame.
    let dir = tmp("deaf");
    let rrd = dir.join("r.rrd");
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let sets = ["time.t_end=0.2", "output.every=0.002"].map(String::from);
    let case = Case::load(std::path::Path::new("cases/taylor_green.toml"), &sets).unwrap();
    let sink = RerunSink::new(Some(&rrd), Some(deltafish::output::rerun::Live::Connect(Some(url)))).unwrap();
    let mut sinks: Vec<Box<dyn Sink>> = vec![Box::new(sink)];
    let t0 = std::time::Instant::now();
    let s = run::run_with(
        &case,
        &Options {
            out_dir: Some(dir.clone()),
            progress: false,
            max_steps: None,
        },
        &mut sinks,
    )
    .unwrap();
    drop(sinks);
    // Measured 4.7 s, of which up to 3 s is the live stream's bounded final flush.
    assert!(t0.elapsed().as_secs_f64() < 30.0);
    assert_eq!(s.ending, run::Ending::Completed);
    assert_eq!(s.rows.len(), 101);
    let d = deltafish::output::rerun::read::read(&rrd).unwrap();
    assert_eq!(d.steps("/fluid/vorticity").len(), 101);
}

#[test]
fn a_fish_recording_holds_its_body_outline_particles_and_plots() {
    // recording.md: /bodies/<name>/outline (LineStrips2D), /bodies/<name>/particles (Points2D),
    // body series under /plots/bodies/<name>/...; bodies.csv has a row every step.
    let dir = tmp("fish");
    let rrd = dir.join("fish.rrd");
    let (s, frames) = record(
        "cases/fish.toml",
        &["time.t_end=0.0556", "output.every=0.0278"],
        &rrd,
        &dir,
    );
    let d = deltafish::output::rerun::read::read(&rrd).unwrap();
    assert!(d
        .archetypes("/bodies/fish/outline")
        .contains("rerun.archetypes.LineStrips2D"));
    assert!(d
        .archetypes("/bodies/fish/particles")
        .contains("rerun.archetypes.Points2D"));
    for q in ["x", "vx", "fx", "fy", "torque", "fx_pressure", "fx_viscous", "power"] {
        let p = format!("/plots/bodies/fish/{q}");
        assert!(d.archetypes(&p).contains("rerun.archetypes.Scalars"), "{p}");
    }
    assert_eq!(
        d.steps("/bodies/fish/outline"),
        frames.iter().map(|f| f.step as i64).collect()
    );
    let f = frames.last().unwrap();
    assert_eq!(
        d.positions("/bodies/fish/particles", f.step as i64).unwrap(),
        f.bodies[0].particles
    );
    let (names, rows) = deltafish::output::csv::read(&dir.join("bodies.csv")).unwrap();
    assert_eq!(rows.len() as u64, s.steps, "one bodies.csv row per step");
    assert!(names.contains(&"body.fish.fx_viscous".to_string()));
}

#[test]
fn the_view_following_a_body_holds_the_fluid_round_it_and_its_wake() {
    // /follow/<name>/vorticity: the fluid inside the outline's box stretched one L downstream
    // and widened by 0.3 L, recorded each frame beside the outline, so the view fits the fish
    // and its near wake wherever it swims.
    let dir = tmp("follow");
    let rrd = dir.join("fish.rrd");
    let (_, frames) = record(
        "cases/fish.toml",
        &["time.t_end=0.0556", "output.every=0.0278"],
        &rrd,
        &dir,
    );
    let d = deltafish::output::rerun::read::read(&rrd).unwrap();
    let f = frames.last().unwrap();
    let near = d.positions("/follow/fish/vorticity", f.step as i64).unwrap();
    let outline = &f.bodies[0].outline;
    let (l, margin) = (0.37f32, 0.3f32 * 0.37);
    let (x0, x1) = outline
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p[0]), b.max(p[0])));
    let (y0, y1) = outline
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p[1]), b.max(p[1])));
    // The fish swims towards +x: its wake box reaches one L behind the tail (−x).
    let inside = |p: &[f32; 2]| {
        p[0] >= x0 - l - margin - 1e-4
            && p[0] <= x1 + margin + 1e-4
            && p[1] >= y0 - margin - 1e-4
            && p[1] <= y1 + margin + 1e-4
    };
    assert!(near.iter().all(inside), "a followed particle lies outside the box");
    // Every fluid particle in the box is there (Δx = L/25: the box holds ~1 500).
    let all = &f.fluid.positions;
    let expected = all.iter().filter(|p| {
        let m = 1e-4;
        p[0] >= x0 - l - margin + m && p[0] <= x1 + margin - m && p[1] >= y0 - margin + m && p[1] <= y1 + margin - m
    });
    assert!(expected.count() <= near.len());
    assert!(
        near.len() > 500 && near.len() < all.len() / 5,
        "{} of {}",
        near.len(),
        all.len()
    );
    assert!(d
        .archetypes("/follow/fish/outline")
        .contains("rerun.archetypes.LineStrips2D"));
}

#[test]
fn the_default_layout_has_one_series_view_per_family_with_units() {
    use deltafish::output::rerun::plot_views;
    let case = Case::load(std::path::Path::new("cases/fish.toml"), &[]).unwrap();
    let columns = deltafish::diagnostics::columns_of(&case);
    let (run, bodies) = plot_views(&columns);
    assert_eq!(bodies.len(), 1);
    let (name, views) = &bodies[0];
    assert_eq!(name, "fish");
    let titles: Vec<&str> = views.iter().map(|v| v.title.as_str()).collect();
    assert_eq!(titles[0], "fish: velocity (m/s)");
    assert_eq!(titles[1], "fish: force and its pressure and viscous parts (N/m)");
    assert_eq!(titles[2], "fish: power (W/m)");
    // Every series column but t and step in exactly one view, and every title ends in a unit.
    let all: Vec<&String> = run.iter().chain(views).flat_map(|v| &v.entities).collect();
    for c in &columns[2..] {
        let path = format!("/{}", deltafish::output::rerun::plot_path(&c.name));
        assert_eq!(all.iter().filter(|e| ***e == path).count(), 1, "{path}");
    }
    assert_eq!(all.len(), columns.len() - 2);
    for v in run.iter().chain(views) {
        assert!(v.title.ends_with(')'), "{} has no unit", v.title);
    }
    let forces = views.iter().find(|v| v.title.contains("force and")).unwrap();
    assert_eq!(forces.entities.len(), 4, "fx, its two parts and fy together");
}

#[test]
fn a_recording_shows_where_each_probe_samples() {
    // /probes/<name>: a point probe as a Points2D at `at`, a segment sensor as a
    // LineStrips2D from `at` to `to`; static, drawn in every fluid view (docs/outputs.md, "Recording").
    let dir = tmp("probes");
    let rrd = dir.join("probes.rrd");
    let sets = ["time.t_end=0.004"].map(String::from);
    let case = Case::load(std::path::Path::new("cases/dam_break.toml"), &sets).unwrap();
    let mut sinks: Vec<Box<dyn Sink>> = vec![Box::new(RerunSink::new(Some(&rrd), None).unwrap())];
    run::run_with(
        &case,
        &Options {
            out_dir: Some(dir.clone()),
            progress: false,
            max_steps: None,
        },
        &mut sinks,
    )
    .unwrap();
    drop(sinks);
    let d = deltafish::output::rerun::read::read(&rrd).unwrap();
    assert!(d.archetypes("/probes/p1").contains("rerun.archetypes.Points2D"));
    assert!(d.is_static("/probes/p1"));
    assert!(d
        .archetypes("/probes/p1_shifted")
        .contains("rerun.archetypes.LineStrips2D"));
    assert!(d.is_static("/probes/p1_shifted"));
    assert!(
        d.archetypes("/probes").contains("rerun.archetypes.Transform3D"),
        "the solver's y-up, as /walls"
    );
}

#[test]
fn a_refined_recording_draws_each_particle_at_its_own_size_with_its_level() {
    // cases/taylor_green_refined.toml: level 0 (Δx 0.02) outside the box, level 1 (Δx 0.01)
    // inside it (docs/outputs.md, "A refined run"). Each point's radius is its level's Δx/2, and
    // the per-particle values carry the level.
    let dir = tmp("refined");
    let rrd = dir.join("r.rrd");
    let (s, frames) = record(
        "cases/taylor_green_refined.toml",
        &["time.t_end=0.02", "output.every=0.01"],
        &rrd,
        &dir,
    );
    assert_eq!(s.ending, run::Ending::Completed);
    let d = deltafish::output::rerun::read::read(&rrd).unwrap();
    let comps = d.components("/fluid/surface");
    assert!(comps.iter().any(|c| c == "level"), "no level in {comps:?}");
    for f in &frames {
        let level = &f.fluid.level;
        assert_eq!(level.len(), f.fluid.positions.len());
        let radii = d.radii("/fluid/vorticity", f.step as i64).unwrap();
        assert_eq!(radii.len(), level.len());
        for (r, &k) in radii.iter().zip(level) {
            assert_eq!(*r, [0.01f32, 0.005][k as usize], "radius of a level-{k} point");
        }
        // Level 1 is shown inside the box, level 0 outside it.
        for (p, &k) in f.fluid.positions.iter().zip(level) {
            let inside = (0.3..=0.7).contains(&p[0]) && (0.3..=0.7).contains(&p[1]);
            assert_eq!(inside, k == 1, "a level-{k} point at {p:?}");
        }
        let fine = level.iter().filter(|&&k| k == 1).count();
        assert!((fine as f64 / 1600.0 - 1.0).abs() < 0.05, "{fine} level-1 points");
    }
}
