//! One row of `rows.csv`: a flight in one mode, with its draw, terminal errors, verdict per
//! condition, counts and cut-off. Numbers are written with `{}` (the shortest text that
//! reads back to the same double), so a row read back and written again is the same bytes.

use std::io::{Seek, SeekFrom};
use std::path::{Path, PathBuf};

use monitor::summary::Summary;
use shared_types::records::PlantRecord;
use shared_types::state::TerminalErrors;
use shared_types::verdict::{Priority, judge};

use crate::batch::Verdict;

use super::CampaignError;

/// The six terminal conditions, in column order.
pub const CONDITIONS: [&str; 6] = ["h", "lon", "lat", "V", "gamma", "chi"];
/// The seven terminal error columns, in order.
pub const ERRORS: [&str; 7] = [
    "dh_m",
    "dlon_deg",
    "dlat_deg",
    "dV_mps",
    "dgamma_deg",
    "dchi_deg",
    "dm_kg",
];
/// The count columns, in order.
pub const COUNTS: [&str; 6] = [
    "guidance_cycles",
    "corrections",
    "fallbacks",
    "gate_skips",
    "due_ticks",
    "deadline_misses",
];

/// A flight in one mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Flight index.
    pub index: u64,
    /// Mode name.
    pub mode: String,
    /// Drawn values, in dispersion order.
    pub draw: Vec<String>,
    /// `cosim run`'s exit status for the flight.
    pub exit: u8,
    /// Cut-off time, s.
    pub cutoff_s: Option<f64>,
    /// Terminal errors in [`ERRORS`] order.
    pub errors: Option<[f64; 7]>,
    /// `met`, `primary met`, `missed`, or `failed` (no terminal state).
    pub verdict: Verdict,
    /// Per condition in [`CONDITIONS`] order: `met`, `missed`, or empty (not judged).
    pub conditions: [String; 6],
    /// Counts in [`COUNTS`] order.
    pub counts: [u64; 6],
}

impl Row {
    /// The row of a flown flight from its run folder (`summary.json`, `plant.json`); a
    /// flight without a summary is `failed` with zero counts.
    pub fn read(index: u64, mode: &str, draw: Vec<String>, exit: u8, dir: &Path) -> Row {
        let mut row = Row {
            index,
            mode: mode.to_string(),
            draw,
            exit,
            cutoff_s: None,
            errors: None,
            verdict: Verdict::Failed,
            conditions: Default::default(),
            counts: [0; 6],
        };
        let Ok(summary) = Summary::read(&dir.join("summary.json")) else {
            return row;
        };
        let c = &summary.counts;
        let plant = PlantRecord::read(&dir.join("plant.json")).ok();
        let misses = plant.map_or(c.deadline_misses, |p| p.deadline_misses);
        row.counts = [
            c.guidance_cycles,
            c.corrections,
            c.fallbacks,
            c.gate_skips,
            c.deadline_met + c.deadline_misses,
            misses,
        ];
        row.cutoff_s = summary.terminal.cutoff_s;
        let (Some(e), true, Some(sc)) = (
            summary.terminal.errors,
            exit == 0 || exit == 4,
            summary_scenario(dir),
        ) else {
            return row;
        };
        row.judge(&sc, &e);
        row
    }

    /// The row of a flight the memory engine flew to its cut-off (exit status 0): the same
    /// cells [`Row::read`] makes of the processes' run folder of that flight.
    pub fn of_memory(
        index: u64,
        mode: &str,
        draw: Vec<String>,
        flown: &crate::batch::runner::MemoryFlight,
    ) -> Row {
        let f = &flown.flight;
        let mut row = Row {
            index,
            mode: mode.to_string(),
            draw,
            exit: 0,
            cutoff_s: Some(f.cutoff_s),
            errors: None,
            verdict: Verdict::Failed,
            conditions: Default::default(),
            counts: f.counts(),
        };
        row.judge(&flown.scenario, &f.errors);
        row
    }

    /// Sets the errors, the conditions and the verdict from terminal errors `e` judged
    /// against scenario `sc`'s tolerances.
    fn judge(&mut self, sc: &shared_types::scenario::Scenario, e: &TerminalErrors) {
        self.errors = Some(e.to_array());
        let outcomes = judge(sc, e);
        for o in &outcomes {
            if let Some(k) = CONDITIONS.iter().position(|c| *c == o.condition.name()) {
                self.conditions[k] = if o.met { "met" } else { "missed" }.to_string();
            }
        }
        let primary_missed = outcomes
            .iter()
            .any(|o| !o.met && o.priority == Priority::Primary);
        let any_missed = outcomes.iter().any(|o| !o.met);
        self.verdict = match (primary_missed, any_missed) {
            (true, _) => Verdict::Missed,
            (false, true) => Verdict::PrimaryMet,
            (false, false) => Verdict::Met,
        };
    }

    /// Whether the flight missed a primary condition or failed (its folder is kept).
    pub fn missed_primary(&self) -> bool {
        matches!(self.verdict, Verdict::Missed | Verdict::Failed)
    }

    /// The header of `rows.csv` for a campaign dispersing `keys`.
    pub fn header(keys: &[&str]) -> Vec<String> {
        let mut h: Vec<String> = vec!["index".into(), "mode".into()];
        h.extend(keys.iter().map(|k| k.to_string()));
        h.extend(["exit".into(), "cutoff_s".into()]);
        h.extend(ERRORS.iter().map(|s| s.to_string()));
        h.push("verdict".into());
        h.extend(CONDITIONS.iter().map(|s| s.to_string()));
        h.extend(COUNTS.iter().map(|s| s.to_string()));
        h
    }

    /// The cells of this row, in [`Row::header`] order.
    pub fn cells(&self) -> Vec<String> {
        let opt = |x: Option<f64>| x.map_or(String::new(), |v| v.to_string());
        let mut c = vec![self.index.to_string(), self.mode.clone()];
        c.extend(self.draw.iter().cloned());
        c.extend([self.exit.to_string(), opt(self.cutoff_s)]);
        match self.errors {
            Some(e) => c.extend(e.iter().map(|v| v.to_string())),
            None => c.extend(std::iter::repeat_n(String::new(), ERRORS.len())),
        }
        c.push(self.verdict.name().to_string());
        c.extend(self.conditions.iter().cloned());
        c.extend(self.counts.iter().map(|n| n.to_string()));
        c
    }

    /// A row from its cells ([`Row::cells`]) with `n_keys` drawn values; `what` names the
    /// file and line for an error, which names the column and what it must hold.
    pub fn parse(cells: &[&str], n_keys: usize, what: &str) -> Result<Row, CampaignError> {
        let expected = 2 + n_keys + 2 + ERRORS.len() + 1 + CONDITIONS.len() + COUNTS.len();
        if cells.len() != expected {
            return Err(CampaignError::Input(format!(
                "{what}: {} cells, expected {expected} (as many as the header's columns)",
                cells.len()
            )));
        }
        let mut c = Cursor { cells, at: 0, what };
        let index = c.int("index", u64::MAX)?;
        let mode = c.next().to_string();
        let draw = (0..n_keys).map(|_| c.next().to_string()).collect();
        let exit = c.int("exit", u64::from(u8::MAX))? as u8;
        let cutoff_s = c.opt_num("cutoff_s")?;
        let mut err_cells = [None; 7];
        for (k, e) in err_cells.iter_mut().enumerate() {
            *e = c.opt_num(ERRORS[k])?;
        }
        let errors = if err_cells.iter().all(Option::is_none) {
            None
        } else {
            let mut e = [0.0; 7];
            for (k, v) in err_cells.iter().enumerate() {
                e[k] = v.ok_or_else(|| {
                    CampaignError::Input(format!(
                        "{what}: column {} ({}): empty, but the other terminal errors are given: a number",
                        2 + n_keys + 2 + k + 1,
                        ERRORS[k]
                    ))
                })?;
            }
            Some(e)
        };
        let verdict_cell = c.next();
        let verdict = Verdict::from_name(verdict_cell).ok_or_else(|| {
            let names: Vec<&str> = Verdict::ALL.iter().map(|v| v.name()).collect();
            c.bad(
                "verdict",
                verdict_cell,
                &format!("one of {}", names.join(", ")),
            )
        })?;
        let mut conditions: [String; 6] = Default::default();
        for (k, cond) in conditions.iter_mut().enumerate() {
            let v = c.next();
            if !["met", "missed", ""].contains(&v) {
                return Err(c.bad(CONDITIONS[k], v, "met, missed or empty"));
            }
            *cond = v.to_string();
        }
        let mut counts = [0; 6];
        for (k, n) in counts.iter_mut().enumerate() {
            *n = c.int(COUNTS[k], u64::MAX)?;
        }
        Ok(Row {
            index,
            mode,
            draw,
            exit,
            cutoff_s,
            errors,
            verdict,
            conditions,
            counts,
        })
    }
}

/// The cells of a row being parsed, and where the parse is.
struct Cursor<'a> {
    cells: &'a [&'a str],
    /// Cells taken so far (the 1-based column of the last one).
    at: usize,
    what: &'a str,
}

impl<'a> Cursor<'a> {
    /// The next cell (the caller checked that there are enough).
    fn next(&mut self) -> &'a str {
        self.at += 1;
        self.cells.get(self.at - 1).copied().unwrap_or_default()
    }

    /// The error of the last cell taken, `v`, in column `name`: what it must be.
    fn bad(&self, name: &str, v: &str, expected: &str) -> CampaignError {
        CampaignError::Input(format!(
            "{}: column {} ({name}): {v:?} is not {expected}",
            self.what, self.at
        ))
    }

    /// The next cell, an integer in [0, max].
    fn int(&mut self, name: &str, max: u64) -> Result<u64, CampaignError> {
        let v = self.next();
        v.parse::<u64>()
            .ok()
            .filter(|n| *n <= max)
            .ok_or_else(|| self.bad(name, v, &format!("an integer in [0, {max}]")))
    }

    /// The next cell, a number or empty.
    fn opt_num(&mut self, name: &str) -> Result<Option<f64>, CampaignError> {
        let v = self.next();
        if v.is_empty() {
            return Ok(None);
        }
        v.parse::<f64>()
            .map(Some)
            .map_err(|_| self.bad(name, v, "a number (or empty)"))
    }
}

/// The scenario the flight flew (`scenario.toml` of its folder).
fn summary_scenario(dir: &Path) -> Option<shared_types::scenario::Scenario> {
    shared_types::scenario::Scenario::load(&dir.join("scenario.toml")).ok()
}

/// `rows.csv`: the header and the rows, sorted by index and mode order as given.
pub fn write_csv(path: &Path, keys: &[&str], rows: &[Row]) -> Result<(), CampaignError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let io = |e: csv::Error| CampaignError::Output(format!("{}: {e}", path.display()));
    w.write_record(Row::header(keys)).map_err(io)?;
    for r in rows {
        w.write_record(r.cells()).map_err(io)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| CampaignError::Output(format!("{}: {e}", path.display())))?;
    super::write_file(path, &bytes)
}

/// Reads `rows.csv`: its drawn-value columns (the keys) and rows. A bad file is an error
/// naming it, the line (and the column where there is one) and what is wrong.
pub fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Row>), CampaignError> {
    let (keys, rows) = read_rows(path)?;
    Ok((keys, rows.collect::<Result<_, _>>()?))
}

/// Rows read from a `rows.csv` a few at a time ([`read_rows`]).
const CHUNK: usize = 8;

/// Opens `rows.csv`: its drawn-value columns (the keys) and its rows, in file order, read as
/// they are asked for. The file is open only while a few rows are read, then closed and
/// reopened at the next row, so a merge of many shards holds neither their rows nor their
/// files open at once.
pub fn read_rows(path: &Path) -> Result<(Vec<String>, Rows), CampaignError> {
    let mut r = csv::ReaderBuilder::new()
        .from_path(path)
        .map_err(|e| CampaignError::Input(format!("cannot read {}: {e}", path.display())))?;
    let header: Vec<String> = r
        .headers()
        .map_err(|e| csv_error(path, &e))?
        .iter()
        .map(str::to_string)
        .collect();
    let fixed = Row::header(&[]);
    let n_keys = header.len().saturating_sub(fixed.len());
    let keys = header.get(2..2 + n_keys).unwrap_or_default().to_vec();
    let key_refs: Vec<&str> = keys.iter().map(String::as_str).collect();
    let want = Row::header(&key_refs);
    if want != header {
        let col = want.iter().zip(&header).position(|(a, b)| a != b);
        let detail = match col {
            Some(k) => format!(
                "column {} is {:?}, expected {:?}",
                k + 1,
                header[k],
                want[k]
            ),
            None => format!(
                "{} columns, expected at least {} (index, mode, the drawn keys, {})",
                header.len(),
                fixed.len(),
                fixed[2..].join(", ")
            ),
        };
        return Err(CampaignError::Input(format!(
            "{} line 1: not the header of a campaign rows.csv: {detail}",
            path.display()
        )));
    }
    let rows = Rows {
        path: path.to_path_buf(),
        n_keys,
        offset: r.position().byte(),
        line: 1,
        buf: std::collections::VecDeque::with_capacity(CHUNK),
        end: false,
    };
    Ok((keys, rows))
}

/// A CSV error of `path` as one line naming the line and what is wrong.
fn csv_error(path: &Path, e: &csv::Error) -> CampaignError {
    let at =
        |p: Option<&csv::Position>| p.map_or_else(String::new, |p| format!(" line {}", p.line()));
    let m = match e.kind() {
        csv::ErrorKind::UnequalLengths {
            pos,
            expected_len,
            len,
        } => format!(
            "{}{}: {len} cells, expected {expected_len} (as many as the header's columns)",
            path.display(),
            at(pos.as_ref())
        ),
        csv::ErrorKind::Utf8 { pos, err } => format!(
            "{}{}: field {}: not UTF-8",
            path.display(),
            at(pos.as_ref()),
            err.field() + 1
        ),
        _ => format!("{}: {e}", path.display()),
    };
    CampaignError::Input(m)
}

/// The rows of one `rows.csv` ([`read_rows`]): an iterator of rows or of the error that
/// ends it (naming the file and line).
#[derive(Debug)]
pub struct Rows {
    /// The file.
    path: PathBuf,
    /// Drawn-value columns.
    n_keys: usize,
    /// Byte offset of the next unread record.
    offset: u64,
    /// Line of the last record read (the header is line 1).
    line: u64,
    /// Rows read and not yet taken.
    buf: std::collections::VecDeque<Row>,
    /// The file is read to its end (or failed).
    end: bool,
}

impl Rows {
    /// Reads up to [`CHUNK`] more rows from where the last read stopped.
    fn refill(&mut self) -> Result<(), CampaignError> {
        let input = |m: String| CampaignError::Input(format!("{}: {m}", self.path.display()));
        let mut file =
            std::fs::File::open(&self.path).map_err(|e| input(format!("cannot read: {e}")))?;
        file.seek(SeekFrom::Start(self.offset))
            .map_err(|e| input(format!("cannot read: {e}")))?;
        let mut r = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(file);
        let mut rec = csv::StringRecord::new();
        for _ in 0..CHUNK {
            let more = r.read_record(&mut rec).map_err(|e| input(e.to_string()))?;
            if !more {
                self.end = true;
                break;
            }
            self.line += 1;
            let cells: Vec<&str> = rec.iter().collect();
            let what = format!("{} line {}", self.path.display(), self.line);
            self.buf.push_back(Row::parse(&cells, self.n_keys, &what)?);
        }
        self.offset += r.position().byte();
        Ok(())
    }
}

impl Iterator for Rows {
    type Item = Result<Row, CampaignError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.buf.is_empty() && !self.end {
            if let Err(e) = self.refill() {
                self.end = true;
                return Some(Err(e));
            }
        }
        self.buf.pop_front().map(Ok)
    }
}

/// `rows.csv` written a row at a time, into a temporary file renamed on [`RowsWriter::finish`].
pub struct RowsWriter {
    /// The file's final path.
    path: PathBuf,
    /// The temporary file.
    tmp: PathBuf,
    /// The writer.
    w: csv::Writer<std::io::BufWriter<std::fs::File>>,
}

impl RowsWriter {
    /// Creates `path`'s temporary file and writes the header for `keys`.
    pub fn create(path: &Path, keys: &[&str]) -> Result<RowsWriter, CampaignError> {
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = PathBuf::from(tmp);
        let file = std::fs::File::create(&tmp)
            .map_err(|e| CampaignError::Output(format!("cannot write {}: {e}", path.display())))?;
        let mut w = RowsWriter {
            path: path.to_path_buf(),
            tmp,
            w: csv::Writer::from_writer(std::io::BufWriter::new(file)),
        };
        w.write_cells(Row::header(keys))?;
        Ok(w)
    }

    /// Writes one row.
    pub fn write(&mut self, row: &Row) -> Result<(), CampaignError> {
        self.write_cells(row.cells())
    }

    fn write_cells(&mut self, cells: Vec<String>) -> Result<(), CampaignError> {
        self.w
            .write_record(cells)
            .map_err(|e| CampaignError::Output(format!("{}: {e}", self.path.display())))
    }

    /// Flushes the file and renames it into place.
    pub fn finish(self) -> Result<(), CampaignError> {
        let out =
            |e: String| CampaignError::Output(format!("cannot write {}: {e}", self.path.display()));
        let buf = self.w.into_inner().map_err(|e| out(e.to_string()))?;
        drop(buf.into_inner().map_err(|e| out(e.to_string()))?);
        std::fs::rename(&self.tmp, &self.path).map_err(|e| out(e.to_string()))
    }
}

/// A row with a value in every cell (flight 12, mode qp, two draws), for the tests of what
/// reads and writes rows.
#[cfg(test)]
pub(crate) fn example() -> Row {
    Row {
        index: 12,
        mode: "qp".into(),
        draw: vec!["0.9512345678901234".into(), "loe".into()],
        exit: 0,
        cutoff_s: Some(171.25),
        errors: Some([1e-3, -2.5e-7, 0.0, 0.1, -0.3, 1.0 / 3.0, 12.5]),
        verdict: Verdict::PrimaryMet,
        conditions: ["met", "missed", "met", "met", "met", ""].map(String::from),
        counts: [170, 20, 1, 3, 170, 0],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_round_trip() {
        let r = example();
        let cells = r.cells();
        let refs: Vec<&str> = cells.iter().map(String::as_str).collect();
        assert_eq!(Row::parse(&refs, 2, "t").unwrap(), r);
        let failed = Row {
            cutoff_s: None,
            errors: None,
            verdict: Verdict::Failed,
            ..r
        };
        let cells = failed.cells();
        let refs: Vec<&str> = cells.iter().map(String::as_str).collect();
        assert_eq!(Row::parse(&refs, 2, "t").unwrap(), failed);
        assert!(Row::parse(&refs[1..], 2, "t").is_err());
    }

    #[test]
    fn rows_stream_back_as_written() {
        let dir = std::env::temp_dir().join(format!("cosim-rows-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let rows: Vec<Row> = (0..(3 * CHUNK as u64 + 2))
            .map(|i| Row {
                index: i,
                mode: "linear".into(),
                draw: vec![format!("{}", i as f64 / 3.0), "a,\"b\"".into()],
                exit: 0,
                cutoff_s: Some(45.0 + i as f64),
                errors: (i % 4 != 1).then_some([i as f64, -0.0, 1e-300, 0.5, -1.5, 2.0, 3.0]),
                verdict: Verdict::Met,
                conditions: ["met", "met", "", "missed", "met", "met"].map(String::from),
                counts: [i, 1, 2, 3, 4, 5],
            })
            .collect();
        let path = dir.join("rows.csv");
        let mut w = RowsWriter::create(&path, &["k1", "k2"]).unwrap();
        rows.iter().for_each(|r| w.write(r).unwrap());
        w.finish().unwrap();
        let streamed = std::fs::read(&path).unwrap();
        let (keys, back) = read_csv(&path).unwrap();
        assert_eq!((keys, back), (vec!["k1".into(), "k2".into()], rows.clone()));
        write_csv(&path, &["k1", "k2"], &rows).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), streamed);
        // A bad cell is reported with its file line.
        let text = String::from_utf8(streamed)
            .unwrap()
            .replacen(",linear,", ",linear,x,", 11);
        std::fs::write(&path, text).unwrap();
        let e = read_csv(&path).unwrap_err().to_string();
        assert!(e.contains("line 2:"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
