//! `monitor`: records one run of the co-simulation and writes its run folder.
//!
//! Exit status: 0 the flight reached its last sample; 2 bad flags, an unwritable `--out`, or
//! a run that already has a live monitor (or a run id or iceoryx2 root that cannot be used);
//! 3 the peers went silent for `--timeout-s` or the plant died; 130 stopped by SIGINT/SIGTERM;
//! 1 any other failure (e.g. iceoryx2 setup).

use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context as _;
use clap::Parser;
use monitor::live::{self, LiveConfig};
use monitor::{RunInfo, Summary, report_text, write_outputs};
use shared_types::cli::{RunArgs, clock_name, one_line, parse_args};
use shared_types::scenario::ClockMode;
use shared_types::service::ServiceError;

/// Observes a run's plant and guidance over iceoryx2 and writes summary.json, hist/*.hgrm
/// and latency.hlog into --out.
#[derive(Parser, Debug)]
// Negative numbers are values, so `--timeout-s -1` gets the range message, not "unexpected
// argument".
#[command(name = "monitor", version, allow_negative_numbers = true)]
struct Cli {
    #[command(flatten)]
    run: RunArgs,
    /// Print no live status line on stderr.
    #[arg(long)]
    quiet: bool,
}

fn main() -> ExitCode {
    let cli = match parse_args::<Cli>("monitor") {
        Ok(c) => c,
        Err(code) => return code,
    };
    let resolved = match cli.run.resolve() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("monitor: {}", one_line(&e.to_string()));
            return ExitCode::from(2);
        }
    };
    match run(&cli, resolved) {
        Ok(code) => code,
        Err(e) => {
            // A second monitor of the run, or a run id or iceoryx2 root that cannot be used:
            // bad input, one line.
            if let Some(r) = e
                .downcast_ref::<ServiceError>()
                .filter(|r| r.is_start_refusal())
            {
                eprintln!("monitor: {r}");
                return ExitCode::from(2);
            }
            eprintln!("monitor: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run(cli: &Cli, r: shared_types::cli::Resolved) -> anyhow::Result<ExitCode> {
    let mut cfg = LiveConfig::new(r.run.clone(), Duration::from_nanos(r.timeout_ns), cli.quiet);
    cfg.ready_file = Some(r.out.join(live::READY_FILE));
    if r.clock == ClockMode::Realtime {
        cfg.heartbeat = Some(live::heartbeat_for(
            r.scenario.guidance.period_ticks,
            r.scenario.plant.rate_hz,
        ));
    }
    let outcome = live::run(&cfg).with_context(|| format!("cannot observe run {}", r.run));
    shared_types::service::leave_run(&r.run);
    let outcome = outcome?;
    if outcome.receive_errors > 0 {
        eprintln!(
            "monitor: warning: {} receive error(s) from iceoryx2",
            outcome.receive_errors
        );
    }
    let info = RunInfo {
        run_id: r.run.to_string(),
        scenario: r.scenario.name.clone(),
        clock: clock_name(r.clock).to_owned(),
        started: outcome.started,
        duration: outcome.duration,
        scenario_full: Some(r.scenario.clone()),
    };
    let mut summary = Summary::build(&outcome.recorder, &info, outcome.stop.reason());
    summary.peers = outcome.peers.clone();
    let written = write_outputs(&r.out, &summary, &outcome.recorder.histograms);
    print!("{}", report_text(&summary));
    if let Err(e) = written {
        eprintln!("monitor: --out {}: {e}", r.out.display());
        return Ok(ExitCode::from(2));
    }
    if let Some(reason) = &summary.incomplete_reason {
        eprintln!(
            "monitor: run {} incomplete: {reason}; wrote what was recorded to {}",
            r.run,
            r.out.display()
        );
    }
    Ok(ExitCode::from(outcome.stop.exit_code()))
}
