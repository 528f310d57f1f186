//! `deltafish bench`: particle-steps per second of the full δ+ step (RK4, Sun 2017 shifting,
//! neighbour rebuilds as they fall due) on the Taylor–Green case, and on any case file as it is.

use crate::case::Case;
use std::time::Instant;

/// One measurement.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchResult {
    /// Fluid particles stepped (every level's, passive ones included, in a refined case).
    pub particles: usize,
    /// A refined case's fluid particles per level, coarse to fine (empty without refinement).
    pub per_level: Vec<usize>,
    pub threads: usize,
    pub steps: u64,
    pub seconds: f64,
    pub us_per_particle_step: f64,
}

/// The Taylor–Green case at about `n` particles (nx = round(√n)).
pub fn taylor_green_case(n: usize, base: &Case) -> Case {
    let mut c = base.clone();
    let nx = (n as f64).sqrt().round();
    c.discretisation.dx = 1.0 / nx;
    c
}

/// Time `steps` steps after `warmup` steps on the current rayon pool (µs per *fluid*
/// particle-step; a refined case's every level's). A case that blows up is an error naming the
/// step.
pub fn measure(case: &Case, warmup: u64, steps: u64) -> Result<BenchResult, String> {
    let mut s = crate::run::Stepper::build(case)?;
    let blew = |e: crate::guard::BlowUp| format!("{}: {e}", case.name);
    for _ in 0..warmup {
        s.step(f64::INFINITY).map_err(blew)?;
    }
    let t0 = Instant::now();
    for _ in 0..steps {
        s.step(f64::INFINITY).map_err(blew)?;
    }
    let secs = t0.elapsed().as_secs_f64();
    let n = s.n_fluid();
    let per_level = match &s {
        crate::run::Stepper::One(_) => Vec::new(),
        crate::run::Stepper::Levels(h) => h.levels.iter().map(|l| l.solver.parts.n_fluid).collect(),
    };
    Ok(BenchResult {
        particles: n,
        per_level,
        threads: rayon::current_num_threads(),
        steps,
        seconds: secs,
        us_per_particle_step: secs * 1e6 / (n as f64 * steps as f64),
    })
}

/// Logging cost: the same run (frames every `output.every`) headless and recording to `.rrd`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LoggingCost {
    pub particles: usize,
    pub steps: u64,
    pub frames: usize,
    pub headless_seconds: f64,
    pub recording_seconds: f64,
    /// recording / headless − 1.
    pub overhead: f64,
    pub bytes_per_particle_frame: f64,
}

#[cfg(feature = "rerun")]
pub fn logging_cost(case: &Case, steps: u64) -> LoggingCost {
    use crate::output::Sink;
    use crate::run::{run_with, Options};
    let opts = Options {
        out_dir: None,
        progress: false,
        max_steps: Some(steps),
    };
    let t0 = Instant::now();
    let a = run_with(case, &opts, &mut []).expect("headless run");
    let headless = t0.elapsed().as_secs_f64();
    let path = std::env::temp_dir().join(format!("deltafish-bench-{}.rrd", std::process::id()));
    let t0 = Instant::now();
    {
        let sink = crate::output::rerun::RerunSink::new(Some(&path), None).expect("recording");
        let mut sinks: Vec<Box<dyn Sink>> = vec![Box::new(sink)];
        run_with(case, &opts, &mut sinks).expect("recorded run");
    }
    let recording = t0.elapsed().as_secs_f64();
    let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0) as f64;
    let _ = std::fs::remove_file(&path);
    let frames = a.rows.len();
    LoggingCost {
        particles: a.n_fluid,
        steps,
        frames,
        headless_seconds: headless,
        recording_seconds: recording,
        overhead: recording / headless - 1.0,
        bytes_per_particle_frame: bytes / (frames as f64 * a.n_fluid as f64),
    }
}
