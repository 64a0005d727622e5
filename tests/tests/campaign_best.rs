//! A campaign's kept guided flights quote a bound they do not beat: a few dispersed lockstep
//! draws of the nominal mission with a lock, float or hard-over of alpha at a drawn time and
//! a thrust change at a drawn time in the burn, flown by `cosim campaign` in linear, qp and
//! unguided mode. Each flight that missed a primary condition is flown again into its kept
//! folder; a guided one there has the `best.json` a lone `cosim run` writes, solved from its
//! own state, and its flight is no better than that best (`best_bound::check`: the gate's
//! order, within the solve's convergence tolerance). The unguided flights get none.

use std::fs;

use tests::campaign::{campaign_args, cosim_ok};
use tests::scratch::{CampaignScratch, p};

use crate::best_bound::check;

/// Three draws, each flown in three modes.
const SPEC: &str = r#"
[campaign]
seed = 20261225
flights = 3
modes = ["linear", "qp", "unguided"]
clock = "lockstep"

[base]

[dispersions]
"initial.h_m" = { dist = "normal", mean = 118640.0, sd = 200.0 }
"perturbation.kT" = { dist = "uniform", lo = 0.95, hi = 1.05 }
"perturbation.kT_start_s" = { dist = "uniform", lo = 5.0, hi = 35.0 }
"perturbation.alpha_fault.kind" = { dist = "choice", values = ["lock_in_place", "float", "hard_over_max"] }
"perturbation.fault_start_s" = { dist = "uniform", lo = 5.0, hi = 35.0 }
"#;

#[test]
fn kept_guided_flights_do_not_beat_their_best() {
    let _slot = tests::cpu::lockstep_slot();
    let mut scratch = CampaignScratch::new("campaign-best", "faults");
    let spec = scratch.path("spec.toml");
    fs::write(&spec, SPEC).unwrap();
    let out = scratch.dir.join("out");
    let base = scratch.base("best");
    cosim_ok(&campaign_args(p(&spec), &out, "2", &base, &[]));
    let names = tests::campaign::kept_flights(&out);
    let mut checked = 0;
    for name in &names {
        let dir = out.join("flights").join(name);
        let has_best = dir.join("best.json").is_file();
        if name.ends_with("-unguided") {
            assert!(!has_best, "{name}: an unguided flight has no best");
            continue;
        }
        // Kept without --keep-flights: it missed a primary condition, so it has a best.
        assert!(has_best, "{name}: a kept guided flight without best.json");
        check(&dir);
        checked += 1;
    }
    assert!(
        checked >= 2,
        "{checked} kept guided flights ({names:?}): the faults should miss"
    );
}
