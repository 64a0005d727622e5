//! The launcher's own record of a run, `cosim.json`: its exit status and what it means, and
//! how each process ended (with the deaths of the restarted ones). The restart counts also go
//! into the monitor's `summary.json` (`restarts`), when the monitor wrote one.

use std::path::Path;

use std::collections::BTreeMap;

use serde_json::Value;
use shared_types::records::{CosimRecord, ProcessEnding};

use crate::launch::Supervisor;

/// Schema version of `cosim.json`.
pub const SCHEMA: u32 = CosimRecord::SCHEMA;

/// What an exit status of `cosim run` means (README "Failure behaviour").
pub fn meaning(code: u8) -> &'static str {
    cosim::worker::status_meaning(code)
}

/// Writes `cosim.json` and adds the restart counts to `summary.json`. A failure to write is a
/// warning: the processes' own records are complete without it.
pub fn write(dir: &Path, sup: &Supervisor, code: u8) {
    let restarts: BTreeMap<String, u32> = sup
        .restarts()
        .into_iter()
        .filter(|(name, _)| *name != "plant")
        .map(|(name, n)| (name.to_string(), n))
        .collect();
    let processes = sup
        .endings()
        .into_iter()
        .map(|(name, earlier_deaths, ended)| ProcessEnding {
            earlier_deaths,
            ended,
            name: name.to_string(),
        })
        .collect();
    let record = CosimRecord {
        exit_status: code,
        meaning: meaning(code).to_string(),
        processes,
        restarts: restarts.clone(),
        schema: SCHEMA,
    };
    let record = match serde_json::to_value(&record) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("cosim: warning: cannot serialise cosim.json: {e}");
            return;
        }
    };
    let restarts: serde_json::Map<String, Value> = restarts
        .into_iter()
        .map(|(name, n)| (name, Value::from(n)))
        .collect();
    if let Err(e) = write_json(&dir.join("cosim.json"), &record) {
        eprintln!("cosim: warning: cannot write cosim.json: {e}");
    }
    let summary = dir.join("summary.json");
    let Ok(text) = std::fs::read_to_string(&summary) else {
        return;
    };
    match serde_json::from_str::<Value>(&text) {
        Ok(Value::Object(mut m)) => {
            m.insert("restarts".into(), Value::Object(restarts));
            if let Err(e) = write_json(&summary, &Value::Object(m)) {
                eprintln!("cosim: warning: cannot add the restarts to summary.json: {e}");
            }
        }
        _ => eprintln!("cosim: warning: summary.json is not a JSON object; restarts not added"),
    }
}

/// Pretty JSON to `path` atomically (temporary file, then rename).
fn write_json(path: &Path, v: &Value) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(v).map_err(std::io::Error::other)?;
    shared_types::records::write_atomic(path, &(text + "\n"))
}
