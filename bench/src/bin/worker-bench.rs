//! `worker-bench`: campaign workers against serial `cosim run`s, flights per second of each,
//! in the same run (BENCHMARKS.md "Campaign workers"). The `cosim`, `plant`, `guidance` and
//! `monitor` binaries are found next to this one.
//!
//! ```text
//! cargo build --release -p cosim -p plant -p guidance -p monitor -p bench
//! ./target/release/worker-bench --flights 60 --workers 2 --serial-flights 10 --repeat 3
//! ```

use std::path::{Path, PathBuf};
use std::process::{ExitCode, Stdio};
use std::time::{Duration, Instant};

use cosim::worker::{FlightSpec, FlightTiming, Worker, WorkerOptions};
use shared_types::scenario::{ClockMode, Scenario};

use anyhow::{Context as _, anyhow, bail};
use clap::Parser;
use cosim::cli::default_scenario;
use cosim::run::binaries::sibling;
use cosim::run::runid;
use shared_types::messages::GuidanceMode;

/// Throughput of campaign workers against serial `cosim run`s: lockstep flights of one
/// scenario, flights/s of each (median of --repeat rounds), printed side by side.
#[derive(Parser, Debug, Clone)]
#[command(name = "worker-bench", version)]
pub struct WorkerBenchCmd {
    /// Flights flown by the workers per round: integer in [1, 100000].
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub flights: u32,
    /// Workers flying at once (each its own plant, guidance and monitor): integer in [1, 64].
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub workers: u32,
    /// Serial `cosim run` flights per round (the baseline): integer in [0, 1000].
    #[arg(long = "serial-flights", default_value_t = 10, value_parser = clap::value_parser!(u32).range(0..=1000))]
    pub serial_flights: u32,
    /// Rounds; the median is reported: integer in [1, 20].
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=20))]
    pub repeat: u32,
    /// Guidance mode of every flight: linear, qp, peg or unguided.
    #[arg(long, default_value = "linear", value_parser = GuidanceMode::parse_flag)]
    pub mode: GuidanceMode,
    /// Scenario file (TOML); without it, the built-in scenario of `cosim run`.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Scratch folder for the flights' run folders (emptied after each round). Default: a
    /// folder under the system's temporary directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// One round's figures.
#[derive(Debug, Clone, Copy, Default)]
struct Round {
    serial_per_s: f64,
    worker_per_s: f64,
    /// Mean per worker flight (all workers): set-up to guidance ready, plant flight, the
    /// monitor's finish.
    timing: FlightTiming,
    /// Worker start-up (all workers at once), s.
    startup_s: f64,
    /// CPU time (user + system, every process) per serial flight and per worker flight, ms.
    serial_cpu_ms: f64,
    worker_cpu_ms: f64,
    failed: u32,
}

/// Runs the benchmark; prints one line per round and the medians.
fn main() -> ExitCode {
    let cmd = &WorkerBenchCmd::parse();
    let scenario = match &cmd.scenario {
        Some(p) => match Scenario::load(p) {
            Ok(s) => s,
            Err(e) => {
                eprintln!(
                    "worker-bench: --scenario: {}",
                    shared_types::cli::one_line(&e.to_string())
                );
                return ExitCode::from(2);
            }
        },
        None => default_scenario(),
    };
    let root = cmd.out.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("cosim-worker-bench-{}", std::process::id()))
    });
    if let Err(e) = std::fs::create_dir_all(&root) {
        eprintln!("worker-bench: --out: cannot create {}: {e}", root.display());
        return ExitCode::from(2);
    }
    let toml = scenario.to_toml_string();
    println!(
        "worker-bench: scenario {}, lockstep, {}, {} worker flights on {} workers, {} serial `cosim run`s, {} rounds",
        scenario.name,
        cmd.mode.name(),
        cmd.flights,
        cmd.workers,
        cmd.serial_flights,
        cmd.repeat
    );
    let mut rounds = Vec::new();
    for k in 0..cmd.repeat {
        let dir = root.join(format!("round-{k}"));
        let r = match round(cmd, &toml, &dir) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("worker-bench: {e}");
                let _ = std::fs::remove_dir_all(&dir);
                return ExitCode::FAILURE;
            }
        };
        let _ = std::fs::remove_dir_all(&dir);
        println!(
            "round {}: serial cosim run {:.2} flights/s ({:.0} ms CPU each), workers {:.2} flights/s ({:.0} ms CPU each, {} failed); per worker flight: set-up {:.1} ms, flight {:.1} ms, finish {:.1} ms; start-up {:.2} s",
            k + 1,
            r.serial_per_s,
            r.serial_cpu_ms,
            r.worker_per_s,
            r.worker_cpu_ms,
            r.failed,
            r.timing.setup.as_secs_f64() * 1e3,
            r.timing.flight.as_secs_f64() * 1e3,
            r.timing.finish.as_secs_f64() * 1e3,
            r.startup_s
        );
        rounds.push(r);
    }
    if cmd.out.is_none() {
        let _ = std::fs::remove_dir_all(&root);
    }
    let median = |f: fn(&Round) -> f64| {
        let mut v: Vec<f64> = rounds.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "median of {}: serial cosim run {:.2} flights/s, {} workers {:.2} flights/s",
        rounds.len(),
        median(|r| r.serial_per_s),
        cmd.workers,
        median(|r| r.worker_per_s)
    );
    if rounds.iter().any(|r| r.failed > 0) {
        eprintln!("worker-bench: some flights did not end with status 0");
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}

/// One round: the serial flights, then the workers' flights.
fn round(cmd: &WorkerBenchCmd, toml: &str, dir: &Path) -> anyhow::Result<Round> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let scenario_file = dir.join("scenario.toml");
    std::fs::write(&scenario_file, toml)
        .with_context(|| format!("writing {}", scenario_file.display()))?;
    let cpu0 = cpu_s();
    let serial_per_s = serial(cmd, &scenario_file, &dir.join("serial"))?;
    let cpu1 = cpu_s();
    let mut r = workers(cmd, toml, &dir.join("workers"))?;
    let cpu2 = cpu_s();
    r.serial_per_s = serial_per_s;
    r.serial_cpu_ms = (cpu1 - cpu0) * 1e3 / f64::from(cmd.serial_flights.max(1));
    r.worker_cpu_ms = (cpu2 - cpu1) * 1e3 / f64::from(cmd.flights);
    Ok(r)
}

/// CPU time (user + system) of this process and of every finished, reaped descendant, s.
fn cpu_s() -> f64 {
    let of = |who: libc::c_int| {
        // SAFETY: getrusage fills the zeroed struct it is given.
        let mut u: libc::rusage = unsafe { std::mem::zeroed() };
        unsafe { libc::getrusage(who, &mut u) };
        let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
        t(u.ru_utime) + t(u.ru_stime)
    };
    of(libc::RUSAGE_SELF) + of(libc::RUSAGE_CHILDREN)
}

/// `--serial-flights` lone `cosim run`s one after another; flights/s (0 when none).
fn serial(cmd: &WorkerBenchCmd, scenario: &Path, dir: &Path) -> anyhow::Result<f64> {
    let exe = sibling("cosim").map_err(|e| anyhow!(e))?;
    let start = Instant::now();
    for i in 0..cmd.serial_flights {
        let status = std::process::Command::new(&exe)
            .args(["run", "--clock", "lockstep", "--no-plots", "--quiet"])
            .arg("--mode")
            .arg(cmd.mode.name())
            .arg("--scenario")
            .arg(scenario)
            .arg("--out")
            .arg(dir.join(format!("f{i}")))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .context("starting cosim run")?;
        if !status.success() {
            bail!("serial cosim run {i}: {status}");
        }
    }
    let t = start.elapsed().as_secs_f64();
    Ok(if cmd.serial_flights == 0 {
        0.0
    } else {
        f64::from(cmd.serial_flights) / t
    })
}

/// What one worker did: flights that did not end with status 0, timings summed, flights.
type Tally = (u32, FlightTiming, u32);

/// `--workers` workers at once, `--flights` flights between them; the clock runs from before
/// the workers start (a campaign pays the start-up once per worker) to the last flight's end.
fn workers(cmd: &WorkerBenchCmd, toml: &str, dir: &Path) -> anyhow::Result<Round> {
    let start = Instant::now();
    let results: Vec<anyhow::Result<(Tally, Duration)>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..cmd.workers)
            .map(|w| {
                let n = cmd.flights / cmd.workers + u32::from(w < cmd.flights % cmd.workers);
                let wdir = dir.join(format!("w{w}"));
                s.spawn(move || one_worker(cmd, toml, &wdir, n))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(anyhow!("a worker thread panicked")))
            })
            .collect()
    });
    let t = start.elapsed().as_secs_f64();
    let mut r = Round::default();
    let mut flown = 0;
    for res in results {
        let ((failed, timing, n), startup) = res?;
        r.failed += failed;
        r.timing.setup += timing.setup;
        r.timing.flight += timing.flight;
        r.timing.finish += timing.finish;
        r.startup_s = r.startup_s.max(startup.as_secs_f64());
        flown += n;
    }
    let per = flown.max(1);
    r.timing.setup /= per;
    r.timing.flight /= per;
    r.timing.finish /= per;
    r.worker_per_s = f64::from(flown) / t;
    Ok(r)
}

/// One worker flying `n` flights into `dir`; its tally and its start-up time.
fn one_worker(
    cmd: &WorkerBenchCmd,
    toml: &str,
    dir: &Path,
    n: u32,
) -> anyhow::Result<(Tally, Duration)> {
    let opts = WorkerOptions::beside_current_exe(runid::generate(), dir.join("worker"))?;
    let t0 = Instant::now();
    let mut w = Worker::start(&opts)?;
    let startup = t0.elapsed();
    let mut tally: Tally = (0, FlightTiming::default(), 0);
    let scenario = Scenario::from_toml_str(toml).context("the bench's scenario")?;
    for i in 0..n {
        let id = format!("f{i}");
        let spec = FlightSpec::new(
            &id,
            scenario.clone(),
            cmd.mode,
            ClockMode::Lockstep,
            PathBuf::from(dir).join(&id),
        );
        let end = w.fly(&spec)?;
        tally.0 += u32::from(end.status != 0);
        let t = w.last_timing();
        tally.1.setup += t.setup;
        tally.1.flight += t.flight;
        tally.1.finish += t.finish;
        tally.2 += 1;
        // A campaign keeps a flight's folder only on request: the bench removes each at
        // once, as a campaign would (the deletion is part of the measured time).
        let _ = std::fs::remove_dir_all(&spec.out_dir);
    }
    Ok((tally, startup))
}
