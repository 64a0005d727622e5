//! `campaign.json`, `campaign.csv` and the plots from a campaign's rows, in bounded memory:
//! a [`Tally`] sees the rows (sorted by flight index and mode) pass after pass and keeps only
//! per-mode counts, sums, the exact selections of the percentiles ([`StreamSummary`]) and
//! the plotted flights' errors (at most [`PLOT_FLIGHTS`] flights). Its numbers are the same
//! doubles a computation over all rows held at once gives.

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::{Value, json};
use shared_types::scenario::Scenario;

use super::plots::PlotData;
use super::row::{CONDITIONS, ERRORS, Row};
use super::shard::ShardRecord;
use super::stats::{Proportion, StreamSummary, wilson};
use super::{CampaignError, write_file};
use crate::batch::Verdict;

/// Schema version of `campaign.json`.
pub const SCHEMA: u32 = 1;
/// The most flights whose errors are plotted; above it, one flight in `stride` (the flights
/// whose index is a multiple of it), so the plotted flights do not depend on the sharding.
pub const PLOT_FLIGHTS: u64 = 10_000;

/// The tally of one mode's rows.
#[derive(Debug, Clone)]
struct ModeTally {
    /// Rows.
    n: u64,
    /// Terminal errors in [`ERRORS`] order.
    errors: [StreamSummary; 7],
    /// Cut-off times.
    cutoff: StreamSummary,
    /// Whether any row judged condition `k`.
    judged: [bool; 6],
    /// Rows meeting condition `k`.
    met: [u64; 6],
    /// Rows per verdict name.
    verdicts: BTreeMap<&'static str, u64>,
    /// Sums of the fallbacks, due ticks and deadline misses.
    fallbacks: u64,
    due: u64,
    misses: u64,
    /// Rows with a fallback.
    with_fallback: u64,
    /// Terminal errors of the plotted flights.
    plotted: Vec<[f64; 7]>,
    /// Rows with terminal errors.
    with_errors: u64,
}

impl Default for ModeTally {
    fn default() -> Self {
        ModeTally {
            n: 0,
            errors: Default::default(),
            cutoff: StreamSummary::default(),
            judged: [false; 6],
            met: [0; 6],
            verdicts: Verdict::ALL.iter().map(|v| (v.name(), 0)).collect(),
            fallbacks: 0,
            due: 0,
            misses: 0,
            with_fallback: 0,
            plotted: Vec::new(),
            with_errors: 0,
        }
    }
}

/// The results of a campaign's rows, gathered pass after pass ([`Tally::offer`] every row in
/// order, then [`Tally::end_pass`], while [`Tally::needs_pass`]).
#[derive(Debug, Clone)]
pub struct Tally {
    /// The campaign's modes.
    modes: Vec<String>,
    /// Per mode.
    per_mode: Vec<ModeTally>,
    /// Rows (of any mode) in the first pass.
    rows: u64,
    /// Passes ended.
    passes: u32,
    /// Flights plotted: those whose index is a multiple of this.
    stride: u64,
}

impl Tally {
    /// The tally of a campaign of `flights` flights in `modes`.
    pub fn new(modes: &[String], flights: u64) -> Tally {
        let stride = flights.div_ceil(PLOT_FLIGHTS).max(1);
        // The plotted errors are reserved whole, at most PLOT_FLIGHTS per mode.
        let plotted = flights.div_ceil(stride).min(PLOT_FLIGHTS) as usize;
        let per_mode = (0..modes.len())
            .map(|_| ModeTally {
                plotted: Vec::with_capacity(plotted),
                ..ModeTally::default()
            })
            .collect();
        Tally {
            modes: modes.to_vec(),
            per_mode,
            rows: 0,
            passes: 0,
            stride,
        }
    }

    /// Rows seen in the first pass.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// One row of the current pass (the rows in the same order on every pass).
    pub fn offer(&mut self, r: &Row) {
        let first = self.passes == 0;
        if first {
            self.rows += 1;
        }
        let Some(m) = self.modes.iter().position(|x| *x == r.mode) else {
            return;
        };
        let t = &mut self.per_mode[m];
        if let Some(e) = r.errors {
            for (s, v) in t.errors.iter_mut().zip(e) {
                if s.needs_pass() {
                    s.offer(v);
                }
            }
        }
        if let Some(c) = r.cutoff_s
            && t.cutoff.needs_pass()
        {
            t.cutoff.offer(c);
        }
        if !first {
            return;
        }
        t.n += 1;
        for k in 0..CONDITIONS.len() {
            t.judged[k] |= !r.conditions[k].is_empty();
            t.met[k] += u64::from(r.conditions[k] == "met");
        }
        *t.verdicts.entry(r.verdict.name()).or_default() += 1;
        t.fallbacks += r.counts[2];
        t.due += r.counts[4];
        t.misses += r.counts[5];
        t.with_fallback += u64::from(r.counts[2] > 0);
        if let Some(e) = r.errors {
            t.with_errors += 1;
            if r.index % self.stride == 0 {
                t.plotted.push(e);
            }
        }
    }

    /// Ends a pass.
    pub fn end_pass(&mut self) {
        for t in &mut self.per_mode {
            for s in t.errors.iter_mut().chain([&mut t.cutoff]) {
                if s.needs_pass() {
                    s.end_pass();
                }
            }
        }
        self.passes += 1;
    }

    /// Whether another pass over the rows is needed.
    pub fn needs_pass(&self) -> bool {
        self.passes == 0
            || self
                .per_mode
                .iter()
                .any(|t| t.errors.iter().chain([&t.cutoff]).any(|s| s.needs_pass()))
    }
}

/// Writes `campaign.json`, `campaign.csv` and the plots into `out` from `rows` (sorted by
/// index and mode order) held in memory.
pub fn write_results(
    out: &Path,
    records: &[ShardRecord],
    rows: &[Row],
) -> Result<(), CampaignError> {
    let first = &records[0];
    let mut tally = Tally::new(&first.modes, first.flights);
    while tally.needs_pass() {
        rows.iter().for_each(|r| tally.offer(r));
        tally.end_pass();
    }
    write_tally(out, records, &tally, None)
}

/// Writes `campaign.json`, `campaign.csv` and the plots into `out` from a finished tally.
pub fn write_tally(
    out: &Path,
    records: &[ShardRecord],
    tally: &Tally,
    partial: Option<Value>,
) -> Result<(), CampaignError> {
    let first = &records[0];
    let base = Scenario::from_toml_str(&first.base_scenario)
        .map_err(|e| CampaignError::Input(format!("shard.json base_scenario: {e}")))?;
    let mut per_mode = serde_json::Map::new();
    let mut csv = String::from("mode,quantity,n,mean,sd,abs_p50,abs_p99,abs_max,k,p,lo,hi\n");
    for (mode, t) in tally.modes.iter().zip(&tally.per_mode) {
        let (json, lines) = mode_stats(t, &base);
        per_mode.insert(mode.clone(), json);
        for l in lines {
            csv.push_str(&format!("{mode},{l}\n"));
        }
    }
    let mut campaign = json!({
        "schema": SCHEMA,
        "version": first.version,
        "git_commit": first.git_commit,
        "spec": first.spec,
        "base_scenario": first.base_scenario,
        "seed": first.seed,
        "flights": first.flights,
        "modes": first.modes,
        "clock": first.clock,
        "rows": tally.rows,
        "per_mode": Value::Object(per_mode),
        "notes": {
            "terminal_errors": "mean and sd of the signed error; abs_p50, abs_p99 (nearest rank) and abs_max of |error|; over the flights with a terminal state",
            "conditions": "fraction of the mode's flights meeting the condition (a failed flight does not), with its 95 % Wilson interval",
            "deadline_miss": "misses per due tick over all flights, 95 % Wilson interval (ticks taken as independent)",
        },
    });
    if let (Some(p), Some(obj)) = (&first.guidance_program, campaign.as_object_mut()) {
        obj.insert("guidance_program".into(), Value::String(p.clone()));
    }
    // Only a partial merge's campaign.json has the entry: a complete one's bytes are those
    // of an unsharded campaign.
    if let (Some(p), Some(obj)) = (partial, campaign.as_object_mut()) {
        obj.insert("partial".into(), p);
    }
    let text = serde_json::to_string_pretty(&campaign)
        .map_err(|e| CampaignError::Output(format!("campaign.json: {e}")))?;
    write_file(&out.join("campaign.json"), format!("{text}\n").as_bytes())?;
    write_file(&out.join("campaign.csv"), csv.as_bytes())?;
    let data = PlotData {
        modes: &tally.modes,
        errors: tally
            .per_mode
            .iter()
            .map(|t| t.plotted.as_slice())
            .collect(),
        with_errors: tally.per_mode.iter().map(|t| t.with_errors).collect(),
        misses: tally.per_mode.iter().map(|t| (t.misses, t.due)).collect(),
        stride: tally.stride,
    };
    super::plots::draw(out, &data, &base)
}

/// A proportion as JSON and as a `campaign.csv` line tail.
fn prop(p: Proportion, name: &str) -> (Value, String) {
    (
        json!({ "k": p.k, "n": p.n, "p": p.p, "lo": p.lo, "hi": p.hi }),
        format!("{name},{},,,,,,{},{},{},{}", p.n, p.k, p.p, p.lo, p.hi),
    )
}

/// The statistics of one mode: `campaign.json`'s entry and the `campaign.csv` lines
/// (without the mode column).
fn mode_stats(t: &ModeTally, base: &Scenario) -> (Value, Vec<String>) {
    let mut lines = Vec::new();
    let n = t.n;
    let mut errors = serde_json::Map::new();
    for (s, name) in t.errors.iter().zip(ERRORS) {
        if let Some(s) = s.summary() {
            lines.push(format!(
                "{name},{},{},{},{},{},{},,,,",
                s.n, s.mean, s.sd, s.abs_p50, s.abs_p99, s.abs_max
            ));
            errors.insert(name.to_string(), json!(s));
        }
    }
    let primary: Vec<&str> = base.primary().iter().map(|c| c.name()).collect();
    let mut conditions = serde_json::Map::new();
    for (k, c) in CONDITIONS.iter().enumerate() {
        if !t.judged[k] {
            continue;
        }
        let (mut j, l) = prop(wilson(t.met[k], n), &format!("condition {c}"));
        j["priority"] = json!(if primary.contains(c) {
            "primary"
        } else {
            "secondary"
        });
        conditions.insert(c.to_string(), j);
        lines.push(l);
    }
    let (miss_json, miss_line) = prop(wilson(t.misses, t.due), "deadline miss per due tick");
    lines.push(miss_line);
    let (fb_json, fb_line) = prop(wilson(t.with_fallback, n), "flights with a fallback");
    lines.push(fb_line);
    // Keyed by name, so the JSON lists the verdicts as it always has (alphabetically).
    let json = json!({
        "flights": n,
        "verdicts": t.verdicts,
        "terminal_errors": errors,
        "conditions": conditions,
        "deadline_miss": miss_json,
        "due_ticks": t.due,
        "deadline_misses": t.misses,
        "fallbacks": { "total": t.fallbacks, "flights_with_fallback": fb_json },
        "cutoff_s": t.cutoff.summary(),
    });
    (json, lines)
}
