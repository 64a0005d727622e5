//! The best-achievable solve of a kept campaign flight: a guided flight of a built-in PMPC
//! mode (linear or qp) whose folder is kept and that missed a condition gets the `best.json`
//! a lone `cosim run` of its scenario writes ([`crate::run::write_best`]: `guidance best
//! --flight` on its folder), so that each kept flight quotes a bound it can be checked
//! against. The solve reads the folder and adds one file to it: the flight's row, read
//! before, does not change.

use std::path::{Path, PathBuf};

use shared_types::messages::GuidanceMode;

use super::mode::FlightMode;
use crate::run::binaries::sibling;

/// Solves the kept flights' bests with the `guidance` executable next to `cosim`.
pub struct KeptBest {
    /// The `guidance` executable; `None` when it is missing (then no flight could be kept
    /// either: the runners that fly folders need it).
    guidance: Option<PathBuf>,
}

impl KeptBest {
    /// With the `guidance` executable next to this one.
    pub fn beside_current_exe() -> KeptBest {
        KeptBest {
            guidance: sibling("guidance").ok(),
        }
    }

    /// After the kept flight of `mode` in `dir` ended with the status `exit` (`cosim run`'s):
    /// its `best.json` when it is a PMPC flight that completed (0, or 4: a peer died on the
    /// way, as `cosim run` solves it too) and missed a condition.
    pub fn write(&self, mode: FlightMode, exit: u8, dir: &Path) {
        if !solved_for(mode) || !matches!(exit, 0 | 4) {
            return;
        }
        if let Some(g) = &self.guidance {
            crate::run::write_best(dir, g);
        }
    }
}

/// Whether flights of `mode` get a best: the built-in PMPC modes only (the unguided flight
/// steers nothing; PEG and a brought guidance are flown beside the PMPC, not checked
/// against a bound here).
fn solved_for(mode: FlightMode) -> bool {
    matches!(
        mode,
        FlightMode::Builtin(GuidanceMode::Linear | GuidanceMode::Qp)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_pmpc_modes_are_solved() {
        let solved: Vec<&str> = ["linear", "qp", "peg", "unguided", "brought"]
            .into_iter()
            .filter(|m| FlightMode::parse(m).is_some_and(solved_for))
            .collect();
        assert_eq!(solved, ["linear", "qp"]);
    }
}
