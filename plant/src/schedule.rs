//! Which command flies at which tick, and the deadlines (`docs/design.md §4`).
//!
//! Guidance answers the state of every `G`-th tick `j`; that command applies from tick
//! `j + D`, and must be in the plant's hands when that tick starts: in real time at the tick's
//! instant `T0 + (j + D) dt`, whenever the plant process itself gets to it (a plant that wakes
//! late does not make a late command punctual). The command answering the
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
    /// Received, not yet applied, oldest first (`None`s at the end). More than one: a fast
    /// guidance can answer the state of tick `k` before the plant has started tick `k`'s
    /// deadline check, while the answer to `k - D` is still waiting to apply at `k`; a single
    /// slot would let the newer answer overwrite the due one and count a false miss (at G = 1
    /// in real time, that is most ticks' case).
    waiting: [Option<GuidanceCommand>; WAITING],
    misses: u64,
}

/// Commands held before they apply. With `D <= G` at most two matter (one due, one ahead);
/// the oldest is dropped when more arrive.
const WAITING: usize = 4;

impl Schedule {
    /// A schedule for guidance period `period` ticks and delay `delay` ticks (both >= 1).
    pub fn new(period: u32, delay: u32) -> Schedule {
        Schedule {
            period: u64::from(period.max(1)),
            delay: u64::from(delay.max(1)),
            active: None,
            waiting: [None; WAITING],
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

    /// The newest command held, waiting or active.
    fn newest_held(&self) -> Option<&GuidanceCommand> {
        self.waiting
            .iter()
            .rev()
            .flatten()
            .next()
            .or(self.active.as_ref().map(|(c, _)| c))
    }

    /// Takes a validated command. Older than what is held (by the tick it answers, then by
    /// sequence) is refused and returns `false`.
    pub fn offer(&mut self, cmd: GuidanceCommand) -> bool {
        if let Some(n) = self.newest_held()
            && (cmd.answers_tick, cmd.seq) <= (n.answers_tick, n.seq)
        {
            return false;
        }
        match self.waiting.iter().position(Option::is_none) {
            Some(i) => self.waiting[i] = Some(cmd),
            None => {
                self.waiting.rotate_left(1);
                self.waiting[WAITING - 1] = Some(cmd);
            }
        }
        true
    }

    /// At the start of tick `k`: promotes the newest applicable command (older waiting ones
    /// are superseded) and judges the deadline due at `k`. Every command held counts as in
    /// hand (lockstep; see [`Schedule::start_tick_by`] for real time).
    pub fn start_tick(&mut self, k: u64) -> Deadline {
        self.start_tick_by(k, u64::MAX)
    }

    /// [`Schedule::start_tick`] for a tick whose instant is `tick_ns`: only commands published
    /// (`stamp_published_ns`, CLOCK_MONOTONIC) at or before it count as in hand. A command
    /// published later (it reached the plant after the tick's instant, but before a plant that
    /// woke late got to the tick) is a miss at this tick and applies from the next one.
    /// Zero-copy transport: a published sample is in the subscriber's queue, so the publish
    /// stamp is the arrival; the plant's own receive stamp is not, as the plant takes the
    /// commands only when it is awake (it sleeps through the last 100 us before a tick). The
    /// guidance stamps just before it sends (~3 us), so a command stamped within that of the
    /// instant and received after the plant's wake-up drain still misses: a few us of
    /// optimism, against the plant's wake-up lateness (tens of us) of the receive stamp.
    pub fn start_tick_by(&mut self, k: u64, tick_ns: u64) -> Deadline {
        let applicable = self.waiting.iter().rposition(|w| {
            w.is_some_and(|w| self.due_tick(w.answers_tick) <= k && w.stamp_published_ns <= tick_ns)
        });
        if let Some(i) = applicable
            && let Some(w) = self.waiting[i]
        {
            self.active = Some((w, NodeProfile::from_command(&w)));
            self.waiting.rotate_left(i + 1);
            for slot in &mut self.waiting[WAITING - (i + 1)..] {
                *slot = None;
            }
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

    /// Whether a command answering tick `j` or later is held.
    pub fn holds(&self, j: u64) -> bool {
        self.newest_held().is_some_and(|c| c.answers_tick >= j)
    }

    /// The publish stamp of the oldest command held that answers tick `j` or later (the
    /// arrival of a late answer to `j`), if one is held.
    pub fn held_answer_published_ns(&self, j: u64) -> Option<u64> {
        self.waiting
            .iter()
            .flatten()
            .chain(self.active.as_ref().map(|(c, _)| c))
            .filter(|c| c.answers_tick >= j)
            .map(|c| c.stamp_published_ns)
            .min()
    }

    /// The profile of the newest command held (waiting or active).
    pub fn newest_profile(&self) -> Option<NodeProfile> {
        match (self.waiting.iter().rev().flatten().next(), &self.active) {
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

    /// G = 1, D = 1 with a guidance faster than the plant's own tick start: the answer to tick
    /// k arrives before tick k's deadline check, while the answer to k - 1 still waits to
    /// apply at k. Both are kept; each applies at its due tick; no miss.
    #[test]
    fn an_early_answer_does_not_displace_the_due_one() {
        let mut s = Schedule::new(1, 1);
        assert!(s.offer(cmd(0, 1)));
        assert_eq!(s.start_tick(0), Deadline::Met { answers: 0 });
        assert!(s.offer(cmd(1, 2)));
        for k in 2..50 {
            // The answer to k-1 arrived during tick k-1; the answer to k arrives now, before
            // the check of tick k.
            assert!(s.offer(cmd(k, k + 1)));
            assert_eq!(
                s.start_tick(k),
                Deadline::Met { answers: k - 1 },
                "tick {k}"
            );
            assert_eq!(s.active().map(|a| a.0.answers_tick), Some(k - 1));
            assert!(s.holds(k));
        }
        assert_eq!(s.misses(), 0);
        // A late answer still applies from the first tick after it arrives, superseding
        // the older one that waits.
        assert_eq!(s.start_tick(50), Deadline::Met { answers: 49 });
        assert_eq!(s.start_tick(51), Deadline::Missed { answers: 50 });
        assert!(s.offer(cmd(50, 60)));
        assert!(s.offer(cmd(51, 61)));
        assert_eq!(s.start_tick(52), Deadline::Met { answers: 51 });
        assert_eq!(s.active().map(|a| a.0.answers_tick), Some(51));
        assert_eq!(s.misses(), 1);
    }

    /// Real time: the answer to tick 10 was published 1 us after tick 11's instant. A plant
    /// that reaches tick 11 late already holds it, but it was not in hand at the instant:
    /// a miss at 11 (its lateness is known from the stamp), applied from 12.
    #[test]
    fn a_command_published_after_the_tick_instant_is_late_even_for_a_late_plant() {
        let ms = 1_000_000u64;
        let mut s = Schedule::new(10, 1);
        let mut first = cmd(0, 1);
        first.stamp_published_ns = 0;
        assert!(s.offer(first));
        assert_eq!(s.start_tick_by(0, 0), Deadline::Met { answers: 0 });
        for k in 1..11 {
            assert_eq!(s.start_tick_by(k, k * 10 * ms), Deadline::NotDue);
        }
        let mut late = cmd(10, 2);
        late.stamp_published_ns = 110 * ms + 1_000;
        assert!(s.offer(late));
        assert_eq!(
            s.start_tick_by(11, 110 * ms),
            Deadline::Missed { answers: 10 }
        );
        assert_eq!(s.active().map(|a| a.0.answers_tick), Some(0));
        assert_eq!(s.held_answer_published_ns(10), Some(110 * ms + 1_000));
        assert_eq!(s.start_tick_by(12, 120 * ms), Deadline::NotDue);
        assert_eq!(s.active().map(|a| a.0.answers_tick), Some(10));
        assert_eq!(s.misses(), 1);
        // Published at the instant itself: in hand.
        let mut on_time = cmd(20, 3);
        on_time.stamp_published_ns = 210 * ms;
        assert!(s.offer(on_time));
        for k in 13..21 {
            s.start_tick_by(k, k * 10 * ms);
        }
        assert_eq!(s.start_tick_by(21, 210 * ms), Deadline::Met { answers: 20 });
        assert_eq!(s.misses(), 1);
    }
}
