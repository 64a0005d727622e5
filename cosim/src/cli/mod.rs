//! The launcher's command line, and its validation into a [`Plan`] (no side effects besides
//! reading the scenario file).
//!
//! Every flag is range-checked when parsed, so a bad value is reported with its flag and
//! what is allowed; the overrides are then applied to the scenario and the result is checked
//! once more by [`Scenario::validate`] (for the ranges that depend on each other, such as
//! `--deadline-ticks` <= `--period-ticks`).

use std::path::PathBuf;

mod values;
pub use values::ValueError;
use values::*;

use clap::{Args, Parser, Subcommand};
use shared_types::messages::GuidanceMode;
use shared_types::scenario::{ActuatorFault, ClockMode, ConfigError, PerturbationConfig, Scenario};
use shared_types::service::RunId;
use shared_types::wait::WakeMode;

/// Real-time co-simulation of PMPC ascent guidance: launches the monitor, guidance and
/// plant processes of one flight and supervises them.
#[derive(Parser, Debug)]
#[command(name = "cosim", version, arg_required_else_help = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Fly one scenario: monitor, guidance and plant as three processes. Without flags, the
    /// built-in scenario (the paper's thrust-loss case kT = 0.90 on the nominal mission).
    #[command(allow_negative_numbers = true)]
    Run(Box<RunCmd>),
    /// Compute the nominal reference and its convergence from a zero guess and print them
    /// (runs `guidance reference`).
    Reference(ReferenceCmd),
    /// Fly every case of the paper's Tables 4-7 unguided, linear, qp and peg (108 lockstep
    /// flights, each a real `cosim run`), take Table 8 from their reference, and print our
    /// figures beside the paper's with the verdict of every guided flight.
    Table(TableCmd),
    /// The offline best-achievable solve of a flown flight (from its own state) or of a
    /// scenario: the best terminal miss any guidance could still reach with perfect knowledge
    /// of the perturbation and the actuator bounds (runs `guidance best`).
    Best(BestCmd),
    /// Fly harsh cases in linear, qp and peg mode side by side (actuator bounds, saturation,
    /// compute time), then a real-time schedulability sweep over nodes x guidance rate x mode.
    Compare(CompareCmd),
    /// Monte Carlo campaign: a base scenario with dispersed keys, flown N times in each
    /// mode (or one shard of it, `--shard K/N`); `campaign merge` turns shards into the
    /// statistics, `campaign flight` re-flies one flight alone.
    Campaign(Box<crate::campaign::CampaignCmd>),
}

/// Flags of `cosim table`.
#[derive(Args, Debug, Clone, Default)]
pub struct TableCmd {
    /// Output folder (table.json, table.csv, one folder per flight in cases/). Default:
    /// runs/table-<yyyymmdd-hhmmss> (UTC).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Flights run at once: integer in [1, 64]. Default: the number of cores.
    #[arg(long, value_name = "J", value_parser = parse_jobs)]
    pub jobs: Option<usize>,
    /// Empty a non-empty --out folder first (without it, a non-empty folder is refused).
    #[arg(long)]
    pub overwrite: bool,
    /// Leave out the fault section (24 actuator faults and 64 with perturbations x
    /// unguided, linear, qp, peg: 352 flights).
    #[arg(long = "no-faults")]
    pub no_faults: bool,
    /// Fly the fault section's 24 faults on the nominal vehicle only, without the 64
    /// flown with perturbations (kT 0.97 and 1.03, the other axis at kc 0.90, dispersed
    /// initial states: 256 flights).
    #[arg(long = "no-perturbed-faults")]
    pub no_perturbed_faults: bool,
    /// Fly this program, "PROGRAM ARGS..." (as `cosim run --guidance-exec`), as one more
    /// mode, `brought`, of every case and every fault, judged like the others.
    #[arg(long = "guidance-exec", value_name = "\"PROGRAM ARGS...\"")]
    pub guidance_exec: Option<String>,
}

/// Flags of `cosim compare`.
#[derive(Args, Debug, Clone, Default)]
pub struct CompareCmd {
    /// Output folder (compare.json, compare.csv, one folder per flight). Default:
    /// runs/compare-<yyyymmdd-hhmmss> (UTC).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Lockstep flights of the linear/qp comparison run at once: integer in [1, 64].
    /// Default: the number of cores. The real-time sweep always flies one at a time.
    #[arg(long, value_name = "J", value_parser = parse_jobs)]
    pub jobs: Option<usize>,
    /// Skip the real-time sweep (it flies 27 full flights one after another, ~25 min).
    #[arg(long = "no-sweep")]
    pub no_sweep: bool,
    /// Empty a non-empty --out folder first (without it, a non-empty folder is refused).
    #[arg(long)]
    pub overwrite: bool,
}

/// Largest `--jobs`.
pub const MAX_JOBS: usize = 64;

/// `--jobs`, or the number of cores (at most [`MAX_JOBS`]).
pub fn jobs_or_cores(jobs: Option<usize>) -> usize {
    jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
            .min(MAX_JOBS)
    })
}

/// Flags of `cosim best`.
#[derive(Args, Debug, Clone, Default)]
pub struct BestCmd {
    /// A flown flight's run folder: the solve starts from its own state and actuator
    /// positions, with the flight itself as a candidate (best.json into the folder unless
    /// --out says otherwise).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["scenario", "from_fault"])]
    pub flight: Option<PathBuf>,
    /// Scenario file (TOML); without it, the built-in nominal scenario.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Start at the scenario's fault time instead of t = 0 (needed when a fault starts
    /// after t = 0).
    #[arg(long)]
    pub from_fault: bool,
    /// Folder for best.json.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// Flags of `cosim reference`.
#[derive(Args, Debug, Clone, Default)]
pub struct ReferenceCmd {
    /// Scenario file (TOML); without it, the built-in nominal scenario.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Folder for reference.json.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// Flags of `cosim run`.
#[derive(Args, Debug, Clone, Default)]
pub struct RunCmd {
    /// Scenario file (TOML). Default: the built-in scenario kT-0.90 (nominal mission,
    /// thrust scale kT = 0.90).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Guidance mode: linear, qp, peg or unguided. Default: the scenario's guidance.mode (linear
    /// for the built-in scenario).
    #[arg(long, value_name = "MODE", value_parser = GuidanceMode::parse_flag)]
    pub mode: Option<GuidanceMode>,
    /// Clock: lockstep (deterministic, as fast as possible) or realtime.
    #[arg(long, value_name = "CLOCK", value_parser = parse_clock_flag)]
    pub clock: Option<ClockMode>,
    /// Plant tick rate, Hz: integer in [1, 10000] (plant.rate_hz).
    #[arg(long = "rate-hz", value_name = "N", value_parser = parse_rate_hz)]
    pub rate_hz: Option<u32>,
    /// Guidance period G in plant ticks: integer in [1, 1000] (guidance.period_ticks).
    #[arg(long = "period-ticks", value_name = "G", value_parser = parse_period_ticks)]
    pub period_ticks: Option<u32>,
    /// Ticks D from a state to the tick its command applies from: integer in [1, G]
    /// (plant.deadline_ticks).
    #[arg(long = "deadline-ticks", value_name = "D", value_parser = parse_deadline_ticks)]
    pub deadline_ticks: Option<u32>,
    /// Legendre-Gauss nodes N: integer in [2, 64] (guidance.nodes).
    #[arg(long, value_name = "N", value_parser = parse_nodes)]
    pub nodes: Option<usize>,
    /// Thrust scale kT (mass flow alike): in (0, 3] (perturbation.kT).
    #[arg(long = "kT", value_name = "K", value_parser = parse_kt)]
    pub k_t: Option<f64>,
    /// Control effectiveness kc of both actuators (loss of effectiveness u = kc u_cmd; 1 =
    /// no fault): in [0, 3]. Replaces both axes' faults.
    #[arg(long, value_name = "K", value_parser = parse_kc,
          conflicts_with_all = ["fault_alpha", "fault_beta"])]
    pub kc: Option<f64>,
    /// Time the thrust change starts, s: >= 0 (perturbation.kT_start_s).
    #[arg(long = "kT-start-s", value_name = "S", value_parser = parse_start_s)]
    pub k_t_start_s: Option<f64>,
    /// Fault of the alpha actuator: none, float, lock, hard-over-max or hard-over-min.
    #[arg(long = "fault-alpha", value_name = "KIND", value_parser = parse_fault)]
    pub fault_alpha: Option<ActuatorFault>,
    /// Fault of the beta actuator: none, float, lock, hard-over-max or hard-over-min.
    #[arg(long = "fault-beta", value_name = "KIND", value_parser = parse_fault)]
    pub fault_beta: Option<ActuatorFault>,
    /// Time the actuator faults start, s: >= 0 (perturbation.fault_start_s).
    #[arg(long = "fault-start-s", value_name = "S", value_parser = parse_start_s)]
    pub fault_start_s: Option<f64>,
    /// Scenario name used in reports: 1 to 64 characters. Default: the scenario's; for the
    /// built-in scenario with --kT or --kc, `kT-<K>[-kc-<K>]`.
    #[arg(long, value_name = "NAME")]
    pub name: Option<String>,
    /// Run folder. Default: runs/<run id>.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Run id: 1 to 32 characters of [a-z0-9-] starting with a letter or a digit. Default:
    /// generated, r<yyyymmdd>-<hhmmss>-<4 hex> (UTC).
    #[arg(long = "run-id", value_name = "ID", value_parser = parse_run_id)]
    pub run_id: Option<RunId>,
    /// How long a process waits for a peer before giving up, s: in (0, 3600].
    #[arg(long = "timeout-s", value_name = "S", value_parser = parse_timeout_s)]
    pub timeout_s: Option<f64>,
    /// How guidance and plant wait for messages: busy (spin) or event (wake-up).
    #[arg(long, value_name = "WAKE", value_parser = parse_wake)]
    pub wake: Option<WakeMode>,
    /// No live status line from the monitor.
    #[arg(long)]
    pub quiet: bool,
    /// Do not draw the SVG plots (trajectory, convergence, latency, slack) into
    /// <run folder>/plots after the flight.
    #[arg(long = "no-plots")]
    pub no_plots: bool,
    /// Restart policy: start this peer again when it fails while the plant flies (guidance
    /// or monitor; repeat the flag for both), up to --max-restarts times. Default: never.
    #[arg(long, value_name = "PROCESS", value_parser = parse_restart)]
    pub restart: Vec<Peer>,
    /// Most restarts of each peer named by --restart: integer in [1, 100].
    #[arg(long = "max-restarts", value_name = "K", default_value_t = 3,
          value_parser = clap::value_parser!(u32).range(1..=100))]
    pub max_restarts: u32,
    /// Empty a non-empty --out folder first (without it, a non-empty folder is refused, so
    /// that the files of two runs are never mixed).
    #[arg(long)]
    pub overwrite: bool,
    /// Fly this program in place of the built-in guidance: "PROGRAM ARGS..." (white space
    /// separates words, quotes group). It gets the run in PMPC_* environment variables and
    /// speaks the wire protocol of docs/interface.md (sdk/python, examples/).
    #[arg(
        long = "guidance-exec",
        value_name = "\"PROGRAM ARGS...\"",
        conflicts_with = "mode"
    )]
    pub guidance_exec: Option<String>,
}

/// A peer process of the plant that the launcher may restart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Peer {
    /// The guidance process.
    Guidance,
    /// The monitor process.
    Monitor,
}

/// Default clock of `cosim run`.
pub const DEFAULT_CLOCK: ClockMode = ClockMode::Realtime;
/// Default peer timeout of `cosim run`, s.
pub const DEFAULT_TIMEOUT_S: f64 = 10.0;
/// Default wake-up of `cosim run`.
pub const DEFAULT_WAKE: WakeMode = WakeMode::Event;

/// A bad flag or value: one line for the user, exit status 2.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{flag}: {message}")]
pub struct UsageError {
    /// The flag (`--nodes`) or, for a problem of the scenario file, `--scenario <file>`.
    pub flag: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

/// A validated `cosim run`.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Run id.
    pub run: RunId,
    /// The scenario with every override applied, validated.
    pub scenario: Scenario,
    /// Run folder (not created yet).
    pub out: PathBuf,
    /// Guidance mode.
    pub mode: GuidanceMode,
    /// Clock.
    pub clock: ClockMode,
    /// Peer timeout, s.
    pub timeout_s: f64,
    /// Wake-up of guidance and plant.
    pub wake: WakeMode,
    /// No live status.
    pub quiet: bool,
    /// Draw the plots after a successful flight.
    pub plots: bool,
    /// Restarts allowed for the guidance (0: never).
    pub restart_guidance: u32,
    /// Restarts allowed for the monitor (0: never).
    pub restart_monitor: u32,
    /// Empty a non-empty run folder first.
    pub overwrite: bool,
    /// A brought guidance program in place of the built-in one.
    pub guidance_exec: Option<crate::run::guidance_exec::GuidanceExec>,
}

/// The built-in scenario of `cosim run`: the paper's thrust-loss case kT = 0.90 on the
/// nominal mission (the same as `scenarios/kT-0.90.toml`).
pub fn default_scenario() -> Scenario {
    Scenario {
        name: "kT-0.90".to_string(),
        perturbation: PerturbationConfig {
            k_t: 0.90,
            ..PerturbationConfig::default()
        },
        ..Scenario::default()
    }
}

impl RunCmd {
    /// Loads the scenario, applies the overrides, validates the result and fills in the
    /// defaults; `new_run_id` is called only when no `--run-id` was given.
    pub fn resolve(&self, new_run_id: impl FnOnce() -> RunId) -> Result<Plan, UsageError> {
        let file_flag = self
            .scenario
            .as_ref()
            .map(|p| format!("--scenario {}", p.display()));
        let mut s = match &self.scenario {
            Some(path) => Scenario::load(path).map_err(|e| UsageError {
                flag: "--scenario".to_string(),
                message: one_line(&e.to_string()),
            })?,
            None => default_scenario(),
        };

        self.apply_overrides(&mut s);

        s.validate().map_err(|e| UsageError {
            flag: self
                .flag_of(&e)
                .map(str::to_string)
                .or_else(|| file_flag.clone())
                .unwrap_or_else(|| "built-in scenario".to_string()),
            message: one_line(&e.to_string()),
        })?;

        let mode = self.mode.unwrap_or(s.guidance.mode);
        let run = match &self.run_id {
            Some(r) => r.clone(),
            None => new_run_id(),
        };
        let out = self
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("runs").join(run.as_str()));
        let guidance_exec = self
            .guidance_exec
            .as_deref()
            .map(crate::run::guidance_exec::GuidanceExec::parse)
            .transpose()
            .map_err(|e| UsageError {
                flag: "--guidance-exec".to_string(),
                message: e.to_string(),
            })?;
        Ok(Plan {
            guidance_exec,
            run,
            scenario: s,
            out,
            mode,
            clock: self.clock.unwrap_or(DEFAULT_CLOCK),
            timeout_s: self.timeout_s.unwrap_or(DEFAULT_TIMEOUT_S),
            wake: self.wake.unwrap_or(DEFAULT_WAKE),
            quiet: self.quiet,
            plots: !self.no_plots,
            restart_guidance: self.restarts(Peer::Guidance),
            restart_monitor: self.restarts(Peer::Monitor),
            overwrite: self.overwrite,
        })
    }

    /// Applies the flags that override the scenario's fields, and names a built-in scenario
    /// flown with other factors after them.
    fn apply_overrides(&self, sc: &mut Scenario) {
        set(&mut sc.guidance.nodes, self.nodes);
        set(&mut sc.guidance.period_ticks, self.period_ticks);
        set(&mut sc.plant.rate_hz, self.rate_hz);
        set(&mut sc.plant.deadline_ticks, self.deadline_ticks);
        // The scenario keeps its solve mode when the flight is unguided (its record says how
        // the guidance would have corrected).
        set(
            &mut sc.guidance.mode,
            self.mode.filter(|&m| m != GuidanceMode::Unguided),
        );
        let p = &mut sc.perturbation;
        set(&mut p.k_t, self.k_t);
        set(&mut p.k_t_start_s, self.k_t_start_s);
        if let Some(kc) = self.kc {
            *p = PerturbationConfig {
                alpha_fault: ActuatorFault::None,
                beta_fault: ActuatorFault::None,
                ..*p
            }
            .with_kc(kc);
        }
        set(&mut p.alpha_fault, self.fault_alpha);
        set(&mut p.beta_fault, self.fault_beta);
        set(&mut p.fault_start_s, self.fault_start_s);
        match &self.name {
            Some(name) => sc.name = name.clone(),
            None if self.scenario.is_none() && (self.k_t.is_some() || self.kc.is_some()) => {
                sc.name = format!("kT-{}", fmt_factor(sc.perturbation.k_t));
                if let Some(kc) = self.kc {
                    sc.name.push_str(&format!("-kc-{}", fmt_factor(kc)));
                }
            }
            None => {}
        }
    }

    /// The restarts `--restart` and `--max-restarts` allow `peer` (0: never).
    fn restarts(&self, peer: Peer) -> u32 {
        if self.restart.contains(&peer) {
            self.max_restarts
        } else {
            0
        }
    }

    /// The flag that set the field a validation error is about, if a flag did.
    fn flag_of(&self, e: &ConfigError) -> Option<&'static str> {
        let field = e.field()?;
        let given = |flag: &'static str, set: bool| set.then_some(flag);
        match field {
            "name" => given("--name", self.name.is_some()),
            "guidance.nodes" => given("--nodes", self.nodes.is_some()),
            "guidance.period_ticks" => given("--period-ticks", self.period_ticks.is_some()),
            "plant.rate_hz" => given("--rate-hz", self.rate_hz.is_some()),
            "plant.deadline_ticks" => given("--deadline-ticks", self.deadline_ticks.is_some())
                .or_else(|| given("--period-ticks", self.period_ticks.is_some())),
            "perturbation.kT" => given("--kT", self.k_t.is_some()),
            "perturbation.kT_start_s" => given("--kT-start-s", self.k_t_start_s.is_some()),
            "perturbation.alpha_fault.kc" | "perturbation.beta_fault.kc" => {
                given("--kc", self.kc.is_some())
            }
            "perturbation.fault_start_s" => given("--fault-start-s", self.fault_start_s.is_some()),
            _ => None,
        }
    }
}

/// A flag that was given replaces the scenario's value; one left out keeps it.
fn set<T>(field: &mut T, flag: Option<T>) {
    if let Some(v) = flag {
        *field = v;
    }
}

/// A factor for a scenario name: two decimals unless more are needed (`0.90`, `0.905`).
fn fmt_factor(k: f64) -> String {
    let two = format!("{k:.2}");
    if two.parse::<f64>() == Ok(k) {
        two
    } else {
        k.to_string()
    }
}

/// Joins a multi-line message (toml's errors quote the offending line with a caret) into one
/// line, leaving out the quoted source lines.
pub fn one_line(msg: &str) -> String {
    // The shared helper keeps the TOML source line (so a bad value names its key).
    shared_types::cli::one_line(msg)
}

/// The name of a wake mode as the flags spell it.
pub fn wake_name(w: WakeMode) -> &'static str {
    match w {
        WakeMode::Busy => "busy",
        WakeMode::Event => "event",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::cli::clap_one_line;
    use shared_types::service::validate_run_id;
    use std::path::Path;

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        Cli::try_parse_from(std::iter::once("cosim").chain(args.iter().copied()))
    }

    fn run_cmd(args: &[&str]) -> RunCmd {
        match parse(&[&["run"], args].concat()).unwrap().command {
            Command::Run(r) => *r,
            other => panic!("{other:?}"),
        }
    }

    fn plan(args: &[&str]) -> Result<Plan, UsageError> {
        run_cmd(args).resolve(|| validate_run_id("gen-1").unwrap())
    }

    /// A bad flag is reported by clap on one line naming the flag and what is allowed.
    fn bad_flag(args: &[&str], flag: &str, allowed: &str) {
        let err = parse(&[&["run"], args].concat()).expect_err(&format!("{args:?} accepted"));
        let line = clap_one_line(&err);
        assert!(!line.contains('\n'), "{line}");
        assert!(line.contains(flag), "{args:?}: {line}");
        assert!(line.contains(allowed), "{args:?}: {line}");
    }

    #[test]
    fn defaults_fly_the_builtin_thrust_loss_case() {
        let p = plan(&[]).unwrap();
        assert_eq!(p.run.as_str(), "gen-1");
        assert_eq!(p.out, Path::new("runs/gen-1"));
        assert_eq!(p.scenario, default_scenario());
        assert_eq!(p.scenario.name, "kT-0.90");
        assert_eq!(p.scenario.perturbation.k_t, 0.90);
        assert_eq!(p.mode, GuidanceMode::Linear);
        assert_eq!(p.clock, ClockMode::Realtime);
        assert_eq!(p.wake, WakeMode::Event);
        assert_eq!(p.timeout_s, 10.0);
        assert!(!p.quiet);
        assert!(p.plots);
    }

    #[test]
    fn builtin_scenario_matches_the_shipped_file() {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/kT-0.90.toml");
        assert_eq!(Scenario::load(&file).unwrap(), default_scenario());
    }

    #[test]
    fn overrides_are_applied() {
        let p = plan(&[
            "--mode",
            "qp",
            "--clock",
            "lockstep",
            "--rate-hz",
            "200",
            "--period-ticks",
            "20",
            "--deadline-ticks",
            "3",
            "--nodes",
            "12",
            "--kT",
            "1.05",
            "--kT-start-s",
            "2.5",
            "--fault-alpha",
            "lock",
            "--fault-beta",
            "hard-over-min",
            "--fault-start-s",
            "4",
            "--out",
            "x/y",
            "--run-id",
            "abc-1",
            "--timeout-s",
            "2.5",
            "--wake",
            "busy",
            "--quiet",
            "--no-plots",
        ])
        .unwrap();
        let s = &p.scenario;
        assert_eq!(p.mode, GuidanceMode::Qp);
        assert_eq!(s.guidance.mode, GuidanceMode::Qp);
        assert_eq!(p.clock, ClockMode::Lockstep);
        assert_eq!(s.plant.rate_hz, 200);
        assert_eq!(s.guidance.period_ticks, 20);
        assert_eq!(s.plant.deadline_ticks, 3);
        assert_eq!(s.guidance.nodes, 12);
        assert_eq!(s.perturbation.k_t, 1.05);
        assert_eq!(s.perturbation.k_t_start_s, 2.5);
        assert_eq!(s.perturbation.alpha_fault, ActuatorFault::LockInPlace);
        assert_eq!(s.perturbation.beta_fault, ActuatorFault::HardOverMin);
        assert_eq!(s.perturbation.fault_start_s, 4.0);
        assert_eq!(s.name, "kT-1.05");
        assert_eq!(p.out, Path::new("x/y"));
        assert_eq!(p.run.as_str(), "abc-1");
        assert_eq!(p.timeout_s, 2.5);
        assert_eq!(p.wake, WakeMode::Busy);
        assert!(p.quiet);
        assert!(!p.plots);
    }

    #[test]
    fn kc_sets_both_axes_and_unguided_keeps_the_scenario_mode() {
        let p = plan(&["--kc", "0.7", "--mode", "unguided"]).unwrap();
        let f = p.scenario.perturbation;
        assert_eq!(f.alpha_fault, ActuatorFault::Loe { kc: 0.7 });
        assert_eq!(f.beta_fault, ActuatorFault::Loe { kc: 0.7 });
        assert_eq!(p.scenario.name, "kT-0.90-kc-0.70");
        assert_eq!(p.mode, GuidanceMode::Unguided);
        assert_eq!(p.scenario.guidance.mode, GuidanceMode::Linear);
        let p = plan(&["--kc", "1", "--name", "mine"]).unwrap();
        assert_eq!(p.scenario.perturbation.alpha_fault, ActuatorFault::None);
        assert_eq!(p.scenario.name, "mine");
    }

    #[test]
    fn each_bad_flag_is_named_with_its_range() {
        bad_flag(&["--bogus"], "--bogus", "unexpected argument");
        bad_flag(&["--nodes", "1"], "--nodes", "[2, 64]");
        bad_flag(&["--nodes", "65"], "--nodes", "[2, 64]");
        bad_flag(&["--nodes", "-3"], "--nodes", "[2, 64]");
        bad_flag(&["--nodes", "ten"], "--nodes", "[2, 64]");
        bad_flag(&["--rate-hz", "0"], "--rate-hz", "[1, 10000]");
        bad_flag(&["--rate-hz", "10001"], "--rate-hz", "[1, 10000]");
        bad_flag(&["--period-ticks", "0"], "--period-ticks", "[1, 1000]");
        bad_flag(&["--period-ticks", "1001"], "--period-ticks", "[1, 1000]");
        bad_flag(&["--deadline-ticks", "0"], "--deadline-ticks", "[1, 1000]");
        bad_flag(&["--kT", "0"], "--kT", "(0, 3]");
        bad_flag(&["--kT", "3.5"], "--kT", "(0, 3]");
        bad_flag(&["--kT", "nan"], "--kT", "(0, 3]");
        bad_flag(&["--kT", "inf"], "--kT", "(0, 3]");
        bad_flag(&["--kc", "-0.1"], "--kc", "[0, 3]");
        bad_flag(&["--kc", "3.1"], "--kc", "[0, 3]");
        bad_flag(&["--kT-start-s", "-1"], "--kT-start-s", ">= 0");
        bad_flag(&["--fault-start-s", "nan"], "--fault-start-s", ">= 0");
        bad_flag(&["--fault-alpha", "loe"], "--fault-alpha", "hard-over-max");
        bad_flag(&["--fault-beta", "x"], "--fault-beta", "hard-over-min");
        bad_flag(
            &["--kc", "0.5", "--fault-alpha", "float"],
            "--kc",
            "cannot be used",
        );
        bad_flag(&["--mode", "pid"], "--mode", "linear, qp, peg or unguided");
        bad_flag(&["--clock", "wall"], "--clock", "lockstep or realtime");
        bad_flag(&["--wake", "poll"], "--wake", "busy or event");
        bad_flag(&["--timeout-s", "0"], "--timeout-s", "(0, 3600]");
        bad_flag(&["--timeout-s", "3601"], "--timeout-s", "(0, 3600]");
        bad_flag(&["--run-id", "Bad_ID"], "--run-id", "[a-z0-9-]");
        bad_flag(&["--run-id", ""], "--run-id", "[a-z0-9-]");
        bad_flag(&["--run-id", &"x".repeat(33)], "--run-id", "[a-z0-9-]");
        bad_flag(&["--nodes"], "--nodes", "value is required");
    }

    #[test]
    fn cross_checks_name_the_flag() {
        let e = plan(&["--period-ticks", "10", "--deadline-ticks", "11"]).unwrap_err();
        assert_eq!(e.flag, "--deadline-ticks");
        assert!(e.message.contains("[1, 10]"), "{e}");
        let e = plan(&["--period-ticks", "2", "--deadline-ticks", "3"]).unwrap_err();
        assert_eq!(e.flag, "--deadline-ticks");
        let e = plan(&["--deadline-ticks", "11"]).unwrap_err();
        assert_eq!(e.flag, "--deadline-ticks");
        let e = plan(&["--name", ""]).unwrap_err();
        assert_eq!(e.flag, "--name");
        assert!(e.message.contains("1 to 64 characters"), "{e}");
    }

    #[test]
    fn scenario_file_errors_name_the_file_and_key() {
        let dir = std::env::temp_dir().join(format!("cosim-args-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let write = |name: &str, text: &str| {
            let p = dir.join(name);
            std::fs::write(&p, text).unwrap();
            p.to_str().unwrap().to_string()
        };
        let missing = dir.join("missing.toml").to_str().unwrap().to_string();
        let e = plan(&["--scenario", &missing]).unwrap_err();
        assert_eq!(e.flag, "--scenario");
        assert!(e.message.contains("missing.toml"), "{e}");

        let bad = write("bad.toml", "name = \n[plant\n");
        let e = plan(&["--scenario", &bad]).unwrap_err();
        assert_eq!(e.flag, "--scenario");
        assert!(!e.to_string().contains('\n'), "{e}");
        assert!(e.message.contains("bad.toml"), "{e}");

        let unknown = write("unknown.toml", "[plant]\nrate_hz = 100\nbogus_key = 1\n");
        let e = plan(&["--scenario", &unknown]).unwrap_err();
        assert!(!e.to_string().contains('\n'), "{e}");
        assert!(e.message.contains("bogus_key"), "{e}");

        let range = write("range.toml", "[guidance]\nnodes = 1\n");
        let e = plan(&["--scenario", &range]).unwrap_err();
        assert!(e.message.contains("guidance.nodes"), "{e}");

        // A file value that conflicts with a flag: the flag that made it inconsistent.
        let deadline = write("deadline.toml", "[plant]\ndeadline_ticks = 5\n");
        let e = plan(&["--scenario", &deadline, "--period-ticks", "4"]).unwrap_err();
        assert_eq!(e.flag, "--period-ticks");
        assert!(e.message.contains("plant.deadline_ticks"), "{e}");

        // A file scenario keeps its name and mode unless told otherwise.
        let qp = write("qp.toml", "name = \"mine\"\n[guidance]\nmode = \"qp\"\n");
        let p = plan(&["--scenario", &qp, "--kT", "0.95"]).unwrap();
        assert_eq!(p.scenario.name, "mine");
        assert_eq!(p.mode, GuidanceMode::Qp);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn one_line_keeps_the_toml_source_line_and_drops_the_markers() {
        let msg = "TOML parse error at line 3, column 1\n  |\n3 | bogus = 1\n  | ^^^^^\nunknown field `bogus`\n";
        assert_eq!(
            one_line(msg),
            "TOML parse error at line 3, column 1 (`bogus = 1`): unknown field `bogus`"
        );
    }

    #[test]
    fn table_and_compare_flags() {
        match parse(&["table", "--jobs", "3", "--out", "t"])
            .unwrap()
            .command
        {
            Command::Table(t) => {
                assert_eq!(t.jobs, Some(3));
                assert_eq!(t.out.as_deref(), Some(Path::new("t")));
            }
            other => panic!("{other:?}"),
        }
        match parse(&["compare", "--no-sweep"]).unwrap().command {
            Command::Compare(c) => {
                assert!(c.no_sweep);
                assert_eq!(c.jobs, None);
            }
            other => panic!("{other:?}"),
        }
        assert!(jobs_or_cores(None) >= 1);
        assert_eq!(jobs_or_cores(Some(5)), 5);
        for sub in ["table", "compare"] {
            for bad in ["0", "65", "two"] {
                let e = parse(&[sub, "--jobs", bad]).expect_err(bad);
                let line = clap_one_line(&e);
                assert!(
                    line.contains("--jobs") && line.contains("[1, 64]"),
                    "{line}"
                );
            }
        }
    }

    #[test]
    fn reference_and_help() {
        match parse(&["reference", "--out", "d"]).unwrap().command {
            Command::Reference(r) => {
                assert_eq!(r.out.as_deref(), Some(Path::new("d")));
                assert!(r.scenario.is_none());
            }
            other => panic!("{other:?}"),
        }
        let e = parse(&[]).unwrap_err();
        assert_eq!(
            e.kind(),
            clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
        );
    }

    #[test]
    fn flags_and_scenario_keys_allow_the_same_values() {
        // At and around each shared bound, a flag is accepted exactly when the scenario key
        // set to the same value validates.
        let agree = |flag: &str, v: f64, set: &dyn Fn(&mut Scenario, f64)| {
            let mut s = default_scenario();
            set(&mut s, v);
            let by_flag = match flag {
                "--kT" => parse_kt(&v.to_string()).is_ok(),
                "--kc" => parse_kc(&v.to_string()).is_ok(),
                "--kT-start-s" => parse_start_s(&v.to_string()).is_ok(),
                "--nodes" => parse_nodes(&v.to_string()).is_ok(),
                "--period-ticks" => parse_period_ticks(&v.to_string()).is_ok(),
                "--rate-hz" => parse_rate_hz(&v.to_string()).is_ok(),
                other => panic!("{other}"),
            };
            assert_eq!(by_flag, s.validate().is_ok(), "{flag} {v}");
            by_flag
        };
        let mut accepted = 0;
        for v in [-0.5, 0.0, 1e-9, 1.0, 3.0, 3.0001] {
            accepted += usize::from(agree("--kT", v, &|s, v| s.perturbation.k_t = v));
            accepted += usize::from(agree("--kc", v, &|s, v| {
                s.perturbation.alpha_fault = ActuatorFault::Loe { kc: v };
                s.perturbation.beta_fault = ActuatorFault::Loe { kc: v };
            }));
            accepted += usize::from(agree("--kT-start-s", v, &|s, v| {
                s.perturbation.k_t_start_s = v
            }));
        }
        for v in [
            0.0, 1.0, 2.0, 64.0, 65.0, 1000.0, 1001.0, 10_000.0, 10_001.0,
        ] {
            accepted += usize::from(agree("--nodes", v, &|s, v| s.guidance.nodes = v as usize));
            accepted += usize::from(agree("--period-ticks", v, &|s, v| {
                s.guidance.period_ticks = v as u32
            }));
            accepted += usize::from(agree("--rate-hz", v, &|s, v| s.plant.rate_hz = v as u32));
        }
        // Neither all rejected nor all accepted: the bounds were crossed.
        assert!(accepted > 10 && accepted < 45, "{accepted}");
    }
}
