//! Reading `.rrd` recordings back with Rerun's own decoder: for tests, and for
//! `deltafish inspect`, which tells whether a recording is complete and what it holds.

use rerun::log::{Chunk, LogMsg};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The data chunks of a recording (blueprint messages counted apart).
pub struct Decoded {
    pub chunks: Vec<Chunk>,
    /// Chunks of the blueprint store(s) sent with the recording.
    pub blueprint_chunks: usize,
}

/// Decode a whole `.rrd` file.
pub fn read(path: &Path) -> Result<Decoded, String> {
    let file = std::fs::File::open(path).map_err(|e| format!("cannot open {}: {e}", path.display()))?;
    let dec = re_log_encoding::DecoderApp::decode_eager(std::io::BufReader::new(file))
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
        self.chunks
            .iter()
            .filter(|c| c.entity_path().to_string() == entity)
            .flat_map(|c| {
                c.components()
                    .component_descriptors()
                    .filter_map(|d| d.archetype.map(|a| a.to_string()))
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
        let ident = rerun::Points2D::descriptor_positions().component;
        for c in self.chunks.iter().filter(|c| c.entity_path().to_string() == entity) {
            let Some(col) = c.timelines().get(&"step".into()) else {
                continue;
            };
            let times = col.times_raw();
            for (row, item) in c.iter_component::<rerun::components::Position2D>(ident).enumerate() {
                if times.get(row) == Some(&step) && !item.is_empty() {
                    return Some(item.iter().map(|p| [p.x(), p.y()]).collect());
                }
            }
        }
        None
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
