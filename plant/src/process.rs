//! The plant process loop: fixed tick, commands in, states and tick reports out (`docs/design.md §4`).

use anyhow::{Context, anyhow, bail};
use shared_types::cli::{Resolved, RunArgs, one_line};
use shared_types::clock::{diff_ns, now_ns};
use shared_types::messages::{GuidanceCommand, StateSample, TickReport};
use shared_types::records::{PlantRecord, write_atomic};
use shared_types::scenario::ClockMode;
use shared_types::service::{
    COMMAND_EVENT, CleanupError, IpcNode, Listener, Liveness, Notifier, Preloaned, Publisher,
    RunConfig, STATE_EVENT, StartError, Subscriber, liveness_of, make_node, make_node_with,
    open_listener, open_notifier, publish, publisher_for, refusal_in, run_config, subscriber_for,
};
use shared_types::stop;
use shared_types::wait::{
    DeadlineTimer, WakeMode, wait_event_or_deadline, wait_event_precise, wait_until,
};
use shared_types::worker::{Answer, Control};
use std::time::Duration;

use crate::output::{CsvWriter, TICKS_HEADER, TRAJECTORY_HEADER, ticks_row, trajectory_row};
use crate::rt;
use crate::schedule::Schedule;
use crate::tick::{PlantTick, TickTime};

/// Options of the plant loop beyond the common flags.
#[derive(Debug, Clone)]
pub struct PlantOptions {
    /// Busy-poll or event wake-up while waiting for commands.
    pub wake: WakeMode,
    /// SCHED_FIFO priority, if asked.
    pub fifo_priority: Option<i32>,
    /// mlockall.
    pub mlockall: bool,
    /// CPU to pin to.
    pub cpu: Option<usize>,
    /// Spin this long before each tick deadline (real time), ns.
    pub spin_ns: u64,
    /// How long to wait for the first command (the guidance computes its reference first), ns.
    pub start_timeout_ns: u64,
    /// How a real-time event-mode plant waits for each tick.
    pub tick_wait: TickWait,
    /// Lockstep: how long to keep waiting for a guidance found gone (dead or left) before
    /// flying on without it, ns. 0 (the default) flies on at once; `cosim run --restart
    /// guidance` sets it so that the restarted guidance answers the tick the plant waits on.
    pub rejoin_wait_ns: u64,
}

/// How a real-time event-mode plant waits for each tick (see [`PlantOptions::tick_wait`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TickWait {
    /// One ppoll on the command listener and a timerfd armed at the tick.
    Timerfd,
    /// ppoll with a timeout to 100 us before the tick, then an absolute clock_nanosleep.
    Sleep,
}

/// How often a lockstep plant that waits for a command looks at the node list (is the
/// guidance still alive?) and re-publishes the state the command answers (so a guidance that
/// subscribed after it was sent, e.g. a restarted one, gets it), ns.
pub const LOCKSTEP_CHECK_NS: u64 = 50_000_000;

/// Before the first command: how long a node whose name cannot be read may stand for a
/// guidance that has been up before it counts as gone, ns. Creating a node takes
/// milliseconds; a guidance killed while it created its node leaves such a node for good.
pub const UNNAMED_GRACE_NS: u64 = 400_000_000;

/// Why a flight is lost when its guidance dies before its first command.
const GUIDANCE_DIED_EARLY: &str =
    "plant: the guidance process died before its first command (no profile to fly); flight lost";

/// Name of the guidance's iceoryx2 node (see `guidance::process`).
pub const GUIDANCE_NODE: &str = "guidance";

/// How long one open of the plant's waits for a service or port another process is still
/// creating, before it fails (iceoryx2's default: 500 ms). A guidance killed while it
/// creates a service leaves it so for good: each wait is time the plant spends before it
/// can say the flight is lost. A live creator finishes in milliseconds; the opens are
/// tried again while one may be at work ([`OPEN_PATIENCE_NS`]).
pub const OPEN_WAIT: Duration = Duration::from_millis(150);

/// How long the plant keeps opening its ports again while a guidance may still be creating
/// the services (alive, or its node not readable yet), ns.
pub const OPEN_PATIENCE_NS: u64 = 2_000_000_000;

/// What a lockstep plant knows about its guidance.
#[derive(Debug, Default)]
struct GuidanceWatch {
    /// No live guidance node at the last look.
    gone: bool,
    /// When the guidance was last found gone (CLOCK_MONOTONIC ns); `None` while alive.
    gone_since_ns: Option<u64>,
    gone_ticks: u64,
    gone_at: Option<u64>,
    rejoined: u64,
    /// A guidance node was listed (alive or dead) at some look: a guidance that is not
    /// listed any more has ended (iceoryx2 removes the node of a process that exits).
    listed: bool,
    /// Since when the looks have found no guidance node but a node whose name cannot be read
    /// (CLOCK_MONOTONIC ns): a node being created, or one whose process was killed while it
    /// created it (which stays so).
    unnamed_since_ns: Option<u64>,
}

impl GuidanceWatch {
    /// Looks at the node list; returns whether a guidance may still answer (alive, or a node
    /// whose name cannot be read yet, or the list cannot be read).
    fn look(&mut self, config: &RunConfig) -> bool {
        let liveness = liveness_of(config, [GUIDANCE_NODE]);
        self.listed |= matches!(liveness, Some([Liveness::Alive | Liveness::Dead]));
        match liveness {
            Some([Liveness::Unknown]) => {
                self.unnamed_since_ns.get_or_insert_with(now_ns);
            }
            _ => self.unnamed_since_ns = None,
        }
        let may_answer = match liveness {
            Some([Liveness::Dead | Liveness::Absent]) => false,
            Some([Liveness::Alive | Liveness::Unknown]) | None => true,
        };
        if may_answer && self.gone {
            self.rejoined += 1;
            eprintln!("plant: a guidance node is back; waiting for its commands again");
        }
        if !may_answer && !self.gone {
            self.gone_since_ns = Some(now_ns());
        }
        if may_answer {
            self.gone_since_ns = None;
        }
        self.gone = !may_answer;
        may_answer
    }

    /// [`GuidanceWatch::look`], or a guidance found gone less than `grace_ns` ago (one that
    /// the launcher is restarting may still answer).
    fn may_answer(&mut self, config: &RunConfig, grace_ns: u64) -> bool {
        self.look(config)
            || self
                .gone_since_ns
                .is_some_and(|t| now_ns().saturating_sub(t) < grace_ns)
    }
}

/// Applies the real-time options asked for; returns the ones the OS refused (each reported).
fn apply_rt_options(r: &Resolved, opt: &PlantOptions) -> Vec<String> {
    let mut refused = Vec::new();
    let mut apply = |res: Result<(), rt::RtRefused>| {
        if let Err(e) = res {
            eprintln!("plant: {e}");
            refused.push(e.to_string());
        }
    };
    if r.clock == ClockMode::Realtime {
        apply(rt::tighten_timer_slack());
    }
    if let Some(cpu) = opt.cpu {
        apply(rt::pin_cpu(cpu));
    }
    if opt.mlockall {
        apply(rt::lock_memory());
    }
    if let Some(p) = opt.fifo_priority {
        apply(rt::set_fifo(p));
    }
    refused
}

/// The plant's iceoryx2 ports.
struct Ports {
    /// The state's sample is loaned at the end of each tick's work, not between its stamp
    /// and its send (see `Preloaned`).
    state: Preloaned<StateSample>,
    tick: Publisher<TickReport>,
    state_event: Notifier,
    command_listener: Listener,
}

/// The command subscriber and what the plant learnt from it.
struct Inbox {
    commands: Subscriber<GuidanceCommand>,
    /// Commands rejected (invalid, another run's, older than what is held).
    rejected: u64,
    /// When each held command was received (for slack and latency), by sequence number.
    received: Vec<(u64, u64)>,
}

impl Inbox {
    /// A worker's next flight: drops what the previous flight left queued (without counting
    /// it: a lone run's counts start at 0) and forgets its counts.
    fn forget_previous(&mut self) -> anyhow::Result<()> {
        while self
            .commands
            .receive()
            .context("plant: receiving commands")?
            .is_some()
        {}
        self.rejected = 0;
        self.received.clear();
        Ok(())
    }

    /// Drains the command queue into `sched`; returns how many were accepted. Every wait of
    /// the loop calls it, so a SIGINT/SIGTERM is seen here within one wait slice.
    fn drain(&mut self, sched: &mut Schedule, run_hash: u64) -> anyhow::Result<usize> {
        stop::check()?;
        let mut n = 0;
        while let Some(smp) = self
            .commands
            .receive()
            .context("plant: receiving commands")?
        {
            let mut cmd = *smp.payload();
            let t = now_ns();
            // The publish stamp is the peer's: it decides when the command applies (real
            // time, `Schedule::start_tick_by`), and a command cannot have been published
            // after it was received. A stamp from the future (a peer's bug) would otherwise
            // make every command a miss.
            cmd.stamp_published_ns = cmd.stamp_published_ns.min(t);
            if cmd.is_valid(run_hash).is_err() || !sched.offer(cmd) {
                self.rejected += 1;
                continue;
            }
            self.received.retain(|(sq, _)| *sq + 8 > cmd.seq);
            self.received.push((cmd.seq, t));
            n += 1;
        }
        Ok(n)
    }

    /// When the command `seq` was received, 0 if not known.
    fn received_at(&self, seq: u64) -> u64 {
        self.received
            .iter()
            .find(|(sq, _)| *sq == seq)
            .map(|&(_, t)| t)
            .unwrap_or(0)
    }
}

/// One flight of the plant process: the tick, its ports and files, and what it counted.
struct PlantLoop<'a> {
    r: &'a Resolved,
    opt: &'a PlantOptions,
    ports: Ports,
    inbox: Inbox,
    run_hash: u64,
    config: RunConfig,
    traj: CsvWriter,
    ticks_csv: CsvWriter,
    plant: PlantTick,
    period: u64,
    dt_ns: u64,
    seq: u64,
    watch: GuidanceWatch,
    /// The newest state of a guidance tick, as published (re-sent while a lockstep plant
    /// waits for its answer).
    guidance_state: StateSample,
    tick_timer: Option<DeadlineTimer>,
}

/// Opens the plant's ports on `node`.
fn open_ports(node: &IpcNode) -> anyhow::Result<(Ports, Inbox)> {
    let ports = Ports {
        state: Preloaned::new(publisher_for::<StateSample>(node)?),
        tick: publisher_for::<TickReport>(node)?,
        state_event: open_notifier(node, STATE_EVENT)?,
        command_listener: open_listener(node, COMMAND_EVENT)?,
    };
    let inbox = Inbox {
        commands: subscriber_for::<GuidanceCommand>(node)?,
        rejected: 0,
        received: Vec::with_capacity(8),
    };
    Ok((ports, inbox))
}

/// The plant's node for one run and its ports. The node's opens wait [`OPEN_WAIT`] for what
/// another process is creating, and do not clean up the dead nodes they find: `make_node`
/// has just cleaned up the run's dead nodes, and a node that died since is a guidance killed
/// while it created its ports, whose cleanup fails only after iceoryx2's creation timeout
/// on each service it left half made (0.5 s each, measured: a killed guidance's flight was
/// lost 0.5-1.05 s after its death). The ports are opened again while a guidance may still
/// be creating their services (up to [`OPEN_PATIENCE_NS`]); a guidance found dead, or gone
/// once it had been up (`reference.json` in the run folder), ends the tries at once.
fn open_station(r: &Resolved) -> anyhow::Result<((Ports, Inbox), IpcNode)> {
    let config = run_config(&r.run);
    // The guidance died before it had made every node and service the plant needs (a dead
    // node whose leftovers cannot be removed yet, a service missing or half made): the
    // same lost flight as a death in the handshake, said the same way, with what the plant
    // found.
    let guidance_died = || match liveness_of(&config, [GUIDANCE_NODE]) {
        Some([Liveness::Dead]) => true,
        Some([Liveness::Absent]) => r.out.join("reference.json").exists(),
        Some([Liveness::Alive | Liveness::Unknown]) | None => false,
    };
    let made = make_node_with(&r.run, "plant", |c| {
        c.global.creation_timeout = OPEN_WAIT;
        c.global.service.cleanup_dead_nodes_on_open = false;
    });
    let node = match made {
        Ok(node) => node,
        // A dead node's leftovers that cannot be removed yet: a guidance killed while it
        // created its node (its name may not be readable any more).
        Err(e @ StartError::Cleanup(CleanupError::DeadNodeCleanup { .. }))
            if !matches!(
                liveness_of(&config, [GUIDANCE_NODE]),
                Some([Liveness::Alive])
            ) && r.out.join("reference.json").exists() =>
        {
            return Err(anyhow::Error::new(e)
                .context("plant: creating the iceoryx2 node")
                .context(GUIDANCE_DIED_EARLY));
        }
        Err(e) => return Err(anyhow::Error::new(e).context("plant: creating the iceoryx2 node")),
    };
    let start = now_ns();
    loop {
        let e = match open_ports(&node) {
            Ok(ports) => return Ok((ports, node)),
            Err(e) => e,
        };
        if guidance_died() {
            return Err(e.context(GUIDANCE_DIED_EARLY));
        }
        if now_ns().saturating_sub(start) >= OPEN_PATIENCE_NS {
            return Err(e);
        }
        stop::check()?;
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Flies one run. Errors name the peer or resource at fault.
pub fn run_plant(r: &Resolved, opt: &PlantOptions) -> anyhow::Result<PlantRecord> {
    let refused = apply_rt_options(r, opt);
    let opened = open_station(r);
    let ((ports, inbox), _node) = match opened {
        Ok(o) => o,
        Err(e) => {
            // What a peer left half made (a guidance killed while it created its node or a
            // service): the flight is lost before its first tick, and its files say so. A
            // refusal (a second plant of the run) is bad input: it writes nothing (the run
            // folder is the live plant's).
            if refusal_in(&e).is_none() {
                write_unflown(r, &e, refused);
            }
            return Err(e);
        }
    };
    fly_one(r, opt, ports, inbox, refused).0
}

/// The files of a flight lost before its first tick: `trajectory.csv` and `ticks.csv` with
/// their headers only, and `plant.json` (incomplete, the initial state, `stop_reason` from
/// `e`). Each file that cannot be written is said on stderr: `e` is the error to report.
fn write_unflown(r: &Resolved, e: &anyhow::Error, refused: Vec<String>) {
    for (name, header) in [
        ("trajectory.csv", TRAJECTORY_HEADER),
        ("ticks.csv", TICKS_HEADER),
    ] {
        if let Err(w) = CsvWriter::create(&r.out.join(name), header).and_then(|mut c| c.flush()) {
            eprintln!("plant: writing {name}: {w}");
        }
    }
    let plant = PlantTick::new(&r.scenario, r.tag);
    let record = PlantRecord {
        schema: PlantRecord::SCHEMA,
        ticks: 0,
        deadline_misses: 0,
        rejected_messages: 0,
        saturated_ticks: 0,
        cutoff_s: plant.sample.t_s,
        final_state: shared_types::state::StateDeg::from_state(&plant.model.x),
        complete: false,
        stop_reason: Some(format!("{e:#}")),
        refused_options: refused,
        guidance_gone_ticks: 0,
        guidance_gone_at_tick: None,
        guidance_rejoined: 0,
    };
    let written = serde_json::to_string_pretty(&record)
        .context("plant: serialising plant.json")
        .and_then(|text| {
            write_atomic(&r.out.join("plant.json"), &text).context("plant: writing plant.json")
        });
    if let Err(w) = written {
        eprintln!("{w:#}");
    }
}

/// Flies one flight on open ports and writes its files; gives the ports back for the next
/// flight of a worker (`None` when the run folder could not be set up).
fn fly_one(
    r: &Resolved,
    opt: &PlantOptions,
    ports: Ports,
    inbox: Inbox,
    refused: Vec<String>,
) -> (anyhow::Result<PlantRecord>, Option<(Ports, Inbox)>) {
    let mut l = match PlantLoop::new(r, opt, ports, inbox) {
        Ok(l) => l,
        Err(e) => return (Err(e), None),
    };
    let flown = l.fly();
    // Whatever ended the flight, every row written so far reaches the disk and plant.json
    // says how far the flight got.
    let flushed = l.traj.flush().and(l.ticks_csv.flush());
    let summary = l.summary(&flown, refused);
    let written = serde_json::to_string_pretty(&summary)
        .context("plant: serialising plant.json")
        .and_then(|text| {
            write_atomic(&r.out.join("plant.json"), &text).context("plant: writing plant.json")
        });
    let result = flown
        .and(flushed.context("plant: writing trajectory.csv and ticks.csv"))
        .and(written)
        .map(|()| summary);
    (result, Some((l.ports, l.inbox)))
}

/// The exit status of a plant whose flight ended with `e`: 130 stopped by a signal, 2 bad
/// input (a second plant of the run, an unusable run id or iceoryx2 root), 3 otherwise.
pub fn failure_status(e: &anyhow::Error) -> u8 {
    if e.downcast_ref::<stop::Stopped>().is_some() {
        stop::STOPPED_EXIT
    } else if refusal_in(e).is_some() {
        2
    } else {
        3
    }
}

/// `plant --worker`: one node and its ports for every flight the launcher orders on stdin
/// (see [`shared_types::worker`]); ends at the end of stdin, on a signal, or when a flight
/// leaves the ports unusable. Only the flags' run id, timeout and options are used; each
/// order names the flight's scenario, run folder and clock.
pub fn serve_plant(base: &RunArgs, opt: &PlantOptions) -> anyhow::Result<()> {
    let r0 = base.resolve()?;
    let refused = apply_rt_options(&r0, opt);
    let node = make_node(&r0.run, "plant").context("plant: creating the iceoryx2 node")?;
    let mut station = Some(open_ports(&node)?);
    // Up: the launcher starts the next process only now (ports are opened in order).
    Answer::Ready(0).send()?;
    let control = Control::start();
    loop {
        let Some(order) = control.next_flight("plant", stop::check)? else {
            return Ok(());
        };
        let r = match base.for_flight(&order) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("plant: flight {}: {}", order.n, one_line(&e.to_string()));
                Answer::Done(order.n, 2).send()?;
                continue;
            }
        };
        let (ports, mut inbox) = station
            .take()
            .context("plant: the ports of the previous flight are gone")?;
        inbox.forget_previous()?;
        Answer::Ready(order.n).send()?;
        let (result, back) = fly_one(&r, opt, ports, inbox, refused.clone());
        let code = match &result {
            Ok(_) => 0,
            Err(e) => {
                eprintln!("plant: flight {}: {e:#}", order.n);
                failure_status(e)
            }
        };
        Answer::Done(order.n, code).send()?;
        stop::check()?;
        station = Some(back.context("plant: a flight left no usable ports")?);
    }
}

impl<'a> PlantLoop<'a> {
    fn new(
        r: &'a Resolved,
        opt: &'a PlantOptions,
        ports: Ports,
        inbox: Inbox,
    ) -> anyhow::Result<Self> {
        let s = &r.scenario;
        let traj = CsvWriter::create(&r.out.join("trajectory.csv"), TRAJECTORY_HEADER)
            .context("plant: creating trajectory.csv")?;
        let ticks_csv = CsvWriter::create(&r.out.join("ticks.csv"), TICKS_HEADER)
            .context("plant: creating ticks.csv")?;
        let tick_timer = match (r.clock, opt.wake, opt.tick_wait) {
            (ClockMode::Realtime, WakeMode::Event, TickWait::Timerfd) => {
                Some(DeadlineTimer::new().context("plant: creating the tick timer (timerfd)")?)
            }
            _ => None,
        };
        let plant = PlantTick::new(s, r.tag);
        Ok(PlantLoop {
            r,
            opt,
            ports,
            inbox,
            run_hash: r.tag,
            config: run_config(&r.run),
            traj,
            ticks_csv,
            guidance_state: plant.sample,
            plant,
            period: u64::from(s.guidance.period_ticks.max(1)),
            dt_ns: 1_000_000_000u64 / u64::from(s.plant.rate_hz),
            seq: 0,
            watch: GuidanceWatch::default(),
            tick_timer,
        })
    }

    /// What plant.json records of the flight `flown`.
    fn summary(&self, flown: &anyhow::Result<()>, refused: Vec<String>) -> PlantRecord {
        PlantRecord {
            schema: PlantRecord::SCHEMA,
            ticks: self.plant.model.tick,
            deadline_misses: self.plant.sched.misses(),
            rejected_messages: self.inbox.rejected,
            saturated_ticks: self.plant.saturated_ticks(),
            cutoff_s: self.plant.sample.t_s,
            final_state: shared_types::state::StateDeg::from_state(&self.plant.model.x),
            complete: flown.is_ok(),
            stop_reason: flown.as_ref().err().map(|e| format!("{e:#}")),
            refused_options: refused,
            guidance_gone_ticks: self.watch.gone_ticks,
            guidance_gone_at_tick: self.watch.gone_at,
            guidance_rejoined: self.watch.rejoined,
        }
    }

    /// Publishes `sample` (the plant's own, or a copy re-sent) with the next sequence number.
    fn publish(&mut self, mut sample: StateSample, tick_start: u64) -> anyhow::Result<StateSample> {
        self.seq += 1;
        sample.seq = self.seq;
        sample.stamp_tick_start_ns = tick_start;
        sample.stamp_published_ns = now_ns();
        self.ports
            .state
            .publish(sample)
            .context("plant: publishing a state")?;
        // Lockstep: the guidance answers only guidance-tick states and the last one, so only
        // those wake it; the others wait in its queue and are drained with the next one
        // (same commands: in lockstep the next guidance-tick state is held back until the
        // previous answer is in). One wake-up per cycle instead of one per tick: a lockstep
        // flight's guidance slept and woke ~5300 times for ~530 answers. Real time notifies
        // every state, as the guidance's deadline accounting expects.
        let wakes_guidance = self.r.clock == ClockMode::Realtime
            || sample.is_last()
            || self.plant.sched.is_guidance_tick(sample.tick);
        if wakes_guidance {
            self.ports
                .state_event
                .notify()
                .context("plant: notifying the state event")?;
        }
        Ok(sample)
    }

    /// Publishes the plant's current state sample (its sequence number and stamps kept).
    fn publish_own(&mut self, tick_start: u64) -> anyhow::Result<()> {
        self.plant.sample = self.publish(self.plant.sample, tick_start)?;
        Ok(())
    }

    /// Drains the command queue into the schedule (see [`Inbox::drain`]).
    fn drain(&mut self) -> anyhow::Result<usize> {
        self.inbox.drain(&mut self.plant.sched, self.run_hash)
    }

    /// Waits up to `timeout_ns` for a command answering tick `j` or later.
    fn wait_held(&mut self, j: u64, timeout_ns: u64) -> anyhow::Result<bool> {
        let listener = &self.ports.command_listener;
        let (inbox, sched, run_hash) = (&mut self.inbox, &mut self.plant.sched, self.run_hash);
        let got = wait_until(self.opt.wake, Some(listener), timeout_ns, || {
            inbox.drain(sched, run_hash)?;
            anyhow::Ok(sched.holds(j).then_some(()))
        })?;
        Ok(got.is_some())
    }

    /// Lockstep: waits until a command answering guidance tick `j` is held, unless no
    /// guidance is left to send it (then the previous profile flies on: a miss, as in real
    /// time, until a guidance node is back). Flying open loop costs one node-list look per
    /// wait. `due`: the wait is for the command due at tick `k` (counted when flown open
    /// loop).
    fn await_answer(&mut self, j: u64, k: u64, due: bool) -> anyhow::Result<()> {
        let start = now_ns();
        let grace = self.opt.rejoin_wait_ns;
        let mut may_answer = !self.watch.gone || self.watch.may_answer(&self.config, grace);
        while may_answer {
            if self.wait_held(j, LOCKSTEP_CHECK_NS)? {
                break;
            }
            if now_ns().saturating_sub(start) >= self.r.timeout_ns {
                bail!(
                    "plant: no command from guidance for tick {j} within {:.1} s (lockstep waits for every command; is the guidance process alive?)",
                    self.r.timeout_ns as f64 * 1e-9
                );
            }
            may_answer = self.watch.may_answer(&self.config, grace);
            if may_answer {
                // A guidance that subscribed after the state was sent (a restarted one)
                // has not seen it: send the newest guidance-tick state (tick j, or a
                // later one whose answer also serves) again, with a new sequence number.
                let again = self.guidance_state;
                self.publish(again, again.stamp_tick_start_ns)?;
            }
        }
        if !may_answer {
            if self.watch.gone_at.is_none() {
                eprintln!(
                    "plant: the guidance process is gone (no live iceoryx2 node named {GUIDANCE_NODE:?}) at tick {k}; flying on with the last profile"
                );
                self.watch.gone_at = Some(k);
            }
            self.watch.gone_ticks += u64::from(due);
        }
        Ok(())
    }

    /// Tick 0: publishes the initial state, then waits for the answer to it. The first state
    /// is published again every 50 ms until its answer arrives, so a guidance that
    /// subscribes after the first send still gets it. A guidance that has been up and is
    /// found dead or gone before answering ends the wait at once (no profile to fly),
    /// whatever the plant saw first, unless the launcher may be restarting it
    /// (`rejoin_wait_ns`); so is one whose node has stood unreadable for
    /// [`UNNAMED_GRACE_NS`] (killed while it created its node). "Has been up": its node was
    /// listed at some look, or `reference.json` is in the run folder (the built-in guidance opens its node before it
    /// writes that file, and `cosim run` writes it for a brought guidance and starts the
    /// plant only once that guidance's node is alive). A guidance not started yet (a plant
    /// started by hand first, in an empty folder) is waited for up to the start timeout.
    fn handshake(&mut self) -> anyhow::Result<()> {
        let start = now_ns();
        let reference = self.r.out.join("reference.json");
        while now_ns().saturating_sub(start) < self.opt.start_timeout_ns {
            self.publish_own(now_ns())?;
            if self.wait_held(0, 50_000_000)? {
                self.watch = GuidanceWatch::default();
                self.guidance_state = self.plant.sample;
                self.plant.take_start_command();
                trajectory_row(&mut self.traj, &self.plant.sample, 0)?;
                return Ok(());
            }
            let may_answer = self.watch.may_answer(&self.config, self.opt.rejoin_wait_ns);
            let unnamed_for = self
                .watch
                .unnamed_since_ns
                .map_or(0, |t| now_ns().saturating_sub(t));
            if may_answer && unnamed_for < UNNAMED_GRACE_NS {
                continue;
            }
            if self.watch.listed || reference.exists() {
                bail!(GUIDANCE_DIED_EARLY);
            }
        }
        bail!(
            "plant: no command from guidance within {:.1} s of the first state (is the guidance process running with run id {}?)",
            self.opt.start_timeout_ns as f64 * 1e-9,
            self.r.run.as_str()
        )
    }

    /// Real time: takes commands as they arrive until the tick's instant `deadline_ns`
    /// (less the spin), so their receive stamps measure the transport, not the tick period;
    /// returns the wake-up instant and its lateness.
    fn wait_for_tick(&mut self, deadline_ns: u64) -> anyhow::Result<(u64, i64)> {
        let wake_at = deadline_ns.saturating_sub(self.opt.spin_ns);
        match (self.opt.wake, self.tick_timer.take()) {
            (WakeMode::Event, Some(timer)) => {
                // One ppoll on the command listener and a timerfd armed at the tick: one
                // wake-up per tick, the timer's own slack-free expiry. Expected to beat the
                // two-stage wait below; measured on this VM it does not (p50 49-53 us late
                // against 31 us, p99 alike: BENCHMARKS.md, "Tick"), so it is an option.
                let waited = self.wait_timerfd(&timer, wake_at);
                self.tick_timer = Some(timer);
                waited?;
            }
            (_, timer) => {
                self.tick_timer = timer;
                // Busy, or event with `TickWait::Sleep`: poll (or ppoll with a timeout) to
                // 100 us before the tick, then an absolute clock_nanosleep for the last
                // stretch.
                let guard_ns = 100_000 + self.opt.spin_ns;
                loop {
                    let now = now_ns();
                    if now + guard_ns >= deadline_ns {
                        break;
                    }
                    match self.opt.wake {
                        WakeMode::Event => {
                            let left = deadline_ns - guard_ns - now;
                            wait_event_precise(
                                &self.ports.command_listener,
                                Duration::from_nanos(left),
                            )?;
                        }
                        WakeMode::Busy => std::hint::spin_loop(),
                    }
                    self.drain()?;
                }
            }
        }
        let woke = rt::sleep_until(deadline_ns, self.opt.spin_ns);
        Ok((woke, diff_ns(woke, deadline_ns)))
    }

    /// The timerfd wait of [`PlantLoop::wait_for_tick`].
    fn wait_timerfd(&mut self, timer: &DeadlineTimer, wake_at: u64) -> anyhow::Result<()> {
        timer
            .arm_at(wake_at)
            .context("plant: arming the tick timer")?;
        loop {
            let now = now_ns();
            if now >= wake_at {
                return Ok(());
            }
            let guard = Duration::from_nanos(wake_at - now + 1_000_000);
            let expired = wait_event_or_deadline(&self.ports.command_listener, timer, guard)?;
            self.drain()?;
            if expired {
                return Ok(());
            }
        }
    }

    /// The handshake, then the ticks to the cut-off.
    fn fly(&mut self) -> anyhow::Result<()> {
        self.handshake()?;
        let t0_ns = now_ns();
        let mut state_pending = false;
        loop {
            stop::check()?;
            let k = self.plant.model.tick;
            let deadline_ns = t0_ns + k * self.dt_ns;
            let (tick_start, lateness) = match self.r.clock {
                ClockMode::Realtime => self.wait_for_tick(deadline_ns)?,
                ClockMode::Lockstep => (now_ns(), 0),
            };
            if state_pending {
                self.publish_own(tick_start)?;
                state_pending = false;
            }
            self.drain()?;
            if let (ClockMode::Lockstep, Some(j)) = (self.r.clock, self.plant.sched.due_at(k))
                && !self.plant.sched.holds(j)
            {
                self.await_answer(j, k, true)?;
            }
            let (last, rep) = self.step(deadline_ns, lateness)?;
            // Publish the state first: it is what the guidance waits on. In real time the
            // state of tick k+1 goes out when tick k+1 starts (when simulated time reaches
            // it), so the guidance's budget is exactly D ticks; in lockstep, and for the
            // cut-off state, now.
            if last || self.r.clock == ClockMode::Lockstep {
                self.publish_own(tick_start)?;
            } else {
                state_pending = true;
            }
            if self.plant.sched.is_guidance_tick(self.plant.sample.tick) {
                self.guidance_state = self.plant.sample;
            }
            publish(&self.ports.tick, rep).context("plant: publishing a tick report")?;
            if last {
                return Ok(());
            }
            self.ports
                .state
                .preload()
                .context("plant: loaning a state sample")?;
        }
    }

    /// Flies tick k (its instant `deadline_ns`) and writes its rows; in lockstep, holds the
    /// next guidance-tick state back until the previous answer is in hand. Returns whether
    /// it was the cut-off tick, and the tick's report (published after the state).
    fn step(&mut self, deadline_ns: u64, lateness: i64) -> anyhow::Result<(bool, TickReport)> {
        let time = match self.r.clock {
            ClockMode::Realtime => TickTime::Realtime {
                deadline_ns,
                lateness_ns: lateness,
            },
            ClockMode::Lockstep => TickTime::Lockstep,
        };
        let out = self
            .plant
            .step(time, now_ns)
            .map_err(|e| anyhow!("plant: {e}"))?;
        let last = out.result.last;
        trajectory_row(&mut self.traj, &self.plant.sample, out.cmd.answers_tick)?;
        let mut rep = out.report;
        if out.new_cmd {
            rep.cmd_received_ns = self.inbox.received_at(out.cmd.seq);
        }
        rep.rejected_messages = self.inbox.rejected;
        rep.overrun_ns = match self.r.clock {
            ClockMode::Realtime => diff_ns(now_ns(), deadline_ns + self.dt_ns).max(0),
            ClockMode::Lockstep => 0,
        };
        ticks_row(&mut self.ticks_csv, &rep)?;
        // Lockstep: the state of a guidance tick goes out only once the answer to the
        // previous guidance tick is held. With D < G that answer was due earlier and is in
        // hand; with D = G it is due at this very tick, and a guidance that saw the new state
        // before it began the previous one would answer the newer state and skip the due one
        // (a miss, and a result that depends on timing).
        let tick = self.plant.sample.tick;
        if self.r.clock == ClockMode::Lockstep
            && !last
            && self.plant.sched.is_guidance_tick(tick)
            && let Some(prev) = tick.checked_sub(self.period)
            && !self.plant.sched.holds(prev)
        {
            self.await_answer(prev, tick, false)?;
        }
        Ok((last, rep))
    }
}
