//! Actuator fault detection in flights of the real binaries (lockstep): a healthy axis is
//! never taken for a faulty one, not even one that chatters at its rate limit, and true
//! faults, flown with thrust and effectiveness errors on the other axis, are detected with
//! the right model within the module's detection-time bounds (`guidance::fault_detect`). Each
//! flight's `guidance.json` says what was detected.
//!
//! `cargo test --release -p tests --test integration fault_detection:: -- --nocapture`
//! prints every flight's detections.

use crate::common;

use std::path::Path;
use std::time::Duration;

use common::*;
use guidance::fault_detect::{GAIN_RANGE, PERSIST_S, STILL_S, TOLERANCE_RAD};
use tests::cpu::lockstep_slot;

const LIMIT: Duration = Duration::from_secs(120);
/// The guidance period of these flights (10 ticks of 10 ms), s.
const T: f64 = 0.1;
/// The actuator's rate limit, deg/s (the scenario default).
const RATE_DPS: f64 = 20.0;

/// One flight of the family.
struct Case {
    name: &'static str,
    /// The scenario's `[guidance]` mode.
    mode: &'static str,
    k_t: f64,
    fault_start_s: f64,
    /// `kind` (and `kc`) of each axis's fault, as the scenario spells them.
    faults: [&'static str; 2],
    /// The faulty axis and the model it must be detected with; `None`: no true fault.
    expect: Option<(usize, &'static str)>,
}

const AXES: [&str; 2] = ["alpha", "beta"];

/// A healthy beta that chatters at its rate limit beside a hard-over of alpha; true faults
/// of each kind with kT and kc away from 1 (the other axis with a loss or gain of
/// effectiveness that starts with the fault, which must stay "follows"); a healthy QP
/// flight with a thrust loss.
const FAMILY: [Case; 6] = [
    Case {
        name: "hard-over-alpha-chatter-beta",
        mode: "qp",
        k_t: 1.0,
        fault_start_s: 15.0,
        faults: ["kind = \"hard_over_max\"", "kind = \"none\""],
        expect: Some((0, "hard-over")),
    },
    Case {
        name: "lock-beta-kT090-kc085",
        mode: "linear",
        k_t: 0.90,
        fault_start_s: 10.0,
        faults: ["kind = \"loe\"\nkc = 0.85", "kind = \"lock_in_place\""],
        expect: Some((1, "held")),
    },
    Case {
        name: "float-alpha-kT105-kc125",
        mode: "qp",
        k_t: 1.05,
        fault_start_s: 25.0,
        faults: ["kind = \"float\"", "kind = \"loe\"\nkc = 1.25"],
        expect: Some((0, "float")),
    },
    Case {
        name: "hard-over-min-alpha-kT110-kc130",
        mode: "linear",
        k_t: 1.10,
        fault_start_s: 25.0,
        faults: ["kind = \"hard_over_min\"", "kind = \"loe\"\nkc = 1.3"],
        expect: Some((0, "hard-over")),
    },
    Case {
        name: "hard-over-min-beta-kT095-kc070",
        mode: "qp",
        k_t: 0.95,
        fault_start_s: 40.0,
        faults: ["kind = \"loe\"\nkc = 0.7", "kind = \"hard_over_min\""],
        expect: Some((1, "hard-over")),
    },
    Case {
        name: "healthy-qp-kT085",
        mode: "qp",
        k_t: 0.85,
        fault_start_s: 0.0,
        faults: ["kind = \"none\"", "kind = \"none\""],
        expect: None,
    },
];

fn scenario_body(c: &Case) -> String {
    format!(
        "name = \"{}\"\n[guidance]\nmode = \"{}\"\n[perturbation]\nkT = {}\nfault_start_s = {}\n\
         [perturbation.alpha_fault]\n{}\n[perturbation.beta_fault]\n{}\n",
        c.name, c.mode, c.k_t, c.fault_start_s, c.faults[0], c.faults[1]
    )
}

/// The flown angles, deg, of every tick: `[alpha, beta]` per row, and the times.
fn flown(out: &Path) -> (Vec<f64>, Vec<[f64; 2]>) {
    let traj = Csv::load(&out.join("trajectory.csv"));
    let (a, b) = (traj.floats("alpha_deg"), traj.floats("beta_deg"));
    (
        traj.floats("t_s"),
        a.into_iter().zip(b).map(|(a, b)| [a, b]).collect(),
    )
}

/// The longest run of consecutive guidance samples (every 10th tick) at which axis `c` is
/// still (moved under 1e-3 deg since the previous sample) although it moved more than 0.1
/// deg between them: what a detector judging the samples alone takes for a held axis.
fn still_only_at_samples(angles: &[[f64; 2]], c: usize) -> usize {
    let (mut run, mut longest) = (0, 0);
    for k in (10..angles.len()).step_by(10) {
        let moved = angles[k - 10..k]
            .iter()
            .any(|a| (a[c] - angles[k][c]).abs() > 0.1);
        if (angles[k][c] - angles[k - 10][c]).abs() < 1e-3 && moved {
            run += 1;
            longest = longest.max(run);
        } else {
            run = 0;
        }
    }
    longest
}

/// The module's detection-time bound for the fault of `case` on axis `c`, from the angle
/// `u_f` (deg) the axis flew at the fault: a hard-over or a float that must slew through 0
/// first adds that slew; a hard-over away from 0 leaves what the largest gain explains after
/// `((k_hi - 1) |u_F| + tolerance) / rate`; then the persistence (or, for a float that
/// stops at 0, the still time) and a sample. One more period: the command moves while the
/// axis slews.
fn bound_s(model: &str, u_f: f64, toward: f64) -> f64 {
    let tol = TOLERANCE_RAD.to_degrees();
    let slew = match model {
        "float" => u_f.abs() / RATE_DPS + STILL_S,
        _ if u_f * toward < 0.0 => u_f.abs() / RATE_DPS,
        _ => ((GAIN_RANGE.1 - 1.0) * u_f.abs() + tol) / RATE_DPS,
    };
    slew + PERSIST_S + 3.0 * T
}

#[test]
fn no_healthy_axis_is_detected_and_true_faults_are_detected_in_time() {
    let _slot = lockstep_slot();
    let mut s = Scratch::new("detect");
    let mut failures = Vec::new();
    for (i, case) in FAMILY.iter().enumerate() {
        let scenario = s.scenario(case.name, &scenario_body(case));
        let out = fly_lockstep(&mut s, &format!("det{i}"), &scenario, &[], LIMIT);
        let gj = read_json(&out.join("guidance.json"));
        let faults = gj["actuator_faults"]
            .as_array()
            .unwrap_or_else(|| panic!("{}: no actuator_faults in {gj:#}", case.name))
            .clone();
        println!(
            "{}: {} fallbacks, detected {}",
            case.name,
            uint(&gj, "/fallbacks"),
            serde_json::Value::Array(faults.clone())
        );
        let (t, angles) = flown(&out);
        for d in &faults {
            let axis = d["axis"].as_str().unwrap_or("?");
            let is_true = case.expect.is_some_and(|(c, _)| AXES[c] == axis);
            if !is_true {
                failures.push(format!("{}: healthy {axis} detected: {d}", case.name));
            }
        }
        if case.name == "hard-over-alpha-chatter-beta" {
            // The flight still shows the history that fooled a detector judging samples
            // alone: beta still at the samples for 0.5 s while chattering between them.
            let run = still_only_at_samples(&angles, 1);
            assert!(
                run as f64 * T >= STILL_S,
                "{}: beta no longer chatters at the samples (longest run {run}): the flight \
                 no longer tests what it is here for",
                case.name
            );
        }
        let Some((c, model)) = case.expect else {
            continue;
        };
        let Some(d) = faults.iter().find(|d| d["axis"] == AXES[c]) else {
            failures.push(format!("{}: {} not detected", case.name, AXES[c]));
            continue;
        };
        if d["model"] != model {
            failures.push(format!(
                "{}: detected as {}, not {model}",
                case.name, d["model"]
            ));
        }
        let at = num(d, "/detected_at_s");
        let k_fault = t
            .iter()
            .position(|&ts| ts >= case.fault_start_s - 1e-9)
            .expect("the fault time is in the flight");
        let u_f = angles[k_fault][c];
        // Where a hard-over or a float drives the axis.
        let toward = match case.faults[c] {
            f if f.contains("hard_over_max") => 1.0,
            f if f.contains("hard_over_min") => -1.0,
            _ => 0.0,
        };
        let late = at - case.fault_start_s;
        if model == "held" {
            // A lock's bound depends on how the command moves after the fault, which the run
            // folder does not record; this family's locks are detected within a few periods
            // of the still time.
            if late > STILL_S + 2.0 {
                failures.push(format!("{}: lock detected {late:.2} s late", case.name));
            }
        } else if late <= 0.0 || late > bound_s(model, u_f, toward) {
            failures.push(format!(
                "{}: detected {late:.2} s after the fault, bound {:.2} s (u_F {u_f:.2} deg)",
                case.name,
                bound_s(model, u_f, toward)
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
