//! Which command flies at which tick, and the deadlines (design 4).
//!
//! Guidance answers the state of every `G`-th tick `j`; that command applies from tick
//! `j + D`, and must be in the plant's hands when that tick starts. The command answering the
//! very first state (tick 0) is the start-up handshake: it applies from tick 0. A command not in
//! hand when due is a deadline miss: the previous profile flies on (a profile is a function
//! of time, so it stays usable) and the late command applies from the first tick that starts
//! after it arrives.

use shared_types::interp::NodeProfile;
use shared_types::messages::GuidanceCommand;

/// The deadline outcome of one tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Deadline {
    /// No command is due at this tick.
    NotDue,
    /// The due command (answering `answers`) was in hand.
    Met {
        /// The tick the command answers.
        answers: u64,
    },
    /// The due command was not in hand.
    Missed {
        /// The tick the missing command answers.
        answers: u64,
    },
}

/// The commands the plant holds and the deadline bookkeeping.
#[derive(Debug, Clone)]
pub struct Schedule {
    period: u64,
    delay: u64,
    active: Option<(GuidanceCommand, NodeProfile)>,
    /// Received, not yet applicable (its due tick is still ahead).
    waiting: Option<GuidanceCommand>,
    misses: u64,
}

impl Schedule {
    /// A schedule for guidance period `period` ticks and delay `delay` ticks (both >= 1).
    pub fn new(period: u32, delay: u32) -> Schedule {
        Schedule {
            period: u64::from(period.max(1)),
            delay: u64::from(delay.max(1)),
            active: None,
            waiting: None,
            misses: 0,
        }
    }

    /// The tick a command answering `answers` applies from.
    pub fn due_tick(&self, answers: u64) -> u64 {
        if answers == 0 {
            0
        } else {
            answers + self.delay
        }
    }

    /// The guidance tick whose command is due at tick `k`, if any.
    pub fn due_at(&self, k: u64) -> Option<u64> {
        if k == 0 {
            return Some(0);
        }
        let j = k.checked_sub(self.delay)?;
        (j > 0 && j % self.period == 0).then_some(j)
    }

    /// Whether tick `k` is a guidance tick (the plant's state of `k` gets an answer).
    pub fn is_guidance_tick(&self, k: u64) -> bool {
        k.is_multiple_of(self.period)
    }

    /// Takes a validated command. Older than what is held (by the tick it answers, then by
    /// sequence) is refused and returns `false`.
    pub fn offer(&mut self, cmd: GuidanceCommand) -> bool {
        let newest = self
            .waiting
            .as_ref()
            .or(self.active.as_ref().map(|(c, _)| c))
            .map(|c| (c.answers_tick, c.seq));
        if let Some(n) = newest
            && (cmd.answers_tick, cmd.seq) <= n
        {
            return false;
        }
        self.waiting = Some(cmd);
        true
    }

    /// At the start of tick `k`: promotes the newest applicable command and judges the
    /// deadline due at `k`.
    pub fn start_tick(&mut self, k: u64) -> Deadline {
        if let Some(w) = self.waiting
            && self.due_tick(w.answers_tick) <= k
        {
            self.active = Some((w, NodeProfile::from_command(&w)));
            self.waiting = None;
        }
        match self.due_at(k) {
            None => Deadline::NotDue,
            Some(j) => {
                let have = self.active.as_ref().map(|(c, _)| c.answers_tick);
                if have.is_some_and(|a| a >= j) {
                    Deadline::Met { answers: j }
                } else {
                    self.misses += 1;
                    Deadline::Missed { answers: j }
                }
            }
        }
    }

    /// The command and profile that fly now.
    pub fn active(&self) -> Option<&(GuidanceCommand, NodeProfile)> {
        self.active.as_ref()
    }

    /// Whether a command answering `j` or later is held (waiting or active).
    pub fn holds(&self, j: u64) -> bool {
        self.waiting.as_ref().is_some_and(|c| c.answers_tick >= j)
            || self
                .active
                .as_ref()
                .is_some_and(|(c, _)| c.answers_tick >= j)
    }

    /// The profile of the newest command held (waiting or active).
    pub fn newest_profile(&self) -> Option<NodeProfile> {
        match (&self.waiting, &self.active) {
            (Some(w), _) => Some(NodeProfile::from_command(w)),
            (None, Some((_, p))) => Some(*p),
            (None, None) => None,
        }
    }

    /// Deadline misses so far.
    pub fn misses(&self) -> u64 {
        self.misses
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(answers: u64, seq: u64) -> GuidanceCommand {
        let mut c = GuidanceCommand::zeroed();
        c.answers_tick = answers;
        c.seq = seq;
        c.n_nodes = 2;
        c.t0_s = 0.0;
        c.tf_s = 10.0;
        c.node_t_s[0] = 2.0;
        c.node_t_s[1] = 8.0;
        c
    }

    #[test]
    fn on_time_late_and_stale_commands() {
        let mut s = Schedule::new(10, 1);
        assert!(s.offer(cmd(0, 1)));
        assert_eq!(s.start_tick(0), Deadline::Met { answers: 0 });
        for k in 1..11 {
            assert_eq!(s.start_tick(k), Deadline::NotDue, "tick {k}");
        }
        // The command answering tick 10 arrives in time for tick 11.
        assert!(s.offer(cmd(10, 2)));
        assert_eq!(s.start_tick(11), Deadline::Met { answers: 10 });
        assert_eq!(s.active().map(|a| a.0.answers_tick), Some(10));
        // The one answering 20 is late: missed at 21, applied from 22.
        for k in 12..21 {
            s.start_tick(k);
        }
        assert_eq!(s.start_tick(21), Deadline::Missed { answers: 20 });
        assert_eq!(s.active().map(|a| a.0.answers_tick), Some(10));
        assert!(s.offer(cmd(20, 3)));
        assert_eq!(s.start_tick(22), Deadline::NotDue);
        assert_eq!(s.active().map(|a| a.0.answers_tick), Some(20));
        assert_eq!(s.misses(), 1);
        // A repeated or older command is refused.
        assert!(!s.offer(cmd(20, 3)));
        assert!(!s.offer(cmd(10, 9)));
    }
}
