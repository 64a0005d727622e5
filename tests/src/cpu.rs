//! The machine's cores as a test resource: lockstep tests take them shared, real-time tests
//! exclusively, because a lockstep burst uses every core flat out and would make a real-time
//! flight miss its deadlines. One lock per test executable (cargo runs the executables one
//! after another, the tests of one in parallel).

use std::sync::{RwLock, RwLockReadGuard, RwLockWriteGuard};

static CPU: RwLock<()> = RwLock::new(());

/// Held by a lockstep test (shared with the other lockstep tests).
pub fn lockstep_slot() -> RwLockReadGuard<'static, ()> {
    CPU.read().unwrap_or_else(|e| e.into_inner())
}

/// Held by a real-time test (alone).
pub fn realtime_slot() -> RwLockWriteGuard<'static, ()> {
    CPU.write().unwrap_or_else(|e| e.into_inner())
}
