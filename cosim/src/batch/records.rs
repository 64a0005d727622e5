//! What a flight wrote: its run folder's records read back (`summary.json`, `plant.json`,
//! `commands.csv`, `ticks.csv`, `reference.json`, `best.json`) for the batch commands' tables.

use std::path::{Path, PathBuf};

use monitor::hist::LatencyStats;
use monitor::summary::Summary;
use serde::Serialize;
use serde::de::DeserializeOwned;
use shared_types::records::{
    BestRecord, CommandRow, ConvergenceRow, PlantRecord, RecordError, ReferenceRecord, TickRow,
};
use shared_types::scenario::Scenario;
use shared_types::state::TerminalErrors;

use super::pursuit::PursuitCycle;
use super::runner::{FlightFailure, FlightRun};

/// Why there is no flight data to read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The flight was not flown (the batch was stopped first).
    #[error("not flown")]
    NotFlown,
    /// The flight did not succeed.
    #[error(transparent)]
    Failed(#[from] FlightFailure),
    /// `scenario.toml` is not a scenario.
    #[error(transparent)]
    Scenario(#[from] shared_types::scenario::ConfigError),
    /// A JSON record is there but is not its record.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// A CSV file cannot be read.
    #[error(transparent)]
    Csv(#[from] CsvError),
}

/// Why a run's CSV file cannot be read; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    /// It cannot be opened.
    #[error("cannot read {}: {source}", path.display())]
    Open {
        /// The file.
        path: PathBuf,
        /// Why.
        source: csv::Error,
    },
    /// A header or a row is not its record (the `csv` error names the line and the field).
    #[error("{}: {source}", path.display())]
    Row {
        /// The file.
        path: PathBuf,
        /// Why.
        source: csv::Error,
    },
    /// It has no header.
    #[error("{} is empty", .0.display())]
    Empty(PathBuf),
}

/// A file of a batch's output could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {}: {source}", path.display())]
pub struct WriteError {
    /// The file.
    pub path: PathBuf,
    /// Why.
    pub source: std::io::Error,
}

/// The counters of a flight (`summary.json` `counts`; deadline misses from `plant.json`, the
/// plant being the authority).
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Counts {
    /// Guidance cycles.
    pub guidance_cycles: u64,
    /// Corrections accepted.
    pub corrections: u64,
    /// Cycles that fell back to the previous profile.
    pub fallbacks: u64,
    /// Cycles the gate skipped (miss inside tolerance).
    pub gate_skips: u64,
    /// Deadline misses.
    pub deadline_misses: u64,
}

/// What `commands.csv` says about the commanded node angles.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct CommandStats {
    /// Rows (guidance cycles).
    pub cycles: u64,
    /// Largest commanded node angle |alpha| or |beta| of the flight, deg.
    pub max_node_deg: f64,
    /// Cycles whose largest node angle exceeds the alpha bound (a lower bound of the cycles
    /// with a node beyond the bounds: `max_node_deg` mixes both axes).
    pub cycles_over_alpha_bound: u64,
    /// Node values beyond the bounds, summed over the cycles, when `commands.csv` has a
    /// `nodes_beyond_bounds` column (`None` otherwise).
    pub nodes_beyond_bounds: Option<u64>,
    /// Cycles that commanded at least one node value on a bound, when `commands.csv` has a
    /// `nodes_at_bounds` column (`None` otherwise).
    pub cycles_at_bounds: Option<u64>,
    /// Cycles whose secondary step pinned a command value at a bound (linear mode), when
    /// `commands.csv` has a `secondary_pins` column (`None` otherwise).
    pub cycles_pinned: Option<u64>,
}

/// What `ticks.csv` says about deadlines and saturation.
#[derive(Debug, Clone, Default, Serialize)]
pub struct TickStats {
    /// Ticks.
    pub ticks: u64,
    /// Ticks on which the actuator was saturated.
    pub saturated_ticks: u64,
    /// Due deadlines (met or missed).
    pub due: u64,
    /// Missed deadlines.
    pub missed: u64,
    /// Slack of the due ticks, ns: smallest, 1st percentile, median, 99th percentile.
    pub slack_min_ns: Option<i64>,
    /// 1st percentile of the slack, ns.
    pub slack_p1_ns: Option<i64>,
    /// Median slack, ns.
    pub slack_p50_ns: Option<i64>,
    /// 99th percentile of the slack, ns.
    pub slack_p99_ns: Option<i64>,
}

/// Everything read back from one run folder.
#[derive(Debug, Clone)]
pub struct FlightData {
    /// The resolved scenario the processes flew (`scenario.toml`).
    pub scenario: Scenario,
    /// `summary.json`.
    pub summary: Summary,
    /// Whether the monitor saw the last sample.
    pub complete: bool,
    /// Signed terminal errors.
    pub errors: Option<TerminalErrors>,
    /// Cut-off time, s.
    pub cutoff_s: Option<f64>,
    /// Mass at cut-off, kg.
    pub final_mass_kg: Option<f64>,
    /// Initial mass minus cut-off mass, kg.
    pub propellant_kg: Option<f64>,
    /// Counters.
    pub counts: Counts,
    /// Commanded node angles.
    pub commands: CommandStats,
    /// Each guidance cycle as the secondary pursuit's analysis reads it (`commands.csv`;
    /// empty for a brought guidance, which writes none).
    pub pursuit: Vec<PursuitCycle>,
    /// Deadlines and saturation (read only when asked).
    pub ticks: Option<TickStats>,
    /// `reference.json`'s `convergence` rows (`None`: no `reference.json`).
    pub convergence: Option<Vec<ConvergenceRow>>,
    /// `best.json`, the best-achievable solve (`None`: not solved, e.g. every condition met).
    pub best: Option<BestRecord>,
}

impl FlightData {
    /// Reads a run folder; `with_ticks` also reads `ticks.csv`. A file that is there but is
    /// not its record is an error naming the file and the field; `plant.json` and
    /// `reference.json` may be missing (a flight that stopped before they were written).
    pub fn read(dir: &Path, with_ticks: bool) -> Result<FlightData, ReadError> {
        let scenario = Scenario::load(&dir.join("scenario.toml"))?;
        let summary = Summary::read(&dir.join("summary.json"))?;
        let plant = optional(PlantRecord::read(&dir.join("plant.json")))?;
        let terminal = &summary.terminal;
        let final_mass_kg = terminal.state.map(|s| s.m_kg);
        let c = &summary.counts;
        let counts = Counts {
            guidance_cycles: c.guidance_cycles,
            corrections: c.corrections,
            fallbacks: c.fallbacks,
            gate_skips: c.gate_skips,
            deadline_misses: plant.map_or(c.deadline_misses, |p| p.deadline_misses),
        };
        let commands_csv = dir.join("commands.csv");
        // A brought guidance writes no commands.csv (the built-in guidance's record): its
        // flight has no command statistics rather than no data.
        let (commands, pursuit) = if summary.guidance_program.is_some() && !commands_csv.exists() {
            (CommandStats::default(), Vec::new())
        } else {
            command_records(&commands_csv, &scenario)?
        };
        let ticks = if with_ticks {
            Some(tick_stats(&dir.join("ticks.csv"))?)
        } else {
            None
        };
        let convergence =
            optional(ReferenceRecord::read(&dir.join("reference.json")))?.map(|r| r.convergence);
        let best = optional(BestRecord::read(&dir.join("best.json")))?;
        Ok(FlightData {
            complete: summary.complete,
            errors: terminal.errors,
            cutoff_s: terminal.cutoff_s,
            final_mass_kg,
            propellant_kg: final_mass_kg.map(|m| scenario.initial.m_kg - m),
            counts,
            commands,
            pursuit,
            ticks,
            convergence,
            best,
            scenario,
            summary,
        })
    }

    /// A statistic of histogram `hist` of `summary.json`, ns (`latency_ns("compute", |l|
    /// l.p99)`); `None` when the histogram is not there.
    pub fn latency_ns(&self, hist: &str, pick: fn(&LatencyStats) -> u64) -> Option<f64> {
        self.summary.latency_ns.get(hist).map(|l| pick(l) as f64)
    }
}

/// A record that may be missing: `None` when the file does not exist, an error naming the
/// file and the field when it is there but is not the record.
fn optional<T>(r: Result<T, RecordError>) -> Result<Option<T>, RecordError> {
    match r {
        Ok(v) => Ok(Some(v)),
        Err(e) if e.is_not_found() => Ok(None),
        Err(e) => Err(e),
    }
}

/// The header and the rows of a run's CSV file, read with the `csv` crate into its record
/// (columns found by name, quoted fields allowed); a missing column or a bad cell is an error
/// naming the file, the line and the field.
pub fn read_rows<T: DeserializeOwned>(path: &Path) -> Result<(Vec<String>, Vec<T>), CsvError> {
    let row = |source| CsvError::Row {
        path: path.to_path_buf(),
        source,
    };
    let mut r = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|source| CsvError::Open {
            path: path.to_path_buf(),
            source,
        })?;
    let header: Vec<String> = r
        .headers()
        .map_err(row)?
        .iter()
        .map(str::to_string)
        .collect();
    if header.iter().all(String::is_empty) {
        return Err(CsvError::Empty(path.to_path_buf()));
    }
    let rows = r
        .deserialize()
        .collect::<Result<Vec<T>, _>>()
        .map_err(row)?;
    Ok((header, rows))
}

/// `commands.csv` read once: its statistics and its cycles for the pursuit analysis.
fn command_records(
    path: &Path,
    s: &Scenario,
) -> Result<(CommandStats, Vec<PursuitCycle>), CsvError> {
    let (header, rows) = read_rows::<CommandRow>(path)?;
    // A column the file has counts from 0; one it has not (an older guidance) is `None`.
    let has = |name: &str| header.iter().any(|h| h == name).then_some(0);
    let alpha_bound = s.actuator.alpha_max_deg.max(-s.actuator.alpha_min_deg);
    let mut st = CommandStats {
        nodes_beyond_bounds: has("nodes_beyond_bounds"),
        cycles_at_bounds: has("nodes_at_bounds"),
        cycles_pinned: has("secondary_pins"),
        ..CommandStats::default()
    };
    for r in &rows {
        let v = r.max_node_deg;
        st.cycles += 1;
        st.max_node_deg = st.max_node_deg.max(v);
        st.cycles_over_alpha_bound += u64::from(v > alpha_bound);
        if let (Some(n), Some(total)) = (r.nodes_beyond_bounds, st.nodes_beyond_bounds.as_mut()) {
            *total += n;
        }
        if let (Some(n), Some(total)) = (r.nodes_at_bounds, st.cycles_at_bounds.as_mut()) {
            *total += u64::from(n > 0);
        }
        if let (Some(n), Some(total)) = (r.secondary_pins, st.cycles_pinned.as_mut()) {
            *total += u64::from(n > 0);
        }
    }
    let cycles = rows.iter().map(|r| PursuitCycle::from_row(r, s)).collect();
    Ok((st, cycles))
}

/// Reads `ticks.csv`.
pub fn tick_stats(path: &Path) -> Result<TickStats, CsvError> {
    let (_, rows) = read_rows::<TickRow>(path)?;
    let mut st = TickStats::default();
    let mut slacks: Vec<i64> = Vec::new();
    for r in &rows {
        st.ticks += 1;
        st.saturated_ticks += u64::from(r.saturated != 0);
        if matches!(r.deadline, 1 | 2) {
            st.due += 1;
            st.missed += u64::from(r.deadline == 2);
            slacks.push(r.deadline_slack_ns);
        }
    }
    slacks.sort_unstable();
    let q = |p: f64| -> Option<i64> {
        let last = slacks.len().checked_sub(1)?;
        let i = ((p * slacks.len() as f64).ceil() as usize).saturating_sub(1);
        Some(slacks[i.min(last)])
    };
    st.slack_min_ns = slacks.first().copied();
    st.slack_p1_ns = q(0.01);
    st.slack_p50_ns = q(0.50);
    st.slack_p99_ns = q(0.99);
    Ok(st)
}

/// What one flight's folder holds, or why there is nothing to read: not flown (`None`), the
/// flight failed, or its records cannot be read. `with_ticks` also reads `ticks.csv`.
pub fn read_run(run: Option<&FlightRun>, with_ticks: bool) -> Result<FlightData, ReadError> {
    match run {
        None => Err(ReadError::NotFlown),
        Some(r) => match r.failure() {
            Some(f) => Err(f.into()),
            None => FlightData::read(&r.dir, with_ticks),
        },
    }
}

/// Writes `contents` to `dir/name`; the error names the file.
pub fn write_file(dir: &Path, name: &str, contents: &str) -> Result<(), WriteError> {
    let path = dir.join(name);
    std::fs::write(&path, contents).map_err(|source| WriteError { path, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_csv_rows_read_with_the_writers_header() {
        let dir = std::env::temp_dir().join(format!("cosim-cmd-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("commands.csv");
        // The row as the guidance writes it (`{}` of each field, COMMANDS_HEADER's order).
        let row = "3,20,0.2,1,0,2,45.9,1.01,-12.5,0.001,-0.002,3.5,0.1,-0.01,0.5,0.0001,0.2,\
                   81000,420000,150000,7,31.5,2,1,4,0,held,12.5,follows,";
        std::fs::write(
            &p,
            format!("{}\n{row}\n{row}\n", shared_types::records::COMMANDS_HEADER),
        )
        .unwrap();
        let (header, rows) = read_rows::<CommandRow>(&p).unwrap();
        assert_eq!(header.len(), 30);
        assert_eq!(rows.len(), 2);
        assert_eq!(
            (rows[0].seq, rows[0].answers_tick, rows[0].status),
            (3, 20, 1)
        );
        assert_eq!(rows[0].max_node_deg, 31.5);
        assert_eq!(rows[0].nodes_beyond_bounds, Some(2));
        // The axis models: a held alpha, a beta that follows (no angle).
        assert_eq!(rows[0].alpha_model.as_deref(), Some("held"));
        assert_eq!(rows[0].alpha_model_deg, Some(12.5));
        assert_eq!(rows[0].beta_model.as_deref(), Some("follows"));
        assert_eq!(rows[0].beta_model_deg, None);
        let (st, _) = command_records(&p, &Scenario::default()).unwrap();
        assert_eq!(
            (st.cycles, st.nodes_beyond_bounds, st.cycles_at_bounds),
            (2, Some(4), Some(2))
        );
        assert_eq!(st.cycles_pinned, Some(0));

        // An older file without the last four columns: `None`, not 0.
        let old: Vec<&str> = shared_types::records::COMMANDS_HEADER
            .split(',')
            .take(22)
            .collect();
        let old_row: Vec<&str> = row.split(',').take(22).collect();
        std::fs::write(&p, format!("{}\n{}\n", old.join(","), old_row.join(","))).unwrap();
        let (st, _) = command_records(&p, &Scenario::default()).unwrap();
        assert_eq!(
            (st.cycles, st.nodes_beyond_bounds, st.cycles_pinned),
            (1, None, None)
        );

        // A bad cell is an error naming the file and the line, not a silent 0.
        std::fs::write(
            &p,
            format!(
                "{}\n{}\n",
                shared_types::records::COMMANDS_HEADER,
                row.replace("31.5", "x")
            ),
        )
        .unwrap();
        let e = command_records(&p, &Scenario::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("commands.csv") && e.contains("line: 2"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
