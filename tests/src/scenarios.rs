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
