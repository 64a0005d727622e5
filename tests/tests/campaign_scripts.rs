//! The Slurm scripts and Kubernetes manifests of a campaign: the pure writers of
//! `cosim::campaign::{slurm, k8s}` (array range, shard argument, the merge's dependency,
//! quoting), the scripts run by bash with a recording stand-in for cosim (the arguments a job
//! really passes, also for a path with a space and a quote), and `cosim campaign slurm
//! --submit` against a recording stand-in for sbatch (and without any sbatch).
//!
//! Nothing here needs Slurm; scripts/slurm-campaign-check.sh runs the scripts on a real one.

use std::fs;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::Command;

use cosim::campaign::k8s::{K8sCmd, K8sPlan, merge_manifest, shards_manifest};
use cosim::campaign::slurm::{
    ScriptError, SlurmCmd, SlurmPlan, array_script, check_shards, dependency_flag, merge_script,
    shell_quote, write_scripts,
};
use tests::bins::bin;
use tests::scratch::{Scratch, p};

/// A spec with `flights` flights.
// In the campaign core's format; until it is merged, `cosim campaign slurm` reads `flights`
// only.
fn spec_text(flights: u64) -> String {
    format!(
        "[campaign]\nseed = 1\nflights = {flights}\nmodes = [\"linear\"]\nclock = \"lockstep\"\n\n[base]\n"
    )
}

fn cmd(shards: u64) -> SlurmCmd {
    SlurmCmd {
        spec: PathBuf::from("/s/spec.toml"),
        shards,
        out: PathBuf::from("/o"),
        submit: false,
        partition: Some("debug".into()),
        time: "00:20:00".into(),
        cpus_per_task: 3,
        cosim_bin: None,
        overwrite: false,
        guidance_exec: None,
        engine: None,
    }
}

/// `cosim campaign k8s` with `shards` shards, `parallelism`, 2 CPUs each, and no program
/// or engine of its own.
fn k8s_cmd(shards: u64, parallelism: Option<u64>) -> K8sCmd {
    K8sCmd {
        spec: PathBuf::from("spec.toml"),
        shards,
        parallelism,
        merge: false,
        image: "registry/cosim:1".into(),
        cosim_bin: "/usr/local/bin/cosim".into(),
        name: "mc".into(),
        pvc: "data".into(),
        cpus: 2,
        guidance_exec: None,
        engine: None,
    }
}

fn plan(shards: u64, out: &str, cosim: &str) -> SlurmPlan {
    SlurmPlan::new(
        &cmd(shards),
        Path::new(cosim),
        Path::new("/s/my spec.toml"),
        Path::new(out),
        100,
    )
    .expect("a valid plan")
}

/// An executable shell script at `path`.
fn executable(path: &Path, body: &str) {
    fs::write(path, body).expect("writing a script");
    fs::set_permissions(path, fs::Permissions::from_mode(0o755)).expect("chmod");
}

/// A stand-in for cosim that writes each argument on its own line to `log`.
fn recording_cosim(dir: &Path, log: &Path) -> PathBuf {
    let path = dir.join("fake cosim");
    executable(
        &path,
        &format!(
            "#!/bin/bash\nprintf '%s\\n' \"$@\" > {}\n",
            shell_quote(p(log))
        ),
    );
    path
}

#[test]
fn the_array_has_one_task_per_shard_and_the_resources() {
    let s = array_script(&plan(7, "/data/c", "/opt/cosim"));
    assert!(s.starts_with("#!/bin/bash\n"), "{s}");
    for line in [
        "#SBATCH --array=0-6\n",
        "#SBATCH --cpus-per-task=3\n",
        "#SBATCH --time=00:20:00\n",
        "#SBATCH --partition=debug\n",
        "#SBATCH --output=\"/data/c/logs/campaign-%A_%a.out\"\n",
        "set -euo pipefail\n",
        "cosim='/opt/cosim'\n",
        "spec='/s/my spec.toml'\n",
        "--shard \"$((k + 1))/7\" --jobs 3\n",
    ] {
        assert!(s.contains(line), "no {line:?} in\n{s}");
    }
    // Every #SBATCH line comes before the first command: sbatch reads no directive after it.
    let first_command = s.find("set -euo").expect("set line");
    assert!(s.rfind("#SBATCH").is_some_and(|i| i < first_command), "{s}");
    let one = array_script(&plan(1, "/data/c", "/opt/cosim"));
    assert!(one.contains("#SBATCH --array=0-0\n"), "{one}");
}

#[test]
fn the_merge_depends_on_the_array_and_takes_every_shard() {
    assert_eq!(dependency_flag(41), "--dependency=afterok:41");
    let s = merge_script(&plan(5, "/data/c", "/opt/cosim"));
    for line in [
        "#SBATCH --kill-on-invalid-dep=yes\n",
        "#SBATCH --cpus-per-task=1\n",
        "#SBATCH --output=\"/data/c/logs/merge-%j.out\"\n",
        "for ((k = 0; k < 5; k++)); do\n",
        "campaign merge \"${shards[@]}\" --out \"$out/merged\"\n",
    ] {
        assert!(s.contains(line), "no {line:?} in\n{s}");
    }
}

#[test]
fn bad_shards_and_paths_are_refused_naming_the_flag() {
    for (shards, flights) in [(0, 8), (9, 8), (2, 1)] {
        let e = check_shards(shards, flights).expect_err("out of range");
        assert_eq!(e, ScriptError::Shards { shards, flights });
        let msg = e.to_string();
        assert!(
            msg.starts_with("--shards: ") && msg.contains(&format!("[1, {flights}]")),
            "{msg}"
        );
    }
    assert!(check_shards(8, 8).is_ok() && check_shards(1, 1).is_ok());
    let cases: [(&str, &str, &str); 4] = [
        ("relative/out", "/c", "--out"),
        ("/o\"ut", "/c", "--out"),
        ("/o\nut", "/c", "--out"),
        ("/out", "cosim", "--cosim-bin"),
    ];
    for (out, cosim, flag) in cases {
        let e = SlurmPlan::new(
            &cmd(2),
            Path::new(cosim),
            Path::new("/s"),
            Path::new(out),
            8,
        )
        .expect_err("a bad path");
        assert!(e.to_string().starts_with(&format!("{flag}: ")), "{e}");
    }
}

#[test]
fn a_task_runs_its_shard_with_the_paths_intact() {
    let _slot = tests::cpu::lockstep_slot();
    let s = Scratch::new("campaign-task");
    let log = s.path("args");
    let fake = recording_cosim(&s.dir, &log);
    let out = s.path("it's a campaign");
    let plan = SlurmPlan::new(&cmd(4), &fake, Path::new("/s/my spec.toml"), &out, 8)
        .expect("a valid plan");
    let [array, merge, _] = write_scripts(&plan, &s.path("slurm")).expect("writing");

    let run = |script: &Path, task: Option<&str>| {
        let mut c = Command::new("bash");
        c.arg(script).env_remove("SLURM_ARRAY_TASK_ID");
        if let Some(t) = task {
            c.env("SLURM_ARRAY_TASK_ID", t);
        }
        c.output().expect("running bash")
    };
    let done = run(&array, Some("2"));
    assert!(done.status.success(), "{done:?}");
    let args = fs::read_to_string(&log).expect("the stand-in's arguments");
    let want = [
        "campaign",
        "/s/my spec.toml",
        "--out",
        &format!("{}/shards/2", p(&out)),
        "--resume",
        "--shard",
        "3/4",
        "--jobs",
        "3",
    ];
    assert_eq!(args.lines().collect::<Vec<_>>(), want);

    // Outside an array task the script refuses to guess its shard.
    let done = run(&array, None);
    assert!(!done.status.success());
    assert!(String::from_utf8_lossy(&done.stderr).contains("job array"));

    // The merge: a missing shard is named; with all four, every one in order.
    let _ = fs::remove_file(&log);
    for k in [0, 1, 3] {
        let d = out.join(format!("shards/{k}"));
        fs::create_dir_all(&d).expect("a shard folder");
        fs::write(d.join("shard.json"), "{}").expect("shard.json");
    }
    let done = run(&merge, None);
    assert!(!done.status.success() && !log.exists());
    assert!(String::from_utf8_lossy(&done.stderr).contains("shard 2 of 4 is missing"));
    fs::create_dir_all(out.join("shards/2")).expect("a shard folder");
    fs::write(out.join("shards/2/shard.json"), "{}").expect("shard.json");
    let done = run(&merge, None);
    assert!(done.status.success(), "{done:?}");
    let args = fs::read_to_string(&log).expect("the stand-in's arguments");
    let mut want = vec!["campaign".to_string(), "merge".to_string()];
    want.extend((0..4).map(|k| format!("{}/shards/{k}", p(&out))));
    want.extend(["--out".to_string(), format!("{}/merged", p(&out))]);
    assert_eq!(args.lines().collect::<Vec<_>>(), want);
}

/// A scratch folder `name` holding an 8-flight spec and an empty folder `bin` (for fake
/// programs on the PATH); the spec's path and the folder's.
fn with_spec(name: &str, bin: &str) -> (Scratch, PathBuf, PathBuf) {
    let s = Scratch::new(name);
    let spec = s.path("spec.toml");
    fs::write(&spec, spec_text(8)).expect("spec");
    let bin = s.path(bin);
    fs::create_dir_all(&bin).expect("bin folder");
    (s, spec, bin)
}

#[test]
fn submit_passes_the_array_job_id_to_the_merge() {
    let _slot = tests::cpu::lockstep_slot();
    let (s, spec, fakebin) = with_spec("campaign-submit", "bin");
    let calls = s.path("sbatch-calls");
    // The array gets id 41 (with a cluster name, as --parsable prints on a federation), the
    // merge 42.
    executable(
        &fakebin.join("sbatch"),
        &format!(
            "#!/bin/bash\necho \"$*\" >> {calls}\nif [ $(wc -l < {calls}) = 1 ]; then echo '41;pmpc'; else echo 42; fi\n",
            calls = shell_quote(p(&calls))
        ),
    );
    let out = s.path("c");
    let done = Command::new(bin("cosim"))
        .args(["campaign", "slurm", p(&spec), "--shards", "4", "--submit"])
        .args(["--out", p(&out)])
        .env("PATH", format!("{}:/usr/bin:/bin", p(&fakebin)))
        .output()
        .expect("running cosim");
    let stdout = String::from_utf8_lossy(&done.stdout);
    assert!(done.status.success(), "{done:?}");
    assert!(
        stdout.contains("array job 41 (4 tasks), merge job 42"),
        "{stdout}"
    );
    let calls = fs::read_to_string(&calls).expect("sbatch's calls");
    let slurm = out.join("slurm");
    assert_eq!(
        calls.lines().collect::<Vec<_>>(),
        [
            format!("--parsable {}", p(&slurm.join("campaign.sbatch"))),
            format!(
                "--parsable --dependency=afterok:41 {}",
                p(&slurm.join("merge.sbatch"))
            ),
        ]
    );
    assert_eq!(
        fs::read_to_string(slurm.join("jobs")).expect("jobs"),
        "array=41\nmerge=42\n"
    );
    assert!(out.join("logs").is_dir() && out.join("shards").is_dir());
}

#[test]
fn without_sbatch_or_with_bad_shards_nothing_is_written() {
    let _slot = tests::cpu::lockstep_slot();
    let (s, spec, empty) = with_spec("campaign-nosbatch", "empty-bin");
    let out = s.path("c");
    let run = |shards: &str, submit: bool| {
        let mut c = Command::new(bin("cosim"));
        c.args(["campaign", "slurm", p(&spec), "--shards", shards])
            .args(["--out", p(&out)])
            .env("PATH", p(&empty));
        if submit {
            c.arg("--submit");
        }
        c.output().expect("running cosim")
    };
    let done = run("2", true);
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert_eq!(done.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("sbatch is not on PATH"), "{stderr}");
    for (shards, named) in [
        ("0", "'--shards <N>'"),
        ("9", "--shards: 9"),
        ("x", "--shards"),
    ] {
        let done = run(shards, false);
        let stderr = String::from_utf8_lossy(&done.stderr);
        assert_eq!(done.status.code(), Some(2), "{shards}: {stderr}");
        assert!(
            stderr.contains(named) && stderr.lines().count() == 1,
            "{shards}: {stderr}"
        );
    }
    assert!(!out.exists(), "a refused command wrote {}", out.display());
}

#[test]
fn the_indexed_job_has_the_shards_and_the_spec() {
    let text = "  # a first line with spaces\n[campaign]\nflights = 8\n\n";
    let k = k8s_cmd(4, Some(2));
    let plan = K8sPlan::new(&k, text.to_string(), 8).expect("a valid plan");
    let m = shards_manifest(&plan);
    for line in [
        "kind: ConfigMap\n",
        "  spec.toml: |2+\n      # a first line with spaces\n    [campaign]\n    flights = 8\n    \n---\n",
        "  completionMode: Indexed\n",
        "  completions: 4\n",
        "  parallelism: 2\n",
        "          image: \"registry/cosim:1\"\n",
        "--shard \\\"$((JOB_COMPLETION_INDEX + 1))/4\\\" --jobs 2\"]\n",
        "/data/mc/shards/$JOB_COMPLETION_INDEX",
        "persistentVolumeClaim: { claimName: \"data\" }\n",
    ] {
        assert!(m.contains(line), "no {line:?} in\n{m}");
    }
    let merge = merge_manifest(&plan);
    assert!(merge.contains("  name: \"mc-merge\"\n"), "{merge}");
    for k in 0..4 {
        assert!(
            merge.contains(&format!("            - \"/data/mc/shards/{k}\"\n")),
            "{merge}"
        );
    }
    assert!(!merge.contains("shards/4\""), "{merge}");
    let e = K8sPlan::new(
        &K8sCmd {
            shards: 9,
            ..k.clone()
        },
        text.into(),
        8,
    )
    .expect_err("9 > 8");
    assert!(e.to_string().starts_with("--shards: "), "{e}");
    let e = K8sPlan::new(
        &K8sCmd {
            parallelism: Some(5),
            ..k
        },
        text.into(),
        8,
    )
    .expect_err("5 > 4");
    assert!(e.to_string().starts_with("--parallelism: "), "{e}");
}

/// `--engine` reaches every shard's command line on both clusters; without it the line has
/// none (the shard takes the spec's, else its default).
#[test]
fn the_engine_flag_is_passed_on_to_every_shard() {
    use cosim::campaign::engine::Engine;
    let script = |c: &SlurmCmd| {
        let plan = SlurmPlan::new(c, Path::new("/c"), Path::new("/s"), Path::new("/o"), 8);
        array_script(&plan.expect("plan"))
    };
    let mut c = cmd(4);
    assert!(!script(&c).contains("--engine"));
    c.engine = Some(Engine::Processes);
    let s = script(&c);
    assert!(s.contains("--jobs 3 --engine processes\n"), "{s}");
    let k = K8sCmd {
        engine: Some(Engine::Memory),
        ..k8s_cmd(2, None)
    };
    let m =
        shards_manifest(&K8sPlan::new(&k, "[campaign]\nflights = 8\n".into(), 8).expect("plan"));
    assert!(m.contains("--jobs 2 --engine memory\"]\n"), "{m}");
}

/// `--engine memory` for a real-time spec is refused before anything is written, naming the
/// flag and why (exit status 2), on both clusters.
#[test]
fn a_memory_engine_for_a_real_time_spec_is_refused() {
    let _slot = tests::cpu::lockstep_slot();
    let s = Scratch::new("campaign-engine-rt");
    let spec = s.path("spec.toml");
    fs::write(&spec, spec_text(8).replace("\"lockstep\"", "\"realtime\"")).expect("spec");
    let out = s.path("c");
    for cluster in [&["slurm", "--out", p(&out)][..], &["k8s"][..]] {
        let done = Command::new(bin("cosim"))
            .args([
                "campaign",
                cluster[0],
                p(&spec),
                "--shards",
                "2",
                "--engine",
                "memory",
            ])
            .args(&cluster[1..])
            .output()
            .expect("running cosim");
        let stderr = String::from_utf8_lossy(&done.stderr);
        assert_eq!(done.status.code(), Some(2), "{}: {stderr}", cluster[0]);
        assert!(
            stderr.contains("--engine memory") && stderr.contains("realtime"),
            "{}: {stderr}",
            cluster[0]
        );
        assert!(
            done.stdout.is_empty(),
            "{}: printed {:?}",
            cluster[0],
            done.stdout
        );
    }
    assert!(!out.exists(), "a refused command wrote {}", out.display());
}
