//! `cosim table` end to end: the 108 real three-process lockstep flights of the paper's
//! Tables 4-7 (unguided, linear, qp, peg) and Table 8 from their reference, checked against
//! the paper's own figures in `data/paper-tables.json`, and the 96 of its fault section; and
//! the lockstep part of `cosim compare` (linear against qp with the actuator bounds, and
//! PEG).
//!
//! The binaries come from [`tests::bins`], which builds them (once per test process) from
//! the current sources into this executable's target folder.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use serde_json::Value;
use shared_types::service::{cleanup_run, validate_run_id};
use tests::bins::bin;
use tests::scratch::run_piped;

/// `cosim table --jobs 2` (205 flights) took 166 s on the two cores at a load average of
/// about 9 (the 154 flights before PEG: 45 s on a quiet machine); it is stopped after this.
const LIMIT: Duration = Duration::from_secs(300);

/// A scratch folder: on drop (also when the test fails) the iceoryx2 files of every run
/// whose id a case folder recorded are cleaned up (each `cosim run` cleans its own; this
/// catches a run killed half-way) and the folder is removed.
struct Scratch {
    dir: PathBuf,
}

impl Scratch {
    fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("cosim-it-{}-{tag}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        Scratch { dir }
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        for command in ["table", "compare"] {
            let cases = self.dir.join(command).join("cases");
            for entry in fs::read_dir(&cases).into_iter().flatten().flatten() {
                let Ok(id) = fs::read_to_string(entry.path().join("run-id")) else {
                    continue;
                };
                if let Ok(run) = validate_run_id(id.trim()) {
                    let _ = cleanup_run(&run);
                }
            }
        }
        let _ = fs::remove_dir_all(&self.dir);
    }
}

/// Runs `exe args` with piped output, stopped after `limit` (the test fails then): (exit
/// code, stdout, stderr).
fn run(exe: &Path, args: &[&str], limit: Duration) -> (Option<i32>, String, String) {
    let mut cmd = Command::new(exe);
    cmd.args(args);
    let d = run_piped(&mut cmd, &format!("cosim {args:?}"), limit, |_| {});
    (d.status.code(), d.stdout, d.stderr)
}

/// What a batch subcommand of cosim (`table`, `compare`) left: its output folder (in a scratch
/// folder removed on drop), stdout and stderr.
struct Batch {
    _scratch: Scratch,
    out: PathBuf,
    stdout: String,
    stderr: String,
}

impl Batch {
    /// Runs `cosim <command> <flags> --jobs 2 --out <scratch>/<command>` and asserts that it
    /// succeeded.
    fn fly(command: &str, flags: &[&str]) -> Batch {
        let scratch = Scratch::new(command);
        let out = scratch.dir.join(command);
        let out_s = out.to_str().unwrap().to_string();
        let args: Vec<&str> = [command]
            .iter()
            .chain(flags)
            .copied()
            .chain(["--jobs", "2", "--out", &out_s])
            .collect();
        let started = Instant::now();
        let (code, stdout, stderr) = run(&bin("cosim"), &args, LIMIT);
        let b = Batch {
            _scratch: scratch,
            out,
            stdout,
            stderr,
        };
        let took = started.elapsed();
        assert_eq!(
            code,
            Some(0),
            "cosim {command} failed after {took:?}\n{}",
            b.show()
        );
        b
    }

    /// Both outputs, for a failure message.
    fn show(&self) -> String {
        format!("--- stdout\n{}\n--- stderr\n{}", self.stdout, self.stderr)
    }
}

/// Redirected output gets plain progress lines (`<title>: 3/81 kT-0.90/qp done, ...`), never
/// a `\r` redraw: at least one such line, and no `\r` anywhere.
fn assert_plain_progress(stderr: &str, title: &str, total: usize) {
    assert!(
        !stderr.contains('\r'),
        "a \\r in the redirected stderr:\n{stderr:?}"
    );
    let (start, of_total) = (format!("{title}: "), format!("/{total} "));
    let lines = stderr
        .lines()
        .filter(|l| l.starts_with(&start) && l.contains(&of_total) && l.contains(" done, "))
        .count();
    assert!(lines >= 1, "no progress line in the stderr:\n{stderr}");
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// The (least, largest) flown alpha and beta of a `trajectory.csv`, deg.
fn max_deflections(path: &Path) -> ((f64, f64), (f64, f64)) {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("{}: no column {name}", path.display()))
    };
    let (ia, ib) = (col("alpha_deg"), col("beta_deg"));
    let mut a = (f64::INFINITY, f64::NEG_INFINITY);
    let mut b = a;
    let mut rows = 0;
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let v = |i: usize| -> f64 {
            cells[i]
                .parse()
                .unwrap_or_else(|e| panic!("{}: {line}: {e}", path.display()))
        };
        a = (a.0.min(v(ia)), a.1.max(v(ia)));
        b = (b.0.min(v(ib)), b.1.max(v(ib)));
        rows += 1;
    }
    assert!(rows > 100, "{}: {rows} rows", path.display());
    (a, b)
}

#[test]
fn table_flies_every_paper_case_and_prints_the_papers_figures_beside_ours() {
    let _slot = tests::cpu::lockstep_slot();
    // The faults flown with perturbations (256 more flights) are left out here: the
    // IPC-free family flies them (`fault_perturbations.rs`).
    let b = Batch::fly("table", &["--no-perturbed-faults"]);
    let (out, stdout, stderr) = (&b.out, &b.stdout, &b.stderr);
    let show = || b.show();
    // 108 case flights, 96 fault flights and the nominal one for the plots.
    assert_plain_progress(stderr, "flights", 205);

    let table: Value =
        serde_json::from_str(&fs::read_to_string(out.join("table.json")).unwrap()).unwrap();
    let cases = table["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 108, "108 case-mode entries");
    for mode in ["unguided", "linear", "qp", "peg"] {
        let n = cases.iter().filter(|c| c["mode"] == mode).count();
        assert_eq!(n, 27, "{mode} flights");
    }
    for c in cases {
        assert!(c["errors"].is_object(), "{}: no terminal errors", c["id"]);
        assert!(c["propellant_kg"].as_f64().unwrap() > 0.0, "{}", c["id"]);
    }
    let csv = fs::read_to_string(out.join("table.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        1 + 108,
        "table.csv: header + one row per case x mode"
    );

    // Every guided flight meets at least its primary conditions (the QP bounds the
    // deflection `kc_est u` it will fly, so the four (kc, kT) = (0.55 | 0.75, 0.55 | 0.75)
    // flights the bounded command missed by km now meet them), and every QP flight meets what
    // its linear flight meets; the QP never commands a node whose estimated deflection is
    // beyond a bound. All failures are collected, with their numbers, before asserting.
    let guided = |c: &&Value| c["mode"] == "linear" || c["mode"] == "qp";
    let mut failures = Vec::new();
    let rank = |v: &str| match v {
        "met" => 2,
        "primary met" => 1,
        _ => 0,
    };
    for c in cases.iter().filter(|c| c["mode"] == "qp") {
        let id = c["id"].as_str().unwrap();
        let linear_id = id.replace("-qp", "-linear");
        let linear = cases.iter().find(|l| l["id"] == linear_id.as_str());
        let lv = linear.and_then(|l| l["verdict"].as_str()).unwrap_or("none");
        let qv = c["verdict"].as_str().unwrap_or("none");
        if rank(qv) < rank(lv) {
            failures.push(format!(
                "{id}: QP verdict {qv} below the linear flight's {lv}"
            ));
        }
    }
    for id in [
        "kT-0.55-kc-0.55-qp",
        "kT-0.55-kc-0.75-qp",
        "kT-0.75-kc-0.55-qp",
        "kT-0.75-kc-0.75-qp",
    ] {
        let c = cases.iter().find(|c| c["id"] == id);
        assert!(c.is_some(), "no case {id}");
    }
    // No flown deflection ever exceeds a bound (the plant's actuator chain, start-up
    // included: the first ticks fly the start-up command through the chain, not bare),
    // in any flight, guided or not.
    for c in cases {
        deflections_within_bounds(out, c, &mut failures);
    }
    for c in cases.iter().filter(guided) {
        let verdict = c["verdict"].as_str().unwrap_or("none");
        if c["mode"] == "qp" && c["nodes_beyond_bounds"].as_u64() != Some(0) {
            failures.push(format!(
                "{}: the QP commanded {} node values beyond the bounds",
                c["id"].as_str().unwrap(),
                c["nodes_beyond_bounds"]
            ));
        }
        if verdict != "met" && verdict != "primary met" {
            let unmet: Vec<String> = c["unmet"]
                .as_array()
                .unwrap()
                .iter()
                .map(|o| {
                    format!(
                        "{} ({}) miss {} tolerance {}",
                        o["condition"].as_str().unwrap(),
                        o["priority"].as_str().unwrap(),
                        o["miss"],
                        o["tolerance"]
                    )
                })
                .collect();
            failures.push(format!(
                "{}: verdict {verdict}: {}",
                c["id"].as_str().unwrap(),
                unmet.join("; ")
            ));
        }
        // With thrust at or above nominal nothing physical stops the longitude: every such
        // flight meets all six conditions, in both modes (Table 4's kT > 1 and all of Table
        // 5's effectiveness cases; the kT < 1 ones meet their primary conditions, above).
        if f(&c["kT"]) >= 1.0 && verdict != "met" {
            failures.push(format!(
                "{}: kT >= 1 and verdict {verdict}: {}",
                c["id"].as_str().unwrap(),
                c["unmet"]
            ));
        }
        // With less thrust, a missed longitude is explained by the overflight.
        if f(&c["kT"]) < 1.0 {
            for o in c["unmet"].as_array().unwrap() {
                if o["condition"] == "lon" {
                    let reason = o["reason"].as_str().unwrap_or("");
                    if !reason.contains("overflies the target longitude") {
                        failures.push(format!(
                            "{}: lon missed by {} without the overflight reason: {reason:?}",
                            c["id"].as_str().unwrap(),
                            o["miss"]
                        ));
                    }
                }
            }
        }
    }
    // The plots: a trajectory chart per case with the nominal, unguided, linear, qp and peg
    // flights in its legend; the convergence; the latency curves of every guided mode.
    let plots = out.join("plots");
    let svg = |file: &str| {
        let path = plots.join(file);
        let text = fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            text.starts_with("<svg") && text.trim_end().ends_with("</svg>"),
            "{}: not a whole SVG",
            path.display()
        );
        text
    };
    let mut case_ids: Vec<String> = cases
        .iter()
        .map(|c| {
            let id = c["id"].as_str().expect("id");
            let mode = c["mode"].as_str().expect("mode");
            id.strip_suffix(&format!("-{mode}"))
                .unwrap_or(id)
                .to_string()
        })
        .collect();
    case_ids.dedup();
    assert_eq!(case_ids.len(), 27, "{case_ids:?}");
    for id in &case_ids {
        let text = svg(&format!("trajectory-{id}.svg"));
        for label in [
            "nominal (kT 1.00",
            "unguided (kT",
            "linear PMPC",
            "QP PMPC",
            "guided, PEG (kT",
        ] {
            assert!(text.contains(label), "trajectory-{id}.svg: no {label:?}");
        }
    }
    assert!(svg("convergence.svg").contains("Table 8"));
    let latency = svg("latency.svg");
    for label in [
        "compute linear",
        "compute qp",
        "end-to-end linear",
        "end-to-end qp",
        "compute peg",
        "end-to-end peg",
    ] {
        assert!(latency.contains(label), "latency.svg: no {label:?}");
    }

    // Table 8: the reference from a zero guess, the same in every flight, |dh| < 1 m within
    // three corrections.
    let t8 = &table["table8"];
    assert_eq!(t8["identical_in_all_flights"], true, "{t8}");
    assert_eq!(t8["flights_compared"], 108);
    let rows = t8["ours"].as_array().expect("Table 8 rows");
    assert!(rows.len() >= 2, "{t8}");
    let within = rows
        .iter()
        .find(|r| f(&r["dh_m"]).abs() < 1.0)
        .map(|r| r["correction"].as_u64().unwrap());
    assert!(
        within.is_some_and(|k| k <= 3),
        "|dh| < 1 m only after {within:?} corrections: {t8}"
    );
    assert_eq!(t8["paper"].as_array().unwrap().len(), 3);

    // The paper's figures printed beside ours are the data file's.
    let data_file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/paper-tables.json");
    let paper: Value = serde_json::from_str(&fs::read_to_string(&data_file).unwrap()).unwrap();
    let row = paper["table4_thrust"]["unguided"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["kT"] == 0.85)
        .expect("Table 4 unguided kT = 0.85");
    let dh = row["dh_m"].to_string();
    assert_eq!(dh, "862.2");
    assert!(stdout.contains(&dh), "{dh} not printed\n{}", show());
    let case = cases
        .iter()
        .find(|c| c["id"] == "kT-0.85-unguided")
        .expect("kT-0.85-unguided");
    assert_eq!(
        &case["paper"], row,
        "table.json carries the data file's row"
    );
    for t in ["Table 4", "Table 5", "Table 6", "Table 7", "Table 8"] {
        assert!(stdout.contains(t), "{t} not printed\n{}", show());
    }

    fault_section(out, &table, stdout, &mut failures);
    peg_rows(cases, &table, stdout, &mut failures);

    // Checked last, so that the checks above ran whatever the verdicts.
    assert!(
        failures.is_empty(),
        "{} guided flight(s) short of what the paper's cases require:\n  {}",
        failures.len(),
        failures.join("\n  ")
    );
}

/// Records a failure when the flight of `case` (its `trajectory.csv` under `out/cases`)
/// flew a deflection beyond the scenario's bounds.
fn deflections_within_bounds(out: &Path, case: &Value, failures: &mut Vec<String>) {
    let act = shared_types::scenario::Scenario::default().actuator;
    let id = case["id"].as_str().unwrap();
    let (alpha, beta) = max_deflections(&out.join("cases").join(id).join("trajectory.csv"));
    let tol = 1e-9;
    if alpha.0 < act.alpha_min_deg - tol
        || alpha.1 > act.alpha_max_deg + tol
        || beta.0 < act.beta_min_deg - tol
        || beta.1 > act.beta_max_deg + tol
    {
        failures.push(format!(
            "{id}: flown alpha {alpha:?} deg, beta {beta:?} deg beyond the bounds"
        ));
    }
}

/// The fault section of `cosim table`, the fault-flight promise through the launcher: 24
/// faults x unguided, linear, qp; every guided flight no farther off than the same fault
/// unguided, no deflection flown beyond a bound, every guided flight judged against its
/// best-achievable solve, none short of the promise (as the IPC-free family,
/// `actuator_faults.rs`), flown here by the real processes.
fn fault_section(out: &Path, table: &Value, stdout: &str, failures: &mut Vec<String>) {
    let faults = table["faults"].as_array().expect("faults");
    assert_eq!(faults.len(), 96, "24 faults x 4 modes");
    let csv = fs::read_to_string(out.join("faults.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 96, "faults.csv: header + 96 rows");
    assert!(stdout.contains("Actuator faults the guidance is not told about"));
    let mut short = Vec::new();
    // The fault-flight promise is the PMPC's (it detects the fault and steers around it);
    // PEG, which does not, is checked in `peg_rows`.
    for g in faults
        .iter()
        .filter(|g| g["mode"] == "linear" || g["mode"] == "qp")
    {
        let id = g["id"].as_str().unwrap();
        let mode = g["mode"].as_str().unwrap();
        let unguided_id = id.replace(&format!("-{mode}"), "-unguided");
        let u = faults
            .iter()
            .find(|u| u["id"] == unguided_id.as_str())
            .expect("the unguided flight of the fault");
        if f(&g["primary_miss"]) > f(&u["primary_miss"]) || g["primary_miss"].is_null() {
            failures.push(format!(
                "{id}: primary miss {} farther off than unguided {}",
                g["primary_miss"], u["primary_miss"]
            ));
        }
        if !g["best_primary_miss"].is_number() {
            failures.push(format!("{id}: no best-achievable solve"));
        }
        if !g["short_of_fault_criterion"].as_array().unwrap().is_empty() {
            short.push(id.to_string());
        }
    }
    for c in faults {
        deflections_within_bounds(out, c, failures);
    }
    assert!(
        short.is_empty(),
        "fault flights short of the fault-flight promise (none in actuator_faults.rs's KNOWN_SHORT): {short:?}"
    );
}

/// The PEG flights of the table, judged as every guided flight (the same gate) and against
/// the conditions PEG aims at: a row for every case and fault; every flight complete, with
/// no deadline miss and no flown deflection beyond a bound (checked with every case); where
/// the physics lets the law do its job, full control effectiveness (Table 4's thrust cases:
/// PEG estimates the thrust but not the effectiveness), radius, speed, flight-path angle and
/// the orbit plane met, and the latitude, which PEG does not aim at, missed (the gate verdict
/// says so: `missed`, honestly). PEG detects no fault: no PEG fault flight reports one.
fn peg_rows(cases: &[Value], table: &Value, stdout: &str, failures: &mut Vec<String>) {
    let peg: Vec<&Value> = cases.iter().filter(|c| c["mode"] == "peg").collect();
    assert_eq!(peg.len(), 27, "a PEG flight per paper case");
    for c in &peg {
        let id = c["id"].as_str().unwrap();
        let own = &c["peg_targets"];
        if c["complete"] != true || c["deadline_misses"] != 0 || !own.is_object() {
            failures.push(format!(
                "{id}: complete {}, deadline misses {}, peg_targets {own}",
                c["complete"], c["deadline_misses"]
            ));
            continue;
        }
        let verdict = c["verdict"].as_str().unwrap_or("none");
        if !["met", "primary met", "missed"].contains(&verdict) {
            failures.push(format!("{id}: verdict {verdict}"));
        }
        if c["table"] == 4 {
            if own["met"] != true {
                failures.push(format!("{id}: PEG's own conditions missed: {own}"));
            }
            let lat_missed = c["unmet"]
                .as_array()
                .unwrap()
                .iter()
                .any(|o| o["condition"] == "lat");
            if verdict != "missed" || !lat_missed {
                failures.push(format!(
                    "{id}: PEG aims at no latitude, yet verdict {verdict}, unmet {}",
                    c["unmet"]
                ));
            }
        }
    }
    assert!(
        stdout.contains("ours peg") && stdout.contains("PEG's own conditions (h, V, gamma, plane)"),
        "no PEG rows in the printed tables"
    );
    let faults: Vec<&Value> = table["faults"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|g| g["mode"] == "peg")
        .collect();
    assert_eq!(faults.len(), 24, "a PEG flight per fault");
    for g in faults {
        let id = g["id"].as_str().unwrap();
        if !g["primary_miss"].is_number() || !g["peg_targets"].is_object() {
            failures.push(format!("{id}: no terminal state: {g}"));
        }
        if !g["detected"].as_array().unwrap().is_empty() {
            failures.push(format!("{id}: PEG detected a fault: {}", g["detected"]));
        }
    }
}

/// `cosim compare --no-sweep`: the 7 lockstep cases in both modes with the scenario's
/// actuator bounds (alpha +-60 deg, beta +-20 deg). With the bounds
/// active: the QP never commands a node value whose estimated deflection is beyond a bound,
/// the linear correction does (counted); a QP flight that misses a primary condition says
/// why; the plots are written.
#[test]
fn compare_flies_linear_against_qp_and_only_linear_crosses_the_bounds() {
    let _slot = tests::cpu::lockstep_slot();
    let b = Batch::fly("compare", &["--no-sweep"]);
    let (out, stderr) = (&b.out, &b.stderr);
    assert_plain_progress(stderr, "linear vs qp vs peg", 21);
    let json: Value =
        serde_json::from_str(&fs::read_to_string(out.join("compare.json")).unwrap()).unwrap();
    assert!(json["sweep"].is_null(), "--no-sweep flew a sweep");
    let flights = json["part_a"].as_array().expect("part_a");
    assert_eq!(flights.len(), 21, "7 cases x linear, qp, peg");
    let mut linear_beyond = 0;
    for fl in flights {
        let id = fl["id"].as_str().unwrap();
        let beyond = fl["commands"]["nodes_beyond_bounds"].as_u64().expect(id);
        let max_deg = f(&fl["commands"]["max_node_deg"]);
        match fl["mode"].as_str().unwrap() {
            "qp" => {
                assert_eq!(beyond, 0, "{id}: QP node values beyond a bound");
                // The QP bounds the deflection kc_est u; its commands stay in the command
                // range, the 60 deg bound over the least effectiveness it estimates.
                let range = 60.0 / shared_types::actuator::MIN_EFFECTIVENESS;
                assert!(max_deg <= range + 1e-9, "{id}: QP commanded {max_deg} deg");
                if fl["verdict"] == "missed" {
                    assert!(
                        fl["flight_reason"].is_string()
                            || fl["unmet"]
                                .as_array()
                                .unwrap()
                                .iter()
                                .all(|o| o["reason"].is_string()),
                        "{id}: missed without a reason: {fl}"
                    );
                }
            }
            "linear" => linear_beyond += beyond,
            // PEG is judged by the same gate, and against its own conditions beside it.
            "peg" => assert!(fl["peg_targets"]["plane_deg"].is_number(), "{id}: {fl}"),
            m => panic!("{id}: mode {m}"),
        }
    }
    assert!(linear_beyond > 0, "no linear node value beyond a bound");
    let cases: Vec<&str> = flights
        .iter()
        .map(|fl| fl["case"].as_str().unwrap())
        .collect();
    for case in cases {
        let path = out.join("plots").join(format!("trajectory-{case}.svg"));
        let text = fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(text.trim_end().ends_with("</svg>"), "{}", path.display());
        for label in ["linear PMPC", "QP PMPC", "PEG"] {
            assert!(text.contains(label), "{}: no {label:?}", path.display());
        }
    }
}

/// `cosim run` of a flight that misses its primary conditions gives the reason from its
/// records, as `cosim table` does, after the monitor's report: the best-achievable solve's
/// numbers (`best.json` in the run folder). Since the QP bounds the flown deflection,
/// Table 6's kc 0.55, kT 0.55 meets its primary conditions; kc 0.3 (below the least
/// effectiveness the guidance estimates, 0.5) does not.
#[test]
fn run_prints_the_best_achievable_reason_from_its_records() {
    let _slot = tests::cpu::lockstep_slot();
    let cosim = bin("cosim");
    let scratch = Scratch::new("run-reason");
    let out = scratch.dir.join("run");
    let run_id = format!("it-{}-reason", std::process::id());
    let (code, stdout, stderr) = run(
        &cosim,
        &[
            "run",
            "--clock",
            "lockstep",
            "--quiet",
            "--no-plots",
            "--mode",
            "qp",
            "--kT",
            "0.55",
            "--kc",
            "0.3",
            "--run-id",
            &run_id,
            "--out",
            out.to_str().unwrap(),
        ],
        LIMIT,
    );
    assert_eq!(code, Some(0), "--- stdout\n{stdout}\n--- stderr\n{stderr}");
    assert!(
        stdout.contains("from the records, reason of the primary miss: best achievable after"),
        "{stdout}"
    );
    // Each missed condition's own line quotes the best achievable for it.
    assert!(
        stdout.contains("from the records, h (primary) not met: h ")
            && stdout.contains("best achievable after a loss of effectiveness kc = 0.3 of alpha"),
        "{stdout}"
    );
    assert!(out.join("best.json").exists(), "no best.json");
    assert!(!out.join("plots").exists(), "--no-plots drew plots");
}
