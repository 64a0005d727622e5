//! The files the plant owns: the trajectory (one row per state it publishes), the per-tick
//! timing log and its end-of-flight summary. The plant writes them itself so that no peer's
//! death can lose them; rows are flushed every few ticks and at the end.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use shared_types::messages::{StateSample, TickReport};
use shared_types::state::StateDeg;

/// Header of `trajectory.csv` (deterministic columns only: two lockstep runs give identical
/// files).
pub const TRAJECTORY_HEADER: &str = "tick,t_s,h_m,lon_deg,lat_deg,v_mps,gamma_deg,chi_deg,m_kg,alpha_deg,beta_deg,cmd_seq,cmd_answers_tick,last";

/// Header of `ticks.csv` (wall-clock timing of each tick; not deterministic).
pub const TICKS_HEADER: &str =
    "tick,wake_lateness_ns,overrun_ns,deadline,deadline_slack_ns,cmd_seq,saturated";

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

/// Writes `contents` to `path` atomically (temp file in the same folder, then rename).
pub fn write_atomic(path: &Path, contents: &str) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, contents)?;
    std::fs::rename(&tmp, path)
}
