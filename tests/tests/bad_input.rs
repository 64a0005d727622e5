//! Bad input: a table of bad command lines and scenario files for `cosim`, `plant`,
//! `guidance` and `monitor`. Each gives exactly one line on stderr naming the flag or the
//! scenario key and what is allowed, exit status 2, and leaves no output folder behind (the
//! `--out` folder does not exist afterwards when it did not before).
//!
//! Build the binaries first: `cargo build --release --workspace`.

use crate::faultkit;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};

use faultkit::*;
use tests::bins::bin;

/// Scenario files of the table: (file name, contents).
const FILES: &[(&str, &str)] = &[
    ("malformed.toml", "name = \"x\"\n[guidance\nnodes = 3\n"),
    ("unknown-key.toml", "name = \"x\"\n[guidance]\nnodez = 3\n"),
    ("nan.toml", "name = \"x\"\n[vehicle]\nthrust_n = nan\n"),
    ("inf.toml", "[qp]\nslack_weight = inf\n"),
    (
        "inverted.toml",
        "[actuator]\nalpha_min_deg = 10.0\nalpha_max_deg = -10.0\n",
    ),
    ("nodes1.toml", "[guidance]\nnodes = 1\n"),
    ("nodes65.toml", "[guidance]\nnodes = 65\n"),
    ("rate0.toml", "[plant]\nrate_hz = 0\n"),
    ("rate-neg.toml", "[plant]\nrate_hz = -5\n"),
    ("period0.toml", "[guidance]\nperiod_ticks = 0\n"),
    ("deadline.toml", "[plant]\ndeadline_ticks = 20\n"),
    ("qp-time0.toml", "[qp]\ntime_limit_s = 0.0\n"),
    ("kt0.toml", "[perturbation]\nkT = 0.0\n"),
    ("wrong-type.toml", "[guidance]\nnodes = \"ten\"\n"),
    ("empty-primary.toml", "[guidance]\nprimary = []\n"),
    (
        "bad-condition.toml",
        "[guidance]\nprimary = [\"h\", \"x\"]\n",
    ),
    ("neg-tolerance.toml", "[guidance.tolerances]\nh_m = -1.0\n"),
    // Keys of another kind than the chosen one, and keys the chosen kind needs.
    (
        "kc-none.toml",
        "[perturbation.alpha_fault]\nkind = \"none\"\nkc = 0.5\n",
    ),
    (
        "kc-float.toml",
        "[perturbation.beta_fault]\nkind = \"float\"\nkc = 0.5\n",
    ),
    ("kc-no-kind.toml", "[perturbation.alpha_fault]\nkc = 0.5\n"),
    (
        "alpha-reference.toml",
        "[guidance.initial_guess]\nkind = \"reference\"\nalpha_deg = 1.0\n",
    ),
    ("tf-no-kind.toml", "[guidance.initial_guess]\ntf_s = 45.0\n"),
    (
        "loe-no-kc.toml",
        "[perturbation.beta_fault]\nkind = \"loe\"\n",
    ),
    (
        "constant-no-tf.toml",
        "[guidance.initial_guess]\nkind = \"constant\"\nalpha_deg = 1.0\n",
    ),
];

/// The bad inputs, one a line: `binary | arguments | substrings its one stderr line must hold`,
/// the arguments separated by spaces (`''`: an empty one; `{out}`: a fresh output folder that
/// does not exist; `{dir}`: the scratch folder), the substrings by ` ; `; `#` starts a comment.
const CASES: &str = r#"
# cosim
cosim | run --out {out} --bogus | --bogus
cosim | frobnicate | frobnicate
cosim | run --out {out} --rate-hz 0 | --rate-hz ; [1, 10000]
cosim | run --out {out} --rate-hz -5 | --rate-hz ; [1, 10000]
cosim | run --out {out} --period-ticks 0 | --period-ticks ; [1, 1000]
cosim | run --out {out} --nodes 1 | --nodes ; [2, 64]
cosim | run --out {out} --nodes 65 | --nodes ; [2, 64]
cosim | run --out {out} --kT 0 | --kT ; (0, 3]
cosim | run --out {out} --kT nan | --kT ; (0, 3]
cosim | run --out {out} --timeout-s 0 | --timeout-s ; (0, 3600]
cosim | run --out {out} --deadline-ticks 20 | deadline_ticks ; [1, 10]
cosim | run --out {out} --run-id Bad_Id | --run-id ; [a-z0-9-]
cosim | run --out {out} --mode fast | --mode ; linear, qp, peg or unguided
cosim | run --out {out} --clock sometimes | --clock ; lockstep or realtime
cosim | run --out {out} --scenario {dir}/malformed.toml | --scenario ; line 2 ; `]`
cosim | run --out {out} --scenario {dir}/unknown-key.toml | guidance.nodez ; unknown key ; nodes
cosim | run --out {out} --scenario {dir}/nan.toml | vehicle.thrust_n ; finite
cosim | run --out {out} --scenario {dir}/inverted.toml | actuator.alpha_min_deg ; less than
cosim | run --out {out} --scenario {dir}/kc-none.toml | perturbation.alpha_fault.kc ; does not apply to kind "none" ; "loe"
cosim | run --out {out} --scenario {dir}/alpha-reference.toml | guidance.initial_guess.alpha_deg ; does not apply to kind "reference" ; "constant"
cosim | run --out {dir}/a-file/sub | --out ; Not a directory
# plant
plant |  | --run-id ; --out
plant | --run-id bi-1 --out {out} --timeout-s 0 | --timeout-s ; (0, 3600]
plant | --run-id bi-1 --out {out} --timeout-s -1 | --timeout-s ; (0, 3600]
plant | --run-id bi-1 --out {out} --start-timeout-s 0 | --start-timeout-s ; (0, 3600]
plant | --run-id bi-1 --out {out} --fifo-priority 100 | --fifo-priority ; 1..=99
plant | --run-id bi-1 --out {out} --spin-us 20000 | --spin-us ; 0..=10000
plant | --run-id bi-1 --out {out} --cpu 5000 | --cpu ; 0..=1023
plant | --run-id bi-1 --out {out} --wake sometimes | --wake ; busy or event
plant | --run-id bi-1 --out {out} --clock fast | --clock ; lockstep or realtime
plant | --run-id a_b --out {out} | --run-id ; [a-z0-9-]
plant | --run-id bi-1 --out {out} --scenario {dir}/nan.toml | vehicle.thrust_n ; finite
plant | --run-id bi-1 --out {out} --scenario {dir}/inf.toml | qp.slack_weight ; finite
plant | --run-id bi-1 --out {out} --scenario {dir}/inverted.toml | actuator.alpha_min_deg ; less than
plant | --run-id bi-1 --out {out} --scenario {dir}/rate0.toml | plant.rate_hz ; [1, 10000]
plant | --run-id bi-1 --out {out} --scenario {dir}/rate-neg.toml | plant.rate_hz = -5 ; an integer in [1, 10000]
plant | --run-id bi-1 --out {out} --scenario {dir}/kc-float.toml | perturbation.beta_fault.kc ; does not apply to kind "float"
plant | --run-id bi-1 --out {out} --scenario {dir}/kc-no-kind.toml | perturbation.alpha_fault.kc ; does not apply to kind "none", the default
plant | --run-id bi-1 --out {out} --scenario {dir}/loe-no-kc.toml | perturbation.beta_fault.kc ; required when kind = "loe"
# guidance
guidance | --run-id bi-1 --out {out} --mode fast | --mode ; linear, qp, peg or unguided
guidance | --run-id bi-1 --out {out} --bogus | --bogus
guidance | --run-id '' --out {out} | --run-id ; empty ; 1 to 32
guidance | --run-id bi-1 --out {dir}/a-file | --out ; a-file
guidance | --run-id bi-1 --out {out} --scenario {dir}/nodes1.toml | guidance.nodes ; [2, 64]
guidance | --run-id bi-1 --out {out} --scenario {dir}/nodes65.toml | guidance.nodes ; [2, 64]
guidance | --run-id bi-1 --out {out} --scenario {dir}/period0.toml | guidance.period_ticks ; [1, 1000]
guidance | --run-id bi-1 --out {out} --scenario {dir}/deadline.toml | plant.deadline_ticks ; [1, 10]
guidance | --run-id bi-1 --out {out} --scenario {dir}/qp-time0.toml | qp.time_limit_s ; (0, 10]
guidance | --run-id bi-1 --out {out} --scenario {dir}/kt0.toml | perturbation.kT ; (0, 3]
guidance | --run-id bi-1 --out {out} --scenario {dir}/empty-primary.toml | guidance.primary ; h, lon, lat, V, gamma, chi
guidance | --run-id bi-1 --out {out} --scenario {dir}/bad-condition.toml | guidance.primary ; `x` ; h, lon, lat, V, gamma, chi
guidance | --run-id bi-1 --out {out} --scenario {dir}/tf-no-kind.toml | guidance.initial_guess.tf_s ; does not apply to kind "reference", the default
guidance | --run-id bi-1 --out {out} --scenario {dir}/constant-no-tf.toml | guidance.initial_guess.tf_s ; required when kind = "constant"
guidance | reference --scenario {dir}/alpha-reference.toml --out {out} | guidance.initial_guess.alpha_deg ; does not apply
guidance | reference --scenario {dir}/malformed.toml --out {out} | --scenario ; line 2
# monitor
monitor | --out {out} | --run-id
monitor | --run-id bi-1 --out {out} --timeout-s inf | --timeout-s ; (0, 3600]
monitor | --run-id bi-1 --out {out} --timeout-s 4000 | --timeout-s ; (0, 3600]
monitor | --run-id bi-1 --out {out} --quiet=yes | --quiet
monitor | --run-id bi-1 --out {out} --clock x | --clock ; lockstep or realtime
monitor | --run-id aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa --out {out} | --run-id ; 32
monitor | --run-id bi-1 --out {out} --scenario {dir}/unknown-key.toml | guidance.nodez ; unknown key ; check its spelling
monitor | --run-id bi-1 --out {out} --scenario {dir}/wrong-type.toml | guidance.nodes = "ten" ; an integer in [2, 64]
monitor | --run-id bi-1 --out {out} --scenario {dir}/missing.toml | --scenario ; missing.toml
monitor | --run-id bi-1 --out {out} --scenario {dir}/neg-tolerance.toml | guidance.tolerances.h_m ; > 0
monitor | --run-id bi-1 --out {out} --scenario {dir}/kc-none.toml | perturbation.alpha_fault.kc ; does not apply
monitor | --run-id bi-1 --out {dir}/a-file/sub | --out ; Not a directory
"#;

/// One bad input of [`CASES`]: the binary, its arguments and the substrings its one stderr line
/// must hold.
struct Case {
    bin: &'static str,
    args: Vec<&'static str>,
    expect: Vec<&'static str>,
}

/// The cases of [`CASES`], in order.
fn cases() -> Vec<Case> {
    CASES
        .lines()
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| {
            let [bin, args, expect] = <[&str; 3]>::try_from(l.split(" | ").collect::<Vec<_>>())
                .unwrap_or_else(|_| panic!("a case line has three parts: {l}"));
            Case {
                bin,
                args: args
                    .split_whitespace()
                    .map(|a| if a == "''" { "" } else { a })
                    .collect(),
                expect: expect.split(" ; ").collect(),
            }
        })
        .collect()
}

/// How many bad inputs run at once: each process reads its arguments and exits, so they
/// mostly wait on process start-up and can overlap.
const AT_ONCE: usize = 4;

/// Runs case `i` in its own folder `dir` (holding [`FILES`] and `a-file`, the case's working
/// folder too, so that what it leaves behind is its own); returns the problems found.
fn check_case(i: usize, c: &Case, dir: &Path) -> Vec<String> {
    let out = dir.join(format!("out-{i}"));
    let dir_s = p(dir).to_owned();
    let args: Vec<String> = c
        .args
        .iter()
        .map(|a| a.replace("{out}", p(&out)).replace("{dir}", &dir_s))
        .collect();
    let before: Vec<String> = list(dir);
    let o = Command::new(bin(c.bin))
        .args(&args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    let lines: Vec<&str> = stderr.lines().collect();
    let shown = format!("{} {}", c.bin, args.join(" "));
    println!(
        "[{:?}] {shown}\n      {}",
        o.status.code(),
        stderr.trim_end()
    );
    let mut problems = Vec::new();
    if o.status.code() != Some(2) {
        problems.push(format!("exit status {:?}, not 2", o.status.code()));
    }
    if lines.len() != 1 {
        problems.push(format!("{} lines on stderr, not 1", lines.len()));
    }
    if !lines
        .first()
        .is_some_and(|l| l.starts_with(&format!("{}: ", c.bin)))
    {
        problems.push("the line does not start with the program name".into());
    }
    for e in &c.expect {
        if !stderr.contains(e) {
            problems.push(format!("stderr does not name {e:?}"));
        }
    }
    if stderr.contains("panicked") {
        problems.push("panicked".into());
    }
    if out.exists() {
        problems.push(format!("left {} behind", out.display()));
    }
    let after = list(dir);
    if after != before {
        problems.push(format!(
            "the case's folder changed: {before:?} -> {after:?}"
        ));
    }
    // cosim's default output folder (runs/<id>) was never created either.
    if dir.join("runs").exists() {
        problems.push("created runs/".into());
    }
    if problems.is_empty() {
        Vec::new()
    } else {
        vec![format!(
            "{shown}: {}\n    stderr: {stderr}",
            problems.join("; ")
        )]
    }
}

#[test]
fn every_bad_input_gives_one_line_status_2_and_no_output_folder() {
    let _slot = tests::cpu::lockstep_slot();
    let s = Scratch::new("badinput");
    let cases = cases();
    assert!(cases.len() >= 30, "{} cases", cases.len());
    let dirs: Vec<PathBuf> = (0..cases.len())
        .map(|i| {
            let dir = s.dir.join(format!("case-{i}"));
            std::fs::create_dir_all(&dir).unwrap();
            for (name, body) in FILES {
                std::fs::write(dir.join(name), body).unwrap();
            }
            std::fs::write(dir.join("a-file"), "not a folder\n").unwrap();
            dir
        })
        .collect();
    // AT_ONCE threads take the cases in turn.
    let next = AtomicUsize::new(0);
    let failures: Vec<String> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..AT_ONCE)
            .map(|_| {
                scope.spawn(|| {
                    let mut found = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(c) = cases.get(i) else {
                            return found;
                        };
                        found.extend(check_case(i, c, &dirs[i]));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().expect("a bad-input worker panicked"))
            .collect()
    });
    println!("{} bad inputs checked", cases.len());
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// A scenario that gives only `[initial] h_m` loads (the other state keys take their nominal
/// values): `guidance reference`, the cheapest real path that reads a scenario, exits 0 and
/// computes from the altitude given, while the same file with the nominal altitude gives the
/// nominal output byte for byte.
#[test]
fn a_state_table_with_one_key_loads_and_keeps_the_other_keys_nominal() {
    let _slot = tests::cpu::lockstep_slot();
    let s = Scratch::new("partial");
    let reference = |name: &str, body: &str| {
        let file = s.scenario(name, body);
        let o = Command::new(bin("guidance"))
            .args(["reference", "--scenario", p(&file)])
            .current_dir(&s.dir)
            .stdin(Stdio::null())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(0), "{name}: {stderr}");
        assert!(stderr.is_empty(), "{name}: {stderr}");
        let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(stdout.contains("Nominal reference"), "{name}: {stdout}");
        stdout
    };
    let nominal = reference("empty", "");
    let same = reference("h-nominal", "[initial]\nh_m = 118640.0\n");
    let higher = reference("h-only", "[initial]\nh_m = 118700.0\n");
    let target = reference(
        "target-h-only",
        "[target.reference_state]\nh_m = 144000.0\n",
    );
    assert_eq!(same, nominal);
    assert_eq!(target, nominal);
    assert_ne!(higher, nominal, "the altitude given was not used");
}

/// The names in a folder, sorted.
fn list(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}
