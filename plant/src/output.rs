//! The files the plant owns: the trajectory (one row per state it publishes), the per-tick
//! timing log and its end-of-flight summary. The plant writes them itself so that no peer's
//! death can lose them; rows are flushed every few ticks and at the end.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use shared_types::messages::{StateSample, TickReport};
use shared_types::state::StateDeg;

/// The headers of the plant's files, shared with their readers.
pub use shared_types::records::{TICKS_HEADER, TRAJECTORY_HEADER};

/// A CSV file written row by row.
pub struct CsvWriter {
    w: BufWriter<File>,
    rows: u64,
}

impl CsvWriter {
    /// Creates the file with its header.
    pub fn create(path: &Path, header: &str) -> std::io::Result<CsvWriter> {
        let mut w = BufWriter::new(File::create(path)?);
        writeln!(w, "{header}")?;
        Ok(CsvWriter { w, rows: 0 })
    }

    /// Appends one row; flushes every 16 rows.
    pub fn row(&mut self, line: std::fmt::Arguments<'_>) -> std::io::Result<()> {
        self.w.write_fmt(line)?;
        self.w.write_all(b"\n")?;
        self.rows += 1;
        if self.rows.is_multiple_of(16) {
            self.w.flush()?;
        }
        Ok(())
    }

    /// Flushes everything written so far.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}

/// The trajectory row of a state sample; `answers` is the tick its command answers (0 before
/// the first tick).
pub fn trajectory_row(out: &mut CsvWriter, s: &StateSample, answers: u64) -> std::io::Result<()> {
    let d = StateDeg::from_state(&s.state());
    out.row(format_args!(
        "{},{},{},{},{},{},{},{},{},{},{},{},{answers},{}",
        s.tick,
        s.t_s,
        d.h_m,
        d.lon_deg,
        d.lat_deg,
        d.v_mps,
        d.gamma_deg,
        d.chi_deg,
        d.m_kg,
        s.u_applied[0].to_degrees(),
        s.u_applied[1].to_degrees(),
        s.applied_cmd_seq,
        s.last
    ))
}

/// The `ticks.csv` row of a tick report.
pub fn ticks_row(out: &mut CsvWriter, r: &TickReport) -> std::io::Result<()> {
    out.row(format_args!(
        "{},{},{},{},{},{},{}",
        r.tick,
        r.wake_lateness_ns,
        r.overrun_ns,
        r.deadline,
        r.deadline_slack_ns,
        r.applied_cmd_seq,
        r.saturated
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::records::{TickRow, TrajectoryRow};

    /// Reads back every row of a file the plant wrote, through the launcher's reader.
    fn read_back<T: serde::de::DeserializeOwned>(path: &Path) -> Vec<T> {
        csv::Reader::from_path(path)
            .unwrap()
            .deserialize()
            .collect::<Result<Vec<T>, _>>()
            .unwrap()
    }

    #[test]
    fn written_rows_parse_back_into_their_records() {
        let dir = std::env::temp_dir().join(format!("plant-output-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();

        let path = dir.join("trajectory.csv");
        let mut s = StateSample {
            tick: 7,
            t_s: 0.07,
            applied_cmd_seq: 3,
            last: 1,
            ..StateSample::default()
        };
        s.x = [6_500_000.0, 0.01, 0.03, 5400.0, 0.16, -0.001, 17_000.0];
        s.u_applied = [0.02, -0.01];
        let mut w = CsvWriter::create(&path, TRAJECTORY_HEADER).unwrap();
        trajectory_row(&mut w, &s, 5).unwrap();
        w.flush().unwrap();
        let rows: Vec<TrajectoryRow> = read_back(&path);
        let d = StateDeg::from_state(&s.state());
        assert_eq!(rows.len(), 1);
        let r = rows[0];
        assert_eq!(
            (r.tick, r.cmd_seq, r.cmd_answers_tick, r.last),
            (7, 3, 5, 1)
        );
        assert_eq!(
            (r.t_s, r.h_m, r.m_kg, r.v_mps),
            (0.07, d.h_m, d.m_kg, d.v_mps)
        );
        assert_eq!(r.alpha_deg, 0.02f64.to_degrees());

        let path = dir.join("ticks.csv");
        let t = TickReport {
            tick: 9,
            wake_lateness_ns: -12,
            overrun_ns: 40,
            deadline: 2,
            deadline_slack_ns: -1500,
            applied_cmd_seq: 4,
            saturated: 1,
            ..TickReport::default()
        };
        let mut w = CsvWriter::create(&path, TICKS_HEADER).unwrap();
        ticks_row(&mut w, &t).unwrap();
        w.flush().unwrap();
        let rows: Vec<TickRow> = read_back(&path);
        assert_eq!(
            rows,
            vec![TickRow {
                tick: 9,
                wake_lateness_ns: -12,
                overrun_ns: 40,
                deadline: 2,
                deadline_slack_ns: -1500,
                cmd_seq: 4,
                saturated: 1,
            }]
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
