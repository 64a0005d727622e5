//! A workspace binary started by hand, its stdout and stderr in files of a scratch folder (no
//! pipe can fill up and block it), killed with SIGKILL and reaped on drop if it still runs.

use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use crate::bins::bin;
use crate::scratch::Done;

/// Children started so far by this test process (their output files are numbered).
static SPAWNED: AtomicUsize = AtomicUsize::new(0);

/// A running child process.
pub struct Proc {
    /// The name it was started under.
    pub name: String,
    args: Vec<String>,
    child: Child,
    out: PathBuf,
    err: PathBuf,
    start: Instant,
    done: Option<ExitStatus>,
}

impl Proc {
    /// Starts binary `exe` (a workspace binary, see [`bin`]) with `args`, named `name`; its
    /// output files go to `dir` (`.<name>-<n>.stdout`, `.stderr`).
    pub fn spawn(exe: &str, name: &str, args: &[&str], dir: &Path) -> Proc {
        let exe = bin(exe);
        let n = SPAWNED.fetch_add(1, Ordering::Relaxed);
        let out = dir.join(format!(".{name}-{n}.stdout"));
        let err = dir.join(format!(".{name}-{n}.stderr"));
        let mut cmd = Command::new(&exe);
        cmd.args(args)
            .stdin(Stdio::null())
            .stdout(File::create(&out).expect("creating a stdout file"))
            .stderr(File::create(&err).expect("creating a stderr file"));
        let start = Instant::now();
        let child = loop {
            match cmd.spawn() {
                Ok(c) => break c,
                // ETXTBSY: an executable still open for writing in a concurrently forked
                // process.
                Err(e)
                    if e.raw_os_error() == Some(26) && start.elapsed() < Duration::from_secs(2) =>
                {
                    std::thread::sleep(Duration::from_millis(20));
                }
                Err(e) => panic!("cannot start {}: {e}", exe.display()),
            }
        };
        Proc {
            name: name.to_owned(),
            args: args.iter().map(|s| s.to_string()).collect(),
            child,
            out,
            err,
            start,
            done: None,
        }
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// SIGKILL (if it still runs) and reap.
    pub fn kill9(&mut self) {
        if self.done.is_none() {
            let _ = self.child.kill();
            self.done = self.child.wait().ok();
        }
    }

    /// Kills it (if it still runs) and returns what it did.
    pub fn stop(&mut self) -> Done {
        self.kill9();
        self.collect()
    }

    /// Whether it is still running.
    pub fn running(&mut self) -> bool {
        if self.done.is_none() {
            self.done = self.child.try_wait().ok().flatten();
        }
        self.done.is_none()
    }

    /// The stderr written so far.
    pub fn stderr_now(&self) -> String {
        fs::read_to_string(&self.err).unwrap_or_default()
    }

    /// Waits for the exit; kills it and panics (with its output) after `limit`.
    pub fn wait(&mut self, limit: Duration) -> Done {
        self.wait_or(limit, String::new)
    }

    /// [`Proc::wait`], adding `diagnose()` (called after the kill) to the panic message.
    pub fn wait_or(&mut self, limit: Duration, diagnose: impl FnOnce() -> String) -> Done {
        while self.running() {
            if self.start.elapsed() > limit {
                // Where each process of the tree waits, read before the kill: a hang that
                // shows once in many runs must say where it hung the first time.
                let where_ = hang_report(self.pid());
                let done = self.stop();
                panic!(
                    "{} {:?} still running after {limit:?}: killed\n{}\n{}\n{where_}",
                    self.name,
                    self.args,
                    done.show(),
                    diagnose()
                );
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        self.collect()
    }

    /// What it did, once it has exited (`done` set).
    fn collect(&mut self) -> Done {
        let status = match self.done {
            Some(s) => s,
            None => {
                let s = self.child.wait().expect("reaping a child");
                self.done = Some(s);
                s
            }
        };
        Done {
            name: self.name.clone(),
            status,
            stdout: fs::read_to_string(&self.out).unwrap_or_default(),
            stderr: fs::read_to_string(&self.err).unwrap_or_default(),
            took: self.start.elapsed(),
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill9();
    }
}

/// The parent of process `pid`, from `/proc/<pid>/stat` (the field after the command name,
/// which may hold spaces and parentheses, and the state).
fn parent_of(pid: u32) -> Option<u32> {
    let stat = fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let after = &stat[stat.rfind(')')? + 1..];
    after.split_whitespace().nth(1)?.parse().ok()
}

/// `root` and its descendants, parents before children.
fn process_tree(root: u32) -> Vec<u32> {
    let all: Vec<(u32, u32)> = fs::read_dir("/proc")
        .map(|d| {
            d.filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok())
                .filter_map(|pid| Some((pid, parent_of(pid)?)))
                .collect()
        })
        .unwrap_or_default();
    let mut tree = vec![root];
    let mut i = 0;
    while i < tree.len() {
        let parent = tree[i];
        tree.extend(all.iter().filter(|&&(_, pp)| pp == parent).map(|&(p, _)| p));
        i += 1;
    }
    tree
}

/// Where each process of the tree under `root` waits: its command line, and per thread the
/// kernel wait channel and system call (`/proc`), then a backtrace of every thread when
/// `gdb` is on the machine (at most 20 s per process).
fn hang_report(root: u32) -> String {
    let read = |path: String| {
        fs::read_to_string(path)
            .unwrap_or_default()
            .replace('\0', " ")
            .trim()
            .to_owned()
    };
    let mut out = String::from("--- where the processes wait\n");
    for pid in process_tree(root) {
        out += &format!("pid {pid}: {}\n", read(format!("/proc/{pid}/cmdline")));
        let tasks = fs::read_dir(format!("/proc/{pid}/task"))
            .map(|d| d.filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok()))
            .into_iter()
            .flatten();
        for tid in tasks {
            let wchan = read(format!("/proc/{pid}/task/{tid}/wchan"));
            let syscall = read(format!("/proc/{pid}/task/{tid}/syscall"));
            let call = syscall.split_whitespace().next().unwrap_or("?");
            out += &format!("  thread {tid}: wchan {wchan}, syscall {call}\n");
        }
        let bt = Command::new("timeout")
            .args(["20", "gdb", "-nx", "-batch", "-p", &pid.to_string()])
            .args(["-ex", "thread apply all bt 25"])
            .stdin(Stdio::null())
            .output();
        if let Ok(bt) = bt {
            let text = String::from_utf8_lossy(&bt.stdout);
            for line in text
                .lines()
                .filter(|l| l.starts_with('#') || l.starts_with("Thread "))
                .take(120)
            {
                out += &format!("  {line}\n");
            }
        }
    }
    out
}
