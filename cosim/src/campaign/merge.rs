//! `cosim campaign merge`: shards into the campaign's results, the same bytes whatever the
//! sharding and the order of the folders: the rows merged by flight index and mode, the
//! histograms added bucket by bucket and written canonically, every statistic computed over
//! the merged rows. Nothing of a shard (its number, wall time, host) enters the results.
//!
//! The merge holds no shard's rows: each shard's `rows.csv` is sorted, so the shards are
//! merged as sorted streams (a k-way merge, a few rows of each shard in memory and no file
//! held open between reads). A first pass checks the rows (a flight in two folders, a row
//! out of order) before anything is written; the second writes `rows.csv` as the rows
//! stream; the statistics take what further passes they need over the written `rows.csv`
//! ([`Tally`]). Memory grows with the number of shards, not with the number of flights.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::path::{Path, PathBuf};

use serde_json::{Value, json};

use super::cli::MergeArgs;
use super::hist::HistSet;
use super::results::{Tally, write_tally};
use super::row::{self, Row, RowsWriter};
use super::shard::ShardRecord;
use super::{CampaignError, Shard, write_file};

pub use super::results::{SCHEMA, write_results};

/// `cosim campaign merge DIR... --out DIR`.
pub fn merge_cmd(args: &MergeArgs) -> Result<u8, CampaignError> {
    let mut records = Vec::new();
    let mut hists = HistSet::default();
    let mut keys: Option<Vec<String>> = None;
    for dir in &args.dirs {
        let (rec, k, h) = read_shard(dir)?;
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
        hists.merge(&h)?;
    }
    check_same_campaign(&records, &args.dirs)?;
    let modes = &records[0].modes;
    let flights = records[0].flights;
    let mut tally = Tally::new(modes, flights);
    let mut coverage = Coverage::new(modes.len(), flights);
    merged(&args.dirs, modes, |r, s| {
        if r.index >= flights || !modes.contains(&r.mode) {
            return Err(CampaignError::Input(format!(
                "{}: flight {} {} is not of its campaign (flights 0 to {} in modes {}, as shard.json says)",
                args.dirs[s].join("rows.csv").display(),
                r.index,
                r.mode,
                flights.saturating_sub(1),
                modes.join(", ")
            )));
        }
        coverage.offer(r.index);
        tally.offer(r);
        Ok(())
    })?;
    tally.end_pass();
    let partial = Partial::of(&records, coverage);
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
    let rows_csv = args.out.join("rows.csv");
    let mut w = RowsWriter::create(&rows_csv, &key_refs)?;
    merged(&args.dirs, modes, |r, _| {
        tally.offer(r);
        w.write(r)
    })?;
    w.finish()?;
    tally.end_pass();
    while tally.needs_pass() {
        for r in row::read_rows(&rows_csv)?.1 {
            tally.offer(&r?);
        }
        tally.end_pass();
    }
    write_file(&args.out.join("hist.hlog"), &hists.interval_log()?)?;
    write_tally(
        &args.out,
        &records,
        &tally,
        partial.as_ref().map(Partial::json),
    )?;
    let rows = tally.rows();
    if let Some(p) = &partial {
        eprintln!(
            "cosim: campaign merge: a partial merge: {} (campaign.json says so under \"partial\")",
            p.describe()
        );
    }
    println!(
        "campaign merge: {rows} rows from {} folder(s): {}",
        args.dirs.len(),
        args.out.display()
    );
    Ok(0)
}

/// The sort key of a row: flight index, then the mode's place in the campaign's modes.
type Key = (u64, Option<usize>);

/// Calls `f` on the rows of every folder's `rows.csv` merged in (index, mode) order, each
/// with the index of its folder in `dirs`. Each file must be sorted (as shards write it); a
/// flight and mode met twice, in one folder or two, is an error.
fn merged(
    dirs: &[PathBuf],
    modes: &[String],
    mut f: impl FnMut(&Row, usize) -> Result<(), CampaignError>,
) -> Result<(), CampaignError> {
    let key = |r: &Row| -> Key { (r.index, modes.iter().position(|x| *x == r.mode)) };
    let twice = |r: &Row| {
        CampaignError::Usage(format!(
            "flight {} {} is in two of the folders: merge each shard once",
            r.index, r.mode
        ))
    };
    let mut streams = Vec::with_capacity(dirs.len());
    let mut heads: Vec<Option<Row>> = Vec::with_capacity(dirs.len());
    let mut heap = BinaryHeap::with_capacity(dirs.len());
    for (s, dir) in dirs.iter().enumerate() {
        let (_, mut rows) = row::read_rows(&dir.join("rows.csv"))?;
        let head = rows.next().transpose()?;
        if let Some(r) = &head {
            heap.push(Reverse((key(r), s)));
        }
        heads.push(head);
        streams.push(rows);
    }
    let mut last: Option<Row> = None;
    while let Some(Reverse((k, s))) = heap.pop() {
        let Some(row) = heads[s].take() else { continue };
        if let Some(next) = streams[s].next().transpose()? {
            let nk = key(&next);
            if nk == k && next.mode == row.mode {
                return Err(twice(&next));
            }
            if nk < k {
                return Err(CampaignError::Input(format!(
                    "{}: flight {} {} after flight {} {}: rows.csv is not sorted by flight and mode",
                    dirs[s].join("rows.csv").display(),
                    next.index,
                    next.mode,
                    row.index,
                    row.mode
                )));
            }
            heap.push(Reverse((nk, s)));
            heads[s] = Some(next);
        }
        if let Some(l) = &last
            && l.index == row.index
            && l.mode == row.mode
        {
            return Err(twice(&row));
        }
        f(&row, s)?;
        last = Some(row);
    }
    Ok(())
}

/// A shard folder's record, drawn-value columns and histograms (its rows are read as they
/// are merged).
fn read_shard(dir: &Path) -> Result<(ShardRecord, Vec<String>, HistSet), CampaignError> {
    let path = dir.join("shard.json");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| CampaignError::Usage(format!("{}: cannot read: {e}", path.display())))?;
    let rec: ShardRecord = serde_json::from_str(&text)
        .map_err(|e| CampaignError::Usage(format!("{}: {e}", path.display())))?;
    let (keys, _) = row::read_rows(&dir.join("rows.csv"))?;
    let hpath = dir.join("hist.hlog");
    let bytes = std::fs::read(&hpath)
        .map_err(|e| CampaignError::Usage(format!("{}: cannot read: {e}", hpath.display())))?;
    let mut hists = HistSet::default();
    hists.add_log(&bytes, "", &hpath.display().to_string())?;
    Ok((rec, keys, hists))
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
    /// How many flights have a mode missing.
    pub missing_flights: u64,
    /// The first of them (at most [`LISTED`]), ascending.
    pub first_missing: Vec<u64>,
}

/// How many missing flights a message lists.
const LISTED: usize = 10;

impl Partial {
    /// `None` when `coverage` (the merged rows) holds every flight of the campaign in every
    /// mode.
    pub fn of(records: &[ShardRecord], coverage: Coverage) -> Option<Partial> {
        let first = &records[0];
        let of = first.flights * first.modes.len() as u64;
        let c = coverage.end();
        if c.rows == of {
            return None;
        }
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
            rows: c.rows,
            of,
            missing_shards,
            stopped_shards,
            missing_flights: c.missing,
            first_missing: c.first_missing,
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
            parts.push(format!(
                "missing shard{} {}",
                if n == 1 { "" } else { "s" },
                listing(&ks, n as u64)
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
        let n = self.missing_flights;
        let is: Vec<String> = self.first_missing.iter().map(u64::to_string).collect();
        parts.push(format!(
            "{n} flight{} missing: {}",
            if n == 1 { "" } else { "s" },
            listing(&is, n)
        ));
        parts.join("; ")
    }

    /// `campaign.json`'s `partial` entry.
    pub fn json(&self) -> Value {
        json!({
            "rows": self.rows,
            "of": self.of,
            "missing_shards": self.missing_shards,
            "stopped_shards": self.stopped_shards.iter().map(|s| format!("{}/{}", s.k, s.n)).collect::<Vec<_>>(),
            "missing_flights": self.missing_flights,
        })
    }
}

/// `listed` joined with `, `, and ` and <k> more` when `total` counts `k` more than it lists.
fn listing(listed: &[String], total: u64) -> String {
    let more = total.saturating_sub(listed.len() as u64);
    if more > 0 {
        format!("{} and {more} more", listed.join(", "))
    } else {
        listed.join(", ")
    }
}

/// Which flights the merged rows hold, counted as the rows stream by in index order: a
/// flight is missing when it has fewer rows than the campaign has modes.
#[derive(Debug)]
pub struct Coverage {
    /// Modes of the campaign.
    modes: u64,
    /// Flights of the campaign.
    flights: u64,
    /// Rows seen.
    rows: u64,
    /// The flight whose rows are being counted, and its rows so far.
    current: Option<(u64, u64)>,
    /// The flights before `current` that are done with.
    next: u64,
    /// Flights missing a mode so far.
    missing: u64,
    /// The first of them.
    first_missing: Vec<u64>,
}

impl Coverage {
    /// Nothing seen yet of a campaign of `flights` flights in `modes` modes.
    pub fn new(modes: usize, flights: u64) -> Coverage {
        Coverage {
            modes: modes as u64,
            flights,
            rows: 0,
            current: None,
            next: 0,
            missing: 0,
            first_missing: Vec::new(),
        }
    }

    /// A row of flight `index` (the rows in ascending index order).
    pub fn offer(&mut self, index: u64) {
        self.rows += 1;
        match &mut self.current {
            Some((i, n)) if *i == index => *n += 1,
            _ => {
                self.close(index);
                self.current = Some((index, 1));
            }
        }
    }

    /// Settles the flights before `upto`: the current one and the ones no row named.
    fn close(&mut self, upto: u64) {
        if let Some((i, n)) = self.current.take() {
            if n < self.modes {
                self.miss(i);
            }
            self.next = i + 1;
        }
        while self.next < upto {
            self.miss(self.next);
            self.next += 1;
        }
    }

    fn miss(&mut self, i: u64) {
        self.missing += 1;
        if self.first_missing.len() < LISTED {
            self.first_missing.push(i);
        }
    }

    /// Every flight settled.
    fn end(mut self) -> Coverage {
        let flights = self.flights;
        self.close(flights);
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::Verdict;

    fn row(index: u64, mode: &str) -> Row {
        Row {
            index,
            mode: mode.into(),
            draw: vec![format!("{index}")],
            exit: 0,
            cutoff_s: Some(index as f64),
            errors: None,
            verdict: Verdict::Failed,
            conditions: Default::default(),
            counts: [index; 6],
        }
    }

    /// Folders under a fresh temporary one, each with a rows.csv of the given rows.
    fn shards(name: &str, contents: &[Vec<Row>]) -> (PathBuf, Vec<PathBuf>) {
        let root = std::env::temp_dir().join(format!("cosim-merge-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let dirs: Vec<PathBuf> = (0..contents.len())
            .map(|k| root.join(k.to_string()))
            .collect();
        for (d, rows) in dirs.iter().zip(contents) {
            std::fs::create_dir_all(d).unwrap();
            row::write_csv(&d.join("rows.csv"), &["x"], rows).unwrap();
        }
        (root, dirs)
    }

    #[test]
    fn strided_shards_merge_in_flight_order_and_duplicates_are_found() {
        let modes = vec!["linear".to_string(), "qp".to_string()];
        let all: Vec<Row> = (0..40)
            .flat_map(|i| [row(i, "linear"), row(i, "qp")])
            .collect();
        // Strided shards (i mod 3), given out of order.
        let of = |k: u64| all.iter().filter(|r| r.index % 3 == k).cloned().collect();
        let (root, dirs) = shards("order", &[of(2), of(0), of(1)]);
        let mut got = Vec::new();
        merged(&dirs, &modes, |r, _| {
            got.push(r.clone());
            Ok(())
        })
        .unwrap();
        assert_eq!(got, all);
        // A flight in two folders, and a folder not sorted.
        let (root2, twice) = shards("twice", &[of(0), of(1), of(1)]);
        let e = merged(&twice, &modes, |_, _| Ok(()))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("flight 1 linear is in two of the folders"),
            "{e}"
        );
        let mut unsorted: Vec<Row> = of(0);
        unsorted.swap(2, 3);
        let (root3, bad) = shards("unsorted", &[unsorted]);
        let e = merged(&bad, &modes, |_, _| Ok(())).unwrap_err().to_string();
        assert!(e.contains("not sorted"), "{e}");
        for r in [root, root2, root3] {
            std::fs::remove_dir_all(r).unwrap();
        }
    }
}
