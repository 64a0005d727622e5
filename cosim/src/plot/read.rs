//! Readers of the run files the plots draw: `trajectory.csv`, `ticks.csv`, `reference.json`
//! and `hist/<name>.hgrm`.

use std::path::Path;

use shared_types::records::{TICKS_HEADER, TRAJECTORY_HEADER, TickRow, TrajectoryRow};

use super::{PlotError, Result};

/// The rows of `trajectory.csv`, in file order, every real cell finite.
pub type Trajectory = Vec<TrajectoryRow>;

pub use shared_types::records::{
    ConvergenceRow, Iterate, ReferenceNode, ReferenceRecord, ReferenceSample, ReferenceTarget,
};

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The rows of a run's CSV file read with the `csv` crate into their record `T`, whose
/// columns are those of `header` (the writer's header constant): columns are found by name,
/// so their order does not matter and extra columns are ignored; every column of the record
/// must be there, and every cell must parse.
fn read_rows<T: serde::de::DeserializeOwned>(path: &Path, header: &'static str) -> Result<Vec<T>> {
    let io = |source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut r = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(std::fs::File::open(path).map_err(io)?);
    let bad = |e: csv::Error| PlotError::Parse {
        path: path.to_path_buf(),
        line: e
            .position()
            .map_or(1, |p| usize::try_from(p.line()).unwrap_or(usize::MAX)),
        what: e.to_string(),
    };
    let columns = r.headers().map_err(bad)?.clone();
    if columns.iter().all(str::is_empty) {
        return Err(PlotError::NoHeader {
            path: path.to_path_buf(),
        });
    }
    if let Some(column) = header.split(',').find(|c| !columns.iter().any(|h| h == *c)) {
        return Err(PlotError::MissingColumn {
            path: path.to_path_buf(),
            column,
        });
    }
    r.deserialize().map(|row| row.map_err(bad)).collect()
}

/// A plotted value must be finite (`NaN` and `inf` parse as numbers).
fn finite(path: &Path, line: usize, name: &str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(PlotError::Parse {
            path: path.to_path_buf(),
            line,
            what: format!("`{name}` is {v}, not a finite number"),
        })
    }
}

/// Reads `trajectory.csv` ([`TrajectoryRow`]); columns are found by header name, so their
/// order does not matter and extra columns are ignored. Every real cell (the plotted
/// quantities) must be finite.
pub fn read_trajectory(path: &Path) -> Result<Trajectory> {
    let rows: Vec<TrajectoryRow> = read_rows(path, TRAJECTORY_HEADER)?;
    for (i, r) in rows.iter().enumerate() {
        for (name, v) in real_cells(r) {
            // Line 1 is the header.
            finite(path, i + 2, name, v)?;
        }
    }
    Ok(rows)
}

/// The real cells of a trajectory row with their columns' names, in file order.
fn real_cells(r: &TrajectoryRow) -> impl Iterator<Item = (&'static str, f64)> {
    let after = [
        ("m_kg", r.m_kg),
        ("alpha_deg", r.alpha_deg),
        ("beta_deg", r.beta_deg),
    ];
    [("t_s", r.t_s)]
        .into_iter()
        .chain(r.terminal_fields())
        .chain(after)
}

/// Reads the deadline slack of every due tick (`deadline != 0`, met or missed) from
/// `ticks.csv` ([`TickRow`]), in microseconds (negative: the due command arrived late).
pub fn read_slack(path: &Path) -> Result<Vec<f64>> {
    let rows: Vec<TickRow> = read_rows(path, TICKS_HEADER)?;
    Ok(rows
        .iter()
        .filter(|r| r.deadline != 0)
        .map(|r| r.deadline_slack_ns as f64 / 1000.0)
        .collect())
}

/// Reads `reference.json` with its record's own reader (the one its writer's type gives).
pub fn read_reference(path: &Path) -> Result<ReferenceRecord> {
    Ok(ReferenceRecord::read(path)?)
}

/// Reads an `.hgrm` percentile distribution: `(value_us, percentile)` per row, percentile a
/// fraction in [0, 1], in file order (the last row is percentile 1, the maximum). Comment
/// (`#`) lines, blank lines and the column header are skipped; an empty histogram gives an
/// empty vector.
pub fn read_hgrm(path: &Path) -> Result<Vec<(f64, f64)>> {
    let text = read_text(path)?;
    let mut out = Vec::new();
    let mut header_seen = false;
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if !header_seen && line.starts_with("Value") {
            header_seen = true;
            continue;
        }
        let bad = |what: String| PlotError::Parse {
            path: path.to_path_buf(),
            line: i + 1,
            what,
        };
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.len() < 3 {
            return Err(bad(format!(
                "expected `value percentile count [1/(1-p)]`, got {line:?}"
            )));
        }
        let num = |s: &str, name: &str| match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(bad(format!("{name} {s:?} is not a finite number"))),
        };
        let value = num(fields[0], "value")?;
        let p = num(fields[1], "percentile")?;
        if !(0.0..=1.0).contains(&p) {
            return Err(bad(format!("percentile {p} is outside [0, 1]")));
        }
        if value < 0.0 {
            return Err(bad(format!("negative value {value}")));
        }
        out.push((value, p));
    }
    if !header_seen {
        return Err(PlotError::NoHeader {
            path: path.to_path_buf(),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::test_util::{temp_dir, temp_file};
    use shared_types::records::RecordError;

    /// The error `read` gives for `p` holding `text`.
    fn error_of<T: std::fmt::Debug>(
        read: fn(&Path) -> Result<T>,
        p: &Path,
        text: &str,
    ) -> PlotError {
        std::fs::write(p, text).unwrap();
        read(p).unwrap_err()
    }

    /// Checks that `e` is a parse error of `path` at `line` whose message names `file`.
    fn assert_parse_error(e: &PlotError, path: &Path, line: usize, file: &str) {
        assert!(
            matches!(e, PlotError::Parse { path: at, line: l, .. } if at == path && *l == line),
            "{e:?}"
        );
        assert!(e.to_string().contains(file), "{e}");
    }

    #[test]
    fn trajectory_columns_are_found_by_name() {
        let p = temp_file("read-traj", "trajectory.csv");
        // Reordered columns, an extra one and a quoted cell.
        std::fs::write(
            &p,
            "extra,beta_deg,alpha_deg,m_kg,chi_deg,gamma_deg,v_mps,lat_deg,lon_deg,h_m,t_s,tick,cmd_seq,cmd_answers_tick,last\n\
             \"x, quoted\",2,1,17000,-0.03,9.4,5418,2.04,0,118640,0,0,0,0,0\n\
             y,2.5,1.5,16990,-0.04,9.3,5420,2.05,0.01,118700,0.01,1,1,0,1\n",
        )
        .unwrap();
        let t = read_trajectory(&p).unwrap();
        assert_eq!(t.len(), 2);
        let column = |f: fn(&TrajectoryRow) -> f64| t.iter().map(f).collect::<Vec<_>>();
        assert_eq!(column(|r| r.t_s), vec![0.0, 0.01]);
        assert_eq!(column(|r| r.h_m), vec![118_640.0, 118_700.0]);
        assert_eq!(column(|r| r.alpha_deg), vec![1.0, 1.5]);
        assert_eq!(column(|r| r.beta_deg), vec![2.0, 2.5]);
        assert_eq!(column(|r| r.v_mps), vec![5418.0, 5420.0]);
    }

    #[test]
    fn malformed_trajectory_is_a_typed_error_naming_the_file() {
        let d = temp_dir("read-traj-bad");
        let p = d.join("trajectory.csv");
        std::fs::write(&p, "tick,t_s,h_m\n0,0,1\n").unwrap();
        let e = read_trajectory(&p).unwrap_err();
        assert!(
            matches!(&e, PlotError::MissingColumn { path, column: "lon_deg" } if path == &p),
            "{e:?}"
        );
        assert!(e.to_string().contains("trajectory.csv"), "{e}");

        let e = error_of(
            read_trajectory,
            &p,
            &format!(
                "{TRAJECTORY_HEADER}\n0,0,1,2,3,4,5,6,7,8,9,0,0,0\n1,0.01,abc,2,3,4,5,6,7,8,9,0,0,0\n"
            ),
        );
        assert_parse_error(&e, &p, 3, "trajectory.csv");

        let e = error_of(
            read_trajectory,
            &p,
            &format!("{TRAJECTORY_HEADER}\n0,0,NaN,2,3,4,5,6,7,8,9,0,0,0\n"),
        );
        assert!(matches!(&e, PlotError::Parse { line: 2, .. }), "{e:?}");
        assert!(e.to_string().contains("h_m"), "{e}");

        std::fs::write(&p, "").unwrap();
        assert!(matches!(
            read_trajectory(&p),
            Err(PlotError::NoHeader { .. })
        ));
        let missing = d.join("nope.csv");
        let e = read_trajectory(&missing).unwrap_err();
        assert!(matches!(&e, PlotError::Io { path, .. } if path == &missing));
        assert!(e.to_string().contains("nope.csv"));
    }

    #[test]
    fn slack_of_due_ticks_in_microseconds() {
        let p = temp_file("read-slack", "ticks.csv");
        std::fs::write(
            &p,
            format!("{TICKS_HEADER}\n0,0,0,1,5000,1,0\n1,0,0,0,0,1,0\n2,0,0,2,-1500,1,0\n"),
        )
        .unwrap();
        assert_eq!(read_slack(&p).unwrap(), vec![5.0, -1.5]);

        let e = error_of(
            read_slack,
            &p,
            &format!("{TICKS_HEADER}\n0,0,0,1,1000,1,0\n1,0,0,1,,1,0\n"),
        );
        assert_parse_error(&e, &p, 3, "ticks.csv");
        std::fs::write(&p, "tick,wake_lateness_ns,overrun_ns,deadline\n0,0,0,1\n").unwrap();
        assert!(matches!(
            read_slack(&p),
            Err(PlotError::MissingColumn {
                column: "deadline_slack_ns",
                ..
            })
        ));
    }

    #[test]
    fn hgrm_rows_and_errors() {
        let p = temp_file("read-hgrm", "compute.hgrm");
        std::fs::write(
            &p,
            "       Value     Percentile TotalCount 1/(1-Percentile)\n\n\
             \x20     12.031 0.000000000000          1           1.00\n\
             \x20     14.975 0.500000000000        102           2.00\n\
             \x20    123.903 1.000000000000       1021\n\
             #[Mean    =       20.113, StdDeviation   =        9.840]\n\
             #[Max     =      123.903, Total count    =         1021]\n",
        )
        .unwrap();
        assert_eq!(
            read_hgrm(&p).unwrap(),
            vec![(12.031, 0.0), (14.975, 0.5), (123.903, 1.0)]
        );

        // An empty histogram: header and footer only.
        std::fs::write(
            &p,
            "       Value     Percentile TotalCount 1/(1-Percentile)\n\n#[Mean    =        0.000]\n",
        )
        .unwrap();
        assert_eq!(read_hgrm(&p).unwrap(), vec![]);

        std::fs::write(&p, "Value Percentile TotalCount\n1.0 1.5 3\n").unwrap();
        let e = read_hgrm(&p).unwrap_err();
        assert_parse_error(&e, &p, 2, "compute.hgrm");
        std::fs::write(&p, "Value Percentile TotalCount\n1.0 x\n").unwrap();
        assert!(matches!(
            read_hgrm(&p),
            Err(PlotError::Parse { line: 2, .. })
        ));
        std::fs::write(&p, "1.0 0.5 3\n").unwrap();
        assert!(matches!(read_hgrm(&p), Err(PlotError::NoHeader { .. })));
    }

    #[test]
    fn reference_json_and_errors() {
        let p = temp_file("read-ref", "reference.json");
        std::fs::write(
            &p,
            r#"{"schema":1,"target":{"h_m":144000,"lon_deg":2.4,"lat_deg":2.04,"V_mps":6733,
                "gamma_deg":3.4,"chi_deg":-0.1,"m_kg":10800},
               "tf_s":46.0,
               "nodes":[{"t_s":1.0,"alpha_deg":-40,"beta_deg":-1}],
               "convergence":[{"correction":0,"dh_m":13000,"dlon_deg":-0.15,"dlat_deg":0.003,
                 "dV_mps":-14.7,"dgamma_deg":4.5,"dchi_deg":-0.01,"tf_s":43.1}],
               "iterates":[{"correction":0,"tf_s":43.1,
                 "nodes":[{"t_s":1.0,"alpha_deg":0,"beta_deg":0}],
                 "samples":[{"t_s":0,"h_m":118640,"alpha_deg":0,"beta_deg":0}]}],
               "note":"ignored"}"#,
        )
        .unwrap();
        let r = read_reference(&p).unwrap();
        assert_eq!(r.tf_s, 46.0);
        assert_eq!(r.target.V_mps, 6733.0);
        assert_eq!(r.iterates[0].samples[0].h_m, 118_640.0);

        std::fs::write(&p, r#"{"target":{}, "tf_s": 1}"#).unwrap();
        let e = read_reference(&p).unwrap_err();
        assert!(
            matches!(&e, PlotError::Record(RecordError::Json { file, .. }) if file == &p),
            "{e:?}"
        );
        assert!(e.to_string().contains("reference.json"), "{e}");
    }
}
