//! What every test that spawns the real binaries needs: unique run ids, a scratch folder
//! that cleans up its runs' iceoryx2 files when dropped (also when the test fails), a child
//! run to its end within a time limit, and the record of a finished child process with its
//! assertions.

use std::fs;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use std::collections::BTreeSet;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use shared_types::service::{RunId, cleanup_run, validate_run_id};

/// The run ids of the live [`Scratch`]es of this process: every integration test runs in one
/// test executable, and two tests that took the same run id at once would share iceoryx2
/// services.
static LIVE_RUNS: Mutex<BTreeSet<String>> = Mutex::new(BTreeSet::new());

/// Numbers the scratch folders of this process, so that no two tests share one.
static NEXT_SCRATCH: AtomicU64 = AtomicU64::new(0);

/// `t<pid>-<tag>`: unique per test process, so test processes that run at once (two worktrees,
/// two users) never share a service.
pub fn run_id(tag: &str) -> RunId {
    validate_run_id(&format!("t{}-{tag}", std::process::id())).expect("a valid run id tag")
}

/// `--run-id <run> --out <out> --clock <clock>`: the flags of one run that every process and
/// `cosim run` take.
pub fn run_flags<'a>(run: &'a RunId, out: &'a Path, clock: &'a str) -> Vec<&'a str> {
    vec!["--run-id", run.as_str(), "--out", p(out), "--clock", clock]
}

/// A path as `&str` for an argument list.
pub fn p(path: &Path) -> &str {
    path.to_str().expect("a UTF-8 path")
}

/// A scratch folder and the run ids used in it: on drop (also when a test fails) the runs'
/// iceoryx2 files are cleaned up and the folder removed. Declare it before the processes of
/// its runs so that they are dropped (killed) first.
pub struct Scratch {
    /// The folder, `<tmp>/it-<pid>-<n>-<tag>` (`n` numbers the folders of the process).
    pub dir: PathBuf,
    runs: Vec<RunId>,
}

impl Scratch {
    /// A fresh, empty folder for `tag`.
    pub fn new(tag: &str) -> Self {
        let n = NEXT_SCRATCH.fetch_add(1, Ordering::Relaxed);
        Scratch {
            dir: empty_dir(&format!("{n}-{tag}")),
            runs: Vec::new(),
        }
    }

    /// A new run id `t<pid>-<tag>`, cleaned up on drop. Panics when another live scratch of
    /// the process holds the same run id: each test needs tags of its own.
    pub fn run(&mut self, tag: &str) -> RunId {
        let r = run_id(tag);
        let fresh = self.runs.contains(&r) || lock_live().insert(r.as_str().to_string());
        assert!(
            fresh,
            "run id {r} is in use by another test of this process: give each test its own tags"
        );
        // A leftover of an earlier, killed test process with the same pid.
        let _ = cleanup_run(&r);
        if !self.runs.contains(&r) {
            self.runs.push(r.clone());
        }
        r
    }

    /// `dir/name`.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// The run ids this scratch has given out.
    pub fn runs(&self) -> &[RunId] {
        &self.runs
    }

    /// Writes a scenario file `name.toml` with `body` and returns its path.
    pub fn scenario(&self, name: &str, body: &str) -> PathBuf {
        let path = self.dir.join(format!("{name}.toml"));
        fs::write(&path, body).expect("writing a scenario file");
        path
    }
}

/// The folder `<tmp>/it-<pid>-<name>`, made empty (a leftover of an earlier test process with
/// the same pid is removed).
fn empty_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("it-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).expect("creating the scratch folder");
    dir
}

fn lock_live() -> std::sync::MutexGuard<'static, BTreeSet<String>> {
    LIVE_RUNS.lock().unwrap_or_else(|e| e.into_inner())
}

impl Drop for Scratch {
    fn drop(&mut self) {
        for r in &self.runs {
            let _ = cleanup_run(r);
        }
        let mut live = lock_live();
        for r in &self.runs {
            live.remove(r.as_str());
        }
        drop(live);
        let _ = fs::remove_dir_all(&self.dir);
    }
}

/// What a finished child did.
#[derive(Debug)]
pub struct Done {
    /// The name it was started under.
    pub name: String,
    /// Its exit status.
    pub status: ExitStatus,
    /// Everything it wrote to stdout.
    pub stdout: String,
    /// Everything it wrote to stderr.
    pub stderr: String,
    /// From start to exit.
    pub took: Duration,
}

impl Done {
    /// Status, time and both outputs, for an assertion message.
    pub fn show(&self) -> String {
        format!(
            "{}: status {:?} after {:.3} s\n--- stdout\n{}\n--- stderr\n{}",
            self.name,
            self.status,
            self.took.as_secs_f64(),
            self.stdout,
            self.stderr
        )
    }
}

impl Done {
    /// Asserts that the child exited with `code`; the message starts with `what` (may be
    /// empty) and shows the whole output.
    pub fn assert_code(&self, code: i32, what: &str) {
        assert_eq!(self.status.code(), Some(code), "{what}\n{}", self.show());
    }

    /// Asserts that the child gave up with a failure exit status (not killed by a signal) and
    /// that its stderr names `who` (the peer it gave up on).
    pub fn assert_gave_up_on(&self, who: &str) {
        assert!(!self.status.success(), "{}", self.show());
        assert!(
            self.status.code().is_some(),
            "killed by a signal: {}",
            self.show()
        );
        self.assert_stderr_has(who, &format!("does not name the {who}"));
    }

    /// Asserts that the child refused to start (exit status 2) with the one line `line` on
    /// stderr.
    pub fn assert_refused_with(&self, line: &str) {
        self.assert_code(2, "");
        assert_eq!(self.stderr.trim_end(), line, "{}", self.show());
    }

    /// Asserts that the child's stderr holds `needle`.
    pub fn assert_stderr_has(&self, needle: &str, what: &str) {
        assert!(
            self.stderr.contains(needle),
            "{what}\nno {needle:?} in the stderr\n{}",
            self.show()
        );
    }
}

/// How long a child that overran its limit has after SIGTERM before SIGKILL (a `cosim` stops
/// its flights and cleans up their iceoryx2 files on SIGTERM).
const TERM_GRACE: Duration = Duration::from_secs(15);

/// Waits for `child` (started at `start`); one still running after `limit` is sent SIGTERM,
/// then after [`TERM_GRACE`] SIGKILL, and the test panics naming `what`.
pub fn wait_within(child: &mut Child, start: Instant, limit: Duration, what: &str) -> ExitStatus {
    loop {
        if let Some(s) = child.try_wait().expect("waiting for a child") {
            return s;
        }
        if start.elapsed() > limit {
            // SAFETY: kill(2) on the pid of our own child, which is not reaped yet.
            unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
            let term = Instant::now();
            while term.elapsed() < TERM_GRACE && matches!(child.try_wait(), Ok(None)) {
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what} still running after {limit:?}: stopped");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Runs `cmd` to its end with its stdout and stderr piped and read as they come (within
/// `limit`, [`wait_within`]); `during` is called once with its pid right after the start.
pub fn run_piped(cmd: &mut Command, name: &str, limit: Duration, during: impl FnOnce(u32)) -> Done {
    cmd.stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let start = Instant::now();
    let mut child = loop {
        match cmd.spawn() {
            Ok(c) => break c,
            // ETXTBSY: a just-written executable still open in a concurrently forked process.
            Err(e) if e.raw_os_error() == Some(26) && start.elapsed() < Duration::from_secs(2) => {
                std::thread::sleep(Duration::from_millis(20));
            }
            Err(e) => panic!("cannot start {name}: {e}"),
        }
    };
    let drain = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut s = String::new();
            let _ = r.read_to_string(&mut s);
            s
        })
    };
    let out = drain(Box::new(child.stdout.take().expect("piped stdout")));
    let err = drain(Box::new(child.stderr.take().expect("piped stderr")));
    during(child.id());
    let status = wait_within(&mut child, start, limit, name);
    Done {
        name: name.to_owned(),
        status,
        stdout: out.join().unwrap_or_default(),
        stderr: err.join().unwrap_or_default(),
        took: start.elapsed(),
    }
}

/// Cleans up the iceoryx2 files of every run whose id starts with one of `prefixes` followed by
/// `-` (a campaign's flights get run ids `<prefix>-...`): the flights clean their own, this
/// catches flights killed half-way.
pub fn cleanup_runs_with_prefixes(prefixes: &[&str]) {
    for folder in ["/dev/shm", "/tmp/iceoryx2"] {
        for e in std::fs::read_dir(folder).into_iter().flatten().flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let Some(rest) = name.strip_prefix("pmpc_") else {
                continue;
            };
            let id = rest.split('_').next().unwrap_or("");
            if prefixes.iter().any(|b| id.starts_with(&format!("{b}-")))
                && let Ok(run) = validate_run_id(id)
            {
                let _ = cleanup_run(&run);
            }
        }
    }
}

/// A campaign test's scratch folder (`<tmp>/it-<pid>-<what>-<tag>`, made empty) and the run-id
/// prefixes of the campaigns flown in it: on drop their iceoryx2 files are cleaned up
/// ([`cleanup_runs_with_prefixes`]; each flight cleans its own, this catches flights killed
/// half-way), then the folder is removed.
pub struct CampaignScratch {
    /// The folder.
    pub dir: PathBuf,
    bases: Vec<String>,
    killed: Vec<u32>,
}

impl CampaignScratch {
    /// An empty scratch folder for test `what`, case `tag`.
    pub fn new(what: &str, tag: &str) -> CampaignScratch {
        CampaignScratch {
            dir: empty_dir(&format!("{what}-{tag}")),
            bases: Vec::new(),
            killed: Vec::new(),
        }
    }

    /// A unique run-id prefix (`t<pid>-<tag>`) for one campaign command.
    pub fn base(&mut self, tag: &str) -> String {
        let b = format!("t{}-{tag}", std::process::id());
        self.bases.push(b.clone());
        b
    }

    /// `dir/name`.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Writes `dir/name` with `text` (a spec, a scenario); its path as a string, for an
    /// argument list.
    pub fn file(&self, name: &str, text: &str) -> String {
        let path = self.dir.join(name);
        fs::write(&path, text).expect("writing a file in the scratch folder");
        p(&path).to_string()
    }

    /// Removes, on drop, the tmpfs flight folders of campaign `pid` (`/dev/shm/
    /// cosim-campaign-<pid>-*`): a campaign killed with SIGKILL leaves them.
    pub fn clean_after_kill(&mut self, pid: u32) {
        self.killed.push(pid);
    }
}

impl Drop for CampaignScratch {
    fn drop(&mut self) {
        let bases: Vec<&str> = self.bases.iter().map(String::as_str).collect();
        cleanup_runs_with_prefixes(&bases);
        for pid in &self.killed {
            let prefix = format!("cosim-campaign-{pid}-");
            for e in fs::read_dir("/dev/shm").into_iter().flatten().flatten() {
                if e.file_name().to_string_lossy().starts_with(&prefix) {
                    let _ = fs::remove_dir_all(e.path());
                }
            }
        }
        let _ = fs::remove_dir_all(&self.dir);
    }
}
