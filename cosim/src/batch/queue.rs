//! Flying many cases: each one a real `cosim run` child (three processes with their own run
//! id and run folder), taken from a work queue by `J` threads, with a progress bar on
//! stderr; then reading back what each flight wrote and judging it.
//!
//! The children are this executable (`cosim run`), so the batch commands depend on nothing
//! but the command line and the run folder of a flight, like `cosim run` itself (design 2).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

use monitor::hist::LatencyStats;
use monitor::summary::Summary;
use serde::Serialize;
use serde::de::DeserializeOwned;
use shared_types::actuator::MIN_EFFECTIVENESS;
use shared_types::cli::clock_name;
use shared_types::records::{
    BestRecord, CommandRow, ConvergenceRow, PlantRecord, RecordError, ReferenceRecord, TickRow,
};
use shared_types::scenario::{ActuatorFault, ClockMode, Scenario};
use shared_types::state::{Condition, TerminalErrors};
use shared_types::verdict::{ConditionOutcome, judge};

use crate::batch::progress::Progress;
use crate::run::signals;
use crate::run::supervise::{KILL_GRACE, POLL, describe_status};

/// The peer timeout every child `cosim run` gets, s.
pub const CHILD_TIMEOUT_S: f64 = 20.0;
/// The file of a case folder holding its run id (for whoever has to clean up after a crash).
pub const RUN_ID_FILE: &str = "run-id";
/// The child's stdout (the monitor's report) in its case folder.
pub const STDOUT_FILE: &str = "cosim-run.stdout";
/// The child's stderr in its case folder.
pub const STDERR_FILE: &str = "cosim-run.stderr";

/// One flight to fly.
#[derive(Debug, Clone)]
pub struct FlightSpec {
    /// Folder name under the batch's root, and the scenario name (`--name`).
    pub id: String,
    /// What the progress bar shows (`kT-0.90/qp`).
    pub label: String,
    /// Lockstep or real time.
    pub clock: ClockMode,
    /// The `cosim run` flags that make the case (`--mode qp --kT 0.9 --kc 1`).
    pub args: Vec<String>,
    /// The child is stopped (SIGTERM) if it runs longer than this.
    pub watchdog: Duration,
}

/// How one child ended.
#[derive(Debug, Clone)]
pub struct FlightRun {
    /// Its run folder.
    pub dir: PathBuf,
    /// Its run id.
    pub run_id: String,
    /// `Ok(0)`: success; `Ok(code)`: `cosim run`'s exit status; `Err`: it could not be
    /// started, was killed by a signal or stopped by the watchdog.
    pub exit: Result<i32, String>,
    /// Wall time of the child, s.
    pub wall_s: f64,
}

impl FlightRun {
    /// `None` when the child exited 0, else what happened (with the tail of its stderr).
    pub fn failure(&self) -> Option<String> {
        let what = match &self.exit {
            Ok(0) => return None,
            Ok(c) => format!("cosim run exited with status {c}"),
            Err(e) => e.clone(),
        };
        let tail = std::fs::read_to_string(self.dir.join(STDERR_FILE)).unwrap_or_default();
        let last: Vec<&str> = tail.lines().filter(|l| !l.trim().is_empty()).collect();
        let start = last.len().saturating_sub(2);
        if last.is_empty() {
            Some(what)
        } else {
            Some(format!("{what}: {}", last[start..].join(" | ")))
        }
    }
}

/// Flies `specs` under `root` (each in `root/<id>`), `jobs` at a time; run ids are
/// `<run_base>-<index>`. Returns one entry per spec, `None` for the ones not flown because a
/// SIGINT/SIGTERM arrived (the running ones are stopped then).
pub fn fly_all(
    specs: &[FlightSpec],
    root: &Path,
    run_base: &str,
    jobs: usize,
    title: &str,
) -> Result<Vec<Option<FlightRun>>, String> {
    let exe =
        std::env::current_exe().map_err(|e| format!("cannot locate the cosim executable: {e}"))?;
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<FlightRun>>> = Mutex::new(vec![None; specs.len()]);
    let bar = Mutex::new(Progress::new(title, specs.len()));
    std::thread::scope(|sc| {
        let workers: Vec<_> = (0..jobs.clamp(1, specs.len().max(1)))
            .map(|_| {
                sc.spawn(|| {
                    loop {
                        if signals::received().is_some() {
                            break;
                        }
                        let i = next.fetch_add(1, Ordering::SeqCst);
                        let Some(spec) = specs.get(i) else { break };
                        lock(&bar).started(&spec.label);
                        let run = fly_one(&exe, spec, root, &format!("{run_base}-{i}"));
                        lock(&bar).finished(&spec.label);
                        lock(&results)[i] = Some(run);
                    }
                })
            })
            .collect();
        for w in workers {
            let _ = w.join();
        }
    });
    lock(&bar).end();
    Ok(results.into_inner().unwrap_or_else(PoisonError::into_inner))
}

/// The end of a batch command: `head` (`14 flights in 12.3 s wall`) and the two files it
/// wrote on stdout, then every failed flight (id, error) named on stderr; the command's exit
/// code (failure when a flight failed).
pub fn close_batch<'a>(
    head: &str,
    wrote: &[&Path],
    flights: impl Iterator<Item = (String, Option<&'a String>)>,
) -> std::process::ExitCode {
    println!("\n{head}; wrote {}", list_paths(wrote));
    let mut failed = false;
    for (id, e) in flights {
        if let Some(e) = e {
            eprintln!("cosim: flight {id} failed: {e}");
            failed = true;
        }
    }
    if failed {
        std::process::ExitCode::FAILURE
    } else {
        std::process::ExitCode::SUCCESS
    }
}

/// `a`, `a and b`, `a, b and c`: the files a batch wrote, for its closing line.
fn list_paths(paths: &[&Path]) -> String {
    let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    match names.split_last() {
        None => String::from("nothing"),
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// One `cosim run` child, its stdout and stderr into files of its folder.
fn fly_one(exe: &Path, spec: &FlightSpec, root: &Path, run_id: &str) -> FlightRun {
    let dir = root.join(&spec.id);
    let start = Instant::now();
    let done = |exit: Result<i32, String>| FlightRun {
        dir: dir.clone(),
        run_id: run_id.to_string(),
        exit,
        wall_s: start.elapsed().as_secs_f64(),
    };
    let files = std::fs::create_dir_all(&dir)
        .and_then(|()| std::fs::write(dir.join(RUN_ID_FILE), format!("{run_id}\n")))
        .and_then(|()| {
            Ok((
                File::create(dir.join(STDOUT_FILE))?,
                File::create(dir.join(STDERR_FILE))?,
            ))
        });
    let (out, err) = match files {
        Ok(f) => f,
        Err(e) => return done(Err(format!("cannot prepare {}: {e}", dir.display()))),
    };
    let mut cmd = Command::new(exe);
    cmd.arg("run")
        .args([
            "--clock",
            clock_name(spec.clock),
            "--quiet",
            "--no-plots",
            "--run-id",
            run_id,
        ])
        .arg("--out")
        .arg(&dir)
        .args(["--name", &spec.id])
        .args(["--timeout-s", &CHILD_TIMEOUT_S.to_string()])
        .args(&spec.args)
        .stdin(Stdio::null())
        .stdout(Stdio::from(out))
        .stderr(Stdio::from(err));
    signals::terminate_with_parent(&mut cmd);
    let mut child = match cmd.spawn() {
        Ok(c) => c,
        Err(e) => return done(Err(format!("cannot start {}: {e}", exe.display()))),
    };
    // Stopped (by a signal to us or the watchdog) at this instant.
    let mut stopped: Option<(Instant, String)> = None;
    loop {
        match child.try_wait() {
            Ok(Some(status)) => {
                return done(match (stopped, status.code()) {
                    (Some((_, why)), _) => Err(why),
                    (None, Some(c)) => Ok(c),
                    (None, None) => Err(describe_status(status)),
                });
            }
            Ok(None) => {}
            Err(e) => return done(Err(format!("cannot wait for cosim run: {e}"))),
        }
        match &stopped {
            None => {
                let why = if let Some(sig) = signals::received() {
                    Some(format!("stopped: cosim got {}", signals::name(sig)))
                } else if start.elapsed() > spec.watchdog {
                    Some(format!(
                        "stopped by the watchdog after {:.0} s",
                        spec.watchdog.as_secs_f64()
                    ))
                } else {
                    None
                };
                if let Some(why) = why {
                    signals::terminate(child.id());
                    stopped = Some((Instant::now(), why));
                }
            }
            // `cosim run` stops its three processes and cleans up on SIGTERM; it gets a
            // generous grace before it is killed.
            Some((at, _)) if at.elapsed() > KILL_GRACE * 10 => {
                let _ = child.kill();
            }
            Some(_) => {}
        }
        std::thread::sleep(POLL);
    }
}

// ---------------------------------------------------------------------------------------------
// What a flight wrote.
// ---------------------------------------------------------------------------------------------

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
    pub fn read(dir: &Path, with_ticks: bool) -> Result<FlightData, String> {
        let scenario = Scenario::load(&dir.join("scenario.toml")).map_err(|e| e.to_string())?;
        let summary = Summary::read(&dir.join("summary.json")).map_err(|e| e.to_string())?;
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
        let commands = command_stats(&dir.join("commands.csv"), &scenario)?;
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
fn optional<T>(r: Result<T, RecordError>) -> Result<Option<T>, String> {
    match r {
        Ok(v) => Ok(Some(v)),
        Err(e) if e.is_not_found() => Ok(None),
        Err(e) => Err(e.to_string()),
    }
}

/// The header and the rows of a run's CSV file, read with the `csv` crate into its record
/// (columns found by name, quoted fields allowed); a missing column or a bad cell is an error
/// naming the file, the line and the field.
pub fn read_rows<T: DeserializeOwned>(path: &Path) -> Result<(Vec<String>, Vec<T>), String> {
    let mut r = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let header: Vec<String> = r
        .headers()
        .map_err(|e| format!("{}: {e}", path.display()))?
        .iter()
        .map(str::to_string)
        .collect();
    if header.iter().all(String::is_empty) {
        return Err(format!("{} is empty", path.display()));
    }
    let rows = r
        .deserialize()
        .collect::<Result<Vec<T>, _>>()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((header, rows))
}

fn command_stats(path: &Path, s: &Scenario) -> Result<CommandStats, String> {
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
    Ok(st)
}

/// Reads `ticks.csv`.
pub fn tick_stats(path: &Path) -> Result<TickStats, String> {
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
pub fn read_run(run: Option<&FlightRun>, with_ticks: bool) -> Result<FlightData, String> {
    match run {
        None => Err("not flown".to_string()),
        Some(r) => match r.failure() {
            Some(f) => Err(f),
            None => FlightData::read(&r.dir, with_ticks),
        },
    }
}

/// Writes `contents` to `dir/name`; the error names the file.
pub fn write_file(dir: &Path, name: &str, contents: &str) -> Result<(), String> {
    let path = dir.join(name);
    std::fs::write(&path, contents).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// The seven signed terminal errors as CSV cells (h, lon, lat, V, gamma, chi, m), blank when
/// unknown.
pub fn error_cells(e: Option<TerminalErrors>) -> [String; 7] {
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    [
        opt(e.map(|e| e.dh_m)),
        opt(e.map(|e| e.dlon_deg)),
        opt(e.map(|e| e.dlat_deg)),
        opt(e.map(|e| e.dV_mps)),
        opt(e.map(|e| e.dgamma_deg)),
        opt(e.map(|e| e.dchi_deg)),
        opt(e.map(|e| e.dm_kg)),
    ]
}

// ---------------------------------------------------------------------------------------------
// Verdict of a guided flight.
// ---------------------------------------------------------------------------------------------

/// A guided flight's verdict: `met` (every primary and secondary condition within
/// tolerance), `primary met` (a secondary one missed) or `missed` (a primary one missed).
#[derive(Debug, Clone, Serialize)]
pub struct Judgement {
    /// `met`, `primary met` or `missed`.
    pub verdict: &'static str,
    /// The conditions not met, with their miss, tolerance and reason.
    pub unmet: Vec<ConditionOutcome>,
    /// Why the flight missed a primary condition, when its records show it (see
    /// [`bound_limited_reason`]).
    pub flight_reason: Option<String>,
}

/// The names of the unmet conditions, `;`-separated (empty without a judgement): the CSV
/// `unmet` cell.
pub fn unmet_names(j: Option<&Judgement>) -> String {
    j.map_or(String::new(), |j| {
        j.unmet
            .iter()
            .map(|o| o.condition.clone())
            .collect::<Vec<_>>()
            .join(";")
    })
}

/// Judges a guided flight with [`judge`].
pub fn judgement(s: &Scenario, e: &TerminalErrors) -> Judgement {
    let unmet: Vec<ConditionOutcome> = judge(s, e).into_iter().filter(|o| !o.met).collect();
    let verdict = if unmet.is_empty() {
        "met"
    } else if unmet.iter().all(|o| o.priority != "primary") {
        "primary met"
    } else {
        "missed"
    };
    Judgement {
        verdict,
        unmet,
        flight_reason: None,
    }
}

/// The reason of one missed condition from the best-achievable solve: the flight's miss and
/// the best any guidance reaches, `gamma -0.2120 deg; best achievable after a float of alpha
/// at t = 20.0 s: -0.2020 deg`, and whether that is inside the tolerance (the guidance fell
/// short) or not (the perturbation rules it out).
pub fn best_reason(
    o: &ConditionOutcome,
    s: &Scenario,
    e: &TerminalErrors,
    b: &BestRecord,
) -> String {
    let c = Condition::ALL
        .into_iter()
        .find(|c| c.name() == o.condition)
        .map_or(f64::NAN, |c| b.errors.of(c));
    let u = unit(&o.condition);
    let verdict = if c.abs() <= o.tolerance {
        "within the tolerance: reachable, the guidance fell short"
    } else {
        "out of reach for any guidance"
    };
    format!(
        "{} {} {u}; best achievable after {}: {} {u} ({verdict}; primary miss {} vs best {} gate tolerances)",
        o.condition,
        sig(o.miss),
        b.after,
        sig(c),
        sig(shared_types::verdict::primary_miss(s, e).abs()).trim_start_matches('+'),
        sig(b.primary_miss.abs()).trim_start_matches('+')
    )
}

/// The reason of a flight's primary miss from the best-achievable solve: the flight's primary
/// miss and the best one, in gate tolerances, and whether the best meets every primary
/// condition (then the miss was the guidance's, not the perturbation's).
pub fn best_flight_reason(s: &Scenario, e: &TerminalErrors, b: &BestRecord) -> String {
    let t = &s.guidance.tolerances;
    let best_meets = s
        .primary()
        .iter()
        .all(|&c| b.errors.of(c).abs() <= t.si(c) * report_scale(c));
    format!(
        "best achievable after {}: primary miss {} gate tolerances against the flight's {} ({})",
        b.after,
        sig(b.primary_miss.abs()).trim_start_matches('+'),
        sig(shared_types::verdict::primary_miss(s, e).abs()).trim_start_matches('+'),
        if best_meets {
            "every primary condition is reachable: the guidance fell short"
        } else {
            "out of reach for any guidance within the actuator bounds"
        }
    )
}

/// SI/rad to report units of a condition (deg for the angles).
fn report_scale(c: Condition) -> f64 {
    match c {
        Condition::H | Condition::V => 1.0,
        _ => 180.0 / std::f64::consts::PI,
    }
}

/// Judges a guided flight from its records: [`judgement`], each missed condition's reason
/// from the best-achievable solve when the run folder has one ([`best_reason`]); without
/// it, for a primary miss in QP mode, [`bound_limited_reason`].
pub fn flight_judgement(d: &FlightData, mode: &str) -> Option<Judgement> {
    let mut j = judgement(&d.scenario, d.errors.as_ref()?);
    if let Some(b) = &d.best {
        let e = d.errors.as_ref()?;
        for o in j.unmet.iter_mut() {
            // The physics reason (overflight with less thrust) stays, after the numbers.
            let physics = o.reason.take().filter(|r| r.contains("design-math"));
            let r = best_reason(o, &d.scenario, e, b);
            o.reason = Some(match physics {
                Some(p) => format!("{r}; {p}"),
                None => r,
            });
        }
        if j.verdict == "missed" {
            j.flight_reason = Some(best_flight_reason(&d.scenario, e, b));
        }
        return Some(j);
    }
    if j.verdict == "missed" && mode == "qp" {
        j.flight_reason = bound_limited_reason(d);
    }
    if j.verdict == "primary met" && mode == "linear" {
        if let Some(r) = pinned_secondary_reason(d) {
            for o in j.unmet.iter_mut().filter(|o| o.priority == "secondary") {
                // The physics reason (overflight with less thrust) stands; otherwise the
                // records say the bounds shaped the pursuit.
                let physics = o
                    .reason
                    .as_deref()
                    .is_some_and(|r| r.contains("design-math"));
                if !physics {
                    o.reason = Some(r.clone());
                }
            }
        }
    }
    Some(j)
}

/// The reason of a linear flight's secondary miss when its secondary steps ran into the
/// actuator bounds: more than a tenth of its cycles pinned a command value at a bound
/// (`commands.csv` `secondary_pins`). The linear correction has no inequality constraints;
/// its secondary step is kept inside the bounds by pinning the values that would cross (an
/// active-set step, `guidance::bound_checks`), which the nonlinear check refuses where the
/// linear model departs from the bounded, rate-limited actuator.
pub fn pinned_secondary_reason(d: &FlightData) -> Option<String> {
    let c = &d.commands;
    let pinned = c.cycles_pinned?;
    if c.cycles == 0 || 10 * pinned <= c.cycles {
        return None;
    }
    Some(format!(
        "bound-limited in linear mode: {pinned} of {} cycles had to pin the secondary step \
         inside an actuator bound (or where the estimated effectiveness saturates the flown \
         angle); the linear correction has no inequality constraints, and its pinned steps, \
         whose effect near the bounds its linear model (no bounds, no rate limit) mispredicts, \
         fell short before the pursuit stopped; the QP mode, which carries the bounds and the \
         rate limit, is the comparison",
        c.cycles
    ))
}

/// The reason of a QP flight's primary miss when the actuator bounds shaped most of it: more
/// than half of its cycles commanded a node on a bound. The QP solved every correction inside
/// the bounds (its slack takes what they rule out), so the conditions were out of reach of
/// any command inside them; with a loss of effectiveness `kc < 1` the bound also caps what is
/// flown at `kc` times it.
pub fn bound_limited_reason(d: &FlightData) -> Option<String> {
    let c = &d.commands;
    let at = c.cycles_at_bounds?;
    if c.cycles == 0 || 2 * at <= c.cycles {
        return None;
    }
    let a = &d.scenario.actuator;
    let bound = a.alpha_max_deg.max(-a.alpha_min_deg);
    let kc = match d.scenario.perturbation.alpha_fault {
        ActuatorFault::Loe { kc } => kc,
        _ => 1.0,
    };
    let flown = if kc < MIN_EFFECTIVENESS {
        // The QP bounds the deflection kc_est u, and kc_est stops at MIN_EFFECTIVENESS: the
        // widest command, the command range's end, then flies kc times it.
        let range = bound / MIN_EFFECTIVENESS;
        format!(
            "; with effectiveness kc = {kc} the widest command, the command range's end {range} \
             deg (the alpha bound over the least effectiveness the guidance estimates, \
             {MIN_EFFECTIVENESS}), flies only {:.1} deg",
            kc * range
        )
    } else {
        String::new()
    };
    Some(format!(
        "bound-limited: {at} of {} cycles commanded a node on an actuator bound and no \
         correction inside the bounds met the primary conditions{flown}; infeasible for this \
         vehicle within its actuator bounds (the linear mode, which may command beyond them, is \
         the comparison)",
        c.cycles
    ))
}

/// The report unit of a condition.
pub fn unit(condition: &str) -> &'static str {
    match condition {
        "h" => "m",
        "V" => "m/s",
        _ => "deg",
    }
}

/// One unmet condition on one line: `lon (secondary) +0.6043 deg, tolerance 1e-5 deg`.
pub fn describe_unmet(o: &ConditionOutcome) -> String {
    format!(
        "{} ({}) {} {}, tolerance {} {}",
        o.condition,
        o.priority,
        sig(o.miss),
        unit(&o.condition),
        o.tolerance,
        unit(&o.condition)
    )
}

/// The unmet conditions of a judged flight, one a line: the first after `head` and the
/// verdict, the others aligned under it; a reason shared by consecutive conditions is
/// printed once, after them.
pub fn unmet_lines(head: &str, j: &Judgement) -> String {
    use std::fmt::Write as _;
    let indent = head.chars().count() + 13;
    let mut s = String::new();
    for (i, o) in j.unmet.iter().enumerate() {
        if i == 0 {
            let _ = write!(s, "{head} {:<12}", j.verdict);
        } else {
            let _ = write!(s, "{:indent$}", "");
        }
        let _ = writeln!(s, " {}", describe_unmet(o));
        let shared_with_next = j.unmet.get(i + 1).is_some_and(|n| n.reason == o.reason);
        if let Some(r) = &o.reason
            && !shared_with_next
        {
            let _ = writeln!(s, "{:indent$} reason: {r}", "");
        }
    }
    s
}

/// A signed value with about four significant digits: fixed point from 0.01 to 1e6,
/// scientific otherwise.
pub fn sig(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".to_string();
    }
    let a = x.abs();
    if (1e-2..1e6).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).clamp(0, 5) as usize;
        format!("{x:+.decimals$}")
    } else {
        format!("{x:+.2e}")
    }
}

/// An optional value with [`sig`], `—` when missing.
pub fn sig_or_dash(x: Option<f64>) -> String {
    x.map_or_else(|| "—".to_string(), sig)
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::scenario::PerturbationConfig;

    #[test]
    fn the_closing_line_names_every_file_written() {
        let (a, b, c) = (
            Path::new("t/a.json"),
            Path::new("t/b.csv"),
            Path::new("t/c.csv"),
        );
        assert_eq!(list_paths(&[]), "nothing");
        assert_eq!(list_paths(&[a]), "t/a.json");
        assert_eq!(list_paths(&[a, b]), "t/a.json and t/b.csv");
        assert_eq!(list_paths(&[a, b, c]), "t/a.json, t/b.csv and t/c.csv");
    }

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
        // The axis models (issue 13): a held alpha, a beta that follows (no angle).
        assert_eq!(rows[0].alpha_model.as_deref(), Some("held"));
        assert_eq!(rows[0].alpha_model_deg, Some(12.5));
        assert_eq!(rows[0].beta_model.as_deref(), Some("follows"));
        assert_eq!(rows[0].beta_model_deg, None);
        let st = command_stats(&p, &Scenario::default()).unwrap();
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
        let st = command_stats(&p, &Scenario::default()).unwrap();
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
        let e = command_stats(&p, &Scenario::default()).unwrap_err();
        assert!(e.contains("commands.csv") && e.contains("line: 2"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Acceptance 5: every missed condition's reason quotes the flight's miss and the best
    /// achievable one, with what the solve started after; the physics reason stays.
    #[test]
    fn missed_conditions_quote_the_best_achievable_solve() {
        let s = Scenario::default();
        let e = TerminalErrors {
            dh_m: 1556.0,
            dgamma_deg: -0.212,
            ..TerminalErrors::default()
        };
        let best = BestRecord {
            schema: BestRecord::SCHEMA,
            from_s: 20.0,
            after: "a float of alpha at t = 20.0 s".to_string(),
            errors: TerminalErrors {
                dh_m: 0.5,
                dgamma_deg: -0.202,
                ..TerminalErrors::default()
            },
            primary_miss: 2020.0,
            open_loop_miss: 2500.0,
            corrections: 7,
            tf_s: 46.0,
        };
        let j = judgement(&s, &e);
        let gamma = j.unmet.iter().find(|o| o.condition == "gamma").unwrap();
        let r = best_reason(gamma, &s, &e, &best);
        assert!(
            r.starts_with("gamma -0.2120 deg; best achievable after a float of alpha at t = 20.0 s: -0.2020 deg (out of reach"),
            "{r}"
        );
        let h = j.unmet.iter().find(|o| o.condition == "h").unwrap();
        let r = best_reason(h, &s, &e, &best);
        assert!(
            r.contains(": +0.5000 m (within the tolerance: reachable"),
            "{r}"
        );
        let f = best_flight_reason(&s, &e, &best);
        assert!(
            f.contains("primary miss 2020 gate tolerances") && f.contains("out of reach"),
            "{f}"
        );
    }

    #[test]
    fn sig_keeps_four_digits_and_the_sign() {
        assert_eq!(sig(871.234), "+871.2");
        assert_eq!(sig(-0.60431), "-0.6043");
        assert_eq!(sig(0.047213), "+0.04721");
        assert_eq!(sig(4.2859e-6), "+4.29e-6");
        assert_eq!(sig(-13230.9), "-13231");
        assert_eq!(sig(0.0), "0");
        assert_eq!(sig_or_dash(None), "—");
    }

    #[test]
    fn verdict_classes() {
        let mut s = Scenario::default();
        let ok = TerminalErrors::default();
        assert_eq!(judgement(&s, &ok).verdict, "met");
        let lon = TerminalErrors {
            dlon_deg: 0.6,
            ..ok
        };
        s.perturbation = PerturbationConfig {
            k_t: 0.85,
            ..PerturbationConfig::default()
        };
        let j = judgement(&s, &lon);
        assert_eq!(j.verdict, "primary met");
        assert_eq!(j.unmet.len(), 1);
        assert!(j.unmet[0].reason.as_deref().unwrap().contains("overflies"));
        let h = TerminalErrors { dh_m: 50.0, ..lon };
        let j = judgement(&s, &h);
        assert_eq!(j.verdict, "missed");
        assert_eq!(
            describe_unmet(&j.unmet[0]),
            "h (primary) +50.00 m, tolerance 1 m"
        );
    }
}
