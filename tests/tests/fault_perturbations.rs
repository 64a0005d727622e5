//! Actuator faults flown with perturbations, IPC-free in lockstep (the memory engine's
//! closed loop): the fault family of `actuator_faults.rs` (lock, float, hard-over) again with
//! a thrust error kT 0.97 or 1.03 over the whole burn, with the other axis at kc 0.90 from
//! the fault time (a combined fault), and from a dispersed initial state, as `cosim table`'s
//! fault section flies them ([`cosim::experiments::faults::perturb`]), unguided, linear and
//! QP, each against its best-achievable solve.
//!
//! `cargo test --release -p tests --test integration fault_perturbations:: -- --nocapture`
//! prints every case.

use cosim::experiments::faults::perturb::{OTHER_AXIS_KC, Perturbation, THRUST_SCALES};
use guidance::best::best_achievable;
use guidance::driver::mission;
use shared_types::messages::GuidanceMode;
use shared_types::scenario::{ActuatorFault, Scenario};
use shared_types::verdict::primary_miss;
use tests::fly_without_ipc;

/// The faults of the family: (name, axis, fault, fault time s, what the guidance must
/// declare on that axis).
const FAULTS: [(&str, usize, ActuatorFault, f64, &str); 3] = [
    ("lock", 0, ActuatorFault::LockInPlace, 10.0, "held"),
    ("float", 1, ActuatorFault::Float, 10.0, "float"),
    (
        "hard-over-",
        0,
        ActuatorFault::HardOverMin,
        25.0,
        "hard-over",
    ),
];

/// How far above the best achievable a guided primary miss may end.
const BEST_MARGIN: f64 = 1.10;

/// The flights known to fall short of the criterion, `(fault, perturbation, mode)`: reported,
/// not tuned away (the test prints the numbers). A lock of alpha at 10 s after 3 % less
/// thrust: correcting the thrust error first moved alpha to where it then locked, and
/// the best-achievable solve starts from the reference flown open loop to the fault, which
/// had not moved it. The test fails when the set changes either way.
const KNOWN_SHORT: &[(&str, &str, &str)] =
    &[("lock", "kT 0.97", "linear"), ("lock", "kT 0.97", "qp")];

/// The perturbations of the family: both thrust scales, the combined fault, one dispersed
/// initial state.
fn perturbations() -> Vec<Perturbation> {
    THRUST_SCALES
        .iter()
        .map(|&k| Perturbation::Thrust(k))
        .chain([
            Perturbation::OtherAxisKc(OTHER_AXIS_KC),
            Perturbation::Dispersed(3),
        ])
        .collect()
}

/// For each fault x perturbation: every guided (linear, QP) flight's primary miss (gate
/// tolerances) within 10 % of the best achievable from the fault time, and with kT = kc = 1
/// (the dispersed initial state) no larger than unguided; every guided flight declares the
/// fault on its axis with the right model. The flights short of the criterion are exactly
/// [`KNOWN_SHORT`]. Prints every case with its detection delay and fallbacks.
#[test]
fn faults_with_perturbations_against_their_best_achievable() {
    let _slot = tests::cpu::lockstep_slot();
    let mut short = Vec::new();
    let mut undetected = Vec::new();
    for p in perturbations() {
        for (name, axis, fault, t_s, model) in FAULTS {
            let mut s = Scenario::default();
            s.perturbation.k_t = p.k_t();
            if axis == 0 {
                s.perturbation.alpha_fault = fault;
            } else {
                s.perturbation.beta_fault = fault;
            }
            s.perturbation.fault_start_s = t_s;
            p.apply(&mut s, axis);
            s.validate().expect("a valid scenario");
            let m = mission(&s).expect("the mission");
            let un = fly_without_ipc(&s, &m, GuidanceMode::Unguided).expect("the flight");
            let un_miss = primary_miss(&s, &un.errors);
            let best = best_achievable(&s, &m, true).expect("the best-achievable solve");
            let axis_name = ["alpha", "beta"][axis];
            eprintln!(
                "{name:10} {axis_name:5} t {t_s:4.1} {:14}: best {:.4e} unguided {un_miss:.4e}",
                p.text(),
                best.primary_miss
            );
            for (mode_name, mode) in [("linear", GuidanceMode::Linear), ("qp", GuidanceMode::Qp)] {
                let g = fly_without_ipc(&s, &m, mode).expect("the flight");
                let miss = primary_miss(&s, &g.errors);
                let mut why = Vec::new();
                if miss > BEST_MARGIN * best.primary_miss {
                    why.push(format!(
                        "{:+.1} % of best",
                        100.0 * (miss / best.primary_miss - 1.0)
                    ));
                }
                if p.judged_against_unguided() && miss > un_miss {
                    why.push(format!(
                        "{:+.1} % of unguided",
                        100.0 * (miss / un_miss - 1.0)
                    ));
                }
                let on_axis = g.detections[axis];
                let delay = on_axis.map(|d| d.t_s - t_s);
                eprintln!(
                    "    {mode_name:6} {miss:.4e} ({:+.2} % of best, {:+.2} % of unguided) detected {} delay {} fb {:3} other axis {} {}",
                    100.0 * (miss / best.primary_miss - 1.0),
                    100.0 * (miss / un_miss - 1.0),
                    on_axis.map_or("none", |d| d.model.name()),
                    delay.map_or("—".to_string(), |d| format!("{d:.2} s")),
                    g.fallbacks,
                    g.detections[1 - axis].map_or("none", |d| d.model.name()),
                    if why.is_empty() {
                        "ok".to_string()
                    } else {
                        format!("SHORT: {}", why.join("; "))
                    }
                );
                if !why.is_empty() {
                    short.push((name, p.text(), mode_name));
                }
                if on_axis.map(|d| d.model.name()) != Some(model) {
                    undetected.push(format!("{name} {axis_name} {} {mode_name}", p.text()));
                }
            }
        }
    }
    assert!(
        undetected.is_empty(),
        "faults not declared on their axis with their model: {undetected:?}"
    );
    let known: Vec<(&str, String, &str)> = KNOWN_SHORT
        .iter()
        .map(|&(f, p, m)| (f, p.to_string(), m))
        .collect();
    assert_eq!(short, known, "the flights short of the criterion changed");
}
