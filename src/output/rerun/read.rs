//! Reading `.rrd` recordings back with Rerun's own decoder: for tests, and for
//! `deltafish inspect`, which tells whether a recording is complete and what it holds.

use super::rr::{
    self,
    log::{Chunk, LogMsg},
};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The data chunks of a recording (blueprint messages counted apart).
pub struct Decoded {
    pub chunks: Vec<Chunk>,
    /// Chunks of the blueprint store(s) sent with the recording.
    pub blueprint_chunks: usize,
    /// Why the recording is incomplete, if it is (`Framing::problem`).
    pub problem: Option<String>,
}

/// What the framing of an `.rrd` file says before anything is decoded (Rerun 0.36's layout:
/// a 12-byte stream header `RRF2…`, messages of a 16-byte header (kind, length) and their
/// payload, an end message, and a stream footer ending `RRF2FOOT` + 4 bytes).
#[derive(Debug, PartialEq)]
pub struct Framing {
    /// Messages before the end message.
    pub messages: usize,
    /// Bytes of whole messages from the start (what can be decoded).
    pub whole_bytes: u64,
    /// What is wrong with it, if anything: cut short, or a message longer than the file.
    pub problem: Option<String>,
}

/// Walk an `.rrd` file's message headers without reading their payloads: a message claiming
/// more bytes than the file has left is an error (so decoding never allocates beyond the file's
/// size), and a stream without its end is reported as incomplete.
pub fn framing(path: &Path) -> Result<Framing, String> {
    use std::io::{Read, Seek, SeekFrom};
    let p = path.display();
    let mut f = std::fs::File::open(path).map_err(|e| format!("cannot open {p}: {e}"))?;
    let len = f.metadata().map_err(|e| format!("{p}: {e}"))?.len();
    if len == 0 {
        return Err(format!("{p} is empty"));
    }
    let mut head = [0u8; 12];
    f.read_exact(&mut head)
        .map_err(|_| format!("{p} is too short to be a recording ({len} bytes)"))?;
    if &head[..4] != b"RRF2" {
        return Err(format!("{p} is not a Rerun recording (it does not start with RRF2)"));
    }
    let mut at = 12u64;
    let mut messages = 0;
    while len - at >= 16 {
        let mut h = [0u8; 16];
        f.read_exact(&mut h).map_err(|e| format!("{p}: {e}"))?;
        let kind = u64::from_le_bytes(h[..8].try_into().unwrap());
        let n = u64::from_le_bytes(h[8..].try_into().unwrap());
        if n > len - at - 16 {
            return Ok(Framing {
                messages,
                whole_bytes: at,
                problem: Some(format!(
                    "{p} is damaged or cut short: message {messages} at byte {at} claims {n} bytes, and {} are left",
                    len - at - 16
                )),
            });
        }
        if kind == 0 {
            let end = at;
            at += 16 + n;
            let mut tail = [0u8; 12];
            let complete = len - at >= 12
                && f.seek(SeekFrom::End(-12)).is_ok()
                && f.read_exact(&mut tail).is_ok()
                && &tail[..8] == b"RRF2FOOT";
            return Ok(Framing {
                messages,
                whole_bytes: end,
                problem: (!complete).then(|| format!("{p} is cut short: its end-of-stream footer is incomplete")),
            });
        }
        at += 16 + n;
        messages += 1;
        f.seek(SeekFrom::Start(at)).map_err(|e| format!("{p}: {e}"))?;
    }
    Ok(Framing {
        messages,
        whole_bytes: at,
        problem: Some(format!(
            "{p} is cut short after {messages} messages: no end of stream (the recording was not finished)"
        )),
    })
}

/// Decode a whole `.rrd` file.
/// A recording cut short decodes up to its last whole message, with `problem` saying so.
pub fn read(path: &Path) -> Result<Decoded, String> {
    use std::io::Read;
    let framing = framing(path)?;
    let file = std::fs::File::open(path).map_err(|e| format!("cannot open {}: {e}", path.display()))?;
    let dec = re_log_encoding::DecoderApp::decode_eager(std::io::BufReader::new(file.take(framing.whole_bytes)))
        .map_err(|e| format!("{} is not a readable recording: {e}", path.display()))?;
    let mut chunks = Vec::new();
    let mut blueprint_chunks = 0;
    for msg in dec {
        let msg = msg.map_err(|e| format!("{}: decoding failed: {e}", path.display()))?;
        if let LogMsg::ArrowMsg(store, arrow) = msg {
            let chunk = Chunk::from_arrow_msg(&arrow).map_err(|e| format!("{}: bad chunk: {e}", path.display()))?;
            if store.is_blueprint() {
                blueprint_chunks += 1;
            } else {
                chunks.push(chunk);
            }
        }
    }
    Ok(Decoded {
        chunks,
        blueprint_chunks,
        problem: framing.problem,
    })
}

impl Decoded {
    /// Every entity path that holds data ("/fluid/vorticity", …).
    pub fn entity_paths(&self) -> BTreeSet<String> {
        self.chunks.iter().map(|c| c.entity_path().to_string()).collect()
    }

    /// Every timeline name.
    pub fn timelines(&self) -> BTreeSet<String> {
        self.chunks
            .iter()
            .flat_map(|c| c.timelines().keys().map(|t| t.to_string()))
            .collect()
    }

    /// Archetypes logged at a path (e.g. "rerun.archetypes.Points2D").
    pub fn archetypes(&self, entity: &str) -> BTreeSet<String> {
        self.descriptors(entity, |d| d.archetype.map(|a| a.to_string()))
    }

    /// What `f` takes from each component descriptor logged at a path.
    fn descriptors(&self, entity: &str, f: impl Fn(&rr::ComponentDescriptor) -> Option<String>) -> BTreeSet<String> {
        self.chunks
            .iter()
            .filter(|c| c.entity_path().to_string() == entity)
            .flat_map(|c| {
                c.components()
                    .component_descriptors()
                    .filter_map(&f)
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    /// Whether a path has static data.
    pub fn is_static(&self, entity: &str) -> bool {
        self.chunks
            .iter()
            .any(|c| c.entity_path().to_string() == entity && c.is_static())
    }

    /// The `step` values at which an entity was logged.
    pub fn steps(&self, entity: &str) -> BTreeSet<i64> {
        let mut s = BTreeSet::new();
        for c in self.chunks.iter().filter(|c| c.entity_path().to_string() == entity) {
            if let Some(col) = c.timelines().get(&"step".into()) {
                s.extend(col.times_raw().iter().copied());
            }
        }
        s
    }

    /// Positions of a Points2D entity at one step.
    pub fn positions(&self, entity: &str, step: i64) -> Option<Vec<[f32; 2]>> {
        let ident = rr::Points2D::descriptor_positions().component;
        self.at_step::<rr::components::Position2D, _>(entity, step, ident, |p| [p.x(), p.y()])
    }

    /// Radii of a Points2D entity at one step (one for all, or one per point).
    pub fn radii(&self, entity: &str, step: i64) -> Option<Vec<f32>> {
        let ident = rr::Points2D::descriptor_radii().component;
        self.at_step::<rr::components::Radius, _>(entity, step, ident, |r| r.0 .0)
    }

    /// The values of one component of an entity at one step, each mapped by `f`.
    fn at_step<C: rr::Component, T>(
        &self,
        entity: &str,
        step: i64,
        ident: rr::ComponentIdentifier,
        f: impl Fn(&C) -> T,
    ) -> Option<Vec<T>> {
        for c in self.chunks.iter().filter(|c| c.entity_path().to_string() == entity) {
            let Some(col) = c.timelines().get(&"step".into()) else {
                continue;
            };
            let times = col.times_raw();
            for (row, item) in c.iter_component::<C>(ident).enumerate() {
                if times.get(row) == Some(&step) && !item.is_empty() {
                    return Some(item.iter().map(&f).collect());
                }
            }
        }
        None
    }

    /// The components logged at a path, by name ("pressure", "Points2D:positions", …).
    pub fn components(&self, entity: &str) -> BTreeSet<String> {
        self.descriptors(entity, |d| Some(d.component.to_string()))
    }

    /// Summary: entity → (archetypes, number of steps logged, static?).
    pub fn summary(&self) -> BTreeMap<String, (BTreeSet<String>, usize, bool)> {
        self.entity_paths()
            .into_iter()
            .map(|e| {
                let a = self.archetypes(&e);
                let n = self.steps(&e).len();
                let st = self.is_static(&e);
                (e, (a, n, st))
            })
            .collect()
    }
}
