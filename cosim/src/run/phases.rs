//! Where a lone `cosim run`'s wall time goes: a stopwatch on the monotonic clock whose laps
//! are added to the phases of `cosim.json` (`shared_types::records::RunPhases`).

use std::time::Instant;

pub use shared_types::records::RunPhases;

/// The phases measured so far, and the instant the current phase started.
#[derive(Debug, Clone, Copy)]
pub struct Stopwatch {
    start: Instant,
    lap: Instant,
    /// The phases measured so far.
    pub phases: RunPhases,
}

impl Stopwatch {
    /// A stopwatch started now, every phase at 0.
    pub fn start() -> Stopwatch {
        let now = Instant::now();
        Stopwatch {
            start: now,
            lap: now,
            phases: RunPhases::default(),
        }
    }

    /// Ends the current phase at `end`: its time since the last lap is added to the phase
    /// `pick` chooses, and the next phase starts at `end`.
    pub fn lap_at(&mut self, end: Instant, pick: fn(&mut RunPhases) -> &mut f64) {
        *pick(&mut self.phases) += end.saturating_duration_since(self.lap).as_secs_f64();
        self.lap = self.lap.max(end);
    }

    /// Ends the current phase now ([`Stopwatch::lap_at`]).
    pub fn lap(&mut self, pick: fn(&mut RunPhases) -> &mut f64) {
        self.lap_at(Instant::now(), pick);
    }

    /// The phases, with `total` the time since [`Stopwatch::start`].
    pub fn total(&self) -> RunPhases {
        RunPhases {
            total: self.start.elapsed().as_secs_f64(),
            ..self.phases
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn laps_add_to_their_phase_and_sum_to_the_total() {
        let mut w = Stopwatch::start();
        let t0 = w.lap;
        w.lap_at(t0 + Duration::from_millis(10), |p| &mut p.prepare);
        w.lap_at(t0 + Duration::from_millis(30), |p| &mut p.reference_check);
        w.lap_at(t0 + Duration::from_millis(35), |p| &mut p.prepare);
        assert!((w.phases.prepare - 0.015).abs() < 1e-9, "{:?}", w.phases);
        assert!((w.phases.reference_check - 0.020).abs() < 1e-9);
        assert_eq!(w.phases.flight, 0.0);
        // An end before the last lap (a clock read out of order) adds nothing.
        w.lap_at(t0, |p| &mut p.flight);
        assert_eq!(w.phases.flight, 0.0);
        std::thread::sleep(Duration::from_millis(1));
        let total = w.total().total;
        assert!(total >= 0.001, "{total}");
    }
}
