//! Reading a recording back: the `.rrd` file the [`crate::Recorder`] wrote, decoded with the
//! Rerun SDK's own reader (`re_log_encoding`, `re_chunk`) into plain per-step data.
//!
//! What comes back is what the recorder wrote ([`crate::paths`]): every scalar series on the
//! `step` timeline by entity path, the event and monitor-log lines with their steps, the
//! static run info and config text. A file that ends early (a killed monitor's) reads up to
//! its last whole message, and [`Readback::truncated`] says why it stopped.

use crate::paths;
use re_chunk::Chunk;
use re_log_types::{LogMsg, StoreKind, TimelineName};
use rerun::{Scalars, TextDocument, TextLog};
use std::collections::BTreeMap;
use std::io::BufReader;
use std::path::Path;

/// A recording, read back.
#[derive(Debug, Clone, Default)]
pub struct Readback {
    /// `run/config`: the resolved run config text.
    pub config_text: Option<String>,
    /// `run/files/<n>`: the files the config names, `(path as named, text)`.
    pub files: Vec<(String, String)>,
    /// `run/info`: `source`, `config_file`, `seed`, `git_revision`, `contract_version`.
    pub info: BTreeMap<String, String>,
    /// Every scalar series by entity path: `(step, values of the row)`, in file order.
    pub series: BTreeMap<String, Vec<(u64, Vec<f64>)>>,
    /// `events` lines: `(step, text)`.
    pub events: Vec<(u64, String)>,
    /// `monitor/log` lines: `(step, text)`.
    pub monitor_log: Vec<(u64, String)>,
    /// The decoder's error, if it met one before the end of the file (a file cut in the
    /// middle of a message usually just ends: its last whole message is the last one read).
    pub truncated: Option<String>,
}

/// A file that is not a recording at all.
#[derive(Debug, thiserror::Error)]
pub enum ReadbackError {
    /// It cannot be opened.
    #[error("{file}: {source}")]
    Open {
        /// The file.
        file: String,
        /// Why.
        source: std::io::Error,
    },
    /// It does not start like an `.rrd` file.
    #[error("{file}: not a Rerun recording: {message}")]
    NotARecording {
        /// The file.
        file: String,
        /// The decoder's reason.
        message: String,
    },
}

impl Readback {
    /// The single-valued series at `path`, by step (the first row of a step wins).
    pub fn scalar_by_step(&self, path: &str) -> BTreeMap<u64, f64> {
        let mut out = BTreeMap::new();
        for (step, v) in self.series.get(path).into_iter().flatten() {
            if let Some(&x) = v.first() {
                out.entry(*step).or_insert(x);
            }
        }
        out
    }

    /// The rows at `path` by step (the first row of a step wins).
    pub fn rows_by_step(&self, path: &str) -> BTreeMap<u64, Vec<f64>> {
        let mut out = BTreeMap::new();
        for (step, v) in self.series.get(path).into_iter().flatten() {
            out.entry(*step).or_insert_with(|| v.clone());
        }
        out
    }
}

/// Reads a recording. Only a file that cannot be opened or is not an `.rrd` at all is an
/// error; one that ends early is read up to where it ends.
pub fn read(path: &Path) -> Result<Readback, ReadbackError> {
    let file = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|source| ReadbackError::Open {
        file: file.clone(),
        source,
    })?;
    let messages = re_log_encoding::Decoder::<LogMsg>::decode_eager(BufReader::new(f)).map_err(|e| {
        ReadbackError::NotARecording {
            file: file.clone(),
            message: e.to_string(),
        }
    })?;
    let mut out = Readback::default();
    for msg in messages {
        let msg = match msg {
            Ok(m) => m,
            Err(e) => {
                out.truncated = Some(e.to_string());
                break;
            }
        };
        let LogMsg::ArrowMsg(store, arrow) = msg else {
            continue;
        };
        if store.kind() != StoreKind::Recording {
            continue;
        }
        match Chunk::from_arrow_msg(&arrow) {
            Ok(chunk) => take(&chunk, &mut out),
            Err(e) => {
                out.truncated = Some(e.to_string());
                break;
            }
        }
    }
    Ok(out)
}

/// The step of each row of a temporal chunk.
fn steps(chunk: &Chunk) -> Vec<u64> {
    let step = TimelineName::from(paths::TIMELINE_STEP);
    chunk
        .iter_indices(&step)
        .map(|(t, _)| u64::try_from(t.as_i64()).unwrap_or(0))
        .collect()
}

fn take(chunk: &Chunk, out: &mut Readback) {
    let entity = chunk.entity_path().to_string();
    let entity = entity.trim_start_matches('/');
    if chunk.is_static() {
        take_static(chunk, entity, out);
        return;
    }
    let scalars = Scalars::descriptor_scalars().component;
    if chunk.components().get_array(scalars).is_some() {
        let rows = out.series.entry(entity.to_string()).or_default();
        let steps = steps(chunk);
        for (step, values) in steps.into_iter().zip(chunk.iter_slices::<f64>(scalars)) {
            rows.push((step, values.to_vec()));
        }
        return;
    }
    let text = TextLog::descriptor_text().component;
    let lines = match entity {
        paths::EVENTS => &mut out.events,
        paths::MONITOR_LOG => &mut out.monitor_log,
        _ => return,
    };
    for (step, texts) in steps(chunk).into_iter().zip(chunk.iter_slices::<String>(text)) {
        for t in texts {
            lines.push((step, t.to_string()));
        }
    }
}

fn take_static(chunk: &Chunk, entity: &str, out: &mut Readback) {
    match entity {
        paths::RUN_CONFIG => {
            let text = TextDocument::descriptor_text().component;
            if let Some(t) = chunk.iter_slices::<String>(text).flatten().next() {
                out.config_text = Some(t.to_string());
            }
        }
        paths::RUN_INFO => {
            let document = TextDocument::descriptor_text().component;
            for d in chunk.component_descriptors() {
                if d.component == document {
                    continue;
                }
                if let Some(v) = chunk.iter_slices::<String>(d.component).flatten().next() {
                    out.info.insert(d.component.to_string(), v.to_string());
                }
            }
        }
        e if e.starts_with(paths::RUN_FILES) => {
            let document = TextDocument::descriptor_text().component;
            let text = chunk.iter_slices::<String>(document).flatten().next();
            let named = chunk
                .component_descriptors()
                .find(|d| d.component.as_str() == "path")
                .and_then(|d| chunk.iter_slices::<String>(d.component).flatten().next());
            if let (Some(named), Some(text)) = (named, text) {
                out.files.push((named.to_string(), text.to_string()));
            }
        }
        _ => {}
    }
}
