//! The Rerun sink: frames → Rerun entities (docs/outputs.md, "Recording"), on logger threads behind
//! bounded channels so the solver never waits on a viewer.
//!
//! Two streams: the recording (`.rrd` file) gets every frame — its channel blocks only if the
//! disk falls behind; the live stream (spawned or connected viewer) gets frames with `try_send`
//! and drops them when the viewer cannot keep up, counting the drops and saying so in `/log`.
//! The live stream also gets the live frames (`output.live_every`), which are captured only
//! when its queue has room, so a slow viewer costs the solver nothing.

pub mod read;

/// The Rerun SDK under one name: `re_sdk` with the archetypes and components of `re_sdk_types`,
/// as the `rerun` crate re-exports them.
pub(crate) mod rr {
    pub use re_sdk::*;
    pub use re_sdk_types::archetypes::*;
    pub use re_sdk_types::components::{self, Color, MediaType, TextLogLevel};
    pub use re_sdk_types::datatypes::Rgba32;
    pub use re_sdk_types::AnyValues;
}

use crate::diagnostics::Column;
use crate::output::frame::{self, Frame, RunInfo};
use crate::output::{Finish, Sample, Sink};
use crossbeam_channel::{bounded, Receiver, Sender, TrySendError};
use rr::external::arrow::array::{ArrayRef, Float32Array, UInt8Array};
use rr::{RecordingStream, RecordingStreamBuilder};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// The Rerun version deltafish is built with; the viewer must match it.
pub fn sdk_version() -> String {
    rr::build_info().version.to_string()
}

/// Where the live stream goes.
#[derive(Clone, Debug, PartialEq)]
pub enum Live {
    /// Start a viewer (`rerun` from PATH) and stream to it.
    Spawn,
    /// Stream to a running viewer at this URL (Rerun's default if None).
    Connect(Option<String>),
}

/// Check that the `rerun` on PATH is the version we speak; Err explains how to fix it.
pub fn check_viewer_version() -> Result<(), String> {
    let want = sdk_version();
    let out = std::process::Command::new("rerun")
        .arg("--version")
        .output()
        .map_err(|e| format!("cannot run the `rerun` viewer ({e}); install it with `pip install rerun-sdk=={want}`"))?;
    let text = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    // `rerun --version` prints "rerun-cli 0.36.3 (…) …".
    let words: Vec<&str> = text.split_whitespace().collect();
    let found = words
        .windows(2)
        .find(|w| w[0] == "rerun-cli" || w[0] == "rerun")
        .map(|w| w[1])
        .unwrap_or("");
    if found == want {
        Ok(())
    } else {
        Err(format!(
            "the `rerun` viewer on PATH is version {}, deltafish speaks {want}; install the matching viewer with `pip install rerun-sdk=={want}`",
            if found.is_empty() { text.lines().next().unwrap_or("?").to_string() } else { found.to_string() }
        ))
    }
}

/// Whether a viewer window could open here (an X11 or Wayland display is set).
pub fn display_available() -> bool {
    std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some()
}

/// Whether a `rerun` binary is on PATH.
pub fn viewer_on_path() -> bool {
    std::env::var_os("PATH")
        .map(|p| std::env::split_paths(&p).any(|d| d.join("rerun").is_file()))
        .unwrap_or(false)
}

enum Msg {
    Start(Arc<RunInfo>),
    Frame(Arc<Frame>),
    Finish(String),
}

struct Stream {
    tx: Option<Sender<Msg>>,
    thread: Option<JoinHandle<()>>,
    /// Signalled when the logger thread is done (so a stuck live stream can be left behind).
    done: Receiver<()>,
    lossy: bool,
}

/// Frames per live-channel slot: a viewer more than this many frames behind loses frames.
pub const LIVE_QUEUE: usize = 2;
/// Frames the recording channel holds before the solver waits for the disk.
pub const RECORD_QUEUE: usize = 16;
/// Frames between the recording's flushes: Rerun's file writer reports a failed write (disk full)
/// only to a flush, so the logger flushes this often and the run stops at the failure.
pub const RECORD_FLUSH_EVERY: u64 = 16;

/// The Rerun sink (recording and/or live).
pub struct RerunSink {
    streams: Vec<Stream>,
    dropped: Arc<AtomicU64>,
    /// Frames the live logger handed to the viewer's connection.
    delivered: Arc<AtomicU64>,
    /// Live frames not taken because the viewer was still two frames behind.
    skipped: u64,
    frames: u64,
    started: bool,
    finished: bool,
    /// Clamped shifts already reported in `/log`.
    clamped_reported: u64,
    /// Why the recording failed (the file and the error), once it has.
    failed: Arc<Mutex<Option<String>>>,
}

impl RerunSink {
    /// Open the recording `save` and/or the live stream. Errors are messages for the user.
    pub fn new(save: Option<&Path>, live: Option<Live>) -> Result<Self, String> {
        let recording_id = format!("deltafish-{}", std::process::id());
        let dropped = Arc::new(AtomicU64::new(0));
        let delivered = Arc::new(AtomicU64::new(0));
        let failed = Arc::new(Mutex::new(None));
        let mut streams = Vec::new();
        if let Some(path) = save {
            let rec = RecordingStreamBuilder::new("deltafish")
                .recording_id(recording_id.clone())
                .save(path)
                .map_err(|e| format!("cannot record to {}: {e}", path.display()))?;
            let watch = Some((path.display().to_string(), failed.clone()));
            streams.push(Self::spawn_logger(rec, RECORD_QUEUE, None, watch));
        }
        if let Some(live) = live {
            let b = RecordingStreamBuilder::new("deltafish").recording_id(recording_id);
            let rec = match live {
                Live::Spawn => {
                    check_viewer_version()?;
                    b.spawn().map_err(|e| format!("cannot start the viewer: {e}"))?
                }
                Live::Connect(url) => {
                    let url = url.unwrap_or_else(|| rr::DEFAULT_CONNECT_URL.to_string());
                    b.connect_grpc_opts(url.clone())
                        .map_err(|e| format!("cannot connect to the viewer at {url}: {e}"))?
                }
            };
            let counters = LiveCounters {
                dropped: dropped.clone(),
                delivered: delivered.clone(),
            };
            streams.push(Self::spawn_logger(rec, LIVE_QUEUE, Some(counters), None));
        }
        Ok(RerunSink {
            streams,
            dropped,
            delivered,
            skipped: 0,
            frames: 0,
            started: false,
            finished: false,
            clamped_reported: 0,
            failed,
        })
    }

    /// The recording's failure, as an I/O error naming the file.
    fn failure(&self) -> std::io::Result<()> {
        match self.failed.lock().map(|f| f.clone()) {
            Ok(Some(m)) => Err(std::io::Error::other(m)),
            _ => Ok(()),
        }
    }

    fn spawn_logger(
        rec: RecordingStream,
        cap: usize,
        live: Option<LiveCounters>,
        watch: Option<(String, Arc<Mutex<Option<String>>>)>,
    ) -> Stream {
        let lossy = live.is_some();
        let (tx, rx) = bounded(cap);
        let (done_tx, done) = bounded(1);
        let thread = std::thread::Builder::new()
            .name(if lossy {
                "rerun-live".into()
            } else {
                "rerun-record".into()
            })
            .spawn(move || {
                logger(rec, rx, live, watch);
                let _ = done_tx.send(());
            })
            .expect("spawn logger thread");
        Stream {
            tx: Some(tx),
            thread: Some(thread),
            done,
            lossy,
        }
    }

    /// Frames the live stream dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Send to every stream (`live_only`: to the live stream only).
    fn send_all(&mut self, make: impl Fn() -> Msg, live_only: bool) {
        for s in &mut self.streams {
            let Some(tx) = &s.tx else { continue };
            if live_only && !s.lossy {
                continue;
            }
            if s.lossy {
                match tx.try_send(make()) {
                    Ok(()) => {}
                    Err(TrySendError::Full(_)) => {
                        self.dropped.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(TrySendError::Disconnected(_)) => s.tx = None,
                }
            } else if tx.send(make()).is_err() {
                s.tx = None;
            }
        }
    }
}

impl RerunSink {
    fn start(&mut self, info: &RunInfo) {
        let info = Arc::new(info.clone());
        // The start message must reach the live viewer too: wait for it.
        for s in &mut self.streams {
            if let Some(tx) = &s.tx {
                if tx.send(Msg::Start(info.clone())).is_err() {
                    s.tx = None;
                }
            }
        }
    }

    fn frame(&mut self, frame: &Arc<Frame>) {
        self.frames += 1;
        self.send_all(|| Msg::Frame(frame.clone()), false);
    }

    /// The live stream, if it is still connected.
    fn live_tx(&self) -> Option<&Sender<Msg>> {
        self.streams.iter().find(|s| s.lossy).and_then(|s| s.tx.as_ref())
    }

    fn end(&mut self, ending: &str) {
        if self.finished {
            return;
        }
        self.finished = true;
        let dropped = self.dropped();
        if dropped > 0 {
            eprintln!(
                "note: the live stream dropped {dropped} of {} frames (the viewer could not keep up); the recording has them all",
                self.frames
            );
        }
        for s in &mut self.streams {
            if let Some(tx) = s.tx.take() {
                // A lossy stream may be full: give it a moment, then let it go.
                let _ = tx.send_timeout(Msg::Finish(ending.to_string()), Duration::from_secs(2));
            }
            if let Some(t) = s.thread.take() {
                if s.lossy {
                    // A dead viewer can leave the gRPC client blocked: wait a little, then leave
                    // the live thread behind (the recording does not depend on it).
                    if s.done.recv_timeout(Duration::from_secs(5)).is_ok() {
                        let _ = t.join();
                    }
                } else {
                    let _ = t.join();
                }
            }
        }
    }
}

impl Sink for RerunSink {
    fn sample(&mut self, sample: &Sample<'_>) -> std::io::Result<()> {
        let s = sample.solver;
        let mut log = Vec::new();
        if s.clamped_shifts > self.clamped_reported {
            log.push(format!(
                "shifting: {} shift(s) clamped to scheme.shifting.max_shift = {} Δx since the last frame",
                s.clamped_shifts - self.clamped_reported,
                sample.case.scheme.shifting.max_shift
            ));
            self.clamped_reported = s.clamped_shifts;
        }
        let f = Arc::new(frame::capture(s, sample.row.to_vec(), log));
        if !self.started {
            self.start(&RunInfo::new(sample.case, s, &f));
            self.started = true;
        }
        self.frame(&f);
        self.failure()
    }

    fn finish(&mut self, end: &Finish<'_>) -> std::io::Result<()> {
        self.end(&end.summary.ending.describe(end.solver));
        self.failure()
    }

    fn live_wanted(&mut self) -> bool {
        let Some(tx) = self.live_tx() else { return false };
        let room = !tx.is_full();
        if !room {
            self.skipped += 1;
        }
        room && self.started
    }

    fn live(&mut self, sample: &Sample<'_>) -> std::io::Result<()> {
        let f = Arc::new(frame::capture(sample.solver, sample.row.to_vec(), Vec::new()));
        self.send_all(|| Msg::Frame(f.clone()), true);
        self.failure()
    }

    fn live_counts(&self) -> Option<crate::output::LiveCounts> {
        self.streams.iter().any(|s| s.lossy).then(|| crate::output::LiveCounts {
            delivered: self.delivered.load(Ordering::Relaxed),
            dropped: self.dropped(),
            skipped: self.skipped,
        })
    }
}

/// The live logger's counters, shared with the sink.
struct LiveCounters {
    dropped: Arc<AtomicU64>,
    delivered: Arc<AtomicU64>,
}

impl Drop for RerunSink {
    fn drop(&mut self) {
        self.end("dropped");
    }
}

/// The logger thread of one stream. `watch`: the recording's path and where to put the error of
/// a failed flush (then the logger stops and the sink reports it).
fn logger(
    rec: RecordingStream,
    rx: Receiver<Msg>,
    live: Option<LiveCounters>,
    watch: Option<(String, Arc<Mutex<Option<String>>>)>,
) {
    let fail = |e: &dyn std::fmt::Display| {
        if let Some((path, failed)) = &watch {
            if let Ok(mut f) = failed.lock() {
                f.get_or_insert_with(|| format!("{path}: the recording could not be written ({e})"));
            }
        }
    };
    let mut frames = 0u64;
    // Only the timelines of recording.md: `step` and `sim_time`.
    rec.set_log_time_enabled(false);
    rec.set_log_tick_enabled(false);
    let mut info: Option<Arc<RunInfo>> = None;
    let mut reported = 0u64;
    for msg in rx.iter() {
        match msg {
            Msg::Start(i) => {
                log_static(&rec, &i);
                info = Some(i);
            }
            Msg::Frame(f) => {
                if let Some(i) = &info {
                    log_frame(&rec, i, &f, live.is_some());
                    frames += 1;
                    if watch.is_some() && frames.is_multiple_of(RECORD_FLUSH_EVERY) {
                        if let Err(e) = rec.flush_blocking() {
                            fail(&e);
                            return;
                        }
                    }
                    if let Some(c) = &live {
                        c.delivered.fetch_add(1, Ordering::Relaxed);
                        let n = c.dropped.load(Ordering::Relaxed);
                        if n > reported {
                            rec.log(
                                "log",
                                &rr::TextLog::new(format!(
                                    "live stream: the viewer could not keep up, {} frame(s) dropped ({n} so far); the .rrd recording has them all",
                                    n - reported
                                ))
                                .with_level(rr::TextLogLevel::WARN),
                            )
                            .ok();
                            reported = n;
                        }
                    }
                }
            }
            Msg::Finish(ending) => {
                rec.log(
                    "log",
                    &rr::TextLog::new(format!("run ended: {ending}")).with_level(rr::TextLogLevel::INFO),
                )
                .ok();
                break;
            }
        }
    }
    if live.is_some() {
        let _ = rec.flush_with_timeout(Duration::from_secs(3));
        // Never block on a viewer that went away: leak the stream rather than drop it (its Drop
        // would flush without a deadline).
        std::mem::forget(rec);
    } else if let Err(e) = rec.flush_blocking() {
        fail(&e);
    }
}

/// Blue–white–red for v in [−max, max].
pub fn diverging(v: f32, max: f32) -> [u8; 4] {
    let s = if max > 0.0 { (v / max).clamp(-1.0, 1.0) } else { 0.0 };
    let (r, g, b) = if s >= 0.0 {
        (1.0, 1.0 - s, 1.0 - s)
    } else {
        (1.0 + s, 1.0 + s, 1.0)
    };
    // Keep white from vanishing on a white background: slightly grey centre.
    let k = 0.92 + 0.08 * s.abs();
    [(r * 255.0 * k) as u8, (g * 255.0 * k) as u8, (b * 255.0 * k) as u8, 255]
}

/// A viridis-like sequential map for v in [lo, hi].
pub fn sequential(v: f32, lo: f32, hi: f32) -> [u8; 4] {
    const STOPS: [[f32; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let s = if hi > lo {
        ((v - lo) / (hi - lo)).clamp(0.0, 1.0)
    } else {
        0.5
    };
    let x = s * 4.0;
    let k = (x.floor() as usize).min(3);
    let f = x - k as f32;
    let c = |m: usize| (STOPS[k][m] * (1.0 - f) + STOPS[k + 1][m] * f) as u8;
    [c(0), c(1), c(2), 255]
}

/// Class colours (recording.md: 0 interior, 1 near surface, 2 free surface).
pub const CLASS_COLOURS: [[u8; 3]; 3] = [[150, 170, 190], [250, 170, 30], [220, 30, 60]];

fn log_static(rec: &RecordingStream, info: &RunInfo) {
    // Rerun's 2-D views have y pointing down; the solver's y points up (gravity is −y). Flip each
    // spatial subtree once (a transform at the root is ignored), so positions stay the solver's.
    for root in ["fluid", "walls", "bodies", "probes", "follow"] {
        rec.log_static(root, &rr::Transform3D::from_scale([1.0, -1.0, 1.0]))
            .ok();
    }
    rec.log_static(
        "case",
        &rr::TextDocument::new(format!("```toml\n{}\n```", info.case_toml)).with_media_type(rr::MediaType::markdown()),
    )
    .ok();
    let ctx = rr::AnnotationContext::new([
        (
            0u16,
            "interior",
            rr::Rgba32::from_rgb(CLASS_COLOURS[0][0], CLASS_COLOURS[0][1], CLASS_COLOURS[0][2]),
        ),
        (
            1u16,
            "near_surface",
            rr::Rgba32::from_rgb(CLASS_COLOURS[1][0], CLASS_COLOURS[1][1], CLASS_COLOURS[1][2]),
        ),
        (
            2u16,
            "free_surface",
            rr::Rgba32::from_rgb(CLASS_COLOURS[2][0], CLASS_COLOURS[2][1], CLASS_COLOURS[2][2]),
        ),
    ]);
    rec.log_static("fluid/surface", &ctx).ok();
    rec.log_static("follow", &ctx).ok();
    rec.log_static(
        "fluid/legend",
        &rr::TextDocument::new(format!(
            "# Colour ranges (fixed for the run)\n\n\
             * `/fluid/vorticity`: ω_z on blue–white–red, **−{w:.4e} … +{w:.4e} 1/s**\n\
             * `/fluid/pressure`: p on a viridis map, **{p0:.4e} … {p1:.4e} Pa**\n\
             * `/fluid/surface`: λ classes — grey interior (λ > 0.75), orange near surface, red free surface\n\n\
             Points have radius Δx/2 = {r:.4e} m. Select a particle to see its pressure, vorticity, λ, class and speed.",
            w = info.vorticity_max,
            p0 = info.pressure_range[0],
            p1 = info.pressure_range[1],
            r = info.dx / 2.0
        ))
        .with_media_type(rr::MediaType::markdown()),
    )
    .ok();
    if !info.walls.is_empty() {
        rec.log_static(
            "walls",
            &rr::Points2D::new(info.walls.iter().copied())
                .with_radii([info.dx / 2.0])
                .with_colors([rr::Color::from_rgb(90, 90, 90)]),
        )
        .ok();
    }
    // Where each series column's probe samples: a point, or a sensor's segment; unlabelled (probes
    // sit close together on a wall and labels hide the flow there), the entity path names it.
    for (name, pts) in &info.probes {
        let path = format!("probes/{name}");
        let colour = rr::Color::from_rgb(230, 0, 200);
        if pts.len() > 1 {
            rec.log_static(
                path.as_str(),
                &rr::LineStrips2D::new([pts.clone()])
                    .with_radii([info.dx])
                    .with_colors([colour])
                    .with_draw_order(100.0),
            )
            .ok();
        } else {
            rec.log_static(
                path.as_str(),
                &rr::Points2D::new(pts.iter().copied())
                    .with_radii([1.5 * info.dx])
                    .with_colors([colour])
                    .with_draw_order(100.0),
            )
            .ok();
        }
    }
    blueprint(&info.columns, info.open_side)
        .send(rec, rr::blueprint::BlueprintActivation::default())
        .ok();
}

/// One time-series view of the default layout: its title (with the unit) and its entities.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotView {
    pub title: String,
    pub entities: Vec<String>,
}

/// The names of the bodies that have series columns, in order.
pub fn body_names(columns: &[Column]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for c in columns {
        if let Some((name, _)) = body_column(&c.name) {
            if !names.iter().any(|n| n == name) {
                names.push(name.to_string());
            }
        }
    }
    names
}

/// The series views of the default layout: the run's own (time step, energy, errors, counts,
/// probes…) and, per body, one per family (position, velocity, yaw, forces, thrust by quarter,
/// power, torque), each titled with its unit. Every series column is in exactly one view.
pub fn plot_views(columns: &[Column]) -> (Vec<PlotView>, Vec<(String, Vec<PlotView>)>) {
    const BODY: [(&str, &[&str]); 8] = [
        ("velocity (m/s)", &["vx", "vy"]),
        (
            "force and its pressure and viscous parts (N/m)",
            &["fx", "fx_pressure", "fx_viscous", "fy"],
        ),
        ("power (W/m)", &["power"]),
        (
            "pressure thrust by body quarter, head to tail (N/m)",
            &["fx_pressure_q1", "fx_pressure_q2", "fx_pressure_q3", "fx_pressure_q4"],
        ),
        ("position (m)", &["x", "y"]),
        ("yaw θ (rad) and ω (rad/s)", &["theta", "omega"]),
        ("torque (N·m/m)", &["torque"]),
        ("x force of a uniform 1 Pa (m)", &["fx_per_pa"]),
    ];
    const RUN: [(&str, &[&str]); 7] = [
        ("surge front, from the left wall (m)", &["front_x"]),
        ("time step Δt (s)", &["dt"]),
        ("kinetic energy (J/m)", &["kinetic_energy"]),
        ("largest fluid speed (m/s)", &["max_speed"]),
        ("Taylor–Green errors (–)", &["linf", "l1", "p_l1", "ke_ratio"]),
        (
            "counts: clamped shifts, free-surface particles (–)",
            &["shifts_clamped", "free_surface_particles"],
        ),
        ("fluid mass (kg/m)", &["mass"]),
    ];
    let mut run: Vec<PlotView> = Vec::new();
    let mut probes = Vec::new();
    let mut bodies: Vec<(String, Vec<PlotView>)> = body_names(columns).into_iter().map(|n| (n, Vec::new())).collect();
    let add =
        |views: &mut Vec<PlotView>, title: String, entity: String| match views.iter_mut().find(|v| v.title == title) {
            Some(v) => v.entities.push(entity),
            None => views.push(PlotView {
                title,
                entities: vec![entity],
            }),
        };
    for c in columns {
        if c.name == "t" || c.name == "step" {
            continue;
        }
        let path = format!("/{}", plot_path(&c.name));
        if let Some((name, q)) = body_column(&c.name) {
            let title = BODY
                .iter()
                .find(|(_, qs)| qs.contains(&q))
                .map_or(format!("{q} ({})", c.unit), |(t, _)| t.to_string());
            if let Some((_, views)) = bodies.iter_mut().find(|(n, _)| n == name) {
                add(views, format!("{name}: {title}"), path);
            }
        } else if c.unit == "Pa" {
            probes.push(path);
        } else {
            let title = RUN
                .iter()
                .find(|(_, qs)| qs.contains(&c.name.as_str()))
                .map_or(format!("{} ({})", c.name, c.unit), |(t, _)| t.to_string());
            add(&mut run, title, path);
        }
    }
    // The body views in the order of BODY, the run's in the order of RUN.
    let rank =
        |t: &str, table: &[(&str, &[&str])]| table.iter().position(|(x, _)| t.ends_with(x)).unwrap_or(table.len());
    for (_, views) in &mut bodies {
        views.sort_by_key(|v| rank(&v.title, &BODY));
    }
    run.sort_by_key(|v| rank(&v.title, &RUN));
    if !probes.is_empty() {
        run.insert(
            0,
            PlotView {
                title: "probe pressure (Pa)".into(),
                entities: probes,
            },
        );
    }
    (run, bodies)
}

/// The default layout (docs/outputs.md, "Default layout"): the three fluid views side by side and
/// a view following each body; below, the series views in tabs (each body's, then the run's)
/// beside the legend. Where the fluid has an open side (`RunInfo::open_side`) each body has a
/// second following view, of the λ classes and the normals.
pub fn blueprint(columns: &[Column], open_side: bool) -> rr::blueprint::Blueprint {
    use rr::blueprint::components::PanelState;
    use rr::blueprint::{
        Blueprint, BlueprintPanel, ContainerLike, Grid, Horizontal, SelectionPanel, Spatial2DView, Tabs,
        TextDocumentView, TimePanel, TimeSeriesView, Vertical,
    };
    let view = |name: &str, what: &str| {
        Spatial2DView::new(name).with_origin("/").with_contents([
            what.to_string(),
            "/walls".into(),
            "/bodies/**".into(),
            "/probes/**".into(),
        ])
    };
    let (run, bodies) = plot_views(columns);
    let grid = |name: String, views: &[PlotView]| -> ContainerLike {
        Grid::new(views.iter().map(|v| {
            TimeSeriesView::new(v.title.clone())
                .with_origin("/plots")
                .with_contents(v.entities.clone())
                .into()
        }))
        .with_grid_columns(2)
        .with_name(name)
        .into()
    };
    // Each body's view first and widest (the toasts of a headless viewer sit on the right).
    let mut top: Vec<ContainerLike> = Vec::new();
    let mut shares = Vec::new();
    let mut tabs: Vec<ContainerLike> = Vec::new();
    for (name, views) in &bodies {
        let follow = |title: &str, what: &str| -> ContainerLike {
            Spatial2DView::new(format!("following {name}: {title}"))
                .with_origin("/")
                .with_contents([format!("/follow/{name}/{what}"), format!("/follow/{name}/outline")])
                .into()
        };
        top.push(follow("vorticity ω_z", "vorticity"));
        shares.push(2.0);
        if open_side {
            top.push(follow("surface class (λ)", "surface/**"));
            shares.push(2.0);
        }
        let (first, more) = views.split_at(views.len().min(4));
        tabs.push(grid(name.clone(), first));
        if !more.is_empty() {
            tabs.push(grid(format!("{name}: more"), more));
        }
    }
    tabs.push(grid("run".into(), &run));
    top.extend([
        view("vorticity ω_z", "/fluid/vorticity").into(),
        view("pressure p", "/fluid/pressure").into(),
        view("surface class (λ)", "/fluid/surface/**").into(),
    ]);
    shares.extend([1.0; 3]);
    Blueprint::new(Vertical::new([
        Horizontal::new(top).with_column_shares(shares).into(),
        Horizontal::new([
            Tabs::new(tabs).into(),
            TextDocumentView::new("legend").with_origin("/fluid/legend").into(),
        ])
        .with_column_shares([3.0, 1.0])
        .into(),
    ]))
    .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
    .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
    .with_time_panel(
        TimePanel::new()
            .with_state(PanelState::Collapsed)
            .with_timeline("sim_time"),
    )
}

fn values(frame: &Frame) -> rr::AnyValues {
    let f = &frame.fluid;
    let arr = |v: &[f32]| -> ArrayRef { Arc::new(Float32Array::from(v.to_vec())) };
    let v = rr::AnyValues::default()
        .with_component_from_data("pressure", arr(&f.pressure))
        .with_component_from_data("vorticity", arr(&f.vorticity))
        .with_component_from_data("lambda", arr(&f.lambda))
        .with_component_from_data("class", Arc::new(UInt8Array::from(f.class.clone())) as ArrayRef)
        .with_component_from_data("speed", arr(&f.speed));
    if f.level.is_empty() {
        v
    } else {
        v.with_component_from_data("level", Arc::new(UInt8Array::from(f.level.clone())) as ArrayRef)
    }
}

/// Log one frame. `lean` (the live stream): the per-particle values go with the surface view's
/// points only, not with all three views' (0.85 MB a frame of the default fish, not 1.49).
fn log_frame(rec: &RecordingStream, info: &RunInfo, frame: &Frame, lean: bool) {
    rec.set_time_sequence("step", frame.step as i64);
    rec.set_duration_secs("sim_time", frame.t);
    let f = &frame.fluid;
    let r = info.dx / 2.0;
    // Each particle at its own size: Δx/2 of its refinement level (one radius for all without).
    let radii: Vec<f32> = if f.level.is_empty() {
        vec![r]
    } else {
        f.level.iter().map(|&k| r / f32::powi(2.0, k as i32)).collect()
    };
    let pos = || f.positions.iter().copied();
    let vals = values(frame);
    let wmax = info.vorticity_max;
    let vort_colour = |w: f32| {
        let c = diverging(w, wmax);
        rr::Color::from_unmultiplied_rgba(c[0], c[1], c[2], c[3])
    };
    rec.log(
        "fluid/vorticity",
        &rr::Points2D::new(pos())
            .with_radii(radii.iter().copied())
            .with_colors(f.vorticity.iter().map(|&w| vort_colour(w))),
    )
    .ok();
    if !lean {
        rec.log("fluid/vorticity", &vals).ok();
    }
    let [p0, p1] = info.pressure_range;
    rec.log(
        "fluid/pressure",
        &rr::Points2D::new(pos())
            .with_radii(radii.iter().copied())
            .with_colors(f.pressure.iter().map(|&p| {
                let c = sequential(p, p0, p1);
                rr::Color::from_unmultiplied_rgba(c[0], c[1], c[2], c[3])
            })),
    )
    .ok();
    if !lean {
        rec.log("fluid/pressure", &vals).ok();
    }
    rec.log(
        "fluid/surface",
        &rr::Points2D::new(pos())
            .with_radii(radii.iter().copied())
            .with_class_ids(f.class.iter().map(|&c| c as u16)),
    )
    .ok();
    rec.log("fluid/surface", &vals).ok();
    // Outward normals drawn 2Δx long from their particles.
    let arrows = |normals: &[&([f32; 2], [f32; 2])]| {
        let len = 2.0 * info.dx;
        rr::Arrows2D::from_vectors(normals.iter().map(|(_, n)| [n[0] * len, n[1] * len]))
            .with_origins(normals.iter().map(|(o, _)| *o))
            .with_colors([rr::Color::from_rgb(30, 30, 30)])
    };
    if info.free_surface {
        let all: Vec<_> = f.normals.iter().collect();
        rec.log("fluid/surface/normals", &arrows(&all)).ok();
    }
    for b in &frame.bodies {
        // The following view: the fluid round the body and its wake, and the outline again, in
        // their own subtree so that the view fits them (a box that moves with the body).
        let near: Vec<usize> = (0..f.positions.len()).filter(|&k| b.follows(&f.positions[k])).collect();
        rec.log(
            format!("follow/{}/vorticity", b.name),
            &rr::Points2D::new(near.iter().map(|&k| f.positions[k]))
                .with_radii([r])
                .with_colors(near.iter().map(|&k| vort_colour(f.vorticity[k]))),
        )
        .ok();
        if info.open_side {
            rec.log(
                format!("follow/{}/surface", b.name),
                &rr::Points2D::new(near.iter().map(|&k| f.positions[k]))
                    .with_radii([r])
                    .with_class_ids(near.iter().map(|&k| f.class[k] as u16)),
            )
            .ok();
            let normals: Vec<_> = f.normals.iter().filter(|(o, _)| b.follows(o)).collect();
            rec.log(format!("follow/{}/surface/normals", b.name), &arrows(&normals))
                .ok();
        }
        // The outline, in the body's subtree and again in the following view's.
        let outline = rr::LineStrips2D::new([b.outline.clone()])
            .with_colors([rr::Color::from_rgb(20, 20, 20)])
            .with_radii([r / 2.0]);
        for root in ["follow", "bodies"] {
            rec.log(format!("{root}/{}/outline", b.name), &outline).ok();
        }
        rec.log(
            format!("bodies/{}/particles", b.name),
            &rr::Points2D::new(b.particles.iter().copied())
                .with_radii([r])
                .with_colors([rr::Color::from_rgb(120, 120, 120)]),
        )
        .ok();
    }
    for (c, v) in info.columns.iter().zip(&frame.row) {
        if c.name == "t" || c.name == "step" {
            continue;
        }
        rec.log(plot_path(&c.name), &rr::Scalars::single(*v)).ok();
    }
    for m in &frame.log {
        rec.log("log", &rr::TextLog::new(m.clone()).with_level(rr::TextLogLevel::WARN))
            .ok();
    }
}

/// The `/plots` entity of a series column: `body.<name>.<q>` goes to `/plots/bodies/<name>/<q>`,
/// every other column to `/plots/<column>`.
pub fn plot_path(column: &str) -> String {
    match body_column(column) {
        Some((name, q)) => format!("plots/bodies/{name}/{q}"),
        None => format!("plots/{column}"),
    }
}

/// (body name, quantity) of a body column `body.<name>.<q>`.
fn body_column(column: &str) -> Option<(&str, &str)> {
    column.strip_prefix("body.").and_then(|r| r.rsplit_once('.'))
}

/// Default recording path of a run directory.
pub fn default_recording(dir: &Path) -> PathBuf {
    dir.join("recording.rrd")
}
