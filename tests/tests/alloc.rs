//! Heap allocations in the loops, counted by a counting `#[global_allocator]` (this test
//! binary only; release builds of the processes use the system allocator untouched).
//!
//! The IPC-free closed loop of `tests::fly_without_ipc` is flown step by step (kT = 0.90,
//! the built-in scenario of `cosim run`, so the guidance corrects), and the allocations are
//! counted per plant tick (schedule, model step, sample update: what the plant process does
//! between two publishes, plus its two CSV rows) and per guidance cycle (`GuidanceDriver::
//! on_state`, what the guidance process calls; and `Pmpc::cycle` alone on a clone of the same
//! state), after a warm-up. A third test counts the iceoryx2 hot path (loan/send, receive,
//! notify, try-wait) in one process.
//!
//! Counters are thread-local, so tests running in parallel do not disturb each other.
//!
//! ```text
//! cargo test --release -p tests --test alloc -- --nocapture
//! ALLOC_BACKTRACE=1 cargo test --release -p tests --test alloc -- --nocapture   # + sites
//! cargo test --release -p tests --test alloc -- --ignored                        # the goal
//! ```
//!
//! With `ALLOC_BACKTRACE=1` every allocation of a few steady-state cycles of each status is
//! captured with its backtrace and summarised by allocation site (the innermost workspace
//! frame and what it called).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::{Cell, RefCell};
use std::collections::BTreeMap;

use guidance::driver::{GuidanceDriver, flown_angles, mission};
use guidance::pmpc::Measurement;
use nalgebra::Vector3;
use plant::output::{CsvWriter, TICKS_HEADER, TRAJECTORY_HEADER, ticks_row, trajectory_row};
use plant::tick::{PlantTick, TickTime};
use shared_types::messages::{GuidanceMode, StateSample};
use shared_types::scenario::{ClockMode, Scenario};

// ---------------------------------------------------------------------------------------------
// The counting allocator
// ---------------------------------------------------------------------------------------------

struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static IN_HOOK: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
    static BYTES: Cell<u64> = const { Cell::new(0) };
    static TRACE: Cell<bool> = const { Cell::new(false) };
    static TRACES: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
}

/// Records one allocation (or growing reallocation) of `size` bytes on this thread.
fn note(size: usize) {
    let _ = ARMED.try_with(|armed| {
        if !armed.get() || IN_HOOK.with(Cell::get) {
            return;
        }
        COUNT.with(|c| c.set(c.get() + 1));
        BYTES.with(|b| b.set(b.get() + size as u64));
        if TRACE.with(Cell::get) {
            IN_HOOK.with(|h| h.set(true));
            let bt = std::backtrace::Backtrace::force_capture().to_string();
            TRACES.with(|t| t.borrow_mut().push(bt));
            IN_HOOK.with(|h| h.set(false));
        }
    });
}

// SAFETY: every call is forwarded to the system allocator unchanged; `note` only touches
// const-initialised thread-locals (and, while tracing, allocates with the hook disarmed).
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations and bytes made on this thread by `f`; with `trace`, also their backtraces.
fn counted<R>(trace: bool, f: impl FnOnce() -> R) -> (R, u64, u64) {
    COUNT.with(|c| c.set(0));
    BYTES.with(|b| b.set(0));
    TRACE.with(|t| t.set(trace));
    ARMED.with(|a| a.set(true));
    let r = f();
    ARMED.with(|a| a.set(false));
    TRACE.with(|t| t.set(false));
    (r, COUNT.with(Cell::get), BYTES.with(Cell::get))
}

fn take_traces() -> Vec<String> {
    TRACES.with(|t| std::mem::take(&mut *t.borrow_mut()))
}

fn backtrace_wanted() -> bool {
    std::env::var_os("ALLOC_BACKTRACE").is_some_and(|v| v != "0")
}

/// Counts `bt` under its site in `sites`; with `ALLOC_BACKTRACE=full` the whole backtrace of
/// a site's first allocation is printed too.
fn add_site(sites: &mut BTreeMap<String, u64>, bt: &str) {
    let key = site(bt);
    let n = sites.entry(key.clone()).or_default();
    if *n == 0 && std::env::var_os("ALLOC_BACKTRACE").is_some_and(|v| v == "full") {
        eprintln!("--- first allocation at {key}:\n{bt}");
    }
    *n += 1;
}

/// One frame of a formatted `std::backtrace::Backtrace`: symbol and `file:line`.
fn frames(bt: &str) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    for line in bt.lines() {
        let l = line.trim();
        if let Some(at) = l.strip_prefix("at ") {
            if let Some(last) = out.last_mut() {
                last.1 = at.rsplit_once(':').map_or(at, |(a, _)| a).to_string();
            }
        } else if let Some((idx, sym)) = l.split_once(": ")
            && idx.chars().all(|c| c.is_ascii_digit())
        {
            out.push((sym.to_string(), String::new()));
        }
    }
    out
}

fn is_workspace(loc: &str) -> bool {
    [
        "/guidance/src/",
        "/plant/src/",
        "/shared-types/src/",
        "/tests/src/",
    ]
    .iter()
    .any(|d| loc.contains(d))
}

/// `innermost workspace frame (file:line) <- what it called`, for a captured backtrace.
fn site(bt: &str) -> String {
    let f = frames(bt);
    // Skip the hook and the allocator shims.
    let start = f
        .iter()
        .rposition(|(s, _)| s.contains("__rust_alloc") || s.contains("__rust_realloc"))
        .map_or(0, |i| i + 1);
    let f = &f[start.min(f.len())..];
    let rel = |loc: &str| {
        loc.rsplit_once("/work/main/")
            .map_or(loc.to_string(), |x| x.1.to_string())
    };
    match f.iter().position(|(_, loc)| is_workspace(loc)) {
        Some(i) => {
            let callee = if i > 0 {
                short(&f[i - 1].0)
            } else {
                "-".into()
            };
            // The caller too: the innermost frame is often a derived impl or a helper.
            let caller = f[i + 1..]
                .iter()
                .find(|(_, loc)| is_workspace(loc))
                .map_or(String::new(), |(s, loc)| {
                    format!("; called from {} ({})", short(s), rel(loc))
                });
            format!("{} ({}) <- {callee}{caller}", short(&f[i].0), rel(&f[i].1))
        }
        None => format!(
            "(no workspace frame) {}",
            f.first().map_or("?".into(), |x| short(&x.0))
        ),
    }
}

/// A symbol without its hash suffix.
fn short(sym: &str) -> String {
    match sym.rsplit_once("::h") {
        Some((a, h)) if h.len() == 16 && h.chars().all(|c| c.is_ascii_hexdigit()) => a.into(),
        _ => sym.into(),
    }
}

// ---------------------------------------------------------------------------------------------
// The closed loop, counted
// ---------------------------------------------------------------------------------------------

/// Guidance cycles and plant ticks of the first this many ticks are the warm-up (the first
/// cycles size the caches, the profile is corrected from the initial guess).
const WARMUP_TICKS: u64 = 200;

#[derive(Debug, Default)]
struct Counts {
    /// Steady-state plant ticks and their allocations (model + schedule + sample).
    ticks: u64,
    tick_allocs: u64,
    tick_max: u64,
    /// The plant's two CSV rows per tick.
    csv_allocs: u64,
    /// Per cycle status name: cycles, allocations of `on_state`, its bytes, max per cycle,
    /// allocations of `Pmpc::cycle` alone.
    cycles: BTreeMap<&'static str, CycleCounts>,
    /// Allocation sites of the traced cycles, per status: site -> count.
    sites: BTreeMap<&'static str, (u64, BTreeMap<String, u64>)>,
}

#[derive(Debug, Default, Clone, Copy)]
struct CycleCounts {
    cycles: u64,
    allocs: u64,
    bytes: u64,
    max: u64,
    pmpc_allocs: u64,
    pmpc_max: u64,
}

fn status_name(code: u8) -> &'static str {
    match code {
        0 => "corrected",
        1 => "gate_skip",
        2 => "fallback",
        3 => "initial",
        4 => "coast",
        _ => "?",
    }
}

/// Flies thrust scale `k_t` in `mode` as `tests::fly_without_ipc` does, counting as it goes.
fn fly_counted(mode: GuidanceMode, k_t: f64, trace_per_status: u64) -> Counts {
    let mut s = Scenario::default();
    s.perturbation.k_t = k_t;
    let m = mission(&s).expect("reference");
    let mut driver = GuidanceDriver::new(&s, &m, mode, ClockMode::Lockstep, 1).expect("driver");
    let mut plant = PlantTick::new(&s, 1);
    // One directory per call: the tests of this file run in parallel in one process, and two
    // of them fly the same mode (a shared directory was removed under the other's writer).
    static CALLS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir =
        std::env::temp_dir().join(format!("alloc-test-{}-{mode:?}-{call}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut traj = CsvWriter::create(&dir.join("trajectory.csv"), TRAJECTORY_HEADER).unwrap();
    let mut ticks_csv = CsvWriter::create(&dir.join("ticks.csv"), TICKS_HEADER).unwrap();

    let mut c = Counts::default();
    loop {
        let k = plant.model.tick;
        let steady = k >= WARMUP_TICKS;
        if plant.sched.is_guidance_tick(k) {
            let sample = &plant.sample;
            // Pmpc::cycle alone, on a clone of the guidance's state (the clone is not counted).
            let mut pmpc = driver.pmpc().clone();
            let a = Vector3::new(
                sample.accel_sensed[0],
                sample.accel_sensed[1],
                sample.accel_sensed[2],
            );
            let meas = Measurement {
                t_s: sample.t_s,
                x: sample.state(),
                accel_sensed: a,
                u_flown: flown_angles(&a),
            };
            let (_, pmpc_allocs, _) = counted(false, || pmpc.cycle(&meas));
            drop(pmpc);
            // What the guidance process calls.
            let trace = steady && trace_per_status > 0;
            let (res, allocs, bytes) = counted(trace, || driver.on_state(sample));
            let (cmd, rep) = res.expect("cycle");
            let name = status_name(rep.status);
            if trace {
                let traces = take_traces();
                let entry = c.sites.entry(name).or_default();
                if entry.0 < trace_per_status {
                    entry.0 += 1;
                    for t in &traces {
                        add_site(&mut entry.1, t);
                    }
                }
            }
            if steady {
                let e = c.cycles.entry(name).or_default();
                e.cycles += 1;
                e.allocs += allocs;
                e.bytes += bytes;
                e.max = e.max.max(allocs);
                e.pmpc_allocs += pmpc_allocs;
                e.pmpc_max = e.pmpc_max.max(pmpc_allocs);
            }
            // The plant's side of a command's arrival (validation and schedule).
            let (_, a_offer, _) = counted(false, || {
                assert!(cmd.is_valid(1).is_ok());
                plant.sched.offer(cmd)
            });
            if k == 0 {
                plant.take_start_command();
            }
            if steady {
                c.tick_allocs += a_offer;
            }
        }
        // The plant's tick (as plant::process flies it, lockstep).
        let (out, allocs, _) = counted(false, || {
            plant
                .step(TickTime::Lockstep, || 0)
                .unwrap_or_else(|e| panic!("{e}"))
        });
        // Its two CSV rows (as plant::process writes them).
        let (_, csv_allocs, _) = counted(false, || {
            trajectory_row(&mut traj, &plant.sample, out.cmd.answers_tick).unwrap();
            ticks_row(&mut ticks_csv, &out.report).unwrap();
        });
        if steady {
            c.ticks += 1;
            c.tick_allocs += allocs;
            c.tick_max = c.tick_max.max(allocs);
            c.csv_allocs += csv_allocs;
        }
        if out.result.last {
            break;
        }
        assert!(plant.model.tick < 1_000_000, "no cut-off");
    }
    let _ = std::fs::remove_dir_all(&dir);
    c
}

fn print_counts(mode: GuidanceMode, k_t: f64, c: &Counts) {
    eprintln!("\n== {mode:?}, kT {k_t}: steady state (after {WARMUP_TICKS} ticks) ==");
    eprintln!(
        "plant: {} ticks, {} allocations ({:.3} per tick, max {} in one tick); CSV rows: {} allocations",
        c.ticks,
        c.tick_allocs,
        c.tick_allocs as f64 / c.ticks.max(1) as f64,
        c.tick_max,
        c.csv_allocs
    );
    eprintln!(
        "{:<10} {:>6} {:>12} {:>8} {:>10} {:>14} {:>10}",
        "status", "cycles", "on_state/cyc", "max", "bytes/cyc", "Pmpc::cycle/cyc", "max"
    );
    for (name, k) in &c.cycles {
        let n = k.cycles.max(1) as f64;
        eprintln!(
            "{:<10} {:>6} {:>12.1} {:>8} {:>10.0} {:>14.1} {:>10}",
            name,
            k.cycles,
            k.allocs as f64 / n,
            k.max,
            k.bytes as f64 / n,
            k.pmpc_allocs as f64 / n,
            k.pmpc_max
        );
    }
    for (name, (traced, sites)) in &c.sites {
        eprintln!("\nallocation sites, {name} cycles ({traced} traced), count per cycle:");
        let mut v: Vec<_> = sites.iter().collect();
        v.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
        for (s, n) in v {
            eprintln!("  {:>6.1}  {s}", *n as f64 / *traced as f64);
        }
    }
}

fn totals(c: &Counts) -> (u64, u64, u64) {
    c.cycles.values().fold((0, 0, 0), |(n, a, m), k| {
        (n + k.cycles, a + k.allocs, m.max(k.max))
    })
}

// Measured at commit 25f2f18 (see docs/bench-latency.md; the QP bound re-measured with the
// persistent QP solver): the bounds are those measurements,
// so a new allocation in the loop fails the test while removing one passes it;
// `guidance_cycle_allocates_nothing` is the goal and is ignored until it holds.
/// Largest allocation count of one steady-state linear-mode `on_state`: zero (the last one,
/// a derived `ControlProfile::clone_from` that rebuilt its `Vec`, is now a hand-written
/// `clone_from` that reuses the buffer).
const LINEAR_MAX_PER_CYCLE: u64 = 0;
/// Largest allocation count of one steady-state QP-mode `on_state`, as measured: 2. It was
/// 244 (a new Clarabel `DefaultSolver` and CSC matrices per QP); the guidance now keeps one
/// persistent solver per sparsity pattern (`guidance::qp::QpWorkspace`) and updates its data
/// in place. What is left is inside Clarabel's `solve`: it resets its "solve" timer by
/// clearing that timer's map of sub-timers, dropping the nested timers' own maps, so
/// re-creating them allocates again on every solve (`clarabel::timers`, not reachable from
/// the guidance).
const QP_MAX_PER_CYCLE: u64 = 2;

#[test]
fn plant_tick_allocates_nothing() {
    let c = fly_counted(GuidanceMode::Linear, 0.90, 0);
    print_counts(GuidanceMode::Linear, 0.90, &c);
    assert!(c.ticks > 4000, "{} steady ticks", c.ticks);
    assert_eq!(
        c.tick_allocs, 0,
        "the plant tick (schedule, model step, sample) allocates"
    );
    assert_eq!(c.csv_allocs, 0, "the plant's CSV rows allocate");
}

#[test]
fn guidance_cycle_allocations_measured() {
    let trace = if backtrace_wanted() { 3 } else { 0 };
    for (mode, k_t, bound) in [
        (GuidanceMode::Linear, 0.90, LINEAR_MAX_PER_CYCLE),
        (GuidanceMode::Linear, 1.0, LINEAR_MAX_PER_CYCLE),
        (GuidanceMode::Qp, 0.90, QP_MAX_PER_CYCLE),
        (GuidanceMode::Qp, 1.0, QP_MAX_PER_CYCLE),
    ] {
        let c = fly_counted(mode, k_t, trace);
        print_counts(mode, k_t, &c);
        let (cycles, allocs, max) = totals(&c);
        eprintln!(
            "{mode:?}, kT {k_t}: {cycles} steady cycles, {allocs} allocations, {:.1} per cycle, max {max}",
            allocs as f64 / cycles.max(1) as f64
        );
        assert!(cycles > 400, "{cycles} steady cycles");
        // Not zero today (sites: ALLOC_BACKTRACE=1); bounded by what was measured.
        assert!(
            max <= bound,
            "{mode:?}: {max} allocations in one cycle, measured bound {bound}"
        );
        // The plant side stays allocation-free in this mode too.
        assert_eq!(c.tick_allocs, 0);
    }
}

/// The allocation promise for QP mode: no allocation in a steady-state guidance cycle. The
/// linear cycle already meets it (asserted above with a bound of 0). The QP cycle reuses its
/// Clarabel solvers and is down to at most 2 (measured), both in Clarabel's solve timers
/// (see [`QP_MAX_PER_CYCLE`]).
#[test]
#[ignore = "the QP cycle still allocates: max 2 per steady cycle (kT 0.9: 954 in 512 cycles), inside clarabel's Solver::solve (its timers re-create a sub-timer HashMap per solve); run with --ignored"]
fn guidance_cycle_allocates_nothing() {
    let mode = GuidanceMode::Qp;
    let c = fly_counted(mode, 0.90, 0);
    print_counts(mode, 0.90, &c);
    let (_, allocs, max) = totals(&c);
    assert_eq!(
        (allocs, max),
        (0, 0),
        "{mode:?}: allocations in steady cycles"
    );
}

/// The iceoryx2 hot path of the processes, per operation, in one process after a warm-up:
/// publish (loan, write, send), receive, notify, try-wait.
///
/// iceoryx2 0.10 allocates once per loan: `Publisher::loan_uninit` -> `SampleMutUninit::new`
/// -> `ChunkMutSharedState::new` puts the chunk's shared state into an `Rc` (`ipc::Service`;
/// an `Arc` with `ipc_threadsafe`). Every publish of the plant (state, tick report) and of the
/// guidance (command, cycle report) therefore allocates once; receiving, notifying and
/// waiting do not.
#[test]
fn transport_hot_path_allocations() {
    use shared_types::messages::GuidanceCommand;
    use shared_types::service::{
        COMMAND_EVENT, cleanup_run, make_node, open_listener, open_notifier, publish,
        publisher_for, subscriber_for, validate_run_id, wait_event,
    };
    use std::time::Duration;
    let run = validate_run_id(&format!("alloc-{}", std::process::id())).unwrap();
    // publish state, receive state, publish command, notify, try-wait, receive command.
    let mut counts = [0u64; 6];
    let mut rounds = 0u64;
    let trace = backtrace_wanted();
    let mut sites: BTreeMap<String, u64> = BTreeMap::new();
    {
        let a = make_node(&run, "plant").unwrap();
        let b = make_node(&run, "guidance").unwrap();
        let pub_state = publisher_for::<StateSample>(&a).unwrap();
        let sub_state = subscriber_for::<StateSample>(&b).unwrap();
        let pub_cmd = publisher_for::<GuidanceCommand>(&b).unwrap();
        let sub_cmd = subscriber_for::<GuidanceCommand>(&a).unwrap();
        let notifier = open_notifier(&b, COMMAND_EVENT).unwrap();
        let listener = open_listener(&a, COMMAND_EVENT).unwrap();
        let mut st = StateSample::zeroed();
        let mut cmd = GuidanceCommand::zeroed();
        for i in 0..2000u64 {
            st.seq = i;
            cmd.seq = i;
            let traced = trace && (100..103).contains(&i);
            let n = [
                counted(traced, || publish(&pub_state, st).unwrap()).1,
                counted(traced, || {
                    let s = sub_state.receive().unwrap().expect("state");
                    assert_eq!(s.payload().seq, i);
                })
                .1,
                counted(traced, || publish(&pub_cmd, cmd).unwrap()).1,
                counted(traced, || notifier.notify().unwrap()).1,
                counted(traced, || {
                    let w = wait_event(&listener, Some(Duration::ZERO)).unwrap();
                    assert_eq!(w.data, 1);
                })
                .1,
                counted(traced, || {
                    let c = sub_cmd.receive().unwrap().expect("command");
                    assert_eq!(c.payload().seq, i);
                })
                .1,
            ];
            if traced {
                for t in take_traces() {
                    add_site(&mut sites, &t);
                }
            }
            if i >= 100 {
                rounds += 1;
                for (c, v) in counts.iter_mut().zip(n) {
                    *c += v;
                }
            }
        }
    }
    let _ = cleanup_run(&run);
    for (s, n) in &sites {
        eprintln!("  {:>6.1}  {s}", *n as f64 / 3.0);
    }
    let names = [
        "publish state",
        "receive state",
        "publish command",
        "notify",
        "try-wait",
        "receive command",
    ];
    for (name, c) in names.iter().zip(counts) {
        eprintln!(
            "iceoryx2 {name}: {:.2} allocations per call ({rounds} calls)",
            c as f64 / rounds as f64
        );
    }
    // One allocation per publish (iceoryx2 0.10, see above), none elsewhere.
    assert_eq!(counts, [rounds, 0, rounds, 0, 0, 0]);
}
