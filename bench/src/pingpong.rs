//! The raw transport floor: an iceoryx2 ping-pong between two processes with the project's
//! message types, services and QoS, and nothing else.
//!
//! Ping (the plant's role) publishes a [`StateSample`] every period, stamped just before the
//! send, and notifies `state_event` in event mode. Pong (the guidance's role, a second copy of
//! latbench) waits for it (tight poll, or blocks on the listener), stamps the receive, and
//! answers at once with a [`GuidanceCommand`] carrying both stamps of the state, stamped just
//! before its own send (+ `command_event` notification). Ping stamps that receive. The two
//! one-way legs are receive stamp minus publish stamp (CLOCK_MONOTONIC, one machine).
//!
//! The floor is deliberately the tightest loop iceoryx2 allows: busy mode polls `receive()`
//! with one spin hint between polls; event mode blocks on the listener once, then drains.
//! The CPU pattern is the flight's: in busy mode ping polls between periods as the busy plant
//! does (two spinning processes on the machine), in event mode both sleep. Optionally pong
//! spins `--work-us` before answering, as the guidance computes, so the ping's core is idle
//! when the command arrives (what the plant sees in event mode). [`PingShape`] shapes either
//! side like the flight (ppoll to the tick, work around the send, a real guidance cycle as the
//! pong's work, answering only every G-th state) for the traffic-matched floor and
//! `latbench legs`.

use std::process::{Command, Stdio};
use std::time::Duration;

use anyhow::{Context, bail};
use clap::Args;
use shared_types::clock::now_ns;
use shared_types::messages::{CycleStatus, GuidanceCommand, GuidanceMode, StateSample};
use shared_types::service::{
    COMMAND_EVENT, Listener, RunId, STATE_EVENT, Subscriber, cleanup_run, make_node, open_listener,
    open_notifier, publish, publisher_for, subscriber_for, validate_run_id, wait_event,
};
use shared_types::wait::WakeMode;

use crate::stats::Pct;

/// Flags of `latbench pong`.
#[derive(Args, Debug, Clone)]
pub struct PongArgs {
    /// Run id shared with the ping.
    #[arg(long = "run-id")]
    run_id: String,
    /// busy or event.
    #[arg(long)]
    wake: WakeMode,
    /// Spin this long after receiving each state before answering, us (the guidance's compute
    /// time: the ping's core goes idle meanwhile, as the plant's does).
    #[arg(long = "work-us", default_value_t = 0)]
    work_us: u64,
    /// Spin this long after notifying the command before waiting again, us (the guidance
    /// publishes its cycle report and writes its CSV row there).
    #[arg(long = "after-us", default_value_t = 0)]
    after_us: u64,
    /// During the work, sweep this much memory, KiB (a compute's cache footprint; 0 = spin
    /// only).
    #[arg(long = "sweep-kib", default_value_t = 0)]
    sweep_kib: u64,
    /// Loan the answer's sample before the work instead of after it.
    #[arg(long = "loan-first")]
    loan_first: bool,
    /// The work is a real guidance cycle (`guidance::bench_case`, linear, N = 10) instead
    /// of spinning `--work-us`: the guidance's own cache and TLB footprint.
    #[arg(long = "guidance-cycle")]
    guidance_cycle: bool,
    /// Answer only the states whose tick is a multiple of this (the guidance period G).
    #[arg(long = "answer-every", default_value_t = 1)]
    answer_every: u64,
}

/// How the ping side imitates the plant (for `latbench legs`); the default is the bare
/// floor.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PingShape {
    /// Spin this long after sending the state before waiting for the answer, us (the
    /// plant steps, writes its CSV rows and publishes its tick report there).
    pub work_after_send_us: u64,
    /// Wait with `ppoll` and a timeout to 100 us before the next period, as the plant does,
    /// instead of iceoryx2's `timed_wait` with the 5 s peer timeout.
    pub ppoll_to_tick: bool,
    /// The pong spins this long after its notification, us.
    pub pong_after_us: u64,
    /// The pong's work sweeps this much memory, KiB.
    pub pong_sweep_kib: u64,
    /// The pong loans its answer's sample before its work.
    pub pong_loan_first: bool,
    /// The pong's work is a real guidance cycle.
    pub pong_guidance_cycle: bool,
    /// Ping sends a state every period; only every this many is answered (the flight's
    /// guidance period G: ten 100 Hz ticks). 0 and 1: every state.
    pub answer_every: u64,
}

/// Flags of `latbench listen`.
#[derive(Args, Debug, Clone)]
pub struct ListenArgs {
    /// Run id shared with the ping.
    #[arg(long = "run-id")]
    run_id: String,
}

/// What one ping-pong measured, ns.
#[derive(Debug, Clone, Copy)]
pub struct PingPong {
    pub state_leg: Pct,
    pub command_leg: Pct,
    pub round_trip: Pct,
}

/// How long either side waits for the other before giving up.
const PEER_TIMEOUT_NS: u64 = 5_000_000_000;

/// Sleeps until the absolute CLOCK_MONOTONIC time `t_ns`.
pub fn sleep_abs(t_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (t_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (t_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: valid timespec; a null remainder is allowed with TIMER_ABSTIME.
    while unsafe {
        libc::clock_nanosleep(
            libc::CLOCK_MONOTONIC,
            libc::TIMER_ABSTIME,
            &ts,
            std::ptr::null_mut(),
        )
    } == libc::EINTR
    {}
}

/// Spins until CLOCK_MONOTONIC reaches `t_ns` (returns at once if it has).
fn spin_until(t_ns: u64) {
    while now_ns() < t_ns {
        std::hint::spin_loop();
    }
}

fn wake_arg(w: WakeMode) -> &'static str {
    match w {
        WakeMode::Busy => "busy",
        WakeMode::Event => "event",
    }
}

/// Runs ping here and pong in a child process (answering after `work_us` of spinning);
/// returns the legs of the `samples` round trips after `warmup` discarded ones.
///
/// With `third`, a third process (`latbench listen`) subscribes to both topics and wakes as
/// the monitor does (a 0.5 ms `Node::wait` poll, then a drain): the flight's process count on
/// the machine, without its guidance compute, to isolate what a third process costs.
/// `shape` shapes either side like the flight ([`PingShape::default`]: the bare floor).
pub fn ping(
    wake: WakeMode,
    samples: u64,
    warmup: u64,
    period_ns: u64,
    work_us: u64,
    third: bool,
    shape: PingShape,
) -> anyhow::Result<PingPong> {
    // Unique per process and call (the variants differ in flags, not in their names).
    static CALLS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let run = validate_run_id(&format!(
        "lb{}-pp-{}-{call}",
        std::process::id(),
        wake_arg(wake)
    ))?;
    let _ = cleanup_run(&run);
    let exe = std::env::current_exe()?;
    let mut listener = if third {
        Some(
            Command::new(&exe)
                .args(["listen", "--run-id", run.as_str()])
                .stdin(Stdio::null())
                .spawn()
                .context("starting the listen child")?,
        )
    } else {
        None
    };
    let mut child = match Command::new(&exe)
        .args(["pong", "--run-id", run.as_str(), "--wake", wake_arg(wake)])
        .args(["--work-us", &work_us.to_string()])
        .args(["--after-us", &shape.pong_after_us.to_string()])
        .args(["--sweep-kib", &shape.pong_sweep_kib.to_string()])
        .args(shape.pong_loan_first.then_some("--loan-first"))
        .args(shape.pong_guidance_cycle.then_some("--guidance-cycle"))
        .args(["--answer-every", &shape.answer_every.max(1).to_string()])
        .stdin(Stdio::null())
        .spawn()
    {
        Ok(c) => c,
        Err(e) => {
            if let Some(l) = listener.as_mut() {
                let _ = l.kill();
                let _ = l.wait();
            }
            return Err(e).context("starting the pong child");
        }
    };
    let outcome = ping_loop(&run, wake, samples, warmup, period_ns, shape);
    if outcome.is_err() {
        let _ = child.kill();
        if let Some(l) = listener.as_mut() {
            let _ = l.kill();
        }
    }
    let status = child.wait()?;
    let listen_status = match listener.as_mut() {
        Some(l) => Some(l.wait()?),
        None => None,
    };
    let _ = cleanup_run(&run);
    let legs = outcome?;
    if !status.success() {
        bail!("pong exited with {status}");
    }
    if let Some(st) = listen_status
        && !st.success()
    {
        bail!("listen exited with {st}");
    }
    Ok(legs)
}

/// The third process: subscribes to states and commands and drains them every 0.5 ms, as
/// the monitor does, until the last state.
pub fn listen(a: &ListenArgs) -> anyhow::Result<()> {
    let run = validate_run_id(&a.run_id)?;
    let node = make_node(&run, "listen")?;
    let states = subscriber_for::<StateSample>(&node)?;
    let commands = subscriber_for::<GuidanceCommand>(&node)?;
    let mut last_seen = now_ns();
    loop {
        let mut got = false;
        while let Some(s) = states.receive()? {
            got = true;
            if s.payload().last == 1 {
                return Ok(());
            }
        }
        while commands.receive()?.is_some() {
            got = true;
        }
        let now = now_ns();
        if got {
            last_seen = now;
        } else if now - last_seen > PEER_TIMEOUT_NS {
            bail!("listen: no message for 5 s");
        }
        if node.wait(Duration::from_micros(500)).is_err() {
            return Ok(());
        }
    }
}

/// The state ping sends (its stamps and counters set per send): a plausible flight state, so
/// the payload is the real flight's.
fn first_state(run: &RunId) -> StateSample {
    StateSample {
        run_id: run.hash(),
        x: [
            6.378e6 + 118_640.0,
            0.0,
            0.0357,
            5418.45,
            0.165,
            0.0,
            17_428.8,
        ],
        engine_on: 1,
        ..StateSample::zeroed()
    }
}

fn ping_loop(
    run: &RunId,
    wake: WakeMode,
    samples: u64,
    warmup: u64,
    period_ns: u64,
    shape: PingShape,
) -> anyhow::Result<PingPong> {
    // SAFETY: prctl(PR_SET_TIMERSLACK) takes one integer argument; only the pacing uses it.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) };
    let node = make_node(run, "ping")?;
    let states = publisher_for::<StateSample>(&node)?;
    let state_event = open_notifier(&node, STATE_EVENT)?;
    let commands = subscriber_for::<GuidanceCommand>(&node)?;
    let command_event = open_listener(&node, COMMAND_EVENT)?;
    let listener = (wake == WakeMode::Event).then_some(&command_event);

    let mut state = first_state(run);
    let send = |state: &mut StateSample| -> anyhow::Result<u64> {
        let t = now_ns();
        state.stamp_published_ns = t;
        publish(&states, *state)?;
        if wake == WakeMode::Event {
            state_event.notify().context("notifying state_event")?;
        }
        Ok(t)
    };

    // Handshake: there is no history, so repeat the first state until pong answers it.
    let start = now_ns();
    loop {
        send(&mut state)?;
        if wait_answer(&commands, listener, 0, 50_000_000, false)?.is_some() {
            break;
        }
        if now_ns() - start > PEER_TIMEOUT_NS {
            bail!("no answer from pong within 5 s");
        }
    }

    let every = shape.answer_every.max(1);
    let total = (warmup + samples) * every;
    let mut st = Vec::with_capacity(samples as usize);
    let mut cm = Vec::with_capacity(samples as usize);
    let mut rt = Vec::with_capacity(samples as usize);
    let t0 = now_ns() + period_ns;
    for i in 1..=total {
        let next = t0 + (i - 1) * period_ns;
        if wake == WakeMode::Busy {
            // As the busy plant: poll until shortly before the tick, then sleep to it.
            while now_ns() + 300_000 < next {
                while commands.receive()?.is_some() {}
                std::hint::spin_loop();
            }
        }
        sleep_abs(next);
        state.seq = i;
        state.tick = i;
        state.t_s = i as f64 * 0.01;
        let sent = send(&mut state)?;
        spin_until(sent + shape.work_after_send_us * 1000);
        if i % every != 0 {
            // Not a guidance tick: nothing to wait for (commands of no tick are drained
            // before the next answer is awaited).
            continue;
        }
        // With `ppoll_to_tick`, the wait ends 100 us before the next period (the plant's
        // guard); the answer is always in by then.
        let timeout = if shape.ppoll_to_tick {
            (next + period_ns).saturating_sub(100_000 + now_ns())
        } else {
            PEER_TIMEOUT_NS
        };
        let Some((cmd, recv)) = wait_answer(&commands, listener, i, timeout, shape.ppoll_to_tick)?
        else {
            bail!("no answer from pong to state {i} within 5 s");
        };
        if i > warmup * every {
            st.push(
                cmd.stamp_state_received_ns
                    .saturating_sub(cmd.stamp_state_published_ns),
            );
            cm.push(recv.saturating_sub(cmd.stamp_published_ns));
            rt.push(recv.saturating_sub(sent));
        }
    }
    state.seq = total + 1;
    state.last = 1;
    send(&mut state)?;
    Ok(PingPong {
        state_leg: Pct::of_samples(&st),
        command_leg: Pct::of_samples(&cm),
        round_trip: Pct::of_samples(&rt),
    })
}

/// Waits up to `timeout_ns` for the command answering `tick`; returns it with its receive
/// stamp (taken right after the payload copy, as the plant does).
fn wait_answer(
    commands: &Subscriber<GuidanceCommand>,
    listener: Option<&Listener>,
    tick: u64,
    timeout_ns: u64,
    ppoll: bool,
) -> anyhow::Result<Option<(GuidanceCommand, u64)>> {
    let start = now_ns();
    loop {
        while let Some(s) = commands.receive()? {
            let c = *s.payload();
            let t = now_ns();
            if c.answers_tick == tick {
                return Ok(Some((c, t)));
            }
        }
        let el = now_ns() - start;
        if el >= timeout_ns {
            return Ok(None);
        }
        match listener {
            Some(l) if ppoll => {
                shared_types::wait::wait_event_precise(l, Duration::from_nanos(timeout_ns - el))?;
            }
            Some(l) => {
                wait_event(l, Some(Duration::from_nanos(timeout_ns - el)))?;
            }
            None => std::hint::spin_loop(),
        }
    }
}

/// What pong does before it answers: a real guidance cycle, or `work_us` of spinning (or of
/// sweeping memory, a compute's cache footprint).
struct PongWork {
    cycle: Option<(guidance::pmpc::Pmpc, guidance::pmpc::Measurement)>,
    work_us: u64,
    sweep: Vec<u8>,
    /// Where the sweep goes on.
    at: usize,
}

impl PongWork {
    fn new(a: &PongArgs) -> anyhow::Result<PongWork> {
        let cycle = if a.guidance_cycle {
            Some(
                guidance::bench_case::thrust_loss_case(
                    10,
                    shared_types::messages::GuidanceMode::Linear,
                )
                .map_err(|e| anyhow::anyhow!("the guidance cycle's case: {e}"))?,
            )
        } else {
            None
        };
        Ok(PongWork {
            cycle,
            work_us: a.work_us,
            sweep: vec![0u8; (a.sweep_kib * 1024) as usize],
            at: 0,
        })
    }

    /// The work for the state received at `t` (ns).
    fn run(&mut self, t: u64) -> anyhow::Result<()> {
        if let Some((pmpc, meas)) = &self.cycle {
            // A fresh copy each time: every cycle computes the same full correction.
            let mut g = pmpc.clone();
            let out = g
                .cycle(meas)
                .map_err(|e| anyhow::anyhow!("guidance cycle: {e}"))?;
            std::hint::black_box(out);
        } else if self.work_us > 0 {
            let until = t + self.work_us * 1000;
            while now_ns() < until {
                if self.sweep.is_empty() {
                    std::hint::spin_loop();
                } else {
                    // One cache line at a time, wrapping: the work's footprint.
                    for _ in 0..64 {
                        self.sweep[self.at] = self.sweep[self.at].wrapping_add(1);
                        self.at = (self.at + 64) % self.sweep.len();
                    }
                }
            }
        }
        Ok(())
    }
}

/// The child: answers every state at once until the last one.
pub fn pong(a: &PongArgs) -> anyhow::Result<()> {
    let run = validate_run_id(&a.run_id)?;
    let node = make_node(&run, "pong")?;
    let states = subscriber_for::<StateSample>(&node)?;
    let state_event = open_listener(&node, STATE_EVENT)?;
    let commands = publisher_for::<GuidanceCommand>(&node)?;
    let command_event = open_notifier(&node, COMMAND_EVENT)?;
    let mut cmd = GuidanceCommand {
        run_id: run.hash(),
        mode: GuidanceMode::Linear.as_u8(),
        status: CycleStatus::Initial.as_u8(),
        ..GuidanceCommand::zeroed()
    };
    let mut last_seen = now_ns();
    let mut work = PongWork::new(a)?;
    loop {
        let mut got = false;
        while let Some(s) = states.receive()? {
            let st = *s.payload();
            let t = now_ns();
            drop(s);
            got = true;
            if st.last == 1 {
                return Ok(());
            }
            if st.tick % a.answer_every.max(1) != 0 {
                continue;
            }
            let early = if a.loan_first {
                Some(
                    commands
                        .loan_uninit()
                        .map_err(|e| anyhow::anyhow!("loan: {e:?}"))?,
                )
            } else {
                None
            };
            work.run(t)?;
            cmd.seq += 1;
            cmd.answers_tick = st.tick;
            cmd.stamp_state_published_ns = st.stamp_published_ns;
            cmd.stamp_state_received_ns = t;
            cmd.t0_s = st.t_s;
            cmd.tf_s = st.t_s + 40.0;
            cmd.n_nodes = 10;
            cmd.stamp_published_ns = now_ns();
            match early {
                Some(sample) => {
                    sample
                        .write_payload(cmd)
                        .send()
                        .map_err(|e| anyhow::anyhow!("send: {e:?}"))?;
                }
                None => {
                    publish(&commands, cmd)?;
                }
            }
            if a.wake == WakeMode::Event {
                command_event.notify().context("notifying command_event")?;
            }
            spin_until(now_ns() + a.after_us * 1000);
        }
        let now = now_ns();
        if got {
            last_seen = now;
        } else if now - last_seen > PEER_TIMEOUT_NS {
            bail!("pong: no state from ping for 5 s");
        }
        match a.wake {
            WakeMode::Event => {
                let w = wait_event(&state_event, Some(Duration::from_millis(100)))?;
                if w.notifier_dead {
                    bail!("pong: ping died");
                }
            }
            WakeMode::Busy => std::hint::spin_loop(),
        }
    }
}
