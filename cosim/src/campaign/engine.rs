//! Which engine flies a campaign's flights (`--engine`, `[campaign] engine`):
//!
//! - `memory`: each lockstep flight of a built-in mode flown in the campaign's own threads,
//!   the plant tick and the guidance driver alternating with no IPC and no files
//!   ([`crate::batch::runner::MemoryRunner`]); its row made from the flight itself. A flight
//!   whose folder is kept is flown again on the processes into that folder, and the two rows
//!   must agree.
//! - `processes`: every flight flown by the plant, guidance and monitor processes over
//!   iceoryx2 on persistent workers (or launched fresh with `--launch-each`), its row read
//!   from its run folder.
//!
//! In lockstep the plant waits for every command, so both fly the same ticks and give the
//! same rows (`tests/tests/campaign_engine.rs` checks `rows.csv`, `campaign.json` and
//! `campaign.csv` byte for byte). Real time is paced by its clock and a brought guidance is a
//! process of its own: those are flown by the processes only.

use super::CampaignError;
use super::mode::FlightMode;
use super::spec::CampaignSpec;
use shared_types::scenario::ClockMode;

/// A campaign's engine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Engine {
    /// In memory, no IPC, no files (lockstep built-in modes).
    Memory,
    /// The three processes over iceoryx2.
    Processes,
}

impl Engine {
    /// The names `--engine` and `[campaign] engine` take.
    pub const NAMES: &str = "memory, processes";

    /// `memory` or `processes`.
    pub fn name(self) -> &'static str {
        match self {
            Engine::Memory => "memory",
            Engine::Processes => "processes",
        }
    }

    /// The engine named `s`.
    pub fn parse(s: &str) -> Option<Engine> {
        match s {
            "memory" => Some(Engine::Memory),
            "processes" => Some(Engine::Processes),
            _ => None,
        }
    }
}

/// An `--engine` value that names no engine.
#[derive(Debug, thiserror::Error)]
#[error("{0:?}: allowed {names}", names = Engine::NAMES)]
pub struct UnknownEngine(pub String);

/// `--engine`'s value parser.
pub fn parse_engine_flag(s: &str) -> Result<Engine, UnknownEngine> {
    Engine::parse(s).ok_or_else(|| UnknownEngine(s.to_string()))
}

/// The engine of a campaign: the flag's, else the spec's, else `memory` for a lockstep
/// campaign of built-in modes flown on workers and `processes` otherwise. Asking `memory` for
/// a real-time clock, the mode `brought` or `--launch-each` is a usage error naming where it
/// was asked and why.
pub fn resolve(
    flag: Option<Engine>,
    spec: &CampaignSpec,
    launch_each: bool,
) -> Result<Engine, CampaignError> {
    let why_not = if spec.clock == ClockMode::Realtime {
        Some(
            "the spec's clock is realtime: a real-time flight is paced by its clock, so only the processes fly it",
        )
    } else if spec.modes.contains(&FlightMode::Brought) {
        Some(
            "the mode brought flies a guidance program of its own, which only the processes can host",
        )
    } else if launch_each {
        Some("--launch-each launches the processes for every flight")
    } else {
        None
    };
    let asked = match (flag, spec.engine) {
        (Some(e), _) => Some((e, "--engine memory")),
        (None, Some(e)) => Some((e, "[campaign] engine = \"memory\"")),
        (None, None) => None,
    };
    match (asked, why_not) {
        (Some((Engine::Memory, what)), Some(why)) => Err(CampaignError::Usage(format!(
            "{what}: {why}; use --engine processes"
        ))),
        (Some((e, _)), _) => Ok(e),
        (None, Some(_)) => Ok(Engine::Processes),
        (None, None) => Ok(Engine::Memory),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(campaign: &str) -> CampaignSpec {
        let text = format!("[campaign]\nseed = 1\nflights = 2\n{campaign}\n");
        CampaignSpec::parse(&text, std::path::Path::new(".")).unwrap()
    }

    #[test]
    fn memory_by_default_in_lockstep_and_refused_where_only_the_processes_fly() {
        let lockstep = spec(r#"modes = ["linear", "peg"]"#);
        assert_eq!(resolve(None, &lockstep, false).unwrap(), Engine::Memory);
        assert_eq!(resolve(None, &lockstep, true).unwrap(), Engine::Processes);
        let p = Some(Engine::Processes);
        assert_eq!(resolve(p, &lockstep, false).unwrap(), Engine::Processes);
        let each = resolve(Some(Engine::Memory), &lockstep, true).unwrap_err();
        assert!(each.to_string().contains("--launch-each"), "{each}");

        let realtime = spec("modes = [\"qp\"]\nclock = \"realtime\"");
        assert_eq!(resolve(None, &realtime, false).unwrap(), Engine::Processes);
        let e = resolve(Some(Engine::Memory), &realtime, false).unwrap_err();
        assert_eq!(e.code(), crate::exit::USAGE);
        assert!(e.to_string().contains("--engine memory"), "{e}");
        assert!(e.to_string().contains("realtime"), "{e}");

        let brought = spec("modes = [\"linear\", \"brought\"]\nguidance_exec = \"x\"");
        assert_eq!(resolve(None, &brought, false).unwrap(), Engine::Processes);
        assert!(resolve(Some(Engine::Memory), &brought, false).is_err());

        let in_spec = spec("modes = [\"qp\"]\nclock = \"realtime\"\nengine = \"memory\"");
        let e = resolve(None, &in_spec, false).unwrap_err();
        assert!(e.to_string().contains("[campaign] engine"), "{e}");
        let flag_wins = resolve(p, &in_spec, false).unwrap();
        assert_eq!(flag_wins, Engine::Processes);

        let bad = "[campaign]\nseed = 1\nflights = 2\nmodes = [\"qp\"]\nengine = \"gpu\"\n";
        let e = CampaignSpec::parse(bad, std::path::Path::new(".")).unwrap_err();
        assert!(e.to_string().contains("campaign.engine"), "{e}");
    }
}
