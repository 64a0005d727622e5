//! Two-process round trip through the project's services, as a smoke test of the IPC path.
//!
//! ```text
//! cargo run -p shared-types --example pingpong [--release] -- [COUNT]
//! ```
//!
//! The parent ("ping", in the plant's role) starts a copy of itself as the child ("pong", in
//! the guidance's role) under a fresh run id. Ping publishes a [`StateSample`] on `state` and
//! notifies `state_event`; pong wakes on the event, takes the newest state and answers with a
//! [`GuidanceCommand`] on `command` plus a notification on `command_event`; ping waits for the
//! answer and measures the round trip. The last state carries `last = 1`, pong then exits.
//! Finally ping cleans the run up and checks that no file of the run is left.

use std::process::{Command, ExitCode};
use std::time::{Duration, Instant};

use shared_types::messages::{CycleStatus, GuidanceCommand, GuidanceMode, StateSample};
use shared_types::service::{
    self, COMMAND_EVENT, RunId, STATE_EVENT, TransferError, cleanup_run, make_node, open_listener,
    open_notifier, publish, publisher_for, receive_latest, run_resource_paths, subscriber_for,
    validate_run_id, wait_event,
};

type Error = Box<dyn std::error::Error>;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let result = match args.get(1).map(String::as_str) {
        Some("pong") => match args.get(2).map(|r| validate_run_id(r)) {
            Some(Ok(run)) => pong(&run),
            Some(Err(e)) => Err(e.into()),
            None => Err("usage: pingpong pong <run id>".into()),
        },
        count => count
            .map(|c| c.parse::<u64>().map_err(|e| format!("COUNT: {e}")))
            .unwrap_or(Ok(1000))
            .map_err(Error::from)
            .and_then(ping),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pingpong: {e}");
            let mut source = e.source();
            while let Some(s) = source {
                eprintln!("  caused by: {s}");
                source = s.source();
            }
            ExitCode::FAILURE
        }
    }
}

fn ping(count: u64) -> Result<(), Error> {
    if count == 0 {
        return Err("COUNT must be at least 1".into());
    }
    let run = validate_run_id(&format!("pingpong-{}", std::process::id()))?;
    let mut child = Command::new(std::env::current_exe()?)
        .args(["pong", run.as_str()])
        .spawn()?;
    let outcome = ping_loop(&run, count);
    let status = child.wait()?;
    outcome?;
    if !status.success() {
        return Err(format!("pong exited with {status}").into());
    }
    let report = cleanup_run(&run)?;
    let left = run_resource_paths(&run);
    println!(
        "cleanup: {} dead node(s) cleaned, {} leftover file(s) removed, {} file(s) left",
        report.cleaned,
        report.removed_files,
        left.len()
    );
    if !left.is_empty() {
        return Err(format!("files of run {run} left behind: {left:?}").into());
    }
    Ok(())
}

fn ping_loop(run: &RunId, count: u64) -> Result<(), Error> {
    let node = make_node(run, "ping")?;
    let states = publisher_for::<StateSample>(&node)?;
    let state_event = open_notifier(&node, STATE_EVENT)?;
    let commands = subscriber_for::<GuidanceCommand>(&node)?;
    let command_event = open_listener(&node, COMMAND_EVENT)?;

    let mut rtt_ns = Vec::with_capacity(count as usize);
    let startup_deadline = Instant::now() + Duration::from_secs(10);
    for tick in 0..=count {
        let state = StateSample {
            run_id: run.hash(),
            seq: tick,
            tick,
            t_s: tick as f64 * 0.01,
            x: [6.378e6, 0.0, 0.0, 100.0, 1.5, 0.0, 1.0e5],
            engine_on: 1,
            last: u8::from(tick == count),
            ..StateSample::zeroed()
        };
        // Until pong is connected (no history: earlier samples are lost) the first state is
        // repeated.
        let answer = loop {
            let sent = Instant::now();
            publish(&states, state)?;
            state_event.notify().map_err(TransferError::Notify)?;
            if state.last != 0 {
                break None;
            }
            if let Some(cmd) = wait_answer(&commands, &command_event, tick)? {
                rtt_ns.push(sent.elapsed().as_nanos() as u64);
                break Some(cmd);
            }
            if tick > 0 || Instant::now() > startup_deadline {
                return Err(format!("no answer to tick {tick}").into());
            }
        };
        if let Some(cmd) = answer {
            cmd.is_valid(run.hash())?;
        }
    }

    rtt_ns.sort_unstable();
    let pct = |p: f64| rtt_ns[((rtt_ns.len() - 1) as f64 * p).round() as usize] as f64 / 1e3;
    if !rtt_ns.is_empty() {
        println!(
            "{} round trips state -> command: min {:.1} us, median {:.1} us, p99 {:.1} us, max {:.1} us",
            rtt_ns.len(),
            pct(0.0),
            pct(0.5),
            pct(0.99),
            pct(1.0)
        );
    }
    Ok(())
}

/// Waits up to 200 ms for the command answering `tick`.
fn wait_answer(
    commands: &service::Subscriber<GuidanceCommand>,
    event: &service::Listener,
    tick: u64,
) -> Result<Option<GuidanceCommand>, Error> {
    let deadline = Instant::now() + Duration::from_millis(200);
    loop {
        if let Some((cmd, _)) = receive_latest(commands)?
            && cmd.answers_tick == tick
        {
            return Ok(Some(cmd));
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Ok(None);
        }
        wait_event(event, Some(left))?;
    }
}

fn pong(run: &RunId) -> Result<(), Error> {
    let node = make_node(run, "pong")?;
    let states = subscriber_for::<StateSample>(&node)?;
    let state_event = open_listener(&node, STATE_EVENT)?;
    let commands = publisher_for::<GuidanceCommand>(&node)?;
    let command_event = open_notifier(&node, COMMAND_EVENT)?;

    let mut seq = 0;
    loop {
        let wake = wait_event(&state_event, Some(Duration::from_secs(5)))?;
        if wake.is_empty() || wake.notifier_dead {
            return Err("pong: ping went away".into());
        }
        let Some((state, _)) = receive_latest(&states)? else {
            continue;
        };
        state.is_valid(run.hash())?;
        if state.is_last() {
            return Ok(());
        }
        let mut cmd = GuidanceCommand {
            run_id: run.hash(),
            seq,
            answers_tick: state.tick,
            mode: GuidanceMode::Qp.as_u8(),
            status: CycleStatus::Initial.as_u8(),
            stamp_state_published_ns: state.stamp_published_ns,
            ..GuidanceCommand::zeroed()
        };
        cmd.set_profile(
            state.t_s,
            state.t_s + 100.0,
            &[state.t_s, state.t_s + 50.0, state.t_s + 100.0],
            &[[0.0, 0.0], [0.05, 0.0], [0.1, 0.0]],
        )?;
        publish(&commands, cmd)?;
        command_event.notify().map_err(TransferError::Notify)?;
        seq += 1;
    }
}
