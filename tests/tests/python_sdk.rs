//! The Python SDK (`sdk/python`, package `pmpc_guidance`) against the product: its ctypes
//! structures have the Rust layouts, and its example guidance laws fly through `cosim run
//! --guidance-exec` in lockstep (the open-loop one bit-identical to the built-in unguided
//! flight, the closed-loop one correcting a 5 % thrust loss) and the closed-loop one in real
//! time (every deadline kept, the trajectory the lockstep one).
//!
//! The Python environment is a virtual environment under `target/` with the iceoryx2
//! binding of the crate's version (`sdk_env`).

use crate::common;
use crate::sdk_env;

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use common::*;
use serde_json::{Value, json};
use shared_types::messages::{WireLayout, wire_layouts};

const LOCKSTEP_LIMIT: Duration = Duration::from_secs(300);

/// `{"type_name", "size", "align", "fields": {name: {"offset", "size"}}}` of one message,
/// as `pmpc_guidance.messages.layout` gives it.
fn layout_json(rust: &WireLayout) -> Value {
    let fields: serde_json::Map<String, Value> = rust
        .fields
        .iter()
        .map(|f| {
            (
                f.name.to_string(),
                json!({"offset": f.offset, "size": f.size}),
            )
        })
        .collect();
    json!({
        "type_name": rust.type_name,
        "size": rust.size,
        "align": rust.align,
        "fields": fields,
    })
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
    for layout in wire_layouts() {
        let (name, rust) = (layout.name, layout_json(&layout));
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

/// A lockstep `cosim run` of `scenario` with `extra` flags into the scratch folder `tag`.
fn fly(s: &mut Scratch, tag: &str, scenario: &Path, extra: &[&str]) -> std::path::PathBuf {
    fly_lockstep(s, tag, scenario, extra, LOCKSTEP_LIMIT)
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
    assert_same_trajectory(&builtin, &brought, "the Python open loop");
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

/// Asserts that every primary miss of the closed loop `c` is at least 10x smaller than the
/// unguided flight's `u` (`what`: which closed-loop flight).
fn assert_ten_times_smaller(c: &[f64; 5], u: &[f64; 5], what: &str) {
    for (i, name) in ["h", "lat", "V", "gamma", "chi"].iter().enumerate() {
        assert!(
            c[i] * 10.0 <= u[i],
            "{name}: {what} miss {} is not 10x smaller than unguided {}",
            c[i],
            u[i]
        );
    }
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
    assert_ten_times_smaller(&c, &u, "closed-loop");
    eprintln!(
        "primary misses (h m, lat deg, V m/s, gamma deg, chi deg): unguided {u:?}, closed loop {c:?}"
    );
}

/// The Python closed-loop law in real time on the short scenario (the plant at 100 Hz, the
/// law at 10 Hz, its command due one tick after its state), alone on the machine's test
/// suite so that no neighbour takes its cores: no deadline missed, the trajectory
/// byte-identical to the same law's lockstep flight (which the mission test above shows
/// correcting), the law's compute latency recorded, and the latency plot drawn.
#[test]
fn the_python_closed_loop_law_keeps_every_deadline_in_real_time() {
    let mut s = Scratch::new("sdk-realtime");
    let scenario = tests::scenarios::short_burn();
    let law = example("closed_loop.py");
    let lockstep = {
        let _slot = tests::cpu::lockstep_slot();
        fly(&mut s, "ls-py", &scenario, &["--guidance-exec", &law])
    };
    let _slot = tests::cpu::exclusive_slot();
    let (run, out) = (s.run("rt-py"), s.path("rt-py"));
    let args = [
        "--clock",
        "realtime",
        "--scenario",
        p(&scenario),
        "--guidance-exec",
        law.as_str(),
    ];
    cosim_run(&s, &run, &out, &args, LOCKSTEP_LIMIT);
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["clock"], "realtime", "{summary:#}");
    assert_eq!(summary["mode"], "brought", "{summary:#}");
    assert_eq!(uint(&summary, "/counts/deadline_misses"), 0, "{summary:#}");
    assert!(
        uint(&summary, "/latency_ns/compute/count") > 0,
        "no compute latency recorded: {summary:#}"
    );
    assert!(
        out.join("plots").join("latency.svg").is_file(),
        "no plots/latency.svg"
    );
    assert_same_trajectory(&lockstep, &out, "the Python law in real time");
    eprintln!(
        "real time: compute p99 {} ns, max {} ns",
        uint(&summary, "/latency_ns/compute/p99"),
        uint(&summary, "/latency_ns/compute/max")
    );
}
