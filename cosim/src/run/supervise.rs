//! Child process supervision: spawn, relay and log the output, wait, and stop what is left.
//!
//! The launcher talks to the processes only through their command lines, their exit codes
//! and the run folder (`docs/design.md` §2).

use std::ffi::OsString;
use std::fs::File;
use std::io::{self, Read, Write};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::batch::progress::{PLAIN_PERIOD, Segment, Segments, Status};
use crate::run::signals;

/// How often the children are polled at the latest: a child's exit wakes the launcher at
/// once ([`Supervisor::nap`]); this bounds how late a signal or a grace's end is acted on
/// where it cannot.
pub const POLL: Duration = Duration::from_millis(20);
/// How often a start-up condition (a readiness file) is looked at: the next process is
/// started at most this late. Short, since a lockstep run's whole start-up takes a few tens
/// of milliseconds, and cheap: one `stat` each time, for the start-up only.
pub const READY_POLL: Duration = Duration::from_millis(1);
/// After SIGTERM, how long a child has before SIGKILL (the processes write their files and
/// exit within about 0.1 s of a SIGTERM; this is the fallback for a stuck one).
pub const KILL_GRACE: Duration = Duration::from_secs(2);
/// After a failure, how long the others have (on top of the peer timeout) to notice and exit.
pub const FAILURE_GRACE: Duration = Duration::from_secs(2);
/// After a child finished well, how long the others have (on top of the peer timeout) to
/// finish too (the monitor writes its files after the last state).
pub const FINISH_GRACE: Duration = Duration::from_secs(5);
/// Exit status of a process that gave up on a peer.
pub const PEER_TIMEOUT: i32 = 3;

/// One process to launch.
#[derive(Debug, Clone)]
pub struct ChildSpec {
    /// Short name: `monitor`, `guidance`, `plant`.
    pub name: &'static str,
    /// Executable.
    pub program: PathBuf,
    /// Arguments.
    pub args: Vec<OsString>,
    /// stdout inherited (the monitor's report); otherwise it is captured with stderr.
    pub inherit_stdout: bool,
    /// The output has a `\r`-redrawn status line (the monitor's): it becomes the launcher's
    /// live [`Status`] (a spinner on a terminal, a line every few seconds elsewhere) instead
    /// of being copied as it is.
    pub status_line: bool,
    /// The output goes to the launcher's terminal too (above the live status); otherwise to
    /// the log only (a campaign flies many flights at once).
    pub echo: bool,
    /// The flight itself (the plant): its end is the flight's end, its failure loses the
    /// flight. The others (guidance, monitor) are peers: the flight goes on without them.
    pub essential: bool,
    /// A peer that fails while the flight is under way is started again, up to this many
    /// times (0: never; `cosim run --restart`).
    pub max_restarts: u32,
}

/// A launched child.
#[derive(Debug)]
struct Running {
    name: &'static str,
    spec: ChildSpec,
    child: std::process::Child,
    log: PathBuf,
    status: Option<ExitStatus>,
    /// Stopped by the launcher after its grace period.
    stopped: bool,
    relays: Vec<JoinHandle<()>>,
    /// Times it was started again after a failure.
    restarts: u32,
    /// How each earlier instance ended (a restarted child's deaths).
    deaths: Vec<String>,
    /// The poll that found the current instance exited (see [`Supervisor::first_failed`]).
    exited_at: Option<u64>,
    /// When that poll found it exited.
    exit_seen: Option<Instant>,
}

/// How a run of children ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Every child exited with status 0.
    Success,
    /// The flight reached its end (the plant succeeded) but a peer died on the way (it may
    /// have been restarted): the plant's files are complete.
    Degraded,
    /// A child failed; `root` is the index of the first failure (the cause; later ones are
    /// usually consequences).
    Failed {
        /// Index of the first child that failed.
        root: usize,
    },
    /// The launcher got this signal.
    Interrupted(i32),
}

/// Whether to launch the next child ([`Supervisor::wait_ready`], [`Supervisor::wait_until`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Gate {
    /// Go on: the file appeared, or the time to wait is over.
    Open,
    /// It did not within the time given.
    TimedOut,
    /// A child failed or the launcher got a signal: launch nothing more.
    Stop,
}

/// The children of one run.
#[derive(Debug, Default)]
pub struct Supervisor {
    children: Vec<Running>,
    /// Children whose exit [`Supervisor::wait_all`] has not looked at yet.
    unseen: Vec<usize>,
    /// The grace the stragglers were given before they were stopped.
    grace: Option<Duration>,
    /// The live status line, above which the children's lines are printed.
    status: Status,
    /// Polls done so far: the clock that orders the children's exits.
    polls: u64,
}

impl Supervisor {
    /// Starts `spec`; its captured output goes to `log`.
    pub fn spawn(&mut self, spec: &ChildSpec, log: &Path) -> io::Result<()> {
        let (child, relays) = start(spec, File::create(log)?, &self.status)?;
        self.children.push(Running {
            name: spec.name,
            spec: spec.clone(),
            child,
            log: log.to_path_buf(),
            status: None,
            stopped: false,
            relays,
            restarts: 0,
            deaths: Vec::new(),
            exited_at: None,
            exit_seen: None,
        });
        Ok(())
    }

    /// Starts child `i` again (its log appended to), after a failure.
    fn respawn(&mut self, i: usize) -> io::Result<()> {
        let c = &mut self.children[i];
        let log = std::fs::OpenOptions::new().append(true).open(&c.log)?;
        let (child, relays) = start(&c.spec, log, &self.status)?;
        c.child = child;
        c.relays.extend(relays);
        c.status = None;
        c.exited_at = None;
        c.exit_seen = None;
        c.restarts += 1;
        Ok(())
    }

    /// Restarts per child name, for the run's records.
    pub fn restarts(&self) -> Vec<(&'static str, u32)> {
        self.children.iter().map(|c| (c.name, c.restarts)).collect()
    }

    /// How each child ended, in words, with its earlier deaths (for `cosim.json`).
    pub fn endings(&self) -> Vec<(&'static str, Vec<String>, String)> {
        (0..self.children.len())
            .map(|i| {
                let c = &self.children[i];
                (c.name, c.deaths.clone(), self.describe(i))
            })
            .collect()
    }
}

/// Spawns one child of `spec`, its captured output relayed into `log`.
fn start(
    spec: &ChildSpec,
    log: File,
    status: &Status,
) -> io::Result<(std::process::Child, Vec<JoinHandle<()>>)> {
    {
        let mut cmd = Command::new(&spec.program);
        cmd.args(&spec.args).stdin(Stdio::null());
        let file = Arc::new(Mutex::new(log));
        cmd.stderr(Stdio::piped());
        if !spec.inherit_stdout {
            cmd.stdout(Stdio::piped());
        }
        signals::terminate_with_parent(&mut cmd);
        let mut child = cmd.spawn()?;
        let (has_status, echo) = (spec.status_line, spec.echo);
        let mut relays = Vec::new();
        if let Some(err) = child.stderr.take() {
            let (file, status) = (Arc::clone(&file), status.clone());
            relays.push(std::thread::spawn(move || {
                relay(err, &file, &status, has_status, echo);
            }));
        }
        if let Some(out) = child.stdout.take() {
            let status = status.clone();
            relays.push(std::thread::spawn(move || {
                relay(out, &file, &status, has_status, echo);
            }));
        }
        Ok((child, relays))
    }
}

impl Supervisor {
    /// Collects exit statuses (the new ones also into `unseen`).
    fn poll(&mut self) {
        self.polls += 1;
        for (i, c) in self.children.iter_mut().enumerate() {
            if c.status.is_some() {
                continue;
            }
            match c.child.try_wait() {
                Ok(Some(status)) => {
                    c.status = Some(status);
                    c.exited_at = Some(self.polls);
                    c.exit_seen = Some(Instant::now());
                    self.unseen.push(i);
                }
                Ok(None) => {}
                Err(e) => {
                    eprintln!("cosim: cannot wait for {}: {e}", c.name);
                }
            }
        }
    }

    /// Sleeps for at most `timeout`, woken as soon as a live child exits (a pidfd per child,
    /// polled together) or a signal arrives: the launcher sees a process end when it ends,
    /// not at its next poll. Where a pidfd cannot be had (a kernel before 5.3), a plain
    /// sleep.
    fn nap(&self, timeout: Duration) {
        let fds: Vec<OwnedFd> = self
            .children
            .iter()
            .filter(|c| c.status.is_none())
            .filter_map(|c| pidfd(c.child.id()))
            .collect();
        if fds.is_empty() {
            std::thread::sleep(timeout);
            return;
        }
        let mut polled: Vec<libc::pollfd> = fds
            .iter()
            .map(|f| libc::pollfd {
                fd: f.as_raw_fd(),
                events: libc::POLLIN,
                revents: 0,
            })
            .collect();
        let ms = libc::c_int::try_from(timeout.as_millis()).unwrap_or(libc::c_int::MAX);
        let n = libc::nfds_t::try_from(polled.len()).unwrap_or(libc::nfds_t::MAX);
        // SAFETY: `polled` holds `n` initialised pollfd entries for the whole call; their
        // descriptors stay open (`fds`) until it returns.
        let rc = unsafe { libc::poll(polled.as_mut_ptr(), n, ms) };
        if rc < 0 && io::Error::last_os_error().kind() != io::ErrorKind::Interrupted {
            std::thread::sleep(timeout);
        }
    }

    /// How many children were started.
    pub fn launched(&self) -> usize {
        self.children.len()
    }

    /// When the launcher saw child `i` exit (`None` while it runs, or when it was reaped
    /// after being stopped).
    pub fn exit_seen(&self, i: usize) -> Option<Instant> {
        self.children.get(i)?.exit_seen
    }

    /// How child `i` ended, in words, once it has exited (`None` while it runs).
    pub fn exit_of(&self, i: usize) -> Option<String> {
        self.children.get(i)?.status.map(describe_status)
    }

    /// The child whose failure came first in time, if any: the root cause (the later ones
    /// are usually its consequences). Exits found by the same poll are ordered by what they
    /// say: a failure of its own before a peer timeout (status 3: that process gave up on
    /// another) before a child the launcher stopped; then by launch order.
    pub fn first_failed(&self) -> Option<usize> {
        (0..self.children.len())
            .filter(|&i| self.children[i].status.is_some_and(|s| !s.success()))
            .min_by_key(|&i| {
                let c = &self.children[i];
                let consequence = match c.status.and_then(|s| s.code()) {
                    _ if c.stopped => 2,
                    Some(PEER_TIMEOUT) => 1,
                    _ => 0,
                };
                (c.exited_at.unwrap_or(u64::MAX), consequence, i)
            })
    }

    fn any_failed(&self) -> bool {
        self.children
            .iter()
            .any(|c| c.status.is_some_and(|s| !s.success()))
    }

    fn any_alive(&self) -> bool {
        self.children.iter().any(|c| c.status.is_none())
    }

    /// Waits until `file` exists, for at most `timeout`; stops early when a child fails or a
    /// signal arrives.
    pub fn wait_ready(&mut self, file: &Path, timeout: Duration) -> Gate {
        self.wait_until(timeout, |_| file.exists())
    }

    /// Waits until `ready` holds (asked after each poll of the children, every
    /// [`READY_POLL`]), for at most `timeout`; stops early when a child fails or a signal
    /// arrives.
    pub fn wait_until(
        &mut self,
        timeout: Duration,
        mut ready: impl FnMut(&Supervisor) -> bool,
    ) -> Gate {
        let start = Instant::now();
        loop {
            self.poll();
            if signals::received().is_some() || self.any_failed() {
                return Gate::Stop;
            }
            if ready(self) {
                return Gate::Open;
            }
            if start.elapsed() >= timeout {
                return Gate::TimedOut;
            }
            std::thread::sleep(READY_POLL);
        }
    }

    /// Waits for every child and supervises the flight. The plant (the essential child) is the
    /// flight: when it succeeds the others get `timeout` plus [`FINISH_GRACE`] to finish too;
    /// when it fails the flight is lost and they get `timeout` plus [`FAILURE_GRACE`] to notice.
    /// A peer (guidance, monitor) that fails while the plant flies is started again while it
    /// has restarts left, and otherwise the flight goes on without it. A bad-input exit (2)
    /// stops everything at once. Stragglers are stopped after their grace. A SIGINT/SIGTERM to
    /// the launcher stops every child at once (each writes its files, marked incomplete).
    pub fn wait_all(&mut self, timeout: Duration) -> Verdict {
        let mut root: Option<usize> = None;
        let mut deadline: Option<(Instant, Duration)> = None;
        let mut degraded = false;
        loop {
            if let Some(sig) = signals::received() {
                self.stop_all();
                return Verdict::Interrupted(sig);
            }
            self.poll();
            let exited = std::mem::take(&mut self.unseen);
            let now = Instant::now();
            let flying = self
                .children
                .iter()
                .any(|c| c.spec.essential && c.status.is_none());
            for i in exited {
                let Some(status) = self.children[i].status else {
                    continue;
                };
                let c = &self.children[i];
                if status.code() == Some(2) {
                    // Bad input (a second live process for the run id, an unusable folder):
                    // nothing to wait for.
                    root = root.or(Some(i));
                    deadline = Some((now, Duration::ZERO));
                    continue;
                }
                if c.spec.essential {
                    let grace = if status.success() {
                        timeout + FINISH_GRACE
                    } else {
                        root = root.or(Some(i));
                        timeout + FAILURE_GRACE
                    };
                    if deadline.is_none_or(|(d, _)| now + grace < d) {
                        deadline = Some((now + grace, grace));
                    }
                    continue;
                }
                if status.success() {
                    continue;
                }
                degraded = true;
                let how = describe_status(status);
                if flying && c.restarts < c.spec.max_restarts {
                    let (name, n, max) = (c.name, c.restarts + 1, c.spec.max_restarts);
                    self.children[i].deaths.push(how.clone());
                    eprintln!("cosim: {name} {how}; restarting it ({n} of at most {max})");
                    if let Err(e) = self.respawn(i) {
                        eprintln!(
                            "cosim: cannot restart {name}: {e}; the flight goes on without it"
                        );
                    }
                } else if flying {
                    eprintln!(
                        "cosim: {} {how}; the flight goes on without it{}",
                        c.name,
                        if c.spec.max_restarts > 0 {
                            " (no restart left)"
                        } else {
                            ""
                        }
                    );
                }
            }
            if !self.any_alive() {
                break;
            }
            if let Some((d, grace)) = deadline
                && now >= d
            {
                let stuck: Vec<usize> = (0..self.children.len())
                    .filter(|&i| self.children[i].status.is_none())
                    .collect();
                if !stuck.is_empty() {
                    self.grace = Some(grace);
                    self.stop_all();
                    degraded = true;
                }
                break;
            }
            self.nap(POLL);
        }
        match root {
            // The flight is lost: its cause is the earliest failure, which may be a peer's
            // (a guidance that died before its first command leaves the plant nothing to fly).
            Some(root) => Verdict::Failed {
                root: self.first_failed().unwrap_or(root),
            },
            None if degraded => Verdict::Degraded,
            None => Verdict::Success,
        }
    }

    /// What went wrong with the peers of a flight that reached its end, one line each.
    pub fn report_degraded(&self) {
        for (i, c) in self.children.iter().enumerate() {
            for d in &c.deaths {
                eprintln!("cosim: {} {d} during the flight; restarted", c.name);
            }
            if !c.status.is_some_and(|s| s.success()) {
                eprintln!("cosim: {}: {}", c.name, self.describe(i));
                for line in log_tail(&c.log, 3) {
                    eprintln!("  | {line}");
                }
            }
        }
    }

    /// SIGTERM to every live child, SIGKILL after [`KILL_GRACE`] to those still alive.
    pub fn stop_all(&mut self) {
        let mut any = false;
        for c in self.children.iter_mut().filter(|c| c.status.is_none()) {
            c.stopped = true;
            signals::terminate(c.child.id());
            any = true;
        }
        if !any {
            return;
        }
        let start = Instant::now();
        while self.any_alive() && start.elapsed() < KILL_GRACE {
            self.nap(POLL);
            self.poll();
        }
        for c in self.children.iter_mut().filter(|c| c.status.is_none()) {
            let _ = c.child.kill();
            match c.child.wait() {
                Ok(s) => c.status = Some(s),
                Err(e) => eprintln!("cosim: cannot reap {}: {e}", c.name),
            }
        }
    }

    /// Stops whatever is alive and waits for the output relays to drain.
    pub fn finish(&mut self) {
        self.stop_all();
        for c in &mut self.children {
            for h in c.relays.drain(..) {
                let _ = h.join();
            }
        }
        self.status.clear();
    }

    /// The exit code of the launcher for a failed run: 2 when the first failure was bad
    /// input, [`PEER_TIMEOUT`] when it was the plant's peer timeout, otherwise 1. A peer
    /// (guidance, monitor) that failed first lost the flight, whether it gave up on the plant
    /// (3) or failed on its own (1): 1.
    pub fn failure_code(&self, root: usize) -> u8 {
        let c = &self.children[root];
        match c.status.and_then(|s| s.code()) {
            _ if c.stopped => 1,
            Some(2) => 2,
            Some(PEER_TIMEOUT) if c.spec.essential => PEER_TIMEOUT as u8,
            _ => 1,
        }
    }

    /// Prints which children failed and how, with the last lines of the first failure's log.
    pub fn report_failure(&self, root: usize) {
        let first = &self.children[root];
        eprintln!("cosim: {} failed: {}", first.name, self.describe(root));
        let tail = log_tail(&first.log, 12);
        if tail.is_empty() {
            eprintln!(
                "cosim: {} wrote nothing to {}",
                first.name,
                first.log.display()
            );
        } else {
            eprintln!("cosim: last lines of {}:", first.log.display());
            for line in tail {
                eprintln!("  | {line}");
            }
        }
        for (i, c) in self.children.iter().enumerate() {
            if i != root && !c.status.is_some_and(|s| s.success()) {
                eprintln!("cosim: {} also failed: {}", c.name, self.describe(i));
            }
        }
    }

    /// How child `i` ended, in words.
    fn describe(&self, i: usize) -> String {
        let c = &self.children[i];
        let status = c
            .status
            .map_or("still running".to_string(), describe_status);
        match (c.stopped, self.grace) {
            (true, Some(grace)) => format!(
                "did not exit within {:.1} s of its peer's exit; stopped by the launcher ({status})",
                grace.as_secs_f64()
            ),
            (true, None) => format!("stopped by the launcher ({status})"),
            (false, _) => status,
        }
    }
}

impl Drop for Supervisor {
    fn drop(&mut self) {
        self.finish();
    }
}

/// A pidfd of child `pid` (readable once it has exited), `None` where the kernel has none.
/// The child is not reaped before its exit is seen by [`Supervisor::poll`], so `pid` is still
/// this child's.
fn pidfd(pid: u32) -> Option<OwnedFd> {
    let pid = libc::pid_t::try_from(pid).ok()?;
    // SAFETY: pidfd_open takes a pid and flags and returns a new descriptor or -1.
    let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid, 0) };
    let fd = libc::c_int::try_from(fd).ok().filter(|&fd| fd >= 0)?;
    // SAFETY: `fd` was just opened by pidfd_open and is owned by nothing else.
    Some(unsafe { OwnedFd::from_raw_fd(fd) })
}

/// An exit status in words.
pub fn describe_status(s: ExitStatus) -> String {
    match (s.code(), s.signal()) {
        (Some(0), _) => "exit status 0".to_string(),
        (Some(2), _) => "exit status 2 (bad input)".to_string(),
        (Some(PEER_TIMEOUT), _) => "exit status 3 (a peer is gone: timeout)".to_string(),
        (Some(c), _) => format!("exit status {c}"),
        (None, Some(sig)) => format!(
            "killed by {} (signal {sig}){}",
            signals::name(sig),
            if s.core_dumped() { ", core dumped" } else { "" }
        ),
        (None, None) => format!("{s}"),
    }
}

/// The last `n` non-empty lines of a log (a `\r` ends a line too: status lines).
pub fn log_tail(path: &Path, n: usize) -> Vec<String> {
    let Ok(bytes) = std::fs::read(path) else {
        return Vec::new();
    };
    let text = String::from_utf8_lossy(&bytes);
    let lines: Vec<&str> = text
        .split(['\n', '\r'])
        .map(str::trim_end)
        .filter(|l| !l.is_empty())
        .collect();
    lines[lines.len().saturating_sub(n)..]
        .iter()
        .map(|l| l.to_string())
        .collect()
}

/// Copies a child's output, line by line, to the log file and with `echo` to the launcher's
/// stderr (above the live `status`) until end-of-file; a `\r`-redrawn status of a child that `has_status`
/// becomes the live status and goes, every
/// [`PLAIN_PERIOD`], to the log (no `\r` reaches either). Write errors are ignored: the pipe
/// is drained whatever happens, so the child never blocks.
fn relay(mut src: impl Read, log: &Mutex<File>, status: &Status, has_status: bool, echo: bool) {
    let to_log = |text: &str| {
        if let Ok(mut f) = log.lock() {
            let _ = writeln!(f, "{text}");
        }
    };
    let mut logged: Option<Instant> = None;
    let mut emit = |seg: Segment| match seg {
        Segment::Status(text) if has_status => {
            if echo {
                status.update(&text);
            }
            if logged.is_none_or(|t| t.elapsed() >= PLAIN_PERIOD) {
                logged = Some(Instant::now());
                to_log(&text);
            }
        }
        Segment::FinalStatus(text) if has_status => {
            if echo {
                status.finish(&text);
            }
            logged = None;
            to_log(&text);
        }
        Segment::Line(text) | Segment::Status(text) | Segment::FinalStatus(text) => {
            if echo {
                status.println(&text);
            }
            to_log(&text);
        }
    };
    let mut segments = Segments::default();
    let mut buf = [0u8; 4096];
    loop {
        match src.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => segments.feed(&buf[..n]).into_iter().for_each(&mut emit),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(_) => break,
        }
    }
    segments.end().into_iter().for_each(emit);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("cosim-launch-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn sh(name: &'static str, script: &str) -> ChildSpec {
        ChildSpec {
            name,
            program: PathBuf::from("/bin/sh"),
            args: vec!["-c".into(), script.into()],
            inherit_stdout: false,
            status_line: false,
            echo: true,
            essential: true,
            max_restarts: 0,
        }
    }

    /// A supervisor running `/bin/sh -c script` for each `(name, script)`, logged to
    /// `d/<name>.log`.
    fn supervise(d: &Path, children: &[(&'static str, &str)]) -> Supervisor {
        let mut s = Supervisor::default();
        for &(name, script) in children {
            s.spawn(&sh(name, script), &d.join(format!("{name}.log")))
                .unwrap();
        }
        s
    }

    #[test]
    fn tail_splits_lines_and_status_updates() {
        let d = temp_dir("tail");
        let p = d.join("x.log");
        std::fs::write(&p, b"a\nb\r\n\rstatus 1\rstatus 2\nlast").unwrap();
        assert_eq!(log_tail(&p, 3), ["status 1", "status 2", "last"]);
        assert_eq!(log_tail(&p, 10).len(), 5);
        assert!(log_tail(&d.join("none.log"), 3).is_empty());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn all_succeed_and_output_is_logged() {
        let d = temp_dir("ok");
        let mut s = supervise(&d, &[("a", "echo out; echo err >&2"), ("b", "sleep 0.1")]);
        assert_eq!(s.wait_all(Duration::from_secs(5)), Verdict::Success);
        s.finish();
        let log = std::fs::read_to_string(d.join("a.log")).unwrap();
        assert!(log.contains("out\n") && log.contains("err\n"), "{log:?}");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_status_line_reaches_the_log_without_carriage_returns() {
        let d = temp_dir("status");
        let mut s = Supervisor::default();
        let mut spec = sh("m", r"printf 'up\n\rt 1  \rt 2  \rt 3  \nbye\n' >&2");
        spec.status_line = true;
        s.spawn(&spec, &d.join("m.log")).unwrap();
        assert_eq!(s.wait_all(Duration::from_secs(5)), Verdict::Success);
        s.finish();
        // The first status and the last one are logged; "t 2" comes within PLAIN_PERIOD of
        // "t 1" and is left out.
        let log = std::fs::read_to_string(d.join("m.log")).unwrap();
        assert_eq!(log, "up\nt 1\nt 3\nbye\n");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn first_failure_is_the_root_and_stragglers_are_stopped() {
        let d = temp_dir("fail");
        let mut s = supervise(
            &d,
            &[("hang", "exec sleep 100"), ("bad", "echo boom >&2; exit 7")],
        );
        let start = Instant::now();
        let v = s.wait_all(Duration::from_millis(100));
        assert_eq!(v, Verdict::Failed { root: 1 });
        assert_eq!(s.failure_code(1), 1);
        // 0.1 s timeout + 2 s grace, then SIGTERM ends `sleep` at once.
        let took = start.elapsed();
        assert!(
            took >= Duration::from_millis(2100) && took < Duration::from_secs(5),
            "{took:?}"
        );
        assert!(s.children[0].stopped);
        assert_eq!(s.children[0].status.unwrap().signal(), Some(libc::SIGTERM));
        s.finish();
        assert_eq!(log_tail(&d.join("bad.log"), 5), ["boom"]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn the_root_is_the_earliest_failure_not_the_first_launched() {
        let d = temp_dir("early");
        // A monitor and a plant that give up on a peer (3) after a guidance that was killed
        // before anything else failed: the guidance is the cause, and the status is 1.
        let mut s = Supervisor::default();
        let mut spawn = |name: &'static str, script: &str, essential: bool| {
            let mut spec = sh(name, script);
            spec.essential = essential;
            s.spawn(&spec, &d.join(format!("{name}.log"))).unwrap();
        };
        spawn("monitor", "sleep 0.4; exit 3", false);
        spawn("guidance", "kill -KILL $$", false);
        spawn("plant", "sleep 0.2; exit 3", true);
        assert_eq!(
            s.wait_all(Duration::from_secs(5)),
            Verdict::Failed { root: 1 }
        );
        assert_eq!(s.failure_code(1), 1);
        assert_eq!(s.first_failed(), Some(1));
        s.finish();
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_peer_timeout_gives_status_3_unless_something_else_failed_first() {
        let d = temp_dir("t3");
        let mut s = supervise(&d, &[("a", "exit 3"), ("b", "sleep 0.3; exit 3")]);
        assert_eq!(
            s.wait_all(Duration::from_secs(5)),
            Verdict::Failed { root: 0 }
        );
        assert_eq!(s.failure_code(0), 3);
        s.finish();

        let mut s = supervise(&d, &[("a", "kill -SEGV $$"), ("b", "sleep 0.3; exit 3")]);
        assert_eq!(
            s.wait_all(Duration::from_secs(5)),
            Verdict::Failed { root: 0 }
        );
        assert_eq!(s.failure_code(0), 1);
        assert!(describe_status(s.children[0].status.unwrap()).contains("SIGSEGV"));
        s.finish();
        std::fs::remove_dir_all(&d).unwrap();
    }
}
