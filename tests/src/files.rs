//! Readers of a run folder's files for the tests: text, JSON with pointer lookups, and the
//! comma-separated files as rows of strings. Every reader panics with the file's name (a
//! test's failure message), never returns a default.

use std::path::Path;

/// The file as text.
pub fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The file as a JSON document.
pub fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&read(path))
        .unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()))
}

/// A number of a JSON document at a `/`-separated pointer; panics with the document when it
/// is missing or not a number.
pub fn num(v: &serde_json::Value, pointer: &str) -> f64 {
    v.pointer(pointer)
        .and_then(serde_json::Value::as_f64)
        .unwrap_or_else(|| panic!("{pointer} missing or not a number in {v:#}"))
}

/// An unsigned integer of a JSON document at a pointer.
pub fn uint(v: &serde_json::Value, pointer: &str) -> u64 {
    v.pointer(pointer)
        .and_then(serde_json::Value::as_u64)
        .unwrap_or_else(|| panic!("{pointer} missing or not an unsigned integer in {v:#}"))
}

/// A comma-separated file with a header line (the run folder's files have no quoting), every
/// row as long as the header.
#[derive(Debug, Clone, PartialEq)]
pub struct Csv {
    /// The column names.
    pub header: Vec<String>,
    /// The rows, cells as written.
    pub rows: Vec<Vec<String>>,
}

impl Csv {
    /// Reads `path`; panics when it is empty or a row's length is not the header's.
    pub fn load(path: &Path) -> Csv {
        let text = read(path);
        let mut lines = text.lines();
        let split = |l: &str| l.split(',').map(str::to_owned).collect::<Vec<_>>();
        let header = split(
            lines
                .next()
                .unwrap_or_else(|| panic!("{} is empty", path.display())),
        );
        let rows: Vec<Vec<String>> = lines.map(split).collect();
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(
                r.len(),
                header.len(),
                "{} row {i} has {} fields, the header {}",
                path.display(),
                r.len(),
                header.len()
            );
        }
        Csv { header, rows }
    }

    /// The index of column `name`.
    pub fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {:?}", self.header))
    }

    /// Column `name` parsed as integers.
    pub fn ints(&self, name: &str) -> Vec<i64> {
        self.parsed(name)
    }

    /// Column `name` parsed as numbers.
    pub fn floats(&self, name: &str) -> Vec<f64> {
        self.parsed(name)
    }

    fn parsed<T: std::str::FromStr>(&self, name: &str) -> Vec<T>
    where
        T::Err: std::fmt::Display,
    {
        let c = self.col(name);
        self.rows
            .iter()
            .map(|r| {
                r[c].parse()
                    .unwrap_or_else(|e| panic!("{name} = {:?}: {e}", r[c]))
            })
            .collect()
    }

    /// The rows without the given columns (e.g. wall-clock timings).
    pub fn without(&self, drop: &[&str]) -> Vec<Vec<String>> {
        self.rows.iter().map(|r| self.cut(r, drop)).collect()
    }

    /// The header without the given columns.
    pub fn header_without(&self, drop: &[&str]) -> Vec<String> {
        self.cut(&self.header, drop)
    }

    fn cut(&self, row: &[String], drop: &[&str]) -> Vec<String> {
        let idx: Vec<usize> = drop.iter().map(|c| self.col(c)).collect();
        row.iter()
            .enumerate()
            .filter(|(i, _)| !idx.contains(i))
            .map(|(_, v)| v.clone())
            .collect()
    }
}

/// Columns of `commands.csv` that hold wall-clock compute times (not deterministic).
pub const TIMING_COLUMNS: [&str; 3] = ["predict_ns", "linearize_ns", "solve_ns"];

/// `commands.csv` of a run folder without its [`TIMING_COLUMNS`]: header and rows, the part
/// that two runs of one flight must share to the letter.
pub fn deterministic_commands(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let csv = Csv::load(path);
    (
        csv.header_without(&TIMING_COLUMNS),
        csv.without(&TIMING_COLUMNS),
    )
}

/// Asserts that the flight in run folder `out` is the one in `clean`: `trajectory.csv` the
/// same to the byte and `commands.csv` the same but for its compute times. `why` names what
/// `out` went through (`without the kill`).
pub fn assert_same_flight(clean: &Path, out: &Path, why: &str) {
    let a = read(&clean.join("trajectory.csv"));
    let b = read(&out.join("trajectory.csv"));
    assert!(a == b, "trajectory.csv differs from the flight {why}");
    assert!(
        deterministic_commands(&clean.join("commands.csv"))
            == deterministic_commands(&out.join("commands.csv")),
        "commands.csv (but its compute times) differs from the flight {why}"
    );
}
