//! Actuator faults the guidance is not told about (issue 13, acceptance 4): lock-in-place,
//! float and hard-over, on each axis, at three fault times across the ~46 s burn, flown
//! IPC-free in lockstep (the plant model and the guidance driver alternate exactly as the
//! processes do), unguided, linear and QP.
//!
//! `cargo test --release -p tests --test actuator_faults -- --nocapture` prints every case.

use guidance::best::best_achievable;
use guidance::driver::{Mission, mission};
use shared_types::messages::GuidanceMode;
use shared_types::scenario::{ActuatorFault, Scenario};
use shared_types::state::TerminalErrors;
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

/// The norm of the primary errors in gate tolerances.
fn primary_miss(s: &Scenario, e: &TerminalErrors) -> f64 {
    shared_types::verdict::judge(s, e)
        .iter()
        .filter(|o| o.priority == "primary")
        .map(|o| (o.miss / o.tolerance).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn fly(s: &Scenario, m: &Mission, mode: GuidanceMode) -> (f64, TerminalErrors, u64, f64, String) {
    let f = fly_without_ipc(s, m, mode).expect("the flight");
    let det = f
        .detections
        .iter()
        .enumerate()
        .filter_map(|(c, d)| {
            d.map(|d| format!("{}:{}@{:.1}", ["a", "b"][c], d.model.name(), d.t_s))
        })
        .collect::<Vec<_>>()
        .join(",");
    (
        primary_miss(s, &f.errors),
        f.errors,
        f.fallbacks,
        f.max_node_angle_rad.to_degrees(),
        det,
    )
}

#[test]
fn stuck_actuator_family() {
    let m = mission(&Scenario::default()).expect("the mission");
    for (name, kind) in KINDS {
        for axis in 0..2 {
            for t in TIMES {
                let s = scenario(axis, kind, t);
                let un = fly(&s, &m, GuidanceMode::Unguided);
                let lin = fly(&s, &m, GuidanceMode::Linear);
                let qp = fly(&s, &m, GuidanceMode::Qp);
                let best = best_achievable(&s, &m, true).expect("the best-achievable solve");
                eprintln!(
                    "{name:11} {} t {t:4.1}: best {:10.3e} (open {:10.3e}, {} corr) unguided {:10.3e} linear {:10.3e} (fb {}, max {:.1} deg, {}) qp {:10.3e} (fb {}, max {:.1} deg, {})",
                    ["alpha", "beta"][axis],
                    best.primary_miss,
                    best.open_loop_miss,
                    best.corrections,
                    un.0,
                    lin.0,
                    lin.2,
                    lin.3,
                    lin.4,
                    qp.0,
                    qp.2,
                    qp.3,
                    qp.4
                );
            }
        }
    }
}

/// The paper's perturbations (Tables 4-7: thrust, effectiveness and both) are no actuator
/// fault: the detector must not declare one in any of them, guided linear or QP.
#[test]
fn no_fault_is_detected_in_the_paper_cases() {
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
