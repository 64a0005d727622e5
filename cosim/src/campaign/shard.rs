//! Flying a shard of a campaign (or one flight of it): its flights in every mode, `--jobs`
//! at a time through the batch queue ([`crate::batch::queue`]), each job with its own
//! [`FlightRunner`] (a flight in memory, a persistent worker, or a fresh launch per flight:
//! [`super::engine`]); then `rows.csv`,
//! `hist.hlog` and `shard.json`, and for an unsharded campaign the merged results.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};

use serde::{Deserialize, Serialize};
use shared_types::cli::clock_name;

use super::best::KeptBest;
use super::cli::{FlightArgs, RunArgs, resolve_shard_said};
use super::engine::{self, Engine};
use super::hist::HistSet;
use super::journal::{self, Journal, JournalHead, Resumed};
use super::mode::{FlightMode, brought_program};
use super::row::{self, Row};
use super::scratch::FlightScratch;
use super::spec::CampaignSpec;
use super::{CampaignError, GIT_COMMIT, Shard, VERSION, merge, write_file};
use crate::batch::runner::{LaunchRunner, MemoryOutcome, MemoryRunner, WorkerRunner};
use crate::batch::{
    FlightRun, FlightRunner, FlightSpec, RunnerError, RunnerFactory, Verdict, fly_queue,
};
use crate::cli::jobs_or_cores;
use crate::run::guidance_exec::GuidanceExec;
use crate::run::{record, runid, signals};

/// Schema version of `shard.json`.
pub const SCHEMA: u32 = 1;
/// The folder of the kept run folders.
pub const FLIGHTS_DIR: &str = "flights";
/// The folder of the workers' process logs (`workers/<job>/<process>.log`).
pub const WORKERS_DIR: &str = "workers";

/// `shard.json`: what a shard flew, and with what.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ShardRecord {
    /// [`SCHEMA`].
    pub schema: u32,
    /// The spec file's text.
    pub spec: String,
    /// The resolved base scenario (TOML).
    pub base_scenario: String,
    /// Campaign seed.
    pub seed: u64,
    /// Flights of the whole campaign.
    pub flights: u64,
    /// Modes.
    pub modes: Vec<String>,
    /// The program the mode `brought` flew, as run (absent without that mode).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guidance_program: Option<String>,
    /// Clock.
    pub clock: String,
    /// The engine that flew the flights (`memory` or `processes`, [`super::engine`]).
    #[serde(default)]
    pub engine: String,
    /// This shard (`None` for a flight flown alone).
    pub shard: Option<Shard>,
    /// The flight flown alone (`cosim campaign flight`).
    pub flight: Option<u64>,
    /// Rows written.
    pub rows: u64,
    /// Rows whose flight failed.
    pub failed: u64,
    /// Product version.
    pub version: String,
    /// Git commit of the build.
    pub git_commit: String,
    /// Wall time of the shard's flights, s.
    pub wall_s: f64,
    /// Flights (rows) per second.
    pub flights_per_s: f64,
    /// Concurrent flights.
    pub jobs: u64,
    /// A shard stopped before all its flights flew (absent once complete).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub incomplete: Option<Incomplete>,
}

/// How much of a stopped shard flew: `rows` of its `of` rows (flights times modes).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
pub struct Incomplete {
    /// Rows flown and written.
    pub rows: u64,
    /// Rows of the whole shard.
    pub of: u64,
}

/// Everything a shard produced.
pub struct ShardOutput {
    /// Its record.
    pub record: ShardRecord,
    /// Its rows, sorted by index and mode.
    pub rows: Vec<Row>,
    /// Its histograms.
    pub hists: HistSet,
    /// Kept flights whose memory row and processes row differ (each named on stderr).
    pub disagreements: u64,
}

/// What to fly where.
pub struct Job<'a> {
    /// The spec.
    pub spec: &'a CampaignSpec,
    /// Flight indices.
    pub indices: Vec<u64>,
    /// Output folder (prepared).
    pub out: &'a Path,
    /// Concurrent flights.
    pub jobs: usize,
    /// Keep every run folder.
    pub keep_all: bool,
    /// The program of the mode `brought`.
    pub guidance_exec: Option<&'a GuidanceExec>,
    /// The engine.
    pub engine: Engine,
}

/// `cosim campaign SPEC`.
pub fn run(args: &RunArgs) -> Result<u8, CampaignError> {
    let (Some(spec_path), Some(out)) = (&args.spec, &args.out) else {
        return Err(CampaignError::Usage(
            "campaign: SPEC and --out DIR are required".to_string(),
        ));
    };
    let (shard, from_env) = resolve_shard_said(args.shard, |v| std::env::var(v).ok())?;
    if let Some(said) = &from_env {
        eprintln!("campaign: {said}");
    }
    let spec = CampaignSpec::load(spec_path).map_err(|e| CampaignError::Usage(e.to_string()))?;
    let brought = brought_program(&spec, args.flights.guidance_exec.as_deref())?;
    let indices: Vec<u64> = (0..spec.flights).filter(|&i| shard.owns(i)).collect();
    let engine = engine::resolve(args.engine, &spec, args.launch_each)?;
    let factory = runners(
        run_base(args.flights.run_id.as_ref()),
        out.join(WORKERS_DIR),
        Runners::of(&spec, args.launch_each, engine, args.keep_flights),
    );
    check_runner(&factory)?;
    let head = journal_head(&spec, shard, brought.as_ref());
    let (journal, resumed) = match journal::open(out, &head, args.resume, args.overwrite)? {
        journal::Opened::Fly(j, r) => (j, r),
        journal::Opened::Complete(rec) => {
            println!(
                "campaign: {} is complete ({} rows): nothing to resume",
                out.display(),
                rec.rows
            );
            return Ok(u8::from(rec.failed > 0));
        }
    };
    let job = Job {
        spec: &spec,
        indices,
        out,
        jobs: jobs_or_cores(args.jobs.map(|j| j as usize)),
        keep_all: args.keep_flights,
        guidance_exec: brought.as_ref(),
        engine,
    };
    let title = if shard == Shard::ALL {
        "campaign".to_string()
    } else {
        format!("campaign shard {}/{}", shard.k, shard.n)
    };
    let from_journal = resumed.rows.len();
    let (output, signal) = fly_journaled(&job, &factory, &title, shard, &journal, resumed)?;
    write_shard(out, &spec, &output)?;
    if let Some(sig) = signal {
        stopped(&output, args, spec_path, out, shard);
        return Err(CampaignError::Interrupted(signals::name(sig)));
    }
    if shard == Shard::ALL {
        merge::write_results(out, std::slice::from_ref(&output.record), &output.rows)?;
    }
    journal.remove()?;
    if from_journal > 0 {
        println!("campaign: {from_journal} of the rows were flown before, kept in the journal");
    }
    report(&output, out);
    Ok(u8::from(
        output.record.failed > 0 || output.disagreements > 0,
    ))
}

/// The journal head of `spec`'s `shard` flown with the program `brought`.
fn journal_head(spec: &CampaignSpec, shard: Shard, brought: Option<&GuidanceExec>) -> JournalHead {
    JournalHead {
        journal: journal::SCHEMA,
        spec: spec.text.clone(),
        base_scenario: spec.base_toml.clone(),
        seed: spec.seed,
        flights: spec.flights,
        modes: spec.modes.iter().map(|m| m.name().to_string()).collect(),
        guidance_program: brought.map(GuidanceExec::command_line),
        clock: clock_name(spec.clock).to_string(),
        shard,
        version: VERSION.to_string(),
        git_commit: GIT_COMMIT.to_string(),
        keys: spec.keys().iter().map(|k| k.to_string()).collect(),
    }
}

/// On stderr after a signal: what was kept and the command that flies the rest.
fn stopped(output: &ShardOutput, args: &RunArgs, spec: &Path, out: &Path, shard: Shard) {
    let r = &output.record;
    let of = r.incomplete.map_or(r.rows, |i| i.of);
    let shard_flag = if args.shard.is_some() {
        format!(" --shard {}/{}", shard.k, shard.n)
    } else {
        String::new()
    };
    eprintln!(
        "cosim: campaign: stopped with {} of {of} rows flown, kept in {} (rows.csv, hist.hlog, shard.json, {}); fly the others with: cosim campaign {} --out {}{shard_flag} --resume",
        r.rows,
        out.display(),
        journal::JOURNAL_FILE,
        spec.display(),
        out.display()
    );
}

/// `cosim campaign flight SPEC --index I --out DIR`.
pub fn flight(args: &FlightArgs) -> Result<u8, CampaignError> {
    let spec = CampaignSpec::load(&args.spec).map_err(|e| CampaignError::Usage(e.to_string()))?;
    if args.index >= spec.flights {
        return Err(CampaignError::Usage(format!(
            "--index: {} is out of range: allowed an integer in [0, {})",
            args.index, spec.flights
        )));
    }
    let brought = brought_program(&spec, args.flights.guidance_exec.as_deref())?;
    let factory = runners(
        run_base(args.flights.run_id.as_ref()),
        args.out.join(WORKERS_DIR),
        // Every flight of `campaign flight` keeps its folder: the processes fly it.
        Runners::of(&spec, false, Engine::Processes, true),
    );
    check_runner(&factory)?;
    crate::run::outdir::prepare(&args.out, args.overwrite)
        .map_err(|e| CampaignError::Usage(e.to_string()))?;
    let job = Job {
        spec: &spec,
        indices: vec![args.index],
        out: &args.out,
        jobs: spec.modes.len(),
        keep_all: true,
        guidance_exec: brought.as_ref(),
        engine: Engine::Processes,
    };
    let title = format!("campaign flight {}", args.index);
    let output = fly(&job, &factory, &title, None, Some(args.index))?;
    write_shard(&args.out, &spec, &output)?;
    report(&output, &args.out);
    Ok(u8::from(output.record.failed > 0))
}

/// The run-id prefix: the flag's, or a generated one.
fn run_base(flag: Option<&shared_types::service::RunId>) -> String {
    flag.map_or_else(
        || runid::generate().as_str().to_string(),
        |r| r.as_str().to_string(),
    )
}

/// Which runners a job needs.
#[derive(Debug, Clone, Copy)]
struct Runners {
    /// A persistent worker, for the built-in modes.
    worker: bool,
    /// A fresh launch per flight: the brought guidance's flights, or every flight with
    /// `--launch-each`.
    launch: bool,
    /// The memory engine (in place of the worker), and whether it keeps every folder.
    memory: Option<bool>,
}

impl Runners {
    /// The runners `spec`'s modes need.
    fn of(spec: &CampaignSpec, launch_each: bool, engine: Engine, keep_all: bool) -> Runners {
        let builtin = spec
            .modes
            .iter()
            .any(|m| matches!(m, FlightMode::Builtin(_)));
        let brought = spec.modes.contains(&FlightMode::Brought);
        Runners {
            worker: builtin && !launch_each,
            launch: brought || launch_each,
            memory: (engine == Engine::Memory).then_some(keep_all),
        }
    }
}

/// The runner of each job: a persistent worker (its processes' logs in `workers/<slot>`)
/// for the built-in modes, and a fresh launch per flight for the brought guidance (which
/// the worker cannot host) or, with `--launch-each`, for every flight.
fn runners(
    base: String,
    workers: PathBuf,
    need: Runners,
) -> impl Fn(usize) -> Result<Box<dyn FlightRunner + Send>, RunnerError> + Sync {
    move |slot: usize| -> Result<Box<dyn FlightRunner + Send>, RunnerError> {
        let worker = || WorkerRunner::new(&base, slot, workers.join(slot.to_string()));
        if let (Some(keep_all), true) = (need.memory, need.worker) {
            let dir = workers.join(slot.to_string());
            return Ok(Box::new(SplitRunner::Memory(MemoryRunner::new(
                &base, slot, dir, keep_all,
            )?)));
        }
        let runner = match (need.worker, need.launch) {
            (true, false) => SplitRunner::Worker(worker()?),
            (true, true) => SplitRunner::Both(worker()?, LaunchRunner::new(&base, slot)?),
            (false, _) => SplitRunner::Launch(LaunchRunner::new(&base, slot)?),
        };
        Ok(Box::new(runner))
    }
}

/// A job's runners: each flight goes to the one that can fly it.
enum SplitRunner {
    /// Built-in modes only.
    Worker(WorkerRunner),
    /// Every flight launched fresh.
    Launch(LaunchRunner),
    /// Built-in modes on the worker, the brought guidance launched fresh.
    Both(WorkerRunner, LaunchRunner),
    /// Built-in modes in memory (a worker for the kept folders).
    Memory(MemoryRunner),
}

impl FlightRunner for SplitRunner {
    fn fly(&mut self, index: usize, spec: &FlightSpec) -> FlightRun {
        match self {
            SplitRunner::Worker(w) => w.fly(index, spec),
            SplitRunner::Memory(m) => m.fly(index, spec),
            SplitRunner::Launch(l) => l.fly(index, spec),
            SplitRunner::Both(_, l) if spec.guidance_exec.is_some() => l.fly(index, spec),
            SplitRunner::Both(w, _) => w.fly(index, spec),
        }
    }
}

/// A runner can be made (the binaries are there) before anything is written.
fn check_runner(factory: &RunnerFactory) -> Result<(), CampaignError> {
    factory(0)
        .map(drop)
        .map_err(|e| CampaignError::Launch(e.to_string()))
}

/// The folder of flight `index` in `mode`.
pub fn flight_dir(out: &Path, index: u64, mode: FlightMode) -> PathBuf {
    out.join(FLIGHTS_DIR)
        .join(format!("{index:06}-{}", mode.name()))
}

/// Flies `job`'s flights in every mode; rows sorted by index and mode order.
pub fn fly(
    job: &Job,
    factory: &RunnerFactory,
    title: &str,
    shard: Option<Shard>,
    flight: Option<u64>,
) -> Result<ShardOutput, CampaignError> {
    let (output, signal) = fly_with(
        job,
        factory,
        title,
        (shard, flight),
        None,
        Resumed::default(),
    )?;
    match signal {
        Some(sig) => Err(CampaignError::Interrupted(signals::name(sig))),
        None => Ok(output),
    }
}

/// Flies the flights of `job` not yet in `resumed` (a shard's journal), appending each to
/// `journal` as it is settled; the output holds the resumed rows and histograms with the new
/// ones. After SIGINT/SIGTERM the output holds what flew (marked incomplete), with the signal.
pub fn fly_journaled(
    job: &Job,
    factory: &RunnerFactory,
    title: &str,
    shard: Shard,
    journal: &Journal,
    resumed: Resumed,
) -> Result<(ShardOutput, Option<i32>), CampaignError> {
    fly_with(
        job,
        factory,
        title,
        (Some(shard), None),
        Some(journal),
        resumed,
    )
}

/// [`fly`] and [`fly_journaled`]: `of` is the shard or the lone flight flown.
fn fly_with(
    job: &Job,
    factory: &RunnerFactory,
    title: &str,
    (shard, flight): (Option<Shard>, Option<u64>),
    journal: Option<&Journal>,
    resumed: Resumed,
) -> Result<(ShardOutput, Option<i32>), CampaignError> {
    let spec = job.spec;
    let scratch = FlightScratch::new(job.keep_all);
    let (work, specs) = plan_flights(job, &resumed, &scratch)?;
    let expected = (job.indices.len() * spec.modes.len()) as u64;
    let resumed_rows = resumed.rows.len() as u64;
    let shared = Shared {
        job,
        scratch: &scratch,
        rows: Mutex::new(resumed.rows),
        hists: Mutex::new(resumed.hists),
        errors: Mutex::new(Vec::new()),
        journal,
        disagreements: Mutex::new(0),
        best: KeptBest::beside_current_exe(),
    };
    let end = fly_queue(&specs, job.jobs, title, factory, &|i, spec, run| {
        shared.settle(&work[i], spec, &run);
    });
    let Shared {
        rows,
        hists,
        errors,
        disagreements,
        ..
    } = shared;
    for (slot, e) in &end.runner_errors {
        eprintln!("cosim: campaign: job {slot}: {e}");
    }
    for e in lock(&errors).iter() {
        eprintln!("cosim: campaign: {e}");
    }
    // An empty flights/ folder (nothing kept) is not left behind.
    let _ = std::fs::remove_dir(job.out.join(FLIGHTS_DIR));
    let mut rows = rows.into_inner().unwrap_or_else(PoisonError::into_inner);
    let order = |m: &str| spec.modes.iter().position(|x| x.name() == m);
    rows.sort_by_key(|r| (r.index, order(&r.mode)));
    let wall_s = end.wall_s;
    let failed = rows.iter().filter(|r| r.verdict == Verdict::Failed).count() as u64;
    let total = rows.len() as u64;
    // Only this command's flights count for its rate.
    let flown = total - resumed_rows;
    let incomplete = end.signal.map(|_| super::shard::Incomplete {
        rows: total,
        of: expected,
    });
    // A flight that could not be flown (no runner) is a failed one; after a signal it is
    // one still to fly.
    let unflown = if incomplete.is_some() {
        0
    } else {
        expected - total
    };
    let record = ShardRecord {
        schema: SCHEMA,
        spec: spec.text.clone(),
        base_scenario: spec.base_toml.clone(),
        seed: spec.seed,
        flights: spec.flights,
        modes: spec.modes.iter().map(|m| m.name().to_string()).collect(),
        guidance_program: job.guidance_exec.map(GuidanceExec::command_line),
        clock: clock_name(spec.clock).to_string(),
        engine: job.engine.name().to_string(),
        shard,
        flight,
        rows: total,
        failed: failed + unflown,
        version: VERSION.to_string(),
        git_commit: GIT_COMMIT.to_string(),
        wall_s,
        flights_per_s: if wall_s > 0.0 {
            flown as f64 / wall_s
        } else {
            0.0
        },
        jobs: job.jobs as u64,
        incomplete,
    };
    let output = ShardOutput {
        record,
        rows,
        hists: hists.into_inner().unwrap_or_else(PoisonError::into_inner),
        disagreements: disagreements
            .into_inner()
            .unwrap_or_else(PoisonError::into_inner),
    };
    Ok((output, end.signal))
}

/// The flights of `job` still to fly (those not in `resumed`), each with its work record and
/// its spec flown in `scratch`.
fn plan_flights(
    job: &Job,
    resumed: &Resumed,
    scratch: &FlightScratch,
) -> Result<(Vec<Work>, Vec<FlightSpec>), CampaignError> {
    let spec = job.spec;
    let done = resumed.done();
    let mut work = Vec::new();
    let mut specs = Vec::new();
    for &i in &job.indices {
        let draw = spec
            .draw(i)
            .map_err(|e| CampaignError::Usage(e.to_string()))?;
        for &m in &spec.modes {
            if done.contains(&(i, m.name().to_string())) {
                continue;
            }
            let kept = flight_dir(job.out, i, m);
            let id = kept
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            let dir = scratch.flight_dir(&kept);
            specs.push(
                flight_spec(&id, &draw.scenario, m, job, dir).labelled(format!("{i}/{}", m.name())),
            );
            work.push(Work {
                index: i,
                mode: m,
                values: draw.values.clone(),
                kept,
            });
        }
    }
    Ok((work, specs))
}

/// The flight of `scenario` in `mode`: a built-in mode as `cosim run --mode` flies it, the
/// brought program as `cosim run --guidance-exec` flies it (the scenario's own mode kept,
/// as that flag keeps it).
fn flight_spec(
    id: &str,
    scenario: &shared_types::scenario::Scenario,
    mode: FlightMode,
    job: &Job,
    dir: PathBuf,
) -> FlightSpec {
    match mode {
        FlightMode::Builtin(m) => FlightSpec::new(id, scenario.clone(), m, job.spec.clock, dir),
        FlightMode::Brought => {
            let mut s = FlightSpec::new(
                id,
                scenario.clone(),
                scenario.guidance.mode,
                job.spec.clock,
                dir,
            );
            s.guidance_exec = job.guidance_exec.cloned();
            s
        }
    }
}

/// What a campaign flight is, beside its spec: its index and mode, its drawn cells, and
/// the folder it is kept in.
struct Work {
    index: u64,
    mode: FlightMode,
    values: Vec<String>,
    kept: PathBuf,
}

/// What the jobs of a shard share.
struct Shared<'a> {
    job: &'a Job<'a>,
    scratch: &'a FlightScratch,
    rows: Mutex<Vec<Row>>,
    hists: Mutex<HistSet>,
    errors: Mutex<Vec<String>>,
    /// The shard's journal, each settled flight appended.
    journal: Option<&'a Journal>,
    /// Kept flights whose memory row and processes row differ.
    disagreements: Mutex<u64>,
    /// The best-achievable solve of each kept guided flight that missed a condition.
    best: KeptBest,
}

impl Shared<'_> {
    /// After flight `w` flew (in `spec.out_dir`): reads its row and histograms, and keeps its
    /// folder (a guided flight's with its best-achievable solve when it missed a condition:
    /// [`KeptBest`]) or removes it. A memory flight's row and histograms are the flight's own; when
    /// its folder was flown too, the row read from it must be the same.
    fn settle(&self, w: &Work, spec: &FlightSpec, run: &FlightRun) {
        let (i, mode) = (w.index, w.mode);
        if signals::received().is_some() {
            // Stopped by the signal or not, it is not kept: it flies again on --resume.
            let _ = self.scratch.settle(&spec.out_dir, &w.kept, false);
            return;
        }
        if let Some(MemoryOutcome::Flown(m)) = &run.memory {
            let row = Row::of_memory(i, mode.name(), w.values.clone(), m);
            // The flight's histograms as the interval log a flight folder would hold, for
            // the journal (a resumed shard adds them as it adds a folder's).
            let mut own = HistSet::default();
            let hlog = own
                .add_histograms(&m.flight.recorder.histograms, "")
                .and_then(|()| own.interval_log());
            let hlog = match hlog {
                Ok(bytes) => Some(bytes),
                Err(e) => {
                    lock(&self.errors).push(e.to_string());
                    None
                }
            };
            if let Err(e) =
                lock(&self.hists).add_histograms(&m.flight.recorder.histograms, mode.name())
            {
                lock(&self.errors).push(e.to_string());
            }
            let keep = self.job.keep_all || row.missed_primary();
            if keep {
                let exit = self.exit_of(w, run);
                let flown = Row::read(i, mode.name(), w.values.clone(), exit, &spec.out_dir);
                self.agree(&row, &flown, None);
                self.best.write(mode, exit, &spec.out_dir);
            }
            if let Err(e) = self.scratch.settle(&spec.out_dir, &w.kept, keep) {
                lock(&self.errors).push(e.to_string());
            }
            self.record(row, hlog.as_deref());
            return;
        }
        let exit = self.exit_of(w, run);
        let dir = &spec.out_dir;
        let row = Row::read(i, mode.name(), w.values.clone(), exit, dir);
        if let Some(MemoryOutcome::Failed(why)) = &run.memory {
            self.agree(&row, &row, Some(why));
        }
        let hlog = std::fs::read(dir.join("latency.hlog")).ok();
        if let Some(bytes) = &hlog {
            let what = dir.join("latency.hlog").display().to_string();
            if let Err(e) = lock(&self.hists).add_log(bytes, mode.name(), &what) {
                lock(&self.errors).push(e.to_string());
            }
        }
        let keep = self.job.keep_all || row.missed_primary();
        if keep {
            self.best.write(mode, exit, dir);
        }
        if let Err(e) = self.scratch.settle(dir, &w.kept, keep) {
            lock(&self.errors).push(e.to_string());
        }
        self.record(row, hlog.as_deref());
    }

    /// Appends a settled flight's row (and its interval log) to the journal and the rows.
    fn record(&self, row: Row, hlog: Option<&[u8]>) {
        if let Some(j) = self.journal
            && let Err(e) = j.append(&row, hlog)
        {
            lock(&self.errors).push(e.to_string());
        }
        lock(&self.rows).push(row);
    }
    /// Counts and names a disagreement of the engines on a flight: the memory row `memory`
    /// against the row `flown` read from the processes' folder, or (`failed`) a memory
    /// flight that failed where the processes' flight reached its cut-off.
    fn agree(&self, memory: &Row, flown: &Row, failed: Option<&String>) {
        let what = match failed {
            Some(why) if flown.exit == 0 => {
                format!("the memory flight failed ({why}), the processes flew it")
            }
            Some(_) => return,
            None => match first_difference(memory, flown) {
                Some(d) => d,
                None => return,
            },
        };
        *lock(&self.disagreements) += 1;
        lock(&self.errors).push(format!(
            "the engines disagree on flight {} {}: {what}",
            memory.index, memory.mode
        ));
    }

    /// The exit status of flight `w`'s run (0 for a memory flight without a folder), a
    /// failure named in the errors.
    fn exit_of(&self, w: &Work, run: &FlightRun) -> u8 {
        let (i, mode) = (w.index, w.mode);
        match &run.exit {
            Ok(_) => {
                let code = run.code();
                if code != 0 {
                    lock(&self.errors).push(format!(
                        "flight {i} {}: exit status {code}: {} ({})",
                        mode.name(),
                        record::meaning(code),
                        w.kept.display()
                    ));
                }
                code
            }
            Err(e) => {
                lock(&self.errors).push(format!("flight {i} {}: {e}", mode.name()));
                1
            }
        }
    }
}

/// The first cell in which rows `a` (memory) and `b` (processes) differ, as
/// `column: memory X, processes Y`.
fn first_difference(a: &Row, b: &Row) -> Option<String> {
    let header = Row::header(&vec![""; a.draw.len()]);
    let (ca, cb) = (a.cells(), b.cells());
    header
        .iter()
        .zip(ca.iter().zip(&cb))
        .find(|(_, (x, y))| x != y)
        .map(|(col, (x, y))| format!("{col}: memory {x:?}, processes {y:?}"))
        .or_else(|| (ca.len() != cb.len()).then(|| "the rows' lengths".to_string()))
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Writes `rows.csv`, `hist.hlog` and `shard.json` into `out`.
pub fn write_shard(
    out: &Path,
    spec: &CampaignSpec,
    output: &ShardOutput,
) -> Result<(), CampaignError> {
    row::write_csv(&out.join("rows.csv"), &spec.keys(), &output.rows)?;
    write_file(&out.join("hist.hlog"), &output.hists.interval_log()?)?;
    let json = serde_json::to_string_pretty(&output.record)
        .map_err(|e| CampaignError::Output(format!("shard.json: {e}")))?;
    write_file(&out.join("shard.json"), format!("{json}\n").as_bytes())
}

/// One line on stdout: what was flown, how fast, where it went.
fn report(output: &ShardOutput, out: &Path) {
    let r = &output.record;
    println!(
        "campaign: {} flights (one per flight and mode) flown in {:.1} s ({:.2} flights/s, {} jobs), {} failed: {}",
        r.rows,
        r.wall_s,
        r.flights_per_s,
        r.jobs,
        r.failed,
        out.display()
    );
}
