//! A campaign worker: one plant, guidance and monitor kept alive, flying flights back to back
//! over the same iceoryx2 services, so that a campaign pays the processes' start-up (node and
//! service creation, about 0.5 s of a lone lockstep `cosim run`) once per worker instead of
//! once per flight.
//!
//! Each flight is ordered with the flight-reset handshake of [`shared_types::worker`]
//! (`flight n` on each process's stdin, `ready n` / `done n status` on its stdout): monitor,
//! then guidance (ready once its reference is written), then plant; once the plant and the
//! guidance are done, `finish n` to the monitor. Each flight gives the files of a lone
//! `cosim run` of its scenario (the deterministic ones byte for byte: `tests/tests/worker.rs`),
//! with the status `cosim run` would exit with. No plots: campaign flights skip them.
//!
//! A process that dies during a flight makes the flight end as `cosim run`'s would (a dead
//! guidance in lockstep: the plant flies on, status 4); after any flight whose status is not
//! 0, the three processes are stopped and started again for the next flight, so that no
//! state of a failed flight survives.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use shared_types::records::{CosimRecord, ProcessEnding, RunPhases, write_atomic};
use shared_types::service::RunId;
use shared_types::worker::{Answer, FlightOrder, Order};

/// The processes of a worker, in launch order.
const NAMES: [&str; 3] = ["monitor", "guidance", "plant"];
const MONITOR: usize = 0;
const GUIDANCE: usize = 1;
const PLANT: usize = 2;
/// The longest wait for a monitor's `ready` and for its `done` after `finish`.
const MONITOR_WAIT: Duration = Duration::from_secs(5);
/// After the plant is done, how long the guidance has (on top of the peer timeout) to be done
/// too (`cosim run`'s `FINISH_GRACE`).
const FINISH_GRACE: Duration = Duration::from_secs(5);
/// After SIGTERM, how long a stopped process has before SIGKILL.
const KILL_GRACE: Duration = Duration::from_secs(2);

/// How a worker is set up.
#[derive(Debug, Clone)]
pub struct WorkerOptions {
    /// The folder of the `plant`, `guidance` and `monitor` executables.
    pub bin_dir: PathBuf,
    /// The run id of the worker's iceoryx2 resources (one per worker: two workers at once
    /// need two ids).
    pub run: RunId,
    /// The worker's own folder: the processes' logs (`<name>.log`, appended to across
    /// restarts).
    pub work_dir: PathBuf,
    /// Peer timeout of the processes, s, in (0, 3600].
    pub timeout_s: f64,
    /// Wake-up of guidance and plant: `event` or `busy`.
    pub wake: &'static str,
}

impl WorkerOptions {
    /// Options for the executables next to the running one (the `cosim` binary's folder, or a
    /// test's `target/<profile>` folder when run from `deps/`), lockstep-friendly defaults:
    /// 10 s peer timeout, event wake-up.
    pub fn beside_current_exe(run: RunId, work_dir: PathBuf) -> Result<Self, WorkerError> {
        let exe = std::env::current_exe().map_err(|e| WorkerError::Io {
            what: "locating the current executable".into(),
            source: e,
        })?;
        let mut dir = exe.parent().map(Path::to_path_buf).unwrap_or_default();
        if dir.file_name().is_some_and(|n| n == "deps") {
            dir.pop();
        }
        Ok(WorkerOptions {
            bin_dir: dir,
            run,
            work_dir,
            timeout_s: 10.0,
            wake: "event",
        })
    }
}

/// The flight a worker flies (its scenario, mode, clock and run folder; a worker has no
/// watchdog and flies the built-in guidance only).
pub use crate::batch::spec::FlightSpec;

/// How a flight ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FlightEnd {
    /// The status `cosim run` would have exited with: 0 complete, 1 lost (plant failed or
    /// stuck), 2 bad input, 3 lost (a peer timeout), 4 complete but a peer died on the way.
    pub status: u8,
    /// The flight's run folder.
    pub out_dir: PathBuf,
}

/// Where the wall time of a worker flight went.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FlightTiming {
    /// From the order to the guidance's `ready`: the monitor's and the guidance's reset,
    /// the guidance's reference computed and `reference.json` written.
    pub setup: Duration,
    /// From the plant's order to its `done` (and the guidance's): the flight, trajectory.csv,
    /// ticks.csv, plant.json, commands.csv and guidance.json written.
    pub flight: Duration,
    /// The monitor's end: its summary.json and histograms written, then cosim.json.
    pub finish: Duration,
}

/// Why a worker cannot fly (nothing of the flight was started).
#[derive(Debug, thiserror::Error)]
pub enum WorkerError {
    /// The scenario does not parse or is invalid.
    #[error("scenario: {0}")]
    Scenario(String),
    /// The run folder exists and is not empty.
    #[error("out folder {0} is not empty (a flight's run folder must be missing or empty)")]
    OutNotEmpty(PathBuf),
    /// `timeout_s` is out of range.
    #[error("timeout_s: {0} is out of range: allowed (0, 3600] s")]
    Timeout(f64),
    /// A file or process operation failed.
    #[error("{what}: {source}")]
    Io {
        /// What was being done.
        what: String,
        /// The error.
        source: std::io::Error,
    },
}

fn io_err(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> WorkerError {
    let what = what.into();
    move |source| WorkerError::Io { what, source }
}

/// What a process said on stdout, or its end of file.
#[derive(Debug)]
enum Said {
    Answer(Answer),
    Closed,
}

/// One running process of a worker.
struct Proc {
    child: Child,
    stdin: Option<ChildStdin>,
}

/// The three processes and the channel their answers come on (`(index, what)`).
struct Procs {
    procs: Vec<Proc>,
    said: mpsc::Receiver<(usize, Said)>,
}

/// What each process did in the current flight.
#[derive(Debug, Default, Clone, Copy)]
struct Seen {
    ready: [bool; 3],
    done: [Option<u8>; 3],
    closed: [bool; 3],
}

impl Seen {
    fn over(&self, i: usize) -> bool {
        self.done[i].is_some() || self.closed[i]
    }
}

/// A persistent plant, guidance and monitor flying flights back to back.
pub struct Worker {
    opts: WorkerOptions,
    procs: Option<Procs>,
    /// The number of the last flight ordered (0: none yet).
    flight: u64,
    /// How many times the processes were started (1 + restarts after a failed flight).
    starts: u32,
    timing: FlightTiming,
}

impl Worker {
    /// Starts the three processes (monitor, guidance, plant, each once the one before is up).
    pub fn start(opts: &WorkerOptions) -> Result<Worker, WorkerError> {
        if !(opts.timeout_s.is_finite() && opts.timeout_s > 0.0 && opts.timeout_s <= 3600.0) {
            return Err(WorkerError::Timeout(opts.timeout_s));
        }
        std::fs::create_dir_all(&opts.work_dir)
            .map_err(io_err(format!("creating {}", opts.work_dir.display())))?;
        let mut w = Worker {
            opts: opts.clone(),
            procs: None,
            flight: 0,
            starts: 0,
            timing: FlightTiming::default(),
        };
        w.launch()?;
        Ok(w)
    }

    /// How many times the processes were started (1 + restarts after failed flights).
    pub fn starts(&self) -> u32 {
        self.starts
    }

    /// Where the time of the last flight went.
    pub fn last_timing(&self) -> FlightTiming {
        self.timing
    }

    /// Launches the processes; each answers `ready 0` once its ports are open.
    fn launch(&mut self) -> Result<(), WorkerError> {
        let (tx, rx) = mpsc::channel();
        let mut procs = Procs {
            procs: Vec::new(),
            said: rx,
        };
        for (i, name) in NAMES.iter().enumerate() {
            procs.procs.push(self.spawn(i, name, tx.clone())?);
            let up = wait(
                &procs.said,
                Duration::from_secs_f64(self.opts.timeout_s),
                |s| s.ready[i] || s.closed[i],
            );
            if !up.ready[i] {
                self.procs = Some(procs);
                self.stop();
                return Err(WorkerError::Io {
                    what: format!("starting the worker's {name}"),
                    source: std::io::Error::other(format!(
                        "it did not come up; see {}",
                        self.log(name).display()
                    )),
                });
            }
        }
        self.procs = Some(procs);
        self.starts += 1;
        Ok(())
    }

    fn log(&self, name: &str) -> PathBuf {
        self.opts.work_dir.join(format!("{name}.log"))
    }

    /// Spawns process `i`: stderr appended to its log, stdout read by a thread into `tx`.
    fn spawn(
        &self,
        i: usize,
        name: &str,
        tx: mpsc::Sender<(usize, Said)>,
    ) -> Result<Proc, WorkerError> {
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.log(name))
            .map_err(io_err(format!("opening {}", self.log(name).display())))?;
        let program = self.opts.bin_dir.join(name);
        let mut cmd = Command::new(&program);
        cmd.arg("--worker")
            .arg("--run-id")
            .arg(self.opts.run.as_str())
            .arg("--out")
            .arg(self.opts.work_dir.join(name))
            .arg("--timeout-s")
            .arg(self.opts.timeout_s.to_string());
        if i == MONITOR {
            cmd.arg("--quiet");
        } else {
            cmd.arg("--wake").arg(self.opts.wake);
        }
        cmd.stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::from(log));
        terminate_with_parent(&mut cmd);
        let mut child = cmd
            .spawn()
            .map_err(io_err(format!("starting {}", program.display())))?;
        let stdout = child.stdout.take();
        std::thread::spawn(move || {
            if let Some(out) = stdout {
                for line in BufReader::new(out).lines() {
                    let Ok(line) = line else { break };
                    if let Some(a) = Answer::parse(&line) {
                        let _ = tx.send((i, Said::Answer(a)));
                    }
                }
            }
            let _ = tx.send((i, Said::Closed));
        });
        let stdin = child.stdin.take();
        Ok(Proc { child, stdin })
    }

    /// Sends `order` to process `i`; a broken pipe counts as the process gone.
    fn send(&mut self, i: usize, order: &Order) -> bool {
        let Some(p) = self.procs.as_mut().and_then(|p| p.procs.get_mut(i)) else {
            return false;
        };
        let Some(stdin) = p.stdin.as_mut() else {
            return false;
        };
        writeln!(stdin, "{}", order.to_line())
            .and_then(|()| stdin.flush())
            .is_ok()
    }

    /// Flies one flight; restarts the processes first if the previous flight failed.
    pub fn fly(&mut self, spec: &FlightSpec) -> Result<FlightEnd, WorkerError> {
        let scenario = &spec.scenario;
        scenario
            .validate()
            .map_err(|e| WorkerError::Scenario(shared_types::cli::one_line(&e.to_string())))?;
        prepare_out(&spec.out_dir)?;
        let scenario_file = spec.out_dir.join("scenario.toml");
        std::fs::write(&scenario_file, scenario.to_toml_string())
            .map_err(io_err(format!("writing {}", scenario_file.display())))?;
        if self.procs.is_none() {
            self.launch()?;
        }
        self.flight += 1;
        let order = Order::Flight(FlightOrder {
            n: self.flight,
            clock: spec.clock,
            mode: Some(spec.mode),
            scenario: scenario_file,
            out: spec.out_dir.clone(),
        });
        let seen = self.run_flight(&order);
        let status = flight_status(&seen);
        let t = Instant::now();
        write_cosim_json(&spec.out_dir, &seen, status);
        self.timing.finish += t.elapsed();
        if status != 0 {
            self.stop();
        }
        Ok(FlightEnd {
            status,
            out_dir: spec.out_dir.clone(),
        })
    }

    /// The handshake of one flight; what each process did.
    fn run_flight(&mut self, order: &Order) -> Seen {
        let n = self.flight;
        let timeout = Duration::from_secs_f64(self.opts.timeout_s);
        let mut seen = Seen::default();
        let mut mark = Instant::now();
        self.timing = FlightTiming::default();
        let steps = [
            (MONITOR, MONITOR_WAIT.min(timeout)),
            (GUIDANCE, timeout),
            (PLANT, timeout),
        ];
        for (i, limit) in steps {
            if !self.send(i, order) {
                seen.closed[i] = true;
                return seen;
            }
            seen = self.wait(n, seen, limit, |s| s.ready[i] || s.over(i));
            if !seen.ready[i] {
                return seen;
            }
            if i == GUIDANCE {
                self.timing.setup = mark.elapsed();
                mark = Instant::now();
            }
        }
        // The plant has its own timeouts: it is waited for as long as it lives.
        seen = self.wait(n, seen, Duration::MAX, |s| s.over(PLANT));
        seen = self.wait(n, seen, timeout + FINISH_GRACE, |s| s.over(GUIDANCE));
        self.timing.flight = mark.elapsed();
        mark = Instant::now();
        if self.send(MONITOR, &Order::Finish(n)) {
            seen = self.wait(n, seen, MONITOR_WAIT, |s| s.over(MONITOR));
        }
        self.timing.finish = mark.elapsed();
        seen
    }

    /// Waits up to `limit` for `until`, folding the answers of flight `n` into `seen`.
    fn wait(&self, n: u64, mut seen: Seen, limit: Duration, until: impl Fn(&Seen) -> bool) -> Seen {
        let Some(procs) = self.procs.as_ref() else {
            seen.closed = [true; 3];
            return seen;
        };
        let start = Instant::now();
        while !until(&seen) {
            let left = limit.saturating_sub(start.elapsed());
            if left.is_zero() {
                break;
            }
            match procs.said.recv_timeout(left.min(Duration::from_secs(1))) {
                Ok((i, Said::Answer(Answer::Ready(m)))) if m == n => seen.ready[i] = true,
                Ok((i, Said::Answer(Answer::Done(m, code)))) if m == n => {
                    seen.done[i] = Some(code);
                }
                Ok((i, Said::Closed)) => seen.closed[i] = true,
                Ok(_) | Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    seen.closed = [true; 3];
                }
            }
        }
        seen
    }

    /// Stops the processes: end of stdin (each exits at once when idle), SIGTERM to those
    /// still up after a moment, SIGKILL after [`KILL_GRACE`].
    pub fn stop(&mut self) {
        let Some(mut procs) = self.procs.take() else {
            return;
        };
        for p in &mut procs.procs {
            p.stdin = None;
        }
        let start = Instant::now();
        let mut termed = false;
        loop {
            let alive: Vec<&mut Proc> = procs
                .procs
                .iter_mut()
                .filter_map(|p| matches!(p.child.try_wait(), Ok(None)).then_some(p))
                .collect();
            if alive.is_empty() {
                break;
            }
            let waited = start.elapsed();
            if waited >= KILL_GRACE + Duration::from_millis(300) {
                for p in alive {
                    let _ = p.child.kill();
                    let _ = p.child.wait();
                }
                break;
            }
            if !termed && waited >= Duration::from_millis(300) {
                for p in alive {
                    // SAFETY: kill with a pid of our own live child.
                    unsafe {
                        libc::kill(p.child.id() as libc::pid_t, libc::SIGTERM);
                    }
                }
                termed = true;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = shared_types::service::cleanup_run(&self.opts.run);
    }

    /// The process ids of the running processes (monitor, guidance, plant), for tests.
    pub fn pids(&self) -> Vec<u32> {
        self.procs
            .as_ref()
            .map(|p| p.procs.iter().map(|p| p.child.id()).collect())
            .unwrap_or_default()
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Waits on `said` up to `limit` for `until`, from nothing seen (start-up: `ready 0`).
fn wait(
    said: &mpsc::Receiver<(usize, Said)>,
    limit: Duration,
    until: impl Fn(&Seen) -> bool,
) -> Seen {
    let mut seen = Seen::default();
    let start = Instant::now();
    while !until(&seen) {
        let left = limit.saturating_sub(start.elapsed());
        if left.is_zero() {
            break;
        }
        match said.recv_timeout(left) {
            Ok((i, Said::Answer(Answer::Ready(0)))) => seen.ready[i] = true,
            Ok((i, Said::Closed)) => seen.closed[i] = true,
            Ok(_) => {}
            Err(_) => break,
        }
    }
    seen
}

/// The status `cosim run` would exit with, from what the processes did.
fn flight_status(seen: &Seen) -> u8 {
    let peers_ok = [MONITOR, GUIDANCE].iter().all(|&i| seen.done[i] == Some(0));
    let bad_input = seen.done.contains(&Some(2));
    match seen.done[PLANT] {
        _ if bad_input => 2,
        Some(0) if peers_ok => 0,
        Some(0) => 4,
        Some(3) => 3,
        _ if !seen.ready[PLANT] && seen.done[GUIDANCE] == Some(3) => 3,
        _ => 1,
    }
}

/// What a `cosim run` exit status means (README "Failure behaviour").
pub fn status_meaning(code: u8) -> &'static str {
    match code {
        0 => "flight complete; every process succeeded",
        1 => "flight lost: the plant failed or was stopped, or the launcher could not run it",
        2 => "bad input",
        3 => "flight lost: the first process to fail gave up on a peer (timeout)",
        4 => "flight complete; a guidance or monitor process died on the way",
        130 => "interrupted by SIGINT/SIGTERM; every process wrote its files, marked incomplete",
        _ => "unknown",
    }
}

/// Writes `cosim.json` as `cosim run` does (a worker restarts nothing within a flight: the
/// counts are 0; they live in this record only, see `record.rs`). A failure is a warning: the
/// processes' own records are complete without it.
fn write_cosim_json(dir: &Path, seen: &Seen, status: u8) {
    let restarts: BTreeMap<String, u32> = [("guidance".to_string(), 0), ("monitor".to_string(), 0)]
        .into_iter()
        .collect();
    let processes = NAMES
        .iter()
        .enumerate()
        .map(|(i, name)| ProcessEnding {
            earlier_deaths: Vec::new(),
            ended: match (seen.done[i], seen.closed[i]) {
                (Some(c), _) => format!("exit status {c}"),
                (None, true) => "died".to_string(),
                (None, false) => "stopped by the launcher".to_string(),
            },
            name: (*name).to_string(),
        })
        .collect();
    write_cosim_record(dir, status, None, processes, restarts);
}

/// Writes `cosim.json` of a flight that ended with exit status `status` (its meaning from
/// [`status_meaning`]): the phases of a lone run (`None` for a worker's flight, whose processes
/// outlive it), how each process ended and the restart counts. A failure to write is a
/// warning: the processes' own records are complete without it.
pub fn write_cosim_record(
    dir: &Path,
    status: u8,
    phases: Option<RunPhases>,
    processes: Vec<ProcessEnding>,
    restarts: BTreeMap<String, u32>,
) {
    let record = CosimRecord {
        exit_status: status,
        meaning: status_meaning(status).to_string(),
        phases_s: phases,
        processes,
        restarts,
        schema: CosimRecord::SCHEMA,
    };
    let written = serde_json::to_string_pretty(&record)
        .map_err(std::io::Error::other)
        .and_then(|text| write_atomic(&dir.join("cosim.json"), &(text + "\n")));
    if let Err(e) = written {
        eprintln!("cosim: warning: cannot write cosim.json: {e}");
    }
}

/// Creates the run folder; refuses one that is not empty (two flights never mix).
fn prepare_out(dir: &Path) -> Result<(), WorkerError> {
    if let Ok(mut entries) = std::fs::read_dir(dir) {
        if entries.next().is_some() {
            return Err(WorkerError::OutNotEmpty(dir.to_path_buf()));
        }
        return Ok(());
    }
    std::fs::create_dir_all(dir).map_err(io_err(format!("creating {}", dir.display())))?;
    // A probe: an unwritable folder is found before any process is ordered to use it.
    let probe = dir.join(".write-probe");
    File::create(&probe)
        .and_then(|_| std::fs::remove_file(&probe))
        .map_err(io_err(format!("writing in {}", dir.display())))
}

/// Makes the kernel send SIGTERM to the child when this process dies (even by SIGKILL), so
/// that a killed launcher or worker leaves no orphan spinning on its real-time loop or
/// keeping the run's resources. (`cosim run`'s launcher uses it too.)
pub fn terminate_with_parent(cmd: &mut Command) {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::process::CommandExt;
        // SAFETY: getpid is async-signal-safe.
        let parent = unsafe { libc::getpid() };
        // SAFETY: the closure runs between fork and exec and calls only async-signal-safe
        // functions (prctl, getppid, raise).
        unsafe {
            cmd.pre_exec(move || {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                // The parent died between fork and prctl.
                if libc::getppid() != parent {
                    libc::raise(libc::SIGTERM);
                }
                Ok(())
            });
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = cmd;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statuses_follow_cosim_run() {
        let mut s = Seen {
            ready: [true; 3],
            done: [Some(0); 3],
            closed: [false; 3],
        };
        assert_eq!(flight_status(&s), 0);
        s.done[GUIDANCE] = None;
        s.closed[GUIDANCE] = true;
        assert_eq!(flight_status(&s), 4);
        s.done[PLANT] = Some(3);
        assert_eq!(flight_status(&s), 3);
        s.done[PLANT] = None;
        s.closed[PLANT] = true;
        assert_eq!(flight_status(&s), 1);
        let bad = Seen {
            ready: [true, false, false],
            done: [None, Some(2), None],
            closed: [false; 3],
        };
        assert_eq!(flight_status(&bad), 2);
    }

    #[test]
    fn out_folder_must_be_empty() {
        let d = std::env::temp_dir().join(format!("cosim-worker-out-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        prepare_out(&d.join("a")).unwrap();
        assert!(d.join("a").is_dir());
        std::fs::write(d.join("a/x"), b"").unwrap();
        assert!(matches!(
            prepare_out(&d.join("a")),
            Err(WorkerError::OutNotEmpty(_))
        ));
        std::fs::remove_dir_all(&d).unwrap();
    }
}
