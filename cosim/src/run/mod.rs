//! `cosim run`: one scenario flown as three processes (monitor, guidance, plant), launched in
//! order and supervised to their end; then the best-achievable solve for a verdict that
//! missed a condition, and the plots.
//!
//! The launcher talks to the processes only through their command lines, their exit codes
//! and the run folder (`docs/design.md` §2): nothing here calls the plant, guidance or
//! monitor code.

pub mod binaries;
pub mod error;
pub mod guidance_exec;
pub mod outdir;
pub mod owner;
pub mod passthrough;
pub mod phases;
pub mod record;
pub mod runid;
pub mod signals;
pub mod supervise;

use std::ffi::OsString;
use std::path::Path;
use std::time::Duration;

use shared_types::cli::clock_name;
use shared_types::service::cleanup_run;

use crate::batch as cases;
use crate::cli::{Plan, RunCmd, wake_name};
use crate::exit::{INTERRUPTED, PEER_DIED};
use crate::plot::outputs as plots;
use binaries::Binaries;
pub use error::RunError;
use phases::Stopwatch;
use record::Ending;
use supervise::{ChildSpec, Gate, Supervisor, Verdict};

/// How long a lockstep plant keeps waiting for a guidance that `--restart guidance` is
/// starting again, s.
const REJOIN_WAIT_S: f64 = 2.0;
/// The file the monitor writes once its subscriptions are open (and removes at its end):
/// the flight starts only then (monitor's `live::READY_FILE`).
const MONITOR_READY: &str = "monitor.ready";
/// The longest wait for the monitor's readiness before the flight starts anyway.
const MONITOR_WAIT: Duration = Duration::from_secs(5);
/// The file the guidance writes once its ports are open (and its reference is computed):
/// the plant is started only then, so the guidance does not miss the plant's first state.
const GUIDANCE_READY: &str = "reference.json";
/// The plant's index among the children ([`child_specs`]): its end is the flight's end.
const PLANT: usize = 2;

/// After a guided flight that missed a condition: the best-achievable solve from the
/// flight's own state at the fault (or a thrust change during the burn, else t = 0) into the
/// run folder `dir` (`best.json`, by the executable `guidance`: `guidance best --flight`),
/// which the verdict then quotes for every missed condition. A flight that met every
/// condition gets none. A solve that fails is a warning: the flight's records are complete
/// without it. `cosim run` calls it after its flight, a campaign for each folder it keeps.
pub fn write_best(dir: &Path, guidance: &Path) {
    let missed = cases::FlightData::read(dir, false)
        .ok()
        .and_then(|d| d.errors.map(|e| cases::judgement(&d.scenario, &e)))
        .is_some_and(|j| !j.unmet.is_empty());
    if !missed {
        return;
    }
    let out = std::process::Command::new(guidance)
        .arg("best")
        .arg("--flight")
        .arg(dir)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .output();
    match out {
        Ok(o) if o.status.success() => {}
        Ok(o) => eprintln!(
            "cosim: warning: no best-achievable solve for the verdict: guidance best {}: {}",
            supervise::describe_status(o.status),
            String::from_utf8_lossy(&o.stderr).trim()
        ),
        Err(e) => eprintln!("cosim: warning: cannot start {}: {e}", guidance.display()),
    }
}

/// `cosim run`: the flight's exit status once it flew (README "Failure behaviour"), or why it
/// was not flown.
pub fn run(cmd: &RunCmd) -> Result<u8, RunError> {
    let mut watch = Stopwatch::start();
    // 1. Everything that can be checked without touching the disk.
    let plan = cmd.resolve(runid::generate)?;
    let bins = Binaries::find().map_err(RunError::MissingBinaries)?;
    let (code, ending) = fly_timed(&plan, &bins, true, &mut watch)?;
    if (code == 0 || code == PEER_DIED)
        && plan.mode.name() != "unguided"
        && plan.guidance_exec.is_none()
    {
        write_best(&plan.out, &bins.guidance);
        print_record_reasons(&plan.out, plan.mode.name());
    }
    watch.lap(|p| &mut p.best);
    // 6. The plots, from the run folder's files (a plot that cannot be drawn is a warning:
    // the flight's records are complete without it).
    if plan.plots && code == 0 {
        plots::flight_plots(
            &plan.out,
            &plan.scenario.name,
            plan.mode.name(),
            clock_name(plan.clock),
        )
        .report();
    }
    watch.lap(|p| &mut p.plots);
    if let Some(ending) = ending {
        ending.write(&plan.out, watch.total());
    }
    println!("run {}: {}", plan.run, plan.out.display());
    Ok(code)
}

/// Steps 2 to 5 of `cosim run` on a resolved plan: the run id's owner, the reference check,
/// the run id and the run folder, the flight of the three processes, and the clean-up of the
/// run's iceoryx2 files. Returns `cosim run`'s exit status once the flight flew, or why it
/// was not started (nothing was flown). `echo` relays the processes' output (and the
/// monitor's report) to the launcher's terminal; without it, it goes to their logs only (a
/// campaign flies many flights at once).
pub fn fly_plan(plan: &Plan, bins: &Binaries, echo: bool) -> Result<u8, RunError> {
    let mut watch = Stopwatch::start();
    let (code, ending) = fly_timed(plan, bins, echo, &mut watch)?;
    if let Some(ending) = ending {
        ending.write(&plan.out, watch.total());
    }
    Ok(code)
}

/// [`fly_plan`], its phases timed on `watch`; the processes' ending, for `cosim.json`, once
/// they were started (the caller writes it when its own phases are over).
fn fly_timed(
    plan: &Plan,
    bins: &Binaries,
    echo: bool,
    watch: &mut Stopwatch,
) -> Result<(u8, Option<Ending>), RunError> {
    // 2. A run id whose shared memory belongs to another user would mix two users' runs:
    // refused before anything is started or written.
    owner::check(&plan.run)?;
    // A scenario whose reference cannot be computed is bad input: found before anything
    // is started or written (`guidance reference` on the resolved scenario).
    watch.lap(|p| &mut p.prepare);
    check_reference(plan, &bins.guidance)?;
    watch.lap(|p| &mut p.reference_check);
    // 3. A run id still used by live processes would mix two flights; stale files of a dead
    // run with the same id are removed.
    match cleanup_run(&plan.run) {
        Ok(r) if r.alive > 0 => {
            return Err(RunError::RunIdLive {
                run: plan.run.to_string(),
                alive: r.alive,
            });
        }
        Ok(_) => {}
        Err(e) => eprintln!("cosim: warning: {e}"),
    }
    // 4. The run folder: empty (or emptied by --overwrite), so that two runs never mix.
    outdir::prepare(&plan.out, plan.overwrite)?;
    let scenario_file = plan.out.join("scenario.toml");
    std::fs::write(&scenario_file, plan.scenario.to_toml_string()).map_err(|source| {
        RunError::RunFile {
            action: "write",
            path: scenario_file.clone(),
            source,
        }
    })?;
    // A stale readiness file of an earlier run in the same folder would start the plant
    // too early.
    let ready_file = plan.out.join(GUIDANCE_READY);
    if let Err(source) = std::fs::remove_file(&ready_file)
        && source.kind() != std::io::ErrorKind::NotFound
    {
        return Err(RunError::RunFile {
            action: "remove",
            path: ready_file,
            source,
        });
    }
    if let Some(g) = &plan.guidance_exec {
        g.prepare(&bins.guidance, &scenario_file, &plan.out)?;
    }

    signals::install();
    watch.lap(|p| &mut p.prepare);
    let (code, ending) = fly(plan, bins, &scenario_file, &ready_file, echo, watch);

    // 5. Whatever happened, nothing of the run stays in /dev/shm or /tmp/iceoryx2.
    match cleanup_run(&plan.run) {
        Ok(r) if r.alive > 0 || r.failed > 0 || r.undetermined > 0 => eprintln!(
            "cosim: warning: run {} not fully cleaned up: {} live, {} failed, {} undetermined node(s)",
            plan.run, r.alive, r.failed, r.undetermined
        ),
        Ok(_) => {}
        Err(e) => eprintln!("cosim: warning: {e}"),
    }
    watch.lap(|p| &mut p.cleanup);
    Ok((code, ending))
}

/// Runs `guidance reference` on the resolved scenario (written to a temporary file): a
/// reference that cannot be computed is [`RunError::Reference`] with the guidance's own line,
/// which names the scenario keys.
fn check_reference(plan: &Plan, guidance: &Path) -> Result<(), RunError> {
    let tmp = std::env::temp_dir().join(format!(
        "cosim-{}-{}-scenario.toml",
        std::process::id(),
        plan.run
    ));
    std::fs::write(&tmp, plan.scenario.to_toml_string()).map_err(|e| {
        RunError::ReferenceCheck(format!(
            "cannot write a temporary scenario {}: {e}",
            tmp.display()
        ))
    })?;
    let out = std::process::Command::new(guidance)
        .arg("reference")
        .arg("--scenario")
        .arg(&tmp)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .output();
    let _ = std::fs::remove_file(&tmp);
    let out = out.map_err(|e| {
        RunError::ReferenceCheck(format!("cannot start {}: {e}", guidance.display()))
    })?;
    if out.status.success() {
        return Ok(());
    }
    let text = String::from_utf8_lossy(&out.stderr);
    let line = text
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("")
        .trim();
    let line = line.strip_prefix("guidance: ").unwrap_or(line).to_string();
    match out.status.code() {
        Some(2) => Err(RunError::Reference(line)),
        _ => Err(RunError::ReferenceCheck(format!(
            "checking the reference: guidance {}: {line}",
            supervise::describe_status(out.status)
        ))),
    }
}

/// What a flight's records add to the monitor's verdict, as `cosim table` and `compare` judge
/// it ([`cases::flight_judgement`]): a QP flight whose primary miss the actuator bounds ruled
/// out, a linear flight whose secondary pursuit the bounds stopped. Nothing when the records
/// cannot be read or add nothing.
fn print_record_reasons(dir: &Path, mode: &str) {
    let Some(j) = cases::FlightData::read(dir, false)
        .ok()
        .and_then(|d| cases::flight_judgement(&d, mode))
    else {
        return;
    };
    if let Some(r) = &j.flight_reason {
        println!("from the records, reason of the primary miss: {r}");
    }
    for o in &j.unmet {
        if let Some(r) = o
            .reason
            .as_deref()
            .filter(|r| r.starts_with("bound-limited") || r.contains("best achievable"))
        {
            println!(
                "from the records, {} ({}) not met: {r}",
                o.condition, o.priority
            );
        }
    }
}

/// Launches monitor, guidance and plant (in that order) and waits for them, each phase timed
/// on `watch`; the exit status, and how the processes ended once they were started.
fn fly(
    plan: &Plan,
    bins: &Binaries,
    scenario_file: &Path,
    ready_file: &Path,
    echo: bool,
    watch: &mut Stopwatch,
) -> (u8, Option<Ending>) {
    let mut specs = child_specs(plan, bins, scenario_file, echo);
    if let Some(g) = &plan.guidance_exec {
        // The monitor's summary.json says the guidance is brought and names it.
        specs[0]
            .args
            .extend(["--guidance-program".into(), g.command_line().into()]);
        match g.child_spec(&specs[1], plan, scenario_file) {
            Ok(spec) => specs[1] = spec,
            Err(e) => {
                eprintln!("cosim: --guidance-exec: {e}");
                return (1, None);
            }
        }
    }
    let timeout = Duration::from_secs_f64(plan.timeout_s);
    let mut sup = Supervisor::default();
    if !launch_in_order(&mut sup, &specs, plan, ready_file, timeout, watch) {
        sup.finish();
        return (1, None);
    }
    let verdict = if sup.launched() < specs.len() {
        // A process failed (or a signal came) before the plant was started: there is no
        // flight to supervise.
        sup.stop_all();
        match (signals::received(), sup.first_failed()) {
            (Some(sig), _) => Verdict::Interrupted(sig),
            (None, Some(root)) => Verdict::Failed { root },
            (None, None) => Verdict::Failed { root: 0 },
        }
    } else {
        let verdict = sup.wait_all(timeout);
        if let Some(end) = sup.exit_seen(PLANT) {
            watch.lap_at(end, |p| &mut p.flight);
        }
        verdict
    };
    sup.finish();
    watch.lap(|p| &mut p.finish);
    let code = exit_code(verdict, &sup);
    (code, Some(Ending::of(&sup, code)))
}

/// The three children of a run: their programs and command lines; `echo`: their output is
/// relayed to the launcher's terminal too (the monitor's report to its stdout).
fn child_specs(plan: &Plan, bins: &Binaries, scenario_file: &Path, echo: bool) -> [ChildSpec; 3] {
    let mut common: Vec<OsString> = vec![
        "--run-id".into(),
        plan.run.as_str().into(),
        "--scenario".into(),
        scenario_file.into(),
        "--out".into(),
        plan.out.as_os_str().into(),
        "--clock".into(),
        clock_name(plan.clock).into(),
        "--timeout-s".into(),
        plan.timeout_s.to_string().into(),
    ];
    let with = |extra: &[&str]| -> Vec<OsString> {
        let mut a = common.clone();
        a.extend(extra.iter().map(OsString::from));
        a
    };
    let wake = wake_name(plan.wake);
    let guidance_args = with(&["--mode", plan.mode.name(), "--wake", wake]);
    let mut plant_args = with(&["--wake", wake]);
    if plan.restart_guidance > 0 && plan.clock == shared_types::scenario::ClockMode::Lockstep {
        // A lockstep plant waits for the guidance being restarted instead of flying on.
        plant_args.extend(["--rejoin-wait-s".into(), REJOIN_WAIT_S.to_string().into()]);
    }
    if plan.quiet {
        common.push("--quiet".into());
    }
    [
        ChildSpec {
            name: "monitor",
            program: bins.monitor.clone(),
            args: common,
            inherit_stdout: echo,
            status_line: true,
            echo,
            essential: false,
            max_restarts: plan.restart_monitor,
        },
        ChildSpec {
            name: "guidance",
            program: bins.guidance.clone(),
            args: guidance_args,
            inherit_stdout: false,
            status_line: false,
            echo,
            essential: false,
            max_restarts: plan.restart_guidance,
        },
        ChildSpec {
            name: "plant",
            program: bins.plant.clone(),
            args: plant_args,
            inherit_stdout: false,
            status_line: false,
            echo,
            essential: true,
            max_restarts: 0,
        },
    ]
}

/// Starts the children in order, each once the one before it is up (the monitor's node, the
/// guidance's ready file). False when a child could not be started; a child that failed or a
/// signal stops the launch early, which the caller sees from `sup.launched()`.
fn launch_in_order(
    sup: &mut Supervisor,
    specs: &[ChildSpec],
    plan: &Plan,
    ready_file: &Path,
    timeout: Duration,
    watch: &mut Stopwatch,
) -> bool {
    for (i, spec) in specs.iter().enumerate() {
        if let Err(e) = sup.spawn(spec, &plan.out.join(format!("{}.log", spec.name))) {
            eprintln!(
                "cosim: cannot start {} ({}): {e}",
                spec.name,
                spec.program.display()
            );
            return false;
        }
        let next = match i {
            // The monitor writes its readiness file once its subscriptions are open: a
            // monitor subscribed late would miss the start of a lockstep flight.
            0 => match sup.wait_ready(&plan.out.join(MONITOR_READY), timeout.min(MONITOR_WAIT)) {
                Gate::TimedOut => {
                    eprintln!(
                        "cosim: the monitor has not written {MONITOR_READY} after {:.1} s; starting the flight anyway",
                        timeout.min(MONITOR_WAIT).as_secs_f64()
                    );
                    Gate::Open
                }
                g => g,
            },
            1 if plan.guidance_exec.is_some() => {
                match plan
                    .guidance_exec
                    .as_ref()
                    .map(|g| g.wait_up(sup, i, plan, timeout))
                {
                    Some(Err(e)) => {
                        eprintln!("cosim: --guidance-exec: {e}");
                        return false;
                    }
                    Some(Ok(gate)) => gate,
                    None => Gate::Open,
                }
            }
            1 => match sup.wait_ready(ready_file, timeout) {
                Gate::TimedOut => {
                    eprintln!(
                        "cosim: guidance has not written {} after {:.1} s; starting the plant anyway",
                        ready_file.display(),
                        plan.timeout_s
                    );
                    Gate::Open
                }
                r => r,
            },
            _ => Gate::Open,
        };
        match i {
            0 => watch.lap(|p| &mut p.monitor_start),
            1 => watch.lap(|p| &mut p.guidance_start),
            _ => {}
        }
        if next == Gate::Stop {
            break;
        }
    }

    true
}

/// The exit status of a run from its verdict, with the report of what went wrong.
fn exit_code(verdict: Verdict, sup: &Supervisor) -> u8 {
    match verdict {
        Verdict::Success => 0,
        Verdict::Degraded => {
            eprintln!(
                "cosim: the flight reached its end, but a peer process died on the way (exit status {PEER_DIED})"
            );
            sup.report_degraded();
            PEER_DIED
        }
        Verdict::Failed { root } => {
            sup.report_failure(root);
            sup.failure_code(root)
        }
        Verdict::Interrupted(sig) => {
            eprintln!(
                "cosim: interrupted by {}; stopped the run (each process wrote its files, marked incomplete)",
                signals::name(sig)
            );
            INTERRUPTED
        }
    }
}
