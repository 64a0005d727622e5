//! What flew each guidance period, tick by tick, as the fault detector is told it: the plant
//! flies the previous answer until the latest one is due (`command_delay_ticks` after the
//! state it answers), then the latest one, or, when it is late in real time, still the
//! previous one: in real time those ticks may have flown either (in lockstep, only the
//! latest). Each tick flies toward the profile at the tick's end time.

use crate::fault_detect::TickCommands;
use crate::gauss::LgGrid;
use crate::profile::ControlProfile;
use crate::settings::PmpcSettings;

/// Periods longer than this many ticks are not simulated (none is: a period is at most
/// 1000 ticks); their commands count as unknown.
const MAX_TICKS: usize = 10_000;

/// What flies the ticks of a period before the latest answer is due.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Before {
    /// Not known: the guidance's first answer came during a flight under way, or there was
    /// none yet.
    Unknown,
    /// Nothing else: the latest answer flies from the period's first tick (the start-up
    /// answer, to the state of tick 0).
    Nothing,
    /// The previous answer, kept in [`FlownCommands::previous`].
    Previous,
}

/// The profiles answered, and a buffer of one period's ticks.
#[derive(Debug, Clone)]
pub(super) struct FlownCommands {
    before: Before,
    /// The answer before the latest one.
    previous: ControlProfile,
    /// The last period's ticks (reused, allocated once).
    ticks: Vec<TickCommands>,
}

impl FlownCommands {
    /// Nothing answered yet; `profile` sizes the buffer.
    pub(super) fn new(profile: &ControlProfile) -> FlownCommands {
        FlownCommands {
            before: Before::Unknown,
            previous: profile.clone(),
            ticks: Vec::new(),
        }
    }

    /// The commands that flew each tick from the sample at `t_last` to the one at `t`, the
    /// latest answer being `latest` (the profile as it was sent); `None` when not known.
    pub(super) fn since(
        &mut self,
        t_last: Option<f64>,
        t: f64,
        latest: &ControlProfile,
        grid: &LgGrid,
        s: &PmpcSettings,
    ) -> Option<&[TickCommands]> {
        let t_last = t_last?;
        let n = ((t - t_last) / s.tick_s).round();
        if self.before == Before::Unknown || !(n >= 1.0 && n <= MAX_TICKS as f64) {
            return None;
        }
        let first_tick = (t_last / s.tick_s).round();
        let delay = s.command_delay_ticks as usize;
        self.ticks.clear();
        for i in 0..n as usize {
            // The plant's tick k flies toward the profile at (k + 1) dt.
            let t_end = (first_tick + (i + 1) as f64) * s.tick_s;
            let new = latest.eval(grid, t_end);
            let tick = match self.before {
                Before::Previous => {
                    let old = self.previous.eval(grid, t_end);
                    let due = i >= delay;
                    std::array::from_fn(|c| match (due, s.commands_may_be_late) {
                        (false, _) => (old[c], old[c]),
                        (true, false) => (new[c], new[c]),
                        (true, true) => (old[c].min(new[c]), old[c].max(new[c])),
                    })
                }
                _ => std::array::from_fn(|c| (new[c], new[c])),
            };
            self.ticks.push(tick);
        }
        Some(&self.ticks)
    }

    /// Records the answer about to be made to a sample: what will fly the next period's
    /// ticks before it is due. `first`: the guidance's first sample; `from_first_tick`: the
    /// answer flies from the next period's first tick. `latest` is the answer before it
    /// (the profile as sent), kept when it is the one flying.
    pub(super) fn answered(&mut self, first: bool, from_first_tick: bool, latest: &ControlProfile) {
        self.before = if from_first_tick {
            Before::Nothing
        } else if first {
            Before::Unknown
        } else {
            self.previous.clone_from(latest);
            Before::Previous
        };
    }
}
