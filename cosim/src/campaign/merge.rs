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

use super::cli::MergeArgs;
use super::hist::HistSet;
use super::results::{Tally, write_tally};
use super::row::{self, Row, RowsWriter};
use super::shard::ShardRecord;
use super::{CampaignError, write_file};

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
    let mut tally = Tally::new(modes, records[0].flights);
    merged(&args.dirs, modes, |r| {
        tally.offer(r);
        Ok(())
    })?;
    tally.end_pass();
    crate::run::outdir::prepare(&args.out, args.overwrite)
        .map_err(|e| CampaignError::Usage(e.to_string()))?;
    let key_refs: Vec<&str> = keys.iter().flatten().map(String::as_str).collect();
    let rows_csv = args.out.join("rows.csv");
    let mut w = RowsWriter::create(&rows_csv, &key_refs)?;
    merged(&args.dirs, modes, |r| {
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
    write_tally(&args.out, &records, &tally)?;
    let rows = tally.rows();
    let expected = records[0].flights * modes.len() as u64;
    if rows < expected {
        eprintln!(
            "cosim: campaign merge: {rows} of the campaign's {expected} rows (flights x modes) were merged"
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

/// Calls `f` on the rows of every folder's `rows.csv` merged in (index, mode) order. Each
/// file must be sorted (as shards write it); a flight and mode met twice, in one folder or
/// two, is an error.
fn merged(
    dirs: &[PathBuf],
    modes: &[String],
    mut f: impl FnMut(&Row) -> Result<(), CampaignError>,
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
        f(&row)?;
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
        merged(&dirs, &modes, |r| {
            got.push(r.clone());
            Ok(())
        })
        .unwrap();
        assert_eq!(got, all);
        // A flight in two folders, and a folder not sorted.
        let (root2, twice) = shards("twice", &[of(0), of(1), of(1)]);
        let e = merged(&twice, &modes, |_| Ok(())).unwrap_err().to_string();
        assert!(
            e.contains("flight 1 linear is in two of the folders"),
            "{e}"
        );
        let mut unsorted: Vec<Row> = of(0);
        unsorted.swap(2, 3);
        let (root3, bad) = shards("unsorted", &[unsorted]);
        let e = merged(&bad, &modes, |_| Ok(())).unwrap_err().to_string();
        assert!(e.contains("not sorted"), "{e}");
        for r in [root, root2, root3] {
            std::fs::remove_dir_all(r).unwrap();
        }
    }
}
