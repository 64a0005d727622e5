//! The machine's cores as a test resource, one gate for the whole suite: lockstep and other
//! CPU-heavy tests take it shared, real-time tests exclusively, because a lockstep burst uses
//! every core flat out and would make a real-time flight miss its deadlines.
//!
//! The gate holds within a test executable (cargo runs the tests of one in parallel) and
//! across executables and worktrees on the machine (a runner that starts several test
//! executables at once, or two `cargo test` runs side by side): an in-process lock, which
//! lets a waiting real-time test in before later lockstep tests, then an `flock(2)` on one
//! file in the temporary folder, shared or exclusive alike. Both are released when the slot
//! is dropped (also when the test panics); a crashed test process releases its `flock` with
//! its file descriptor.

use std::fs::{File, OpenOptions};
use std::os::unix::fs::OpenOptionsExt;
use std::os::unix::io::AsRawFd;
use std::path::{Path, PathBuf};
use std::sync::{RwLock, RwLockReadGuard, RwLockWriteGuard};

static CPU: RwLock<()> = RwLock::new(());

/// The file every test process of the machine locks (`<tmp>/pmpc-cosim-tests.cpu.lock`).
pub fn gate_path() -> PathBuf {
    std::env::temp_dir().join("pmpc-cosim-tests.cpu.lock")
}

/// The in-process part of a slot: shared or exclusive.
enum Local {
    Shared(#[allow(dead_code)] RwLockReadGuard<'static, ()>),
    Exclusive(#[allow(dead_code)] RwLockWriteGuard<'static, ()>),
}

/// A held slot of the gate; dropping it releases it. The file is closed (which releases the
/// `flock`) before the in-process guard: fields drop in declaration order.
pub struct CpuSlot {
    _machine: Option<File>,
    _local: Local,
}

/// Held by a lockstep or otherwise CPU-heavy test (shared with the other such tests).
pub fn lockstep_slot() -> CpuSlot {
    take(&gate_path(), false)
}

/// Held by a real-time test (alone on the machine's test suite).
pub fn realtime_slot() -> CpuSlot {
    take(&gate_path(), true)
}

/// A slot of the in-process lock and of the gate file `path`, exclusive or shared.
fn take(path: &Path, exclusive: bool) -> CpuSlot {
    if exclusive {
        let local = Local::Exclusive(CPU.write().unwrap_or_else(|e| e.into_inner()));
        CpuSlot {
            _machine: lock_file(path, libc::LOCK_EX),
            _local: local,
        }
    } else {
        let local = Local::Shared(CPU.read().unwrap_or_else(|e| e.into_inner()));
        CpuSlot {
            _machine: lock_file(path, libc::LOCK_SH),
            _local: local,
        }
    }
}

/// The gate file `path`, locked with `op` (blocking). `None` (said on stderr) when the file
/// cannot be opened or locked, e.g. a gate file of another user without read permission: the
/// test then runs with the in-process gate only rather than failing for a reason of the
/// machine.
fn lock_file(path: &Path, op: libc::c_int) -> Option<File> {
    let file = match OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .mode(0o666)
        .open(path)
        .or_else(|_| File::open(path))
    {
        Ok(f) => f,
        Err(e) => {
            eprintln!(
                "NOTE: cpu gate {}: {e}; in-process gate only",
                path.display()
            );
            return None;
        }
    };
    loop {
        // SAFETY: flock(2) on a file descriptor this function owns.
        let r = unsafe { libc::flock(file.as_raw_fd(), op) };
        if r == 0 {
            return Some(file);
        }
        let e = std::io::Error::last_os_error();
        if e.kind() != std::io::ErrorKind::Interrupted {
            eprintln!(
                "NOTE: cpu gate {}: flock: {e}; in-process gate only",
                path.display()
            );
            return None;
        }
    }
}

#[cfg(test)]
mod gate {
    use super::*;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::time::Duration;

    /// A gate file of this test process alone: the machine's gate file is held by every
    /// test process of the machine, and a test of the gate itself would wait for them all.
    fn private_gate(tag: &str) -> PathBuf {
        std::env::temp_dir().join(format!(
            "pmpc-cosim-tests.cpu.lock.{}-{tag}",
            std::process::id()
        ))
    }

    /// An exclusive slot waits for a shared one held by another thread, and the shared
    /// holders share.
    #[test]
    fn an_exclusive_slot_waits_for_the_shared_ones() {
        let path = private_gate("slots");
        let a = take(&path, false);
        // Two shared slots of one process at once: the second does not wait.
        let b = take(&path, false);
        let got = AtomicBool::new(false);
        std::thread::scope(|scope| {
            scope.spawn(|| {
                let _x = take(&path, true);
                got.store(true, Ordering::SeqCst);
            });
            std::thread::sleep(Duration::from_millis(200));
            assert!(
                !got.load(Ordering::SeqCst),
                "the exclusive slot did not wait"
            );
            drop(a);
            drop(b);
        });
        assert!(got.load(Ordering::SeqCst));
        let _ = std::fs::remove_file(&path);
    }

    /// The file part alone: a second open file description of a gate file cannot take it
    /// exclusively while the first holds it shared, and can once the first is dropped.
    #[test]
    fn the_file_lock_excludes_another_open_of_the_gate() {
        let path = private_gate("file");
        let held = lock_file(&path, libc::LOCK_SH).expect("the gate file opens");
        let other = File::open(&path).expect("the gate file opens again");
        // SAFETY: flock(2) on a file descriptor of this test.
        let r = unsafe { libc::flock(other.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
        assert_eq!(r, -1, "an exclusive lock beside a shared one");
        drop(held);
        // Released on drop: the exclusive lock is granted.
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            // SAFETY: as above.
            let r = unsafe { libc::flock(other.as_raw_fd(), libc::LOCK_EX) };
            let _ = tx.send(r);
        });
        let r = rx.recv_timeout(Duration::from_secs(20));
        assert_eq!(r, Ok(0), "the shared lock was not released on drop");
        let _ = std::fs::remove_file(&path);
    }
}
