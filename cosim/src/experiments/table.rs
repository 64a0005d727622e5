//! `cosim table`: every case of the paper's Tables 4-7 flown unguided, linear, qp and with
//! the PEG baseline (108 real three-process flights in lockstep), and Table 8 from their
//! reference; our figures printed beside the paper's (`data/paper-tables.json`), with the
//! verdict of every guided flight and the reason of every unmet condition. A PEG flight is
//! judged by the same gate and, beside that verdict, against the conditions PEG aims at
//! ([`PegTargets`]).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use shared_types::records::ConvergenceRow;
use shared_types::scenario::ClockMode;

use crate::batch::runner::child_factory;
use crate::batch::{BatchError, ReadError, SpecError, Verdict};
use crate::batch::{
    FlightData, FlightRun, FlightSpec, Judgement, PegTargets, close_batch, error_cells,
    fly_collect, peg_targets_line, sig_or_dash, unmet_lines, unmet_names, write_file,
};
use crate::batch::{next_judged, peg_met_count};
use crate::cli::{TableCmd, jobs_or_cores};
use crate::experiments::faults::{self, FaultCase, FaultFlown};
use crate::experiments::paper::{self, PaperError, PaperRow, PaperTables};
use crate::plot::outputs::Plots;
use crate::run::runid;

/// The four ways every case is flown: open loop, the two PMPC modes and the PEG baseline.
pub const MODES: [&str; 4] = ["unguided", "linear", "qp", "peg"];
/// The mode of a brought guidance (`--guidance-exec`), flown beside [`MODES`] when given.
pub const BROUGHT: &str = "brought";
/// The PMPC modes, whose verdict counts the printed tables give as before.
const PMPC_MODES: [&str; 2] = ["linear", "qp"];
/// A lockstep flight taking longer than this is stopped.
const WATCHDOG: Duration = Duration::from_secs(180);
/// The folder (under `cases/`) of the extra nominal flight (kT = kc = 1, unguided) that the
/// trajectory plots draw beside each case, as the paper's Figs. 6-8 do.
const NOMINAL_ID: &str = "nominal-unguided";

/// Which of the paper's tables a case belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Family {
    /// Table 4: thrust scale kT.
    Thrust,
    /// Table 5: control effectiveness kc.
    Effectiveness,
    /// Tables 6 (guided) and 7 (unguided): both.
    Combined,
}

/// One case of the paper.
#[derive(Debug, Clone)]
struct Case {
    id: String,
    family: Family,
    k_t: f64,
    kc: f64,
}

impl Case {
    /// The paper table of this case flown in `mode`.
    fn table(&self, mode: &str) -> u8 {
        match (self.family, mode) {
            (Family::Thrust, _) => 4,
            (Family::Effectiveness, _) => 5,
            (Family::Combined, "unguided") => 7,
            (Family::Combined, _) => 6,
        }
    }

    /// The key column of the printed table.
    fn key(&self) -> String {
        match self.family {
            Family::Thrust => format!("{:.2}", self.k_t),
            Family::Effectiveness => format!("{:.2}", self.kc),
            Family::Combined => format!("{:.2}, {:.2}", self.kc, self.k_t),
        }
    }

    /// The paper's row for this case flown in `mode`.
    fn paper_row<'a>(&self, p: &'a PaperTables, mode: &str) -> Option<&'a PaperRow> {
        let guided = mode != "unguided";
        let rows = match (self.family, guided) {
            (Family::Thrust, false) => &p.table4_thrust.unguided,
            (Family::Thrust, true) => &p.table4_thrust.guided,
            (Family::Effectiveness, false) => &p.table5_control_effectiveness.unguided,
            (Family::Effectiveness, true) => &p.table5_control_effectiveness.guided,
            (Family::Combined, false) => &p.table7_combined_unguided,
            (Family::Combined, true) => &p.table6_combined_guided,
        };
        rows.iter().find(|r| match self.family {
            Family::Thrust => r.k_t == Some(self.k_t),
            Family::Effectiveness => r.kc == Some(self.kc),
            Family::Combined => r.k_t == Some(self.k_t) && r.kc == Some(self.kc),
        })
    }
}

/// The cases of Tables 4-7, from the paper's own rows.
fn paper_cases(p: &PaperTables) -> Result<Vec<Case>, PaperError> {
    let mut cases = Vec::new();
    let need = |v: Option<f64>, what: &'static str| v.ok_or(PaperError::NoFactor(what));
    for r in &p.table4_thrust.guided {
        let k_t = need(r.k_t, "Table 4")?;
        cases.push(Case {
            id: format!("kT-{k_t:.2}"),
            family: Family::Thrust,
            k_t,
            kc: 1.0,
        });
    }
    for r in &p.table5_control_effectiveness.guided {
        let kc = need(r.kc, "Table 5")?;
        cases.push(Case {
            id: format!("kc-{kc:.2}"),
            family: Family::Effectiveness,
            k_t: 1.0,
            kc,
        });
    }
    for r in &p.table6_combined_guided {
        let (k_t, kc) = (need(r.k_t, "Table 6")?, need(r.kc, "Table 6")?);
        cases.push(Case {
            id: format!("kT-{k_t:.2}-kc-{kc:.2}"),
            family: Family::Combined,
            k_t,
            kc,
        });
    }
    // Every case must have its paper row in both halves.
    for c in &cases {
        for mode in ["unguided", "linear"] {
            if c.paper_row(p, mode).is_none() {
                return Err(PaperError::NoRow {
                    table: c.table(mode),
                    half: if mode == "unguided" {
                        "unguided"
                    } else {
                        "guided"
                    },
                    case: c.id.clone(),
                });
            }
        }
    }
    Ok(cases)
}

/// A flown case in one mode, with what was read back.
struct Flown<'a> {
    case: &'a Case,
    mode: &'static str,
    run: Option<FlightRun>,
    data: Result<FlightData, ReadError>,
    judgement: Option<Judgement>,
    /// PEG flights: the conditions PEG aims at.
    peg: Option<PegTargets>,
    paper: Option<&'a PaperRow>,
}

impl Flown<'_> {
    fn id(&self) -> String {
        format!("{}-{}", self.case.id, self.mode)
    }

    fn guided(&self) -> bool {
        self.mode != "unguided"
    }

    fn verdict(&self) -> &str {
        match (&self.data, &self.judgement) {
            (Err(_), _) => Verdict::Failed.name(),
            (Ok(_), Some(j)) => j.verdict.name(),
            (Ok(_), None) => "",
        }
    }
}

/// `cosim table`.
pub fn table(cmd: &TableCmd) -> Result<u8, BatchError> {
    let started = Instant::now();
    let paper = paper::load()?;
    let cases = paper_cases(&paper)?;
    let out = cmd
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("table-{}", runid::timestamp_now())));
    crate::run::outdir::prepare(&out, cmd.overwrite)?;
    let jobs = jobs_or_cores(cmd.jobs);
    let faults = if cmd.no_faults {
        Vec::new()
    } else {
        faults::fault_cases(!cmd.no_perturbed_faults)
    };
    let brought = cmd.guidance_exec.as_deref();
    let modes = table_modes(brought);
    let runs = fly_table(&cases, &faults, &out, jobs, &modes, brought)?;
    let mut runs = runs.into_iter();
    let flown = read_flown(&cases, &mut runs, &paper, &modes);
    let fault_flown = faults::read_faults(&faults, &modes, &mut runs);

    let t8 = table8(&flown, &paper);
    let mut text = String::new();
    for t in [4u8, 5, 6, 7] {
        text.push_str(&print_table(t, &flown));
        text.push('\n');
    }
    text.push_str(&t8.text);
    if !fault_flown.is_empty() {
        text.push('\n');
        text.push_str(&faults::print_faults(&fault_flown));
    }
    print!("{text}");

    let mut json = table_json(
        &flown,
        &t8.json,
        &out,
        jobs,
        started.elapsed().as_secs_f64(),
    );
    json["faults"] = faults::faults_json(&fault_flown);
    write_table_files(&out, &json, &flown, &fault_flown)?;
    let nominal = nominal_dir(runs.next().flatten());
    table_plots(&out, &cases, &flown, nominal.as_deref()).report();
    let head = format!(
        "{} flights + Table 8{} in {:.1} s wall ({jobs} at a time)",
        flown.len() + fault_flown.len(),
        if fault_flown.is_empty() {
            ""
        } else {
            " + the fault section"
        },
        started.elapsed().as_secs_f64()
    );
    let failures = flown
        .iter()
        .map(|f| (f.id(), f.data.as_ref().err()))
        .chain(fault_flown.iter().map(|f| (f.id(), f.error())));
    let (json_path, csv_path, faults_path) = (
        out.join("table.json"),
        out.join("table.csv"),
        out.join("faults.csv"),
    );
    let mut wrote = vec![json_path.as_path(), csv_path.as_path()];
    if !fault_flown.is_empty() {
        wrote.push(faults_path.as_path());
    }
    Ok(close_batch(&head, &wrote, failures))
}

/// The modes of the table: [`MODES`], and [`BROUGHT`] when a program is given.
fn table_modes(brought: Option<&str>) -> Vec<&'static str> {
    let mut modes = MODES.to_vec();
    if brought.is_some() {
        modes.push(BROUGHT);
    }
    modes
}

/// The `cosim run` flags of `mode`: `--mode MODE`, or for [`BROUGHT`] `--guidance-exec
/// PROGRAM` (`brought` is the program's line; [`table_modes`] lists that mode only with
/// one).
pub fn mode_flags<'a>(mode: &'a str, brought: Option<&'a str>) -> [&'a str; 2] {
    match (mode, brought) {
        (BROUGHT, Some(line)) => ["--guidance-exec", line],
        _ => ["--mode", mode],
    }
}

/// The flights of `cosim table`: every case in every mode, every fault of the fault section
/// in every mode, then the nominal one; each the `cosim run` of its flags, in `root/<id>`.
fn table_specs(
    cases: &[Case],
    faults: &[FaultCase],
    root: &Path,
    modes: &[&'static str],
    brought: Option<&str>,
) -> Result<Vec<FlightSpec>, SpecError> {
    let flight = |id: String, label: String, flags: &[&str]| {
        FlightSpec::from_run_flags(&id, ClockMode::Lockstep, flags, root.join(&id))
            .map(|s| s.labelled(label).with_watchdog(WATCHDOG))
    };
    let mut specs = Vec::new();
    for c in cases {
        for &m in modes {
            let (k_t, kc) = (c.k_t.to_string(), c.kc.to_string());
            let [mode_flag, mode_value] = mode_flags(m, brought);
            specs.push(flight(
                format!("{}-{m}", c.id),
                format!("{}/{m}", c.id),
                &[mode_flag, mode_value, "--kT", &k_t, "--kc", &kc],
            )?);
        }
    }
    specs.extend(faults::fault_specs(faults, modes, flight, brought)?);
    specs.push(flight(
        NOMINAL_ID.to_string(),
        "nominal/unguided".to_string(),
        &["--mode", "unguided", "--kT", "1", "--kc", "1"],
    )?);
    Ok(specs)
}

/// Flies every flight of the table, `jobs` at a time, into `<out>/cases`; the exit code when
/// the batch could not run or a signal stopped it.
fn fly_table(
    cases: &[Case],
    faults: &[FaultCase],
    out: &Path,
    jobs: usize,
    modes: &[&'static str],
    brought: Option<&str>,
) -> Result<Vec<Option<FlightRun>>, BatchError> {
    let specs = table_specs(cases, faults, &out.join("cases"), modes, brought)?;
    let run_base = runid::generate();
    eprintln!(
        "cosim table: {} flights (Tables 4-7{} x {}; lockstep) and the nominal one for the plots, {jobs} at a time, into {} (run ids {}-0..{})",
        specs.len() - 1,
        if faults.is_empty() {
            ""
        } else {
            " and the fault section"
        },
        modes.join(", "),
        out.join("cases").display(),
        run_base.as_str(),
        specs.len() - 1
    );
    let factory = child_factory(run_base.as_str())?;
    let (runs, end) = fly_collect(&specs, jobs, "flights", &factory);
    if let Some(signal) = end.signal {
        return Err(BatchError::Interrupted {
            signal,
            flown: end.flown,
            total: specs.len(),
            what: "flights flown; table not written",
        });
    }
    Ok(runs)
}

/// Reads back and judges every case flight, in the order [`table_specs`] flew them (the
/// nominal flight is left in `runs`).
fn read_flown<'a>(
    cases: &'a [Case],
    runs: &mut impl Iterator<Item = Option<FlightRun>>,
    paper: &'a PaperTables,
    modes: &[&'static str],
) -> Vec<Flown<'a>> {
    let mut flown: Vec<Flown> = Vec::new();
    for c in cases {
        for &m in modes {
            let (run, judged) = next_judged(runs, m);
            flown.push(Flown {
                case: c,
                mode: m,
                run,
                data: judged.data,
                judgement: judged.judgement,
                peg: judged.peg,
                paper: c.paper_row(paper, m),
            });
        }
    }
    flown
}

/// Writes `table.json`, `table.csv` and (with the fault section) `faults.csv` into `out`.
fn write_table_files(
    out: &Path,
    json: &Value,
    flown: &[Flown],
    faults: &[FaultFlown],
) -> Result<(), BatchError> {
    let j = serde_json::to_string_pretty(json)?;
    write_file(out, "table.json", &(j + "\n"))?;
    if !faults.is_empty() {
        write_file(out, "faults.csv", &faults::faults_csv(faults))?;
    }
    Ok(write_file(out, "table.csv", &table_csv(flown))?)
}

/// The nominal flight's folder, or a warning that the trajectory plots lack it.
fn nominal_dir(run: Option<FlightRun>) -> Option<PathBuf> {
    let why = match run {
        Some(r) => match r.failure() {
            None => return Some(r.dir),
            Some(why) => format!("failed ({why})"),
        },
        None => "was not flown".to_string(),
    };
    eprintln!("cosim: warning: the nominal flight {why}; the trajectory plots lack it");
    None
}

/// The plots of `cosim table` into `<out>/plots`: one trajectory chart per case (nominal,
/// unguided, linear, qp: the paper's Figs. 6-8, and PEG), the reference's convergence from
/// a zero guess (Figs. 9-10, Table 8) and the latency curves of the built-in case in every
/// guided mode.
/// No slack histogram: in lockstep every deadline is met by construction (slack 0).
fn table_plots(out: &Path, cases: &[Case], flown: &[Flown], nominal: Option<&Path>) -> Plots {
    let mut p = Plots::new(out);
    let dir_of = |case: &Case, mode: &str| {
        flown
            .iter()
            .find(|f| f.case.id == case.id && f.mode == mode)
            .and_then(|f| f.run.as_ref())
            .map(|r| r.dir.clone())
    };
    for c in cases {
        let mut series: Vec<(String, PathBuf)> = Vec::new();
        if let Some(d) = nominal {
            series.push((
                "nominal (kT 1.00, kc 1.00, unguided)".to_string(),
                d.to_path_buf(),
            ));
        }
        let factors = format!("kT {:.2}, kc {:.2}", c.k_t, c.kc);
        for (mode, label) in [
            ("unguided", format!("unguided ({factors})")),
            ("linear", format!("guided, linear PMPC ({factors})")),
            ("qp", format!("guided, QP PMPC ({factors})")),
            ("peg", format!("guided, PEG ({factors})")),
        ] {
            if let Some(d) = dir_of(c, mode) {
                series.push((label, d));
            }
        }
        p.trajectories(
            &format!("trajectory-{}.svg", c.id),
            &series,
            &format!(
                "Table {}, {factors}: nominal vs unguided vs guided, PMPC and PEG (lockstep)",
                c.table("linear")
            ),
        );
    }
    let reference = nominal
        .map(Path::to_path_buf)
        .or_else(|| cases.first().and_then(|c| dir_of(c, "linear")));
    if let Some(d) = reference {
        p.convergence(
            "convergence.svg",
            &d,
            "Table 8: nominal reference, convergence from a zero control guess",
        );
    }
    if let Some(c) = cases.iter().find(|c| c.id == "kT-0.90") {
        let series: Vec<(String, PathBuf)> = ["linear", "qp", "peg"]
            .iter()
            .filter_map(|m| dir_of(c, m).map(|d| (m.to_string(), d)))
            .collect();
        p.latency(
            "latency.svg",
            &series,
            "Guidance latency, kT 0.90, lockstep (compute is real; the hand-off is lockstep's)",
        );
    }
    p
}

const COLUMNS: [&str; 6] = [
    "|dh| m",
    "|dlon| deg",
    "|dlat| deg",
    "|dV| m/s",
    "|dgamma| deg",
    "|dm| kg",
];

/// The title, key column and modes of one of the paper's Tables 4-7.
fn table_layout(t: u8) -> (&'static str, &'static str, &'static [&'static str]) {
    match t {
        4 => (
            "Table 4: thrust perturbation kT",
            "kT",
            &["unguided", "linear", "qp", "peg", BROUGHT],
        ),
        5 => (
            "Table 5: control effectiveness kc",
            "kc",
            &["unguided", "linear", "qp", "peg", BROUGHT],
        ),
        6 => (
            "Table 6: combined perturbations, guided",
            "kc, kT",
            &["linear", "qp", "peg", BROUGHT],
        ),
        _ => (
            "Table 7: combined perturbations, unguided",
            "kc, kT",
            &["unguided"],
        ),
    }
}

/// One printed table in the paper's layout: rows = cases; for each case the paper's row and
/// ours, per mode.
fn print_table(t: u8, flown: &[Flown]) -> String {
    let (title, key, modes) = table_layout(t);
    let rows: Vec<&Flown> = flown
        .iter()
        .filter(|f| f.case.table(f.mode) == t && modes.contains(&f.mode))
        .collect();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{title} (paper: |final error|, data/paper-tables.json; ours: signed, achieved - target; — = not in the paper)"
    );
    let _ = write!(s, "  {key:<11} {:<15}", "row");
    for c in COLUMNS {
        let _ = write!(s, " {c:>12}");
    }
    let _ = writeln!(s, "  verdict");
    let mut last_case = "";
    for f in &rows {
        let first = last_case != f.case.id;
        last_case = &f.case.id;
        let key = if first { f.case.key() } else { String::new() };
        // The paper's row before the first of our modes it is compared with.
        let paper_before = f.mode == "unguided" || (f.mode == "linear");
        if paper_before {
            paper_line(&mut s, &key, f);
        }
        let key = if paper_before { String::new() } else { key };
        ours_line(&mut s, &key, f);
    }
    let guided: Vec<&Flown> = rows.into_iter().filter(|f| f.guided()).collect();
    if !guided.is_empty() {
        verdict_lines(&mut s, key, &guided);
    }
    s
}

/// The paper's row of a case, in the printed table.
fn paper_line(s: &mut String, key: &str, f: &Flown) {
    let label = if f.guided() {
        "paper guided"
    } else {
        "paper unguided"
    };
    let _ = write!(s, "  {key:<11} {label:<15}");
    match f.paper {
        Some(p) => {
            for c in p.cells() {
                let _ = write!(s, " {:>12}", paper::cell(c));
            }
        }
        None => {
            let _ = write!(s, " {:>12}", "(no row)");
        }
    }
    let _ = writeln!(s);
}

/// Our row of a case flown in one mode, in the printed table.
fn ours_line(s: &mut String, key: &str, f: &Flown) {
    let _ = write!(s, "  {key:<11} {:<15}", format!("ours {}", f.mode));
    match &f.data {
        Ok(d) => {
            let e = d.errors.as_ref();
            for v in [
                e.map(|e| e.dh_m),
                e.map(|e| e.dlon_deg),
                e.map(|e| e.dlat_deg),
                e.map(|e| e.dV_mps),
                e.map(|e| e.dgamma_deg),
                e.map(|e| e.dm_kg),
            ] {
                let _ = write!(s, " {:>12}", sig_or_dash(v));
            }
            if f.guided() {
                let _ = write!(s, "  {}", f.verdict());
            }
        }
        Err(e) => {
            let _ = write!(s, " flight failed: {e}");
        }
    }
    let _ = writeln!(s);
}

/// The verdict of every guided flight of a table, with the reasons of the unmet conditions,
/// and the count of each verdict.
fn verdict_lines(s: &mut String, key: &str, guided: &[&Flown]) {
    let _ = writeln!(
        s,
        "  Verdicts of the guided flights (shared_types::verdict::judge; met = every primary and secondary condition within tolerance):"
    );
    for f in guided {
        let head = format!("    {} {:<11} {:<6}", key, f.case.key(), f.mode);
        match (&f.data, &f.judgement) {
            (Err(e), _) => {
                let _ = writeln!(s, "{head} flight failed: {e}");
            }
            (Ok(_), None) => {
                let _ = writeln!(s, "{head} not judged: no terminal errors in summary.json");
            }
            (Ok(_), Some(j)) if j.unmet.is_empty() => {
                let _ = writeln!(s, "{head} met");
            }
            (Ok(d), Some(j)) => missed_lines(s, &head, d, j),
        }
        if let Some(p) = &f.peg {
            let indent = head.chars().count() + 13;
            let _ = writeln!(s, "{:indent$} {}", "", peg_targets_line(p));
        }
    }
    let pmpc: Vec<&&Flown> = guided
        .iter()
        .filter(|f| PMPC_MODES.contains(&f.mode))
        .collect();
    let _ = writeln!(s, "  Guided flights: {}", verdict_counts(&pmpc));
    let peg: Vec<&&Flown> = guided.iter().filter(|f| f.mode == "peg").collect();
    if !peg.is_empty() {
        let _ = writeln!(
            s,
            "  PEG flights (not counted above; same gate): {}; {}",
            verdict_counts(&peg),
            peg_met_count(peg.iter().map(|f| f.peg.as_ref()))
        );
    }
    let brought: Vec<&&Flown> = guided.iter().filter(|f| f.mode == BROUGHT).collect();
    if !brought.is_empty() {
        let _ = writeln!(
            s,
            "  Brought guidance flights (--guidance-exec; not counted above; same gate): {}",
            verdict_counts(&brought)
        );
    }
}

/// The unmet conditions of a judged flight and the reason of its primary miss (or, when none
/// is known, what the flight did).
fn missed_lines(s: &mut String, head: &str, d: &FlightData, j: &Judgement) {
    let indent = head.chars().count() + 13;
    s.push_str(&unmet_lines(head, j));
    if let Some(r) = &j.flight_reason {
        let _ = writeln!(s, "{:indent$} reason of the primary miss: {r}", "");
    } else if j.verdict == Verdict::Missed {
        let a = &d.scenario.actuator;
        let _ = writeln!(
            s,
            "{:indent$} (no reason known for the primary miss; flight: {} corrections, {} fallbacks in {} cycles, largest commanded node {:.1} deg against the alpha bound {} deg)",
            "",
            d.counts.corrections,
            d.counts.fallbacks,
            d.counts.guidance_cycles,
            d.commands.max_node_deg,
            a.alpha_max_deg.max(-a.alpha_min_deg)
        );
    }
}

/// Table 8, printed and as JSON.
struct Table8 {
    text: String,
    json: Value,
}

/// Table 8 from the flights' `reference.json` (every run computes the reference from a zero
/// guess; they must all agree).
fn table8(flown: &[Flown], paper: &PaperTables) -> Table8 {
    let with: Vec<(&Flown, &Vec<ConvergenceRow>)> = flown
        .iter()
        .filter_map(|f| Some((f, f.data.as_ref().ok()?.convergence.as_ref()?)))
        .collect();
    let mut s = String::new();
    let Some(&(_, first)) = with.first() else {
        let _ = writeln!(
            s,
            "Table 8: no flight wrote a reference.json with convergence rows"
        );
        return Table8 {
            text: s,
            json: json!({ "ours": null, "paper": paper.table8_zero_initial_guess }),
        };
    };
    let differing: Vec<String> = with
        .iter()
        .filter(|(_, c)| *c != first)
        .map(|(f, _)| f.id())
        .collect();
    let rows = first.clone();
    let ours_within = rows.iter().position(|r| r.dh_m.abs() < 1.0);
    let paper_within = paper.table8_zero_initial_guess.iter().position(|r| {
        r.state
            .dh_m
            .as_ref()
            .and_then(Value::as_f64)
            .is_some_and(|h| h.abs() < 1.0)
    });
    let same = if differing.is_empty() {
        format!("identical in all {} flights", with.len())
    } else {
        format!(
            "DIFFERENT in {} of {} flights: {}",
            differing.len(),
            with.len(),
            differing.join(", ")
        )
    };
    let _ = writeln!(
        s,
        "Table 8: convergence of the reference from a zero initial guess (signed errors; ours from reference.json, {same})"
    );
    convergence_rows(&mut s, &rows, paper);
    let fmt_within = |w: Option<usize>| w.map_or("never".to_string(), |k| format!("{k}"));
    let _ = writeln!(
        s,
        "  |dh| < 1 m after {} corrections (paper: {})",
        fmt_within(ours_within),
        fmt_within(paper_within)
    );
    Table8 {
        text: s,
        json: json!({
            "source": "reference.json convergence rows (every flight computes the reference from a zero guess)",
            "flights_compared": with.len(),
            "identical_in_all_flights": differing.is_empty(),
            "differing_flights": differing,
            "corrections_to_dh_below_1m": ours_within,
            "paper_corrections_to_dh_below_1m": paper_within,
            "ours": rows,
            "paper": paper.table8_zero_initial_guess,
        }),
    }
}

/// Table 8's column heads and rows: the paper's and ours interleaved for the first rows, then
/// our last correction.
fn convergence_rows(s: &mut String, rows: &[ConvergenceRow], paper: &PaperTables) {
    let _ = write!(s, "  {:<26}", "row");
    for c in [
        "dh m",
        "dlon deg",
        "dlat deg",
        "dV m/s",
        "dgamma deg",
        "dchi deg",
        "tf s",
    ] {
        let _ = write!(s, " {c:>12}");
    }
    let _ = writeln!(s);
    let shown = rows.len().min(4).max(paper.table8_zero_initial_guess.len());
    for k in 0..shown {
        if let Some(p) = paper.table8_zero_initial_guess.get(k) {
            let _ = write!(s, "  {:<26}", format!("paper {}", p.profile));
            for c in p.state.cells() {
                let _ = write!(s, " {:>12}", paper::cell(c));
            }
            let _ = writeln!(s, " {:>12} {:>12}", "—", "—");
        }
        if let Some(r) = rows.get(k) {
            ours_convergence_line(s, k, r, k + 1 == rows.len());
        }
    }
    if rows.len() > shown {
        let k = rows.len() - 1;
        if rows.len() > shown + 1 {
            let _ = writeln!(
                s,
                "  ({} more corrections in table.json)",
                rows.len() - shown - 1
            );
        }
        ours_convergence_line(s, k, &rows[k], true);
    }
}

/// Our convergence row `k` (0: the initial guess) of Table 8.
fn ours_convergence_line(s: &mut String, k: usize, r: &ConvergenceRow, last: bool) {
    let name = match k {
        0 => "ours initial guess".to_string(),
        _ if last => format!("ours correction {k} (last)"),
        _ => format!("ours correction {k}"),
    };
    let _ = write!(s, "  {name:<26}");
    for v in [
        r.dh_m,
        r.dlon_deg,
        r.dlat_deg,
        r.dV_mps,
        r.dgamma_deg,
        r.dchi_deg,
    ] {
        let _ = write!(s, " {:>12}", sig_or_dash(Some(v)));
    }
    let _ = writeln!(s, " {:>12}", format!("{:.4}", r.tf_s));
}

fn errors_json(d: &FlightData) -> Value {
    d.errors.as_ref().map_or(Value::Null, |e| {
        serde_json::to_value(e).unwrap_or(Value::Null)
    })
}

fn table_json(flown: &[Flown], t8: &Value, out: &Path, jobs: usize, wall_s: f64) -> Value {
    let cases: Vec<Value> = flown
        .iter()
        .map(|f| {
            let d = f.data.as_ref().ok();
            let mut entry = json!({
                "id": f.id(),
                "table": f.case.table(f.mode),
                "kT": f.case.k_t,
                "kc": f.case.kc,
                "mode": f.mode,
                "dir": f.run.as_ref().map(|r| r.dir.display().to_string()),
                "run_id": f.run.as_ref().map(|r| r.run_id.clone()),
                "flight_wall_s": f.run.as_ref().map(|r| r.wall_s),
                "flight_error": f.data.as_ref().err().map(ToString::to_string),
                "complete": d.map(|d| d.complete),
                "errors": d.map_or(Value::Null, errors_json),
                "cutoff_s": d.and_then(|d| d.cutoff_s),
                "final_mass_kg": d.and_then(|d| d.final_mass_kg),
                "propellant_kg": d.and_then(|d| d.propellant_kg),
                "corrections": d.map(|d| d.counts.corrections),
                "fallbacks": d.map(|d| d.counts.fallbacks),
                "gate_skips": d.map(|d| d.counts.gate_skips),
                "deadline_misses": d.map(|d| d.counts.deadline_misses),
                "guidance_cycles": d.map(|d| d.counts.guidance_cycles),
                "max_node_deg": d.map(|d| d.commands.max_node_deg),
                "nodes_beyond_bounds": d.and_then(|d| d.commands.nodes_beyond_bounds),
                "cycles_at_bounds": d.and_then(|d| d.commands.cycles_at_bounds),
                "verdict": match f.verdict() { "" => Value::Null, v => json!(v) },
                "unmet": f.judgement.as_ref().map_or(json!([]), |j| json!(j.unmet)),
                "flight_reason": f.judgement.as_ref().and_then(|j| j.flight_reason.clone()),
                "paper": f.paper,
            });
            if f.mode == "peg" {
                entry["peg_targets"] = json!(f.peg);
            }
            entry
        })
        .collect();
    json!({
        "command": "cosim table",
        "out": out.display().to_string(),
        "jobs": jobs,
        "wall_s": wall_s,
        "notes": {
            "errors": "signed, achieved - target (the computed nominal reference's end state), m, deg, m/s, kg",
            "paper": "the paper's |final errors| for the row, from data/paper-tables.json (null: illegible or no such column)",
            "verdict": "guided flights only (null for unguided): met = every primary and secondary condition within tolerance; primary met = a secondary one missed; missed = a primary one missed; failed = the flight did not complete",
            "peg_targets": "peg flights only: the conditions PEG aims at (cut-off radius, speed, flight-path angle and the orbit plane; downrange free, so no latitude or heading of its own): h, V, gamma within the gate's tolerances, the angle between the cut-off and the target orbit planes within the gate's heading tolerance; the verdict of a peg flight is the same gate's as every guided flight's",
            "propellant_kg": "initial mass (scenario) minus the mass at cut-off",
            "table": "4 thrust, 5 effectiveness, 6 combined guided, 7 combined unguided",
        },
        "cases": cases,
        "table8": t8,
    })
}

fn table_csv(flown: &[Flown]) -> String {
    let mut s = String::from(
        "table,case,kT,kc,mode,dh_m,dlon_deg,dlat_deg,dV_mps,dgamma_deg,dchi_deg,dm_kg,cutoff_s,propellant_kg,corrections,fallbacks,gate_skips,deadline_misses,verdict,unmet,paper_dh_m,paper_dlon_deg,paper_dlat_deg,paper_dV_mps,paper_dgamma_deg,paper_dm_kg\n",
    );
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    for f in flown {
        let d = f.data.as_ref().ok();
        let e = d.and_then(|d| d.errors);
        let count = |g: fn(&FlightData) -> u64| d.map_or(String::new(), |d| g(d).to_string());
        let mut cols: Vec<String> = vec![
            f.case.table(f.mode).to_string(),
            f.case.id.clone(),
            f.case.k_t.to_string(),
            f.case.kc.to_string(),
            f.mode.to_string(),
        ];
        cols.extend(error_cells(e));
        cols.extend([
            opt(d.and_then(|d| d.cutoff_s)),
            opt(d.and_then(|d| d.propellant_kg)),
            count(|d| d.counts.corrections),
            count(|d| d.counts.fallbacks),
            count(|d| d.counts.gate_skips),
            count(|d| d.counts.deadline_misses),
            f.verdict().to_string(),
            unmet_names(f.judgement.as_ref()),
        ]);
        for c in f.paper.map(PaperRow::cells).into_iter().flatten() {
            cols.push(match c {
                None | Some(Value::Null) => String::new(),
                Some(v) => paper::cell(&Some(v.clone())),
            });
        }
        cols.resize(26, String::new());
        s.push_str(&cols.join(","));
        s.push('\n');
    }
    s
}

/// `3 met, 20 primary met, 4 missed, 0 failed (of 27)`: the verdicts of `flights`.
fn verdict_counts(flights: &[&&Flown]) -> String {
    let count = |v: Verdict| flights.iter().filter(|f| f.verdict() == v.name()).count();
    format!(
        "{} met, {} primary met, {} missed, {} failed (of {})",
        count(Verdict::Met),
        count(Verdict::PrimaryMet),
        count(Verdict::Missed),
        count(Verdict::Failed),
        flights.len()
    )
}
