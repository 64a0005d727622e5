//! `cosim campaign` with the mode `brought`: the same draws flown by the built-in unguided
//! mode and by the Python SDK's open-loop law (`--guidance-exec`), side by side. The open-loop
//! law flies the reference exactly as the unguided mode does, so every brought row of
//! `rows.csv` equals its unguided row in every numeric column, bit for bit, except the
//! terminal errors of the three angles: the law reports the target it read in degrees from
//! `reference.json` and turned back into radians, which can differ from the built-in target
//! in the last bit, so those errors are equal to 1e-12 deg. shard.json and campaign.json name
//! the program. `brought` without a program, and a program
//! without `brought`, are usage errors (exit 2) that write nothing.
//!
//! Three draws only: each brought flight pays the Python start-up.

use crate::sdk_env;

use std::fs;
use std::path::Path;

use tests::bins::cosim;
use tests::campaign::{campaign_args, cosim_ok};
use tests::scratch::{CampaignScratch, p};

/// Three draws of a dispersed thrust loss on the short scenario (`scenarios/short-burn.toml`:
/// the promise is about the brought law's flight, not the whole ascent), unguided and brought.
fn spec() -> String {
    format!(
        r#"
[campaign]
seed = 5
flights = 3
modes = ["unguided", "brought"]

[base]
file = "{}"

[dispersions]
"perturbation.kT" = {{ dist = "uniform", lo = 0.93, hi = 0.97 }}
"initial.gamma_deg" = {{ dist = "uniform", lo = 2.80, hi = 2.84 }}
"#,
        tests::scenarios::short_burn().display()
    )
}

/// The terminal errors of the angles, against a target the brought law rebuilt from degrees.
const ANGLE_ERRORS: [&str; 3] = ["dlon_deg", "dlat_deg", "dchi_deg"];
/// How far apart those may be, deg: a few last bits of an angle of order 1 rad.
const ANGLE_ROUNDING_DEG: f64 = 1e-12;

/// The `--guidance-exec` value of the SDK's open-loop example.
fn open_loop() -> String {
    format!(
        "{} {}",
        sdk_env::python().display(),
        sdk_env::repo()
            .join("examples/python/open_loop.py")
            .display()
    )
}

/// `rows.csv` as its header and its rows.
fn rows(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = fs::read_to_string(dir.join("rows.csv")).expect("rows.csv");
    let mut lines = text
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect());
    let header: Vec<String> = lines.next().expect("a header");
    (header, lines.collect())
}

#[test]
fn a_brought_open_loop_law_flies_every_draw_as_the_unguided_mode_does() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = CampaignScratch::new("brought", "open");
    let spec = s.file("spec.toml", &spec());
    let out = s.path("out");
    let law = open_loop();
    let base = s.base("b-open");
    cosim_ok(&campaign_args(
        &spec,
        &out,
        "2",
        &base,
        &["--guidance-exec", &law],
    ));
    let (header, rows) = rows(&out);
    assert_eq!(rows.len(), 6, "{rows:?}");
    let col = |name: &str| header.iter().position(|h| h == name);
    let mode = col("mode").expect("a mode column");
    let verdict = col("verdict").expect("a verdict column");
    let mut compared = 0;
    for pair in rows.chunks(2) {
        let (u, b) = (&pair[0], &pair[1]);
        assert_eq!(
            (u[mode].as_str(), b[mode].as_str()),
            ("unguided", "brought")
        );
        assert_eq!(u[0], b[0], "one draw per pair");
        assert_ne!(b[verdict], "failed", "{header:?}\n{b:?}");
        for (k, name) in header.iter().enumerate() {
            let Ok(x) = u[k].parse::<f64>() else {
                // The verdict and the conditions' outcomes are the same too.
                if k != mode {
                    assert_eq!(u[k], b[k], "flight {}: column {name}", u[0]);
                }
                continue;
            };
            if ANGLE_ERRORS.contains(&name.as_str()) {
                let y: f64 = b[k].parse().expect("a number");
                assert!(
                    (x - y).abs() <= ANGLE_ROUNDING_DEG,
                    "flight {}: column {name}: {x} against {y}",
                    u[0]
                );
            } else {
                assert_eq!(u[k], b[k], "flight {}: column {name}", u[0]);
            }
            compared += 1;
        }
    }
    // Per pair: the index, two draws, the exit, the cut-off, seven errors, six counts.
    assert_eq!(compared, 3 * 18, "numeric cells compared");
    let record = |f: &str| -> serde_json::Value {
        serde_json::from_str(&fs::read_to_string(out.join(f)).expect(f)).expect(f)
    };
    for f in ["shard.json", "campaign.json"] {
        let r = record(f);
        assert_eq!(
            r["modes"],
            serde_json::json!(["unguided", "brought"]),
            "{f}"
        );
        let prog = r["guidance_program"].as_str().unwrap_or_default();
        assert!(
            prog.ends_with("examples/python/open_loop.py"),
            "{f}: {prog:?}"
        );
    }
    assert!(
        record("campaign.json")["per_mode"]["brought"].is_object(),
        "campaign.json has no statistics of the mode brought"
    );
}

#[test]
fn brought_and_a_program_go_together_or_nothing_is_written() {
    let s = CampaignScratch::new("brought", "usage");
    let no_program = s.file("brought.toml", &spec());
    let no_brought = s.file(
        "linear.toml",
        &spec().replace("\"unguided\", \"brought\"", "\"linear\""),
    );
    let keyed = s.file(
        "keyed.toml",
        &spec().replace(
            "modes = [\"unguided\", \"brought\"]",
            "modes = [\"linear\"]\nguidance_exec = \"/bin/true\"",
        ),
    );
    let cases: [(&str, &[&str], &[&str]); 3] = [
        (
            &no_program,
            &[],
            &["campaign.modes", "--guidance-exec", "guidance_exec"],
        ),
        (
            &no_brought,
            &["--guidance-exec", "/bin/true"],
            &["--guidance-exec", "brought"],
        ),
        (&keyed, &[], &["campaign.guidance_exec", "brought"]),
    ];
    for (i, (spec, extra, words)) in cases.iter().enumerate() {
        let out = s.dir.join(format!("out-{i}"));
        let mut args = vec!["campaign", spec, "--out", p(&out)];
        args.extend_from_slice(extra);
        let o = cosim(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        for w in *words {
            assert!(err.contains(w), "{args:?}: {w:?} not in {err}");
        }
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
        let flight = cosim(
            &[
                &["campaign", "flight", spec, "--index", "0", "--out", p(&out)],
                *extra,
            ]
            .concat(),
        );
        assert_eq!(flight.status.code(), Some(2), "campaign flight {args:?}");
        assert!(
            !out.exists(),
            "campaign flight {args:?} wrote {}",
            out.display()
        );
    }
}

/// `campaign slurm` and `campaign k8s` pass `--guidance-exec` on to every shard as one shell
/// word, and refuse a program without the mode `brought`.
#[test]
fn the_cluster_scripts_pass_the_program_on() {
    let s = CampaignScratch::new("brought", "cluster");
    let spec_file = s.file("spec.toml", &spec());
    let out = s.dir.join("slurm-out");
    let o = cosim(&[
        "campaign",
        "slurm",
        &spec_file,
        "--shards",
        "3",
        "--out",
        p(&out),
        "--guidance-exec",
        "/opt/law/run --gain 2",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let script = fs::read_to_string(out.join("slurm/campaign.sbatch")).expect("the array script");
    assert!(
        script.contains("--guidance-exec '/opt/law/run --gain 2'"),
        "{script}"
    );
    let k8s = |spec: &str| {
        cosim(&[
            "campaign",
            "k8s",
            spec,
            "--shards",
            "3",
            "--guidance-exec",
            "/opt/law/run",
        ])
    };
    let o = k8s(&spec_file);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let manifest = String::from_utf8_lossy(&o.stdout);
    assert!(
        manifest.contains("--guidance-exec '/opt/law/run'"),
        "{manifest}"
    );
    let builtin = s.file(
        "linear.toml",
        &spec().replace("\"unguided\", \"brought\"", "\"linear\""),
    );
    let o = k8s(&builtin);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("brought"), "{err}");
    assert!(o.stdout.is_empty(), "a manifest was printed");
}
