//! Cases that mostly wait (real-time flights of the short scenario, their kills and
//! signals), flown side by side in one test under one CPU slot: libtest runs at most as many
//! tests at once as the machine has cores, and a real-time test holds the CPU gate
//! ([`crate::cpu`]) alone, so as separate tests they would wait for one another while the
//! cores stay idle.

use std::any::Any;

/// A named case: a function that panics when its promise does not hold.
pub type Case<'a> = (&'a str, &'a (dyn Fn() + Sync));

/// Runs every case in a thread of its own (named after the case, which names it in a panic
/// message too), waits for all of them, and panics listing each failed case with its panic
/// message.
pub fn side_by_side(cases: &[Case<'_>]) {
    let failed: Vec<String> = std::thread::scope(|scope| {
        let running: Vec<_> = cases
            .iter()
            .map(|&(name, case)| {
                let handle = std::thread::Builder::new()
                    .name(name.to_owned())
                    .spawn_scoped(scope, case)
                    .unwrap_or_else(|e| panic!("cannot start a thread for {name}: {e}"));
                (name, handle)
            })
            .collect();
        running
            .into_iter()
            .filter_map(|(name, h)| h.join().err().map(|e| format!("{name}: {}", message(&*e))))
            .collect()
    });
    assert!(
        failed.is_empty(),
        "{} of {} cases failed:\n{}",
        failed.len(),
        cases.len(),
        failed.join("\n")
    );
}

/// The text of a panic payload.
fn message(payload: &(dyn Any + Send)) -> String {
    payload
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| payload.downcast_ref::<&str>().map(|s| (*s).to_owned()))
        .unwrap_or_else(|| "a panic without a message".to_owned())
}

#[cfg(test)]
mod cases {
    use super::*;

    /// Every case runs, also after one failed, and the failure names its case.
    #[test]
    fn a_failed_case_is_named_and_the_others_still_run() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        let ran = AtomicUsize::new(0);
        let ok = || {
            ran.fetch_add(1, Ordering::SeqCst);
        };
        let bad = || {
            ran.fetch_add(1, Ordering::SeqCst);
            panic!("the promise broke");
        };
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            side_by_side(&[("first", &ok), ("second", &bad), ("third", &ok)])
        }));
        assert_eq!(ran.load(Ordering::SeqCst), 3);
        let e = r.expect_err("a failed case passed");
        let text = message(&*e);
        assert!(
            text.contains("1 of 3 cases failed") && text.contains("second: the promise broke"),
            "{text}"
        );
    }
}
