//! The machine's cores as a test resource, one gate for the whole suite. A test takes a slot
//! of one of two kinds: lockstep (and other CPU-heavy) tests, which use every core flat out,
//! and real-time tests, whose flights sleep most of the time but must not be kept from their
//! deadlines. Slots of one kind share the gate; the two kinds never hold it at once, so that a
//! real-time flight never shares the machine with a lockstep batch, while several real-time
//! flights (a few percent of a core each) fly side by side. A third kind, exclusive, holds the
//! gate alone. A real-time or exclusive test that waits goes before lockstep tests that come
//! after it.
//!
//! The gate holds within a test executable (cargo runs its tests in parallel) and across
//! executables and worktrees on the machine: an in-process gate, and an `flock(2)` on one
//! file in the temporary folder, taken by the first slot of a kind in the process (shared for
//! lockstep, exclusive for real time) and released with the last. Both are released when the
//! slots are dropped (also when a test panics); a crashed test process releases its `flock`
//! with its file descriptor.
//!
//! With `CPU_GATE_LOG=<file>` set, every slot appends a line to that file when it is
//! released: the test (its thread's name), the kind, how long it waited for the gate and how
//! long it held it, so that a suite run shows where its time goes.

use std::fs::{File, OpenOptions};
use std::os::unix::fs::OpenOptionsExt;
use std::os::unix::io::AsRawFd;
use std::path::{Path, PathBuf};
use std::sync::{Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// The file every test process of the machine locks (`<tmp>/pmpc-cosim-tests.cpu.lock`).
pub fn gate_path() -> PathBuf {
    std::env::temp_dir().join("pmpc-cosim-tests.cpu.lock")
}

/// The kinds of slot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// Lockstep or otherwise CPU-heavy: shared with the other lockstep slots.
    Lockstep,
    /// Real time: shared with the other real-time slots.
    Realtime,
    /// Alone on the machine's test suite: a test whose result depends on no other test
    /// running beside it.
    Exclusive,
}

/// Who holds a gate now.
#[derive(Debug)]
struct Holders {
    /// The kind of the slots held, `None` when none is.
    kind: Option<Kind>,
    /// How many slots are held.
    count: usize,
    /// Real-time and exclusive slots waiting to be taken (they go before later lockstep
    /// slots).
    priority_waiting: usize,
    /// The first slot of a kind is taking the machine's file lock: the others wait for it.
    locking: bool,
    /// The machine's file lock, held while any slot is.
    machine: Option<File>,
}

/// A gate: its holders and the condition its waiters wait on.
pub struct Gate {
    holders: Mutex<Holders>,
    turn: Condvar,
}

/// This process's gate.
static GATE: Gate = Gate::new();

/// A held slot of a gate; dropping it releases it (and, with the last slot, the file lock).
pub struct CpuSlot {
    gate: &'static Gate,
    kind: Kind,
    waited: Duration,
    taken: Instant,
}

/// Held by a lockstep or otherwise CPU-heavy test (shared with the other such tests).
pub fn lockstep_slot() -> CpuSlot {
    GATE.take(&gate_path(), Kind::Lockstep)
}

/// Held by a real-time test (shared with the other real-time tests, never with a lockstep one).
pub fn realtime_slot() -> CpuSlot {
    GATE.take(&gate_path(), Kind::Realtime)
}

/// Held by a test that must be alone on the machine's test suite (e.g. a lockstep flight
/// whose monitor must keep up with it, which neither kind of neighbour allows).
pub fn exclusive_slot() -> CpuSlot {
    GATE.take(&gate_path(), Kind::Exclusive)
}

impl Gate {
    const fn new() -> Gate {
        Gate {
            holders: Mutex::new(Holders {
                kind: None,
                count: 0,
                priority_waiting: 0,
                locking: false,
                machine: None,
            }),
            turn: Condvar::new(),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Holders> {
        self.holders.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A slot of `kind`, once the gate is free for it; the first slot of a kind takes the
    /// gate file `path` (waiting for other processes' slots of the other kind).
    fn take(&'static self, path: &Path, kind: Kind) -> CpuSlot {
        let asked = Instant::now();
        let mut h = self.lock();
        let priority = kind != Kind::Lockstep;
        if priority {
            h.priority_waiting += 1;
        }
        loop {
            let free = match h.kind {
                None => true,
                Some(k) => k == kind && kind != Kind::Exclusive,
            };
            // A lockstep slot lets every waiting real-time or exclusive slot in first.
            let in_turn = priority || h.priority_waiting == 0;
            if free && in_turn && !h.locking {
                break;
            }
            h = self.turn.wait(h).unwrap_or_else(|e| e.into_inner());
        }
        if h.kind.is_none() {
            h.kind = Some(kind);
            h.locking = true;
            drop(h);
            let op = match kind {
                Kind::Lockstep => libc::LOCK_SH,
                Kind::Realtime | Kind::Exclusive => libc::LOCK_EX,
            };
            let file = lock_file(path, op);
            h = self.lock();
            h.machine = file;
            h.locking = false;
        }
        h.count += 1;
        if priority {
            h.priority_waiting -= 1;
        }
        drop(h);
        self.turn.notify_all();
        let taken = Instant::now();
        CpuSlot {
            gate: self,
            kind,
            waited: taken - asked,
            taken,
        }
    }

    fn release(&self) {
        let mut h = self.lock();
        h.count -= 1;
        if h.count == 0 {
            h.kind = None;
            // Closing the file releases the machine's lock.
            h.machine = None;
        }
        drop(h);
        self.turn.notify_all();
    }
}

impl Drop for CpuSlot {
    fn drop(&mut self) {
        self.gate.release();
        if let Some(log) = std::env::var_os("CPU_GATE_LOG") {
            log_slot(Path::new(&log), self);
        }
    }
}

/// Appends `slot`'s line to the gate log `path` (a failure to write is said on stderr: the
/// log is a measurement, not part of any test).
fn log_slot(path: &Path, slot: &CpuSlot) {
    use std::io::Write;
    let line = format!(
        "{} {:?} waited {:.1} s held {:.1} s\n",
        std::thread::current().name().unwrap_or("?"),
        slot.kind,
        slot.waited.as_secs_f64(),
        slot.taken.elapsed().as_secs_f64()
    );
    let written = OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .and_then(|mut f| f.write_all(line.as_bytes()));
    if let Err(e) = written {
        eprintln!("NOTE: cpu gate log {}: {e}", path.display());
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

    /// A gate of this test alone, with a gate file of this test process alone: the machine's
    /// gate file is held by every test process of the machine, and a test of the gate itself
    /// would wait for them all.
    fn private_gate(tag: &str) -> (&'static Gate, PathBuf) {
        let path = std::env::temp_dir().join(format!(
            "pmpc-cosim-tests.cpu.lock.{}-{tag}",
            std::process::id()
        ));
        (Box::leak(Box::new(Gate::new())), path)
    }

    /// Whether `take` of `kind` on `gate` is granted within 200 ms while `held` is held;
    /// then `held` is dropped and the slot must be granted.
    fn waits(gate: &'static Gate, path: &Path, kind: Kind, held: Vec<CpuSlot>) -> bool {
        let got = AtomicBool::new(false);
        let mut waited = false;
        std::thread::scope(|scope| {
            scope.spawn(|| {
                let _x = gate.take(path, kind);
                got.store(true, Ordering::SeqCst);
            });
            std::thread::sleep(Duration::from_millis(200));
            waited = !got.load(Ordering::SeqCst);
            drop(held);
        });
        assert!(got.load(Ordering::SeqCst), "the slot was never granted");
        waited
    }

    /// A real-time slot waits for the lockstep ones, and lockstep slots share.
    #[test]
    fn a_realtime_slot_waits_for_the_lockstep_ones() {
        let (gate, path) = private_gate("rt-waits");
        // Two lockstep slots at once: the second does not wait.
        let held = vec![
            gate.take(&path, Kind::Lockstep),
            gate.take(&path, Kind::Lockstep),
        ];
        assert!(waits(gate, &path, Kind::Realtime, held));
        let _ = std::fs::remove_file(&path);
    }

    /// Real-time slots share, and a lockstep slot waits for them.
    #[test]
    fn a_lockstep_slot_waits_for_the_realtime_ones() {
        let (gate, path) = private_gate("ls-waits");
        let held = vec![
            gate.take(&path, Kind::Realtime),
            gate.take(&path, Kind::Realtime),
        ];
        assert!(waits(gate, &path, Kind::Lockstep, held));
        // Free again: a slot of either kind is granted at once.
        assert!(!waits(gate, &path, Kind::Lockstep, Vec::new()));
        assert!(!waits(gate, &path, Kind::Realtime, Vec::new()));
        let _ = std::fs::remove_file(&path);
    }

    /// An exclusive slot waits for real-time ones and shares with no other exclusive one.
    #[test]
    fn an_exclusive_slot_is_alone() {
        let (gate, path) = private_gate("alone");
        let held = vec![gate.take(&path, Kind::Realtime)];
        assert!(waits(gate, &path, Kind::Exclusive, held));
        let held = vec![gate.take(&path, Kind::Exclusive)];
        assert!(waits(gate, &path, Kind::Exclusive, held));
        let held = vec![gate.take(&path, Kind::Exclusive)];
        assert!(waits(gate, &path, Kind::Realtime, held));
        let _ = std::fs::remove_file(&path);
    }

    /// A real-time slot that waits for lockstep slots goes before a lockstep slot asked for
    /// after it.
    #[test]
    fn a_waiting_realtime_slot_goes_before_later_lockstep_slots() {
        let (gate, path) = private_gate("order");
        let first = gate.take(&path, Kind::Lockstep);
        let order = Mutex::new(Vec::new());
        std::thread::scope(|scope| {
            scope.spawn(|| {
                let _x = gate.take(&path, Kind::Realtime);
                order.lock().unwrap().push("realtime");
                std::thread::sleep(Duration::from_millis(100));
            });
            std::thread::sleep(Duration::from_millis(100));
            scope.spawn(|| {
                let _x = gate.take(&path, Kind::Lockstep);
                order.lock().unwrap().push("lockstep");
            });
            std::thread::sleep(Duration::from_millis(100));
            assert!(order.lock().unwrap().is_empty(), "a slot beside the first");
            drop(first);
        });
        assert_eq!(*order.lock().unwrap(), ["realtime", "lockstep"]);
        let _ = std::fs::remove_file(&path);
    }

    /// The file part alone: a second open file description of a gate file cannot take it
    /// exclusively while the first holds it shared, and can once the first is dropped.
    #[test]
    fn the_file_lock_excludes_another_open_of_the_gate() {
        let path = private_gate("file").1;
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
