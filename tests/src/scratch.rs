//! What every test that spawns the real binaries needs: unique run ids, a scratch folder
//! that cleans up its runs' iceoryx2 files when dropped (also when the test fails), and the
//! record of a finished child process.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::ExitStatus;
use std::time::Duration;

use shared_types::service::{RunId, cleanup_run, validate_run_id};

/// `t<pid>-<tag>`: unique per test process, so parallel test binaries never share a service.
pub fn run_id(tag: &str) -> RunId {
    validate_run_id(&format!("t{}-{tag}", std::process::id())).expect("a valid run id tag")
}

/// A path as `&str` for an argument list.
pub fn p(path: &Path) -> &str {
    path.to_str().expect("a UTF-8 path")
}

/// A scratch folder and the run ids used in it: on drop (also when a test fails) the runs'
/// iceoryx2 files are cleaned up and the folder removed. Declare it before the processes of
/// its runs so that they are dropped (killed) first.
pub struct Scratch {
    /// The folder, `<tmp>/it-<pid>-<tag>`.
    pub dir: PathBuf,
    runs: Vec<RunId>,
}

impl Scratch {
    /// A fresh, empty folder for `tag` (unique within the test binary).
    pub fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("it-{}-{tag}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).expect("creating the scratch folder");
        Scratch {
            dir,
            runs: Vec::new(),
        }
    }

    /// A new run id `t<pid>-<tag>`, cleaned up on drop.
    pub fn run(&mut self, tag: &str) -> RunId {
        let r = run_id(tag);
        // A leftover of an earlier, killed test process with the same pid.
        let _ = cleanup_run(&r);
        self.runs.push(r.clone());
        r
    }

    /// `dir/name`.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Writes a scenario file `name.toml` with `body` and returns its path.
    pub fn scenario(&self, name: &str, body: &str) -> PathBuf {
        let path = self.dir.join(format!("{name}.toml"));
        fs::write(&path, body).expect("writing a scenario file");
        path
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        for r in &self.runs {
            let _ = cleanup_run(r);
        }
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
