//! The flight-reset handshake of a persistent worker (`--worker`): one plant, guidance and
//! monitor fly flights back to back over the same iceoryx2 services, and a launcher (the
//! `cosim` crate's `worker::Worker`) tells them when a flight starts and ends.
//!
//! # The control channel: the process's stdin and stdout
//!
//! The launcher is the parent of every worker process, so the control channel is the pipe
//! pair it already holds: orders come on stdin, one line each; answers go to stdout as lines
//! starting with [`ANSWER_PREFIX`] (other stdout lines are logs). A pipe rather than a new
//! iceoryx2 service: a dead launcher is an end of file (the process exits), a dead process is
//! an end of file for the launcher (no liveness polling), nothing is added to the wire types
//! of [`crate::messages`], and the data path stays exactly that of a lone run.
//!
//! Orders (tab-separated, so paths may contain spaces):
//!
//! * `flight <n> <clock> <mode> <scenario file> <out folder>`: reset every per-flight state,
//!   open the run folder of flight `n`, answer `ready <n>` once this process can take the
//!   flight's first message; fly; write the files and answer `done <n> <exit status>` (the
//!   status a lone process would exit with). `mode` is `-` for the scenario's own.
//! * `finish <n>` (monitor only): the plant and the guidance are done with flight `n`; record
//!   what is still queued, write the files and answer `done`.
//!
//! # Stale messages: the flight number in the run tag
//!
//! Every message carries the run tag (`run_id`) and every receiver drops messages of another
//! tag. A worker flight's tag is [`flight_tag`]: the hash of the run id *and* the flight
//! number, so a late message of flight `n - 1` is rejected by the checks every receiver
//! already makes, with no change to the wire layout. The flight number is not put in the
//! service name: new services per flight would cost what a process start costs (the setup
//! the worker exists to avoid). Before answering `ready`, each process also empties its
//! queues of what the previous flight left, so that nothing of it is even counted as rejected
//! (a lone run's counts start at 0).

use std::io::BufRead;
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use crate::messages::{GuidanceMode, UnknownName};
use crate::scenario::ClockMode;
use crate::service::{RunId, fnv1a64};

/// The prefix of every answer line on a worker process's stdout.
pub const ANSWER_PREFIX: &str = "pmpc-worker";

/// The run tag of flight `n` of a worker running under `run` (the `run_id` field of its
/// messages). Run ids cannot contain `#`, so no flight's tag is the hash of a run id's string.
pub fn flight_tag(run: &RunId, n: u64) -> u64 {
    fnv1a64(format!("{}#flight-{n}", run.as_str()).as_bytes())
}

/// One flight as the launcher orders it.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightOrder {
    /// Flight number, from 1, increasing within one worker.
    pub n: u64,
    /// Clock of the flight.
    pub clock: ClockMode,
    /// Guidance mode (`None`: the scenario's `guidance.mode`).
    pub mode: Option<GuidanceMode>,
    /// Scenario file.
    pub scenario: PathBuf,
    /// Run folder of the flight.
    pub out: PathBuf,
}

/// A line on a worker process's stdin.
#[derive(Debug, Clone, PartialEq)]
pub enum Order {
    /// Fly a flight.
    Flight(FlightOrder),
    /// The monitor may end flight `n`.
    Finish(u64),
}

/// A line a worker process answers with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Answer {
    /// Ready for the first message of flight `n`.
    Ready(u64),
    /// Flight `n` is over for this process, its files written; the exit status a lone
    /// process would have had.
    Done(u64, u8),
}

/// A control line that cannot be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("worker control line {line:?}: {what}")]
pub struct BadLine {
    /// The line.
    pub line: String,
    /// What is wrong.
    pub what: String,
}

fn bad(line: &str, what: impl Into<String>) -> BadLine {
    BadLine {
        line: line.to_owned(),
        what: what.into(),
    }
}

fn number(line: &str, field: Option<&str>) -> Result<u64, BadLine> {
    field
        .and_then(|f| f.parse().ok())
        .ok_or_else(|| bad(line, "the flight number must be a non-negative integer"))
}

impl Order {
    /// The line (without its newline).
    pub fn to_line(&self) -> String {
        match self {
            Order::Flight(f) => format!(
                "flight\t{}\t{}\t{}\t{}\t{}",
                f.n,
                crate::cli::clock_name(f.clock),
                f.mode.map_or("-", GuidanceMode::name),
                f.scenario.display(),
                f.out.display()
            ),
            Order::Finish(n) => format!("finish\t{n}"),
        }
    }

    /// Reads a line written by [`Order::to_line`].
    pub fn parse(line: &str) -> Result<Order, BadLine> {
        let mut f = line.split('\t');
        match f.next() {
            Some("flight") => {
                let n = number(line, f.next())?;
                let clock = crate::cli::parse_clock(f.next().unwrap_or(""))
                    .map_err(|e| bad(line, format!("clock: {e}")))?;
                let mode = match f.next() {
                    Some("-") => None,
                    Some(m) => Some(
                        m.parse()
                            .map_err(|e: UnknownName| bad(line, e.to_string()))?,
                    ),
                    None => return Err(bad(line, "missing the mode")),
                };
                let (Some(scenario), Some(out), None) = (f.next(), f.next(), f.next()) else {
                    return Err(bad(line, "expected a scenario file and an out folder"));
                };
                Ok(Order::Flight(FlightOrder {
                    n,
                    clock,
                    mode,
                    scenario: scenario.into(),
                    out: out.into(),
                }))
            }
            Some("finish") => Ok(Order::Finish(number(line, f.next())?)),
            _ => Err(bad(line, "expected `flight` or `finish`")),
        }
    }
}

impl Answer {
    /// The line (without its newline).
    pub fn to_line(&self) -> String {
        match self {
            Answer::Ready(n) => format!("{ANSWER_PREFIX} ready {n}"),
            Answer::Done(n, code) => format!("{ANSWER_PREFIX} done {n} {code}"),
        }
    }

    /// Reads an answer line; `None` for any other line (a log line on stdout).
    pub fn parse(line: &str) -> Option<Answer> {
        let mut f = line.strip_prefix(ANSWER_PREFIX)?.split_whitespace();
        let kind = f.next()?;
        let n = f.next()?.parse().ok()?;
        match (kind, f.next(), f.next()) {
            ("ready", None, None) => Some(Answer::Ready(n)),
            ("done", Some(code), None) => Some(Answer::Done(n, code.parse().ok()?)),
            _ => None,
        }
    }

    /// Writes the answer to stdout and flushes it (the launcher waits on it).
    pub fn send(&self) -> std::io::Result<()> {
        use std::io::Write;
        let mut out = std::io::stdout().lock();
        writeln!(out, "{}", self.to_line())?;
        out.flush()
    }
}

/// What [`Control::next`] found on stdin.
#[derive(Debug)]
pub enum Next {
    /// An order.
    Order(Order),
    /// A line that is not an order (answered by the caller with an error line on stderr).
    Bad(BadLine),
    /// Nothing within the wait.
    Idle,
    /// End of file: the launcher is gone or done; the process exits.
    Closed,
}

/// The stdin of a worker process, read by a thread so that the loops can look for an order
/// without blocking (the monitor's `finish` comes while it records).
pub struct Control {
    lines: mpsc::Receiver<String>,
}

impl Control {
    /// Starts reading stdin.
    pub fn start() -> Control {
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in std::io::stdin().lock().lines() {
                let Ok(line) = line else { break };
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Control { lines: rx }
    }

    /// The next order, waiting at most `wait`.
    pub fn next(&self, wait: Duration) -> Next {
        match self.lines.recv_timeout(wait) {
            Ok(line) => match Order::parse(line.trim_end()) {
                Ok(o) => Next::Order(o),
                Err(e) => Next::Bad(e),
            },
            Err(mpsc::RecvTimeoutError::Timeout) => Next::Idle,
            Err(mpsc::RecvTimeoutError::Disconnected) => Next::Closed,
        }
    }

    /// Waits for the next flight order: `Ok(None)` at the end of stdin. A line that is not
    /// an order is reported on stderr as `who: ...` and skipped, a `finish` outside a flight
    /// is ignored, and `idle` runs between lines (every 100 ms; a signal check): its error
    /// ends the wait.
    pub fn next_flight<E>(
        &self,
        who: &str,
        mut idle: impl FnMut() -> Result<(), E>,
    ) -> Result<Option<FlightOrder>, E> {
        loop {
            match self.next(Duration::from_millis(100)) {
                Next::Order(Order::Flight(f)) => return Ok(Some(f)),
                Next::Closed => return Ok(None),
                Next::Bad(e) => eprintln!("{who}: {e}"),
                Next::Idle | Next::Order(Order::Finish(_)) => idle()?,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::validate_run_id;

    #[test]
    fn orders_round_trip() {
        let o = Order::Flight(FlightOrder {
            n: 7,
            clock: ClockMode::Lockstep,
            mode: Some(GuidanceMode::Qp),
            scenario: "/tmp/a b/s.toml".into(),
            out: "/tmp/a b/out".into(),
        });
        assert_eq!(Order::parse(&o.to_line()), Ok(o));
        let o = Order::Flight(FlightOrder {
            n: 1,
            clock: ClockMode::Realtime,
            mode: None,
            scenario: "s.toml".into(),
            out: "o".into(),
        });
        assert_eq!(Order::parse(&o.to_line()), Ok(o));
        assert_eq!(Order::parse("finish\t3"), Ok(Order::Finish(3)));
    }

    #[test]
    fn bad_orders_are_named() {
        for line in [
            "",
            "fly\t1",
            "finish\t-1",
            "flight\tx\tlockstep\t-\ts\to",
            "flight\t1\tslow\t-\ts\to",
            "flight\t1\tlockstep\tfast\ts\to",
            "flight\t1\tlockstep\t-\ts",
            "flight\t1\tlockstep\t-\ts\to\textra",
        ] {
            let e = Order::parse(line).unwrap_err();
            assert_eq!(e.line, line);
            assert!(!e.what.is_empty());
        }
    }

    #[test]
    fn answers_round_trip_and_logs_are_not_answers() {
        for a in [Answer::Ready(4), Answer::Done(4, 0), Answer::Done(9, 130)] {
            assert_eq!(Answer::parse(&a.to_line()), Some(a));
        }
        assert_eq!(Answer::parse("run 1: /tmp/x"), None);
        assert_eq!(Answer::parse("pmpc-worker done 1"), None);
        assert_eq!(Answer::parse("pmpc-worker done 1 300"), None);
        assert_eq!(Answer::parse("pmpc-worker ready 1 2"), None);
    }

    #[test]
    fn flight_tags_differ_by_flight_and_from_the_run_hash() {
        let run = validate_run_id("w-1").unwrap();
        let tags: Vec<u64> = (1..=3).map(|n| flight_tag(&run, n)).collect();
        assert!(tags[0] != tags[1] && tags[1] != tags[2] && tags[0] != tags[2]);
        assert!(tags.iter().all(|&t| t != run.hash()));
        assert_eq!(flight_tag(&run, 2), tags[1]);
        let other = validate_run_id("w-2").unwrap();
        assert_ne!(flight_tag(&other, 1), tags[0]);
    }
}
