//! Reading a saved `.rrd` back with rerun's own decoder: which entities have data, at which
//! `sim_time` points, and whether a blueprint came with it. Used by the tests of every command
//! that records, so a recording that silently lost its samples fails a test.

use std::collections::{BTreeMap, BTreeSet};
use std::io::BufReader;
use std::path::Path;

use rerun::external::re_entity_db::{LogSource, StoreBundle};

use crate::paths;

/// What a recording holds.
#[derive(Debug, Clone, Default)]
pub struct RrdSummary {
    /// Distinct `sim_time` points (ns) per entity path.
    pub times: BTreeMap<String, BTreeSet<i64>>,
    /// Entity paths with static data.
    pub statics: BTreeSet<String>,
    /// True if a blueprint store came with the recording.
    pub has_blueprint: bool,
}

impl RrdSummary {
    /// Number of distinct time points of the entities whose path starts with `prefix`.
    pub fn points_under(&self, prefix: &str) -> usize {
        self.times
            .iter()
            .filter(|(p, _)| p.starts_with(prefix))
            .map(|(_, t)| t.len())
            .sum()
    }
}

/// Decodes the `.rrd` at `path`. The error is the decoder's message.
pub fn read_rrd(path: &Path) -> Result<RrdSummary, String> {
    let file =
        std::fs::File::open(path).map_err(|e| format!("cannot open `{}`: {e}", path.display()))?;
    let bundle = StoreBundle::from_rrd(
        BufReader::new(file),
        &LogSource::File {
            path: path.to_path_buf(),
        },
    )
    .map_err(|e| format!("cannot decode `{}`: {e}", path.display()))?;
    let mut out = RrdSummary::default();
    for db in bundle.entity_dbs() {
        if db.store_kind() == rerun::StoreKind::Blueprint {
            out.has_blueprint = true;
            continue;
        }
        let engine = db.storage_engine();
        for chunk in engine.store().iter_physical_chunks() {
            let entity = chunk.entity_path().to_string();
            if chunk.is_static() {
                out.statics.insert(entity);
                continue;
            }
            for (name, col) in chunk.timelines() {
                if name.as_str() == paths::TIMELINE {
                    out.times
                        .entry(entity.clone())
                        .or_default()
                        .extend(col.times_raw().iter().copied());
                }
            }
        }
    }
    Ok(out)
}
