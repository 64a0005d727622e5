//! Actuator fault detection (beyond the paper): per axis, from the angle the
//! guidance commanded and the angle the plant flew (the sensed thrust direction), tell that
//! the deflection no longer follows the command: held (lock in place), zero (float) or driven
//! to a bound (hard-over), and which model of the axis to predict with from then on.
//!
//! A healthy axis flies `clamp(kc u_cmd)` through its rate limit, with an effectiveness `kc`
//! the guidance estimates separately. The detector therefore accepts, as "follows", any
//! flown angle that some gain in [`GAIN_RANGE`] explains: inside the bounded interval
//! `clamp([k_lo, k_hi] u_cmd)` (give or take [`TOLERANCE_RAD`]), or slewing toward it at the
//! rate limit. A loss of effectiveness inside that range, a saturation at a bound the command
//! reaches for, and a rate-limited slew are all "follows". Two signatures are faults:
//!
//! - *inconsistent*: the flown angle is outside the interval and not slewing toward it, on
//!   every sample for [`PERSIST_S`];
//! - *still*: the flown angle has not moved (within [`STILL_RAD`]) for [`STILL_S`] while the
//!   command moved by [`STILL_CMD_RAD`] or more (a lock whose held angle a gain in the range
//!   still explains), unless the axis is saturated at a bound the command reaches past.
//!
//! The fault is then classified from where the angle is: at 0 a float, at a bound a
//! hard-over, anywhere else (not moving) a lock in place; one still slewing toward 0 is
//! classified once it stops there (float) or passes it (hard-over).
//!
//! **Detection time** (unit-tested on constructed histories, sampled at the guidance period
//! `T`): a lock, float or hard-over is detected at the first sample at least [`PERSIST_S`]
//! after the first inconsistent sample, that is within `PERSIST_S + T` of the flown angle
//! leaving what the command explains (a hard-over slewing away from the command leaves it
//! after `((k_hi - 1) |u(t_F)| + TOLERANCE_RAD) / rate`, under 0.8 s for 15 deg); a lock that a gain in range still explains, within
//! `STILL_S + T` of the command moving [`STILL_CMD_RAD`] away from where it was at the fault.
//! A float or hard-over that must first slew through 0 (from the other side of 0) adds that
//! slew, `|u(t_F)| / rate` (3 s at most for 60 deg at 20 deg/s). An axis whose fault the
//! command never exposes (a lock at the commanded angle and a command that stays there) is
//! not detected, and needs no other model.

use crate::predict::AxisModel;

/// Gains that a healthy (or merely less or more effective) axis may fly with: wider than the
/// paper's loss-of-effectiveness cases (0.55 to 1.5) so that none of them is taken for a fault.
pub const GAIN_RANGE: (f64, f64) = (0.3, 2.0);
/// How far outside the interval a gain explains the flown angle may be, rad (0.5 deg: the
/// lag of a tick behind a command that moves at the rate limit is 0.2 deg).
pub const TOLERANCE_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;
/// How long the flown angle must stay inconsistent before it is a fault, s.
pub const PERSIST_S: f64 = 0.25;
/// A flown angle that moved less than this is still, rad (1e-3 deg).
pub const STILL_RAD: f64 = 1e-3 * std::f64::consts::PI / 180.0;
/// How long a still angle must stay still while the command moves, s.
pub const STILL_S: f64 = 0.5;
/// How far the command must move while the angle stays still, rad (1 deg).
pub const STILL_CMD_RAD: f64 = std::f64::consts::PI / 180.0;
/// A slew is a move of at least this fraction of the rate limit over the sample interval.
const SLEW_FRACTION: f64 = 0.8;

/// What the detector knows about the actuator: the shared model's deflection bounds and rate
/// limit.
pub use shared_types::actuator::ActuatorLimits;

/// A detected fault of one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Time of the sample at which the fault was declared, s.
    pub t_s: f64,
    /// How the axis flies from then on.
    pub model: AxisModel,
}

/// One axis's detector state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct AxisState {
    /// Previous sample `(t, flown)`.
    last: Option<(f64, f64)>,
    /// Time of the first of the current run of inconsistent samples.
    inconsistent_since: Option<f64>,
    /// The still run: its start time, the angle held, and the command's range over it.
    still: Option<(f64, f64, f64, f64)>,
    detection: Option<Detection>,
}

/// The per-axis fault detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultDetector {
    limits: ActuatorLimits,
    axes: [AxisState; 2],
}

impl FaultDetector {
    /// A detector for an actuator with `limits`, no fault seen.
    pub fn new(limits: ActuatorLimits) -> FaultDetector {
        FaultDetector {
            limits,
            axes: [AxisState::default(); 2],
        }
    }

    /// The detection of each axis, if any (a fault stays detected).
    pub fn detections(&self) -> [Option<Detection>; 2] {
        [self.axes[0].detection, self.axes[1].detection]
    }

    /// The model of each axis: [`AxisModel::Follows`] until a fault is detected.
    pub fn models(&self) -> [AxisModel; 2] {
        self.detections()
            .map(|d| d.map_or(AxisModel::Follows, |d| d.model))
    }

    /// Feeds one sample: time, the commanded angles the actuator was flying toward, and the
    /// angles flown. Returns the axes whose fault was declared at this sample.
    pub fn observe(&mut self, t_s: f64, u_cmd: [f64; 2], flown: [f64; 2]) -> [bool; 2] {
        let mut new = [false; 2];
        for (c, flag) in new.iter_mut().enumerate() {
            if self.axes[c].detection.is_some() {
                continue;
            }
            if let Some(model) = self.observe_axis(c, t_s, u_cmd[c], flown[c]) {
                self.axes[c].detection = Some(Detection { t_s, model });
                *flag = true;
            }
        }
        new
    }

    /// The interval of angles a gain in [`GAIN_RANGE`] flies for command `u`, bounded.
    fn explained(&self, c: usize, u: f64) -> (f64, f64) {
        let (lo, hi) = (self.limits.u_min[c], self.limits.u_max[c]);
        let a = (GAIN_RANGE.0 * u).clamp(lo, hi);
        let b = (GAIN_RANGE.1 * u).clamp(lo, hi);
        (a.min(b), a.max(b))
    }

    /// One axis's sample; the model of a fault declared now.
    fn observe_axis(&mut self, c: usize, t: f64, u: f64, f: f64) -> Option<AxisModel> {
        let (lo, hi) = self.explained(c, u);
        let last = self.axes[c].last;
        self.axes[c].last = Some((t, f));
        let step = last.map(|(t0, f0)| (t - t0, f - f0));
        let slew = |dir: f64| {
            step.is_some_and(|(dt, df)| {
                dt > 0.0 && dir * df >= SLEW_FRACTION * self.limits.rate_max_rps * dt
            })
        };
        let consistent = (f >= lo - TOLERANCE_RAD && f <= hi + TOLERANCE_RAD)
            || (f < lo && slew(1.0))
            || (f > hi && slew(-1.0));
        let st = &mut self.axes[c];
        if consistent {
            st.inconsistent_since = None;
        } else if st.inconsistent_since.is_none() {
            st.inconsistent_since = Some(t);
        }
        let still_fault = self.still_run(c, t, u, f, step);
        let st = &self.axes[c];
        let persisted = st.inconsistent_since.is_some_and(|t0| t - t0 >= PERSIST_S);
        if !(persisted || still_fault) {
            return None;
        }
        self.classify(c, f, step)
    }

    /// Tracks the run of samples at which the angle stays still; whether it is a fault: still
    /// for [`STILL_S`] while the command moved [`STILL_CMD_RAD`], and not a saturation at a
    /// bound the command reaches past.
    fn still_run(&mut self, c: usize, t: f64, u: f64, f: f64, step: Option<(f64, f64)>) -> bool {
        let still_now = step.is_some_and(|(_, df)| df.abs() < STILL_RAD);
        let (lo, hi) = (self.limits.u_min[c], self.limits.u_max[c]);
        let st = &mut self.axes[c];
        let run = match (still_now, st.still) {
            (false, _) => None,
            (true, None) => Some((t, f, u, u)),
            (true, Some((t0, held, umin, umax))) if (f - held).abs() < STILL_RAD => {
                Some((t0, held, umin.min(u), umax.max(u)))
            }
            (true, Some(_)) => Some((t, f, u, u)),
        };
        st.still = run;
        let Some((t0, held, umin, umax)) = run else {
            return false;
        };
        // Held at a bound that a gain in range takes the command to: a saturation.
        let (elo, ehi) = self.explained(c, u);
        let saturated = (held >= hi - STILL_RAD && ehi >= hi - STILL_RAD)
            || (held <= lo + STILL_RAD && elo <= lo + STILL_RAD);
        t - t0 >= STILL_S && umax - umin >= STILL_CMD_RAD && !saturated
    }

    /// The fault model for an axis whose angle is `f` and last moved by `step`; `None` while it
    /// slews toward 0 (float or hard-over through 0: not yet told apart) or slowly.
    fn classify(&self, c: usize, f: f64, step: Option<(f64, f64)>) -> Option<AxisModel> {
        let (lo, hi) = (self.limits.u_min[c], self.limits.u_max[c]);
        let df = step.map_or(0.0, |(_, df)| df);
        if f >= hi - STILL_RAD {
            return Some(AxisModel::Driven(hi));
        }
        if f <= lo + STILL_RAD {
            return Some(AxisModel::Driven(lo));
        }
        if df.abs() < STILL_RAD {
            return Some(if f.abs() < STILL_RAD {
                AxisModel::Floating
            } else {
                AxisModel::Held(f)
            });
        }
        let slewing = step.is_some_and(|(dt, df)| {
            dt > 0.0 && df.abs() >= SLEW_FRACTION * self.limits.rate_max_rps * dt
        });
        // Slewing away from 0 (or through it): only a hard-over does that against a command.
        if slewing && f * df > 0.0 {
            return Some(AxisModel::Driven(if df > 0.0 { hi } else { lo }));
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DEG: f64 = std::f64::consts::PI / 180.0;
    /// The guidance period.
    const T: f64 = 0.1;

    fn limits() -> ActuatorLimits {
        ActuatorLimits {
            u_min: [-60.0 * DEG, -46.0 * DEG],
            u_max: [60.0 * DEG, 46.0 * DEG],
            rate_max_rps: 20.0 * DEG,
        }
    }

    /// An actuator axis as the plant flies it (ticks of 10 ms, rate limit, bounds), sampled
    /// every `T`: `fault(t, position)` returns the target of a faulty axis from `t_fault` on.
    struct Axis {
        pos: f64,
        kc: f64,
        t_fault: f64,
        fault: Option<fn(f64, f64, f64) -> f64>,
        locked: Option<f64>,
    }

    impl Axis {
        fn new(pos: f64, kc: f64) -> Axis {
            Axis {
                pos,
                kc,
                t_fault: f64::INFINITY,
                fault: None,
                locked: None,
            }
        }

        /// Flies from `t` to `t + T` toward the command `cmd(t)`.
        fn fly(&mut self, t: f64, cmd: &dyn Fn(f64) -> f64) {
            let l = limits();
            for k in 0..10 {
                let tk = t + 0.01 * k as f64;
                let target = match self.fault {
                    Some(f) if tk >= self.t_fault => {
                        let held = *self.locked.get_or_insert(self.pos);
                        f(held, l.u_min[0], l.u_max[0])
                    }
                    _ => self.kc * cmd(tk + 0.01),
                };
                let b = target.clamp(l.u_min[0], l.u_max[0]);
                let d = l.rate_max_rps * 0.01;
                self.pos += (b - self.pos).clamp(-d, d);
            }
        }
    }

    /// Flies `secs` of `axis` under `cmd` on alpha (beta healthy and still), feeding the
    /// detector every `T`; returns the first detection on alpha.
    fn run(axis: &mut Axis, cmd: &dyn Fn(f64) -> f64, secs: f64) -> Option<Detection> {
        let mut d = FaultDetector::new(limits());
        let steps = (secs / T).round() as usize;
        for i in 0..=steps {
            let t = i as f64 * T;
            d.observe(t, [cmd(t), 0.0], [axis.pos, 0.0]);
            assert_eq!(d.detections()[1], None, "a still beta with a still command");
            if let Some(det) = d.detections()[0] {
                return Some(det);
            }
            axis.fly(t, cmd);
        }
        None
    }

    /// A slowly varying steering command, deg.
    fn steering(t: f64) -> f64 {
        (-20.0 + 30.0 * (t / 46.0) + 5.0 * (t / 7.0).sin()) * DEG
    }

    #[test]
    fn a_healthy_axis_is_never_a_fault() {
        let mut a = Axis::new(steering(0.0), 1.0);
        assert_eq!(run(&mut a, &steering, 46.0), None);
    }

    #[test]
    fn loss_of_effectiveness_in_range_is_not_a_fault() {
        for kc in [0.55, 0.7, 1.3, 1.5] {
            let mut a = Axis::new(steering(0.0), 1.0);
            a.kc = kc;
            assert_eq!(run(&mut a, &steering, 46.0), None, "kc {kc}");
        }
    }

    #[test]
    fn a_healthy_axis_at_the_rate_limit_is_not_a_fault() {
        // Steps of 30 deg every 5 s: 1.5 s of slewing at the rate limit each.
        let steps = |t: f64| {
            if (t / 5.0) as i64 % 2 == 0 {
                30.0 * DEG
            } else {
                -30.0 * DEG
            }
        };
        let mut a = Axis::new(30.0 * DEG, 1.0);
        assert_eq!(run(&mut a, &steps, 40.0), None);
        // A command that keeps moving faster than the rate limit (40 deg/s).
        let fast = |t: f64| 50.0 * DEG * (t * 0.8).sin();
        let mut a = Axis::new(0.0, 1.0);
        assert_eq!(run(&mut a, &fast, 40.0), None);
    }

    #[test]
    fn a_healthy_axis_at_a_bound_is_not_a_fault() {
        // The command goes past the upper bound and stays there, moving: the angle sits still
        // at the bound.
        let beyond = |t: f64| (50.0 + 2.0 * t) * DEG;
        let mut a = Axis::new(50.0 * DEG, 1.0);
        assert_eq!(run(&mut a, &beyond, 30.0), None);
        let below = |t: f64| (-55.0 - 3.0 * t) * DEG;
        let mut a = Axis::new(-55.0 * DEG, 1.0);
        assert_eq!(run(&mut a, &below, 30.0), None);
    }

    /// The detection on alpha, faulty from `t_fault` on (`f` as `Axis::fault`), under the
    /// steering flown to `until` s; asserts that it came after the fault and at most `within`
    /// s after it.
    fn detected_within(
        t_fault: f64,
        f: fn(f64, f64, f64) -> f64,
        until: f64,
        within: f64,
    ) -> Detection {
        let mut a = Axis::new(steering(0.0), 1.0);
        a.t_fault = t_fault;
        a.fault = Some(f);
        let d = run(&mut a, &steering, until).expect("detected");
        assert!(
            d.t_s > t_fault && d.t_s <= t_fault + within,
            "at {} (fault at {t_fault} s)",
            d.t_s
        );
        d
    }

    #[test]
    fn a_float_is_detected_and_modelled_at_zero() {
        // From -20 deg at 0: the slew toward 0 takes ~1 s, classified when it stops there.
        let within = 20.0 / 20.0 + PERSIST_S + T + 1e-9;
        let d = detected_within(0.0, |_, _, _| 0.0, 10.0, within);
        assert_eq!(d.model, AxisModel::Floating);
        // From +10 deg at 30 s (the command then is ~+3 deg... ): detected within its slew.
        let from = steering(30.0).abs() / (20.0 * DEG);
        let within = from + PERSIST_S + STILL_S + 2.0 * T;
        let d = detected_within(30.0, |_, _, _| 0.0, 40.0, within);
        assert_eq!(d.model, AxisModel::Floating);
    }

    #[test]
    fn a_lock_in_place_is_detected_and_modelled_at_the_held_angle() {
        // The command must first move a degree away from the held angle (it moves ~1 deg/s
        // here) or out of what a gain in range explains.
        let within = 1.0 / 0.9 + STILL_S + 2.0 * T;
        let d = detected_within(10.0, |held, _, _| held, 46.0, within);
        let AxisModel::Held(v) = d.model else {
            panic!("{d:?}")
        };
        // Held at the angle of 10 s (the axis lags its command by under a tick).
        assert!(
            (v - steering(10.0)).abs() < 0.2 * DEG,
            "{v} vs {}",
            steering(10.0)
        );
    }

    #[test]
    fn a_hard_over_is_detected_as_driven_to_its_bound() {
        // From -20 deg toward +60: through 0 after 1 s, classified there as driven up.
        let d = detected_within(0.0, |_, _, hi| hi, 10.0, 1.0 + PERSIST_S + 2.0 * T);
        assert_eq!(d.model, AxisModel::Driven(60.0 * DEG));
        // Away from 0 at once: once it leaves what the largest gain explains (from u(t_F),
        // (k_hi - 1) |u(t_F)| at the rate limit), within the persistence time.
        let leave = ((GAIN_RANGE.1 - 1.0) * steering(5.0).abs() + TOLERANCE_RAD) / (20.0 * DEG);
        let d = detected_within(5.0, |_, lo, _| lo, 20.0, leave + PERSIST_S + 2.0 * T);
        assert_eq!(d.model, AxisModel::Driven(-60.0 * DEG));
    }

    #[test]
    fn a_lock_the_command_never_leaves_is_not_detected() {
        let constant = |_: f64| 10.0 * DEG;
        let mut a = Axis::new(10.0 * DEG, 1.0);
        a.t_fault = 5.0;
        a.fault = Some(|held, _, _| held);
        assert_eq!(run(&mut a, &constant, 30.0), None);
    }

    #[test]
    fn models_follow_until_detection() {
        let mut d = FaultDetector::new(limits());
        assert_eq!(d.models(), [AxisModel::Follows; 2]);
        // Held at 10 deg while the command sits at -30 deg: inconsistent on every sample.
        for i in 0..5 {
            d.observe(i as f64 * T, [-30.0 * DEG, 0.0], [10.0 * DEG, 0.0]);
        }
        assert_eq!(
            d.models(),
            [AxisModel::Held(10.0 * DEG), AxisModel::Follows]
        );
        assert_eq!(d.detections()[0].map(|d| d.t_s), Some(3.0 * T));
    }
}
