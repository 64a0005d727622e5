//! A shard's journal (`journal.jsonl` in `--out`): every flight's row and latency histograms
//! appended as the flight is settled, so that a stopped campaign (SIGTERM, SIGINT, even
//! SIGKILL or a lost node) keeps every flight it flew, and `--resume` flies only the others.
//!
//! The first line is the [`JournalHead`]: what the shard is (spec, seed, modes, program,
//! shard, build), checked by `--resume` so that a folder is only ever continued by the same
//! shard of the same campaign. Every further line is one flight in one mode: its `rows.csv`
//! cells and the data lines of its `latency.hlog`. Each line is written whole by one `write`
//! and never buffered, so a process killed at any moment leaves at most a partial last line,
//! which the next `--resume` drops (that flight is flown again). The row cells read back to
//! the same row ([`Row::parse`]) and the histograms to the same buckets, so a resumed shard
//! writes the same `rows.csv` and results as an uninterrupted one. The journal is removed once
//! the shard's files are written complete; until then it takes about 3.4 kB per flight and
//! mode (3.3 to 3.6 kB a line, measured for lockstep linear flights).

use std::collections::BTreeSet;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};

use serde::{Deserialize, Serialize};

use super::hist::HistSet;
use super::row::Row;
use super::shard::ShardRecord;
use super::{CampaignError, Shard};

/// The journal's file name in `--out`.
pub const JOURNAL_FILE: &str = "journal.jsonl";
/// Schema version of the journal.
pub const SCHEMA: u32 = 1;

/// The journal's first line: the shard it belongs to.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct JournalHead {
    /// [`SCHEMA`].
    pub journal: u32,
    /// The spec file's text.
    pub spec: String,
    /// The resolved base scenario (TOML).
    pub base_scenario: String,
    /// Campaign seed.
    pub seed: u64,
    /// Flights of the whole campaign.
    pub flights: u64,
    /// Modes, in spec order.
    pub modes: Vec<String>,
    /// The program of the mode `brought`, as run.
    pub guidance_program: Option<String>,
    /// Clock.
    pub clock: String,
    /// The shard.
    pub shard: Shard,
    /// Product version.
    pub version: String,
    /// Git commit of the build.
    pub git_commit: String,
    /// The drawn-value columns of the rows.
    pub keys: Vec<String>,
}

impl JournalHead {
    /// The first field in which `self` (the folder's) and `now` (this command's) differ,
    /// as a sentence for the user; `None` when they are the same shard of the same campaign.
    pub fn difference(&self, now: &JournalHead) -> Option<String> {
        if self.spec != now.spec || self.base_scenario != now.base_scenario {
            Some("was started from another spec (or another base scenario file): resume it with the spec it was started with".into())
        } else if self.shard != now.shard {
            Some(format!(
                "holds shard {}/{} of its campaign, not shard {}/{}: resume it with --shard {}/{} (or the array task of that shard)",
                self.shard.k, self.shard.n, now.shard.k, now.shard.n, self.shard.k, self.shard.n
            ))
        } else if self.guidance_program != now.guidance_program {
            Some(format!(
                "was flown with another guidance program ({}, not {}): resume it with the same --guidance-exec",
                self.guidance_program.as_deref().unwrap_or("none"),
                now.guidance_program.as_deref().unwrap_or("none")
            ))
        } else if self.version != now.version || self.git_commit != now.git_commit {
            Some(format!(
                "was flown by another build (cosim {} at {}, this is {} at {}): resume it with that build",
                self.version, self.git_commit, now.version, now.git_commit
            ))
        } else if self != now {
            Some("was started by another campaign command".into())
        } else {
            None
        }
    }
}

/// One journal line after the head: a flight in one mode.
#[derive(Debug, Serialize, Deserialize)]
struct Entry {
    /// The row's `rows.csv` cells.
    row: Vec<String>,
    /// The data lines of the flight's `latency.hlog` (empty without one).
    hlog: String,
}

/// What a journal already holds: the rows and histograms of the flights flown.
#[derive(Debug, Default)]
pub struct Resumed {
    /// The rows, in journal order.
    pub rows: Vec<Row>,
    /// Their histograms, by `<mode>.<histogram>`.
    pub hists: HistSet,
}

impl Resumed {
    /// The (index, mode) of every row.
    pub fn done(&self) -> BTreeSet<(u64, String)> {
        self.rows
            .iter()
            .map(|r| (r.index, r.mode.clone()))
            .collect()
    }
}

/// The open journal of a shard being flown.
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: Mutex<File>,
}

/// How `--out` was opened for a shard.
#[derive(Debug)]
pub enum Opened {
    /// Fly: the journal to append to, and what it already held.
    Fly(Journal, Resumed),
    /// `--resume` of a shard already complete: its record, nothing to fly.
    Complete(Box<ShardRecord>),
}

impl Journal {
    /// The journal's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends flight `row` with its `latency.hlog` bytes (if any), as one line in one write.
    pub fn append(&self, row: &Row, hlog: Option<&[u8]>) -> Result<(), CampaignError> {
        let hlog = hlog.map_or_else(String::new, data_lines);
        let entry = Entry {
            row: row.cells(),
            hlog,
        };
        let mut line = serde_json::to_vec(&entry)
            .map_err(|e| CampaignError::Output(format!("{}: {e}", self.path.display())))?;
        line.push(b'\n');
        let mut f = self.file.lock().unwrap_or_else(PoisonError::into_inner);
        f.write_all(&line).and_then(|()| f.flush()).map_err(|e| {
            CampaignError::Output(format!("cannot append to {}: {e}", self.path.display()))
        })
    }

    /// Removes the journal (the shard's files are written complete).
    pub fn remove(self) -> Result<(), CampaignError> {
        std::fs::remove_file(&self.path).map_err(|e| {
            CampaignError::Output(format!("cannot remove {}: {e}", self.path.display()))
        })
    }
}

/// The interval-log data lines of a flight's `latency.hlog` (its comments and legend dropped:
/// a log of its `Tag=` lines alone reads back to the same histograms).
fn data_lines(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes)
        .lines()
        .filter(|l| l.starts_with("Tag="))
        .fold(String::new(), |mut s, l| {
            s.push_str(l);
            s.push('\n');
            s
        })
}

/// Opens `out` for the shard `head`: a fresh journal (the folder prepared as without a
/// journal: empty or new, or emptied with `overwrite`), or with `resume` the folder's journal
/// continued. Refused (exit 2): a stopped shard's folder without `resume` or `overwrite`
/// (saying how many rows it holds and what to do), and with `resume` a folder of another
/// campaign or shard (saying which) or one that holds no campaign.
pub fn open(
    out: &Path,
    head: &JournalHead,
    resume: bool,
    overwrite: bool,
) -> Result<Opened, CampaignError> {
    let path = out.join(JOURNAL_FILE);
    let has_journal = path.is_file();
    let usage = CampaignError::Usage;
    if !resume {
        if has_journal && !overwrite {
            let (old, resumed) = read(&path)?;
            let what = if old.shard == Shard::ALL {
                "campaign".to_string()
            } else {
                format!("campaign shard {}/{}", old.shard.k, old.shard.n)
            };
            return Err(usage(format!(
                "--out: {} holds a stopped {what} ({} of its {} rows flown, in {JOURNAL_FILE}): add --resume to fly the others, or --overwrite to start again",
                out.display(),
                resumed.rows.len(),
                shard_rows(&old)
            )));
        }
        return fresh(out, &path, head, overwrite);
    }
    if has_journal {
        let (old, resumed) = read(&path)?;
        if let Some(d) = old.difference(head) {
            return Err(usage(format!("--resume: {} {d}", out.display())));
        }
        let file = OpenOptions::new().append(true).open(&path).map_err(|e| {
            CampaignError::Output(format!("cannot append to {}: {e}", path.display()))
        })?;
        return Ok(Opened::Fly(
            Journal {
                path,
                file: Mutex::new(file),
            },
            resumed,
        ));
    }
    let record = out.join("shard.json");
    if record.is_file() {
        let rec = read_record(&record)?;
        let now_shard = Some(head.shard);
        let same = rec.spec == head.spec
            && rec.base_scenario == head.base_scenario
            && rec.shard == now_shard;
        if !same {
            let d = if rec.shard != now_shard {
                match rec.shard {
                    Some(s) => format!(
                        "holds shard {}/{} of its campaign, not shard {}/{}",
                        s.k, s.n, head.shard.k, head.shard.n
                    ),
                    None => "holds a flight flown alone (campaign flight)".into(),
                }
            } else {
                "was flown from another spec".into()
            };
            return Err(usage(format!("--resume: {} {d}", out.display())));
        }
        if rec.incomplete.is_some() {
            return Err(usage(format!(
                "--resume: {} holds a stopped shard but no {JOURNAL_FILE}: fly it again with --overwrite",
                out.display()
            )));
        }
        return Ok(Opened::Complete(Box::new(rec)));
    }
    // Nothing of a campaign there: a new or empty folder is flown from the start (so that a
    // requeued array task can always pass --resume); anything else is refused as without it.
    fresh(out, &path, head, false).map_err(|e| match e {
        CampaignError::Usage(m) => usage(format!(
            "{m} (--resume: it holds no {JOURNAL_FILE} of a stopped campaign)"
        )),
        other => other,
    })
}

/// The rows a shard flies: its flights times the modes.
fn shard_rows(head: &JournalHead) -> u64 {
    let s = head.shard;
    let flights = (0..head.flights).filter(|&i| s.owns(i)).count() as u64;
    flights * head.modes.len() as u64
}

/// A fresh journal with its head line in the prepared folder.
fn fresh(
    out: &Path,
    path: &Path,
    head: &JournalHead,
    overwrite: bool,
) -> Result<Opened, CampaignError> {
    crate::run::outdir::prepare(out, overwrite).map_err(|e| CampaignError::Usage(e.to_string()))?;
    let mut line = serde_json::to_vec(head)
        .map_err(|e| CampaignError::Output(format!("{}: {e}", path.display())))?;
    line.push(b'\n');
    let write = |mut f: File| f.write_all(&line).map(|()| f);
    let file = File::create(path)
        .and_then(write)
        .map_err(|e| CampaignError::Output(format!("cannot write {}: {e}", path.display())))?;
    Ok(Opened::Fly(
        Journal {
            path: path.to_path_buf(),
            file: Mutex::new(file),
        },
        Resumed::default(),
    ))
}

/// A `shard.json`.
fn read_record(path: &Path) -> Result<ShardRecord, CampaignError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CampaignError::Input(format!("{}: cannot read: {e}", path.display())))?;
    serde_json::from_str(&text).map_err(|e| {
        CampaignError::Input(format!(
            "{} line {} column {}: {e}",
            path.display(),
            e.line(),
            e.column()
        ))
    })
}

/// Reads a journal: its head and the flights it holds. A partial last line (the process was
/// killed while writing it) is dropped and cut off the file, so that appending goes on from
/// a whole line; any other bad line is an error naming the file and the line.
pub fn read(path: &Path) -> Result<(JournalHead, Resumed), CampaignError> {
    let bytes = std::fs::read(path)
        .map_err(|e| CampaignError::Input(format!("{}: cannot read: {e}", path.display())))?;
    let whole = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
    if whole < bytes.len() {
        let cut = OpenOptions::new()
            .write(true)
            .open(path)
            .and_then(|f| f.set_len(whole as u64));
        cut.map_err(|e| CampaignError::Output(format!("cannot truncate {}: {e}", path.display())))?;
    }
    let bad = |line: usize, m: String| {
        CampaignError::Input(format!("{} line {line}: {m}", path.display()))
    };
    let mut lines = bytes[..whole].split(|&b| b == b'\n');
    let head: JournalHead = serde_json::from_slice(lines.next().unwrap_or_default())
        .map_err(|e| bad(1, format!("not a campaign journal head: {e}")))?;
    let mut resumed = Resumed::default();
    let mut seen = BTreeSet::new();
    for (k, line) in lines.enumerate() {
        let n = k + 2;
        if line.is_empty() {
            continue;
        }
        let entry: Entry = serde_json::from_slice(line)
            .map_err(|e| bad(n, format!("column {}: {e}", e.column())))?;
        let cells: Vec<&str> = entry.row.iter().map(String::as_str).collect();
        let what = format!("{} line {n}", path.display());
        let row = Row::parse(&cells, head.keys.len(), &what)?;
        if !head.shard.owns(row.index) || !head.modes.contains(&row.mode) {
            return Err(bad(
                n,
                format!("flight {} {} is not of this shard", row.index, row.mode),
            ));
        }
        if !seen.insert((row.index, row.mode.clone())) {
            return Err(bad(
                n,
                format!("flight {} {} is in the journal twice", row.index, row.mode),
            ));
        }
        resumed
            .hists
            .add_log(entry.hlog.as_bytes(), &row.mode, &what)?;
        resumed.rows.push(row);
    }
    Ok((head, resumed))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn head(shard: Shard) -> JournalHead {
        JournalHead {
            journal: SCHEMA,
            spec: "[campaign]\n".into(),
            base_scenario: String::new(),
            seed: 1,
            flights: 4,
            modes: vec!["linear".into()],
            guidance_program: None,
            clock: "lockstep".into(),
            shard,
            version: "0".into(),
            git_commit: "x".into(),
            keys: vec!["perturbation.kT".into()],
        }
    }

    /// Flight `index` of the mode linear, one draw.
    fn row(index: u64) -> Row {
        Row {
            index,
            mode: "linear".into(),
            draw: vec![format!("0.9{index}")],
            ..crate::campaign::row::example()
        }
    }

    /// Rows appended read back the same; a partial last line (a kill while it was written)
    /// is dropped and cut off, and appending goes on from a whole line; another shard or
    /// spec is told apart.
    #[test]
    fn appended_rows_survive_a_torn_last_line() {
        let dir = crate::test_dirs::fresh("journal-test");
        let h = head(Shard::ALL);
        let Opened::Fly(j, resumed) = open(&dir, &h, false, false).unwrap() else {
            panic!("a new folder is flown")
        };
        assert!(resumed.rows.is_empty());
        j.append(&row(0), None).unwrap();
        j.append(&row(2), None).unwrap();
        drop(j);
        let path = dir.join(JOURNAL_FILE);
        let whole = std::fs::read(&path).unwrap();
        let mut torn = whole.clone();
        torn.extend_from_slice(br#"{"row":["3","lin"#);
        std::fs::write(&path, &torn).unwrap();
        let (back, resumed) = read(&path).unwrap();
        assert_eq!(back, h);
        assert_eq!(resumed.rows, vec![row(0), row(2)]);
        assert_eq!(std::fs::read(&path).unwrap(), whole, "the torn line stays");
        // Without --resume: refused, naming the rows held.
        let e = open(&dir, &h, false, false).unwrap_err().to_string();
        assert!(
            e.contains("2 of its 4 rows") && e.contains("--resume"),
            "{e}"
        );
        let Opened::Fly(j, resumed) = open(&dir, &h, true, false).unwrap() else {
            panic!("a stopped folder is resumed")
        };
        assert_eq!(resumed.done().len(), 2);
        j.append(&row(3), None).unwrap();
        assert_eq!(read(&path).unwrap().1.rows.len(), 3);
        let e = open(&dir, &head(Shard { k: 1, n: 2 }), true, false).unwrap_err();
        assert!(e.to_string().contains("not shard 1/2"), "{e}");
        let mut other = h.clone();
        other.spec.push_str("seed = 2\n");
        assert!(
            h.difference(&other)
                .is_some_and(|d| d.contains("another spec"))
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
