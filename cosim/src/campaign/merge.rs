//! `cosim campaign merge`: shards into the campaign's results, the same bytes whatever the
//! sharding and the order of the folders: the rows sorted by flight index and mode, the
//! histograms added bucket by bucket and written canonically, every statistic computed over
//! the sorted rows. Nothing of a shard (its number, wall time, host) enters the results.

use crate::batch::Verdict;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::{Value, json};
use shared_types::scenario::Scenario;

use super::cli::MergeArgs;
use super::hist::HistSet;
use super::row::{self, CONDITIONS, ERRORS, Row};
use super::shard::ShardRecord;
use super::stats::{Proportion, summarize, wilson};
use super::{CampaignError, Shard, write_file};

/// Schema version of `campaign.json`.
pub const SCHEMA: u32 = 1;

/// `cosim campaign merge DIR... --out DIR`.
pub fn merge_cmd(args: &MergeArgs) -> Result<u8, CampaignError> {
    let mut records = Vec::new();
    let mut rows = Vec::new();
    let mut hists = HistSet::default();
    let mut keys: Option<Vec<String>> = None;
    for dir in &args.dirs {
        let (rec, k, r, h) = read_shard(dir)?;
        if let Some(first) = &keys
            && *first != k
        {
            return Err(CampaignError::Usage(format!(
                "{}: rows.csv has other drawn columns than the first folder's",
                dir.display()
            )));
        }
        keys = Some(k);
        records.push(rec);
        rows.extend(r);
        hists.merge(&h)?;
    }
    check_same_campaign(&records, &args.dirs)?;
    let modes = &records[0].modes;
    let order = |m: &str| modes.iter().position(|x| x == m);
    rows.sort_by_key(|r| (r.index, order(&r.mode)));
    if let Some(w) = rows
        .windows(2)
        .find(|w| w[0].index == w[1].index && w[0].mode == w[1].mode)
    {
        return Err(CampaignError::Usage(format!(
            "flight {} {} is in two of the folders: merge each shard once",
            w[0].index, w[0].mode
        )));
    }
    let partial = Partial::of(&records, &rows);
    if let Some(p) = &partial
        && !args.partial
    {
        return Err(CampaignError::Usage(format!(
            "campaign merge: {}; merge every shard, or pass --partial to merge these alone",
            p.describe()
        )));
    }
    crate::run::outdir::prepare(&args.out, args.overwrite)
        .map_err(|e| CampaignError::Usage(e.to_string()))?;
    let key_refs: Vec<&str> = keys.iter().flatten().map(String::as_str).collect();
    row::write_csv(&args.out.join("rows.csv"), &key_refs, &rows)?;
    write_file(&args.out.join("hist.hlog"), &hists.interval_log()?)?;
    write_results_with(&args.out, &records, &rows, partial.as_ref())?;
    if let Some(p) = &partial {
        eprintln!(
            "cosim: campaign merge: a partial merge: {} (campaign.json says so under \"partial\")",
            p.describe()
        );
    }
    println!(
        "campaign merge: {} rows from {} folder(s): {}",
        rows.len(),
        args.dirs.len(),
        args.out.display()
    );
    Ok(0)
}

/// A shard folder's record, drawn-value columns, rows and histograms.
fn read_shard(dir: &Path) -> Result<(ShardRecord, Vec<String>, Vec<Row>, HistSet), CampaignError> {
    let path = dir.join("shard.json");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| CampaignError::Usage(format!("{}: cannot read: {e}", path.display())))?;
    let rec: ShardRecord = serde_json::from_str(&text)
        .map_err(|e| CampaignError::Usage(format!("{}: {e}", path.display())))?;
    let csv_path = dir.join("rows.csv");
    let (keys, rows) = row::read_csv(&csv_path)?;
    if let Some(r) = rows
        .iter()
        .find(|r| r.index >= rec.flights || !rec.modes.contains(&r.mode))
    {
        return Err(CampaignError::Input(format!(
            "{}: flight {} {} is not of its campaign (flights 0 to {} in modes {}, as shard.json says)",
            csv_path.display(),
            r.index,
            r.mode,
            rec.flights.saturating_sub(1),
            rec.modes.join(", ")
        )));
    }
    let hpath = dir.join("hist.hlog");
    let bytes = std::fs::read(&hpath)
        .map_err(|e| CampaignError::Usage(format!("{}: cannot read: {e}", hpath.display())))?;
    let mut hists = HistSet::default();
    hists.add_log(&bytes, "", &hpath.display().to_string())?;
    Ok((rec, keys, rows, hists))
}

/// Every shard is of the same campaign (spec, seed, modes, brought program) and build.
fn check_same_campaign(records: &[ShardRecord], dirs: &[PathBuf]) -> Result<(), CampaignError> {
    let first = &records[0];
    for (r, d) in records.iter().zip(dirs).skip(1) {
        let what = if r.spec != first.spec || r.base_scenario != first.base_scenario {
            "spec"
        } else if r.seed != first.seed {
            "seed"
        } else if r.guidance_program != first.guidance_program {
            "guidance program (--guidance-exec)"
        } else if r.git_commit != first.git_commit || r.version != first.version {
            "build (git commit)"
        } else {
            continue;
        };
        return Err(CampaignError::Usage(format!(
            "{}: another {what} than {}'s: merge only shards of one campaign",
            d.display(),
            dirs[0].display()
        )));
    }
    Ok(())
}

/// What a merge lacks of its campaign: the rows missing, the shards missing (of shards
/// numbered `K/N`), the shards stopped before their end, and the flights missing.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Partial {
    /// Rows merged.
    pub rows: u64,
    /// Rows of the whole campaign (flights times modes).
    pub of: u64,
    /// The shards `K/N` not among the folders, by `K`, when the folders are shards of `N`.
    pub missing_shards: Vec<u64>,
    /// The shards among the folders stopped before all their flights flew (`K/N`).
    pub stopped_shards: Vec<Shard>,
    /// Indices of the flights with a mode missing, ascending.
    pub missing_flights: Vec<u64>,
}

/// How many missing flights a message lists.
const LISTED: usize = 10;

impl Partial {
    /// `None` when `rows` are every flight of the campaign in every mode.
    pub fn of(records: &[ShardRecord], rows: &[Row]) -> Option<Partial> {
        let first = &records[0];
        let of = first.flights * first.modes.len() as u64;
        if rows.len() as u64 == of {
            return None;
        }
        // The rows are sorted by index and hold each flight and mode once.
        let mut per_flight: BTreeMap<u64, usize> = BTreeMap::new();
        for r in rows {
            *per_flight.entry(r.index).or_default() += 1;
        }
        let missing_flights = (0..first.flights)
            .filter(|i| per_flight.get(i) != Some(&first.modes.len()))
            .collect();
        let shards: Vec<Shard> = records.iter().filter_map(|r| r.shard).collect();
        let missing_shards = match shards.first() {
            Some(s) if shards.iter().all(|x| x.n == s.n) => (1..=s.n)
                .filter(|k| !shards.iter().any(|x| x.k == *k))
                .collect(),
            _ => Vec::new(),
        };
        let stopped_shards = records
            .iter()
            .filter(|r| r.incomplete.is_some())
            .filter_map(|r| r.shard)
            .collect();
        Some(Partial {
            rows: rows.len() as u64,
            of,
            missing_shards,
            stopped_shards,
            missing_flights,
        })
    }

    /// One sentence: how many rows, which shards and flights are missing.
    pub fn describe(&self) -> String {
        let mut parts = vec![format!(
            "{} of the campaign's {} rows (flights x modes) are in the folders",
            self.rows, self.of
        )];
        if !self.missing_shards.is_empty() {
            let n = self.missing_shards.len();
            let ks: Vec<String> = self
                .missing_shards
                .iter()
                .take(LISTED)
                .map(u64::to_string)
                .collect();
            let more = if n > LISTED {
                format!(" and {} more", n - LISTED)
            } else {
                String::new()
            };
            parts.push(format!(
                "missing shard{} {}{more}",
                if n == 1 { "" } else { "s" },
                ks.join(", ")
            ));
        }
        if !self.stopped_shards.is_empty() {
            let ks: Vec<String> = self
                .stopped_shards
                .iter()
                .map(|s| format!("{}/{}", s.k, s.n))
                .collect();
            parts.push(format!(
                "stopped before their end (resume them with --resume): shard {}",
                ks.join(", ")
            ));
        }
        let n = self.missing_flights.len();
        let is: Vec<String> = self
            .missing_flights
            .iter()
            .take(LISTED)
            .map(u64::to_string)
            .collect();
        let more = if n > LISTED {
            format!(" and {} more", n - LISTED)
        } else {
            String::new()
        };
        parts.push(format!(
            "{n} flight{} missing: {}{more}",
            if n == 1 { "" } else { "s" },
            is.join(", ")
        ));
        parts.join("; ")
    }

    /// `campaign.json`'s `partial` entry.
    fn json(&self) -> Value {
        json!({
            "rows": self.rows,
            "of": self.of,
            "missing_shards": self.missing_shards,
            "stopped_shards": self.stopped_shards.iter().map(|s| format!("{}/{}", s.k, s.n)).collect::<Vec<_>>(),
            "missing_flights": self.missing_flights.len(),
        })
    }
}

/// Writes `campaign.json`, `campaign.csv` and the plots into `out`.
pub fn write_results(
    out: &Path,
    records: &[ShardRecord],
    rows: &[Row],
) -> Result<(), CampaignError> {
    write_results_with(out, records, rows, None)
}

/// [`write_results`] of a merge, partial when `partial` says what is missing (then
/// `campaign.json` holds it under `partial`; a complete merge's file has no such entry).
pub fn write_results_with(
    out: &Path,
    records: &[ShardRecord],
    rows: &[Row],
    partial: Option<&Partial>,
) -> Result<(), CampaignError> {
    let first = &records[0];
    let base = Scenario::from_toml_str(&first.base_scenario)
        .map_err(|e| CampaignError::Input(format!("shard.json base_scenario: {e}")))?;
    let mut per_mode = serde_json::Map::new();
    let mut csv = String::from("mode,quantity,n,mean,sd,abs_p50,abs_p99,abs_max,k,p,lo,hi\n");
    for mode in &first.modes {
        let mine: Vec<&Row> = rows.iter().filter(|r| &r.mode == mode).collect();
        let (json, lines) = mode_stats(&mine, &base);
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
        "rows": rows.len(),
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
    if let (Some(p), Some(obj)) = (partial, campaign.as_object_mut()) {
        obj.insert("partial".into(), p.json());
    }
    let text = serde_json::to_string_pretty(&campaign)
        .map_err(|e| CampaignError::Output(format!("campaign.json: {e}")))?;
    write_file(&out.join("campaign.json"), format!("{text}\n").as_bytes())?;
    write_file(&out.join("campaign.csv"), csv.as_bytes())?;
    super::plots::draw(out, &first.modes, rows, &base)
}

/// A proportion as JSON and as a `campaign.csv` line tail.
fn prop(p: Proportion, name: &str) -> (Value, String) {
    (
        json!({ "k": p.k, "n": p.n, "p": p.p, "lo": p.lo, "hi": p.hi }),
        format!("{name},{},,,,,,{},{},{},{}", p.n, p.k, p.p, p.lo, p.hi),
    )
}

/// The statistics of one mode's rows (sorted by index): `campaign.json`'s entry and the
/// `campaign.csv` lines (without the mode column).
fn mode_stats(rows: &[&Row], base: &Scenario) -> (Value, Vec<String>) {
    let mut lines = Vec::new();
    let n = rows.len() as u64;
    let mut errors = serde_json::Map::new();
    for (k, name) in ERRORS.iter().enumerate() {
        let v: Vec<f64> = rows.iter().filter_map(|r| r.errors.map(|e| e[k])).collect();
        if let Some(s) = summarize(&v) {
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
        if rows.iter().all(|r| r.conditions[k].is_empty()) {
            continue;
        }
        let met = rows.iter().filter(|r| r.conditions[k] == "met").count() as u64;
        let (mut j, l) = prop(wilson(met, n), &format!("condition {c}"));
        j["priority"] = json!(if primary.contains(c) {
            "primary"
        } else {
            "secondary"
        });
        conditions.insert(c.to_string(), j);
        lines.push(l);
    }
    // Keyed by name, so the JSON lists the verdicts as it always has (alphabetically).
    let mut verdicts: BTreeMap<&str, u64> = Verdict::ALL.iter().map(|v| (v.name(), 0)).collect();
    for r in rows {
        *verdicts.entry(r.verdict.name()).or_default() += 1;
    }
    let sum = |k: usize| rows.iter().map(|r| r.counts[k]).sum::<u64>();
    let (due, misses, fallbacks) = (sum(4), sum(5), sum(2));
    let (miss_json, miss_line) = prop(wilson(misses, due), "deadline miss per due tick");
    lines.push(miss_line);
    let with_fb = rows.iter().filter(|r| r.counts[2] > 0).count() as u64;
    let (fb_json, fb_line) = prop(wilson(with_fb, n), "flights with a fallback");
    lines.push(fb_line);
    let cut: Vec<f64> = rows.iter().filter_map(|r| r.cutoff_s).collect();
    let json = json!({
        "flights": n,
        "verdicts": verdicts,
        "terminal_errors": errors,
        "conditions": conditions,
        "deadline_miss": miss_json,
        "due_ticks": due,
        "deadline_misses": misses,
        "fallbacks": { "total": fallbacks, "flights_with_fallback": fb_json },
        "cutoff_s": summarize(&cut),
    });
    (json, lines)
}
