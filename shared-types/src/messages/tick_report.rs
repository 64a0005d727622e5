//! The plant's report of one tick: its timing and the command it applied.

use super::*;

wire_message! {
    /// Plant → monitor: timing and bookkeeping of one plant tick (service
    /// [`TICK_REPORT`](crate::service::TICK_REPORT)), published every tick.
    pub struct TickReport: "pmpc_cosim::TickReport::v1" {
        /// Run id hash ([`RunId::hash`](crate::service::RunId::hash)).
        pub run_id: u64,
        /// Message sequence number of the plant's tick-report publisher, from 0.
        pub seq: u64,
        /// Plant tick index (same as the `StateSample::tick` of this tick).
        pub tick: u64,
        /// Actual wake-up time minus scheduled tick start, ns (negative = woke early).
        pub wake_lateness_ns: i64,
        /// How far the tick's work ran past its period, ns (0 if it finished in time).
        pub overrun_ns: i64,
        /// `seq` of the command flown in this tick (0 before the first command).
        pub applied_cmd_seq: u64,
        /// `answers_tick` of the command flown in this tick (0 before the first command).
        pub applied_answers_tick: u64,
        /// Deadline slack of the command due in this tick, ns: in real time the tick's instant
        /// less the command's publish stamp (negative exactly when missed; for a command not
        /// held yet, how late it is so far); in lockstep 0 when met, -1 when missed; 0 when
        /// `deadline` is not-due.
        pub deadline_slack_ns: i64,
        /// When the plant took the applied command from its subscriber, CLOCK_MONOTONIC ns
        /// (0 before the first command).
        pub cmd_received_ns: u64,
        /// `stamp_published_ns` of the applied command, CLOCK_MONOTONIC ns.
        pub cmd_published_ns: u64,
        /// `stamp_published_ns` of the state the applied command answered, CLOCK_MONOTONIC ns.
        pub state_published_ns: u64,
        /// Cumulative count of received messages the plant rejected (invalid or another run).
        pub rejected_messages: u64,
        /// Cumulative count of missed command deadlines.
        pub misses: u64,
        /// [`DeadlineOutcome`] code: 0 = no command due this tick, 1 = met, 2 = missed.
        pub deadline: u8,
        /// 1 if a control hit its magnitude or rate limit in this tick, 0 otherwise.
        pub saturated: u8,
        /// 1 = report of the final tick (cut-off), no more reports follow.
        pub last: u8,
        /// Always 0.
        pub _reserved: [u8; 5],
    }
}

impl TickReport {
    /// An all-zero report.
    pub const fn zeroed() -> Self {
        TickReport {
            run_id: 0,
            seq: 0,
            tick: 0,
            wake_lateness_ns: 0,
            overrun_ns: 0,
            applied_cmd_seq: 0,
            applied_answers_tick: 0,
            deadline_slack_ns: 0,
            cmd_received_ns: 0,
            cmd_published_ns: 0,
            state_published_ns: 0,
            rejected_messages: 0,
            misses: 0,
            deadline: 0,
            saturated: 0,
            last: 0,
            _reserved: [0; 5],
        }
    }

    decoded_codes!(deadline: DeadlineOutcome);

    /// Checks the run id and the enum/flag codes.
    pub fn is_valid(&self, run_id: u64) -> Result<(), RejectReason> {
        check_run(run_id, self.run_id)?;
        self.deadline()?;
        check_flags(&[("saturated", self.saturated), ("last", self.last)])?;
        Ok(())
    }
}
