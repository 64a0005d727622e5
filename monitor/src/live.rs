//! The live loop: subscribe to the four services of a run, drain and record, watch the
//! peers, decide when to stop. The only IPC part of the library.

use std::io::Write as _;
use std::time::{Duration, Instant, SystemTime};

use iceoryx2::node::NodeWaitFailure;
use iceoryx2::prelude::*;
use shared_types::clock::now_ns;
use shared_types::messages::{CycleReport, GuidanceCommand, StateSample, TickReport};
use shared_types::service::{
    Liveness, PortError, RunId, ServiceError, Subscriber, liveness_of, make_node, run_config,
    subscriber_for,
};
use shared_types::state::StateDeg;

use crate::recorder::Recorder;
use crate::summary::Peers;

/// Node name of the monitor.
pub const NODE_NAME: &str = "monitor";
/// Node name of the plant, watched for liveness.
pub const PLANT_NODE: &str = "plant";
/// Node name of the guidance, watched for liveness (informational).
pub const GUIDANCE_NODE: &str = "guidance";

/// Timing of the live loop.
#[derive(Debug, Clone)]
pub struct LiveConfig {
    /// The run to observe.
    pub run: RunId,
    /// The run tag of the flight's messages: the run id's hash, or a worker flight's
    /// (`shared_types::worker::flight_tag`).
    pub tag: u64,
    /// Stop when no message at all arrived for this long.
    pub timeout: Duration,
    /// Print no status line.
    pub quiet: bool,
    /// Sleep between two drains of the subscribers.
    pub poll: Duration,
    /// Period of the node-liveness check.
    pub liveness_period: Duration,
    /// The longest the loop keeps draining after the final state sample and tick report,
    /// for a guidance whose node stays up after the end (a guidance that leaves, as the
    /// built-in one does once it has seen the last state, ends the loop at once).
    pub drain_after_end: Duration,
    /// Period of the status line.
    pub status_period: Duration,
    /// The guidance's heartbeat deadline: it is counted silent when no cycle report came for
    /// this long while state samples keep coming (`None`: not watched, e.g. in lockstep,
    /// where wall time says nothing about the guidance).
    pub heartbeat: Option<Duration>,
    /// A file written once the subscriptions are open and removed when the loop ends (the
    /// launcher starts the flight only then: [`READY_FILE`]).
    pub ready_file: Option<std::path::PathBuf>,
}

/// The monitor's readiness file in the run folder: present while its subscriptions are open.
pub const READY_FILE: &str = "monitor.ready";

impl LiveConfig {
    /// The defaults: poll every 0.5 ms, check liveness every 50 ms, drain at most 200 ms
    /// after the end, status line every 0.5 s, no heartbeat deadline.
    pub fn new(run: RunId, timeout: Duration, quiet: bool) -> Self {
        LiveConfig {
            tag: run.hash(),
            run,
            timeout,
            quiet,
            poll: Duration::from_micros(500),
            liveness_period: Duration::from_millis(50),
            drain_after_end: Duration::from_millis(200),
            status_period: Duration::from_millis(500),
            heartbeat: None,
            ready_file: None,
        }
    }
}

/// The heartbeat deadline of a real-time guidance: one guidance period plus 100 ms.
pub fn heartbeat_for(period_ticks: u32, rate_hz: u32) -> Duration {
    Duration::from_secs_f64(f64::from(period_ticks) / f64::from(rate_hz.max(1)))
        + Duration::from_millis(100)
}

/// Why the live loop stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum Stop {
    /// The flight reached its last sample.
    Complete,
    /// No message arrived for the timeout.
    Timeout {
        /// The timeout, s.
        secs: f64,
        /// Extra diagnosis (e.g. the guidance node is gone).
        note: Option<String>,
    },
    /// The plant's node died or disappeared before the final sample.
    PlantGone(String),
    /// SIGINT or SIGTERM.
    Signal,
}

impl Stop {
    /// The `incomplete_reason` of the summary (`None` when complete).
    pub fn reason(&self) -> Option<String> {
        match self {
            Stop::Complete => None,
            Stop::Timeout { secs, note } => Some(match note {
                Some(n) => format!("no message from plant for {secs} s ({n})"),
                None => format!("no message from plant for {secs} s"),
            }),
            Stop::PlantGone(why) => Some(why.clone()),
            Stop::Signal => Some("stopped by a termination signal (SIGINT/SIGTERM)".into()),
        }
    }

    /// The process exit status: 0 complete, 3 timeout or plant gone, 130 signal.
    pub fn exit_code(&self) -> u8 {
        match self {
            Stop::Complete => 0,
            Stop::Timeout { .. } | Stop::PlantGone(_) => 3,
            Stop::Signal => 130,
        }
    }
}

/// What the live loop recorded.
#[derive(Debug)]
pub struct Outcome {
    /// The recording.
    pub recorder: Recorder,
    /// Why it stopped.
    pub stop: Stop,
    /// Wall-clock start.
    pub started: SystemTime,
    /// Wall-clock length.
    pub duration: Duration,
    /// Samples that could not be received (iceoryx2 receive errors).
    pub receive_errors: u64,
    /// What the monitor saw of the peers' processes.
    pub peers: Peers,
}

/// The one-line live status: sim time, altitude, speed, ticks, cycles, misses.
pub fn status_line(rec: &Recorder) -> String {
    let (t, h_km, v) = match &rec.last_state {
        Some(s) => {
            let d = StateDeg::from_state(&s.state());
            (s.t_s, d.h_m / 1000.0, d.v_mps)
        }
        None => (0.0, 0.0, 0.0),
    };
    let c = &rec.counters;
    format!(
        "t {t:8.2} s  h {h_km:7.2} km  V {v:8.1} m/s  ticks {}  cycles {}  misses {}",
        c.ticks, c.guidance_cycles, c.deadline_misses
    )
}

#[derive(Debug, Clone, Default)]
struct PeerWatch {
    plant_seen: bool,
    guidance_seen: bool,
    /// The guidance is dead or gone right now.
    guidance_down: bool,
    peers: Peers,
}

impl PeerWatch {
    /// Looks at the run's node list, records what changed for the guidance, and returns why
    /// the plant is gone, if it is. `tick` is the newest state's tick.
    fn check(&mut self, config: &Config, tick: Option<u64>) -> Option<String> {
        let [plant, guidance] = liveness_of(config, [PLANT_NODE, GUIDANCE_NODE])?;
        let now = now_ns();
        let down = match guidance {
            Liveness::Alive => {
                if self.guidance_down {
                    self.guidance_down = false;
                    if self.peers.guidance_rejoined_at_tick.is_none() {
                        self.peers.guidance_rejoined_at_tick = tick;
                        self.peers.guidance_rejoined_detected_ns = Some(now);
                    }
                    eprintln!(
                        "\nmonitor: a guidance node is alive again (tick {})",
                        tick.unwrap_or(0)
                    );
                }
                self.guidance_seen = true;
                None
            }
            Liveness::Dead if self.guidance_seen => Some("node dead"),
            Liveness::Absent if self.guidance_seen => Some("node gone"),
            _ => None,
        };
        if let Some(how) = down
            && !self.guidance_down
        {
            self.guidance_down = true;
            self.peers.guidance_outages += 1;
            if self.peers.guidance_dead_at_tick.is_none() {
                self.peers.guidance_dead_at_tick = tick;
                self.peers.guidance_dead_detected_ns = Some(now);
                self.peers.guidance_dead_how = Some(how.to_owned());
            }
        }
        let why = match plant {
            Liveness::Alive => {
                self.plant_seen = true;
                None
            }
            Liveness::Dead => {
                Some("plant process died before its last sample (iceoryx2 node dead)".to_owned())
            }
            Liveness::Absent if self.plant_seen => {
                Some("plant node gone before its last sample".to_owned())
            }
            _ => None,
        };
        if why.is_some() && self.peers.plant_dead_at_tick.is_none() {
            self.peers.plant_dead_at_tick = tick;
            self.peers.plant_dead_detected_ns = Some(now);
        }
        why
    }

    /// After the flight's last sample the guidance leaves (its node goes) by design: only a
    /// dead node (a killed or crashed guidance) is recorded then. Whether the guidance is
    /// done: its node gone or dead, so that it sends nothing more (what it sent is already
    /// queued).
    fn check_after_end(&mut self, config: &Config, tick: Option<u64>) -> bool {
        let guidance = liveness_of(config, [GUIDANCE_NODE]);
        let done = matches!(guidance, Some([Liveness::Absent | Liveness::Dead]));
        if self.guidance_down || !self.guidance_seen {
            return done;
        }
        if let Some([Liveness::Dead]) = guidance {
            self.guidance_down = true;
            self.peers.guidance_outages += 1;
            if self.peers.guidance_dead_at_tick.is_none() {
                self.peers.guidance_dead_at_tick = tick;
                self.peers.guidance_dead_detected_ns = Some(now_ns());
                self.peers.guidance_dead_how = Some("node dead".to_owned());
            }
        }
        done
    }

    /// Takes back an outage [`PeerWatch::check`] recorded since `before`: the guidance left
    /// after the flight's end (its last states were still queued when its node went).
    fn forget_guidance_outage(&mut self, before: &PeerWatch) {
        self.guidance_down = before.guidance_down;
        self.peers.guidance_outages = before.peers.guidance_outages;
        self.peers.guidance_dead_at_tick = before.peers.guidance_dead_at_tick;
        self.peers.guidance_dead_detected_ns = before.peers.guidance_dead_detected_ns;
        self.peers.guidance_dead_how = before.peers.guidance_dead_how.clone();
    }

    fn note(&self) -> Option<String> {
        self.guidance_down
            .then(|| "the guidance node is gone".to_owned())
    }
}

/// Guidance heartbeat: counts a silence when no cycle report came for the deadline while
/// the plant's states keep coming.
#[derive(Debug)]
struct Heartbeat {
    deadline: Duration,
    last_cycles: u64,
    last_beat: Instant,
    silent: bool,
}

impl Heartbeat {
    fn new(deadline: Duration, now: Instant) -> Self {
        Heartbeat {
            deadline,
            last_cycles: 0,
            last_beat: now,
            silent: false,
        }
    }

    fn update(&mut self, rec: &Recorder, peers: &mut Peers, now: Instant) {
        let cycles = rec.counters.guidance_cycles;
        if cycles != self.last_cycles {
            self.last_cycles = cycles;
            self.last_beat = now;
            self.silent = false;
            return;
        }
        // Not before the first cycle report (the guidance computes its reference first).
        if cycles == 0 || self.silent || now.duration_since(self.last_beat) < self.deadline {
            return;
        }
        self.silent = true;
        peers.guidance_silences += 1;
        if peers.guidance_silent_at_tick.is_none() {
            peers.guidance_silent_at_tick = rec.last_state.map(|s| s.tick);
        }
    }
}

/// Where a message stands in its stream: newer messages have larger keys. States and tick
/// reports come from the one plant: by sequence number. Commands and cycle reports by the
/// tick they answer, then sequence number: a restarted guidance starts its numbers again
/// but answers later ticks.
trait Ordered {
    fn key(&self) -> (u64, u64);
    fn valid(&self, run: u64) -> bool;
}

impl Ordered for StateSample {
    fn key(&self) -> (u64, u64) {
        (0, self.seq)
    }
    fn valid(&self, run: u64) -> bool {
        self.is_valid(run).is_ok()
    }
}

impl Ordered for TickReport {
    fn key(&self) -> (u64, u64) {
        (0, self.seq)
    }
    fn valid(&self, run: u64) -> bool {
        self.is_valid(run).is_ok()
    }
}

impl Ordered for GuidanceCommand {
    fn key(&self) -> (u64, u64) {
        (self.answers_tick, self.seq)
    }
    fn valid(&self, run: u64) -> bool {
        self.is_valid(run).is_ok()
    }
}

impl Ordered for CycleReport {
    fn key(&self) -> (u64, u64) {
        (self.answers_tick, self.seq)
    }
    fn valid(&self, run: u64) -> bool {
        self.is_valid(run).is_ok()
    }
}

/// The newest key taken from each stream.
#[derive(Debug, Default)]
struct Newest {
    state: Option<(u64, u64)>,
    command: Option<(u64, u64)>,
    tick: Option<(u64, u64)>,
    cycle: Option<(u64, u64)>,
}

/// Counts a valid message that is not newer than what the stream already gave (a stale or
/// repeated sequence number) as rejected by the monitor.
fn reject_stale(rec: &mut Recorder) {
    let c = &mut rec.counters;
    c.rejected_by_monitor += 1;
    c.rejected_messages = c
        .rejected_by_monitor
        .saturating_add(c.rejected_by_plant)
        .saturating_add(c.rejected_by_guidance);
}

struct Subscribers {
    state: Subscriber<StateSample>,
    command: Subscriber<GuidanceCommand>,
    tick: Subscriber<TickReport>,
    cycle: Subscriber<CycleReport>,
}

impl Subscribers {
    /// The monitor's four subscriptions.
    fn open(node: &Node<ipc::Service>) -> Result<Subscribers, PortError> {
        Ok(Subscribers {
            state: subscriber_for::<StateSample>(node)?,
            command: subscriber_for::<GuidanceCommand>(node)?,
            tick: subscriber_for::<TickReport>(node)?,
            cycle: subscriber_for::<CycleReport>(node)?,
        })
    }
}

/// Sleeps `poll` in iceoryx2's node wait; whether SIGINT/SIGTERM was asked. A signal that
/// only interrupted the sleep is reported by the next wait (iceoryx2 keeps the last signal
/// until it is asked for it).
fn termination_requested(node: &Node<ipc::Service>, poll: Duration) -> bool {
    matches!(node.wait(poll), Err(NodeWaitFailure::TerminationRequest))
}

/// The readiness file, present while the subscriptions are open: written once they are,
/// removed when the loop ends (on drop, whatever ends it).
struct ReadyFile(Option<std::path::PathBuf>);

impl ReadyFile {
    /// Writes the file (best effort: without it the launcher starts the flight after a
    /// timeout).
    fn announce(path: Option<&std::path::Path>) -> ReadyFile {
        if let Some(f) = path {
            let _ = std::fs::write(f, b"");
        }
        ReadyFile(path.map(std::path::Path::to_path_buf))
    }
}

impl Drop for ReadyFile {
    fn drop(&mut self) {
        if let Some(f) = &self.0 {
            let _ = std::fs::remove_file(f);
        }
    }
}

/// The live status line on stderr (`\r` redraws), at most once per status period.
struct StatusLine {
    next: Instant,
    shown: bool,
}

impl StatusLine {
    /// Redraws the line when its period is over (never when `quiet`).
    fn update(&mut self, cfg: &LiveConfig, rec: &Recorder, now: Instant) {
        if cfg.quiet || now < self.next {
            return;
        }
        self.next = now + cfg.status_period;
        let mut stderr = std::io::stderr();
        let _ = write!(stderr, "\r{}  ", status_line(rec));
        let _ = stderr.flush();
        self.shown = true;
    }

    /// Ends a shown line with the final status.
    fn finish(&self, rec: &Recorder) {
        if self.shown {
            let _ = writeln!(std::io::stderr(), "\r{}  ", status_line(rec));
        }
    }
}

/// Drains one subscriber into `record`; a valid message that is not newer than the
/// stream's newest is rejected here. Returns (messages, receive errors).
fn drain_one<T: std::fmt::Debug + ZeroCopySend + Copy + Ordered + 'static>(
    sub: &Subscriber<T>,
    rec: &mut Recorder,
    newest: &mut Option<(u64, u64)>,
    record: fn(&mut Recorder, &T) -> bool,
) -> (u64, u64) {
    let mut n = 0;
    loop {
        match sub.receive() {
            Ok(Some(sample)) => {
                let value = *sample.payload();
                drop(sample);
                n += 1;
                if value.valid(rec.run_hash()) && newest.is_some_and(|k| value.key() <= k) {
                    reject_stale(rec);
                    continue;
                }
                if record(rec, &value) {
                    *newest = Some(value.key());
                }
            }
            Ok(None) => return (n, 0),
            Err(_) => return (n, 1),
        }
    }
}

impl Subscribers {
    fn drain(&self, rec: &mut Recorder, newest: &mut Newest) -> (u64, u64) {
        let parts = [
            drain_one(&self.state, rec, &mut newest.state, Recorder::on_state),
            drain_one(
                &self.command,
                rec,
                &mut newest.command,
                Recorder::on_command,
            ),
            drain_one(&self.tick, rec, &mut newest.tick, Recorder::on_tick),
            drain_one(&self.cycle, rec, &mut newest.cycle, Recorder::on_cycle),
        ];
        parts
            .iter()
            .fold((0, 0), |(n, e), (pn, pe)| (n + pn, e + pe))
    }
}

/// The monitor's node and subscriptions, kept across the flights of a worker.
pub struct Station {
    node: Node<ipc::Service>,
    subs: Subscribers,
    /// A SIGINT/SIGTERM came before the subscriptions were open.
    early_signal: bool,
}

impl Station {
    /// Creates the monitor's node of `run` and its four subscriptions.
    pub fn open(run: &RunId) -> Result<Station, ServiceError> {
        let node = make_node(run, NODE_NAME)?;
        // The first wait installs iceoryx2's signal handler: from here on SIGINT/SIGTERM are
        // recorded and reported by `node.wait()` instead of killing the process.
        let early_signal = termination_requested(&node, Duration::ZERO);
        let subs = Subscribers::open(&node)?;
        Ok(Station {
            node,
            subs,
            early_signal,
        })
    }

    /// A worker's next flight: drops what the previous flight left queued, uncounted (a
    /// lone run's counts start at 0).
    pub fn forget_previous(&self) {
        let mut rec = Recorder::new(0);
        let _ = self.subs.drain(&mut rec, &mut Newest::default());
    }

    /// Whether SIGINT/SIGTERM was asked (waits up to `poll` for it).
    pub fn termination_requested(&self, poll: Duration) -> bool {
        termination_requested(&self.node, poll)
    }
}

/// Why a worker's flight ended at the launcher's `finish`: complete, or the plant stopped
/// before its last sample (its node stays alive in a worker, so only this tells).
fn ended_by_launcher(rec: &Recorder) -> Stop {
    if rec.flight_complete() {
        Stop::Complete
    } else {
        Stop::PlantGone("the plant ended the flight before its last sample".to_owned())
    }
}

/// One look at the run's node list ([`PeerWatch::check`]) during the flight: the reason the
/// plant is gone before the flight's end, if it is, and the receive errors of the drains.
/// A guidance node that went is judged after a drain: when the flight is complete then and
/// its last due tick's command came on time, the guidance left after the plant's end, by
/// design (the newest tick seen was only the monitor lagging), and no outage is recorded; a
/// guidance that died during the flight left the due ticks after its death missed.
fn look_at_peers(
    watch: &mut PeerWatch,
    config: &Config,
    subs: &Subscribers,
    rec: &mut Recorder,
    newest: &mut Newest,
) -> (Option<String>, u64) {
    let tick = rec.last_state.map(|s| s.tick);
    let before = watch.clone();
    let plant_gone = watch.check(config, tick);
    let mut errors = 0;
    if watch.peers.guidance_outages > before.peers.guidance_outages {
        errors += subs.drain(rec, newest).1;
        if rec.answered_to_the_end() {
            watch.forget_guidance_outage(&before);
        } else {
            eprintln!(
                "\nmonitor: the guidance process is gone ({}) at tick {}",
                watch
                    .peers
                    .guidance_dead_how
                    .as_deref()
                    .unwrap_or("node gone"),
                tick.unwrap_or(0)
            );
        }
    }
    let Some(why) = plant_gone else {
        return (None, errors);
    };
    // What the plant sent before it went is already queued: take it.
    errors += subs.drain(rec, newest).1;
    ((!rec.flight_complete()).then_some(why), errors)
}

/// Creates the monitor's node and subscribers and records until the flight ends, the peers
/// go silent or die, or a termination signal arrives. Fails only while setting up.
pub fn run(cfg: &LiveConfig) -> Result<Outcome, ServiceError> {
    let station = Station::open(&cfg.run)?;
    Ok(record(&station, cfg, None))
}

/// Records one flight on `station`'s subscriptions. Alone (`end` is `None`) the flight ends
/// once its last state and tick report came and the guidance has left (its node gone: it
/// sends nothing more), with a last drain of the queues; at the latest
/// [`LiveConfig::drain_after_end`] after that last state. In a worker, it ends when
/// `end` says so (the launcher's `finish`, sent once the plant and the guidance are done:
/// nothing of the flight is still to come then, so no drain time is waited).
pub fn record(
    station: &Station,
    cfg: &LiveConfig,
    end: Option<&mut dyn FnMut() -> bool>,
) -> Outcome {
    let (node, subs, early_signal) = (&station.node, &station.subs, station.early_signal);
    let mut end = end;
    let _ready = ReadyFile::announce(cfg.ready_file.as_deref());
    let config = run_config(&cfg.run);
    let mut rec = Recorder::new(cfg.tag);
    let started = SystemTime::now();
    let start = Instant::now();
    let mut last_message = start;
    let mut next_liveness = start + cfg.liveness_period;
    let mut status = StatusLine {
        next: start + cfg.status_period,
        shown: false,
    };
    let mut end_at: Option<Instant> = None;
    let mut watch = PeerWatch::default();
    let mut heartbeat = cfg.heartbeat.map(|d| Heartbeat::new(d, start));
    let mut newest = Newest::default();
    let mut receive_errors = 0;

    let stop = loop {
        if early_signal {
            break Stop::Signal;
        }
        let (n, errors) = subs.drain(&mut rec, &mut newest);
        receive_errors += errors;
        let now = Instant::now();
        if n > 0 {
            last_message = now;
        }
        if let Some(end) = end.as_mut()
            && end()
        {
            receive_errors += subs.drain(&mut rec, &mut newest).1;
            break ended_by_launcher(&rec);
        }
        if end_at.is_none() && end.is_none() && rec.flight_complete() {
            end_at = Some(now + cfg.drain_after_end);
        }
        match end_at {
            Some(t) if now >= t => break Stop::Complete,
            Some(_) => {
                // The plant has sent its last messages; once the guidance has left too,
                // everything of the flight is in the queues: a last drain takes it.
                if watch.check_after_end(&config, rec.last_state.map(|s| s.tick)) {
                    receive_errors += subs.drain(&mut rec, &mut newest).1;
                    break Stop::Complete;
                }
            }
            None => {
                if now.duration_since(last_message) >= cfg.timeout {
                    break Stop::Timeout {
                        secs: cfg.timeout.as_secs_f64(),
                        note: watch.note(),
                    };
                }
                if let Some(h) = heartbeat.as_mut() {
                    h.update(&rec, &mut watch.peers, now);
                }
                if now >= next_liveness {
                    next_liveness = now + cfg.liveness_period;
                    let (gone, errors) =
                        look_at_peers(&mut watch, &config, subs, &mut rec, &mut newest);
                    receive_errors += errors;
                    if let Some(why) = gone {
                        break Stop::PlantGone(why);
                    }
                }
            }
        }
        status.update(cfg, &rec, now);
        if termination_requested(node, cfg.poll) {
            let (_, errors) = subs.drain(&mut rec, &mut newest);
            receive_errors += errors;
            // A signal after the end of the flight (e.g. a launcher cleaning up during the
            // final drain) does not make the recording incomplete.
            break if rec.flight_complete() {
                Stop::Complete
            } else {
                Stop::Signal
            };
        }
    };
    status.finish(&rec);
    Outcome {
        recorder: rec,
        stop,
        started,
        duration: start.elapsed(),
        receive_errors,
        peers: watch.peers,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recorder::tests::{RUN, state};

    #[test]
    fn stop_reasons_and_exit_codes() {
        assert_eq!(Stop::Complete.reason(), None);
        assert_eq!(Stop::Complete.exit_code(), 0);
        let t = Stop::Timeout {
            secs: 10.0,
            note: None,
        };
        assert_eq!(t.reason().unwrap(), "no message from plant for 10 s");
        assert_eq!(t.exit_code(), 3);
        let t = Stop::Timeout {
            secs: 0.5,
            note: Some("the guidance node is gone".into()),
        };
        assert!(
            t.reason()
                .unwrap()
                .starts_with("no message from plant for 0.5 s (")
        );
        assert!(
            Stop::PlantGone("plant node gone".into())
                .reason()
                .unwrap()
                .contains("plant")
        );
        assert_eq!(Stop::PlantGone(String::new()).exit_code(), 3);
        assert_eq!(Stop::Signal.exit_code(), 130);
    }

    #[test]
    fn status_line_shows_the_flight() {
        let mut r = Recorder::new(RUN);
        assert!(status_line(&r).contains("ticks 0"));
        r.on_state(&state(150, false));
        let line = status_line(&r);
        assert!(line.contains("t     1.50 s"), "{line}");
        assert!(line.contains("km") && line.contains("5650.0 m/s"), "{line}");
        assert!(!line.contains('\n'));
    }
}
