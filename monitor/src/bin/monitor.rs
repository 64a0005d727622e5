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
use shared_types::cli::{RunArgs, clock_name, one_line, parse_args, worker_exit};
use shared_types::scenario::ClockMode;
use shared_types::service::refused_start;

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
    /// Stay up and record the flights a launcher orders on stdin, back to back over the same
    /// iceoryx2 subscriptions (a campaign worker; the protocol is in `shared_types::worker`).
    /// The orders name each flight's scenario, run folder and clock; --scenario is not used.
    #[arg(long)]
    worker: bool,
    /// The run's guidance is this brought program (`cosim run --guidance-exec` passes its
    /// command line): summary.json's `mode` is `brought` and `guidance_program` names it.
    #[arg(long, value_name = "CMD")]
    guidance_program: Option<String>,
}

fn main() -> ExitCode {
    let cli = match parse_args::<Cli>("monitor") {
        Ok(c) => c,
        Err(code) => return code,
    };
    if cli.worker {
        return worker_exit("monitor", worker(&cli), |_| 1);
    }
    let resolved = match cli.run.resolve_in("monitor") {
        Ok(r) => r,
        Err(code) => return code,
    };
    match run(&cli, resolved) {
        Ok(code) => code,
        Err(e) => {
            // A second monitor of the run, or a run id or iceoryx2 root that cannot be used.
            if let Some(code) = refused_start("monitor", &e) {
                return code;
            }
            eprintln!("monitor: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run(cli: &Cli, r: shared_types::cli::Resolved) -> anyhow::Result<ExitCode> {
    let mut cfg = live_config(cli, &r);
    cfg.ready_file = Some(r.out.join(live::READY_FILE));
    let outcome = live::run(&cfg).with_context(|| format!("cannot observe run {}", r.run));
    shared_types::service::leave_run(&r.run);
    let outcome = outcome?;
    Ok(ExitCode::from(write_flight(cli, &r, &outcome, true)))
}

/// The live config of the flight `r` (its run tag, its heartbeat in real time).
fn live_config(cli: &Cli, r: &shared_types::cli::Resolved) -> LiveConfig {
    let mut cfg = LiveConfig::new(r.run.clone(), Duration::from_nanos(r.timeout_ns), cli.quiet);
    cfg.tag = r.tag;
    if r.clock == ClockMode::Realtime {
        cfg.heartbeat = Some(live::heartbeat_for(
            r.scenario.guidance.period_ticks,
            r.scenario.plant.rate_hz,
        ));
    }
    cfg
}

/// `monitor --worker`: records the flights ordered on stdin until its end (or a signal).
fn worker(cli: &Cli) -> anyhow::Result<()> {
    use shared_types::worker::{Answer, Control, Next, Order};
    let r0 = cli.run.resolve()?;
    let station = live::Station::open(&r0.run).context("opening the subscriptions")?;
    // Up: the launcher starts the next process only now (ports are opened in order).
    Answer::Ready(0).send()?;
    let control = Control::start();
    let result = (|| loop {
        let stopped = || {
            if station.termination_requested(Duration::ZERO) {
                anyhow::bail!("stopped by a termination signal");
            }
            Ok(())
        };
        let Some(order) = control.next_flight("monitor", stopped)? else {
            return Ok(());
        };
        let r = match cli.run.for_flight(&order) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("monitor: flight {}: {}", order.n, one_line(&e.to_string()));
                Answer::Done(order.n, 2).send()?;
                continue;
            }
        };
        station.forget_previous();
        Answer::Ready(order.n).send()?;
        let n = order.n;
        // The flight ends at the launcher's `finish` (or when the launcher is gone).
        let mut end = || loop {
            match control.next(Duration::ZERO) {
                Next::Order(Order::Finish(m)) if m == n => return true,
                Next::Closed => return true,
                Next::Idle => return false,
                _ => {}
            }
        };
        let mut cfg = live_config(cli, &r);
        // A worker's monitor drains every 5 ms, not every 0.5 ms: its queues hold a whole
        // lockstep flight (`qos::SUBSCRIBER_QUEUE_BYTES`) and it ends at `finish` with a last
        // drain, so nothing is lost, and it wakes a tenth as often (its sleeps and wake-ups
        // were the largest part of its time per flight).
        cfg.poll = Duration::from_millis(5);
        let outcome = live::record(&station, &cfg, Some(&mut end));
        let code = write_flight(cli, &r, &outcome, false);
        Answer::Done(n, code).send()?;
    })();
    let _ = shared_types::service::cleanup_run(&r0.run);
    result
}

/// Writes the run folder of a recorded flight; returns the exit status (the report text on
/// stdout when `print_report`: a worker's stdout carries its answers).
fn write_flight(
    cli: &Cli,
    r: &shared_types::cli::Resolved,
    outcome: &live::Outcome,
    print_report: bool,
) -> u8 {
    let info = RunInfo {
        run_id: r.run.to_string(),
        scenario: r.scenario.name.clone(),
        clock: clock_name(r.clock).to_owned(),
        started: outcome.started,
        duration: outcome.duration,
        scenario_full: Some(r.scenario.clone()),
        guidance_program: cli.guidance_program.clone(),
    };
    let mut summary = Summary::build(&outcome.recorder, &info, outcome.stop.reason());
    summary.peers = outcome.peers.clone();
    let written = write_outputs(&r.out, &summary, &outcome.recorder.histograms);
    if print_report {
        print!("{}", report_text(&summary));
    }
    if let Err(e) = written {
        eprintln!("monitor: --out {}: {e}", r.out.display());
        return 2;
    }
    if let Some(reason) = &summary.incomplete_reason {
        eprintln!(
            "monitor: run {} incomplete: {reason}; wrote what was recorded to {}",
            r.run,
            r.out.display()
        );
    }
    outcome.stop.exit_code()
}
