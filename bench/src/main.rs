//! `latbench`: our latencies next to their floors, measured in one run on one machine.
//!
//! ```text
//! cargo build --release && ./target/release/latbench [--samples N] [--period-us P] ...
//! ```
//!
//! 1. Transport: a raw iceoryx2 ping-pong between two processes (latbench re-executes itself
//!    as `latbench pong`) with the project's message types, services and QoS, in busy-poll
//!    and event wake-up modes, against the state->guidance and command->plant legs of real
//!    flights (`cosim run --clock realtime --wake busy|event`). Also with the flight's traffic
//!    (a state every period, every 10th answered after a real guidance cycle, a monitor-like
//!    third process): the traffic-matched floor. `latbench legs` shapes the raw ping-pong one
//!    flight habit at a time to show what the command leg is made of.
//! 2. Tick: the plant's wake-up lateness (`ticks.csv` of the real flights) against
//!    `cyclictest` at the same period, with the default policy, and with SCHED_FIFO (the
//!    plant with `--fifo-priority 80 --spin-us 50`, cyclictest with `-p 80`).
//! 3. Compute: the real flights' `compute` percentiles, linear and QP.
//! 4. Batch: lockstep nominal flight wall time (median of repetitions), and the paper table's
//!    wall time if `cosim table` exists.
//!
//! Everything is printed as Markdown tables with the command that produced each figure.
//! Percentiles are HdrHistogram's, exactly as the monitor computes them (3 significant
//! digits, highest equivalent value).

mod cyclic;
mod flights;
mod pingpong;
mod stats;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use shared_types::wait::WakeMode;

use crate::flights::{Flight, FlightSpec};
use crate::stats::{Pct, fmt_ns, ratio};

/// Our latencies next to their floors (raw iceoryx2, cyclictest), in one run.
#[derive(Parser, Debug)]
#[command(name = "latbench", version, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Sub>,
    #[command(flatten)]
    bench: BenchArgs,
}

#[derive(Subcommand, Debug)]
enum Sub {
    /// The ping-pong's child (started by latbench itself).
    Pong(pingpong::PongArgs),
    /// The ping-pong's monitor-like third process (started by latbench itself).
    Listen(pingpong::ListenArgs),
    /// What the command leg's gap is made of: the raw event ping-pong (pong computes, third
    /// process present) shaped one flight habit at a time, as one table.
    Legs(LegsArgs),
}

/// Flags of `latbench legs`.
#[derive(Args, Debug, Clone)]
struct LegsArgs {
    /// Round trips measured per variant (after 50 warm-up ones).
    #[arg(long, default_value_t = 2000, value_parser = clap::value_parser!(u64).range(10..=1_000_000))]
    samples: u64,
    /// Period, us.
    #[arg(long = "period-us", default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(200..=1_000_000))]
    period_us: u64,
    /// Pong's compute before answering, us (the flights' compute p50).
    #[arg(long = "pong-work-us", default_value_t = 60)]
    pong_work_us: u64,
    /// Ping's work between its send and its wait, us (the plant's step, CSV rows and tick
    /// report).
    #[arg(long = "ping-work-us", default_value_t = 30)]
    ping_work_us: u64,
    /// Pong's work after its notification, us (the guidance's cycle report and CSV row).
    #[arg(long = "pong-after-us", default_value_t = 15)]
    pong_after_us: u64,
    /// Memory the pong's work sweeps in the cache-footprint variants, KiB.
    #[arg(long = "sweep-kib", default_value_t = 1024)]
    sweep_kib: u64,
    /// Answer every G-th state only (the flight's traffic: states at 100 Hz, a command every
    /// tenth); 1 = every state.
    #[arg(long = "answer-every", default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..=1000))]
    answer_every: u64,
    /// Run only these variants (1-based row numbers of the table, comma-separated).
    #[arg(long, value_delimiter = ',')]
    only: Vec<usize>,
}

/// Flags of a benchmark run.
#[derive(Args, Debug, Clone)]
struct BenchArgs {
    /// Ping-pong round trips measured per wake mode (after the warm-up).
    #[arg(long, default_value_t = 2000, value_parser = clap::value_parser!(u64).range(10..=1_000_000))]
    samples: u64,
    /// Ping-pong round trips discarded first.
    #[arg(long, default_value_t = 50)]
    warmup: u64,
    /// Period of the ping-pong and of cyclictest, us (the plant ticks at 100 Hz: 10000).
    #[arg(long = "period-us", default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(50..=1_000_000))]
    period_us: u64,
    /// cyclictest loops per configuration (a 100 Hz flight has about 4600 ticks).
    #[arg(long = "ct-loops", default_value_t = 4600, value_parser = clap::value_parser!(u64).range(10..=10_000_000))]
    ct_loops: u64,
    /// Lockstep repetitions of the batch flight.
    #[arg(long = "batch-reps", default_value_t = 7, value_parser = clap::value_parser!(u64).range(1..=1000))]
    batch_reps: u64,
    /// Also a raw event-mode run whose pong spins this long before answering, us (about the
    /// flights' compute p50; 0 = no such run).
    #[arg(long = "pong-work-us", default_value_t = 60)]
    pong_work_us: u64,
    /// Round trips of the traffic-matched event floor: states every period, every tenth
    /// answered after a real guidance cycle (`guidance::bench_case`, linear, N = 10), with the
    /// monitor-like third process, i.e. the flight's traffic without the flight (0 = none).
    /// About period x 10 x this long.
    #[arg(long = "matched-samples", default_value_t = 500)]
    matched_samples: u64,
    /// Skip the real-time flights (about 50 s each).
    #[arg(long)]
    no_flights: bool,
    /// Skip the real-time QP flight.
    #[arg(long)]
    no_qp_flight: bool,
    /// Skip the SCHED_FIFO flight and cyclictest -p 80.
    #[arg(long)]
    no_fifo: bool,
    /// Skip cyclictest.
    #[arg(long)]
    no_cyclictest: bool,
    /// Skip the lockstep batch timing.
    #[arg(long)]
    no_batch: bool,
    /// Work folder for the flights' run folders (default: a fresh /tmp/latbench-<pid>).
    #[arg(long)]
    work: Option<PathBuf>,
    /// Also write the Markdown report to this file.
    #[arg(long)]
    md: Option<PathBuf>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Sub::Pong(a)) => pingpong::pong(&a),
        Some(Sub::Listen(a)) => pingpong::listen(&a),
        Some(Sub::Legs(a)) => legs(&a),
        None => bench(&cli.bench),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("latbench: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// The report, built section by section and also echoed to stderr as it grows.
struct Report {
    text: String,
}

impl Report {
    fn push(&mut self, s: &str) {
        eprint!("{s}");
        self.text.push_str(s);
    }
}

fn machine_line() -> String {
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let load: Vec<&str> = load.split_whitespace().take(3).collect();
    let cpus = std::thread::available_parallelism().map_or(0, |n| n.get());
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default();
    format!(
        "{cpus} CPUs, kernel {}, load average {}",
        kernel.trim(),
        load.join(" ")
    )
}

/// Everything measured, in the order it was measured.
#[derive(Default)]
struct Measured {
    /// (wake, pong work us, with the monitor-like third process, legs)
    raw: Vec<(WakeMode, u64, bool, pingpong::PingPong)>,
    /// The traffic-matched event floor (see `BenchArgs::matched_samples`).
    matched: Option<pingpong::PingPong>,
    flights: Vec<Flight>,
    ct: Vec<(&'static str, Result<cyclic::CtResult, cyclic::CyclicError>)>,
}

impl Measured {
    fn flight(&self, name: &str) -> Option<&Flight> {
        self.flights.iter().find(|f| f.spec.name == name)
    }
    fn ct(&self, name: &str) -> Option<Pct> {
        self.ct
            .iter()
            .find(|(n, _)| *n == name)
            .and_then(|(_, c)| c.as_ref().ok().map(|c| c.stats))
    }
}

const CT_DEFAULT: &str = "cyclictest SCHED_OTHER, default timer slack";
const CT_SLACK: &str = "cyclictest SCHED_OTHER, timer slack 1 ns (as the plant)";
const CT_FIFO: &str = "cyclictest SCHED_FIFO 80, timer slack 1 ns";

/// Measures in an order that keeps each figure next to its floor in time (the machine's load
/// drifts): raw busy, busy flight, raw event, event flight, cyclictest, QP flight,
/// SCHED_FIFO flight, cyclictest -p 80, batch.
fn measure(
    a: &BenchArgs,
    cosim: &std::path::Path,
    work: &std::path::Path,
) -> anyhow::Result<Measured> {
    let mut m = Measured::default();
    let period_ns = a.period_us * 1000;
    let raw = |m: &mut Measured, wake: WakeMode, work_us: u64, third: bool| -> anyhow::Result<()> {
        eprintln!(
            "latbench: raw ping-pong, {} wake-up, pong work {work_us} us{}, {} samples every {} us ...",
            wake_name(wake),
            if third {
                ", monitor-like third process"
            } else {
                ""
            },
            a.samples,
            a.period_us
        );
        let pp = pingpong::ping(
            wake,
            a.samples,
            a.warmup,
            period_ns,
            work_us,
            third,
            pingpong::PingShape::default(),
        )?;
        m.raw.push((wake, work_us, third, pp));
        Ok(())
    };
    let fly = |m: &mut Measured, spec: FlightSpec| -> anyhow::Result<()> {
        if a.no_flights {
            return Ok(());
        }
        eprintln!(
            "latbench: real-time flight {} ({}) ...",
            spec.name,
            spec.describe()
        );
        m.flights.push(flights::fly(&spec, cosim, work)?);
        Ok(())
    };
    let ct = |m: &mut Measured, name: &'static str, prio: Option<u32>, slack: bool| {
        if a.no_cyclictest {
            return;
        }
        eprintln!("latbench: {name} ...");
        m.ct.push((name, cyclic::run(a.ct_loops, a.period_us, prio, slack)));
    };
    raw(&mut m, WakeMode::Busy, 0, false)?;
    fly(
        &mut m,
        FlightSpec::cosim("rt-busy", WakeMode::Busy, "linear"),
    )?;
    raw(&mut m, WakeMode::Event, 0, false)?;
    if a.pong_work_us > 0 {
        raw(&mut m, WakeMode::Event, a.pong_work_us, false)?;
        raw(&mut m, WakeMode::Event, a.pong_work_us, true)?;
    }
    if a.matched_samples > 0 {
        eprintln!(
            "latbench: traffic-matched raw floor, {} answers (every 10th of states every {} us, after a real guidance cycle) ...",
            a.matched_samples, a.period_us
        );
        m.matched = Some(pingpong::ping(
            WakeMode::Event,
            a.matched_samples,
            5,
            period_ns,
            0,
            true,
            pingpong::PingShape {
                answer_every: 10,
                pong_guidance_cycle: true,
                ..pingpong::PingShape::default()
            },
        )?);
    }
    fly(
        &mut m,
        FlightSpec::cosim("rt-event", WakeMode::Event, "linear"),
    )?;
    ct(&mut m, CT_DEFAULT, None, false);
    ct(&mut m, CT_SLACK, None, true);
    if !a.no_qp_flight {
        fly(&mut m, FlightSpec::cosim("rt-qp", WakeMode::Event, "qp"))?;
    }
    if !a.no_fifo {
        fly(&mut m, FlightSpec::fifo("rt-fifo", 80, 50))?;
        ct(&mut m, CT_FIFO, Some(80), true);
    }
    Ok(m)
}

/// The variants of `latbench legs`, one flight habit added to the floor at a time.
fn legs_variants(a: &LegsArgs) -> [(&'static str, pingpong::PingShape); 9] {
    use pingpong::PingShape;
    let base = PingShape {
        answer_every: a.answer_every,
        ..PingShape::default()
    };
    [
        ("floor (pong computes, third process)", base),
        (
            "+ ping waits with ppoll to 100 us before the next period",
            PingShape {
                ppoll_to_tick: true,
                ..base
            },
        ),
        (
            "+ ping works after its send",
            PingShape {
                work_after_send_us: a.ping_work_us,
                ..base
            },
        ),
        (
            "+ pong works after its notification",
            PingShape {
                pong_after_us: a.pong_after_us,
                ..base
            },
        ),
        (
            "all three",
            PingShape {
                ppoll_to_tick: true,
                work_after_send_us: a.ping_work_us,
                pong_after_us: a.pong_after_us,
                ..base
            },
        ),
        (
            "+ pong's work sweeps memory (a compute's cache footprint)",
            PingShape {
                pong_sweep_kib: a.sweep_kib,
                ..base
            },
        ),
        (
            "+ pong's work sweeps memory, sample loaned before the work",
            PingShape {
                pong_sweep_kib: a.sweep_kib,
                pong_loan_first: true,
                ..base
            },
        ),
        (
            "pong computes a real guidance cycle (linear, N = 10) instead of spinning",
            PingShape {
                pong_guidance_cycle: true,
                ..base
            },
        ),
        (
            "pong computes a real guidance cycle, sample loaned before it",
            PingShape {
                pong_guidance_cycle: true,
                pong_loan_first: true,
                ..base
            },
        ),
    ]
}

/// `latbench legs`: one variant per flight habit, then all of them, each a fresh raw event
/// ping-pong with the monitor-like third process; printed as one Markdown table.
fn legs(a: &LegsArgs) -> anyhow::Result<()> {
    let variants = legs_variants(a);
    let mut out = format!(
        "### latbench legs\n\n{}\n\nCommand: `latbench legs --samples {} --period-us {} --answer-every {} --pong-work-us {} --ping-work-us {} --pong-after-us {} --sweep-kib {}`\n\n| variant | state leg p50 | p99 | command leg p50 | p99 |\n|---|---|---|---|---|\n",
        machine_line(),
        a.samples,
        a.period_us,
        a.answer_every,
        a.pong_work_us,
        a.ping_work_us,
        a.pong_after_us,
        a.sweep_kib
    );
    for (i, (name, shape)) in variants.into_iter().enumerate() {
        if !a.only.is_empty() && !a.only.contains(&(i + 1)) {
            continue;
        }
        eprintln!("latbench legs: {name} ...");
        let pp = pingpong::ping(
            WakeMode::Event,
            a.samples,
            50,
            a.period_us * 1000,
            a.pong_work_us,
            true,
            shape,
        )?;
        let _ = writeln!(
            out,
            "| {name} | {} | {} | {} | {} |",
            fmt_ns(pp.state_leg.p50),
            fmt_ns(pp.state_leg.p99),
            fmt_ns(pp.command_leg.p50),
            fmt_ns(pp.command_leg.p99)
        );
    }
    print!("{out}");
    Ok(())
}

fn bench(a: &BenchArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    let work = a
        .work
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("/tmp/latbench-{}", std::process::id())));
    std::fs::create_dir_all(&work)?;
    let cosim = flights::sibling("cosim")?;
    let mut r = Report {
        text: String::new(),
    };
    r.push(&format!(
        "# latbench run {}\n\nCommand: `latbench {}`. Machine: {}. Work folder: `{}`.\n\n",
        flights::utc_now(),
        std::env::args().skip(1).collect::<Vec<_>>().join(" "),
        machine_line(),
        work.display()
    ));
    let m = measure(a, &cosim, &work)?;

    r.push(&transport_section(a, &m)?);
    r.push(&tick_section(a, &m)?);
    r.push(&compute_section(&m)?);
    if !a.no_batch {
        r.push(&batch_section(a, &cosim, &work)?);
    }
    r.push(&format!(
        "Finished in {:.0} s. Machine at the end: {}.\n",
        started.elapsed().as_secs_f64(),
        machine_line()
    ));
    print!("{}", r.text);
    if let Some(md) = &a.md {
        std::fs::write(md, &r.text)?;
    }
    Ok(())
}

/// Section 1 of the report: one-way latency of the raw iceoryx2 ping-pong against the real
/// flight's, per wake mode and leg.
/// A report section's text so far: its heading and a blank line.
fn heading(title: &str) -> String {
    format!("{title}\n\n")
}

fn transport_section(a: &BenchArgs, m: &Measured) -> anyhow::Result<String> {
    let mut t =
        heading("## 1. Transport: one-way latency, raw iceoryx2 ping-pong vs the real flight");
    writeln!(
        t,
        "Raw: latbench's ping-pong, {} round trips every {} us after {} warm-up ones (ping = plant role, \
         pong = guidance role, two processes; the project's `make_node`, `publisher_for`, `subscriber_for`, \
         `open_notifier`, `open_listener`; receive stamp minus publish stamp, CLOCK_MONOTONIC; busy: \
         ping polls between periods like the busy plant). \
         Ours: `cosim run --clock realtime --wake busy|event --quiet` (built-in kT-0.90, linear), \
         `summary.json` `latency_ns.state_to_guidance` and `.command_to_plant`, flown right after \
         the raw run of the same mode.\n",
        a.samples, a.period_us, a.warmup
    )?;
    writeln!(
        t,
        "| wake | leg | raw n | raw p50 | raw p99 | raw max | ours n | ours p50 | ours p99 | ours max | p50 ratio (goal <= 1.25) | p99 ratio (goal <= 1.5) |"
    )?;
    writeln!(t, "|---|---|---|---|---|---|---|---|---|---|---|---|")?;
    for (wake, work_us, third, pp) in &m.raw {
        let flight = m.flight(match wake {
            WakeMode::Busy => "rt-busy",
            WakeMode::Event => "rt-event",
        });
        let mut mode = if *work_us > 0 {
            format!("{} (pong computes {work_us} us first)", wake_name(*wake))
        } else {
            wake_name(*wake).to_string()
        };
        if *third {
            mode.push_str(", + a monitor-like third process");
        }
        for (leg, rawp, key) in [
            ("state->guidance", &pp.state_leg, "state_to_guidance"),
            ("command->plant", &pp.command_leg, "command_to_plant"),
        ] {
            let ours = flight.and_then(|f| f.latency(key));
            write_transport_row(&mut t, &mode, leg, rawp, ours.as_ref())?;
        }
        writeln!(
            t,
            "| {mode} | raw round trip | {} | {} | {} | {} | | | | | | |",
            pp.round_trip.count,
            fmt_ns(pp.round_trip.p50),
            fmt_ns(pp.round_trip.p99),
            fmt_ns(pp.round_trip.max),
        )?;
    }
    if let Some(pp) = &m.matched {
        let flight = m.flight("rt-event");
        let mode = "event, traffic-matched: states every period, every 10th answered after a real guidance cycle, + third process";
        for (leg, rawp, key) in [
            ("state->guidance", &pp.state_leg, "state_to_guidance"),
            ("command->plant", &pp.command_leg, "command_to_plant"),
        ] {
            let ours = flight.and_then(|f| f.latency(key));
            write_transport_row(&mut t, mode, leg, rawp, ours.as_ref())?;
        }
    }
    writeln!(t)?;
    Ok(t)
}

/// Section 2 of the report: the plant's wake-up lateness against cyclictest's.
fn tick_section(a: &BenchArgs, m: &Measured) -> anyhow::Result<String> {
    let mut t = heading("## 2. Tick: plant wake-up lateness vs cyclictest, back to back");
    writeln!(
        t,
        "Ours: `ticks.csv` `wake_lateness_ns` (max(0, v), every tick) of the flights above. \
         cyclictest: every sample in ns (`-v -N`), {} loops at `-i {}`, run right after the flight \
         it is compared with. cyclictest's SCHED_OTHER floor is the timer-slack-1-ns row (the plant \
         sets its slack to 1 ns).\n",
        a.ct_loops, a.period_us
    )?;
    writeln!(
        t,
        "| configuration | command | n | p50 | p99 | max | ours p99 / cyclictest p99 (goal <= 1) |"
    )?;
    writeln!(t, "|---|---|---|---|---|---|---|")?;
    for (name, c) in &m.ct {
        write_ct_row(&mut t, name, c)?;
    }
    for f in &m.flights {
        if f.spec.mode != "linear" {
            continue;
        }
        let floor = if f.spec.fifo.is_some() {
            m.ct(CT_FIFO)
        } else {
            m.ct(CT_SLACK)
        };
        let l = &f.lateness;
        writeln!(
            t,
            "| plant, {} | `{}` | {} | {} | {} | {} | {} |",
            f.spec.name,
            f.spec.describe(),
            l.count,
            fmt_ns(l.p50),
            fmt_ns(l.p99),
            fmt_ns(l.max),
            floor.map_or("-".to_string(), |c| ratio(l.p99, c.p99)),
        )?;
    }
    for f in m.flights.iter().filter(|f| f.spec.fifo.is_some()) {
        writeln!(
            t,
            "\nSCHED_FIFO flight: plant refused options: {}; ticks that woke early: {}; \
             p99 lateness under 1 us: {}.",
            if f.refused.is_empty() {
                "none (the OS allowed SCHED_FIFO 80)".to_string()
            } else {
                f.refused.join("; ")
            },
            f.early_ticks,
            if f.lateness.p99 < 1000 { "yes" } else { "no" }
        )?;
    }
    writeln!(t)?;
    Ok(t)
}

/// Section 3 of the report: the real flights' guidance cycle compute time.
fn compute_section(m: &Measured) -> anyhow::Result<String> {
    let mut t = heading(
        "## 3. Compute: the real flights' guidance cycle (summary.json `latency_ns.compute*`)",
    );
    writeln!(
        t,
        "| flight | cycles | corrections | compute p50 | compute p99 | compute max | predict p50 | linearize p50 | solve p50 | solve p99 | deadline misses |"
    )?;
    writeln!(t, "|---|---|---|---|---|---|---|---|---|---|---|")?;
    for f in &m.flights {
        let g = |k: &str| f.latency(k).unwrap_or_default();
        let (c, p, l, s) = (
            g("compute"),
            g("compute_predict"),
            g("compute_linearize"),
            g("compute_solve"),
        );
        writeln!(
            t,
            "| {} ({}) | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            f.spec.name,
            f.spec.mode,
            c.count,
            f.count("corrections"),
            fmt_ns(c.p50),
            fmt_ns(c.p99),
            fmt_ns(c.max),
            fmt_ns(p.p50),
            fmt_ns(l.p50),
            fmt_ns(s.p50),
            fmt_ns(s.p99),
            f.count("deadline_misses"),
        )?;
    }
    writeln!(t)?;
    Ok(t)
}

/// Section 5 of the report: lockstep wall time of the nominal flight and of `cosim table`.
fn batch_section(a: &BenchArgs, cosim: &Path, work: &Path) -> anyhow::Result<String> {
    let mut t = heading("## 5. Batch: lockstep wall time");
    writeln!(t, "| what | command | runs | median | min | max |")?;
    writeln!(t, "|---|---|---|---|---|---|")?;
    eprintln!("latbench: lockstep batch, {} runs ...", a.batch_reps);
    let b = flights::batch(cosim, work, a.batch_reps)?;
    writeln!(
        t,
        "| nominal flight, lockstep, linear | `{}` | {} | {:.3} s | {:.3} s | {:.3} s |",
        b.command,
        b.secs.len(),
        stats::median(&b.secs),
        b.secs.iter().copied().fold(f64::INFINITY, f64::min),
        b.secs.iter().copied().fold(0.0, f64::max),
    )?;
    eprintln!("latbench: cosim table ...");
    match flights::table(cosim, work)? {
        Some((cmd, s)) => writeln!(t, "| paper table | `{cmd}` | 1 | {s:.3} s | | |")?,
        None => writeln!(
            t,
            "| paper table | `cosim table` does not exist (`cosim --help`) | 0 | - | | |"
        )?,
    }
    writeln!(t)?;
    Ok(t)
}

fn wake_name(w: WakeMode) -> &'static str {
    match w {
        WakeMode::Busy => "busy",
        WakeMode::Event => "event",
    }
}

fn write_transport_row(
    t: &mut String,
    wake: &str,
    leg: &str,
    raw: &Pct,
    ours: Option<&Pct>,
) -> std::fmt::Result {
    let o = |f: fn(&Pct) -> String| ours.map_or("-".to_string(), f);
    writeln!(
        t,
        "| {wake} | {leg} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
        raw.count,
        fmt_ns(raw.p50),
        fmt_ns(raw.p99),
        fmt_ns(raw.max),
        o(|p| p.count.to_string()),
        o(|p| fmt_ns(p.p50)),
        o(|p| fmt_ns(p.p99)),
        o(|p| fmt_ns(p.max)),
        ours.map_or("-".to_string(), |p| ratio(p.p50, raw.p50)),
        ours.map_or("-".to_string(), |p| ratio(p.p99, raw.p99)),
    )
}

fn write_ct_row(
    t: &mut String,
    name: &str,
    c: &Result<cyclic::CtResult, cyclic::CyclicError>,
) -> std::fmt::Result {
    match c {
        Ok(c) => writeln!(
            t,
            "| {name} | `{}` | {} | {} | {} | {} | (floor) |",
            c.command,
            c.stats.count,
            fmt_ns(c.stats.p50),
            fmt_ns(c.stats.p99),
            fmt_ns(c.stats.max)
        ),
        Err(e) => writeln!(t, "| {name} | failed: {e} | | | | | |"),
    }
}
