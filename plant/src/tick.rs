//! One plant tick, without I/O or a clock: take the due command, fly the model one tick, fill
//! the state sample and the tick report. The plant process, the IPC-free closed loop of the
//! tests and the allocation test fly their ticks with [`PlantTick::step`], so they fly the
//! same plant.
//!
//! What needs a clock or a peer stays with the caller: when the tick starts ([`TickTime`]),
//! the receive stamps, the rejected-message count and the overrun of the tick report, and
//! publishing and writing the sample and the report.

use shared_types::clock::diff_ns;
use shared_types::messages::{DeadlineOutcome, GuidanceCommand, StateSample, TickReport};
use shared_types::scenario::Scenario;
use shared_types::state::Control;

use crate::model::{PlantModel, TickResult};
use crate::schedule::{Deadline, Schedule};

/// When a tick starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickTime {
    /// Lockstep: no wall-clock instant; every command held counts as in hand.
    Lockstep,
    /// Real time: the tick's instant and how late the plant woke for it.
    Realtime {
        /// The tick's instant, CLOCK_MONOTONIC ns (`T0 + k dt`).
        deadline_ns: u64,
        /// How late the plant woke for the tick, ns.
        lateness_ns: i64,
    },
}

/// What one tick flew and reported.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickOutcome {
    /// The model's tick.
    pub result: TickResult,
    /// The command that flew the tick.
    pub cmd: GuidanceCommand,
    /// The command flew its first tick here.
    pub new_cmd: bool,
    /// The tick report, complete but for what the caller knows: `cmd_received_ns` (for a
    /// new command), `rejected_messages` and `overrun_ns`, all 0 here.
    pub report: TickReport,
}

/// A tick that cannot be flown.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TickError {
    /// No command was ever applied (the start-up command is missing).
    #[error("no command to fly at tick {tick}")]
    NoCommand {
        /// The tick.
        tick: u64,
    },
}

/// The plant between two ticks: the model, the commands it holds, and the state sample it
/// last produced (the one to publish; the caller stamps its `seq` and times).
#[derive(Debug, Clone)]
pub struct PlantTick {
    /// The simulated vehicle.
    pub model: PlantModel,
    /// The commands held and the deadline bookkeeping.
    pub sched: Schedule,
    /// The state at the end of the last tick (at tick 0: the initial state).
    pub sample: StateSample,
    run_id: u64,
    saturated_ticks: u64,
    last_applied_seq: u64,
    /// No initial deflection in the scenario: the actuator starts where the start-up command
    /// puts it ([`PlantTick::take_start_command`]).
    follows_start: bool,
}

impl PlantTick {
    /// The plant of a validated scenario at tick 0, its samples and reports tagged `run_id`.
    pub fn new(s: &Scenario, run_id: u64) -> PlantTick {
        let initial = s.actuator.initial_deflection();
        let model = PlantModel::new(s, initial.unwrap_or_else(Control::zeros));
        let sched = Schedule::new(s.guidance.period_ticks, s.plant.deadline_ticks);
        let mut sample = StateSample::zeroed();
        sample.run_id = run_id;
        sample.engine_on = 1;
        sample.x.copy_from_slice(model.x.as_slice());
        sample.accel_sensed = model.sensed_now();
        let u = model.actuator_position();
        sample.u_applied = [u[0], u[1]];
        PlantTick {
            model,
            sched,
            sample,
            run_id,
            saturated_ticks: 0,
            last_applied_seq: 0,
            follows_start: initial.is_none(),
        }
    }

    /// Without an initial deflection in the scenario: puts the actuator where the newest held
    /// command at time 0 flies through the actuator chain (bounds, loss of effectiveness), as
    /// if it had followed the steering before the flight; once, when the start-up command
    /// (the answer to the state of tick 0) is in hand, before the first tick. The state of
    /// tick 0 then carries that deflection (and its sensed acceleration). With an initial
    /// deflection the actuator stays where the scenario put it.
    pub fn take_start_command(&mut self) {
        if !self.follows_start {
            return;
        }
        if let Some(w) = self.sched.newest_profile() {
            self.model.start_actuator_following(w.eval(0.0));
            let u = self.model.actuator_position();
            self.sample.u_applied = [u[0], u[1]];
            self.sample.accel_sensed = self.model.sensed_now();
        }
    }

    /// Ticks with a saturated actuator so far.
    pub fn saturated_ticks(&self) -> u64 {
        self.saturated_ticks
    }

    /// Flies tick `model.tick`: applies the command due (judging its deadline), steps the
    /// model, and updates [`PlantTick::sample`] to the state at the end of the tick.
    ///
    /// `now_ns` (CLOCK_MONOTONIC) is called only in real time, for a due command not even
    /// held yet: its slack is the lateness so far.
    pub fn step(
        &mut self,
        time: TickTime,
        now_ns: impl FnOnce() -> u64,
    ) -> Result<TickOutcome, TickError> {
        let k = self.model.tick;
        let deadline = match time {
            TickTime::Realtime { deadline_ns, .. } => self.sched.start_tick_by(k, deadline_ns),
            TickTime::Lockstep => self.sched.start_tick(k),
        };
        let Some((cmd, profile)) = self.sched.active().map(|(c, p)| (*c, *p)) else {
            return Err(TickError::NoCommand { tick: k });
        };
        let (deadline_code, slack) = self.judge(deadline, time, &cmd, now_ns);
        let res = self.model.step(&profile);
        self.saturated_ticks += u64::from(res.saturated);

        let sample = &mut self.sample;
        sample.tick = self.model.tick;
        sample.t_s = if res.last {
            res.t_end_s
        } else {
            self.model.time_of(self.model.tick)
        };
        sample.x.copy_from_slice(res.x.as_slice());
        sample.accel_sensed = res.accel_sensed;
        sample.u_applied = [res.u_applied[0], res.u_applied[1]];
        sample.engine_on = u8::from(!res.last);
        sample.last = u8::from(res.last);
        sample.applied_cmd_seq = cmd.seq;
        let new_cmd = cmd.seq != self.last_applied_seq;
        self.last_applied_seq = cmd.seq;

        let mut rep = TickReport::zeroed();
        rep.run_id = self.run_id;
        rep.seq = k + 1;
        rep.tick = k;
        rep.wake_lateness_ns = match time {
            TickTime::Realtime { lateness_ns, .. } => lateness_ns,
            TickTime::Lockstep => 0,
        };
        rep.applied_cmd_seq = cmd.seq;
        rep.applied_answers_tick = cmd.answers_tick;
        rep.deadline = deadline_code.as_u8();
        rep.deadline_slack_ns = slack;
        if new_cmd {
            rep.cmd_published_ns = cmd.stamp_published_ns;
            rep.state_published_ns = cmd.stamp_state_published_ns;
        }
        rep.misses = self.sched.misses();
        rep.saturated = u8::from(res.saturated);
        rep.last = u8::from(res.last);
        Ok(TickOutcome {
            result: res,
            cmd,
            new_cmd,
            report: rep,
        })
    }

    /// The deadline outcome and slack of a tick. Slack: the tick's instant less the due
    /// command's arrival (its publish stamp, see `Schedule::start_tick_by`): >= 0 when met,
    /// < 0 when missed (for a command not even held yet, the lateness so far).
    fn judge(
        &self,
        deadline: Deadline,
        time: TickTime,
        cmd: &GuidanceCommand,
        now_ns: impl FnOnce() -> u64,
    ) -> (DeadlineOutcome, i64) {
        match (deadline, time) {
            (Deadline::NotDue, _) => (DeadlineOutcome::NotDue, 0),
            (Deadline::Met { .. }, TickTime::Lockstep) => (DeadlineOutcome::Met, 0),
            (Deadline::Met { .. }, TickTime::Realtime { deadline_ns, .. }) => (
                DeadlineOutcome::Met,
                diff_ns(deadline_ns, cmd.stamp_published_ns),
            ),
            // Lockstep has no wall-clock deadline (a miss there means no guidance is left).
            (Deadline::Missed { .. }, TickTime::Lockstep) => (DeadlineOutcome::Missed, -1),
            (Deadline::Missed { answers }, TickTime::Realtime { deadline_ns, .. }) => (
                DeadlineOutcome::Missed,
                diff_ns(
                    deadline_ns,
                    self.sched
                        .held_answer_published_ns(answers)
                        .unwrap_or_else(now_ns),
                )
                .min(-1),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::messages::GuidanceCommand;

    /// A start-up command: a constant profile to well beyond the test's ticks.
    fn start_command(seq: u64, answers: u64) -> GuidanceCommand {
        let mut c = GuidanceCommand::zeroed();
        c.run_id = 7;
        c.seq = seq;
        c.answers_tick = answers;
        c.set_profile(0.0, 100.0, &[10.0, 90.0], &[[0.1, 0.0], [0.1, 0.0]])
            .unwrap();
        c
    }

    #[test]
    fn a_tick_flies_the_held_command_and_reports_it() {
        let s = Scenario::default();
        let mut p = PlantTick::new(&s, 7);
        assert_eq!(p.sample.run_id, 7);
        assert_eq!(p.sample.engine_on, 1);
        assert_eq!(
            p.step(TickTime::Lockstep, || 0),
            Err(TickError::NoCommand { tick: 0 })
        );
        assert!(p.sched.offer(start_command(1, 0)));
        p.take_start_command();
        let out = p.step(TickTime::Lockstep, || 0).unwrap();
        assert!(out.new_cmd);
        assert_eq!(out.cmd.seq, 1);
        assert_eq!(p.sample.tick, 1);
        assert_eq!(p.sample.applied_cmd_seq, 1);
        assert_eq!(p.sample.t_s, p.model.time_of(1));
        assert_eq!(out.report.tick, 0);
        assert_eq!(out.report.seq, 1);
        assert_eq!(out.report.deadline, DeadlineOutcome::Met.as_u8());
        assert_eq!(out.report.run_id, 7);
        // The second tick flies the same command: not new, no deadline due.
        let out = p.step(TickTime::Lockstep, || 0).unwrap();
        assert!(!out.new_cmd);
        assert_eq!(out.report.cmd_published_ns, 0);
        assert_eq!(out.report.deadline, DeadlineOutcome::NotDue.as_u8());
    }

    /// The state of tick 0 carries the deflection the actuator starts at: the scenario's, or
    /// the start-up command's through the chain (loss of effectiveness, then bounds), never
    /// the bare command.
    #[test]
    fn the_first_state_carries_the_start_deflection() {
        let mut s = Scenario::default();
        s.perturbation = s.perturbation.with_kc(0.55);
        let mut c = start_command(1, 0);
        let big = 100_f64.to_radians();
        c.set_profile(0.0, 100.0, &[10.0, 90.0], &[[big, 0.1], [big, 0.1]])
            .unwrap();
        let mut p = PlantTick::new(&s, 7);
        assert_eq!(p.sample.u_applied, [0.0, 0.0]);
        assert!(p.sched.offer(c));
        p.take_start_command();
        assert_eq!(p.sample.u_applied, [0.55 * big, 0.55 * 0.1]);
        assert_eq!(p.sample.accel_sensed, p.model.sensed_now());
        let out = p.step(TickTime::Lockstep, || 0).unwrap();
        assert!(out.result.u_applied[0] <= 60_f64.to_radians());

        s.actuator.initial_alpha_deg = Some(-5.0);
        s.actuator.initial_beta_deg = Some(2.0);
        let mut p = PlantTick::new(&s, 7);
        let given = [(-5_f64).to_radians(), 2_f64.to_radians()];
        assert_eq!(p.sample.u_applied, given);
        assert!(p.sched.offer(c));
        p.take_start_command();
        assert_eq!(p.sample.u_applied, given, "the scenario's deflection stays");
    }

    #[test]
    fn a_real_time_miss_of_a_command_not_held_has_the_lateness_so_far() {
        let mut s = Scenario::default();
        s.guidance.period_ticks = 1;
        s.plant.deadline_ticks = 1;
        let mut p = PlantTick::new(&s, 7);
        let mut c = start_command(1, 0);
        c.stamp_published_ns = 500;
        assert!(p.sched.offer(c));
        let met = TickTime::Realtime {
            deadline_ns: 1_000,
            lateness_ns: 3,
        };
        let out = p
            .step(met, || panic!("no clock read for a met deadline"))
            .unwrap();
        assert_eq!(out.report.deadline_slack_ns, 500);
        assert_eq!(out.report.wake_lateness_ns, 3);
        // Tick 1: the answer to tick 0 was the start-up command; tick 2 needs the answer to
        // tick 1, which never came.
        p.step(met, || 0).unwrap();
        let late = TickTime::Realtime {
            deadline_ns: 2_000,
            lateness_ns: 0,
        };
        let out = p.step(late, || 2_250).unwrap();
        assert_eq!(out.report.deadline, DeadlineOutcome::Missed.as_u8());
        assert_eq!(out.report.deadline_slack_ns, -250);
        assert_eq!(out.report.misses, 1);
    }
}
