//! The repository's scenario files (`scenarios/`) that the tests fly.

use std::path::{Path, PathBuf};

/// `scenarios/<name>`, asserted to exist.
pub fn repo_scenario(name: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios")
        .join(name);
    assert!(p.is_file(), "{} missing", p.display());
    p
}

/// The documented thrust-loss scenario (`scenarios/kT-0.90.toml`), for processes started by
/// hand (which default to the nominal scenario).
pub fn kt090() -> PathBuf {
    repo_scenario("kT-0.90.toml")
}

/// The short scenario (`scenarios/short-burn.toml`): the last ten seconds of the thrust-loss
/// flight, for flights whose subject is the supervision of the processes (kills, restarts,
/// signals, rejoins): a real-time flight of 10 s (1019 ticks) instead of 53 s.
pub fn short_burn() -> PathBuf {
    repo_scenario("short-burn.toml")
}

/// The last three seconds of the short scenario, for flights that must run thousands of
/// guidance cycles per second of flight (1000 Hz, a cycle every tick): its vehicle, target,
/// guidance and thrust loss, started from the state its lockstep linear flight reaches at
/// tick 700 (7 s); the guidance computes its reference from there (a burn of about 3 s).
pub const LAST_SECONDS_TOML: &str = "name = \"last-seconds\"\n\
[initial]\n\
h_m = 142801.43275638018\n\
lon_deg = 2.591676328845717\n\
lat_deg = 2.0382681257163378\n\
v_mps = 6624.774861309472\n\
gamma_deg = 3.089280318112152\n\
chi_deg = -0.11932593965193701\n\
m_kg = 10966.85254275737\n\
[perturbation]\n\
kT = 0.90\n";
