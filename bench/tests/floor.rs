//! The campaign floor flies the campaign's flights: a 4-draw dispersed lockstep spec (initial
//! state, kT and kc dispersed, linear and QP) flown by the floor (no IPC, no files) and by
//! `cosim campaign --engine processes` (three processes per flight over iceoryx2) gives the
//! same rows, to the
//! digits `rows.csv` writes: cut-off, the seven terminal errors, corrections and fallbacks.

use std::fs;

use bench::floor::agree::compare;
use bench::floor::campaign::fly_campaign;
use bench::floor::fly::fly;
use cosim::campaign::spec::CampaignSpec;
use shared_types::messages::GuidanceMode;
use tests::bins::bin;

/// The shipped dispersed campaign, both guided modes; the test flies its first four draws.
const SHIPPED_SPEC: &str = "scenarios/campaigns/dispersed-1000.toml";
/// How [`SHIPPED_SPEC`] says its number of flights.
const SHIPPED_FLIGHTS: &str = "\nflights = 1000\n";

/// [`SHIPPED_SPEC`]'s text with four flights.
fn four_draws() -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(SHIPPED_SPEC);
    let text = fs::read_to_string(&path).unwrap();
    assert!(text.contains(SHIPPED_FLIGHTS), "{}", path.display());
    text.replacen(SHIPPED_FLIGHTS, "\nflights = 4\n", 1)
}

#[test]
fn the_floor_flies_the_campaigns_flights() {
    let cosim = bin("cosim");
    let _slot = tests::cpu::lockstep_slot();
    let dir = std::env::temp_dir().join(format!("it-{}-floor", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    let spec_path = dir.join("spec.toml");
    fs::write(&spec_path, four_draws()).unwrap();
    let spec = CampaignSpec::load(&spec_path).unwrap();

    let floor = fly(&spec, 2).unwrap();
    // The processes: the floor is the memory engine's loop, so the check is against the
    // other engine.
    let campaign =
        fly_campaign(&cosim, &spec_path, &dir.join("out"), 2, Some("processes")).unwrap();
    let _ = fs::remove_dir_all(&dir);

    assert_eq!(floor.rows.len(), 8);
    assert_eq!(campaign.rows.len(), 8);
    for (f, c) in floor.rows.iter().zip(&campaign.rows) {
        eprintln!(
            "flight {} {}: floor cut-off {} dh {} dV {} corrections {}; campaign cut-off {:?} errors {:?}",
            f.index,
            f.mode.name(),
            f.cutoff_s,
            f.errors[0],
            f.errors[3],
            f.corrections,
            c.cutoff_s,
            c.errors
        );
    }
    let differ = compare(&floor.rows, &campaign.rows);
    assert!(differ.is_empty(), "{differ:#?}");
    // The draws are flown, not one flight repeated: every draw has its own cut-off, and the
    // guidance corrected the dispersed state.
    let mut cutoffs: Vec<f64> = floor
        .rows
        .iter()
        .filter(|r| r.mode == GuidanceMode::Linear)
        .map(|r| r.cutoff_s)
        .collect();
    cutoffs.sort_by(f64::total_cmp);
    cutoffs.dedup();
    assert_eq!(cutoffs.len(), 4, "{cutoffs:?}");
    assert!(floor.rows.iter().all(|r| r.corrections > 0));

    // The comparison sees one ulp: the same rows with one error nudged disagree there.
    let mut nudged = floor.rows.clone();
    nudged[5].errors[3] = f64::from_bits(nudged[5].errors[3].to_bits() + 1);
    let d = compare(&nudged, &campaign.rows);
    assert_eq!(d.len(), 1, "{d:#?}");
    assert_eq!((d[0].index, d[0].field), (nudged[5].index, "dV_mps"));
}
