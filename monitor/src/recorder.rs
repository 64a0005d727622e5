//! The recording rules: what each received message adds to the histograms and counters.
//! Pure bookkeeping, no IPC: the live loop feeds it whatever it drained.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use shared_types::messages::{
    CycleReport, CycleStatus, DeadlineOutcome, FallbackReason, GuidanceCommand, GuidanceMode,
    RejectReason, StateSample, TickReport,
};

use crate::hist::{Histograms, record};

/// Counters of one run (the `counts` object of `summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Counters {
    /// Valid [`TickReport`]s seen.
    pub ticks: u64,
    /// Valid [`CycleReport`]s seen.
    pub guidance_cycles: u64,
    /// Sum of `CycleReport::corrections`.
    pub corrections: u64,
    /// Cycles with status `gate_skip`.
    pub gate_skips: u64,
    /// Tick reports with `deadline == missed`.
    pub deadline_misses: u64,
    /// Cycles with status `fallback`.
    pub fallbacks: u64,
    /// Rejected messages: [`Counters::rejected_by_monitor`] plus the last cumulative counts
    /// the plant ([`Counters::rejected_by_plant`]) and the guidance
    /// ([`Counters::rejected_by_guidance`]) reported.
    pub rejected_messages: u64,
    /// The plant's own cumulative `TickReport::misses` from its last report; equals
    /// `deadline_misses` when the monitor saw every tick report.
    pub plant_reported_misses: u64,
    /// Fallbacks by [`FallbackReason`] name (every reason present, zeros included).
    pub fallback_reasons: BTreeMap<String, u64>,
    /// Valid [`StateSample`]s seen, one per tick: the plant sends a state again while it
    /// waits for its answer (at the start, and for a restarted guidance), and such a resend
    /// of the tick before is counted in `state_resends` instead, so that this count is the
    /// same however long the answer took.
    pub state_samples: u64,
    /// Valid state samples that repeated the tick of the sample before them.
    #[serde(default)]
    pub state_resends: u64,
    /// Valid [`GuidanceCommand`]s seen.
    pub commands: u64,
    /// Due ticks whose command met its deadline.
    pub deadline_met: u64,
    /// Due ticks with a negative deadline slack (recorded in `deadline_overrun`).
    pub negative_slack: u64,
    /// Ticks in which the plant took a new command.
    pub commands_applied: u64,
    /// Ticks in which a control hit its magnitude or rate limit.
    pub saturated_ticks: u64,
    /// Messages the monitor rejected (`is_valid` failed).
    pub rejected_by_monitor: u64,
    /// Last cumulative `TickReport::rejected_messages`.
    pub rejected_by_plant: u64,
    /// Last cumulative `CycleReport::rejected_messages`.
    pub rejected_by_guidance: u64,
    /// Messages the monitor never received, from gaps in the publishers' `seq` numbers
    /// (subscriber queue overflow, or the monitor started late).
    pub lost_messages: u64,
}

impl Default for Counters {
    fn default() -> Self {
        Counters {
            ticks: 0,
            guidance_cycles: 0,
            corrections: 0,
            gate_skips: 0,
            deadline_misses: 0,
            fallbacks: 0,
            rejected_messages: 0,
            plant_reported_misses: 0,
            fallback_reasons: FallbackReason::ALL
                .iter()
                .map(|r| (r.name().to_owned(), 0))
                .collect(),
            state_samples: 0,
            state_resends: 0,
            commands: 0,
            deadline_met: 0,
            negative_slack: 0,
            commands_applied: 0,
            saturated_ticks: 0,
            rejected_by_monitor: 0,
            rejected_by_plant: 0,
            rejected_by_guidance: 0,
            lost_messages: 0,
        }
    }
}

impl Counters {
    fn update_rejected(&mut self) {
        self.rejected_messages = self
            .rejected_by_monitor
            .saturating_add(self.rejected_by_plant)
            .saturating_add(self.rejected_by_guidance);
    }
}

/// Which message type a rejection concerns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// [`StateSample`].
    State,
    /// [`GuidanceCommand`].
    Command,
    /// [`TickReport`].
    Tick,
    /// [`CycleReport`].
    Cycle,
}

#[derive(Debug, Clone, Copy, Default)]
struct SeqTrack(Option<u64>);

impl SeqTrack {
    /// Messages skipped before `seq` (0 for the first, for in-order and for a restart).
    fn gap(&mut self, seq: u64) -> u64 {
        let lost = match self.0 {
            Some(last) if seq > last => seq - last - 1,
            _ => 0,
        };
        self.0 = Some(seq);
        lost
    }
}

/// `later - earlier` when both stamps are set (non-zero) and ordered.
fn elapsed(later: u64, earlier: u64) -> Option<u64> {
    (later != 0 && earlier != 0 && later >= earlier).then(|| later - earlier)
}

/// Everything the monitor learns from the messages of one run.
#[derive(Debug, Clone)]
pub struct Recorder {
    run_hash: u64,
    /// The latency histograms.
    pub histograms: Histograms,
    /// The counters.
    pub counters: Counters,
    /// The newest valid state sample.
    pub last_state: Option<StateSample>,
    /// The target of the newest valid cycle report (`CycleReport::target`).
    pub target: Option<[f64; shared_types::state::NX]>,
    /// Guidance mode of the newest valid command.
    pub mode: Option<GuidanceMode>,
    /// The newest valid tick report.
    pub last_tick: Option<TickReport>,
    /// A final state sample (`last == 1`) was seen.
    pub final_state_seen: bool,
    /// A final tick report (`last == 1`) was seen.
    pub final_tick_seen: bool,
    /// A final cycle report (`last == 1`) was seen.
    pub final_cycle_seen: bool,
    /// The deadline outcome of the newest due tick: whether the guidance answered the last
    /// state it was asked for.
    pub last_due: Option<DeadlineOutcome>,
    /// Reason of the newest rejection, for diagnostics.
    pub last_rejection: Option<(Kind, RejectReason)>,
    seq_state: SeqTrack,
    seq_command: SeqTrack,
    seq_tick: SeqTrack,
    seq_cycle: SeqTrack,
}

impl Recorder {
    /// A recorder for the run whose id hashes to `run_hash` (`RunId::hash`).
    pub fn new(run_hash: u64) -> Self {
        Recorder {
            run_hash,
            histograms: Histograms::new(),
            counters: Counters::default(),
            last_state: None,
            target: None,
            mode: None,
            last_tick: None,
            final_state_seen: false,
            final_tick_seen: false,
            final_cycle_seen: false,
            last_due: None,
            last_rejection: None,
            seq_state: SeqTrack::default(),
            seq_command: SeqTrack::default(),
            seq_tick: SeqTrack::default(),
            seq_cycle: SeqTrack::default(),
        }
    }

    /// The run id hash messages must carry.
    pub fn run_hash(&self) -> u64 {
        self.run_hash
    }

    /// Both the final state sample and the final tick report were seen: the flight reached
    /// its last sample.
    pub fn flight_complete(&self) -> bool {
        self.final_state_seen && self.final_tick_seen
    }

    /// Whether the flight is complete with its last due tick's command on time: the
    /// guidance answered to the end (a guidance that died during the flight leaves every
    /// later due tick missed).
    pub fn answered_to_the_end(&self) -> bool {
        self.flight_complete() && self.last_due == Some(DeadlineOutcome::Met)
    }

    /// Counts a message of `kind` with sequence number `seq`: a rejection when `valid` is an
    /// error (and `false`), else one more message of its kind and the messages its sequence
    /// number shows lost (and `true`).
    fn admit(&mut self, kind: Kind, valid: Result<(), RejectReason>, seq: u64) -> bool {
        self.admit_as(kind, valid, seq, true)
    }

    /// [`Recorder::admit`], the message counted among its kind's only when `counted` (the
    /// guidance's final report is no cycle).
    fn admit_as(
        &mut self,
        kind: Kind,
        valid: Result<(), RejectReason>,
        seq: u64,
        counted: bool,
    ) -> bool {
        if let Err(e) = valid {
            return self.reject(kind, e);
        }
        let c = &mut self.counters;
        let (track, count) = match kind {
            Kind::State => (&mut self.seq_state, &mut c.state_samples),
            Kind::Command => (&mut self.seq_command, &mut c.commands),
            Kind::Tick => (&mut self.seq_tick, &mut c.ticks),
            Kind::Cycle => (&mut self.seq_cycle, &mut c.guidance_cycles),
        };
        *count += u64::from(counted);
        c.lost_messages += track.gap(seq);
        true
    }

    fn reject(&mut self, kind: Kind, reason: RejectReason) -> bool {
        self.counters.rejected_by_monitor += 1;
        self.counters.update_rejected();
        self.last_rejection = Some((kind, reason));
        false
    }

    /// Validates and records a state sample. Returns whether it was valid.
    pub fn on_state(&mut self, s: &StateSample) -> bool {
        if !self.admit(Kind::State, s.is_valid(self.run_hash), s.seq) {
            return false;
        }
        if self.last_state.is_some_and(|last| last.tick == s.tick) {
            self.counters.state_samples -= 1;
            self.counters.state_resends += 1;
        }
        self.final_state_seen |= s.is_last();
        self.last_state = Some(*s);
        true
    }

    /// Validates and records a guidance command: `state_to_guidance`, mode.
    pub fn on_command(&mut self, c: &GuidanceCommand) -> bool {
        if !self.admit(Kind::Command, c.is_valid(self.run_hash), c.seq) {
            return false;
        }
        self.mode = c.mode().ok();
        if let Some(d) = elapsed(c.stamp_state_received_ns, c.stamp_state_published_ns) {
            record(&mut self.histograms.state_to_guidance, d);
        }
        true
    }

    /// Validates and records a tick report: `wake_lateness`; on a due tick
    /// `deadline_slack` / `deadline_overrun`; when the plant took a new command in this tick
    /// (its `applied_cmd_seq` or `cmd_received_ns` changed from the previous report)
    /// `command_to_plant` and `end_to_end`.
    pub fn on_tick(&mut self, t: &TickReport) -> bool {
        if !self.admit(Kind::Tick, t.is_valid(self.run_hash), t.seq) {
            return false;
        }
        let c = &mut self.counters;
        c.plant_reported_misses = t.misses;
        c.rejected_by_plant = t.rejected_messages;
        c.update_rejected();
        if t.saturated != 0 {
            c.saturated_ticks += 1;
        }
        let h = &mut self.histograms;
        record(&mut h.wake_lateness, t.wake_lateness_ns.max(0) as u64);
        let outcome = t.deadline().unwrap_or(DeadlineOutcome::NotDue);
        match outcome {
            DeadlineOutcome::NotDue => {}
            DeadlineOutcome::Met => c.deadline_met += 1,
            DeadlineOutcome::Missed => c.deadline_misses += 1,
        }
        if outcome != DeadlineOutcome::NotDue {
            self.last_due = Some(outcome);
            if t.deadline_slack_ns >= 0 {
                record(&mut h.deadline_slack, t.deadline_slack_ns as u64);
            } else {
                c.negative_slack += 1;
                record(&mut h.deadline_overrun, t.deadline_slack_ns.unsigned_abs());
            }
        }
        // A command is new when it differs from the one flown in the previous report. The
        // very first report seen has no predecessor: whether its command is new is unknown.
        let new_command = t.cmd_received_ns != 0
            && self.last_tick.is_some_and(|p| {
                p.applied_cmd_seq != t.applied_cmd_seq || p.cmd_received_ns != t.cmd_received_ns
            });
        if new_command {
            c.commands_applied += 1;
            if let Some(d) = elapsed(t.cmd_received_ns, t.cmd_published_ns) {
                record(&mut h.command_to_plant, d);
            }
            if let Some(d) = elapsed(t.cmd_received_ns, t.state_published_ns) {
                record(&mut h.end_to_end, d);
            }
        }
        self.final_tick_seen |= t.last != 0;
        self.last_tick = Some(*t);
        true
    }

    /// Validates and records a cycle report: `compute` (always) and its three parts (when
    /// non-zero: a cycle that skipped a step reports 0 for it), the counters, the target.
    pub fn on_cycle(&mut self, r: &CycleReport) -> bool {
        // The final report: the guidance saw the last state and stops. No cycle ran for it:
        // it is not counted and holds no compute time.
        let last = r.last != 0;
        if !self.admit_as(Kind::Cycle, r.is_valid(self.run_hash), r.seq, !last) {
            return false;
        }
        let c = &mut self.counters;
        c.rejected_by_guidance = r.rejected_messages;
        c.update_rejected();
        if last {
            self.final_cycle_seen = true;
            return true;
        }
        c.corrections += u64::from(r.corrections);
        match r.status() {
            Ok(CycleStatus::GateSkip) => c.gate_skips += 1,
            Ok(CycleStatus::Fallback) => {
                c.fallbacks += 1;
                let reason = r.fallback_reason().unwrap_or(FallbackReason::None);
                *c.fallback_reasons
                    .entry(reason.name().to_owned())
                    .or_default() += 1;
            }
            _ => {}
        }
        let h = &mut self.histograms;
        record(&mut h.compute, r.compute_ns);
        for (hist, v) in [
            (&mut h.compute_predict, r.predict_ns),
            (&mut h.compute_linearize, r.linearize_ns),
            (&mut h.compute_solve, r.solve_ns),
        ] {
            if v > 0 {
                record(hist, v);
            }
        }
        self.target = Some(r.target);
        true
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) const RUN: u64 = 0xfeed_f00d_dead_beef;

    pub(crate) fn state(seq: u64, last: bool) -> StateSample {
        StateSample {
            run_id: RUN,
            seq,
            tick: seq,
            t_s: seq as f64 * 0.01,
            x: [6.5e6, 0.01, 0.03, 5500.0 + seq as f64, 0.15, 0.0, 17_000.0],
            stamp_published_ns: 1_000_000 + seq * 10_000_000,
            engine_on: 1,
            last: u8::from(last),
            ..StateSample::zeroed()
        }
    }

    pub(crate) fn command(seq: u64) -> GuidanceCommand {
        let mut c = GuidanceCommand {
            run_id: RUN,
            seq,
            answers_tick: seq * 10,
            mode: GuidanceMode::Qp.as_u8(),
            status: CycleStatus::Corrected.as_u8(),
            stamp_state_published_ns: 1_000,
            stamp_state_received_ns: 1_000 + 20_000 + seq,
            ..GuidanceCommand::zeroed()
        };
        c.set_profile(0.0, 100.0, &[0.0, 100.0], &[[0.0; 2]; 2])
            .unwrap();
        c
    }

    pub(crate) fn tick(seq: u64) -> TickReport {
        TickReport {
            run_id: RUN,
            seq,
            tick: seq,
            wake_lateness_ns: 5_000,
            ..TickReport::zeroed()
        }
    }

    pub(crate) fn cycle(seq: u64, status: CycleStatus) -> CycleReport {
        CycleReport {
            run_id: RUN,
            seq,
            answers_tick: seq * 10,
            target: [6.52e6, 0.03, 0.035, 6700.0, 0.06, 0.0, 11_000.0],
            kt_est: 1.0,
            compute_ns: 2_000_000,
            predict_ns: 500_000,
            linearize_ns: 1_000_000,
            solve_ns: 400_000,
            corrections: u32::from(status == CycleStatus::Corrected),
            status: status.as_u8(),
            ..CycleReport::zeroed()
        }
    }

    #[test]
    fn tick_rules_wake_slack_overrun_and_new_commands() {
        let mut r = Recorder::new(RUN);
        // tick 0: no command yet, woke early (negative lateness recorded as 0).
        let t0 = TickReport {
            wake_lateness_ns: -300,
            ..tick(0)
        };
        assert!(r.on_tick(&t0));
        // tick 1: due, met, the first command (seq 0) was taken.
        let t1 = TickReport {
            deadline: DeadlineOutcome::Met.as_u8(),
            deadline_slack_ns: 4_000_000,
            applied_cmd_seq: 0,
            cmd_received_ns: 50_000,
            cmd_published_ns: 40_000,
            state_published_ns: 10_000,
            ..tick(1)
        };
        assert!(r.on_tick(&t1));
        // tick 2: same command, not due.
        assert!(r.on_tick(&TickReport { deadline: 0, ..t1 }));
        // tick 3: due, missed, negative slack; the previous command is still flown.
        let t3 = TickReport {
            seq: 3,
            tick: 3,
            deadline: DeadlineOutcome::Missed.as_u8(),
            deadline_slack_ns: -700_000,
            misses: 1,
            ..t1
        };
        assert!(r.on_tick(&t3));
        // tick 4: the late command (seq 1) arrives; stamps out of order: end_to_end skipped.
        let t4 = TickReport {
            seq: 4,
            tick: 4,
            deadline: 0,
            deadline_slack_ns: 0,
            applied_cmd_seq: 1,
            cmd_received_ns: 900_000,
            cmd_published_ns: 800_000,
            state_published_ns: 950_000,
            misses: 1,
            rejected_messages: 2,
            last: 1,
            ..tick(4)
        };
        assert!(r.on_tick(&t4));
        let h = &r.histograms;
        let c = &r.counters;
        assert_eq!(c.ticks, 5);
        assert_eq!(h.wake_lateness.len(), 5);
        assert_eq!(h.wake_lateness.min(), 0);
        assert_eq!(c.deadline_met, 1);
        assert_eq!(c.deadline_misses, 1);
        assert_eq!(c.plant_reported_misses, 1);
        assert_eq!(c.negative_slack, 1);
        assert_eq!(h.deadline_slack.len(), 1);
        assert_eq!(h.deadline_overrun.len(), 1);
        assert!(
            h.deadline_overrun
                .equivalent(h.deadline_overrun.max(), 700_000)
        );
        assert_eq!(c.commands_applied, 2);
        assert_eq!(h.command_to_plant.len(), 2);
        assert_eq!(h.end_to_end.len(), 1);
        assert!(h.end_to_end.equivalent(h.end_to_end.max(), 40_000));
        assert_eq!(c.rejected_by_plant, 2);
        assert_eq!(c.rejected_messages, 2);
        // seq 1 -> 1 (repeat) -> 3 -> 4: one lost (seq 2).
        assert_eq!(c.lost_messages, 1);
        assert!(r.final_tick_seen);
        assert!(!r.flight_complete());
    }

    #[test]
    fn first_report_with_a_command_is_not_counted_as_new() {
        let mut r = Recorder::new(RUN);
        let t = TickReport {
            applied_cmd_seq: 7,
            cmd_received_ns: 10,
            cmd_published_ns: 5,
            state_published_ns: 1,
            ..tick(100)
        };
        r.on_tick(&t);
        assert_eq!(r.histograms.command_to_plant.len(), 0);
        r.on_tick(&TickReport { seq: 101, ..t });
        assert_eq!(r.histograms.command_to_plant.len(), 0);
        r.on_tick(&TickReport {
            seq: 102,
            applied_cmd_seq: 8,
            cmd_received_ns: 20,
            ..t
        });
        assert_eq!(r.histograms.command_to_plant.len(), 1);
        assert_eq!(r.histograms.end_to_end.len(), 1);
    }

    #[test]
    fn command_and_cycle_rules() {
        let mut r = Recorder::new(RUN);
        for i in 0..3 {
            assert!(r.on_command(&command(i)));
        }
        // Unset stamp: not recorded.
        assert!(r.on_command(&GuidanceCommand {
            stamp_state_received_ns: 0,
            ..command(3)
        }));
        assert_eq!(r.histograms.state_to_guidance.len(), 3);
        assert_eq!(r.counters.commands, 4);
        assert_eq!(r.mode, Some(GuidanceMode::Qp));

        assert!(r.on_cycle(&cycle(0, CycleStatus::Initial)));
        assert!(r.on_cycle(&cycle(1, CycleStatus::Corrected)));
        assert!(r.on_cycle(&CycleReport {
            solve_ns: 0,
            linearize_ns: 0,
            ..cycle(2, CycleStatus::GateSkip)
        }));
        assert!(r.on_cycle(&CycleReport {
            fallback_reason: FallbackReason::TimeLimit.as_u8(),
            rejected_messages: 3,
            ..cycle(3, CycleStatus::Fallback)
        }));
        let c = &r.counters;
        assert_eq!(c.guidance_cycles, 4);
        assert_eq!(c.corrections, 1);
        assert_eq!(c.gate_skips, 1);
        assert_eq!(c.fallbacks, 1);
        assert_eq!(c.fallback_reasons["time_limit"], 1);
        assert_eq!(c.fallback_reasons["singular"], 0);
        assert_eq!(c.fallback_reasons.len(), FallbackReason::ALL.len());
        assert_eq!(c.rejected_by_guidance, 3);
        assert_eq!(c.rejected_messages, 3);
        let h = &r.histograms;
        assert_eq!(h.compute.len(), 4);
        assert_eq!(h.compute_predict.len(), 4);
        assert_eq!(h.compute_linearize.len(), 3);
        assert_eq!(h.compute_solve.len(), 3);
        assert!(r.target.is_some());
        assert!(!r.final_cycle_seen);

        // The final report (the guidance saw the last state): seen, not a cycle, no time.
        assert!(r.on_cycle(&CycleReport {
            last: 1,
            compute_ns: 0,
            predict_ns: 0,
            linearize_ns: 0,
            solve_ns: 0,
            rejected_messages: 4,
            ..cycle(4, CycleStatus::Coast)
        }));
        assert!(r.final_cycle_seen);
        let c = &r.counters;
        assert_eq!(c.guidance_cycles, 4);
        assert_eq!(c.lost_messages, 0);
        assert_eq!(c.rejected_by_guidance, 4);
        assert_eq!(r.histograms.compute.len(), 4);
        // One of another run is refused like any report.
        assert!(!r.on_cycle(&CycleReport {
            run_id: RUN + 1,
            last: 1,
            ..cycle(5, CycleStatus::Coast)
        }));
    }

    #[test]
    fn invalid_messages_are_rejected_and_counted() {
        let mut r = Recorder::new(RUN);
        let mut s = state(0, false);
        s.x[0] = f64::NAN;
        assert!(!r.on_state(&s));
        assert!(!r.on_state(&StateSample {
            run_id: RUN ^ 1,
            ..state(1, false)
        }));
        assert!(!r.on_command(&GuidanceCommand {
            n_nodes: 1,
            ..command(0)
        }));
        assert!(!r.on_tick(&TickReport {
            deadline: 9,
            ..tick(0)
        }));
        assert!(!r.on_cycle(&CycleReport {
            status: 77,
            ..cycle(0, CycleStatus::Corrected)
        }));
        assert_eq!(r.counters.rejected_by_monitor, 5);
        assert_eq!(r.counters.ticks, 0);
        assert!(r.last_state.is_none());
        // The plant's and guidance's cumulative counts are added to the monitor's.
        r.on_tick(&TickReport {
            rejected_messages: 4,
            ..tick(0)
        });
        r.on_cycle(&CycleReport {
            rejected_messages: 1,
            ..cycle(0, CycleStatus::Initial)
        });
        assert_eq!(r.counters.rejected_messages, 10);
        assert!(matches!(
            r.last_rejection,
            Some((
                Kind::Cycle,
                RejectReason::InvalidCode {
                    field: "status",
                    ..
                }
            ))
        ));
    }

    /// A state the plant sends again while it waits (the same tick, a new sequence number)
    /// is a resend, not one more sample, and loses nothing.
    #[test]
    fn a_resent_state_is_counted_as_a_resend() {
        let mut r = Recorder::new(RUN);
        r.on_state(&state(0, false));
        r.on_state(&StateSample {
            seq: 1,
            ..state(0, false)
        });
        r.on_state(&StateSample {
            seq: 2,
            tick: 1,
            ..state(1, false)
        });
        assert_eq!(r.counters.state_samples, 2);
        assert_eq!(r.counters.state_resends, 1);
        assert_eq!(r.counters.lost_messages, 0);
    }

    /// A complete flight answered to the end only when its last due tick was met (a
    /// guidance that died leaves the due ticks after its death missed).
    #[test]
    fn a_flight_answered_to_the_end_met_its_last_due_tick() {
        for (last, answered) in [
            (DeadlineOutcome::Met, true),
            (DeadlineOutcome::Missed, false),
        ] {
            let mut r = Recorder::new(RUN);
            r.on_state(&state(0, false));
            r.on_tick(&TickReport {
                deadline: DeadlineOutcome::Met.as_u8(),
                ..tick(0)
            });
            r.on_state(&state(1, true));
            assert!(!r.answered_to_the_end(), "before the final tick report");
            r.on_tick(&TickReport {
                deadline: last.as_u8(),
                last: 1,
                ..tick(1)
            });
            assert!(r.flight_complete());
            assert_eq!(r.answered_to_the_end(), answered, "last due tick {last:?}");
        }
    }

    #[test]
    fn final_state_and_tick_complete_the_flight() {
        let mut r = Recorder::new(RUN);
        r.on_state(&state(0, false));
        r.on_state(&state(1, true));
        assert!(r.final_state_seen && !r.flight_complete());
        r.on_tick(&TickReport { last: 1, ..tick(1) });
        assert!(r.flight_complete());
        assert_eq!(r.last_state.unwrap().seq, 1);
        assert_eq!(r.counters.state_samples, 2);
    }
}
