//! `summary.json` and the console report.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::time::{Duration, SystemTime};

use serde::{Deserialize, Serialize};
use shared_types::state::{State, StateDeg, TerminalErrors};

use crate::hist::{HISTOGRAM_NAMES, LatencyStats};
use crate::recorder::{Counters, Recorder};

/// Reason given when the flight ended without a more specific one.
pub const REASON_NO_LAST_SAMPLE: &str = "the flight did not reach its last sample";

/// The `mode` of the summary of a flight with a brought guidance.
pub const BROUGHT_MODE: &str = "brought";

/// What the monitor knows about the run besides the messages.
#[derive(Debug, Clone)]
pub struct RunInfo {
    /// Run id string.
    pub run_id: String,
    /// Scenario name.
    pub scenario: String,
    /// `"lockstep"` or `"realtime"`.
    pub clock: String,
    /// Wall-clock time the monitor started recording.
    pub started: SystemTime,
    /// How long it recorded.
    pub duration: Duration,
    /// The scenario, to judge the terminal conditions against its tolerances (`None`: not
    /// judged).
    pub scenario_full: Option<shared_types::scenario::Scenario>,
    /// The command line of a brought guidance (`cosim run --guidance-exec`), `None` for the
    /// built-in one: the summary's mode is then `"brought"`, whatever the commands say.
    pub guidance_program: Option<String>,
}

/// The flight's end: last state, target and signed errors `achieved - target`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Terminal {
    /// `t_s` of the last state sample received, s (`null` if none).
    pub cutoff_s: Option<f64>,
    /// Tick of the last state sample received.
    pub tick: Option<u64>,
    /// Whether that sample was the plant's final one (`last == 1`).
    pub final_sample: bool,
    /// The last state (`null` if none).
    pub state: Option<StateDeg>,
    /// The target from the newest cycle report (`null` if no cycle report arrived).
    pub target: Option<StateDeg>,
    /// `state - target` (`null` unless both are known).
    pub errors: Option<TerminalErrors>,
    /// Each primary and secondary condition: miss, tolerance, met, and for a missed one the
    /// physical reason when known (guided flights; `null` unguided or unknown).
    #[serde(default)]
    pub conditions: Option<Vec<shared_types::verdict::ConditionOutcome>>,
}

/// Monitor-side facts of the recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recording {
    /// Wall-clock start of the recording, s since the Unix epoch (also the interval log's
    /// `StartTime`/`BaseTime`).
    pub started_unix_s: f64,
    /// Wall-clock length of the recording, s.
    pub duration_s: f64,
    /// Whether the final cycle report (`last == 1`) arrived.
    pub final_cycle_seen: bool,
    /// The newest rejection's reason, if any.
    pub last_rejection: Option<String>,
}

/// What the monitor saw of the peers' processes: the iceoryx2 node list, looked at every
/// 50 ms, and the guidance's heartbeat (its cycle reports). Stamps are CLOCK_MONOTONIC ns,
/// comparable with the messages' stamps; ticks are the tick of the newest state sample at the
/// time. `null` / 0 when it did not happen.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Peers {
    /// Tick when the guidance was first found dead (its node dead) or gone (its node removed).
    pub guidance_dead_at_tick: Option<u64>,
    /// When that was noticed.
    pub guidance_dead_detected_ns: Option<u64>,
    /// How: `"node dead"` or `"node gone"`.
    pub guidance_dead_how: Option<String>,
    /// Times the guidance was found dead or gone (a restarted guidance may die again).
    pub guidance_outages: u64,
    /// Tick when a live guidance node was first seen again after an outage (a restart).
    pub guidance_rejoined_at_tick: Option<u64>,
    /// When that was noticed.
    pub guidance_rejoined_detected_ns: Option<u64>,
    /// Times no cycle report came for one guidance period plus 100 ms (real time only) while
    /// the flight went on.
    pub guidance_silences: u64,
    /// Tick when the guidance first went silent that way.
    pub guidance_silent_at_tick: Option<u64>,
    /// Tick when the plant was found dead or gone before its last sample.
    pub plant_dead_at_tick: Option<u64>,
    /// When that was noticed.
    pub plant_dead_detected_ns: Option<u64>,
}

/// Everything `summary.json` holds. The fields named in the project brief are fixed; more
/// may be added.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Schema version of `summary.json` ([`Summary::SCHEMA`]).
    pub schema: u32,
    /// The monitor's version (`CARGO_PKG_VERSION`).
    pub version: String,
    /// The commit it was built from (`git rev-parse --short HEAD` at build time; `unknown`
    /// outside a git checkout).
    pub git_commit: String,
    /// Scenario name.
    pub scenario: String,
    /// Guidance mode: `"brought"` for a brought guidance (see `guidance_program`), else
    /// the built-in guidance's mode from its commands: `"linear"`, `"qp"`, `"peg"` or
    /// `"unguided"` (`null` if no command arrived).
    pub mode: Option<String>,
    /// The command line of a brought guidance (`cosim run --guidance-exec`), `null` for the
    /// built-in one.
    #[serde(default)]
    pub guidance_program: Option<String>,
    /// `"lockstep"` or `"realtime"`.
    pub clock: String,
    /// Run id.
    pub run_id: String,
    /// The flight reached its last sample (final state sample and final tick report seen)
    /// and the monitor was not stopped early.
    pub complete: bool,
    /// Why `complete` is false (`null` when complete).
    pub incomplete_reason: Option<String>,
    /// Terminal state and errors.
    pub terminal: Terminal,
    /// Counters.
    pub counts: Counters,
    /// Percentiles of every histogram, ns, keyed by histogram name.
    pub latency_ns: BTreeMap<String, LatencyStats>,
    /// Monitor-side facts.
    pub recording: Recording,
    /// The peers' processes as the monitor saw them (set by the live loop).
    #[serde(default)]
    pub peers: Peers,
}

fn state_of(x: &[f64; shared_types::state::NX]) -> State {
    State::from_column_slice(x)
}

shared_types::json_record!(Summary, "summary.json", schema 1);

impl Summary {
    /// Builds the summary of what `rec` recorded. `stop_reason` is why the monitor stopped
    /// early (timeout, dead plant, signal), `None` when it saw the end of the flight; a
    /// flight that did not reach its last sample is never `complete`.
    pub fn build(rec: &Recorder, info: &RunInfo, stop_reason: Option<String>) -> Summary {
        let incomplete_reason = match stop_reason {
            Some(r) => Some(r),
            None if !rec.flight_complete() => Some(REASON_NO_LAST_SAMPLE.to_owned()),
            None => None,
        };
        let state = rec.last_state.map(|s| state_of(&s.x));
        let target = rec.target.map(|t| state_of(&t));
        let terminal = Terminal {
            cutoff_s: rec.last_state.map(|s| s.t_s),
            tick: rec.last_state.map(|s| s.tick),
            final_sample: rec.last_state.is_some_and(|s| s.is_last()),
            state: state.as_ref().map(StateDeg::from_state),
            target: target.as_ref().map(StateDeg::from_state),
            errors: match (&state, &target) {
                (Some(s), Some(t)) => Some(TerminalErrors::between(s, t)),
                _ => None,
            },
            conditions: None,
        };
        let mut terminal = terminal;
        // A brought guidance is judged whatever mode its commands carry: its mode byte is
        // its own choice, and it flies to be judged.
        let brought = info.guidance_program.is_some();
        let guided = brought
            || rec
                .mode
                .is_some_and(|m| m != shared_types::messages::GuidanceMode::Unguided);
        if let (Some(e), Some(sc), true) = (&terminal.errors, &info.scenario_full, guided) {
            terminal.conditions = Some(shared_types::verdict::judge(sc, e));
        }
        let latency_ns = rec
            .histograms
            .iter()
            .map(|(name, h)| (name.to_owned(), LatencyStats::of(h)))
            .collect();
        let started_unix_s = info
            .started
            .duration_since(SystemTime::UNIX_EPOCH)
            .map(|d| d.as_secs_f64())
            .unwrap_or(0.0);
        Summary {
            schema: Summary::SCHEMA,
            version: env!("CARGO_PKG_VERSION").to_owned(),
            git_commit: env!("MONITOR_GIT_COMMIT").to_owned(),
            scenario: info.scenario.clone(),
            mode: match brought {
                true => Some(BROUGHT_MODE.to_owned()),
                false => rec.mode.map(|m| m.name().to_owned()),
            },
            guidance_program: info.guidance_program.clone(),
            clock: info.clock.clone(),
            run_id: info.run_id.clone(),
            complete: incomplete_reason.is_none(),
            incomplete_reason,
            terminal,
            counts: rec.counters.clone(),
            latency_ns,
            recording: Recording {
                started_unix_s,
                duration_s: info.duration.as_secs_f64(),
                final_cycle_seen: rec.final_cycle_seen,
                last_rejection: rec
                    .last_rejection
                    .map(|(kind, reason)| format!("{kind:?}: {reason}")),
            },
            peers: Peers::default(),
        }
    }
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

/// The short console report: identity, completeness, terminal errors, percentiles (µs) and
/// counts.
pub fn report_text(s: &Summary) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "run {}  scenario {}  mode {}  clock {}",
        s.run_id,
        s.scenario,
        s.mode.as_deref().unwrap_or("?"),
        s.clock
    );
    match (&s.complete, &s.incomplete_reason) {
        (true, _) => {
            let _ = writeln!(out, "complete: yes");
        }
        (false, reason) => {
            let _ = writeln!(
                out,
                "complete: NO ({})",
                reason.as_deref().unwrap_or("unknown reason")
            );
        }
    }
    terminal_text(&mut out, &s.terminal);
    latency_text(&mut out, s);
    counts_text(&mut out, &s.counts);
    out
}

/// The report's terminal errors and conditions.
fn terminal_text(out: &mut String, t: &Terminal) {
    match t.cutoff_s {
        Some(t) => {
            let _ = writeln!(
                out,
                "\nterminal errors at cut-off t = {t:.2} s (achieved - target)"
            );
        }
        None => {
            let _ = writeln!(out, "\nterminal errors: no state received");
        }
    }
    match &t.errors {
        Some(e) => {
            for (name, value, unit) in [
                ("dh", e.dh_m, "m"),
                ("dlon", e.dlon_deg, "deg"),
                ("dlat", e.dlat_deg, "deg"),
                ("dV", e.dV_mps, "m/s"),
                ("dgamma", e.dgamma_deg, "deg"),
                ("dchi", e.dchi_deg, "deg"),
                ("dm", e.dm_kg, "kg"),
            ] {
                let _ = writeln!(out, "  {name:<8} {value:>14.6} {unit}");
            }
        }
        None if t.cutoff_s.is_some() => {
            let _ = writeln!(out, "  (no target: no cycle report received)");
        }
        None => {}
    }
    if let Some(cs) = &t.conditions {
        let met: Vec<&str> = cs
            .iter()
            .filter(|c| c.met)
            .map(|c| c.condition.name())
            .collect();
        let _ = writeln!(out, "conditions met: {}", met.join(", "));
        for c in cs.iter().filter(|c| !c.met) {
            let _ = writeln!(
                out,
                "NOT met ({}): {} miss {:.3e} > tolerance {:.1e}; {}",
                c.priority,
                c.condition,
                c.miss,
                c.tolerance,
                c.reason.as_deref().unwrap_or("reason unknown")
            );
        }
    }
}

/// The report's latency percentiles, µs.
fn latency_text(out: &mut String, s: &Summary) {
    let _ = writeln!(
        out,
        "\nlatency (us)           count       p50       p90       p99      p999       max"
    );
    for name in HISTOGRAM_NAMES {
        let l = s.latency_ns.get(name).copied().unwrap_or_default();
        let _ = writeln!(
            out,
            "  {name:<18} {:>9} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1}",
            l.count,
            us(l.p50),
            us(l.p90),
            us(l.p99),
            us(l.p999),
            us(l.max)
        );
    }
}

/// The report's counters.
fn counts_text(out: &mut String, c: &Counters) {
    let reasons: Vec<String> = c
        .fallback_reasons
        .iter()
        .filter(|(_, n)| **n > 0)
        .map(|(r, n)| format!("{r} {n}"))
        .collect();
    let _ = writeln!(
        out,
        "\nticks {}  guidance cycles {}  corrections {}  gate skips {}",
        c.ticks, c.guidance_cycles, c.corrections, c.gate_skips
    );
    let _ = writeln!(
        out,
        "deadline misses {} (plant reported {})  fallbacks {}{}",
        c.deadline_misses,
        c.plant_reported_misses,
        c.fallbacks,
        if reasons.is_empty() {
            String::new()
        } else {
            format!(" ({})", reasons.join(", "))
        }
    );
    let _ = writeln!(
        out,
        "rejected messages {} (monitor {}, plant {}, guidance {})  lost messages {}",
        c.rejected_messages,
        c.rejected_by_monitor,
        c.rejected_by_plant,
        c.rejected_by_guidance,
        c.lost_messages
    );
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::recorder::tests::{RUN, command, cycle, state, tick};
    use shared_types::messages::{CycleStatus, TickReport};

    pub(crate) fn info() -> RunInfo {
        RunInfo {
            run_id: "r-1".into(),
            scenario: "nominal".into(),
            clock: "lockstep".into(),
            started: SystemTime::UNIX_EPOCH + Duration::from_secs(1_700_000_000),
            duration: Duration::from_millis(1500),
            scenario_full: None,
            guidance_program: None,
        }
    }

    pub(crate) fn recorded() -> Recorder {
        let mut r = Recorder::new(RUN);
        r.on_state(&state(0, false));
        r.on_command(&command(0));
        r.on_cycle(&cycle(0, CycleStatus::Corrected));
        r.on_tick(&tick(0));
        r.on_state(&state(1, true));
        r.on_tick(&TickReport { last: 1, ..tick(1) });
        r
    }

    #[test]
    fn a_brought_guidance_is_named_and_judged_whatever_its_commands_say() {
        let built_in = Summary::build(&recorded(), &info(), None);
        assert_eq!(built_in.mode.as_deref(), Some("qp"));
        assert_eq!(built_in.guidance_program, None);
        let brought = RunInfo {
            guidance_program: Some("python3 law.py".into()),
            ..info()
        };
        let s = Summary::build(&recorded(), &brought, None);
        assert_eq!(s.mode.as_deref(), Some(BROUGHT_MODE));
        assert_eq!(s.guidance_program.as_deref(), Some("python3 law.py"));
        let v: serde_json::Value = serde_json::to_value(&s).unwrap();
        assert_eq!(v["guidance_program"], "python3 law.py");
    }

    #[test]
    fn summary_json_has_every_fixed_field() {
        let s = Summary::build(&recorded(), &info(), None);
        let v: serde_json::Value = serde_json::to_value(&s).unwrap();
        for path in [
            "/scenario",
            "/mode",
            "/clock",
            "/run_id",
            "/complete",
            "/incomplete_reason",
            "/terminal/errors/dh_m",
            "/terminal/errors/dlon_deg",
            "/terminal/errors/dlat_deg",
            "/terminal/errors/dV_mps",
            "/terminal/errors/dgamma_deg",
            "/terminal/errors/dchi_deg",
            "/terminal/errors/dm_kg",
            "/terminal/cutoff_s",
            "/terminal/state/h_m",
            "/terminal/target/v_mps",
            "/counts/ticks",
            "/counts/guidance_cycles",
            "/counts/corrections",
            "/counts/gate_skips",
            "/counts/deadline_misses",
            "/counts/fallbacks",
            "/counts/rejected_messages",
            "/counts/plant_reported_misses",
            "/counts/fallback_reasons/time_limit",
        ] {
            assert!(v.pointer(path).is_some(), "missing {path}");
        }
        for name in HISTOGRAM_NAMES {
            for field in ["count", "min", "p50", "p90", "p99", "p999", "max", "mean"] {
                let p = format!("/latency_ns/{name}/{field}");
                assert!(v.pointer(&p).unwrap().is_number(), "missing {p}");
            }
        }
        assert_eq!(v["mode"], "qp");
        assert_eq!(v["clock"], "lockstep");
        assert_eq!(v["complete"], true);
        assert!(v["incomplete_reason"].is_null());
        assert_eq!(v["terminal"]["cutoff_s"], 0.01);
        assert_eq!(v["counts"]["ticks"], 2);
        assert_eq!(v["latency_ns"]["end_to_end"]["count"], 0);
        assert_eq!(v["latency_ns"]["end_to_end"]["max"], 0);
        assert_eq!(v["latency_ns"]["compute"]["count"], 1);
        // Round trip.
        let back: Summary = serde_json::from_value(v).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn terminal_errors_are_achieved_minus_target() {
        let s = Summary::build(&recorded(), &info(), None);
        let e = s.terminal.errors.unwrap();
        let st = s.terminal.state.unwrap();
        let tg = s.terminal.target.unwrap();
        assert!((e.dV_mps - (st.v_mps - tg.v_mps)).abs() < 1e-9);
        assert!((e.dh_m - (st.h_m - tg.h_m)).abs() < 1e-6);
        assert!((e.dgamma_deg - (st.gamma_deg - tg.gamma_deg)).abs() < 1e-9);
        assert!(e.dV_mps < 0.0);
    }

    #[test]
    fn incomplete_flights_carry_a_reason() {
        let mut r = Recorder::new(RUN);
        r.on_state(&state(0, false));
        let s = Summary::build(&r, &info(), None);
        assert!(!s.complete);
        assert_eq!(s.incomplete_reason.as_deref(), Some(REASON_NO_LAST_SAMPLE));
        assert!(s.terminal.errors.is_none());
        let s = Summary::build(&recorded(), &info(), Some("stopped by SIGTERM".into()));
        assert!(!s.complete);
        assert_eq!(s.incomplete_reason.as_deref(), Some("stopped by SIGTERM"));
        let text = report_text(&s);
        assert!(text.contains("complete: NO (stopped by SIGTERM)"), "{text}");
    }

    #[test]
    fn report_has_identity_errors_percentiles_and_counts() {
        let text = report_text(&Summary::build(&recorded(), &info(), None));
        for needle in [
            "run r-1",
            "scenario nominal",
            "mode qp",
            "clock lockstep",
            "complete: yes",
            "dh ",
            " m\n",
            " m/s\n",
            " deg\n",
            " kg\n",
            "p50",
            "p999",
            "state_to_guidance",
            "deadline_overrun",
            "deadline misses 0",
            "fallbacks 0",
            "ticks 2",
        ] {
            assert!(text.contains(needle), "missing {needle:?} in\n{text}");
        }
        // compute: one sample of 2 ms = 2000.0 us (3 significant digits: 2000.9).
        let line = text.lines().find(|l| l.contains("  compute ")).unwrap();
        assert!(line.contains(" 2000."), "{line}");
        // The empty report of a run that saw nothing still renders.
        let empty = report_text(&Summary::build(&Recorder::new(RUN), &info(), None));
        assert!(empty.contains("no state received"), "{empty}");
        assert!(empty.contains("mode ?"));
    }
}
