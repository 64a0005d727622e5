//! What a campaign user meets, through the real `cosim` binary: a campaign stopped by
//! SIGTERM keeps the flights it flew and `--resume` (also after a SIGKILL) flies the rest to
//! the same bytes as an uninterrupted run, refusing a folder of another spec or shard; a merge
//! of some of the shards is refused unless `--partial`, which `campaign.json` then records; a
//! corrupt `rows.csv` or `hist.hlog` is exit 2 naming the file, the line and the column; a
//! draw the scenario key cannot take names the dispersion, the value and the range; the shard
//! taken from a Slurm or Kubernetes array task is said in words.
//!
//! Tiny lockstep campaigns of the short scenario (linear only, 4 to 40 flights, `--jobs` 1 or
//! 2) under the suite's shared CPU gate.

use std::fs;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use tests::bins::bin;
use tests::campaign::{campaign_args, hist_counts};
use tests::files::read_json;
use tests::proc::Proc;
use tests::scratch::{CampaignScratch, p};

/// A campaign of `flights` lockstep linear flights of the short scenario
/// (`scenarios/short-burn.toml`: what these tests promise is about the campaign's files, not
/// the whole ascent) with two dispersed keys, seed `seed`.
fn spec_text(flights: u32, seed: u32) -> String {
    let base = tests::scenarios::short_burn();
    format!(
        r#"
[campaign]
seed = {seed}
flights = {flights}
modes = ["linear"]
clock = "lockstep"

[base]
file = "{}"

[dispersions]
"perturbation.kT" = {{ dist = "normal", mean = 0.95, sd = 0.02, lo = 0.9, hi = 1.0 }}
"initial.gamma_deg" = {{ dist = "uniform", lo = 2.80, hi = 2.84 }}
"#,
        base.display()
    )
}

/// The variables that choose a shard from the environment: removed from every command but
/// the one that sets them, so that a suite run inside an array task flies what it means to.
const SHARD_VARS: [&str; 5] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_COUNT",
    "JOB_COMPLETION_INDEX",
    "COSIM_SHARD_COUNT",
];

fn cosim(args: &[&str]) -> Output {
    cosim_env(args, &[])
}

fn cosim_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(bin("cosim"));
    c.args(args).stdin(Stdio::null());
    for v in SHARD_VARS {
        c.env_remove(v);
    }
    c.envs(env.iter().copied());
    c.output().expect("cosim starts")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs `args`, asserting exit status `code`; its stderr.
fn expect(code: i32, args: &[&str]) -> String {
    let o = cosim(args);
    assert_eq!(
        o.status.code(),
        Some(code),
        "cosim {args:?}\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        stderr(&o)
    );
    stderr(&o)
}

/// Lines of `path` (0 when it is missing).
fn lines(path: &Path) -> usize {
    fs::read_to_string(path).map_or(0, |t| t.lines().count())
}

/// Starts a campaign flying into `out` (`--jobs 1`, so that it takes a while) and stops it
/// with `signal` once its journal holds `rows` rows; the process, done.
fn stop_after(
    scratch: &mut CampaignScratch,
    args: &[&str],
    out: &Path,
    rows: usize,
    signal: i32,
) -> Proc {
    let mut c = Proc::spawn("cosim", "campaign", args, &scratch.dir);
    scratch.clean_after_kill(c.pid());
    let journal = out.join("journal.jsonl");
    let start = Instant::now();
    // The head line, then the rows.
    while lines(&journal) < rows + 1 {
        assert!(
            c.running(),
            "the campaign ended before {rows} rows were journaled:\n{}",
            c.stderr_now()
        );
        assert!(start.elapsed() < Duration::from_secs(60), "no journal rows");
        std::thread::sleep(Duration::from_millis(2));
    }
    let pid = libc::pid_t::try_from(c.pid()).unwrap();
    // SAFETY: kill has no memory-safety preconditions; the child is not reaped yet.
    unsafe {
        libc::kill(pid, signal);
    }
    c
}

/// SIGTERM keeps the flights flown (rows.csv, shard.json saying how many of how many) and
/// exits 130; the folder is refused without --resume and for another spec or shard; a
/// resume killed with SIGKILL loses nothing journaled; the last resume writes rows.csv,
/// campaign.json and campaign.csv byte for byte as an uninterrupted run, and the same
/// number of latency samples per histogram.
#[test]
fn a_stopped_campaign_resumes_to_the_bytes_of_an_uninterrupted_one() {
    let _slot = tests::cpu::lockstep_slot();
    let mut scratch = CampaignScratch::new("cinput", "resume");
    const FLIGHTS: usize = 40;
    let spec = scratch.file("spec.toml", &spec_text(FLIGHTS as u32, 5));
    let other = scratch.file("other.toml", &spec_text(FLIGHTS as u32, 6));
    let whole = scratch.path("whole");
    let b = scratch.base("rw");
    expect(0, &campaign_args(&spec, &whole, "2", &b, &[]));

    let out = scratch.path("stopped");
    let b = scratch.base("s");
    let args = campaign_args(&spec, &out, "1", &b, &[]);
    let done =
        stop_after(&mut scratch, &args, &out, 3, libc::SIGTERM).wait(Duration::from_secs(60));
    assert_eq!(done.status.code(), Some(130), "{}", done.show());
    assert!(done.stderr.contains("--resume"), "{}", done.show());
    let kept = lines(&out.join("rows.csv")) - 1;
    assert!((3..FLIGHTS).contains(&kept), "{kept} rows kept");
    let rec = read_json(&out.join("shard.json"));
    assert_eq!(rec["rows"], kept as u64, "{rec}");
    assert_eq!(rec["incomplete"]["rows"], kept as u64, "{rec}");
    assert_eq!(rec["incomplete"]["of"], FLIGHTS as u64, "{rec}");
    assert!(
        !out.join("campaign.json").exists(),
        "a stopped campaign has no results"
    );
    // Every kept row is the uninterrupted run's row of that flight.
    let whole_rows = fs::read_to_string(whole.join("rows.csv")).unwrap();
    for row in fs::read_to_string(out.join("rows.csv")).unwrap().lines() {
        assert!(whole_rows.lines().any(|l| l == row), "{row}");
    }

    // Without --resume: refused, saying what to do; nothing is changed.
    let e = expect(2, &["campaign", &spec, "--out", p(&out), "--run-id", &b]);
    assert!(
        e.contains("stopped campaign") && e.contains("--resume"),
        "{e}"
    );
    assert!(e.contains(&format!("{kept} of its {FLIGHTS} rows")), "{e}");
    // Another spec, another shard: refused, saying which.
    let e = expect(
        2,
        &[
            "campaign",
            &other,
            "--out",
            p(&out),
            "--resume",
            "--run-id",
            &b,
        ],
    );
    assert!(e.contains("another spec"), "{e}");
    let e = expect(
        2,
        &[
            "campaign",
            &spec,
            "--out",
            p(&out),
            "--resume",
            "--shard",
            "1/2",
            "--run-id",
            &b,
        ],
    );
    assert!(
        e.contains("shard 1/1") && e.contains("not shard 1/2"),
        "{e}"
    );
    assert_eq!(
        lines(&out.join("rows.csv")) - 1,
        kept,
        "a refusal changed the folder"
    );

    // A resume killed with SIGKILL: the journal keeps what it flew.
    let args = campaign_args(&spec, &out, "1", &b, &["--resume"]);
    let mut killed = stop_after(&mut scratch, &args, &out, kept + 3, libc::SIGKILL);
    let done = killed.wait(Duration::from_secs(60));
    assert_eq!(done.status.code(), None, "{}", done.show());
    let journaled = lines(&out.join("journal.jsonl")) - 1;
    assert!(journaled >= kept + 3, "{journaled} rows journaled");

    let o = cosim(&campaign_args(&spec, &out, "2", &b, &["--resume"]));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for f in ["rows.csv", "campaign.json", "campaign.csv"] {
        assert!(
            fs::read(whole.join(f)).unwrap() == fs::read(out.join(f)).unwrap(),
            "{f} differs from the uninterrupted run's"
        );
    }
    assert_eq!(
        hist_counts(&whole.join("hist.hlog")),
        hist_counts(&out.join("hist.hlog"))
    );
    assert!(
        !out.join("journal.jsonl").exists(),
        "the journal of a complete shard stays"
    );
    assert!(
        read_json(&out.join("shard.json"))
            .get("incomplete")
            .is_none()
    );
    // A complete folder resumed: nothing to fly.
    let o = cosim(&[
        "campaign",
        &spec,
        "--out",
        p(&out),
        "--resume",
        "--run-id",
        &b,
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("nothing to resume"));
}

/// A merge of some of the shards is refused (exit 2) naming the missing shard and flights;
/// `--partial` merges them and campaign.json says so; a complete merge has no such entry. A
/// corrupt rows.csv or hist.hlog is exit 2 naming the file, the line and the column.
#[test]
fn partial_merges_and_corrupt_shards_are_refused_in_words() {
    let _slot = tests::cpu::lockstep_slot();
    let mut scratch = CampaignScratch::new("cinput", "merge");
    let spec = scratch.file("spec.toml", &spec_text(4, 3));
    let shard = |scratch: &mut CampaignScratch, k: u32| {
        let out = scratch.path(&format!("s{k}"));
        let b = scratch.base(&format!("m{k}"));
        let sh = format!("{k}/2");
        expect(0, &campaign_args(&spec, &out, "2", &b, &["--shard", &sh]));
        p(&out).to_string()
    };
    let s1 = shard(&mut scratch, 1);
    let merged = scratch.path("m");
    let e = expect(2, &["campaign", "merge", &s1, "--out", p(&merged)]);
    assert!(
        e.contains("missing shard 2") && e.contains("flights missing: 1, 3"),
        "{e}"
    );
    assert!(
        !merged.exists(),
        "a refused merge wrote {}",
        merged.display()
    );
    expect(
        0,
        &["campaign", "merge", &s1, "--out", p(&merged), "--partial"],
    );
    let c = read_json(&merged.join("campaign.json"));
    assert_eq!(c["partial"]["rows"], 2, "{}", c["partial"]);
    assert_eq!(c["partial"]["of"], 4, "{}", c["partial"]);
    assert_eq!(c["partial"]["missing_shards"], serde_json::json!([2]));
    let s2 = shard(&mut scratch, 2);
    let full = scratch.path("full");
    expect(0, &["campaign", "merge", &s1, &s2, "--out", p(&full)]);
    assert!(
        read_json(&full.join("campaign.json"))
            .get("partial")
            .is_none()
    );

    // rows.csv: flight 2's exit status (column 5, after index, mode and the two draws).
    let bad = scratch.path("bad");
    fs::create_dir_all(&bad).unwrap();
    for f in ["rows.csv", "hist.hlog", "shard.json"] {
        fs::copy(Path::new(&s1).join(f), bad.join(f)).unwrap();
    }
    let rows = fs::read_to_string(bad.join("rows.csv")).unwrap();
    let mut l: Vec<String> = rows.lines().map(str::to_string).collect();
    let mut cells: Vec<&str> = l[2].split(',').collect();
    cells[4] = "zero";
    l[2] = cells.join(",");
    fs::write(bad.join("rows.csv"), l.join("\n") + "\n").unwrap();
    let out = scratch.path("bm");
    let e = expect(
        2,
        &["campaign", "merge", p(&bad), "--out", p(&out), "--partial"],
    );
    let csv = p(&bad.join("rows.csv")).to_string();
    assert!(
        e.contains(&format!(
            "{csv} line 3: column 5 (exit): \"zero\" is not an integer"
        )),
        "{e}"
    );
    // A row cut short.
    fs::write(bad.join("rows.csv"), format!("{}\n{}\n", l[0], &l[1][..20])).unwrap();
    let e = expect(
        2,
        &["campaign", "merge", p(&bad), "--out", p(&out), "--partial"],
    );
    assert!(
        e.contains(&format!("{csv} line 2: ")) && e.contains("cells, expected"),
        "{e}"
    );
    fs::write(bad.join("rows.csv"), rows).unwrap();
    // hist.hlog: a line that is not of an interval log, and a histogram that is not base64.
    let log = fs::read_to_string(bad.join("hist.hlog")).unwrap();
    let hlog = p(&bad.join("hist.hlog")).to_string();
    let n = log.lines().position(|l| l.starts_with("Tag=")).unwrap() + 1;
    let mut broken: Vec<String> = log.lines().map(str::to_string).collect();
    broken[n - 1] = "not a log line".into();
    fs::write(bad.join("hist.hlog"), broken.join("\n") + "\n").unwrap();
    let e = expect(
        2,
        &["campaign", "merge", p(&bad), "--out", p(&out), "--partial"],
    );
    assert!(
        e.contains(&format!("{hlog} line {n}: not an interval log line")),
        "{e}"
    );
    let mut broken: Vec<String> = log.lines().map(str::to_string).collect();
    broken[n - 1] = broken[n - 1].replacen("HISTF", "HI!TF", 1);
    fs::write(bad.join("hist.hlog"), broken.join("\n") + "\n").unwrap();
    let e = expect(
        2,
        &["campaign", "merge", p(&bad), "--out", p(&out), "--partial"],
    );
    assert!(
        e.contains(&format!("{hlog} line {n}: tag ")) && e.contains("not base64"),
        "{e}"
    );
}

/// A draw the scenario key cannot take: the dispersion, the value, the key's range; no line
/// of a generated file; exit 2 and nothing written.
#[test]
fn a_draw_of_the_wrong_type_names_the_dispersion_and_the_range() {
    let scratch = CampaignScratch::new("cinput", "draw");
    let text = "[campaign]\nseed = 1\nflights = 4\nmodes = [\"linear\"]\n[dispersions]\n\"guidance.nodes\" = { dist = \"choice\", values = [8, \"ten\"] }\n";
    let spec = scratch.file("spec.toml", text);
    let out = scratch.path("out");
    let e = expect(2, &["campaign", &spec, "--out", p(&out)]);
    assert!(e.contains("dispersions.\"guidance.nodes\": flight "), "{e}");
    assert!(
        e.contains("drew \"ten\"") && e.contains("an integer in [2, 64]"),
        "{e}"
    );
    assert!(!e.contains("line"), "{e}");
    assert!(!out.exists(), "a refused spec wrote {}", out.display());
}

/// The shard of an array task is said in words; so is an index without a count, and a
/// count without an index.
#[test]
fn the_shard_from_the_environment_is_said_in_words() {
    let _slot = tests::cpu::lockstep_slot();
    let mut scratch = CampaignScratch::new("cinput", "env");
    let spec = scratch.file("spec.toml", &spec_text(4, 2));
    let out = scratch.path("task");
    let b = scratch.base("e");
    let o = cosim_env(
        &campaign_args(&spec, &out, "1", &b, &[]),
        &[
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ],
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{e}");
    assert!(
        e.contains("shard 2 of 4, from SLURM_ARRAY_TASK_ID=1 of SLURM_ARRAY_TASK_COUNT=4"),
        "{e}"
    );
    assert_eq!(
        lines(&out.join("rows.csv")),
        2,
        "shard 2 of 4 flies flight 1 alone"
    );
    for (env, said) in [
        (
            [("JOB_COMPLETION_INDEX", "3")].as_slice(),
            "JOB_COMPLETION_INDEX=3 is set but COSIM_SHARD_COUNT is not",
        ),
        (
            [("COSIM_SHARD_COUNT", "4")].as_slice(),
            "no shard index: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set",
        ),
        (
            [
                ("SLURM_ARRAY_TASK_ID", "4"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ]
            .as_slice(),
            "index 4 is not below the 4 shards",
        ),
    ] {
        let o = cosim_env(&["campaign", &spec, "--out", p(&scratch.path("no"))], env);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{env:?}: {e}");
        assert!(e.contains(said), "{env:?}: {e}");
        assert!(!e.contains("Some(") && !e.contains("None"), "{e}");
    }
}
