//! The command-line flags every process shares, validated once into plain values.

use std::path::PathBuf;

use crate::scenario::{ClockMode, ConfigError, Scenario};
use crate::service::{RunId, validate_run_id};

/// Flags common to `plant`, `guidance` and `monitor`.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// Run id shared by the three processes of one flight: 1 to 32 characters of a-z, 0-9
    /// and '-', starting with a letter or digit. All iceoryx2 resources of the run carry it.
    #[arg(long = "run-id")]
    pub run_id: String,
    /// Scenario file (TOML); without it, the built-in nominal scenario.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Run folder for this process's output files (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Clock: lockstep (deterministic, waits for each command) or realtime.
    #[arg(long, default_value = "realtime", value_parser = parse_clock)]
    pub clock: ClockMode,
    /// How long to wait for a peer before giving up (lockstep) or declaring it gone, s;
    /// in (0, 3600].
    #[arg(long = "timeout-s", default_value_t = 10.0, allow_hyphen_values = true)]
    pub timeout_s: f64,
}

/// A clock name that is neither `lockstep` nor `realtime`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("expected lockstep or realtime, got {0:?}")]
pub struct UnknownClock(pub String);

/// Parses `lockstep` or `realtime`.
pub fn parse_clock(s: &str) -> Result<ClockMode, UnknownClock> {
    match s {
        "lockstep" => Ok(ClockMode::Lockstep),
        "realtime" => Ok(ClockMode::Realtime),
        _ => Err(UnknownClock(s.to_owned())),
    }
}

/// The name of a clock mode as the flags and summaries spell it.
pub fn clock_name(c: ClockMode) -> &'static str {
    match c {
        ClockMode::Lockstep => "lockstep",
        ClockMode::Realtime => "realtime",
    }
}

/// A bad flag or value: one line for the user; the processes exit with status 2.
#[derive(Debug, thiserror::Error)]
pub enum UsageError {
    /// A flag's value is outside its range.
    #[error("{flag}: {message}")]
    Flag {
        /// The flag, e.g. `--timeout-s`.
        flag: &'static str,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// The scenario file is bad.
    #[error("--scenario: {0}")]
    Scenario(#[from] ConfigError),
}

/// Validated common flags.
#[derive(Debug, Clone)]
pub struct Resolved {
    /// Run id.
    pub run: RunId,
    /// Scenario.
    pub scenario: Scenario,
    /// Run folder (exists and is writable).
    pub out: PathBuf,
    /// Clock.
    pub clock: ClockMode,
    /// Peer timeout, ns.
    pub timeout_ns: u64,
    /// The run tag every message of this flight carries (`run_id`): the run id's hash for a
    /// lone run, [`crate::worker::flight_tag`] for a worker's flight.
    pub tag: u64,
}

impl RunArgs {
    /// Validates the flags, loads the scenario and makes sure the run folder is writable.
    pub fn resolve(&self) -> Result<Resolved, UsageError> {
        let run = validate_run_id(&self.run_id).map_err(|e| UsageError::Flag {
            flag: "--run-id",
            message: e.to_string(),
        })?;
        if !(self.timeout_s.is_finite() && self.timeout_s > 0.0 && self.timeout_s <= 3600.0) {
            return Err(UsageError::Flag {
                flag: "--timeout-s",
                message: format!("{} is out of range: allowed (0, 3600] s", self.timeout_s),
            });
        }
        let scenario = match &self.scenario {
            Some(p) => Scenario::load(p)?,
            None => Scenario::default(),
        };
        ensure_writable_dir(&self.out)?;
        Ok(Resolved {
            tag: run.hash(),
            run,
            scenario,
            out: self.out.clone(),
            clock: self.clock,
            timeout_ns: (self.timeout_s * 1e9) as u64,
        })
    }
}

impl RunArgs {
    /// [`Self::resolve`] in the `main` of the process `name`: bad flags are one line
    /// `<name>: <what is wrong>` on stderr and exit status 2.
    pub fn resolve_in(&self, name: &str) -> Result<Resolved, std::process::ExitCode> {
        self.resolve().map_err(|e| {
            eprintln!("{name}: {}", one_line(&e.to_string()));
            std::process::ExitCode::from(2)
        })
    }

    /// The flags of flight `order` of a worker (`--worker`): these flags with the order's
    /// scenario, run folder and clock, resolved, and the flight's own run tag.
    pub fn for_flight(&self, order: &crate::worker::FlightOrder) -> Result<Resolved, UsageError> {
        let args = RunArgs {
            scenario: Some(order.scenario.clone()),
            out: order.out.clone(),
            clock: order.clock,
            ..self.clone()
        };
        let mut r = args.resolve()?;
        r.tag = crate::worker::flight_tag(&r.run, order.n);
        Ok(r)
    }
}

/// Creates `dir` if missing and checks that a file can be written in it. On failure,
/// removes the folders it created, so a bad `--out` leaves nothing behind.
pub fn ensure_writable_dir(dir: &std::path::Path) -> Result<(), UsageError> {
    let fail = |e: std::io::Error| UsageError::Flag {
        flag: "--out",
        message: format!("cannot write to {}: {e}", dir.display()),
    };
    // The outermost folder of `dir` that does not exist yet (what create_dir_all creates).
    let first_missing = dir
        .ancestors()
        .take_while(|a| !a.as_os_str().is_empty() && std::fs::symlink_metadata(a).is_err())
        .last()
        .map(std::path::Path::to_path_buf);
    let result = (|| {
        std::fs::create_dir_all(dir)?;
        let probe = dir.join(format!(".write-probe-{}", std::process::id()));
        std::fs::write(&probe, b"")?;
        std::fs::remove_file(&probe)
    })();
    if let Err(e) = result {
        if let Some(created) = first_missing {
            let _ = std::fs::remove_dir_all(created);
        }
        return Err(fail(e));
    }
    Ok(())
}

/// A multi-line message (a TOML parse error with its source snippet) on one line: the
/// snippet's source line is kept in backquotes after the position (it names the key), the
/// caret and gutter lines are dropped, the rest is joined with `: `.
pub fn one_line(msg: &str) -> String {
    let mut parts: Vec<String> = Vec::new();
    for l in msg.lines().map(str::trim).filter(|l| !l.is_empty()) {
        let digits = l.trim_start_matches(|c: char| c.is_ascii_digit());
        if l.starts_with('|') {
            continue;
        }
        if digits.len() < l.len() && digits.trim_start().starts_with('|') {
            let src = digits.trim_start()[1..].trim();
            if let Some(last) = parts.last_mut()
                && !src.is_empty()
            {
                last.push_str(&format!(" (`{src}`)"));
            }
            continue;
        }
        parts.push(l.to_owned());
    }
    parts.join(": ")
}

/// A clap error on one line: its first paragraph (the error itself, the usage and the
/// "For more information" hint dropped), plus clap's "a similar argument exists" tip, without
/// the `error: ` prefix.
pub fn clap_one_line(e: &clap::Error) -> String {
    let text = e.to_string();
    let mut parts: Vec<String> = Vec::new();
    for (i, para) in text.split("\n\n").enumerate() {
        let para = para.trim();
        let keep = i == 0 || para.starts_with("tip: a similar");
        if keep && !para.is_empty() {
            let joined = para.lines().map(str::trim).collect::<Vec<_>>().join(" ");
            parts.push(joined);
        }
    }
    let line = parts.join("; ");
    line.strip_prefix("error: ").unwrap_or(&line).to_string()
}

/// Parses the command line of the process `name`: `--help` and `--version` print as clap
/// prints them (exit status 0); any other error is one line `<name>: <what is wrong>` on
/// stderr and exit status 2.
pub fn parse_args<P: clap::Parser>(name: &str) -> Result<P, std::process::ExitCode> {
    use clap::error::ErrorKind;
    P::try_parse().map_err(|e| match e.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            std::process::ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2))
        }
        _ => {
            eprintln!("{name}: {}", clap_one_line(&e));
            std::process::ExitCode::from(2)
        }
    })
}

/// How a `--worker` process ends: status 0 when it served every order, else the error on one
/// line `<name>: worker: <error>` and the status `status` gives it.
pub fn worker_exit<E: std::fmt::Display>(
    name: &str,
    result: Result<(), E>,
    status: impl FnOnce(&E) -> u8,
) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{name}: worker: {}", one_line(&format!("{e:#}")));
            std::process::ExitCode::from(status(&e))
        }
    }
}

/// `--worker` of the plant and the guidance: the stop signals installed ([`crate::stop`]),
/// `serve` run, the run's files removed once it ends (however it ended), and its end as
/// [`worker_exit`] gives it.
pub fn serve_worker<E: std::fmt::Display>(
    name: &str,
    run: &RunArgs,
    serve: impl FnOnce() -> Result<(), E>,
    status: impl FnOnce(&E) -> u8,
) -> std::process::ExitCode {
    crate::stop::install();
    let result = serve();
    if let Ok(id) = validate_run_id(&run.run_id) {
        let _ = crate::service::cleanup_run(&id);
    }
    worker_exit(name, result, status)
}

/// The one flight of the plant or the guidance (not a worker): the stop signals installed (from
/// here a SIGINT/SIGTERM ends the flight at its next step), `fly` run, the run left
/// ([`crate::service::leave_run`]), and its end: `<name>: <report>` and status 0; stopped,
/// [`crate::stop::stopped_exit`] with what was `written`; a failure `known` names (it says
/// why and gives the status); a refused start ([`crate::service::refused_start`], status 2);
/// any other failure, the error and status 3.
pub fn fly_once<T>(
    name: &str,
    resolved: &Resolved,
    fly: impl FnOnce(&Resolved) -> anyhow::Result<T>,
    report: impl FnOnce(&T) -> String,
    written: &str,
    known: impl FnOnce(&anyhow::Error) -> Option<std::process::ExitCode>,
) -> std::process::ExitCode {
    crate::stop::install();
    let result = fly(resolved);
    crate::service::leave_run(&resolved.run);
    let e = match result {
        Ok(t) => {
            eprintln!("{name}: {}", report(&t));
            return std::process::ExitCode::SUCCESS;
        }
        Err(e) => e,
    };
    crate::stop::stopped_exit(name, e.downcast_ref(), written)
        .or_else(|| known(&e))
        .or_else(|| crate::service::refused_start(name, &e))
        .unwrap_or_else(|| {
            eprintln!("{e:#}");
            std::process::ExitCode::from(3)
        })
}
