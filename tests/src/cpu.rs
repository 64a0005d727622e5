//! The machine's cores as a test resource, one gate for the whole suite. A test takes a slot
//! of one of three kinds: lockstep (and other CPU-heavy) tests, which use every core flat
//! out; real-time tests, whose flights sleep most of the time but must not be kept from
//! their deadlines; and exclusive tests, which hold the gate alone (a result that depends on
//! no other test running beside it).
//!
//! Lockstep and real-time slots share the gate when this machine lets a test thread drop to
//! the idle scheduling class and come back ([`idle_class_available`]): a lockstep slot runs
//! its thread, and so every process and thread the test starts, in `SCHED_IDLE`, which runs
//! only on a core that nothing else wants, so that a real-time flight beside it is woken as
//! on an idle machine while the lockstep tests use the cores its flights leave free. Where
//! the class is not available, the two kinds never hold the gate at once. A real-time or
//! exclusive test that waits goes before lockstep tests that come after it, an exclusive one
//! also before later real-time ones.
//!
//! The gate holds within a test executable (cargo runs its tests in parallel) and across
//! executables and worktrees on the machine: an in-process gate, and an `flock(2)` on one
//! file in the temporary folder, taken by the first slot in the process (shared for slots
//! that share, exclusive for the others) and released with the last. Both are released when
//! the slots are dropped (also when a test panics); a crashed test process releases its
//! `flock` with its file descriptor.
//!
//! With `CPU_GATE_LOG=<file>` set, every slot appends a line to that file when it is
//! released: the test (its thread's name), the kind, how long it waited for the gate and how
//! long it held it and when it released it (Unix time, s), so that a suite run shows where
//! its time goes.

use std::fs::{File, OpenOptions};
use std::os::unix::fs::OpenOptionsExt;
use std::os::unix::io::AsRawFd;
use std::path::{Path, PathBuf};
use std::sync::{Condvar, LazyLock, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// The file every test process of the machine locks (`<tmp>/pmpc-cosim-tests.cpu.lock`).
pub fn gate_path() -> PathBuf {
    std::env::temp_dir().join("pmpc-cosim-tests.cpu.lock")
}

/// The kinds of slot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// Lockstep or otherwise CPU-heavy: shared with the other lockstep slots (and with
    /// real-time ones, in the idle class).
    Lockstep,
    /// Real time: shared with the other real-time slots (and with lockstep ones in the idle
    /// class).
    Realtime,
    /// Alone on the machine's test suite.
    Exclusive,
}

/// Whether lockstep slots run in the idle scheduling class beside real-time ones, or the two
/// kinds take turns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// Lockstep slots in `SCHED_IDLE`, beside real-time ones.
    Beside,
    /// Lockstep and real-time slots never at once.
    Turns,
}

/// Which slots can hold a gate together: those of one class (never two exclusive ones).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Class {
    /// Lockstep slots, and real-time ones in [`Mode::Beside`].
    Shared,
    /// Real-time slots in [`Mode::Turns`].
    Realtime,
    /// One exclusive slot.
    Exclusive,
}

/// Who holds a gate now.
#[derive(Debug)]
struct Holders {
    /// The class of the slots held, `None` when none is.
    class: Option<Class>,
    /// How many slots are held.
    count: usize,
    /// Real-time slots waiting to be taken (they go before later lockstep slots).
    realtime_waiting: usize,
    /// Exclusive slots waiting to be taken (they go before every later slot).
    exclusive_waiting: usize,
    /// The first slot of a class is taking the machine's file lock: the others wait for it.
    locking: bool,
    /// The machine's file lock, held while any slot is.
    machine: Option<File>,
}

/// A gate: its holders, the condition its waiters wait on, and its mode.
pub struct Gate {
    holders: Mutex<Holders>,
    turn: Condvar,
    mode: Mode,
}

/// This process's gate.
static GATE: LazyLock<Gate> = LazyLock::new(|| {
    Gate::new(if idle_class_available() {
        Mode::Beside
    } else {
        Mode::Turns
    })
});

/// A held slot of a gate; dropping it releases it (and, with the last slot, the file lock),
/// and puts its thread back in the scheduling policy it had.
pub struct CpuSlot {
    gate: &'static Gate,
    kind: Kind,
    waited: Duration,
    taken: Instant,
    /// The policy the thread had before the slot moved it to the idle class.
    policy_before: Option<libc::c_int>,
}

/// Held by a lockstep or otherwise CPU-heavy test (shared with the other such tests, and in
/// the idle class with real-time ones).
pub fn lockstep_slot() -> CpuSlot {
    GATE.take(&gate_path(), Kind::Lockstep)
}

/// Held by a real-time test (shared with the other real-time tests, and with lockstep ones
/// in the idle class).
pub fn realtime_slot() -> CpuSlot {
    GATE.take(&gate_path(), Kind::Realtime)
}

/// Held by a test that must be alone on the machine's test suite (e.g. a lockstep flight
/// whose monitor must keep up with it, or a real-time flight that must keep every
/// deadline).
pub fn exclusive_slot() -> CpuSlot {
    GATE.take(&gate_path(), Kind::Exclusive)
}

/// Sets the calling thread's scheduling policy (`sched_setscheduler(2)` on thread id 0 is
/// the calling thread on Linux); whether it was allowed.
fn set_policy(policy: libc::c_int) -> bool {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: a plain system call on the calling thread with a valid parameter.
    unsafe { libc::sched_setscheduler(0, policy, &param) == 0 }
}

/// The calling thread's scheduling policy.
fn policy() -> libc::c_int {
    // SAFETY: a plain system call on the calling thread.
    unsafe { libc::sched_getscheduler(0) }
}

/// Whether a thread of this process may go to `SCHED_IDLE` and come back to its policy (the
/// way back needs `CAP_SYS_NICE` or a `RLIMIT_NICE` that allows its nice value): tried on a
/// thread of its own.
pub fn idle_class_available() -> bool {
    std::thread::spawn(|| {
        let before = policy();
        before >= 0 && set_policy(libc::SCHED_IDLE) && set_policy(before)
    })
    .join()
    .unwrap_or(false)
}

impl Gate {
    fn new(mode: Mode) -> Gate {
        Gate {
            holders: Mutex::new(Holders {
                class: None,
                count: 0,
                realtime_waiting: 0,
                exclusive_waiting: 0,
                locking: false,
                machine: None,
            }),
            turn: Condvar::new(),
            mode,
        }
    }

    fn class(&self, kind: Kind) -> Class {
        match (self.mode, kind) {
            (_, Kind::Exclusive) => Class::Exclusive,
            (Mode::Turns, Kind::Realtime) => Class::Realtime,
            _ => Class::Shared,
        }
    }

    fn lock(&self) -> MutexGuard<'_, Holders> {
        self.holders.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A slot of `kind`, once the gate is free for it; the first slot of a class takes the
    /// gate file `path` (waiting for other processes' slots of other classes).
    fn take(&'static self, path: &Path, kind: Kind) -> CpuSlot {
        let asked = Instant::now();
        let class = self.class(kind);
        let mut h = self.lock();
        match kind {
            Kind::Realtime => h.realtime_waiting += 1,
            Kind::Exclusive => h.exclusive_waiting += 1,
            Kind::Lockstep => {}
        }
        loop {
            let free = match h.class {
                None => true,
                Some(c) => c == class && c != Class::Exclusive,
            };
            let in_turn = match kind {
                Kind::Exclusive => true,
                Kind::Realtime => h.exclusive_waiting == 0,
                Kind::Lockstep => h.exclusive_waiting == 0 && h.realtime_waiting == 0,
            };
            if free && in_turn && !h.locking {
                break;
            }
            h = self.turn.wait(h).unwrap_or_else(|e| e.into_inner());
        }
        if h.class.is_none() {
            h.class = Some(class);
            h.locking = true;
            drop(h);
            let op = match class {
                Class::Shared => libc::LOCK_SH,
                Class::Realtime | Class::Exclusive => libc::LOCK_EX,
            };
            let file = lock_file(path, op);
            h = self.lock();
            h.machine = file;
            h.locking = false;
        }
        h.count += 1;
        match kind {
            Kind::Realtime => h.realtime_waiting -= 1,
            Kind::Exclusive => h.exclusive_waiting -= 1,
            Kind::Lockstep => {}
        }
        drop(h);
        self.turn.notify_all();
        let policy_before = (kind == Kind::Lockstep && self.mode == Mode::Beside)
            .then(policy)
            .filter(|&p| p >= 0 && p != libc::SCHED_IDLE && set_policy(libc::SCHED_IDLE));
        let taken = Instant::now();
        CpuSlot {
            gate: self,
            kind,
            waited: taken - asked,
            taken,
            policy_before,
        }
    }

    fn release(&self) {
        let mut h = self.lock();
        h.count -= 1;
        if h.count == 0 {
            h.class = None;
            // Closing the file releases the machine's lock.
            h.machine = None;
        }
        drop(h);
        self.turn.notify_all();
    }
}

impl Drop for CpuSlot {
    fn drop(&mut self) {
        if let Some(p) = self.policy_before
            && !set_policy(p)
        {
            eprintln!("NOTE: cpu gate: the test thread could not leave the idle class");
        }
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
    let released = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let line = format!(
        "{} {:?} waited {:.1} s held {:.1} s released {:.1}\n",
        std::thread::current().name().unwrap_or("?"),
        slot.kind,
        slot.waited.as_secs_f64(),
        slot.taken.elapsed().as_secs_f64(),
        released.as_secs_f64()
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
    fn private_gate(tag: &str, mode: Mode) -> (&'static Gate, PathBuf) {
        let path = std::env::temp_dir().join(format!(
            "pmpc-cosim-tests.cpu.lock.{}-{tag}",
            std::process::id()
        ));
        (Box::leak(Box::new(Gate::new(mode))), path)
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

    /// Beside: lockstep and real-time slots share, an exclusive slot waits for both and is
    /// waited for by both.
    #[test]
    fn beside_lockstep_and_realtime_share_and_exclusive_is_alone() {
        let (gate, path) = private_gate("beside", Mode::Beside);
        let held = vec![gate.take(&path, Kind::Lockstep)];
        assert!(!waits(gate, &path, Kind::Realtime, held));
        let held = vec![gate.take(&path, Kind::Realtime)];
        assert!(!waits(gate, &path, Kind::Lockstep, held));
        let held = vec![
            gate.take(&path, Kind::Lockstep),
            gate.take(&path, Kind::Realtime),
        ];
        assert!(waits(gate, &path, Kind::Exclusive, held));
        let held = vec![gate.take(&path, Kind::Exclusive)];
        assert!(waits(gate, &path, Kind::Lockstep, held));
        let held = vec![gate.take(&path, Kind::Exclusive)];
        assert!(waits(gate, &path, Kind::Realtime, held));
        let _ = std::fs::remove_file(&path);
    }

    /// Beside: a lockstep slot runs its thread in the idle class and gives it back its
    /// policy when dropped; a real-time slot leaves its thread's policy alone. (Where the
    /// idle class is not available the process's gate takes turns, which the other tests of
    /// this module cover.)
    #[test]
    fn beside_a_lockstep_slot_runs_its_thread_in_the_idle_class() {
        if !idle_class_available() {
            eprintln!("NOTE: no idle scheduling class here: the gate takes turns");
            return;
        }
        let (gate, path) = private_gate("idle", Mode::Beside);
        std::thread::spawn(move || {
            let before = policy();
            let slot = gate.take(&path, Kind::Lockstep);
            assert_eq!(policy(), libc::SCHED_IDLE);
            drop(slot);
            assert_eq!(policy(), before);
            let slot = gate.take(&path, Kind::Realtime);
            assert_eq!(policy(), before);
            drop(slot);
            let _ = std::fs::remove_file(&path);
        })
        .join()
        .expect("the slots on their own thread");
    }

    /// The order in which a slot of `earlier`, asked for while one of `first` is held, and
    /// a slot of `later`, asked for 100 ms after it, are granted once `first` is dropped
    /// (neither may be granted beside `first`).
    fn granted_after(
        gate: &'static Gate,
        path: &Path,
        first: Kind,
        earlier: Kind,
        later: Kind,
    ) -> Vec<Kind> {
        let first = gate.take(path, first);
        let order = Mutex::new(Vec::new());
        std::thread::scope(|scope| {
            scope.spawn(|| {
                let _x = gate.take(path, earlier);
                order.lock().unwrap().push(earlier);
                std::thread::sleep(Duration::from_millis(100));
            });
            std::thread::sleep(Duration::from_millis(100));
            scope.spawn(|| {
                let _x = gate.take(path, later);
                order.lock().unwrap().push(later);
            });
            std::thread::sleep(Duration::from_millis(100));
            assert!(order.lock().unwrap().is_empty(), "a slot beside the first");
            drop(first);
        });
        order.into_inner().unwrap()
    }

    /// An exclusive slot that waits goes before a real-time slot asked for after it.
    #[test]
    fn a_waiting_exclusive_slot_goes_before_later_realtime_slots() {
        let (gate, path) = private_gate("ex-order", Mode::Beside);
        let order = granted_after(gate, &path, Kind::Lockstep, Kind::Exclusive, Kind::Realtime);
        assert_eq!(order, [Kind::Exclusive, Kind::Realtime]);
        let _ = std::fs::remove_file(&path);
    }

    /// Turns: a real-time slot waits for the lockstep ones, and lockstep slots share.
    #[test]
    fn a_realtime_slot_waits_for_the_lockstep_ones() {
        let (gate, path) = private_gate("rt-waits", Mode::Turns);
        // Two lockstep slots at once: the second does not wait.
        let held = vec![
            gate.take(&path, Kind::Lockstep),
            gate.take(&path, Kind::Lockstep),
        ];
        assert!(waits(gate, &path, Kind::Realtime, held));
        let _ = std::fs::remove_file(&path);
    }

    /// Turns: real-time slots share, and a lockstep slot waits for them.
    #[test]
    fn a_lockstep_slot_waits_for_the_realtime_ones() {
        let (gate, path) = private_gate("ls-waits", Mode::Turns);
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
        let (gate, path) = private_gate("alone", Mode::Turns);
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
        let (gate, path) = private_gate("order", Mode::Turns);
        let order = granted_after(gate, &path, Kind::Lockstep, Kind::Realtime, Kind::Lockstep);
        assert_eq!(order, [Kind::Realtime, Kind::Lockstep]);
        let _ = std::fs::remove_file(&path);
    }

    /// The file part alone: a second open file description of a gate file cannot take it
    /// exclusively while the first holds it shared, and can once the first is dropped.
    #[test]
    fn the_file_lock_excludes_another_open_of_the_gate() {
        let path = private_gate("file", Mode::Turns).1;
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
