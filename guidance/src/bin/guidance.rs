//! `guidance`: the PMPC guidance process. See `guidance --help`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use guidance::best::flight::FlownFlight;
use guidance::best::{BestAchievable, best_achievable, best_from_flight, record};
use guidance::driver::{Mission, mission};
use guidance::error::GuidanceError;
use guidance::process::{
    GuidanceOptions, NoReference, failure_status, run_guidance, serve_guidance,
};
use guidance::report::{convergence_table, reference_json};
use shared_types::cli::{
    Resolved, RunArgs, ensure_writable_dir, fly_once, one_line, parse_args, serve_worker,
};
use shared_types::messages::GuidanceMode;
use shared_types::records::{GuidanceRecord, write_atomic};
use shared_types::scenario::Scenario;
use shared_types::service::refusal_in;
use shared_types::wait::WakeMode;

/// The guidance process: answers the plant's states with PMPC commands (linear solve or
/// Clarabel QP), or replays the reference open loop (unguided).
#[derive(Parser, Debug)]
#[command(
    name = "guidance",
    version,
    allow_negative_numbers = true,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
struct Args {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    run: Option<RunArgs>,
    /// Guidance mode: linear, qp, peg or unguided (default: the scenario's guidance.mode).
    #[arg(long, value_parser = GuidanceMode::parse_flag)]
    mode: Option<GuidanceMode>,
    /// Waiting for states: busy (spin) or event (iceoryx2 event wake-up).
    #[arg(long, default_value = "event")]
    wake: WakeMode,
    /// Stay up and guide the flights a launcher orders on stdin, back to back over the same
    /// iceoryx2 ports (a campaign worker; the protocol is in `shared_types::worker`). The
    /// orders name each flight's scenario, run folder, clock and mode; --scenario is not used.
    #[arg(long)]
    worker: bool,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Compute the nominal reference and its convergence from a zero guess, print them
    /// (paper Table 8 form) and, with --out, write DIR/reference.json.
    Reference {
        /// Scenario file (TOML); without it, the built-in nominal scenario.
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Folder for reference.json.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// The offline best-achievable solve: the best terminal miss any guidance could still
    /// reach with perfect knowledge of the perturbation and the actuator bounds (every
    /// primary condition met first, then the secondary miss; else the least primary miss in
    /// gate tolerances), from the fault or a thrust change during the burn (the later), else
    /// t = 0; prints it and, with --out, writes DIR/best.json.
    Best {
        /// A flown flight's run folder: the solve starts from its own state and actuator
        /// positions (trajectory.csv), with the flight itself as a candidate; best.json goes
        /// into it unless --out says otherwise.
        #[arg(long, conflicts_with_all = ["scenario", "from_fault"])]
        flight: Option<PathBuf>,
        /// Scenario file (TOML); without it, the built-in nominal scenario. The solve starts
        /// from the state reached by flying the reference open loop until the start.
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Start at the scenario's fault time (perturbation.fault_start_s) instead of t = 0
        /// (needed when a fault starts after t = 0).
        #[arg(long)]
        from_fault: bool,
        /// Folder for best.json.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// The offline subcommands' inputs: the scenario (`--scenario`, else the built-in one), a
/// writable `--out` when given, and the scenario's mission (its reference). Bad input is
/// reported and gives exit status 2.
fn scenario_and_mission(
    scenario: Option<PathBuf>,
    out: Option<&Path>,
) -> Result<(Scenario, Mission), ExitCode> {
    let s = match scenario
        .map(|p| Scenario::load(&p))
        .unwrap_or(Ok(Scenario::default()))
    {
        Ok(s) => s,
        Err(e) => {
            eprintln!("guidance: --scenario: {}", one_line(&e.to_string()));
            return Err(ExitCode::from(2));
        }
    };
    if let Some(dir) = out
        && let Err(e) = ensure_writable_dir(dir)
    {
        eprintln!("guidance: {}", one_line(&e.to_string()));
        return Err(ExitCode::from(2));
    }
    match mission(&s) {
        Ok(m) => Ok((s, m)),
        Err(e) => {
            eprintln!("guidance: {}", NoReference(e.to_string()));
            Err(ExitCode::from(2))
        }
    }
}

/// `guidance best`: the solve, its lines and best.json.
fn best(
    flight: Option<PathBuf>,
    scenario: Option<PathBuf>,
    from_fault: bool,
    out: Option<PathBuf>,
) -> ExitCode {
    let out = out.or_else(|| flight.clone());
    let scenario = flight
        .as_ref()
        .map(|d| d.join("scenario.toml"))
        .or(scenario);
    let (s, m) = match scenario_and_mission(scenario, out.as_deref()) {
        Ok(sm) => sm,
        Err(code) => return code,
    };
    let solved = match &flight {
        Some(dir) => {
            let path = dir.join("trajectory.csv");
            let flown = match std::fs::read_to_string(&path)
                .map_err(|e| e.to_string())
                .and_then(|t| FlownFlight::parse(&t).map_err(|e| e.to_string()))
            {
                Ok(f) => f,
                Err(e) => {
                    eprintln!("guidance: best: {}: {e}", path.display());
                    return ExitCode::from(2);
                }
            };
            best_from_flight(&s, &m, &flown).map(|b| (b.own, b.reference, "this flight's state"))
        }
        None => {
            best_achievable(&s, &m, from_fault).map(|b| (b, None, "the reference flown open loop"))
        }
    };
    let (b, reference, start) = match solved {
        Ok(b) => b,
        Err(e @ GuidanceError::Unsupported { .. }) => {
            eprintln!("guidance: best: {e}");
            return ExitCode::from(2);
        }
        Err(e) => {
            eprintln!("guidance: best: {e}");
            return ExitCode::from(1);
        }
    };
    let r = record(&s, &m.target, &b, start, reference.as_ref());
    print_best(&r.after, start, &b, &r.errors);
    if let Some(h) = &r.had_it_flown_the_reference {
        println!(
            "  had it flown the reference until t = {:.2} s: primary miss {:.4e} gate tolerances{}",
            h.from_s,
            h.primary_miss,
            if h.primary_met {
                format!(", primaries met, secondary miss {:.4e}", h.secondary_miss)
            } else {
                String::new()
            }
        );
    }
    if let Some(dir) = out {
        let path = dir.join("best.json");
        let written = serde_json::to_string_pretty(&r)
            .map_err(|e| e.to_string())
            .and_then(|t| write_atomic(&path, &t).map_err(|e| e.to_string()));
        if let Err(e) = written {
            eprintln!("guidance: writing {}: {e}", path.display());
            return ExitCode::from(1);
        }
    }
    ExitCode::SUCCESS
}

/// The solve's lines: what it starts after and from, its misses and which candidate won.
fn print_best(
    after: &str,
    start: &str,
    b: &BestAchievable,
    e: &shared_types::state::TerminalErrors,
) {
    println!(
        "best achievable after {after} from {start}: primary miss {:.4e} gate tolerances{} (reference flown on: {:.4e}), cut-off {:.3} s",
        b.primary_miss,
        if b.primary_met {
            format!(
                ", every primary met, secondary miss {:.4e}",
                b.secondary_miss
            )
        } else {
            String::new()
        },
        b.open_loop_miss,
        b.tf_s
    );
    println!(
        "  dh {:+.4e} m  dlon {:+.4e} deg  dlat {:+.4e} deg  dV {:+.4e} m/s  dgamma {:+.4e} deg  dchi {:+.4e} deg",
        e.dh_m, e.dlon_deg, e.dlat_deg, e.dV_mps, e.dgamma_deg, e.dchi_deg
    );
    println!(
        "  won by {}; {} corrections, {}",
        b.candidate,
        b.corrections,
        if b.converged {
            format!(
                "converged (no correction gains more than {} gate tolerances or {} of the miss)",
                guidance::best::CONVERGENCE,
                guidance::best::CONVERGENCE_RELATIVE
            )
        } else {
            "stopped at its correction limit".to_string()
        }
    );
}

fn reference(scenario: Option<PathBuf>, out: Option<PathBuf>) -> ExitCode {
    let (s, m) = match scenario_and_mission(scenario, out.as_deref()) {
        Ok(sm) => sm,
        Err(code) => return code,
    };
    let j = reference_json(&m, &s.vehicle, &s.initial.to_state());
    print!("{}", convergence_table(&j));
    if let Some(dir) = out {
        let text = match serde_json::to_string_pretty(&j) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("guidance: serialising reference.json: {e}");
                return ExitCode::from(1);
            }
        };
        if let Err(e) = std::fs::write(dir.join("reference.json"), text) {
            eprintln!(
                "guidance: writing {}: {e}",
                dir.join("reference.json").display()
            );
            return ExitCode::from(1);
        }
    }
    ExitCode::SUCCESS
}

fn main() -> ExitCode {
    let args = match parse_args::<Args>("guidance") {
        Ok(a) => a,
        Err(code) => return code,
    };
    match args.command {
        Some(Command::Reference { scenario, out }) => return reference(scenario, out),
        Some(Command::Best {
            flight,
            scenario,
            from_fault,
            out,
        }) => return best(flight, scenario, from_fault, out),
        None => {}
    }
    let Some(run) = args.run else {
        eprintln!("guidance: --run-id and --out are required (or use `guidance reference`)");
        return ExitCode::from(2);
    };
    if args.worker {
        let serve = || serve_guidance(&run, args.mode, args.wake);
        return serve_worker("guidance", &run, serve, failure_status);
    }
    let resolved = match run.resolve_in("guidance") {
        Ok(r) => r,
        Err(code) => return code,
    };
    let mode = args.mode.unwrap_or(resolved.scenario.guidance.mode);
    let opt = GuidanceOptions {
        mode,
        wake: args.wake,
    };
    // A SIGINT/SIGTERM ends the loop between cycles: commands.csv is flushed, guidance.json
    // marked incomplete, exit status 130. A refused start: a second guidance of the run, or
    // a run id or iceoryx2 root that cannot be used.
    let report = |t: &GuidanceRecord| {
        format!(
            "{} cycles, {} corrections, {} fallbacks, {} rejected messages",
            t.cycles, t.corrections, t.fallbacks, t.rejected
        )
    };
    let written = "commands.csv flushed (guidance.json: complete false)";
    // Every failure but a refused start (said in one line by `fly_once`) gets the status
    // that says what happened (`failure_status`).
    let known = |e: &anyhow::Error| {
        if let Some(nr) = e.downcast_ref::<NoReference>() {
            eprintln!("guidance: {nr}");
        } else if refusal_in(e).is_some() {
            return None;
        } else {
            eprintln!("{e:#}");
        }
        Some(ExitCode::from(failure_status(e)))
    };
    let fly = |r: &Resolved| run_guidance(r, &opt);
    fly_once("guidance", &resolved, fly, report, written, known)
}
