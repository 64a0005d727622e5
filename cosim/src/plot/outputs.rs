//! The SVG plots that `cosim run`, `table` and `compare` write into a `plots/` folder of their
//! output, drawn from the flights' own files (`trajectory.csv`, `reference.json`,
//! `hist/*.hgrm`, `ticks.csv`) with `crate::plot`.
//!
//! Plots come last: the flights' records and the tables are written before any plot, so a
//! plot that cannot be drawn (a flight failed, a file is malformed) is reported as a warning
//! naming the file and skipped, and nothing recorded is lost or half-written because of it.

use std::path::{Path, PathBuf};

use crate::plot::{
    self, Trajectory, convergence_svg, latency_svg, read_reference, read_slack, read_trajectory,
    slack_histogram_svg, trajectory_svg,
};

/// The folder of the plots inside an output folder.
pub const PLOTS_DIR: &str = "plots";

/// The plots of one output folder: what was drawn and what could not be.
#[derive(Debug)]
pub struct Plots {
    /// `<output>/plots`.
    pub dir: PathBuf,
    /// SVG files drawn.
    pub drawn: Vec<PathBuf>,
    /// One line per plot (or series) that could not be drawn, naming the file.
    pub failed: Vec<String>,
}

impl Plots {
    /// Plots into `<output>/plots` (created here; if that fails, every plot reports it).
    pub fn new(output: &Path) -> Plots {
        let dir = output.join(PLOTS_DIR);
        let mut p = Plots {
            dir,
            drawn: Vec::new(),
            failed: Vec::new(),
        };
        if let Err(e) = std::fs::create_dir_all(&p.dir) {
            p.failed
                .push(format!("{}: cannot create: {e}", p.dir.display()));
        }
        p
    }

    fn record(&mut self, file: PathBuf, r: plot::Result<()>) {
        match r {
            Ok(()) => self.drawn.push(file),
            Err(e) => self.failed.push(e.to_string()),
        }
    }

    /// `file`: the trajectory panels (paper Figs. 6-8) of the flights in `series` (legend
    /// label, flight folder), with the reference cut-off of the first flight's
    /// `reference.json` as a dashed line. A flight whose trajectory cannot be read is left
    /// out (and reported); the plot is drawn if one is left.
    pub fn trajectories(&mut self, file: &str, series: &[(String, PathBuf)], title: &str) {
        let out = self.dir.join(file);
        let mut read: Vec<(&str, Trajectory)> = Vec::new();
        for (label, dir) in series {
            match read_trajectory(&dir.join("trajectory.csv")) {
                Ok(t) => read.push((label.as_str(), t)),
                Err(e) => self.failed.push(format!("{} (left out of {file})", e)),
            }
        }
        let tf = series
            .first()
            .and_then(|(_, d)| read_reference(&d.join("reference.json")).ok())
            .map(|r| r.tf_s);
        let refs: Vec<(&str, &Trajectory)> = read.iter().map(|(l, t)| (*l, t)).collect();
        let r = trajectory_svg(&out, &refs, tf, title);
        self.record(out, r);
    }

    /// `file`: the convergence (paper Figs. 9-10) of the reference generator of the flight in
    /// `dir` (its `reference.json`: the initial guess and every correction).
    pub fn convergence(&mut self, file: &str, dir: &Path, title: &str) {
        let out = self.dir.join(file);
        let r = read_reference(&dir.join("reference.json"))
            .and_then(|reference| convergence_svg(&out, &reference, title));
        self.record(out, r);
    }

    /// `file`: HdrHistogram percentile curves of the compute and end-to-end latencies of the
    /// flights in `series` (legend label, flight folder), all on one chart. A curve whose
    /// `hist/*.hgrm` file is missing is left out (and reported).
    pub fn latency(&mut self, file: &str, series: &[(String, PathBuf)], title: &str) {
        let out = self.dir.join(file);
        let mut curves: Vec<(String, PathBuf)> = Vec::new();
        for h in ["compute", "end_to_end"] {
            for (label, dir) in series {
                let path = dir.join("hist").join(format!("{h}.hgrm"));
                if path.is_file() {
                    curves.push((format!("{} {label}", h.replace('_', "-")), path));
                } else {
                    self.failed.push(format!(
                        "{}: no such file (left out of {file})",
                        path.display()
                    ));
                }
            }
        }
        let refs: Vec<(&str, &Path)> = curves
            .iter()
            .map(|(l, p)| (l.as_str(), p.as_path()))
            .collect();
        let r = latency_svg(&out, &refs, title);
        self.record(out, r);
    }

    /// `file`: a histogram of the deadline slack of the due ticks (`ticks.csv`) of the
    /// flights in `series` (legend label, flight folder).
    pub fn slack(&mut self, file: &str, series: &[(String, PathBuf)], title: &str) {
        let out = self.dir.join(file);
        let mut read: Vec<(&str, Vec<f64>)> = Vec::new();
        for (label, dir) in series {
            match read_slack(&dir.join("ticks.csv")) {
                Ok(s) => read.push((label.as_str(), s)),
                Err(e) => self.failed.push(format!("{} (left out of {file})", e)),
            }
        }
        let refs: Vec<(&str, &[f64])> = read.iter().map(|(l, s)| (*l, s.as_slice())).collect();
        let r = slack_histogram_svg(&out, &refs, title);
        self.record(out, r);
    }

    /// One line on stdout for what was drawn, one warning on stderr per failure.
    pub fn report(&self) {
        println!(
            "plots: {} SVG files in {}",
            self.drawn.len(),
            self.dir.display()
        );
        for f in &self.failed {
            eprintln!("cosim: warning: plot not drawn: {f}");
        }
    }
}

/// The plots of one `cosim run` flight into `<dir>/plots`: its trajectory, the convergence of
/// its reference and, for a guided flight, its latency curves and (in real time) its
/// deadline-slack histogram. No slack histogram in lockstep: every deadline is met by
/// construction there (slack 0).
pub fn flight_plots(dir: &Path, name: &str, mode: &str, clock: &str) -> Plots {
    let mut p = Plots::new(dir);
    p.trajectories(
        "trajectory.svg",
        &[(format!("{name}, {mode} ({clock})"), dir.to_path_buf())],
        &format!("Trajectory: {name}, {mode} guidance ({clock})"),
    );
    p.convergence(
        "convergence.svg",
        dir,
        "Nominal reference: convergence from a zero control guess",
    );
    if mode != "unguided" {
        let me = [(mode.to_string(), dir.to_path_buf())];
        p.latency(
            "latency.svg",
            &me,
            &format!("Guidance latency: {name}, {mode} ({clock})"),
        );
        if clock != "lockstep" {
            p.slack(
                "slack.svg",
                &me,
                &format!("Deadline slack of due ticks: {name}, {mode} ({clock})"),
            );
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_flight_is_reported_by_file_and_nothing_is_drawn() {
        let d = crate::test_dirs::fresh("cosim-plots-test");
        let p = flight_plots(&d, "x", "linear", "realtime");
        assert!(p.dir.is_dir(), "plots folder created");
        assert!(p.drawn.is_empty());
        // trajectory, convergence, latency (its histograms), slack: each says which file.
        assert!(
            p.failed.iter().any(|f| f.contains("trajectory.csv")),
            "{:?}",
            p.failed
        );
        assert!(p.failed.iter().any(|f| f.contains("reference.json")));
        assert!(p.failed.iter().any(|f| f.contains("ticks.csv")));
        assert!(p.failed.iter().any(|f| f.contains("compute.hgrm")));
        assert!(!d.join(PLOTS_DIR).join("trajectory.svg").exists());
        let _ = std::fs::remove_dir_all(&d);
    }
}
