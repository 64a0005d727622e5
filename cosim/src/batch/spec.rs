//! One flight of a batch, typed: what `cosim table`, `cosim compare` and `cosim campaign`
//! put on the work queue ([`crate::batch::queue`]) and what every runner
//! ([`crate::batch::runner`]) flies.

use std::path::PathBuf;
use std::time::Duration;

use clap::Parser as _;
use shared_types::cli::{clap_one_line, clock_name};
use shared_types::messages::GuidanceMode;
use shared_types::scenario::{ClockMode, Scenario};

use crate::cli::{Cli, Command, UsageError};
use crate::run::guidance_exec::GuidanceExec;
use crate::run::runid;

/// A flight no batch stops by itself: its watchdog when none is given.
pub const NO_WATCHDOG: Duration = Duration::from_secs(24 * 3600);

/// One flight to fly.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightSpec {
    /// The flight's name in its batch (its folder name under a table's `cases/`).
    pub id: String,
    /// What the progress display shows (`kT-0.90/qp`).
    pub label: String,
    /// The scenario, every override applied (the scenario.toml of the flight).
    pub scenario: Scenario,
    /// Guidance mode.
    pub mode: GuidanceMode,
    /// Lockstep or real time.
    pub clock: ClockMode,
    /// The flight's run folder: missing or empty.
    pub out_dir: PathBuf,
    /// The flight is stopped if it runs longer than this (runners that can stop a flight).
    pub watchdog: Duration,
    /// A brought guidance program in place of the built-in one (`cosim run
    /// --guidance-exec`).
    pub guidance_exec: Option<GuidanceExec>,
}

/// Flags that do not make a flight.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// `cosim run` would refuse the flags.
    #[error("flight {id}: {message}")]
    Flags {
        /// The flight.
        id: String,
        /// What `cosim run` would say.
        message: String,
    },
    /// The flags parse but the scenario they make is refused.
    #[error("flight {id}: {source}")]
    Usage {
        /// The flight.
        id: String,
        /// What `cosim run` would say.
        source: UsageError,
    },
}

impl FlightSpec {
    /// A flight of `scenario` in `mode`, the mode set in the scenario as `cosim run --mode`
    /// sets it (an unguided flight keeps the scenario's solve mode, so that its scenario.toml
    /// reads the same as a lone `cosim run`'s). Label `id`, no watchdog, the built-in
    /// guidance.
    pub fn new(
        id: &str,
        mut scenario: Scenario,
        mode: GuidanceMode,
        clock: ClockMode,
        out_dir: PathBuf,
    ) -> FlightSpec {
        if mode != GuidanceMode::Unguided {
            scenario.guidance.mode = mode;
        }
        FlightSpec {
            id: id.to_string(),
            label: id.to_string(),
            scenario,
            mode,
            clock,
            out_dir,
            watchdog: NO_WATCHDOG,
            guidance_exec: None,
        }
    }

    /// The flight `cosim run --clock CLOCK --name ID --out OUT_DIR FLAGS...` flies: the
    /// flags parsed and resolved by `cosim run`'s own command line ([`crate::cli::RunCmd`]),
    /// so a batch's flight is the lone run of the same flags.
    pub fn from_run_flags(
        id: &str,
        clock: ClockMode,
        flags: &[&str],
        out_dir: PathBuf,
    ) -> Result<FlightSpec, SpecError> {
        let out = out_dir.to_string_lossy().into_owned();
        let head = [
            "cosim",
            "run",
            "--clock",
            clock_name(clock),
            "--name",
            id,
            "--out",
            &out,
        ];
        let cli = Cli::try_parse_from(head.iter().chain(flags)).map_err(|e| SpecError::Flags {
            id: id.to_string(),
            message: clap_one_line(&e),
        })?;
        let Command::Run(cmd) = cli.command else {
            // `run` is the subcommand parsed above.
            return Err(SpecError::Flags {
                id: id.to_string(),
                message: "not a cosim run command line".to_string(),
            });
        };
        let plan = cmd
            .resolve(runid::generate)
            .map_err(|source| SpecError::Usage {
                id: id.to_string(),
                source,
            })?;
        Ok(FlightSpec {
            id: id.to_string(),
            label: id.to_string(),
            scenario: plan.scenario,
            mode: plan.mode,
            clock: plan.clock,
            out_dir: plan.out,
            watchdog: NO_WATCHDOG,
            guidance_exec: plan.guidance_exec,
        })
    }

    /// The same flight shown as `label` in the progress display.
    pub fn labelled(mut self, label: String) -> FlightSpec {
        self.label = label;
        self
    }

    /// The same flight, stopped after `watchdog`.
    pub fn with_watchdog(mut self, watchdog: Duration) -> FlightSpec {
        self.watchdog = watchdog;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_make_the_scenario_cosim_run_makes() {
        let s = FlightSpec::from_run_flags(
            "kT-0.55-kc-0.75-qp",
            ClockMode::Lockstep,
            &["--mode", "qp", "--kT", "0.55", "--kc", "0.75"],
            PathBuf::from("x/kT-0.55-kc-0.75-qp"),
        )
        .unwrap();
        assert_eq!(s.scenario.name, "kT-0.55-kc-0.75-qp");
        assert_eq!(s.scenario.perturbation.k_t, 0.55);
        assert_eq!(s.scenario.guidance.mode, GuidanceMode::Qp);
        assert_eq!(s.mode, GuidanceMode::Qp);
        assert_eq!(s.clock, ClockMode::Lockstep);
        assert_eq!(s.out_dir, PathBuf::from("x/kT-0.55-kc-0.75-qp"));
        assert!(s.guidance_exec.is_none());
    }

    #[test]
    fn bad_flags_are_named() {
        let e = FlightSpec::from_run_flags("a", ClockMode::Lockstep, &["--kT", "9"], "a".into())
            .unwrap_err();
        assert!(e.to_string().contains("--kT"), "{e}");
        let e = FlightSpec::from_run_flags(
            "a",
            ClockMode::Lockstep,
            &["--period-ticks", "4", "--deadline-ticks", "5"],
            "a".into(),
        )
        .unwrap_err();
        assert!(matches!(e, SpecError::Usage { .. }), "{e}");
    }

    #[test]
    fn an_unguided_flight_keeps_the_scenario_mode() {
        let mut sc = crate::cli::default_scenario();
        sc.guidance.mode = GuidanceMode::Qp;
        let s = FlightSpec::new(
            "u",
            sc.clone(),
            GuidanceMode::Unguided,
            ClockMode::Lockstep,
            "u".into(),
        );
        assert_eq!(s.scenario, sc);
        let l = FlightSpec::new(
            "l",
            sc,
            GuidanceMode::Linear,
            ClockMode::Lockstep,
            "l".into(),
        );
        assert_eq!(l.scenario.guidance.mode, GuidanceMode::Linear);
    }
}
