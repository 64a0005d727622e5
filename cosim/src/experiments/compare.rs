//! `cosim compare`: (a) the same harsh scenarios flown by the linear and the QP correction
//! and the PEG baseline side by side (lockstep, in parallel): accuracy, commanded node angles
//! against the actuator bounds, saturation, compute time; (b) a real-time schedulability
//! sweep, nodes x guidance rate x mode, flown one flight at a time.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use monitor::hist::LatencyStats;
use serde_json::{Value, json};
use shared_types::scenario::ClockMode;

use crate::batch::runner::child_factory;
use crate::batch::{BatchError, ReadError, SpecError, Verdict};
use crate::batch::{
    FlightData, FlightRun, FlightSpec, Judgement, PegTargets, TickStats, close_batch, error_cells,
    fly_collect, peg_targets_line, sig_or_dash, tick_stats, unmet_lines, unmet_names, write_file,
};
use crate::batch::{Judged, read_judged};
use crate::cli::{CompareCmd, jobs_or_cores};
use crate::plot::outputs::Plots;
use crate::run::{runid, signals};

/// The guided modes compared: the two PMPC modes and the PEG baseline.
const MODES: [&str; 3] = ["linear", "qp", "peg"];
/// Sweep: Legendre-Gauss nodes.
const SWEEP_NODES: [u32; 3] = [10, 20, 40];
/// Sweep: plant rate, Hz.
const SWEEP_PLANT_HZ: u32 = 100;
/// Sweep: guidance rates, Hz (the plant rate divided by the guidance period).
const SWEEP_GUIDANCE_HZ: [u32; 3] = [10, 50, 100];
/// A lockstep flight taking longer than this is stopped.
const LOCKSTEP_WATCHDOG: Duration = Duration::from_secs(180);
/// A real-time flight taking longer than this is stopped.
const REALTIME_WATCHDOG: Duration = Duration::from_secs(300);
/// Start-up and shut-down of a real-time `cosim run` beyond the flight itself, s (for the
/// estimate).
const REALTIME_OVERHEAD_S: f64 = 1.5;

/// One scenario of part (a).
struct Case {
    id: &'static str,
    what: &'static str,
    args: &'static [&'static str],
}

/// Part (a): the built-in case, the four harshest combined cases of Tables 6/7 (45 % or 25 %
/// loss of both thrust and effectiveness) and two stuck-actuator faults from t = 20 s.
#[rustfmt::skip]
const CASES: [Case; 7] = [
    case("kT-0.90", "built-in case: thrust 90 %", &["--kT", "0.9", "--kc", "1"]),
    case("kT-0.55-kc-0.55", "Tables 6/7: thrust 55 %, effectiveness 55 %", &["--kT", "0.55", "--kc", "0.55"]),
    case("kT-0.55-kc-0.75", "Tables 6/7: thrust 55 %, effectiveness 75 %", &["--kT", "0.55", "--kc", "0.75"]),
    case("kT-0.75-kc-0.55", "Tables 6/7: thrust 75 %, effectiveness 55 %", &["--kT", "0.75", "--kc", "0.55"]),
    case("kT-0.75-kc-0.75", "Tables 6/7: thrust 75 %, effectiveness 75 %", &["--kT", "0.75", "--kc", "0.75"]),
    case("alpha-hard-over-20s", "alpha actuator hard-over to its upper bound from t = 20 s",
        &["--kT", "1", "--fault-alpha", "hard-over-max", "--fault-start-s", "20"]),
    case("alpha-lock-20s", "alpha actuator locked in place from t = 20 s",
        &["--kT", "1", "--fault-alpha", "lock", "--fault-start-s", "20"]),
];

/// A case of part (a).
const fn case(id: &'static str, what: &'static str, args: &'static [&'static str]) -> Case {
    Case { id, what, args }
}

/// One flight of part (a) or (b) with what was read back.
struct Flown {
    id: String,
    case: String,
    mode: &'static str,
    nodes: Option<u32>,
    guidance_hz: Option<u32>,
    period_ticks: Option<u32>,
    clock: ClockMode,
    run: Option<FlightRun>,
    data: Result<FlightData, ReadError>,
    /// `ticks.csv` of a flight whose summary could not be read (the plant writes it itself).
    ticks_only: Option<TickStats>,
    judgement: Option<Judgement>,
    /// PEG flights: the conditions PEG aims at.
    peg: Option<PegTargets>,
}

impl Flown {
    fn ticks(&self) -> Option<&TickStats> {
        match &self.data {
            Ok(d) => d.ticks.as_ref(),
            Err(_) => self.ticks_only.as_ref(),
        }
    }

    fn verdict(&self) -> &str {
        match (&self.data, &self.judgement) {
            (Err(_), _) => Verdict::Failed.name(),
            (Ok(_), Some(j)) => j.verdict.name(),
            (Ok(_), None) => "not judged",
        }
    }

    /// Time the plant flew a saturated actuator, s.
    fn saturated_s(&self) -> Option<f64> {
        let rate = self.data.as_ref().ok()?.scenario.plant.rate_hz;
        Some(self.ticks()?.saturated_ticks as f64 / f64::from(rate))
    }

    /// Deadline misses per due deadline (from `ticks.csv`).
    fn miss_rate(&self) -> Option<f64> {
        let t = self.ticks()?;
        (t.due > 0).then(|| t.missed as f64 / t.due as f64)
    }

    fn latency(&self, hist: &str, pick: fn(&LatencyStats) -> u64) -> Option<f64> {
        self.data.as_ref().ok()?.latency_ns(hist, pick)
    }
}

/// `cosim compare`.
pub fn compare(cmd: &CompareCmd) -> Result<u8, BatchError> {
    let started = Instant::now();
    let out = cmd.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(format!("compare-{}", runid::timestamp_now()))
    });
    crate::run::outdir::prepare(&out, cmd.overwrite)?;
    let jobs = jobs_or_cores(cmd.jobs);
    signals::install();
    let run_base = runid::generate();

    let part_a = fly_part_a(&out, run_base.as_str(), jobs)?;
    let text_a = print_part_a(&part_a);
    print!("{text_a}");
    write_outputs(&out, &part_a, None, jobs, started)?;

    let sweep = if cmd.no_sweep {
        println!("\n(b) real-time schedulability sweep: skipped (--no-sweep)");
        None
    } else {
        Some(fly_sweep(&out, run_base.as_str(), &part_a)?)
    };
    write_outputs(&out, &part_a, sweep.as_deref(), jobs, started)?;
    compare_plots(&out, &part_a, sweep.as_deref()).report();
    let all: Vec<&Flown> = part_a.iter().chain(sweep.iter().flatten()).collect();
    let wall_s = started.elapsed().as_secs_f64();
    let head = format!("{} flights in {wall_s:.1} s wall", all.len());
    Ok(close_batch(
        &head,
        &[&out.join("compare.json"), &out.join("compare.csv")],
        all.iter().map(|f| (f.id.clone(), f.data.as_ref().err())),
    ))
}

/// Part (a): linear vs qp, lockstep, `jobs` flights in parallel; the exit code when the
/// batch could not run or a signal stopped it.
fn fly_part_a(out: &Path, run_base: &str, jobs: usize) -> Result<Vec<Flown>, BatchError> {
    let specs = part_a_specs(&out.join("cases"))?;
    eprintln!(
        "cosim compare (a): {} lockstep flights ({} cases x linear, qp, peg), {jobs} at a time, into {} (run ids {run_base}-a0..)",
        specs.len(),
        CASES.len(),
        out.join("cases").display(),
    );
    let runs = fly_part(
        &specs,
        &format!("{run_base}-a"),
        jobs,
        "linear vs qp vs peg",
    )?;
    Ok(CASES
        .iter()
        .flat_map(|c| MODES.iter().map(move |&m| (c, m)))
        .zip(runs)
        .map(|((c, m), run)| {
            collect(
                format!("{}-{m}", c.id),
                c.id.to_string(),
                m,
                None,
                ClockMode::Lockstep,
                run,
            )
        })
        .collect())
}

/// Part (b): the real-time sweep, one flight at a time (parallel real-time flights would
/// disturb each other's timing).
fn fly_sweep(out: &Path, run_base: &str, part_a: &[Flown]) -> Result<Vec<Flown>, BatchError> {
    let specs = sweep_specs(&out.join("sweep"))?;
    let flight_s = part_a
        .iter()
        .find(|f| f.case == "kT-0.90" && f.mode == "linear")
        .and_then(|f| f.data.as_ref().ok()?.cutoff_s)
        .unwrap_or(55.0);
    let estimate_s = specs.len() as f64 * (flight_s + REALTIME_OVERHEAD_S);
    eprintln!(
        "cosim compare (b): real-time sweep of {} flights, one at a time (parallel real-time runs would disturb each other's timing); each is the full flight of the built-in kT-0.90 case (~{flight_s:.0} s: `cosim run` cannot cut a flight short yet); estimated {:.1} min; --no-sweep skips it",
        specs.len(),
        estimate_s / 60.0
    );
    let runs = fly_part(&specs, &format!("{run_base}-b"), 1, "real-time sweep")?;
    let mut flown = Vec::new();
    let mut runs = runs.into_iter();
    for (n, hz, m) in sweep_grid() {
        let run = runs.next().flatten();
        let mut f = collect(
            sweep_id(n, hz, m),
            "kT-0.90".to_string(),
            m,
            Some((n, hz)),
            ClockMode::Realtime,
            run,
        );
        if f.data.is_err()
            && let Some(r) = &f.run
        {
            f.ticks_only = tick_stats(&r.dir.join("ticks.csv")).ok();
        }
        flown.push(f);
    }
    print!("{}", print_sweep(&flown));
    Ok(flown)
}

/// Flies one part's flights, each a `cosim run` child (run ids `<run_base>-<index>`); the
/// exit code when the batch could not run or a signal stopped it.
fn fly_part(
    specs: &[FlightSpec],
    run_base: &str,
    jobs: usize,
    what: &str,
) -> Result<Vec<Option<FlightRun>>, BatchError> {
    let factory = child_factory(run_base)?;
    let (runs, end) = fly_collect(specs, jobs, what, &factory);
    match end.signal {
        Some(signal) => Err(BatchError::Interrupted {
            signal,
            flown: end.flown,
            total: specs.len(),
            what: "flights of this part flown",
        }),
        None => Ok(runs),
    }
}

/// Part (a)'s flights: every case in both modes, lockstep, in `root/<id>`.
fn part_a_specs(root: &Path) -> Result<Vec<FlightSpec>, SpecError> {
    let mut specs = Vec::new();
    for c in &CASES {
        for m in MODES {
            let id = format!("{}-{m}", c.id);
            let flags: Vec<&str> = ["--mode", m]
                .into_iter()
                .chain(c.args.iter().copied())
                .collect();
            let spec =
                FlightSpec::from_run_flags(&id, ClockMode::Lockstep, &flags, root.join(&id))?;
            specs.push(
                spec.labelled(format!("{}/{m}", c.id))
                    .with_watchdog(LOCKSTEP_WATCHDOG),
            );
        }
    }
    Ok(specs)
}

/// The plots of `cosim compare` into `<out>/plots`: one trajectory chart per case of part
/// (a) (linear against qp), and for every point of the sweep the latency curves (compute and
/// end to end) and the deadline-slack histogram of both modes on one chart each.
fn compare_plots(out: &Path, part_a: &[Flown], sweep: Option<&[Flown]>) -> Plots {
    let mut p = Plots::new(out);
    let dir = |f: &Flown| f.run.as_ref().map(|r| r.dir.clone());
    for c in &CASES {
        let series: Vec<(String, PathBuf)> = part_a
            .iter()
            .filter(|f| f.case == c.id)
            .filter_map(|f| {
                let label = match f.mode {
                    "qp" => "guided, QP PMPC".to_string(),
                    "peg" => "guided, PEG".to_string(),
                    m => format!("guided, {m} PMPC"),
                };
                dir(f).map(|d| (label, d))
            })
            .collect();
        p.trajectories(
            &format!("trajectory-{}.svg", c.id),
            &series,
            &format!(
                "{}: linear vs QP with the actuator bounds, and PEG (lockstep)",
                c.what
            ),
        );
    }
    for (n, hz, _) in sweep_grid().into_iter().filter(|(_, _, m)| *m == MODES[0]) {
        let series: Vec<(String, PathBuf)> = sweep
            .unwrap_or(&[])
            .iter()
            .filter(|f| f.nodes == Some(n) && f.guidance_hz == Some(hz))
            .filter_map(|f| dir(f).map(|d| (f.mode.to_string(), d)))
            .collect();
        if series.is_empty() {
            continue;
        }
        p.latency(
            &format!("latency-N{n}-{hz}Hz.svg"),
            &series,
            &format!("Guidance latency, real time, kT 0.90, N = {n}, guidance {hz} Hz"),
        );
        p.slack(
            &format!("slack-N{n}-{hz}Hz.svg"),
            &series,
            &format!("Deadline slack of due ticks, real time, kT 0.90, N = {n}, guidance {hz} Hz"),
        );
    }
    p
}

/// Reads one flight's folder and judges it.
fn collect(
    id: String,
    case: String,
    mode: &'static str,
    sweep: Option<(u32, u32)>,
    clock: ClockMode,
    run: Option<FlightRun>,
) -> Flown {
    let Judged {
        data,
        judgement,
        peg,
    } = read_judged(run.as_ref(), mode, true);
    Flown {
        id,
        case,
        mode,
        nodes: sweep.map(|s| s.0),
        guidance_hz: sweep.map(|s| s.1),
        period_ticks: sweep.map(|s| SWEEP_PLANT_HZ / s.1),
        clock,
        run,
        data,
        ticks_only: None,
        judgement,
        peg,
    }
}

fn sweep_grid() -> Vec<(u32, u32, &'static str)> {
    let mut g = Vec::new();
    for n in SWEEP_NODES {
        for hz in SWEEP_GUIDANCE_HZ {
            for m in MODES {
                g.push((n, hz, m));
            }
        }
    }
    g
}

fn sweep_id(n: u32, hz: u32, m: &str) -> String {
    format!("n{n}-{hz}hz-{m}")
}

/// Part (b)'s flights: the built-in case, real time, over the sweep's grid, in `root/<id>`.
fn sweep_specs(root: &Path) -> Result<Vec<FlightSpec>, SpecError> {
    sweep_grid()
        .into_iter()
        .map(|(n, hz, m)| {
            let id = sweep_id(n, hz, m);
            let (nodes, rate, period) = (
                n.to_string(),
                SWEEP_PLANT_HZ.to_string(),
                (SWEEP_PLANT_HZ / hz).to_string(),
            );
            let flags = [
                "--mode",
                m,
                "--nodes",
                &nodes,
                "--rate-hz",
                &rate,
                "--period-ticks",
                &period,
                "--deadline-ticks",
                "1",
            ];
            let spec =
                FlightSpec::from_run_flags(&id, ClockMode::Realtime, &flags, root.join(&id))?;
            Ok(spec
                .labelled(format!("N{n}/{hz}Hz/{m}"))
                .with_watchdog(REALTIME_WATCHDOG))
        })
        .collect()
}

fn us(ns: Option<f64>) -> String {
    ns.map_or_else(|| "—".to_string(), |v| format!("{:.1}", v / 1e3))
}

fn us_i(ns: Option<i64>) -> String {
    us(ns.map(|v| v as f64))
}

/// Part (a) printed: the errors of every flight, then its commands, saturation and compute
/// time, the actuator bounds per case and the unmet conditions.
fn print_part_a(flown: &[Flown]) -> String {
    let mut s = String::new();
    let bounds = flown
        .iter()
        .find_map(|f| f.data.as_ref().ok())
        .map(|d| d.scenario.actuator);
    let (alpha_bound, bounds_text) = match bounds {
        Some(a) => (
            a.alpha_max_deg.max(-a.alpha_min_deg),
            format!(
                "alpha [{}, {}] deg, beta [{}, {}] deg, rate {} deg/s",
                a.alpha_min_deg, a.alpha_max_deg, a.beta_min_deg, a.beta_max_deg, a.rate_max_dps
            ),
        ),
        None => (f64::NAN, "unknown (no flight completed)".to_string()),
    };
    let _ = writeln!(
        s,
        "(a) linear vs qp vs peg, lockstep (actuator bounds {bounds_text}); errors signed, achieved - target; peg is judged by the same gate"
    );
    error_rows(&mut s, flown);
    let beyond_column = flown
        .iter()
        .filter_map(|f| f.data.as_ref().ok())
        .any(|d| d.commands.nodes_beyond_bounds.is_some());
    command_rows(&mut s, flown, beyond_column);
    if !beyond_column {
        let _ = writeln!(
            s,
            "  *cycles over alpha bnd: a proxy, cycles whose largest commanded node angle (commands.csv max_node_deg, |alpha| or |beta|) exceeds the alpha bound {alpha_bound} deg: a lower bound of the cycles with a node beyond the bounds (beta nodes beyond 20 deg but under {alpha_bound} deg are not seen); the per-node count needs a commands.csv column nodes_beyond_bounds"
        );
    }
    let _ = writeln!(
        s,
        "  saturated: ticks.csv `saturated` summed x dt; compute: summary.json latency_ns.compute (lockstep flights flown in parallel share the cores); misses: plant.json (lockstep waits for every command: 0 by construction)"
    );
    bounds_lines(&mut s, flown, alpha_bound);
    unmet_section(&mut s, flown);
    s
}

/// Part (a)'s first table: the signed terminal errors and the verdict of every flight.
fn error_rows(s: &mut String, flown: &[Flown]) {
    let _ = writeln!(
        s,
        "  {:<20} {:<7} {:>10} {:>10} {:>10} {:>10} {:>11} {:>10} {:>10}  verdict",
        "case", "mode", "dh m", "dlon deg", "dlat deg", "dV m/s", "dgamma deg", "dchi deg", "dm kg"
    );
    for f in flown {
        let _ = write!(s, "  {:<20} {:<7}", first_of_case(flown, f), f.mode);
        match &f.data {
            Ok(d) => {
                let e = d.errors.as_ref();
                for (v, w) in [
                    (e.map(|e| e.dh_m), 10),
                    (e.map(|e| e.dlon_deg), 10),
                    (e.map(|e| e.dlat_deg), 10),
                    (e.map(|e| e.dV_mps), 10),
                    (e.map(|e| e.dgamma_deg), 11),
                    (e.map(|e| e.dchi_deg), 10),
                    (e.map(|e| e.dm_kg), 10),
                ] {
                    let _ = write!(s, " {:>w$}", sig_or_dash(v));
                }
                let _ = writeln!(s, "  {}", f.verdict());
            }
            Err(e) => {
                let _ = writeln!(s, " flight failed: {e}");
            }
        }
    }
}

/// Part (a)'s second table: commanded nodes, saturation, compute time and counters.
fn command_rows(s: &mut String, flown: &[Flown], beyond_column: bool) {
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "  {:<20} {:<7} {:>9} {:>7} {:>12} {:>10} {:>10} {:>10} {:>10} {:>7} {:>9} {:>11}",
        "case",
        "mode",
        "max node",
        "cycles",
        if beyond_column {
            "nodes beyond"
        } else {
            "cycles over"
        },
        "saturated",
        "compute",
        "compute",
        "compute",
        "misses",
        "fallbacks",
        "corrections"
    );
    let _ = writeln!(
        s,
        "  {:<20} {:<7} {:>9} {:>7} {:>12} {:>10} {:>10} {:>10} {:>10} {:>7} {:>9} {:>11}",
        "",
        "",
        "deg",
        "",
        if beyond_column {
            "bounds"
        } else {
            "alpha bnd*"
        },
        "s",
        "p50 us",
        "p99 us",
        "max us",
        "",
        "",
        ""
    );
    for f in flown {
        let _ = write!(s, "  {:<20} {:<7}", first_of_case(flown, f), f.mode);
        let Ok(d) = &f.data else {
            let _ = writeln!(s, " flight failed");
            continue;
        };
        let c = &d.commands;
        let beyond = match c.nodes_beyond_bounds {
            Some(n) => n.to_string(),
            None => c.cycles_over_alpha_bound.to_string(),
        };
        let _ = writeln!(
            s,
            " {:>9.1} {:>7} {:>12} {:>10.2} {:>10} {:>10} {:>10} {:>7} {:>9} {:>11}",
            c.max_node_deg,
            c.cycles,
            beyond,
            f.saturated_s().unwrap_or(f64::NAN),
            us(f.latency("compute", |l| l.p50)),
            us(f.latency("compute", |l| l.p99)),
            us(f.latency("compute", |l| l.max)),
            d.counts.deadline_misses,
            d.counts.fallbacks,
            d.counts.corrections
        );
    }
}

/// Whether the actuator bounds were active in each case (linear's largest node beyond the
/// alpha bound).
fn bounds_lines(s: &mut String, flown: &[Flown], alpha_bound: f64) {
    let _ = writeln!(s, "  Actuator bounds per case:");
    for c in &CASES {
        let of = |m: &str| {
            flown
                .iter()
                .find(|f| f.case == c.id && f.mode == m)
                .and_then(|f| f.data.as_ref().ok())
                .map(|d| d.commands.max_node_deg)
        };
        let (lin, qp) = (of("linear"), of("qp"));
        let mut verdict = match (lin, qp) {
            (Some(l), Some(q)) if l > alpha_bound => format!(
                "active: linear commands up to {l:.1} deg (beyond the {alpha_bound} deg bound), qp up to {q:.1} deg"
            ),
            (Some(l), Some(q)) => format!(
                "not active on alpha: linear commands at most {l:.1} deg, qp {q:.1} deg (within {alpha_bound} deg)"
            ),
            _ => "unknown (a flight failed)".to_string(),
        };
        if let Some(p) = of("peg") {
            let _ = write!(verdict, "; peg up to {p:.1} deg");
        }
        let _ = writeln!(s, "    {:<20} {:<58} {verdict}", c.id, c.what);
    }
}

/// Every flight's unmet conditions, with the reason of a primary miss.
fn unmet_section(s: &mut String, flown: &[Flown]) {
    let _ = writeln!(s, "  Unmet conditions (shared_types::verdict::judge):");
    for f in flown {
        match (&f.data, &f.judgement) {
            (Err(e), _) => {
                let _ = writeln!(s, "    {:<28} flight failed: {e}", f.id);
            }
            (Ok(_), None) => {
                let _ = writeln!(s, "    {:<28} not judged (no terminal errors)", f.id);
            }
            (Ok(_), Some(j)) if j.unmet.is_empty() => {
                let _ = writeln!(s, "    {:<28} met", f.id);
            }
            (Ok(_), Some(j)) => {
                s.push_str(&unmet_lines(&format!("    {:<28}", f.id), j));
                if let Some(r) = &j.flight_reason {
                    let _ = writeln!(s, "    {:<41} reason of the primary miss: {r}", "");
                }
                if let (Ok(d), Verdict::Missed) = (&f.data, j.verdict) {
                    let _ = writeln!(
                        s,
                        "    {:<41} (flight: {} corrections, {} fallbacks in {} cycles; fallback reasons {})",
                        "",
                        d.counts.corrections,
                        d.counts.fallbacks,
                        d.counts.guidance_cycles,
                        fallback_reasons(d)
                    );
                }
            }
        }
        if let Some(p) = &f.peg {
            let _ = writeln!(s, "    {:<41} {}", "", peg_targets_line(p));
        }
    }
}

/// The fallback reasons that occurred, `miss_grew 806`, from `summary.json`.
fn fallback_reasons(d: &FlightData) -> String {
    let list: Vec<String> = d
        .summary
        .counts
        .fallback_reasons
        .iter()
        .filter(|(_, v)| **v > 0)
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    if list.is_empty() {
        "none".to_string()
    } else {
        list.join(", ")
    }
}

/// The case name on the first of its rows, blank on the others.
fn first_of_case<'a>(flown: &'a [Flown], f: &'a Flown) -> &'a str {
    let first = flown.iter().position(|g| g.case == f.case);
    let me = flown.iter().position(|g| std::ptr::eq(g, f));
    if first == me { &f.case } else { "" }
}

fn print_sweep(flown: &[Flown]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n(b) real-time schedulability: plant {SWEEP_PLANT_HZ} Hz, deadline 1 tick ({} ms) after each guidance state, built-in kT-0.90 case, full flights one at a time",
        1000 / SWEEP_PLANT_HZ
    );
    let _ = writeln!(
        s,
        "  {:>3} {:>5} {:>3} {:<7} {:>6} {:>7} {:>9} {:>10} {:>10} {:>10} {:>10} {:>9}  flight",
        "N",
        "gd Hz",
        "G",
        "mode",
        "due",
        "missed",
        "miss rate",
        "compute",
        "slack",
        "slack",
        "slack",
        "dh m"
    );
    let _ = writeln!(
        s,
        "  {:>3} {:>5} {:>3} {:<7} {:>6} {:>7} {:>9} {:>10} {:>10} {:>10} {:>10} {:>9}",
        "", "", "", "", "", "", "", "p99 us", "p99 us", "p1 us", "min us", ""
    );
    for f in flown {
        let t = f.ticks();
        let status = match &f.data {
            Ok(d) if d.complete => format!("ok, {}", f.verdict()),
            Ok(_) => "incomplete".to_string(),
            Err(e) => format!("failed: {e}"),
        };
        let _ = writeln!(
            s,
            "  {:>3} {:>5} {:>3} {:<7} {:>6} {:>7} {:>9} {:>10} {:>10} {:>10} {:>10} {:>9}  {status}",
            f.nodes.unwrap_or(0),
            f.guidance_hz.unwrap_or(0),
            f.period_ticks.unwrap_or(0),
            f.mode,
            t.map_or("—".into(), |t| t.due.to_string()),
            t.map_or("—".into(), |t| t.missed.to_string()),
            f.miss_rate()
                .map_or("—".into(), |r| format!("{:.2} %", 100.0 * r)),
            us(f.latency("compute", |l| l.p99)),
            us(f.latency("deadline_slack", |l| l.p99)),
            us_i(t.and_then(|t| t.slack_p1_ns)),
            us_i(t.and_then(|t| t.slack_min_ns)),
            sig_or_dash(f.data.as_ref().ok().and_then(|d| d.errors.map(|e| e.dh_m))),
        );
    }
    let _ = writeln!(
        s,
        "  due/missed/slack p1/min: ticks.csv (due ticks: deadline 1 met or 2 missed; a negative slack is a miss); compute p99 and slack p99: summary.json latency_ns (slack p99 of the non-negative slacks)"
    );
    s
}

fn flight_json(f: &Flown) -> Value {
    let d = f.data.as_ref().ok();
    let t = f.ticks();
    let mut entry = json!({
        "id": f.id,
        "case": f.case,
        "mode": f.mode,
        "clock": shared_types::cli::clock_name(f.clock),
        "nodes": f.nodes.or(d.map(|d| d.scenario.guidance.nodes as u32)),
        "guidance_hz": f.guidance_hz,
        "period_ticks": f.period_ticks.or(d.map(|d| d.scenario.guidance.period_ticks)),
        "dir": f.run.as_ref().map(|r| r.dir.display().to_string()),
        "run_id": f.run.as_ref().map(|r| r.run_id.clone()),
        "flight_wall_s": f.run.as_ref().map(|r| r.wall_s),
        "flight_error": f.data.as_ref().err().map(ToString::to_string),
        "complete": d.map(|d| d.complete),
        "errors": d.and_then(|d| d.errors).map(|e| serde_json::to_value(e).unwrap_or(Value::Null)),
        "cutoff_s": d.and_then(|d| d.cutoff_s),
        "propellant_kg": d.and_then(|d| d.propellant_kg),
        "verdict": f.verdict(),
        "unmet": f.judgement.as_ref().map_or(json!([]), |j| json!(j.unmet)),
        "flight_reason": f.judgement.as_ref().and_then(|j| j.flight_reason.clone()),
        "commands": d.map(|d| d.commands),
        "ticks": t,
        "saturated_s": f.saturated_s(),
        "compute_ns": {
            "p50": f.latency("compute", |l| l.p50),
            "p99": f.latency("compute", |l| l.p99),
            "max": f.latency("compute", |l| l.max),
        },
        "deadline_slack_p99_ns": f.latency("deadline_slack", |l| l.p99),
        "deadline_misses": d.map(|d| d.counts.deadline_misses).or(t.map(|t| t.missed)),
        "due_deadlines": t.map(|t| t.due),
        "miss_rate": f.miss_rate(),
        "fallbacks": d.map(|d| d.counts.fallbacks),
        "corrections": d.map(|d| d.counts.corrections),
        "guidance_cycles": d.map(|d| d.counts.guidance_cycles),
    });
    if f.mode == "peg" {
        entry["peg_targets"] = json!(f.peg);
    }
    entry
}

fn write_outputs(
    out: &Path,
    part_a: &[Flown],
    sweep: Option<&[Flown]>,
    jobs: usize,
    started: Instant,
) -> Result<(), BatchError> {
    let json = json!({
        "command": "cosim compare",
        "out": out.display().to_string(),
        "jobs": jobs,
        "wall_s": started.elapsed().as_secs_f64(),
        "notes": {
            "part_a": "lockstep flights of harsh cases in linear and qp mode; cases: the built-in kT-0.90, the four harshest combined cases of Tables 6/7, alpha hard-over and lock-in-place from t = 20 s",
            "commands.cycles_over_alpha_bound": "cycles whose largest commanded node angle (commands.csv max_node_deg, either axis) exceeds the alpha bound: a proxy for the count of node values beyond the bounds (nodes_beyond_bounds, null until commands.csv has that column)",
            "saturated_s": "ticks.csv saturated summed, times the plant tick",
            "miss_rate": "deadline misses / due deadlines, from ticks.csv",
            "sweep": "real-time flights, one at a time, full flights of the built-in kT-0.90 case",
        },
        "cases": CASES.iter().map(|c| json!({"id": c.id, "what": c.what, "args": c.args})).collect::<Vec<_>>(),
        "part_a": part_a.iter().map(flight_json).collect::<Vec<_>>(),
        "sweep": sweep.map(|s| s.iter().map(flight_json).collect::<Vec<_>>()),
    });
    let text = serde_json::to_string_pretty(&json)? + "\n";
    write_file(out, "compare.json", &text)?;
    let mut csv = String::from(
        "part,id,case,mode,clock,nodes,guidance_hz,period_ticks,dh_m,dlon_deg,dlat_deg,dV_mps,dgamma_deg,dchi_deg,dm_kg,verdict,unmet,max_node_deg,cycles,cycles_over_alpha_bound,nodes_beyond_bounds,saturated_s,compute_p50_ns,compute_p99_ns,compute_max_ns,due_deadlines,deadline_misses,miss_rate,slack_p99_ns,slack_p1_ns,slack_min_ns,fallbacks,corrections,flight\n",
    );
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    let opt_u = |v: Option<u64>| v.map_or(String::new(), |x| x.to_string());
    let opt_i = |v: Option<i64>| v.map_or(String::new(), |x| x.to_string());
    for (part, flights) in [("a", part_a), ("b", sweep.unwrap_or(&[]))] {
        for f in flights {
            let d = f.data.as_ref().ok();
            let e = d.and_then(|d| d.errors);
            let t = f.ticks();
            let c = d.map(|d| d.commands);
            let cols = [
                part.to_string(),
                f.id.clone(),
                f.case.clone(),
                f.mode.to_string(),
                shared_types::cli::clock_name(f.clock).to_string(),
                f.nodes
                    .or(d.map(|d| d.scenario.guidance.nodes as u32))
                    .map_or(String::new(), |n| n.to_string()),
                f.guidance_hz.map_or(String::new(), |n| n.to_string()),
                f.period_ticks
                    .or(d.map(|d| d.scenario.guidance.period_ticks))
                    .map_or(String::new(), |n| n.to_string()),
            ];
            let rest = [
                f.verdict().to_string(),
                unmet_names(f.judgement.as_ref()),
                opt(c.map(|c| c.max_node_deg)),
                opt_u(c.map(|c| c.cycles)),
                opt_u(c.map(|c| c.cycles_over_alpha_bound)),
                opt_u(c.and_then(|c| c.nodes_beyond_bounds)),
                opt(f.saturated_s()),
                opt(f.latency("compute", |l| l.p50)),
                opt(f.latency("compute", |l| l.p99)),
                opt(f.latency("compute", |l| l.max)),
                opt_u(t.map(|t| t.due)),
                opt_u(d.map(|d| d.counts.deadline_misses).or(t.map(|t| t.missed))),
                opt(f.miss_rate()),
                opt(f.latency("deadline_slack", |l| l.p99)),
                opt_i(t.and_then(|t| t.slack_p1_ns)),
                opt_i(t.and_then(|t| t.slack_min_ns)),
                opt_u(d.map(|d| d.counts.fallbacks)),
                opt_u(d.map(|d| d.counts.corrections)),
                match &f.data {
                    Ok(d) if d.complete => "ok".to_string(),
                    Ok(_) => "incomplete".to_string(),
                    Err(_) => "failed".to_string(),
                },
            ];
            let cols: Vec<String> = cols.into_iter().chain(error_cells(e)).chain(rest).collect();
            csv.push_str(&cols.join(","));
            csv.push('\n');
        }
    }
    write_file(out, "compare.csv", &csv)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::RunCmd;
    use shared_types::messages::GuidanceMode;

    /// The plan `cosim run` makes of `cmd`.
    fn plan(cmd: RunCmd) -> crate::cli::Plan {
        cmd.resolve(runid::generate).unwrap()
    }

    #[test]
    fn a_case_flies_the_scenario_cosim_run_makes_of_its_flags() {
        let root = Path::new("c");
        let specs = part_a_specs(root).unwrap();
        assert_eq!(specs.len(), CASES.len() * MODES.len());
        let s = specs.iter().find(|s| s.id == "kT-0.55-kc-0.75-qp").unwrap();
        let want = plan(RunCmd {
            mode: Some(GuidanceMode::Qp),
            k_t: Some(0.55),
            kc: Some(0.75),
            name: Some("kT-0.55-kc-0.75-qp".into()),
            clock: Some(ClockMode::Lockstep),
            ..RunCmd::default()
        });
        assert_eq!(s.scenario, want.scenario);
        assert_eq!((s.mode, s.clock), (want.mode, ClockMode::Lockstep));
        assert_eq!(s.out_dir, root.join("kT-0.55-kc-0.75-qp"));
        assert_eq!(s.label, "kT-0.55-kc-0.75/qp");
        assert_eq!(s.watchdog, LOCKSTEP_WATCHDOG);
        let hard = specs
            .iter()
            .find(|s| s.id == "alpha-hard-over-20s-linear")
            .unwrap();
        let want = plan(RunCmd {
            mode: Some(GuidanceMode::Linear),
            k_t: Some(1.0),
            fault_alpha: Some(shared_types::scenario::ActuatorFault::HardOverMax),
            fault_start_s: Some(20.0),
            name: Some("alpha-hard-over-20s-linear".into()),
            ..RunCmd::default()
        });
        assert_eq!(hard.scenario, want.scenario);
    }

    #[test]
    fn a_sweep_point_flies_its_grid_values_in_real_time() {
        let specs = sweep_specs(Path::new("s")).unwrap();
        assert_eq!(specs.len(), sweep_grid().len());
        let s = specs.iter().find(|s| s.id == "n20-50hz-linear").unwrap();
        let want = plan(RunCmd {
            mode: Some(GuidanceMode::Linear),
            nodes: Some(20),
            rate_hz: Some(100),
            period_ticks: Some(2),
            deadline_ticks: Some(1),
            name: Some("n20-50hz-linear".into()),
            ..RunCmd::default()
        });
        assert_eq!(s.scenario, want.scenario);
        assert_eq!(s.scenario.guidance.nodes, 20);
        assert_eq!(s.clock, ClockMode::Realtime);
        assert_eq!(s.watchdog, REALTIME_WATCHDOG);
    }
}
