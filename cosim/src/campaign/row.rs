//! One row of `rows.csv`: a flight in one mode, with its draw, terminal errors, verdict per
//! condition, counts and cut-off. Numbers are written with `{}` (the shortest text that
//! reads back to the same double), so a row read back and written again is the same bytes.

use std::path::Path;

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
    /// file and line for an error.
    pub fn parse(cells: &[&str], n_keys: usize, what: &str) -> Result<Row, CampaignError> {
        let expected = 2 + n_keys + 2 + ERRORS.len() + 1 + CONDITIONS.len() + COUNTS.len();
        if cells.len() != expected {
            return Err(CampaignError::Input(format!(
                "{what}: {} cells, expected {expected}",
                cells.len()
            )));
        }
        let bad = |col: &str, v: &str| CampaignError::Input(format!("{what}: {col} = {v:?}"));
        let num = |v: &str, col: &str| v.parse::<f64>().map_err(|_| bad(col, v));
        let int = |v: &str, col: &str| v.parse::<u64>().map_err(|_| bad(col, v));
        let mut i = 0;
        let mut next = || {
            i += 1;
            cells[i - 1]
        };
        let index = int(next(), "index")?;
        let mode = next().to_string();
        let draw = (0..n_keys).map(|_| next().to_string()).collect();
        let exit_cell = next();
        let exit = exit_cell
            .parse::<u8>()
            .map_err(|_| bad("exit", exit_cell))?;
        let cut = next();
        let cutoff_s = if cut.is_empty() {
            None
        } else {
            Some(num(cut, "cutoff_s")?)
        };
        let err_cells: Vec<&str> = (0..ERRORS.len()).map(|_| next()).collect();
        let errors = if err_cells.iter().all(|c| c.is_empty()) {
            None
        } else {
            let mut e = [0.0; 7];
            for (k, c) in err_cells.iter().enumerate() {
                e[k] = num(c, ERRORS[k])?;
            }
            Some(e)
        };
        let verdict_cell = next();
        let verdict =
            Verdict::from_name(verdict_cell).ok_or_else(|| bad("verdict", verdict_cell))?;
        let conditions = std::array::from_fn(|_| next().to_string());
        let mut counts = [0; 6];
        for (k, n) in counts.iter_mut().enumerate() {
            *n = int(next(), COUNTS[k])?;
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

/// Reads `rows.csv`: its drawn-value columns (the keys) and rows.
pub fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Row>), CampaignError> {
    let mut r = csv::ReaderBuilder::new()
        .from_path(path)
        .map_err(|e| CampaignError::Input(format!("cannot read {}: {e}", path.display())))?;
    let header: Vec<String> = r
        .headers()
        .map_err(|e| CampaignError::Input(format!("{}: {e}", path.display())))?
        .iter()
        .map(str::to_string)
        .collect();
    let fixed = Row::header(&[]).len();
    let n_keys = header.len().checked_sub(fixed).ok_or_else(|| {
        CampaignError::Input(format!("{}: not a campaign rows.csv", path.display()))
    })?;
    let keys = header[2..2 + n_keys].to_vec();
    let key_refs: Vec<&str> = keys.iter().map(String::as_str).collect();
    if Row::header(&key_refs) != header {
        return Err(CampaignError::Input(format!(
            "{}: not a campaign rows.csv header",
            path.display()
        )));
    }
    let mut rows = Vec::new();
    for (line, rec) in r.records().enumerate() {
        let rec = rec.map_err(|e| CampaignError::Input(format!("{}: {e}", path.display())))?;
        let cells: Vec<&str> = rec.iter().collect();
        let what = format!("{} line {}", path.display(), line + 2);
        rows.push(Row::parse(&cells, n_keys, &what)?);
    }
    Ok((keys, rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_round_trip() {
        let r = Row {
            index: 12,
            mode: "qp".into(),
            draw: vec!["0.9512345678901234".into(), "loe".into()],
            exit: 0,
            cutoff_s: Some(171.25),
            errors: Some([1e-3, -2.5e-7, 0.0, 0.1, -0.3, 1.0 / 3.0, 12.5]),
            verdict: Verdict::PrimaryMet,
            conditions: ["met", "missed", "met", "met", "met", ""].map(String::from),
            counts: [170, 20, 1, 3, 170, 0],
        };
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
}
