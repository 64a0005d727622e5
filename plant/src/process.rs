//! The plant process loop: fixed tick, commands in, states and tick reports out (design 4).

use anyhow::{Context, anyhow, bail};
use shared_types::cli::Resolved;
use shared_types::clock::{diff_ns, now_ns};
use shared_types::messages::{GuidanceCommand, StateSample, TickReport};
use shared_types::scenario::ClockMode;
use shared_types::service::{
    COMMAND_EVENT, Liveness, Preloaned, STATE_EVENT, liveness_of, make_node, open_listener,
    open_notifier, publish, publisher_for, run_config, subscriber_for,
};
use shared_types::stop;
use shared_types::wait::{
    DeadlineTimer, WakeMode, wait_event_or_deadline, wait_event_precise, wait_until,
};
use std::time::Duration;

use crate::output::{
    CsvWriter, TICKS_HEADER, TRAJECTORY_HEADER, ticks_row, trajectory_row, write_atomic,
};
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

/// What the plant reports at the end.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PlantSummary {
    /// Ticks flown.
    pub ticks: u64,
    /// Deadline misses counted by the plant (the authority on misses).
    pub deadline_misses: u64,
    /// Messages rejected.
    pub rejected_messages: u64,
    /// Ticks with a saturated actuator.
    pub saturated_ticks: u64,
    /// Engine cut-off time, s.
    pub cutoff_s: f64,
    /// Final state.
    pub final_state: shared_types::state::StateDeg,
    /// Whether the flight reached cut-off.
    pub complete: bool,
    /// Why the flight stopped before cut-off (a signal, a lost peer, an error); `None` when
    /// complete.
    pub stop_reason: Option<String>,
    /// Real-time options the OS refused.
    pub refused_options: Vec<String>,
    /// Lockstep only: due ticks flown on the previous profile without waiting because no
    /// live guidance node was left (the guidance process died); 0 in real time, where a dead
    /// guidance shows as deadline misses only.
    pub guidance_gone_ticks: u64,
    /// Lockstep only: the first tick at which the plant found the guidance gone.
    pub guidance_gone_at_tick: Option<u64>,
    /// Lockstep only: times a guidance node came back (a restarted guidance) after the plant
    /// had found it gone.
    pub guidance_rejoined: u64,
}

/// How often a lockstep plant that waits for a command looks at the node list (is the
/// guidance still alive?) and re-publishes the state the command answers (so a guidance that
/// subscribed after it was sent, e.g. a restarted one, gets it), ns.
pub const LOCKSTEP_CHECK_NS: u64 = 50_000_000;

/// Name of the guidance's iceoryx2 node (see `guidance::process`).
pub const GUIDANCE_NODE: &str = "guidance";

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
}

impl GuidanceWatch {
    /// Looks at the node list; returns whether a guidance may still answer (alive, or a node
    /// whose name cannot be read yet, or the list cannot be read).
    fn look(&mut self, config: &iceoryx2::prelude::Config) -> bool {
        let may_answer = match liveness_of(config, [GUIDANCE_NODE]) {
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
    fn may_answer(&mut self, config: &iceoryx2::prelude::Config, grace_ns: u64) -> bool {
        self.look(config)
            || self
                .gone_since_ns
                .is_some_and(|t| now_ns().saturating_sub(t) < grace_ns)
    }
}

/// Flies one run. Errors name the peer or resource at fault.
pub fn run_plant(r: &Resolved, opt: &PlantOptions) -> anyhow::Result<PlantSummary> {
    let mut refused = Vec::new();
    let mut apply = |res: Result<(), String>| {
        if let Err(e) = res {
            eprintln!("plant: {e}");
            refused.push(e);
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
    let s = &r.scenario;
    let run_hash = r.run.hash();
    let node = make_node(&r.run, "plant").context("plant: creating the iceoryx2 node")?;
    // The state's sample is loaned at the end of each tick's work, not between its stamp and
    // its send (see `Preloaned`).
    let pub_state = Preloaned::new(publisher_for::<StateSample>(&node)?);
    let pub_tick = publisher_for::<TickReport>(&node)?;
    let sub_cmd = subscriber_for::<GuidanceCommand>(&node)?;
    let state_event = open_notifier(&node, STATE_EVENT)?;
    let cmd_listener = open_listener(&node, COMMAND_EVENT)?;
    let mut traj = CsvWriter::create(&r.out.join("trajectory.csv"), TRAJECTORY_HEADER)
        .context("plant: creating trajectory.csv")?;
    let mut ticks_csv = CsvWriter::create(&r.out.join("ticks.csv"), TICKS_HEADER)
        .context("plant: creating ticks.csv")?;

    let mut plant = PlantTick::new(s, run_hash);
    let period = u64::from(s.guidance.period_ticks.max(1));
    let dt_ns = 1_000_000_000u64 / u64::from(s.plant.rate_hz);
    let mut rejected = 0u64;
    let mut seq = 0u64;
    // When each held command was received (for slack and latency), by sequence number.
    let mut received: Vec<(u64, u64)> = Vec::with_capacity(8);

    let config = run_config(&r.run);
    let mut watch = GuidanceWatch::default();
    let publish_state =
        |sample: &mut StateSample, seq: &mut u64, tick_start: u64| -> anyhow::Result<u64> {
            *seq += 1;
            sample.seq = *seq;
            sample.stamp_tick_start_ns = tick_start;
            let t = now_ns();
            sample.stamp_published_ns = t;
            pub_state
                .publish(*sample)
                .context("plant: publishing a state")?;
            state_event
                .notify()
                .context("plant: notifying the state event")?;
            Ok(t)
        };

    // Drains the command queue into the schedule; returns how many were accepted. Every wait
    // of the loop calls it, so a SIGINT/SIGTERM is seen here within one wait slice.
    let drain = |sched: &mut Schedule,
                 rejected: &mut u64,
                 received: &mut Vec<(u64, u64)>|
     -> anyhow::Result<usize> {
        stop::check()?;
        let mut n = 0;
        while let Some(smp) = sub_cmd.receive().context("plant: receiving commands")? {
            let mut cmd = *smp.payload();
            let t = now_ns();
            // The publish stamp is the peer's: it decides when the command applies (real
            // time, `Schedule::start_tick_by`), and a command cannot have been published
            // after it was received. A stamp from the future (a peer's bug) would otherwise
            // make every command a miss.
            cmd.stamp_published_ns = cmd.stamp_published_ns.min(t);
            if cmd.is_valid(run_hash).is_err() || !sched.offer(cmd) {
                *rejected += 1;
                continue;
            }
            received.retain(|(sq, _)| *sq + 8 > cmd.seq);
            received.push((cmd.seq, t));
            n += 1;
        }
        Ok(n)
    };

    // Lockstep: waits until a command answering guidance tick `j` is held, unless no guidance
    // is left to send it (then the previous profile flies on: a miss, as in real time, until
    // a guidance node is back). Flying open loop costs one node-list look per wait.
    let await_answer = |j: u64,
                        k: u64,
                        sched: &mut Schedule,
                        rejected: &mut u64,
                        received: &mut Vec<(u64, u64)>,
                        watch: &mut GuidanceWatch,
                        seq: &mut u64,
                        guidance_state: &StateSample,
                        due: bool|
     -> anyhow::Result<()> {
        let start = now_ns();
        let mut may_answer = !watch.gone || watch.may_answer(&config, opt.rejoin_wait_ns);
        while may_answer {
            let got = wait_until(opt.wake, Some(&cmd_listener), LOCKSTEP_CHECK_NS, || {
                drain(sched, rejected, received)?;
                anyhow::Ok(sched.holds(j).then_some(()))
            })?;
            if got.is_some() {
                break;
            }
            if now_ns().saturating_sub(start) >= r.timeout_ns {
                bail!(
                    "plant: no command from guidance for tick {j} within {:.1} s (lockstep waits for every command; is the guidance process alive?)",
                    r.timeout_ns as f64 * 1e-9
                );
            }
            may_answer = watch.may_answer(&config, opt.rejoin_wait_ns);
            if may_answer {
                // A guidance that subscribed after the state was sent (a restarted one)
                // has not seen it: send the newest guidance-tick state (tick j, or a
                // later one whose answer also serves) again, with a new sequence number.
                let mut again = *guidance_state;
                let tick_start = again.stamp_tick_start_ns;
                publish_state(&mut again, seq, tick_start)?;
            }
        }
        if !may_answer {
            if watch.gone_at.is_none() {
                eprintln!(
                    "plant: the guidance process is gone (no live iceoryx2 node named {GUIDANCE_NODE:?}) at tick {k}; flying on with the last profile"
                );
                watch.gone_at = Some(k);
            }
            watch.gone_ticks += u64::from(due);
        }
        Ok(())
    };

    let tick_timer = match (r.clock, opt.wake, opt.tick_wait) {
        (ClockMode::Realtime, WakeMode::Event, TickWait::Timerfd) => {
            Some(DeadlineTimer::new().context("plant: creating the tick timer (timerfd)")?)
        }
        _ => None,
    };
    let mut fly = || -> anyhow::Result<()> {
        // Tick 0: publish the initial state, then wait for the answer to it (start-up
        // handshake).
        // The start-up handshake: the first state is published again every 50 ms until its
        // answer arrives, so a guidance that subscribes after the first send still gets it.
        // A guidance seen alive that dies before answering ends the wait at once (no
        // profile to fly), unless the launcher may be restarting it (`rejoin_wait_ns`).
        let start = now_ns();
        let mut got = None;
        let mut seen_alive = false;
        while got.is_none() && now_ns().saturating_sub(start) < opt.start_timeout_ns {
            publish_state(&mut plant.sample, &mut seq, now_ns())?;
            got = wait_until(opt.wake, Some(&cmd_listener), 50_000_000, || {
                drain(&mut plant.sched, &mut rejected, &mut received)?;
                anyhow::Ok(plant.sched.holds(0).then_some(()))
            })?;
            if got.is_some() {
                break;
            }
            let alive = watch.look(&config);
            seen_alive |= alive && watch.gone_since_ns.is_none();
            if seen_alive && !watch.may_answer(&config, opt.rejoin_wait_ns) {
                bail!(
                    "plant: the guidance process died before its first command (no profile to fly); flight lost"
                );
            }
        }
        if got.is_none() {
            bail!(
                "plant: no command from guidance within {:.1} s of the first state (is the guidance process running with run id {}?)",
                opt.start_timeout_ns as f64 * 1e-9,
                r.run.as_str()
            );
        }
        watch = GuidanceWatch::default();
        // The newest state of a guidance tick, as published (re-sent while a lockstep plant
        // waits for its answer).
        let mut guidance_state = plant.sample;
        plant.take_start_command();
        trajectory_row(&mut traj, &plant.sample, 0)?;

        let t0_ns = now_ns();
        let mut state_pending = false;
        loop {
            stop::check()?;
            let k = plant.model.tick;
            let deadline_ns = t0_ns + k * dt_ns;
            let (tick_start, lateness) = match r.clock {
                ClockMode::Realtime => {
                    // Until the tick (less the spin), take commands as they arrive, so their
                    // receive stamps measure the transport, not the tick period.
                    let wake_at = deadline_ns.saturating_sub(opt.spin_ns);
                    match (opt.wake, &tick_timer) {
                        (WakeMode::Event, Some(timer)) => {
                            // One ppoll on the command listener and a timerfd armed at the
                            // tick: one wake-up per tick, the timer's own slack-free expiry.
                            // Expected to beat the two-stage wait below; measured on this VM
                            // it does not (p50 49-53 us late against 31 us, p99 alike), so it
                            // is an option.
                            timer
                                .arm_at(wake_at)
                                .context("plant: arming the tick timer")?;
                            loop {
                                let now = now_ns();
                                if now >= wake_at {
                                    break;
                                }
                                let guard = Duration::from_nanos(wake_at - now + 1_000_000);
                                let expired = wait_event_or_deadline(&cmd_listener, timer, guard)?;
                                drain(&mut plant.sched, &mut rejected, &mut received)?;
                                if expired {
                                    break;
                                }
                            }
                        }
                        _ => {
                            // Busy, or event with `TickWait::Sleep`: poll (or ppoll with a
                            // timeout) to 100 us before the tick, then an absolute
                            // clock_nanosleep for the last stretch.
                            let guard_ns = 100_000 + opt.spin_ns;
                            loop {
                                let now = now_ns();
                                if now + guard_ns >= deadline_ns {
                                    break;
                                }
                                match opt.wake {
                                    WakeMode::Event => {
                                        let left = deadline_ns - guard_ns - now;
                                        wait_event_precise(
                                            &cmd_listener,
                                            Duration::from_nanos(left),
                                        )?;
                                    }
                                    WakeMode::Busy => std::hint::spin_loop(),
                                }
                                drain(&mut plant.sched, &mut rejected, &mut received)?;
                            }
                        }
                    }
                    let woke = rt::sleep_until(deadline_ns, opt.spin_ns);
                    (woke, diff_ns(woke, deadline_ns))
                }
                ClockMode::Lockstep => (now_ns(), 0),
            };
            if state_pending {
                publish_state(&mut plant.sample, &mut seq, tick_start)?;
                state_pending = false;
            }
            drain(&mut plant.sched, &mut rejected, &mut received)?;
            if let (ClockMode::Lockstep, Some(j)) = (r.clock, plant.sched.due_at(k))
                && !plant.sched.holds(j)
            {
                await_answer(
                    j,
                    k,
                    &mut plant.sched,
                    &mut rejected,
                    &mut received,
                    &mut watch,
                    &mut seq,
                    &guidance_state,
                    true,
                )?;
            }
            let time = match r.clock {
                ClockMode::Realtime => TickTime::Realtime {
                    deadline_ns,
                    lateness_ns: lateness,
                },
                ClockMode::Lockstep => TickTime::Lockstep,
            };
            let out = plant
                .step(time, now_ns)
                .map_err(|e| anyhow!("plant: {e}"))?;
            let res = out.result;
            trajectory_row(&mut traj, &plant.sample, out.cmd.answers_tick)?;
            let mut rep = out.report;
            if out.new_cmd {
                rep.cmd_received_ns = received
                    .iter()
                    .find(|(sq, _)| *sq == out.cmd.seq)
                    .map(|&(_, t)| t)
                    .unwrap_or(0);
            }
            rep.rejected_messages = rejected;
            let work_end = now_ns();
            rep.overrun_ns = match r.clock {
                ClockMode::Realtime => diff_ns(work_end, deadline_ns + dt_ns).max(0),
                ClockMode::Lockstep => 0,
            };
            ticks_row(&mut ticks_csv, &rep)?;
            // Lockstep: the state of a guidance tick goes out only once the answer to the
            // previous guidance tick is held. With D < G that answer was due earlier and is
            // in hand; with D = G it is due at this very tick, and a guidance that saw the
            // new state before it began the previous one would answer the newer state and
            // skip the due one (a miss, and a result that depends on timing).
            if r.clock == ClockMode::Lockstep
                && !res.last
                && plant.sched.is_guidance_tick(plant.sample.tick)
                && let Some(prev) = plant.sample.tick.checked_sub(period)
                && !plant.sched.holds(prev)
            {
                await_answer(
                    prev,
                    plant.sample.tick,
                    &mut plant.sched,
                    &mut rejected,
                    &mut received,
                    &mut watch,
                    &mut seq,
                    &guidance_state,
                    false,
                )?;
            }
            // Publish the state first: it is what the guidance waits on. In real time the
            // state of tick k+1 goes out when tick k+1 starts (when simulated time reaches
            // it), so the guidance's budget is exactly D ticks; in lockstep, and for the
            // cut-off state, now.
            if res.last || r.clock == ClockMode::Lockstep {
                publish_state(&mut plant.sample, &mut seq, tick_start)?;
            } else {
                state_pending = true;
            }
            if plant.sched.is_guidance_tick(plant.sample.tick) {
                guidance_state = plant.sample;
            }
            publish(&pub_tick, rep).context("plant: publishing a tick report")?;
            if res.last {
                break;
            }
            pub_state
                .preload()
                .context("plant: loaning a state sample")?;
        }
        Ok(())
    };
    let flown = fly();
    // Whatever ended the flight, every row written so far reaches the disk and plant.json
    // says how far the flight got.
    let flushed = traj.flush().and(ticks_csv.flush());
    let summary = PlantSummary {
        ticks: plant.model.tick,
        deadline_misses: plant.sched.misses(),
        rejected_messages: rejected,
        saturated_ticks: plant.saturated_ticks(),
        cutoff_s: plant.sample.t_s,
        final_state: shared_types::state::StateDeg::from_state(&plant.model.x),
        complete: flown.is_ok(),
        stop_reason: flown.as_ref().err().map(|e| format!("{e:#}")),
        refused_options: refused,
        guidance_gone_ticks: watch.gone_ticks,
        guidance_gone_at_tick: watch.gone_at,
        guidance_rejoined: watch.rejoined,
    };
    let written = serde_json::to_string_pretty(&summary.record())
        .context("plant: serialising plant.json")
        .and_then(|text| {
            write_atomic(&r.out.join("plant.json"), &text).context("plant: writing plant.json")
        });
    flown?;
    flushed.context("plant: writing trajectory.csv and ticks.csv")?;
    written?;
    Ok(summary)
}
