//! Why a flight's secondary pursuit ended where it did, read from its `commands.csv`: the
//! guidance's last cycle that brought the secondary conditions at least one tolerance closer,
//! and what the cycle after it met: a fault detected (the degraded correction pursues the
//! primary miss alone), the end of the pursuit `guidance.coast_s` before cut-off, or nothing
//! (a stall: no step of the pursuit gained a tolerance any more).
//!
//! Why it is said: a missed secondary condition's line quotes the best achievable from the
//! same state; where the flight ends far from it, the engineer reading the line needs to know
//! whether the guidance ran out of time, lost an actuator or stalled, and these are three
//! different fixes.

use shared_types::records::CommandRow;
use shared_types::scenario::Scenario;
use shared_types::state::Condition;

/// One guidance cycle as the pursuit analysis reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PursuitCycle {
    /// Time of the state the cycle answers, s.
    pub t_s: f64,
    /// The cycle's predicted cut-off, s.
    pub tf_s: f64,
    /// The largest predicted secondary miss at the cycle's start, in gate tolerances (0 when
    /// the scenario has no secondary condition).
    pub secondary: f64,
    /// An axis was flown by its fault model (a detected fault).
    pub degraded: bool,
    /// Linear mode: the cycle pinned a command value of its secondary step at a bound or a
    /// change at the rate limit.
    pub pinned: bool,
    /// The cycle made at least one correction.
    pub corrected: bool,
}

impl PursuitCycle {
    /// The cycle of one `commands.csv` row, judged with scenario `s`'s secondary conditions
    /// and tolerances.
    pub fn from_row(r: &CommandRow, s: &Scenario) -> PursuitCycle {
        let t = &s.guidance.tolerances;
        let secondary = s
            .secondary()
            .iter()
            .map(|&c| {
                let (miss, tol) = match c {
                    Condition::H => (r.miss_h_m, t.h_m),
                    Condition::Lon => (r.miss_lon_deg, t.lon_deg),
                    Condition::Lat => (r.miss_lat_deg, t.lat_deg),
                    Condition::V => (r.miss_V_mps, t.v_mps),
                    Condition::Gamma => (r.miss_gamma_deg, t.gamma_deg),
                    Condition::Chi => (r.miss_chi_deg, t.chi_deg),
                };
                miss.abs() / tol
            })
            .fold(0.0, f64::max);
        let faulted = |m: &Option<String>| m.as_deref().is_some_and(|m| m != "follows");
        PursuitCycle {
            t_s: r.t_s,
            tf_s: r.tf_s,
            secondary,
            degraded: faulted(&r.alpha_model) || faulted(&r.beta_model),
            pinned: r.secondary_pins.is_some_and(|n| n > 0),
            corrected: r.corrections > 0,
        }
    }
}

/// What ended the pursuit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PursuitStop {
    /// A fault was detected: the degraded correction minimises the primary miss alone.
    Fault,
    /// Less than `guidance.coast_s` (and a guidance period) was left to cut-off.
    TooLate {
        /// Time to cut-off at the first cycle that gained nothing, s.
        t_go_s: f64,
    },
    /// Time was left, and no step gained a tolerance any more.
    Stalled {
        /// Time to cut-off at the first cycle that gained nothing, s.
        t_go_s: f64,
    },
}

/// How a flight's secondary pursuit ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PursuitEnd {
    /// The last cycle that gained a tolerance, s (`None`: none did after the start).
    pub last_gain_s: Option<f64>,
    /// The first cycle after it (where the pursuit had ended), s.
    pub ended_s: f64,
    /// The predicted secondary miss there, in gate tolerances.
    pub secondary: f64,
    /// Why.
    pub stop: PursuitStop,
    /// Cycles from the start that pinned a secondary step at a bound or the rate limit, and
    /// cycles from the
    /// start (linear mode's records; the pins are 0 in QP mode).
    pub pinned: (usize, usize),
}

/// How the secondary pursuit of the cycles after `from_s` ended (`None`: no secondary
/// condition, no cycle after `from_s`, or the secondary conditions met at the end).
pub fn pursuit_end(cycles: &[PursuitCycle], s: &Scenario, from_s: f64) -> Option<PursuitEnd> {
    if s.secondary().is_empty() {
        return None;
    }
    let after: Vec<&PursuitCycle> = cycles.iter().filter(|c| c.t_s >= from_s).collect();
    let last = after.last()?;
    if last.secondary <= 1.0 {
        return None;
    }
    // A gain: a cycle that corrected, and the next one starts at least one tolerance closer
    // (a prediction that moves on its own, in the coast or at a thrust change, is none).
    let gain = after
        .windows(2)
        .rposition(|w| w[0].corrected && w[1].secondary <= w[0].secondary - 1.0);
    let (last_gain_s, ended) = match gain {
        Some(i) => (Some(after[i].t_s), after[i + 1]),
        None => (None, after[0]),
    };
    let t_go_s = ended.tf_s - ended.t_s;
    let stop = if ended.degraded {
        PursuitStop::Fault
    } else if t_go_s <= s.guidance.coast_s + s.guidance_period_s() {
        PursuitStop::TooLate { t_go_s }
    } else {
        PursuitStop::Stalled { t_go_s }
    };
    Some(PursuitEnd {
        last_gain_s,
        ended_s: ended.t_s,
        secondary: ended.secondary,
        stop,
        pinned: (after.iter().filter(|c| c.pinned).count(), after.len()),
    })
}

impl PursuitEnd {
    /// The sentence a missed secondary condition's line ends with, for scenario `s`:
    /// `its pursuit stalled at t = 39.9 s with 5.8 s to go: from t = 39.4 s no correction
    /// gained a gate tolerance ...`.
    pub fn sentence(&self, s: &Scenario) -> String {
        let names: Vec<String> = s.secondary().iter().map(|c| c.to_string()).collect();
        let what = names.join(", ");
        let gained = match self.last_gain_s {
            Some(t) => {
                format!("its last correction that gained a tolerance of {what} was at t = {t:.1} s")
            }
            None => format!("no correction gained a tolerance of {what}"),
        };
        let at = format!(
            "at t = {:.1} s ({} gate tolerances predicted)",
            self.ended_s,
            super::format::sig(self.secondary).trim_start_matches('+')
        );
        let why = match self.stop {
            PursuitStop::Fault => format!(
                "the pursuit ended {at} with a detected fault: the degraded correction \
                 minimises the primary miss alone; {gained}"
            ),
            PursuitStop::TooLate { t_go_s } => format!(
                "the pursuit ran out of time {at}, {t_go_s:.1} s before cut-off: the guidance \
                 stops correcting guidance.coast_s = {} s before cut-off, and {gained}",
                s.guidance.coast_s
            ),
            PursuitStop::Stalled { t_go_s } => {
                let late = if t_go_s <= s.guidance.secondary_stop_s {
                    format!(
                        ", in the last guidance.secondary_stop_s = {} s, where its steps keep \
                         the primary conditions inside the gate",
                        s.guidance.secondary_stop_s
                    )
                } else {
                    String::new()
                };
                format!(
                    "the pursuit stalled {at} with {t_go_s:.1} s to go{late}: {gained}, and \
                     from there no capped secondary step gained one (a local optimum of its \
                     linearised steps)"
                )
            }
        };
        let (pinned, cycles) = self.pinned;
        if pinned > 0 {
            format!(
                "{why}; {pinned} of {cycles} cycles pinned the linear mode's secondary step \
                 inside an actuator bound or its rate limit (it has no inequality constraints; \
                 the QP mode, which carries the bounds and the rate limit, is the comparison)"
            )
        } else {
            why
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cycle at `t_s` with cut-off `tf_s` and secondary miss `secondary` tolerances.
    fn cycle(t_s: f64, tf_s: f64, secondary: f64) -> PursuitCycle {
        PursuitCycle {
            t_s,
            tf_s,
            secondary,
            degraded: false,
            pinned: false,
            corrected: true,
        }
    }

    /// The three ends, told apart by the cycle after the last gain: time left (a stall, said
    /// to be in the drift-free window within secondary_stop_s of cut-off), less than coast_s
    /// plus a period left, a fault; none before the start or when met.
    #[test]
    fn the_cycle_after_the_last_gain_says_why_the_pursuit_ended() {
        let s = Scenario::default();
        // Gains until 31.0 s, then 0.5 tolerance a cycle (no gain) with 14 s to go.
        let mut c = vec![
            cycle(29.9, 46.0, 0.0),
            cycle(30.0, 45.0, 500.0),
            cycle(30.5, 45.0, 300.0),
            cycle(31.0, 45.0, 200.0),
            cycle(31.5, 45.0, 199.5),
            cycle(32.0, 45.0, 199.0),
        ];
        let e = pursuit_end(&c, &s, 30.0).expect("a secondary miss");
        assert_eq!(e.last_gain_s, Some(30.5));
        assert_eq!(e.ended_s, 31.0);
        assert!(
            matches!(e.stop, PursuitStop::Stalled { t_go_s } if t_go_s == 14.0),
            "{e:?}"
        );
        let line = e.sentence(&s);
        assert!(
            line.contains("stalled at t = 31.0 s") && line.contains("14.0 s to go"),
            "{line}"
        );
        assert!(
            !line.contains("pinned") && !line.contains("secondary_stop_s"),
            "{line}"
        );

        // The same cycles with cut-off at `tf_s`: their end and its sentence.
        let with_cutoff = |c: &mut Vec<PursuitCycle>, tf_s: f64| {
            for x in c.iter_mut() {
                x.tf_s = tf_s;
            }
            let e = pursuit_end(c, &s, 30.0).expect("a secondary miss");
            (e, e.sentence(&s))
        };
        // Ending 4 s before cut-off: a stall in the drift-free window.
        let (e, line) = with_cutoff(&mut c, 35.0);
        assert!(matches!(e.stop, PursuitStop::Stalled { .. }), "{e:?}");
        assert!(line.contains("secondary_stop_s = 5 s"), "{line}");
        // Ending 2.05 s before cut-off: within coast_s and a period.
        let (e, line) = with_cutoff(&mut c, 33.05);
        assert!(matches!(e.stop, PursuitStop::TooLate { .. }), "{e:?}");
        assert!(line.contains("coast_s = 2 s"), "{line}");

        // A fault detected at the first cycle that gained nothing.
        c[3].degraded = true;
        let e = pursuit_end(&c, &s, 30.0).expect("a secondary miss");
        assert_eq!(e.stop, PursuitStop::Fault);

        // Pinned cycles (linear mode) are named.
        c[4].pinned = true;
        let line = pursuit_end(&c, &s, 30.0)
            .expect("a secondary miss")
            .sentence(&s);
        assert!(line.contains("1 of 5 cycles pinned"), "{line}");

        // A drop in a cycle that made no correction is no gain.
        let mut coasting = c.clone();
        coasting[2].corrected = false;
        let e = pursuit_end(&coasting, &s, 30.0).expect("a secondary miss");
        assert_eq!(e.last_gain_s, Some(30.0), "{e:?}");

        // No gain at all after the start: the pursuit ended at the start.
        let flat = [cycle(30.0, 45.0, 100.0), cycle(30.5, 45.0, 100.0)];
        let e = pursuit_end(&flat, &s, 30.0).expect("a secondary miss");
        assert_eq!((e.last_gain_s, e.ended_s), (None, 30.0));
        assert!(
            e.sentence(&s).contains("no correction gained"),
            "{}",
            e.sentence(&s)
        );

        // Met at the end, or nothing after the start: nothing to explain.
        let met = [cycle(30.0, 45.0, 100.0), cycle(30.5, 45.0, 0.5)];
        assert_eq!(pursuit_end(&met, &s, 30.0), None);
        assert_eq!(pursuit_end(&flat, &s, 40.0), None);
    }
}
