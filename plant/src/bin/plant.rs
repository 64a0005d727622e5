//! `plant`: the simulated vehicle on a fixed tick. See `plant --help`.

use std::process::ExitCode;

use clap::Parser;
use plant::process::{PlantOptions, TickWait, failure_status, run_plant, serve_plant};
use shared_types::cli::{Resolved, RunArgs, fly_once, parse_args, serve_worker};
use shared_types::records::PlantRecord;
use shared_types::wait::WakeMode;

/// The plant process: flies the vehicle on a fixed tick, applies the guidance's commands
/// with their deadlines, and writes the trajectory it owns.
#[derive(Parser, Debug)]
#[command(name = "plant", version, allow_negative_numbers = true)]
struct Args {
    #[command(flatten)]
    run: RunArgs,
    /// Waiting for commands: busy (spin) or event (iceoryx2 event wake-up).
    #[arg(long, default_value = "event")]
    wake: WakeMode,
    /// SCHED_FIFO priority 1..=99 (needs CAP_SYS_NICE; refused = reported, ignored).
    #[arg(long = "fifo-priority", value_parser = clap::value_parser!(i32).range(1..=99))]
    fifo_priority: Option<i32>,
    /// Lock memory with mlockall (refused = reported, ignored).
    #[arg(long)]
    mlockall: bool,
    /// Pin the plant to this CPU.
    #[arg(long, value_parser = clap::value_parser!(u16).range(0..=1023))]
    cpu: Option<u16>,
    /// Spin this long before each tick instead of sleeping, microseconds, 0..=10000.
    #[arg(long = "spin-us", default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=10000))]
    spin_us: u64,
    /// Real-time event wait to each tick: sleep (ppoll to 100 us before the tick, then an
    /// absolute clock_nanosleep) or timerfd (one ppoll on the command listener and a timerfd
    /// armed at the tick). Measured back to back (BENCHMARKS.md, "Tick"): sleep wakes p50 31 us
    /// late, timerfd 49-53 us, p99 alike; both are kept so that a machine can be measured.
    #[arg(long = "tick-wait", default_value = "sleep")]
    tick_wait: TickWait,
    /// How long to wait for the first command, s, in (0, 3600].
    #[arg(long = "start-timeout-s", default_value_t = 30.0)]
    start_timeout_s: f64,
    /// Lockstep: how long to keep waiting for a guidance found dead or gone (one being
    /// restarted) before flying on with the last profile, s, in [0, 3600]; 0 flies on at once.
    #[arg(
        long = "rejoin-wait-s",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    rejoin_wait_s: f64,
    /// Stay up and fly the flights a launcher orders on stdin, back to back over the same
    /// iceoryx2 ports (a campaign worker; the protocol is in `shared_types::worker`). The
    /// orders name each flight's scenario, run folder and clock; --scenario is not used.
    #[arg(long)]
    worker: bool,
}

fn main() -> ExitCode {
    let args = match parse_args::<Args>("plant") {
        Ok(a) => a,
        Err(code) => return code,
    };
    // Every flag is checked before the run folder is created (by `resolve`, last).
    if !(args.start_timeout_s.is_finite()
        && args.start_timeout_s > 0.0
        && args.start_timeout_s <= 3600.0)
    {
        eprintln!(
            "plant: --start-timeout-s: {} is out of range: allowed (0, 3600] s",
            args.start_timeout_s
        );
        return ExitCode::from(2);
    }
    if !(args.rejoin_wait_s.is_finite() && (0.0..=3600.0).contains(&args.rejoin_wait_s)) {
        eprintln!(
            "plant: --rejoin-wait-s: {} is out of range: allowed [0, 3600] s",
            args.rejoin_wait_s
        );
        return ExitCode::from(2);
    }
    let opt = PlantOptions {
        wake: args.wake,
        fifo_priority: args.fifo_priority,
        mlockall: args.mlockall,
        cpu: args.cpu.map(usize::from),
        spin_ns: args.spin_us * 1000,
        tick_wait: args.tick_wait,
        start_timeout_ns: (args.start_timeout_s * 1e9) as u64,
        rejoin_wait_ns: (args.rejoin_wait_s * 1e9) as u64,
    };
    if args.worker {
        let serve = || serve_plant(&args.run, &opt);
        return serve_worker("plant", &args.run, serve, failure_status);
    }
    let resolved = match args.run.resolve_in("plant") {
        Ok(r) => r,
        Err(code) => return code,
    };
    // A SIGINT/SIGTERM ends the flight between ticks: the files are written, plant.json
    // marked incomplete, exit status 130. A refused start: a second plant of the run, or a
    // run id or iceoryx2 root that cannot be used.
    let report = |s: &PlantRecord| {
        format!(
            "{} ticks, cut-off at {:.3} s, {} deadline misses, {} rejected messages",
            s.ticks, s.cutoff_s, s.deadline_misses, s.rejected_messages
        )
    };
    let written = "wrote the flight so far (plant.json: complete false)";
    let fly = |r: &Resolved| run_plant(r, &opt);
    fly_once("plant", &resolved, fly, report, written, |_| None)
}
