//! `floor-bench`: the campaign floor against the campaign (BENCHMARKS.md "Campaign floor").
//! The flights of a lockstep campaign spec are flown twice in one run: by the floor, with no
//! IPC and no files (`bench::floor::fly`: each draw's reference, then the plant tick and the
//! guidance driver alternating in one thread, one thread per job), and by `cosim campaign SPEC
//! --jobs J` with its default engine (for a lockstep spec of built-in modes the memory engine:
//! the same loop in the campaign's threads, rows made from the flights, the kept flights
//! flown again on the processes into their folders); with `--processes`, also by `cosim
//! campaign --engine processes` (three processes per flight over iceoryx2, a run folder per
//! flight). It prints the flights/s of each, the engine, the ratio campaign / floor, where
//! the floor's time went, and whether they flew the same flights (every row of `rows.csv`).
//! The `cosim`, `plant`, `guidance` and `monitor` binaries are found next to this one.
//!
//! ```text
//! cargo build --release -p cosim -p plant -p guidance -p monitor -p bench
//! ./target/release/floor-bench scenarios/campaigns/dispersed-linear-200.toml --jobs 2
//! ```
//!
//! Exit status: 0 when both flew every flight and agree; 1 when a flight failed or the two
//! disagree; 2 for a bad flag or spec.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context as _, anyhow};
use bench::floor::agree::compare;
use bench::floor::campaign::{CampaignRun, fly_campaign};
use bench::floor::fly::{FloorRun, Spent, fly};
use clap::Parser;
use cosim::campaign::spec::CampaignSpec;
use cosim::run::binaries::sibling;
use shared_types::scenario::ClockMode;

/// The campaign floor of a lockstep spec against `cosim campaign` of the same spec.
#[derive(Parser, Debug, Clone)]
#[command(name = "floor-bench", version)]
struct FloorBenchCmd {
    /// The campaign spec (TOML, lockstep).
    #[arg(value_name = "SPEC")]
    spec: PathBuf,
    /// Flights flown at once, by the floor (threads) and by the campaign (`--jobs`): integer
    /// in [1, 64]. Default: the number of cores.
    #[arg(long, value_name = "J", value_parser = clap::value_parser!(u64).range(1..=64))]
    jobs: Option<u64>,
    /// The campaign's output folder (kept). Default: a folder under the system's temporary
    /// directory, removed at the end.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Fly the floor only (no campaign, no ratio, no agreement check).
    #[arg(long = "floor-only")]
    floor_only: bool,
    /// Also fly the campaign with `--engine processes`, and give its rate and ratio too.
    #[arg(long = "processes", conflicts_with = "floor_only")]
    processes: bool,
}

fn main() -> ExitCode {
    let cmd = FloorBenchCmd::parse();
    let spec = match CampaignSpec::load(&cmd.spec) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("floor-bench: {}: {e}", cmd.spec.display());
            return ExitCode::from(2);
        }
    };
    if spec.clock != ClockMode::Lockstep {
        eprintln!(
            "floor-bench: {}: the spec's clock is realtime: the floor flies lockstep campaigns only",
            cmd.spec.display()
        );
        return ExitCode::from(2);
    }
    let jobs = cmd.jobs.map_or_else(
        || std::thread::available_parallelism().map_or(1, usize::from),
        |j| j as usize,
    );
    match run(&cmd, &spec, jobs) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("floor-bench: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// The floor, then the campaign, then the comparison.
fn run(cmd: &FloorBenchCmd, spec: &CampaignSpec, jobs: usize) -> anyhow::Result<ExitCode> {
    let modes: Vec<&str> = spec.modes.iter().map(|m| m.name()).collect();
    println!(
        "floor-bench: {}: {} draws x {} ({}) = {} flights, lockstep, {jobs} jobs",
        cmd.spec.display(),
        spec.flights,
        modes.len(),
        modes.join(", "),
        spec.flights * modes.len() as u64
    );
    let floor = fly(spec, jobs).context("the floor")?;
    print_floor(&floor);
    if cmd.floor_only {
        return Ok(ExitCode::SUCCESS);
    }
    let cosim = sibling("cosim").map_err(|e| anyhow!(e))?;
    let out = cmd.out.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("floor-bench-{}", std::process::id()))
    });
    let mut agree = fly_and_compare(&cosim, cmd, &out, jobs, None, &floor)?;
    if cmd.processes {
        let out = out.with_file_name(format!(
            "{}-processes",
            out.file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
        ));
        agree &= fly_and_compare(&cosim, cmd, &out, jobs, Some("processes"), &floor)?;
    }
    Ok(if agree {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// The campaign of the spec with `--engine engine` (`None`: the default) into `out`, its
/// rates against the floor's, and whether its rows are the floor's.
fn fly_and_compare(
    cosim: &std::path::Path,
    cmd: &FloorBenchCmd,
    out: &std::path::Path,
    jobs: usize,
    engine: Option<&str>,
    floor: &FloorRun,
) -> anyhow::Result<bool> {
    let campaign = fly_campaign(cosim, &cmd.spec, out, jobs, engine);
    if cmd.out.is_none() {
        let _ = std::fs::remove_dir_all(out);
    }
    let campaign = campaign.context("the campaign")?;
    print_campaign(&campaign, floor);
    let disagree = compare(&floor.rows, &campaign.rows);
    if disagree.is_empty() {
        println!(
            "agreement: all {} rows equal to the digits rows.csv writes (cut-off, 7 terminal errors, corrections, fallbacks)",
            floor.rows.len()
        );
        return Ok(true);
    }
    println!(
        "agreement: {} of {} rows differ; the first ones:",
        disagree.len(),
        floor.rows.len().max(campaign.rows.len())
    );
    for d in disagree.iter().take(5) {
        println!(
            "  flight {} {}: {} floor {:?} campaign {:?}",
            d.index, d.mode, d.field, d.floor, d.campaign
        );
    }
    Ok(false)
}

/// The floor's rate and its time split.
fn print_floor(f: &FloorRun) {
    let total = f.split.total();
    let part = |name: &str, s: &Spent, per: u64, per_name: &str| {
        let share = |x: f64, of: f64| if of > 0.0 { 100.0 * x / of } else { 0.0 };
        println!(
            "  {name:<18} wall {:8.2} s ({:5.1} %), CPU {:8.2} s ({:5.1} %), {:7.2} ms CPU per {per_name}",
            s.wall.as_secs_f64(),
            share(s.wall.as_secs_f64(), total.wall.as_secs_f64()),
            s.cpu.as_secs_f64(),
            share(s.cpu.as_secs_f64(), total.cpu.as_secs_f64()),
            s.cpu.as_secs_f64() * 1e3 / per.max(1) as f64,
        );
    };
    println!(
        "floor: {} flights in {:.2} s = {:.2} flights/s; time split, summed over the {} threads:",
        f.rows.len(),
        f.wall.as_secs_f64(),
        f.flights_per_s(),
        f.jobs
    );
    part("drawing scenarios", &f.split.draws, f.draws, "draw");
    part("reference solves", &f.split.references, f.draws, "draw");
    part("flights", &f.split.flights, f.rows.len() as u64, "flight");
}

/// The campaign's rates and their ratio to the floor's.
fn print_campaign(c: &CampaignRun, floor: &FloorRun) {
    let f = floor.flights_per_s();
    let ratio = |x: f64| if f > 0.0 { x / f } else { 0.0 };
    println!(
        "campaign (engine {}): {} flights; shard.json {:.2} s = {:.2} flights/s; whole command {:.2} s = {:.2} flights/s",
        c.record.engine,
        c.rows.len(),
        c.record.wall_s,
        c.record.flights_per_s,
        c.wall.as_secs_f64(),
        c.command_flights_per_s()
    );
    println!(
        "ratio campaign / floor: {:.3} (shard.json), {:.3} (whole command)",
        ratio(c.record.flights_per_s),
        ratio(c.command_flights_per_s())
    );
    let per_flight = |cpu: std::time::Duration, n: usize| cpu.as_secs_f64() * 1e3 / n.max(1) as f64;
    let floor_cpu = per_flight(floor.split.total().cpu, floor.rows.len());
    let campaign_cpu = per_flight(c.cpu, c.rows.len());
    println!(
        "CPU per flight: floor {floor_cpu:.2} ms, campaign {campaign_cpu:.2} ms (every process of the command); floor / campaign {:.3}",
        if campaign_cpu > 0.0 {
            floor_cpu / campaign_cpu
        } else {
            0.0
        }
    );
}
