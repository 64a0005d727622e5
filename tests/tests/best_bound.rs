//! The best-achievable solve is a bound its flight does not beat: a small family flown with
//! `cosim run --clock lockstep` (the built-in scenario, actuator faults with a thrust error,
//! a thrust change during the burn), each guided flight that missed a condition solved from
//! its own state (`guidance best --flight`, `best.json`), and every flight folder with a
//! `best.json` read back: the flight is no better than its best, in the order of the gate
//! (every primary condition met first, then the secondary miss; else the primary miss), by
//! more than the solve's stated convergence tolerance.

use std::path::Path;
use std::time::Duration;

use guidance::best::order::MissOrder;
use guidance::settings::PmpcSettings;
use shared_types::records::BestRecord;
use shared_types::scenario::{ClockMode, Scenario};
use shared_types::state::TerminalErrors;

use crate::common::*;

const LIMIT: Duration = Duration::from_secs(60);

/// `target - achieved` in SI/rad, state order, from terminal errors `achieved - target`.
fn miss_of(e: &TerminalErrors) -> [f64; 6] {
    [
        -e.dh_m,
        -e.dlon_deg.to_radians(),
        -e.dlat_deg.to_radians(),
        -e.dV_mps,
        -e.dgamma_deg.to_radians(),
        -e.dchi_deg.to_radians(),
    ]
}

/// The flight's terminal errors (`summary.json`).
fn flight_errors(dir: &Path) -> TerminalErrors {
    let v = read_json(&dir.join("summary.json"));
    serde_json::from_value(v["terminal"]["errors"].clone()).expect("summary.json terminal errors")
}

/// The gate's order of the flight in folder `dir` (its `scenario.toml`).
fn miss_order(dir: &Path) -> MissOrder {
    let s = Scenario::load(&dir.join("scenario.toml")).expect("scenario.toml");
    MissOrder::of(&PmpcSettings::from_scenario(&s, ClockMode::Lockstep))
}

/// Checks one folder's flight against its best; returns the best.
pub(crate) fn check(dir: &Path) -> BestRecord {
    let b = BestRecord::read(&dir.join("best.json")).expect("best.json");
    let e = flight_errors(dir);
    let o = miss_order(dir);
    let (flight, best) = (miss_of(&e), miss_of(&b.errors));
    assert_eq!(b.start, "this flight's state", "{}", dir.display());
    assert!(b.convergence_tolerance > 0.0);
    assert!(
        !o.better(&flight, &best, b.convergence_tolerance),
        "{}: the flight (primary {:.6e}, secondary {:.6e}) beats its best (primary {:.6e}, secondary {:.6e}, {})",
        dir.display(),
        o.primary_miss(&flight),
        o.secondary_miss(&flight),
        b.primary_miss,
        b.secondary_miss,
        b.candidate
    );
    assert_eq!(o.primary_met(&best), b.primary_met, "{}", dir.display());
    if b.candidate == guidance::best::THE_FLIGHT {
        assert_eq!(
            b.errors.dh_m, e.dh_m,
            "the flight as a candidate is the flight"
        );
    }
    b
}

#[test]
fn no_flight_beats_its_best() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("best-bound");
    let scenario = kt090_scenario();
    let family: [(&str, &[&str]); 5] = [
        ("kt090", &[]),
        (
            "lock-a5-kt103",
            &[
                "--kT",
                "1.03",
                "--fault-alpha",
                "lock",
                "--fault-start-s",
                "5",
            ],
        ),
        (
            "hard-over-b25-kt097-qp",
            &[
                "--mode",
                "qp",
                "--kT",
                "0.97",
                "--fault-beta",
                "hard-over-max",
                "--fault-start-s",
                "25",
            ],
        ),
        ("kt095-at20", &["--kT", "0.95", "--kT-start-s", "20"]),
        (
            "kt095-at20-qp",
            &["--mode", "qp", "--kT", "0.95", "--kT-start-s", "20"],
        ),
    ];
    let mut dirs = Vec::new();
    for (tag, extra) in family {
        dirs.push((tag, fly_lockstep(&mut s, tag, &scenario, extra, LIMIT)));
    }
    let mut checked = 0;
    for (tag, dir) in &dirs {
        if !dir.join("best.json").exists() {
            continue;
        }
        let b = check(dir);
        checked += 1;
        if tag.starts_with("kt095-at20") {
            assert_eq!(b.from_s, 20.0, "{tag}: solved from the thrust change");
        }
        if *tag == "lock-a5-kt103" {
            assert_eq!(b.from_s, 5.0, "{tag}");
            assert!(b.had_it_flown_the_reference.is_some(), "{tag}");
        }
    }
    // The built-in scenario misses its longitude, the lock its primary conditions: both
    // have a best.
    for tag in ["kt090", "lock-a5-kt103"] {
        let dir = &dirs.iter().find(|(t, _)| *t == tag).expect("flown").1;
        assert!(dir.join("best.json").exists(), "{tag}: no best.json");
    }
    assert!(checked >= 2, "{checked} flights with a best");
}

/// A thrust change whose flight ends short of its best says, in the longitude's line, how
/// the guidance's pursuit ended: through `cosim run`, a kT 1.10 change 6 s before cut-off
/// (QP) stalls in the last `secondary_stop_s`, where its steps may not let the primary
/// misses drift, and a kT 1.15 change at 40 s in linear mode pursues, its secondary steps
/// pinned at a bound, until `coast_s` ends it.
#[test]
fn a_flight_short_of_its_best_says_how_its_pursuit_ended() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("pursuit-end");
    let cases: [(&str, &[&str], &[&str]); 2] = [
        (
            "qp-kt110-at40",
            &["--mode", "qp", "--kT", "1.10", "--kT-start-s", "40"],
            &["the pursuit stalled", "secondary_stop_s = 5 s"],
        ),
        (
            "linear-kt115-at40",
            &["--mode", "linear", "--kT", "1.15", "--kT-start-s", "40"],
            &[
                "the pursuit ran out of time",
                "guidance.coast_s = 2 s before cut-off",
                "cycles pinned the linear mode's secondary step",
            ],
        ),
    ];
    for (tag, extra, said) in cases {
        let (run, out) = (s.run(tag), s.path(tag));
        let mut args = vec!["--clock", "lockstep", "--no-plots"];
        args.extend_from_slice(extra);
        let done = cosim_run(&s, &run, &out, &args, LIMIT);
        let line = done
            .stdout
            .lines()
            .find(|l| l.contains("lon (secondary) not met"))
            .unwrap_or_else(|| panic!("{tag}: no longitude line\n{}", done.show()));
        for want in said {
            assert!(line.contains(want), "{tag}: {want:?} not in\n{line}");
        }
    }
}

/// Faults late in the burn that leave the guidance few choices end within 10 % of the best
/// achievable from the flight's own state, in the primary miss, through `cosim run`: both
/// axes locked at 21 s and a thrust loss at 37.7 s (only the cut-off is left: the damped
/// step, holding the latitude met, stopped 4 s early at 1.18 times the best), and a hard-over
/// of alpha with beta floating at 30 s after a thrust change at 29.9 s (1.11 times).
#[test]
fn late_faults_end_within_ten_percent_of_their_best() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("late-faults");
    let scenario = kt090_scenario();
    let family: [(&str, &[&str]); 2] = [
        (
            "both-locked",
            &[
                "--mode",
                "linear",
                "--fault-alpha",
                "lock",
                "--fault-beta",
                "lock",
                "--fault-start-s",
                "21",
                "--kT",
                "0.965",
                "--kT-start-s",
                "37.7",
            ],
        ),
        (
            "hard-over-float",
            &[
                "--mode",
                "qp",
                "--fault-alpha",
                "hard-over-max",
                "--fault-beta",
                "float",
                "--fault-start-s",
                "30",
                "--kT",
                "1.015",
                "--kT-start-s",
                "29.9",
            ],
        ),
    ];
    for (tag, extra) in family {
        let dir = fly_lockstep(&mut s, tag, &scenario, extra, LIMIT);
        let b = check(&dir);
        let flown = miss_order(&dir).primary_miss(&miss_of(&flight_errors(&dir)));
        assert!(
            flown <= 1.1 * b.primary_miss,
            "{tag}: primary miss {flown:.6e}, {:.3} times its best {:.6e} ({})",
            flown / b.primary_miss,
            b.primary_miss,
            b.candidate
        );
    }
}
