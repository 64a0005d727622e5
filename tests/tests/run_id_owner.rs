//! A run id whose files in `/dev/shm` belong to another user is refused by `cosim run` before
//! it starts anything: exit status 2, one line naming the run id, the owner and what to do,
//! and no output folder.
//!
//! Needs root (to give a file to `nobody`, uid 65534); as another user the test prints that
//! it was skipped and passes.

use std::fs;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

use shared_types::service::SHM_DIR;
use tests::bins::bin;
use tests::scratch::{Scratch, run_flags, run_piped};

/// `nobody` / `nogroup` on Debian and Ubuntu.
const NOBODY: u32 = 65534;

const LIMIT: Duration = Duration::from_secs(60);

fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() == 0 }
}

/// Removes the file when dropped, also when the test fails.
struct Remove<'a>(&'a Path);

impl Drop for Remove<'_> {
    fn drop(&mut self) {
        let _ = fs::remove_file(self.0);
    }
}

#[test]
fn a_run_id_whose_shared_memory_belongs_to_another_user_is_refused_before_the_start() {
    let _slot = tests::cpu::lockstep_slot();
    if !is_root() {
        println!("skipped: needs root to give a file to nobody (uid {NOBODY})");
        return;
    }
    let mut s = Scratch::new("runidowner");
    let run = s.run("foreign");
    // Another user's segment of the run: the name is all that `cosim run` may look at.
    let theirs = Path::new(SHM_DIR).join(format!("{}probe", run.prefix()));
    fs::write(&theirs, "").unwrap();
    let _remove = Remove(&theirs);
    std::os::unix::fs::chown(&theirs, Some(NOBODY), Some(NOBODY)).unwrap();
    let out = s.path("out");
    let mut args = vec!["run", "--no-plots", "--quiet"];
    args.extend(run_flags(&run, &out, "lockstep"));
    let d = run_piped(
        Command::new(bin("cosim")).args(&args),
        "cosim run",
        LIMIT,
        |_| {},
    );
    d.assert_refused_with(&format!(
        "cosim: --run-id: run {run} belongs to another user: user nobody (uid {NOBODY}) owns its files in /dev/shm (e.g. {}); pick another run id, or ask that user to end the run",
        theirs.display()
    ));
    assert!(!out.exists(), "{} was created\n{}", out.display(), d.show());
    // Nothing of the run was started: the only file of the run is the other user's.
    let files: Vec<_> = fs::read_dir(SHM_DIR)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&run.prefix()))
        .map(|e| e.path())
        .collect();
    assert_eq!(files, vec![theirs.clone()], "{}", d.show());
}
