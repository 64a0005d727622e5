//! The two engines of `cosim campaign` give the same campaign: a small dispersed lockstep
//! spec of the short scenario (`scenarios/short-burn.toml`; initial state, kT and kc
//! dispersed, a beta actuator that floats on some draws; the modes linear, qp, unguided and
//! peg) flown by the memory engine (the default) and by
//! `--engine processes` gives byte-identical `rows.csv`, `campaign.json` and `campaign.csv`,
//! the same kept folders, and histograms with the same counts but for the transport's (which
//! a memory flight does not have). Asking for `memory` where only the processes can fly (a
//! real-time clock, `--launch-each`) is refused with exit status 2 and nothing written.

use std::fs;
use std::path::{Path, PathBuf};

use tests::bins::cosim;
use tests::campaign::{campaign_args, hist_counts as counts};
use tests::scratch::{CampaignScratch, p};

/// Draws of [`spec`].
const DRAWS: usize = 6;

/// Six draws of the short scenario in four modes, dispersed about its initial state; the beta
/// actuator floats on about a third of them.
fn spec() -> String {
    format!(
        r#"
[campaign]
seed = 20261224
flights = 6
modes = ["linear", "qp", "unguided", "peg"]
clock = "lockstep"

[base]
file = "{}"

[dispersions]
"initial.h_m" = {{ dist = "normal", mean = 140468.8, sd = 200.0 }}
"initial.gamma_deg" = {{ dist = "normal", mean = 2.821, sd = 0.05 }}
"perturbation.kT" = {{ dist = "normal", mean = 0.97, sd = 0.03, lo = 0.9, hi = 1.05 }}
"perturbation.alpha_fault.kc" = {{ dist = "uniform", lo = 0.85, hi = 1.0 }}
"perturbation.beta_fault.kind" = {{ dist = "choice", values = ["none", "none", "float"] }}
"#,
        tests::scenarios::short_burn().display()
    )
}

/// The histograms a memory flight leaves empty: a message's travel.
const TRANSPORT: [&str; 3] = ["state_to_guidance", "command_to_plant", "end_to_end"];

/// Writes the spec `name` with `text` into `dir`.
fn write_spec(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    fs::write(&path, text).unwrap();
    path
}

#[test]
fn memory_and_processes_give_the_same_campaign() {
    let _slot = tests::cpu::lockstep_slot();
    let mut scratch = CampaignScratch::new("engine", "same");
    let spec = write_spec(&scratch.dir, "spec.toml", &spec());
    let mut outs = Vec::new();
    for (tag, engine) in [("memory", None), ("processes", Some("processes"))] {
        let out = scratch.dir.join(tag);
        let base = scratch.base(tag);
        let extra = engine.map_or(Vec::new(), |e| vec!["--engine", e]);
        tests::campaign::cosim_ok(&campaign_args(p(&spec), &out, "2", &base, &extra));
        let shard: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(out.join("shard.json")).unwrap()).unwrap();
        assert_eq!(shard["engine"], tag, "shard.json names the engine");
        outs.push(out);
    }
    let (memory, processes) = (&outs[0], &outs[1]);
    for name in ["rows.csv", "campaign.json", "campaign.csv"] {
        let a = fs::read(memory.join(name)).unwrap();
        let b = fs::read(processes.join(name)).unwrap();
        assert!(
            a == b,
            "{name} differs between the engines:\nmemory:\n{}\nprocesses:\n{}",
            String::from_utf8_lossy(&a),
            String::from_utf8_lossy(&b)
        );
    }
    let rows = fs::read_to_string(memory.join("rows.csv")).unwrap();
    assert_eq!(rows.lines().count(), 1 + DRAWS * 4, "{rows}");

    // The same folders kept (flown by the processes in both), and not every flight: the
    // others were flown in memory only.
    let (km, kp) = (
        tests::campaign::kept_flights(memory),
        tests::campaign::kept_flights(processes),
    );
    assert_eq!(km, kp, "kept folders");
    assert!(
        !km.is_empty(),
        "no flight kept: the re-flight is not tested"
    );
    assert!(km.len() < DRAWS * 4, "every flight kept: {km:?}");
    for k in &km {
        assert!(
            memory
                .join("flights")
                .join(k)
                .join("summary.json")
                .is_file(),
            "{k}: no summary.json in the memory engine's kept folder"
        );
    }

    // The histograms: every tag in both; the same counts (one compute time per cycle, one
    // wake lateness per tick, one slack per due tick), the transport's empty in memory.
    let (hm, hp) = (
        counts(&memory.join("hist.hlog")),
        counts(&processes.join("hist.hlog")),
    );
    assert_eq!(hm.keys().collect::<Vec<_>>(), hp.keys().collect::<Vec<_>>());
    for (tag, n) in &hm {
        let name = tag.split_once('.').map_or(tag.as_str(), |(_, n)| n);
        if TRANSPORT.contains(&name) {
            assert_eq!(*n, 0, "{tag}: a memory flight has no transport");
            assert!(hp[tag] > 0, "{tag}: the processes' transport is recorded");
        } else {
            assert_eq!(*n, hp[tag], "{tag}: count");
        }
    }
    assert!(hm["linear.compute"] > 0);
}

#[test]
fn memory_is_refused_where_only_the_processes_fly() {
    let scratch = CampaignScratch::new("engine", "refused");
    let realtime = write_spec(
        &scratch.dir,
        "realtime.toml",
        &spec().replace(r#"clock = "lockstep""#, r#"clock = "realtime""#),
    );
    let in_spec = write_spec(
        &scratch.dir,
        "in-spec.toml",
        &spec().replace(
            r#"clock = "lockstep""#,
            "clock = \"realtime\"\nengine = \"memory\"",
        ),
    );
    let lockstep = write_spec(&scratch.dir, "lockstep.toml", &spec());
    let cases: [(&Path, &[&str], &str); 3] = [
        (&realtime, &["--engine", "memory"], "realtime"),
        (&in_spec, &[], "[campaign] engine"),
        (
            &lockstep,
            &["--engine", "memory", "--launch-each"],
            "--launch-each",
        ),
    ];
    for (k, (spec, extra, needle)) in cases.iter().enumerate() {
        let out = scratch.dir.join(format!("out{k}"));
        let mut args = vec!["campaign", p(spec), "--out", p(&out)];
        args.extend(*extra);
        let o = cosim(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(err.contains("--engine processes"), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?}: {} was written", out.display());
    }
}
