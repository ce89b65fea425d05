//! `--trace FILE.json`: a Chrome trace-event file for Perfetto or chrome://tracing.
//!
//! Recording is `tracing-chrome`'s: every thread is a track (the coordinator, each worker),
//! every span a slice (a step, the grid rebuild, a phase's scatter and gather on the coordinator,
//! each batch's work on its worker; the domain backends' phases on a track per domain, which
//! over MPI is a track per rank). The actor runtime also records an instant event at each
//! end of every message (`send`/`receive`, `reply`/`gathered`, with the message id); when the run
//! ends, [`Trace::finish`] joins each pair with a flow event, the arrow Perfetto draws from
//! sender to receiver. With no `--trace`, no subscriber is installed and each span or event costs
//! one check of a static flag.

use std::io::Write;
use std::path::{Path, PathBuf};
use tracing_subscriber::prelude::*;

/// A trace being recorded: into a temporary file beside its path, which [`Trace::finish`]
/// turns into the final file atomically, so `path` only ever holds a whole, valid trace.
pub struct Trace {
    guard: tracing_chrome::FlushGuard,
    /// The wall clock when recording began: where the trace's time stamps start.
    epoch_unix_us: u64,
    recording: tempfile::NamedTempFile,
    path: PathBuf,
}

impl Trace {
    /// Starts recording for the rest of the process.
    pub fn start(path: &Path) -> std::io::Result<Self> {
        let recording = super::temporary_beside(path)?;
        let file = recording.reopen()?;
        let epoch_unix_us = unix_us(std::time::SystemTime::now());
        let (layer, guard) = tracing_chrome::ChromeLayerBuilder::new()
            .writer(std::io::BufWriter::new(file))
            .include_args(true)
            .include_locations(false)
            .build();
        tracing_subscriber::registry()
            .with(layer)
            .try_init()
            .map_err(std::io::Error::other)?;
        Ok(Self {
            guard,
            epoch_unix_us,
            recording,
            path: path.to_owned(),
        })
    }

    /// Flushes the trace and adds a flow event for every message.
    pub fn finish(self) -> std::io::Result<()> {
        drop(self.guard);
        let text = std::fs::read_to_string(self.recording.path())?;
        let mut events: Vec<serde_json::Value> =
            serde_json::from_str(&text).map_err(std::io::Error::other)?;
        // Name each message event by its kind (`send`, `receive`, …) rather than its source line.
        for e in &mut events {
            if let Some((_, kind)) = message_end(e) {
                e["name"] = kind.into();
            }
        }
        let flows = flow_events(&events);
        events.extend(flows);
        let domains = domain_tracks(&events, self.epoch_unix_us);
        events.retain(|e| e["args"]["start_unix_us"].is_null());
        events.extend(domains);
        super::write_atomically(&self.path, |out| {
            serde_json::to_writer(&mut *out, &events)?;
            out.write_all(b"\n")
        })
    }
}

fn unix_us(t: std::time::SystemTime) -> u64 {
    t.duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default()
        .as_micros() as u64
}

/// Each domain's phases (the `domain span` events its coordinator recorded for it,
/// [`crate::domains::TraceSpan`]) as slices on a track of the domain's own, named
/// `domain D` (over MPI, domain D is rank D).
fn domain_tracks(events: &[serde_json::Value], epoch_unix_us: u64) -> Vec<serde_json::Value> {
    const FIRST_TRACK: u64 = 1_000_000;
    let field = |e: &serde_json::Value, name: &str| -> Option<u64> {
        e["args"][name].as_str()?.parse().ok()
    };
    let mut tracks = std::collections::BTreeMap::new();
    let mut slices = Vec::new();
    for e in events {
        let (Some(domain), Some(start), Some(duration)) = (
            field(e, "domain"),
            field(e, "start_unix_us"),
            field(e, "duration_us"),
        ) else {
            continue;
        };
        let tid = FIRST_TRACK + domain;
        tracks.insert(tid, (domain, e["pid"].clone()));
        slices.push(serde_json::json!({
            "name": e["args"]["phase"].as_str().unwrap_or("phase").trim_matches('"'),
            "cat": "domain", "ph": "X", "pid": e["pid"], "tid": tid,
            "ts": start.saturating_sub(epoch_unix_us), "dur": duration,
        }));
    }
    for (tid, (domain, pid)) in tracks {
        slices.push(serde_json::json!({
            "name": "thread_name", "ph": "M", "pid": pid, "tid": tid,
            "args": { "name": format!("domain {domain}") },
        }));
    }
    slices
}

/// The message id and kind of a message event. `tracing-chrome` records field values as text,
/// strings in their debug form (quoted).
fn message_end(e: &serde_json::Value) -> Option<(u64, String)> {
    let args = &e["args"];
    let msg = args["msg"].as_str()?.parse().ok()?;
    let kind = args["kind"].as_str()?.trim_matches('"').to_string();
    Some((msg, kind))
}

/// For each message, a flow from its `send` to its `receive` and from its `reply` to its
/// `gathered` instant event.
fn flow_events(events: &[serde_json::Value]) -> Vec<serde_json::Value> {
    use std::collections::HashMap;
    let mut ends: HashMap<(u64, String), &serde_json::Value> = HashMap::new();
    for e in events {
        if let Some(key) = message_end(e) {
            ends.insert(key, e);
        }
    }
    let mut flows = Vec::new();
    for ((msg, kind), start) in &ends {
        let (msg, kind) = (*msg, kind.as_str());
        let (finish_kind, lane, name) = match kind {
            "send" => ("receive", 0, "batch"),
            "reply" => ("gathered", 1, "reply"),
            _ => continue,
        };
        let Some(finish) = ends.get(&(msg, finish_kind.to_string())) else {
            continue;
        };
        let id = msg * 2 + lane;
        for (phase, e) in [("s", start), ("f", finish)] {
            flows.push(serde_json::json!({
                "name": name, "cat": "message", "ph": phase, "id": id,
                "ts": e["ts"], "pid": e["pid"], "tid": e["tid"], "bp": "e",
            }));
        }
    }
    flows
}
