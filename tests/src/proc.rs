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
                let done = self.stop();
                panic!(
                    "{} {:?} still running after {limit:?}: killed\n{}\n{}",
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
