//! Actuator faults the guidance is not told about: lock-in-place,
//! float and hard-over, on each axis, at three fault times across the ~46 s burn, flown
//! IPC-free in lockstep (the plant model and the guidance driver alternate exactly as the
//! processes do), unguided, linear and QP.
//!
//! `cargo test --release -p tests --test integration actuator_faults:: -- --nocapture` prints every case.

use guidance::best::{BestAchievable, best_achievable};
use guidance::driver::{Mission, mission};
use shared_types::messages::GuidanceMode;
use shared_types::scenario::{ActuatorFault, Scenario};
use shared_types::state::{Condition, TerminalErrors};
use shared_types::verdict::{judge, primary_miss};
use tests::fly_without_ipc;

/// The fault kinds of the family.
const KINDS: [(&str, ActuatorFault); 4] = [
    ("lock", ActuatorFault::LockInPlace),
    ("float", ActuatorFault::Float),
    ("hard-over+", ActuatorFault::HardOverMax),
    ("hard-over-", ActuatorFault::HardOverMin),
];

/// Fault times across the burn, s.
const TIMES: [f64; 3] = [10.0, 25.0, 40.0];

fn scenario(axis: usize, fault: ActuatorFault, t_s: f64) -> Scenario {
    let mut s = Scenario::default();
    if axis == 0 {
        s.perturbation.alpha_fault = fault;
    } else {
        s.perturbation.beta_fault = fault;
    }
    s.perturbation.fault_start_s = t_s;
    s
}

/// What one guided flight of the family fell short of (see [`stuck_actuator_family`]), as
/// text.
fn shortfalls(
    s: &Scenario,
    guided: &Flight,
    unguided: &Flight,
    best: &BestAchievable,
    command_max_deg: f64,
) -> Vec<String> {
    let mut out = Vec::new();
    let (g, u) = (guided.primary, unguided.primary);
    if g > u {
        out.push(format!("primary miss {g:.4e} > unguided {u:.4e}"));
    }
    if g > 1.10 * best.primary_miss {
        out.push(format!(
            "primary miss {g:.4e} > 1.1 x best {:.4e}",
            best.primary_miss
        ));
    }
    let tol = |c: Condition| s.guidance.tolerances.si(c);
    for &c in s.primary().iter().chain(s.secondary()) {
        let i = c.state_index();
        let best_met = best.miss[i].abs() <= tol(c);
        let met = |f: &Flight| {
            judge(s, &f.errors)
                .iter()
                .any(|o| o.condition == c && o.met)
        };
        if (best_met || met(unguided)) && !met(guided) {
            out.push(format!(
                "{} met by {} but not guided",
                c.name(),
                if best_met { "best" } else { "unguided" }
            ));
        }
    }
    if guided.max_cmd_deg > command_max_deg + 1e-9 {
        out.push(format!(
            "command {:.1} deg beyond the {command_max_deg} deg bound",
            guided.max_cmd_deg
        ));
    }
    out
}

/// A flown case of the family.
struct Flight {
    primary: f64,
    errors: TerminalErrors,
    fallbacks: u64,
    max_cmd_deg: f64,
    detected: String,
}

fn fly(s: &Scenario, m: &Mission, mode: GuidanceMode) -> Flight {
    let f = fly_without_ipc(s, m, mode).expect("the flight");
    let detected = f
        .detections
        .iter()
        .enumerate()
        .filter_map(|(c, d)| {
            d.map(|d| format!("{}:{}@{:.1}", ["a", "b"][c], d.model.name(), d.t_s))
        })
        .collect::<Vec<_>>()
        .join(",");
    Flight {
        primary: primary_miss(s, &f.errors),
        errors: f.errors,
        fallbacks: f.fallbacks,
        max_cmd_deg: f.max_node_angle_rad.to_degrees(),
        detected,
    }
}

/// The guided flights known to fall short of what a guided fault flight promises, `(kind, axis, fault time, mode)`:
/// reported, not tuned away (the test prints the numbers; EXPERIMENTS.md, "Actuator faults").
/// None since the degraded correction holds met conditions and predicts with 16 RK4
/// substeps (every guided flight within 3 % of the best achievable and below unguided);
/// the test fails on any flight that falls short again.
const KNOWN_SHORT: &[(&str, &str, f64, &str)] = &[];

/// What a guided fault flight promises: for each kind x axis x fault time, the guided flight's primary miss (gate
/// tolerances) is never larger than unguided and within 10 % of the best achievable from
/// the fault time; a condition unguided or best-achievable meets is met; no command leaves
/// the actuator bounds. Prints every case.
#[test]
fn stuck_actuator_family() {
    let _slot = tests::cpu::lockstep_slot();
    let m = mission(&Scenario::default()).expect("the mission");
    let a = Scenario::default().actuator;
    let command_max = a
        .alpha_max_deg
        .max(-a.alpha_min_deg)
        .max(a.beta_max_deg)
        .max(-a.beta_min_deg);
    let mut short = Vec::new();
    for (name, kind) in KINDS {
        for axis in 0..2 {
            for t in TIMES {
                let s = scenario(axis, kind, t);
                let un = fly(&s, &m, GuidanceMode::Unguided);
                let best = best_achievable(&s, &m, true).expect("the best-achievable solve");
                let axis_name = ["alpha", "beta"][axis];
                eprintln!(
                    "{name:10} {axis_name:5} t {t:4.1}: best {:.4e} (open loop {:.4e}) unguided {:.4e}",
                    best.primary_miss, best.open_loop_miss, un.primary
                );
                for (mode_name, mode) in
                    [("linear", GuidanceMode::Linear), ("qp", GuidanceMode::Qp)]
                {
                    let g = fly(&s, &m, mode);
                    let sf = shortfalls(&s, &g, &un, &best, command_max);
                    eprintln!(
                        "    {mode_name:6} {:.4e} ({:+.2} % of unguided, {:+.2} % of best) fb {:3} max cmd {:5.1} deg detected {} {}",
                        g.primary,
                        100.0 * (g.primary / un.primary - 1.0),
                        100.0 * (g.primary / best.primary_miss - 1.0),
                        g.fallbacks,
                        g.max_cmd_deg,
                        g.detected,
                        if sf.is_empty() {
                            "ok".to_string()
                        } else {
                            format!("SHORT: {}", sf.join("; "))
                        }
                    );
                    if !sf.is_empty() {
                        short.push((name, axis_name, t, mode_name));
                    }
                }
            }
        }
    }
    let known: Vec<_> = KNOWN_SHORT.to_vec();
    assert_eq!(
        short, known,
        "the cases short of the fault-flight promise changed"
    );
}

/// The paper's perturbations (Tables 4-7: thrust, effectiveness and both) are no actuator
/// fault: the detector must not declare one in any of them, guided linear or QP.
#[test]
fn no_fault_is_detected_in_the_paper_cases() {
    let _slot = tests::cpu::lockstep_slot();
    let kt = [0.85, 0.90, 0.95, 1.05, 1.10, 1.15].map(|k| (1.0, k));
    let kc = [0.70, 0.85, 0.90, 1.10, 1.15, 1.30].map(|k| (k, 1.0));
    let both = [
        (1.15, 1.05),
        (1.25, 1.10),
        (1.25, 1.05),
        (1.15, 1.10),
        (1.50, 0.95),
        (1.25, 0.90),
        (0.55, 0.55),
        (0.75, 0.55),
        (0.55, 0.75),
        (0.75, 0.75),
        (0.90, 0.90),
        (0.85, 0.85),
        (0.95, 0.95),
        (0.85, 0.95),
        (0.95, 0.85),
    ];
    let m = mission(&Scenario::default()).expect("the mission");
    for (kc, kt) in kt.iter().chain(&kc).chain(&both) {
        let mut s = Scenario::default();
        s.perturbation.k_t = *kt;
        s.perturbation = s.perturbation.with_kc(*kc);
        for mode in [GuidanceMode::Linear, GuidanceMode::Qp] {
            let f = fly_without_ipc(&s, &m, mode).expect("the flight");
            assert_eq!(
                f.detections,
                [None, None],
                "kc {kc} kT {kt} {mode:?}: a fault detected where there is none"
            );
        }
    }
}
