//! Actuator faults flown with perturbations, IPC-free in lockstep (the memory engine's
//! closed loop): the fault family of `actuator_faults.rs` (lock, float, hard-over) again with
//! a thrust error kT 0.97 or 1.03 over the whole burn, with the other axis at kc 0.90 from
//! the fault time (a combined fault), and from a dispersed initial state, as `cosim table`'s
//! fault section flies them ([`cosim::experiments::faults::perturb`]), unguided, linear and
//! QP, each against its best-achievable solve.
//!
//! `cargo test --release -p tests --test integration fault_perturbations:: -- --nocapture`
//! prints every case.

use cosim::batch::FlightSpec;
use cosim::experiments::faults::{FaultCase, Perturbation, fault_cases, fault_specs};
use guidance::best::best_achievable;
use guidance::driver::mission;
use shared_types::messages::GuidanceMode;
use shared_types::scenario::{ClockMode, Scenario};
use shared_types::verdict::primary_miss;
use tests::fly_without_ipc;

/// The faults of the family, `(kind, axis, fault time s)` as the table names them, each
/// flown with every perturbation of the table.
const FAULTS: [(&str, &str, f64); 3] = [
    ("lock", "alpha", 10.0),
    ("float", "beta", 10.0),
    ("hard-over-", "alpha", 25.0),
];

/// How far above the best achievable a guided primary miss may end.
const BEST_MARGIN: f64 = 1.10;

/// The flights known to fall short of the criterion, `(case id, mode)`: reported, not tuned
/// away (the test prints the numbers). A lock of alpha at 10 s after 3 % less thrust:
/// correcting the thrust error first moved alpha to where it then locked, and the
/// best-achievable solve starts from the reference flown open loop to the fault, which had
/// not moved it. The test fails when the set changes either way.
const KNOWN_SHORT: &[(&str, &str)] = &[
    ("fault-lock-alpha-10s-kT-0.97", "linear"),
    ("fault-lock-alpha-10s-kT-0.97", "qp"),
];

/// The family's cases, in the table's order, with the scenario the table flies for each
/// (its `cosim run` flags and perturbation, [`fault_specs`]).
fn family() -> Vec<(FaultCase, Scenario)> {
    let cases: Vec<FaultCase> = fault_cases(true)
        .into_iter()
        .filter(|c| {
            c.perturbation != Perturbation::None && FAULTS.contains(&(c.kind, c.axis, c.t_s))
        })
        .collect();
    let flight = |id: String, _label: String, flags: &[&str]| {
        FlightSpec::from_run_flags(&id, ClockMode::Lockstep, flags, id.clone().into())
    };
    let specs = fault_specs(&cases, &["unguided"], flight, None).expect("the specs");
    cases
        .into_iter()
        .zip(specs.into_iter().map(|s| s.scenario))
        .collect()
}

/// For each fault x perturbation of `cosim table`'s fault section (kT 0.97 and 1.03, the
/// other axis at kc 0.90, a dispersed initial state): every guided (linear, QP) flight's
/// primary miss (gate tolerances) within 10 % of the best achievable from the fault time,
/// and with kT = kc = 1 (the dispersed initial state) no larger than unguided; every guided
/// flight declares the fault on its axis with the right model. The flights short of the
/// criterion are exactly [`KNOWN_SHORT`]. Prints every case with its detection delay and
/// fallbacks.
#[test]
fn faults_with_perturbations_against_their_best_achievable() {
    let _slot = tests::cpu::lockstep_slot();
    let family = family();
    assert_eq!(
        family.len(),
        FAULTS.len() * 4,
        "every fault x 4 perturbations"
    );
    let mut short = Vec::new();
    let mut undetected = Vec::new();
    for (c, s) in &family {
        let axis = usize::from(c.axis == "beta");
        let model = match c.kind {
            "lock" => "held",
            "float" => "float",
            _ => "hard-over",
        };
        let p = c.perturbation;
        let m = mission(s).expect("the mission");
        let un = fly_without_ipc(s, &m, GuidanceMode::Unguided).expect("the flight");
        let un_miss = primary_miss(s, &un.errors);
        let best = best_achievable(s, &m, true).expect("the best-achievable solve");
        eprintln!(
            "{}: best {:.4e} unguided {un_miss:.4e}",
            c.id, best.primary_miss
        );
        for (mode_name, mode) in [("linear", GuidanceMode::Linear), ("qp", GuidanceMode::Qp)] {
            let g = fly_without_ipc(s, &m, mode).expect("the flight");
            let miss = primary_miss(s, &g.errors);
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
            eprintln!(
                "    {mode_name:6} {miss:.4e} ({:+.2} % of best, {:+.2} % of unguided) detected {} delay {} fb {:3} other axis {} {}",
                100.0 * (miss / best.primary_miss - 1.0),
                100.0 * (miss / un_miss - 1.0),
                on_axis.map_or("none", |d| d.model.name()),
                on_axis.map_or("—".to_string(), |d| format!("{:.2} s", d.t_s - c.t_s)),
                g.fallbacks,
                g.detections[1 - axis].map_or("none", |d| d.model.name()),
                if why.is_empty() {
                    "ok".to_string()
                } else {
                    format!("SHORT: {}", why.join("; "))
                }
            );
            if !why.is_empty() {
                short.push((c.id.clone(), mode_name));
            }
            if on_axis.map(|d| d.model.name()) != Some(model) {
                undetected.push(format!("{} {mode_name}", c.id));
            }
        }
    }
    assert!(
        undetected.is_empty(),
        "faults not declared on their axis with their model: {undetected:?}"
    );
    let known: Vec<(String, &str)> = KNOWN_SHORT
        .iter()
        .map(|&(id, m)| (id.to_string(), m))
        .collect();
    assert_eq!(short, known, "the flights short of the criterion changed");
}
