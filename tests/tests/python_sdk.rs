//! The Python SDK (`sdk/python`, package `pmpc_guidance`) against the product: its ctypes
//! structures have the Rust layouts, and its example guidance laws fly through `cosim run
//! --guidance-exec` in lockstep (the open-loop one bit-identical to the built-in unguided
//! flight, the closed-loop one correcting a 5 % thrust loss).
//!
//! The Python environment is a virtual environment under `target/` with the iceoryx2
//! binding of the crate's version (`sdk_env`).

mod common;
mod sdk_env;

use std::collections::BTreeMap;
use std::mem::{align_of, offset_of, size_of};
use std::path::Path;
use std::process::Command;
use std::time::Duration;

use common::*;
use iceoryx2::prelude::ZeroCopySend;
use serde_json::{Value, json};
use shared_types::messages::{CycleReport, GuidanceCommand, StateSample, TickReport};

const LOCKSTEP_LIMIT: Duration = Duration::from_secs(300);

/// `{"type_name", "size", "align", "fields": {name: {"offset", "size"}}}` of `$t`, as
/// `pmpc_guidance.messages.layout` gives it.
macro_rules! layout {
    ($t:ty; $($f:ident),+ $(,)?) => {{
        let z = <$t>::zeroed();
        let mut fields = serde_json::Map::new();
        $(fields.insert(
            stringify!($f).to_string(),
            json!({"offset": offset_of!($t, $f), "size": std::mem::size_of_val(&z.$f)}),
        );)+
        json!({
            // SAFETY: `type_name` only returns the pinned name.
            "type_name": unsafe { <$t as ZeroCopySend>::type_name() },
            "size": size_of::<$t>(),
            "align": align_of::<$t>(),
            "fields": fields,
        })
    }};
}

fn rust_layouts() -> BTreeMap<&'static str, Value> {
    BTreeMap::from([
        (
            "StateSample",
            layout!(StateSample; run_id, seq, tick, t_s, x, accel_sensed, u_applied,
                applied_cmd_seq, stamp_tick_start_ns, stamp_published_ns, engine_on, last,
                _reserved),
        ),
        (
            "GuidanceCommand",
            layout!(GuidanceCommand; run_id, seq, answers_tick, t0_s, tf_s, node_t_s, node_u,
                stamp_state_published_ns, stamp_state_received_ns, stamp_solve_start_ns,
                stamp_solve_end_ns, stamp_published_ns, predict_ns, linearize_ns, solve_ns,
                n_nodes, mode, status, _reserved),
        ),
        (
            "TickReport",
            layout!(TickReport; run_id, seq, tick, wake_lateness_ns, overrun_ns,
                applied_cmd_seq, applied_answers_tick, deadline_slack_ns, cmd_received_ns,
                cmd_published_ns, state_published_ns, rejected_messages, misses, deadline,
                saturated, last, _reserved),
        ),
        (
            "CycleReport",
            layout!(CycleReport; run_id, seq, answers_tick, predicted_miss,
                predicted_miss_after, target, kt_est, tf_s, predict_ns, linearize_ns,
                solve_ns, compute_ns, rejected_messages, corrections, qp_iterations,
                qp_active_rows, status, fallback_reason, last, secondary_pins),
        ),
    ])
}

/// Runs `script` with the SDK's Python and returns its stdout.
fn python(script: &str) -> String {
    let out = Command::new(sdk_env::python())
        .args(["-c", script])
        .env("PYTHONPATH", sdk_env::sdk_path())
        .output()
        .expect("starting the SDK's python");
    assert!(
        out.status.success(),
        "python failed: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn the_ctypes_structures_have_the_rust_layouts() {
    let text = python(
        "import json\nfrom pmpc_guidance.messages import MESSAGES, layout\n\
         print(json.dumps({n: layout(c) for n, c in MESSAGES.items()}))",
    );
    let py: Value = serde_json::from_str(text.trim()).expect("the layouts as JSON");
    for (name, rust) in rust_layouts() {
        assert_eq!(
            py[name], rust,
            "{name}: Python {:#} against Rust {rust:#}",
            py[name]
        );
    }
    assert_eq!(py.as_object().map(|o| o.len()), Some(4), "{py:#}");
}

#[test]
fn the_run_hash_is_the_rust_one() {
    let run = shared_types::service::validate_run_id("r20261224-101010-ab12").expect("run id");
    let text =
        python("from pmpc_guidance import fnv1a64\nprint(fnv1a64(b'r20261224-101010-ab12'))");
    assert_eq!(text.trim(), run.hash().to_string());
}

/// The `--guidance-exec` value that runs example `name` with the SDK's Python.
fn example(name: &str) -> String {
    format!(
        "{} {}",
        sdk_env::python().display(),
        sdk_env::repo().join("examples/python").join(name).display()
    )
}

/// A lockstep `cosim run` of `scenario` in `s` with `extra` flags; asserts success.
fn fly(s: &mut Scratch, tag: &str, scenario: &Path, extra: &[&str]) -> std::path::PathBuf {
    let run = s.run(tag);
    let out = s.path(tag);
    let mut args = vec![
        "--clock",
        "lockstep",
        "--no-plots",
        "--scenario",
        p(scenario),
    ];
    args.extend_from_slice(extra);
    cosim_run(s, &run, &out, &args, LOCKSTEP_LIMIT);
    out
}

#[test]
fn the_python_open_loop_law_flies_the_unguided_trajectory_byte_for_byte() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("sdk-open");
    let scenario = kt090_scenario();
    let builtin = fly(&mut s, "open-builtin", &scenario, &["--mode", "unguided"]);
    let brought = fly(
        &mut s,
        "open-py",
        &scenario,
        &["--guidance-exec", &example("open_loop.py")],
    );
    let a = std::fs::read(builtin.join("trajectory.csv")).expect("trajectory.csv");
    let b = std::fs::read(brought.join("trajectory.csv")).expect("trajectory.csv");
    assert!(a.len() > 1000, "a short trajectory");
    assert!(
        a == b,
        "the Python open loop's trajectory.csv differs from the unguided one"
    );
    // The monitor saw the brought guidance's cycle reports: terminal errors, and the same.
    let sa = read_json(&builtin.join("summary.json"));
    let sb = read_json(&brought.join("summary.json"));
    assert_eq!(
        sb["terminal"]["errors"]["dh_m"], sa["terminal"]["errors"]["dh_m"],
        "{sb:#}"
    );
    assert_eq!(uint(&sb, "/counts/deadline_misses"), 0, "{sb:#}");
}

/// Each primary miss (h, lat, V, gamma, chi) of a summary, in its own unit.
fn primary_misses(summary: &Value) -> [f64; 5] {
    ["dh_m", "dlat_deg", "dV_mps", "dgamma_deg", "dchi_deg"]
        .map(|k| num(summary, &format!("/terminal/errors/{k}")).abs())
}

#[test]
fn the_python_closed_loop_law_corrects_a_five_percent_thrust_loss() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("sdk-closed");
    let scenario = s.scenario("kT-0.95", "name = \"kT-0.95\"\n[perturbation]\nkT = 0.95\n");
    let unguided = fly(
        &mut s,
        "closed-unguided",
        &scenario,
        &["--mode", "unguided"],
    );
    let closed = fly(
        &mut s,
        "closed-py",
        &scenario,
        &["--guidance-exec", &example("closed_loop.py")],
    );
    let u = primary_misses(&read_json(&unguided.join("summary.json")));
    let c = primary_misses(&read_json(&closed.join("summary.json")));
    for (i, name) in ["h", "lat", "V", "gamma", "chi"].iter().enumerate() {
        assert!(
            c[i] * 10.0 <= u[i],
            "{name}: closed-loop miss {} is not 10x smaller than unguided {}",
            c[i],
            u[i]
        );
    }
    eprintln!(
        "primary misses (h m, lat deg, V m/s, gamma deg, chi deg): unguided {u:?}, closed loop {c:?}"
    );
}
