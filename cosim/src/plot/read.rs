//! Readers of the run files the plots draw: `trajectory.csv`, `ticks.csv`, `reference.json`
//! and `hist/<name>.hgrm`.

use std::collections::HashMap;
use std::path::Path;

use serde::Deserialize;

use super::{PlotError, Result};

/// The columns of `trajectory.csv` the plots use, one entry per row, in file order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Altitude, m.
    pub h_m: Vec<f64>,
    /// Longitude, deg.
    pub lon_deg: Vec<f64>,
    /// Latitude, deg.
    pub lat_deg: Vec<f64>,
    /// Speed, m/s.
    pub v_mps: Vec<f64>,
    /// Flight-path angle, deg.
    pub gamma_deg: Vec<f64>,
    /// Heading, deg.
    pub chi_deg: Vec<f64>,
    /// Mass, kg.
    pub m_kg: Vec<f64>,
    /// Applied pitch control angle alpha, deg.
    pub alpha_deg: Vec<f64>,
    /// Applied yaw control angle beta, deg.
    pub beta_deg: Vec<f64>,
}

impl Trajectory {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// No rows.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }
}

/// `reference.json`'s target (the reference's end state).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[allow(non_snake_case)]
pub struct ReferenceTarget {
    /// Altitude, m.
    pub h_m: f64,
    /// Longitude, deg.
    pub lon_deg: f64,
    /// Latitude, deg.
    pub lat_deg: f64,
    /// Speed, m/s.
    pub V_mps: f64,
    /// Flight-path angle, deg.
    pub gamma_deg: f64,
    /// Heading, deg.
    pub chi_deg: f64,
    /// Planned cut-off mass, kg.
    pub m_kg: f64,
}

/// A node of a control profile.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ReferenceNode {
    /// Node time, s.
    pub t_s: f64,
    /// Alpha, deg.
    pub alpha_deg: f64,
    /// Beta, deg.
    pub beta_deg: f64,
}

/// One convergence row (signed errors `achieved - target`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[allow(non_snake_case)]
pub struct ConvergenceRow {
    /// Correction index (0 = the initial guess).
    pub correction: usize,
    /// Altitude error, m.
    pub dh_m: f64,
    /// Longitude error, deg.
    pub dlon_deg: f64,
    /// Latitude error, deg.
    pub dlat_deg: f64,
    /// Speed error, m/s.
    pub dV_mps: f64,
    /// Flight-path angle error, deg.
    pub dgamma_deg: f64,
    /// Heading error, deg.
    pub dchi_deg: f64,
    /// Cut-off of the profile, s.
    pub tf_s: f64,
}

/// One sample of an iterate's flown trajectory.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ReferenceSample {
    /// Time, s.
    pub t_s: f64,
    /// Altitude, m.
    pub h_m: f64,
    /// Alpha, deg.
    pub alpha_deg: f64,
    /// Beta, deg.
    pub beta_deg: f64,
}

/// A profile of the reference generator's iteration.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Iterate {
    /// Correction index (0 = the initial guess).
    pub correction: usize,
    /// Cut-off, s.
    pub tf_s: f64,
    /// Node values.
    pub nodes: Vec<ReferenceNode>,
    /// The trajectory it flies from the initial state.
    #[serde(default)]
    pub samples: Vec<ReferenceSample>,
}

/// `reference.json` as the plots read it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ReferenceData {
    /// The nominal target.
    pub target: ReferenceTarget,
    /// Reference cut-off, s.
    pub tf_s: f64,
    /// The reference profile's nodes.
    pub nodes: Vec<ReferenceNode>,
    /// Convergence from the initial guess.
    pub convergence: Vec<ConvergenceRow>,
    /// The profiles of the iteration.
    #[serde(default)]
    pub iterates: Vec<Iterate>,
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// A CSV file: the header's column positions and the data lines with their line numbers.
struct Csv<'a> {
    path: &'a Path,
    columns: HashMap<&'a str, usize>,
    rows: Vec<(usize, Vec<&'a str>)>,
}

impl<'a> Csv<'a> {
    fn parse(path: &'a Path, text: &'a str) -> Result<Csv<'a>> {
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty());
        let (_, header) = lines.next().ok_or_else(|| PlotError::NoHeader {
            path: path.to_path_buf(),
        })?;
        let columns = header
            .split(',')
            .enumerate()
            .map(|(i, c)| (c.trim(), i))
            .collect();
        let rows = lines
            .map(|(n, l)| (n, l.split(',').map(str::trim).collect()))
            .collect();
        Ok(Csv {
            path,
            columns,
            rows,
        })
    }

    fn column(&self, name: &'static str) -> Result<usize> {
        self.columns
            .get(name)
            .copied()
            .ok_or_else(|| PlotError::MissingColumn {
                path: self.path.to_path_buf(),
                column: name,
            })
    }

    /// The finite number in column `col` (named `name`) of a row.
    fn number(&self, line: usize, row: &[&str], col: usize, name: &str) -> Result<f64> {
        let cell = row.get(col).ok_or_else(|| PlotError::Parse {
            path: self.path.to_path_buf(),
            line,
            what: format!("row has {} fields, no `{name}`", row.len()),
        })?;
        match cell.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(PlotError::Parse {
                path: self.path.to_path_buf(),
                line,
                what: format!("`{name}` is {cell:?}, not a finite number"),
            }),
        }
    }
}

/// Reads `trajectory.csv`; columns are found by header name, so their order does not matter
/// and extra columns are ignored.
pub fn read_trajectory(path: &Path) -> Result<Trajectory> {
    const NAMES: [&str; 10] = [
        "t_s",
        "h_m",
        "lon_deg",
        "lat_deg",
        "v_mps",
        "gamma_deg",
        "chi_deg",
        "m_kg",
        "alpha_deg",
        "beta_deg",
    ];
    let text = read_text(path)?;
    let csv = Csv::parse(path, &text)?;
    let mut cols = [0usize; NAMES.len()];
    for (c, name) in cols.iter_mut().zip(NAMES) {
        *c = csv.column(name)?;
    }
    let mut data: [Vec<f64>; NAMES.len()] =
        std::array::from_fn(|_| Vec::with_capacity(csv.rows.len()));
    for (line, row) in &csv.rows {
        for ((v, &c), name) in data.iter_mut().zip(&cols).zip(NAMES) {
            v.push(csv.number(*line, row, c, name)?);
        }
    }
    let [
        t_s,
        h_m,
        lon_deg,
        lat_deg,
        v_mps,
        gamma_deg,
        chi_deg,
        m_kg,
        alpha_deg,
        beta_deg,
    ] = data;
    Ok(Trajectory {
        t_s,
        h_m,
        lon_deg,
        lat_deg,
        v_mps,
        gamma_deg,
        chi_deg,
        m_kg,
        alpha_deg,
        beta_deg,
    })
}

/// Reads the deadline slack of every due tick (`deadline != 0`, met or missed) from
/// `ticks.csv`, in microseconds (negative: the due command arrived late).
pub fn read_slack(path: &Path) -> Result<Vec<f64>> {
    let text = read_text(path)?;
    let csv = Csv::parse(path, &text)?;
    let deadline = csv.column("deadline")?;
    let slack = csv.column("deadline_slack_ns")?;
    let mut out = Vec::new();
    for (line, row) in &csv.rows {
        let d = csv.number(*line, row, deadline, "deadline")?;
        if d != 0.0 {
            out.push(csv.number(*line, row, slack, "deadline_slack_ns")? / 1000.0);
        }
    }
    Ok(out)
}

/// Reads `reference.json`.
pub fn read_reference(path: &Path) -> Result<ReferenceData> {
    let text = read_text(path)?;
    serde_json::from_str(&text).map_err(|source| PlotError::Json {
        path: path.to_path_buf(),
        source,
    })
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
    use crate::plot::test_util::temp_dir;

    #[test]
    fn trajectory_columns_are_found_by_name() {
        let d = temp_dir("read-traj");
        let p = d.join("trajectory.csv");
        // Reordered columns and an extra one.
        std::fs::write(
            &p,
            "extra,beta_deg,alpha_deg,m_kg,chi_deg,gamma_deg,v_mps,lat_deg,lon_deg,h_m,t_s\n\
             x,2,1,17000,-0.03,9.4,5418,2.04,0,118640,0\n\
             y,2.5,1.5,16990,-0.04,9.3,5420,2.05,0.01,118700,0.01\n",
        )
        .unwrap();
        let t = read_trajectory(&p).unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t.t_s, vec![0.0, 0.01]);
        assert_eq!(t.h_m, vec![118_640.0, 118_700.0]);
        assert_eq!(t.alpha_deg, vec![1.0, 1.5]);
        assert_eq!(t.beta_deg, vec![2.0, 2.5]);
        assert_eq!(t.v_mps, vec![5418.0, 5420.0]);
    }

    #[test]
    fn malformed_trajectory_is_a_typed_error_naming_the_file() {
        let d = temp_dir("read-traj-bad");
        let p = d.join("trajectory.csv");
        std::fs::write(&p, "t_s,h_m\n0,1\n").unwrap();
        let e = read_trajectory(&p).unwrap_err();
        assert!(
            matches!(&e, PlotError::MissingColumn { path, column: "lon_deg" } if path == &p),
            "{e:?}"
        );
        assert!(e.to_string().contains("trajectory.csv"), "{e}");

        std::fs::write(
            &p,
            format!("{TRAJ_HEADER}\n0,0,1,2,3,4,5,6,7,8,9,0,0,0\n1,0.01,abc\n"),
        )
        .unwrap();
        let e = read_trajectory(&p).unwrap_err();
        assert!(
            matches!(&e, PlotError::Parse { path, line: 3, .. } if path == &p),
            "{e:?}"
        );
        assert!(e.to_string().contains("trajectory.csv"), "{e}");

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

    /// `plant::output::TRAJECTORY_HEADER` (monitor does not depend on plant).
    const TRAJ_HEADER: &str = "tick,t_s,h_m,lon_deg,lat_deg,v_mps,gamma_deg,chi_deg,m_kg,alpha_deg,beta_deg,cmd_seq,cmd_answers_tick,last";

    #[test]
    fn slack_of_due_ticks_in_microseconds() {
        let d = temp_dir("read-slack");
        let p = d.join("ticks.csv");
        std::fs::write(
            &p,
            "tick,wake_lateness_ns,overrun_ns,deadline,deadline_slack_ns,cmd_seq,saturated\n\
             0,0,0,1,5000,1,0\n1,0,0,0,0,1,0\n2,0,0,2,-1500,1,0\n",
        )
        .unwrap();
        assert_eq!(read_slack(&p).unwrap(), vec![5.0, -1.5]);

        std::fs::write(&p, "tick,deadline,deadline_slack_ns\n0,1,1e3\n1,1,\n").unwrap();
        let e = read_slack(&p).unwrap_err();
        assert!(
            matches!(&e, PlotError::Parse { path, line: 3, .. } if path == &p),
            "{e:?}"
        );
        assert!(e.to_string().contains("ticks.csv"));
        std::fs::write(&p, "tick,deadline\n0,1\n").unwrap();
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
        let d = temp_dir("read-hgrm");
        let p = d.join("compute.hgrm");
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
        assert!(
            matches!(&e, PlotError::Parse { path, line: 2, .. } if path == &p),
            "{e:?}"
        );
        assert!(e.to_string().contains("compute.hgrm"), "{e}");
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
        let d = temp_dir("read-ref");
        let p = d.join("reference.json");
        std::fs::write(
            &p,
            r#"{"target":{"h_m":144000,"lon_deg":2.4,"lat_deg":2.04,"V_mps":6733,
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
            matches!(&e, PlotError::Json { path, .. } if path == &p),
            "{e:?}"
        );
        assert!(e.to_string().contains("reference.json"), "{e}");
    }
}
