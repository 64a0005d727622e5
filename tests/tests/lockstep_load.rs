//! No wall clock decides anything in lockstep. A lockstep QP flight
//! is flown twice with `cosim run`, on a quiet machine and beside 4 CPU-burning processes;
//! its trajectory and its commands (less the measured compute times) must be byte-identical.
//!
//! The case makes that comparison sensitive: kT 0.75 with both actuators at kc 0.45 (below
//! the least effectiveness the guidance estimates, 0.5, so that the primary conditions stay
//! out of reach: since the QP bounds the flown deflection, kc 0.75 meets them and
//! stops correcting after 71 cycles), where the QP corrects in nearly every cycle with its
//! bounds active, and a QP time limit of 1 ms,
//! a few solves' time on a quiet machine. Were Clarabel's time limit (or the retry's
//! elapsed-time check) consulted in lockstep, the loaded flight's QPs would run out of time
//! where the quiet flight's do not, and their commands would differ: with the lockstep
//! settings given the scenario's limit, this test fails at the first guidance cycle
//! (`trajectory.csv` differs from line 2 on). (At 100 us even the quiet flight's QPs all run
//! out of time; the assertions that QPs were solved catch that.)
//!
//! `cargo test --release -p tests --test integration lockstep_load:: -- --nocapture` (about 10-30 s).

use crate::common;

use std::process::{Child, Command, Stdio};
use std::time::Duration;

use common::*;
use tests::bins::bin;

/// A lockstep flight of this case, even a loaded one, ends well within this.
const LIMIT: Duration = Duration::from_secs(120);

/// `FallbackReason::TimeLimit` as `commands.csv` writes it.
const TIME_LIMIT_REASON: i64 = 3;

/// The scenario's QP time limit, s (real time only; lockstep ignores it).
const QP_TIME_LIMIT_S: f64 = 1e-3;

/// Processes that spin a CPU flat out (`sh -c 'while :; do :; done'`); killed and reaped on
/// drop, so that they die also when the test fails.
struct Burners(Vec<Child>);

impl Burners {
    fn start(n: usize) -> Burners {
        let mut b = Burners(Vec::new());
        for _ in 0..n {
            let child = Command::new("sh")
                .args(["-c", "while :; do :; done"])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap_or_else(|e| panic!("cannot start a CPU burner: {e}"));
            b.0.push(child);
        }
        b
    }

    /// How many are still running.
    fn running(&mut self) -> usize {
        let mut n = 0;
        for c in &mut self.0 {
            n += usize::from(matches!(c.try_wait(), Ok(None)));
        }
        n
    }
}

impl Drop for Burners {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Flies the case in lockstep into `out`; returns the launcher's wall time, s.
fn fly(s: &mut Scratch, tag: &str, scenario: &std::path::Path) -> f64 {
    let run = s.run(tag);
    let out = s.path(tag);
    let done = cosim_run(
        s,
        &run,
        &out,
        &[
            "--scenario",
            p(scenario),
            "--clock",
            "lockstep",
            "--mode",
            "qp",
            "--no-plots",
        ],
        LIMIT,
    );
    done.took.as_secs_f64()
}

#[test]
fn a_lockstep_qp_flight_is_bit_identical_with_and_without_cpu_load() {
    let _slot = tests::cpu::lockstep_slot();
    // Build the binaries first (once per test process), so that the build's time does not
    // count against the flights' limit.
    bin("cosim");
    let mut s = Scratch::new("load");
    let scenario = s.scenario(
        "kt075-kc045-qp",
        &format!(
            "name = \"kT-0.75-kc-0.45-qp-load\"\n\
             [guidance]\nmode = \"qp\"\n\
             [qp]\ntime_limit_s = {QP_TIME_LIMIT_S:e}\n\
             [perturbation]\nkT = 0.75\n\
             alpha_fault = {{ kind = \"loe\", kc = 0.45 }}\n\
             beta_fault = {{ kind = \"loe\", kc = 0.45 }}\n"
        ),
    );

    let quiet_s = fly(&mut s, "quiet", &scenario);
    let (loaded_s, still_burning) = {
        let mut burners = Burners::start(4);
        // Let them get going before the flight starts.
        std::thread::sleep(Duration::from_millis(200));
        assert_eq!(burners.running(), 4, "a CPU burner died before the flight");
        let t = fly(&mut s, "loaded", &scenario);
        (t, burners.running())
    };
    println!("quiet flight {quiet_s:.2} s, loaded flight {loaded_s:.2} s (cosim wall time)");
    assert_eq!(
        still_burning, 4,
        "a CPU burner died during the loaded flight"
    );

    let (oq, ol) = (s.path("quiet"), s.path("loaded"));
    let (tq, tl) = (
        read(&oq.join("trajectory.csv")),
        read(&ol.join("trajectory.csv")),
    );
    assert!(tq.lines().count() > 1000, "a short trajectory");
    if tq != tl {
        let first = tq
            .lines()
            .zip(tl.lines())
            .position(|(a, b)| a != b)
            .unwrap_or(tq.lines().count().min(tl.lines().count()));
        panic!(
            "trajectory.csv differs under load from line {first} (lines: quiet {}, loaded {})",
            tq.lines().count(),
            tl.lines().count()
        );
    }

    let (cq, cl) = (
        Csv::load(&oq.join("commands.csv")),
        Csv::load(&ol.join("commands.csv")),
    );
    let (hq, rq) = (
        cq.header_without(&TIMING_COLUMNS),
        cq.without(&TIMING_COLUMNS),
    );
    let (hl, rl) = (
        cl.header_without(&TIMING_COLUMNS),
        cl.without(&TIMING_COLUMNS),
    );
    assert_eq!(hq, hl, "commands.csv headers");
    assert_eq!(rq.len(), rl.len(), "number of guidance cycles");
    for (i, (a, b)) in rq.iter().zip(&rl).enumerate() {
        assert_eq!(
            a, b,
            "commands.csv row {i} differs under load (columns {hq:?})"
        );
    }

    // The comparison means something: the QP worked (iterations, bounds active, corrections),
    // and no cycle fell back on the time limit, which a lockstep QP does not have.
    let iters = cq.ints("qp_iterations");
    let active = cq.ints("qp_active_rows");
    let corrections = cq.ints("corrections");
    let reasons = cq.ints("fallback_reason");
    let qp_cycles = iters.iter().filter(|&&n| n > 0).count();
    let active_cycles = active.iter().filter(|&&n| n > 0).count();
    let corrected = corrections.iter().filter(|&&n| n > 0).count();
    println!(
        "{} cycles: {qp_cycles} with QP iterations, {active_cycles} with active bounds, \
         {corrected} corrected",
        iters.len()
    );
    assert!(qp_cycles > 100, "{qp_cycles} cycles solved a QP");
    assert!(
        active_cycles > 100,
        "{active_cycles} cycles had a QP bound active"
    );
    assert!(corrected > 100, "{corrected} cycles corrected");
    assert!(
        !reasons.contains(&TIME_LIMIT_REASON),
        "a lockstep cycle fell back on the QP time limit"
    );

    // The time limit was within reach: under load many cycles' solve phases (each one or
    // more QPs) took longer than it, so a limit that was consulted would have tripped there.
    // (That a 1 ns limit trips in real time and not in lockstep is the guidance unit test
    // `a_lockstep_qp_has_an_iteration_limit_only`.)
    let limit_ns = (QP_TIME_LIMIT_S * 1e9) as i64;
    let slow = cl
        .ints("solve_ns")
        .iter()
        .zip(&iters)
        .filter(|&(&t, &n)| n > 0 && t > limit_ns)
        .count();
    println!("loaded flight: {slow} of {qp_cycles} QP cycles took over {limit_ns} ns to solve");
    assert!(
        slow > 10,
        "only {slow} loaded QP cycles took over the {limit_ns} ns limit: the case does not test it"
    );
}
