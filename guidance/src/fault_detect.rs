//! Actuator fault detection (beyond the paper): per axis, from the commands the plant flew
//! and the angle it flew (the sensed thrust direction), tell that the deflection no longer
//! follows the command: held (lock in place), zero (float) or driven to a bound (hard-over),
//! and which model of the axis to predict with from then on.
//!
//! A healthy axis flies `kc u_cmd` through the deflection bounds and the rate limit, tick by
//! tick, with an effectiveness `kc` the guidance estimates separately. The detector judges
//! each sample against that same chain (the shared [`ActuatorModel`]) simulated over the
//! sample period: from the previous flown angle, driven tick by tick toward the commands that
//! flew (times a gain in [`GAIN_RANGE`]) through the rate limit and the bounds. A flown angle
//! that such a healthy actuator reaches is no evidence of a fault: a loss of effectiveness
//! inside the range, a saturation at a bound, a slew at the rate limit and a chatter at the
//! rate limit that happens to end each period where it began are all "follows". Two
//! signatures are faults:
//!
//! - *inconsistent*: the flown angle is outside what the healthy actuator reaches with any
//!   gain in the range (give or take [`TOLERANCE_RAD`]), on every sample for [`PERSIST_S`];
//! - *still*: the flown angle has not moved (within [`STILL_RAD`]) for [`STILL_S`], and no
//!   single gain in the range has a healthy actuator, flown over each of those periods from
//!   the held angle, end within [`STILL_MATCH_RAD`] of it at every sample (a lock whose held
//!   angle some gain explains at each sample, but not one gain at all of them).
//!
//! The fault is then classified from where the angle is: at 0 a float, at a bound a
//! hard-over, anywhere else (not moving) a lock in place; one still slewing toward 0 is
//! classified once it stops there (float) or passes it (hard-over).
//!
//! The commands that flew a period come from the caller, tick by tick, as a range per axis
//! ([`TickCommands`]): the guidance gives the profile it answered before for the ticks before
//! its latest answer is due and the latest one after, or in real time either of the two (a
//! late answer leaves the older profile flying). A sample whose period flew unknown commands
//! (the first one, or the first after the guidance joined a flight under way) only starts the
//! history.
//!
//! **Detection time** (unit-tested on constructed histories, sampled at the guidance period
//! `T`): a lock, float or hard-over is detected at the first sample at least [`PERSIST_S`]
//! after the first inconsistent sample, that is within `PERSIST_S + T` of the flown angle
//! leaving what a healthy actuator reaches (a hard-over slewing away from the command leaves
//! it after `((k_hi - 1) |u(t_F)| + TOLERANCE_RAD) / rate`, under 0.8 s for 15 deg); a lock
//! that a gain in range still explains, within `STILL_S + T` of the command moving
//! `2 STILL_MATCH_RAD / k_lo` (0.67 deg) away from where it was when the angle stopped, the
//! command moving slower than the rate limit. A float or hard-over that must first slew
//! through 0 (from the other side of 0) adds that slew, `|u(t_F)| / rate` (3 s at most for
//! 60 deg at 20 deg/s). Without an initial deflection the angle of tick 0 is not yet where
//! the actuator starts, so the history starts at the second sample: a fault at the very start
//! is seen up to one period `T` later. An axis whose fault the command
//! never exposes (a lock at the commanded angle and a command that stays there) is not
//! detected, and needs no other model.

use shared_types::actuator::ActuatorModel;
use shared_types::state::Control;

use crate::predict::AxisModel;

/// Gains that a healthy (or merely less or more effective) axis may fly with: wider than the
/// paper's loss-of-effectiveness cases (0.55 to 1.5) so that none of them is taken for a fault.
pub const GAIN_RANGE: (f64, f64) = (0.3, 2.0);
/// How far outside what a healthy actuator reaches the flown angle may be, rad (0.5 deg): a
/// margin for what the simulation cannot know, such as a command more than a period late in
/// real time.
pub const TOLERANCE_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;
/// How long the flown angle must stay inconsistent before it is a fault, s.
pub const PERSIST_S: f64 = 0.25;
/// A flown angle that moved less than this is still, rad (1e-3 deg).
pub const STILL_RAD: f64 = 1e-3 * std::f64::consts::PI / 180.0;
/// How long a still angle must stay still, unexplained by any single gain, s.
pub const STILL_S: f64 = 0.5;
/// How close to the held angle a healthy actuator must end a period for its gain to explain
/// a still sample, rad (0.1 deg: far above the simulation's rounding, well below what a
/// degree of command moves a healthy axis with the smallest gain).
pub const STILL_MATCH_RAD: f64 = 0.1 * std::f64::consts::PI / 180.0;
/// Bisection steps that bound the gains explaining a still sample (to 1.7 / 2^30 of a gain).
const GAIN_BISECTIONS: usize = 30;

/// What the detector knows about the actuator: the shared model's deflection bounds and rate
/// limit.
pub use shared_types::actuator::ActuatorLimits;

/// The commands that may have flown one plant tick, per axis `[alpha, beta]`: the least and
/// the largest, rad (equal when only one profile can have flown it). A tick flies toward the
/// command at its end time, as the plant's does.
pub type TickCommands = [(f64, f64); 2];

/// A detected fault of one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Time of the sample at which the fault was declared, s.
    pub t_s: f64,
    /// How the axis flies from then on.
    pub model: AxisModel,
}

/// A run of samples at which an axis's angle stayed still.
#[derive(Debug, Clone, Copy, PartialEq)]
struct StillRun {
    /// Time of its first sample, s.
    since_s: f64,
    /// The angle held, rad.
    held: f64,
    /// The gains `(lo, hi)` that explain every sample of the run (empty: `lo > hi`).
    gains: (f64, f64),
}

/// One axis's detector state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct AxisState {
    /// Previous sample `(t, flown)`.
    last: Option<(f64, f64)>,
    /// Time of the first of the current run of inconsistent samples.
    inconsistent_since: Option<f64>,
    still: Option<StillRun>,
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

    /// Feeds one sample: time, the angles flown, and the commands that flew each tick since
    /// the previous sample, in order (`None`, or no tick: not known; the sample then only
    /// starts the history). Returns the axes whose fault was declared at this sample.
    pub fn observe(
        &mut self,
        t_s: f64,
        flown: [f64; 2],
        flew: Option<&[TickCommands]>,
    ) -> [bool; 2] {
        let mut new = [false; 2];
        for (c, flag) in new.iter_mut().enumerate() {
            let st = &mut self.axes[c];
            if st.detection.is_some() {
                continue;
            }
            let prev = st.last.replace((t_s, flown[c]));
            let (Some((t0, f0)), Some(ticks)) = (prev, flew.filter(|f| !f.is_empty())) else {
                st.inconsistent_since = None;
                st.still = None;
                continue;
            };
            if t_s <= t0 {
                continue;
            }
            let dt = (t_s - t0) / ticks.len() as f64;
            if let Some(model) = self.observe_axis(c, t_s, flown[c], (f0, t_s - t0), ticks, dt) {
                self.axes[c].detection = Some(Detection { t_s, model });
                *flag = true;
            }
        }
        new
    }

    /// One axis's judged sample: flown angle `f`, the previous one and the time since it
    /// (`last`), the ticks of `dt` between; the model of a fault declared now.
    fn observe_axis(
        &mut self,
        c: usize,
        t: f64,
        f: f64,
        last: (f64, f64),
        ticks: &[TickCommands],
        dt: f64,
    ) -> Option<AxisModel> {
        let (f0, period) = last;
        let (lo, hi) = self.reachable(c, f0, ticks, dt);
        let consistent = f >= lo - TOLERANCE_RAD && f <= hi + TOLERANCE_RAD;
        let st = &mut self.axes[c];
        if consistent {
            st.inconsistent_since = None;
        } else if st.inconsistent_since.is_none() {
            st.inconsistent_since = Some(t);
        }
        let still_fault = self.still_run(c, t, f, f0, ticks, dt);
        let st = &self.axes[c];
        let persisted = st.inconsistent_since.is_some_and(|t0| t - t0 >= PERSIST_S);
        if !(persisted || still_fault) {
            return None;
        }
        self.classify(c, f, (period, f - f0))
    }

    /// The angles `(lo, hi)` of axis `c` that a healthy actuator reaches from `from` over
    /// `ticks`, with any gain in [`GAIN_RANGE`] and any command of each tick's range: the
    /// chain flown tick by tick toward the least and toward the largest target. Both ends are
    /// reached (the chain is monotone in its start and its target), and every gain's path lies
    /// between them.
    fn reachable(&self, c: usize, from: f64, ticks: &[TickCommands], dt: f64) -> (f64, f64) {
        let (k_lo, k_hi) = GAIN_RANGE;
        let mut lo = [from; 2];
        let mut hi = [from; 2];
        for tick in ticks {
            let (ua, ub) = tick[c];
            // The least and the largest of k u over the gains and the commands.
            let corners = [(k_lo, ua), (k_lo, ub), (k_hi, ua), (k_hi, ub)];
            let least = corners
                .into_iter()
                .fold(corners[0], |m, p| if p.0 * p.1 < m.0 * m.1 { p } else { m });
            let most = corners
                .into_iter()
                .fold(corners[0], |m, p| if p.0 * p.1 > m.0 * m.1 { p } else { m });
            lo = self.step_axis(c, least.0, lo, least.1, dt);
            hi = self.step_axis(c, most.0, hi, most.1, dt);
        }
        (lo[c], hi[c])
    }

    /// One tick of the shared actuator chain for axis `c` following with gain `k` under
    /// command `u` (the other axis rides along, unused).
    fn step_axis(&self, c: usize, k: f64, from: [f64; 2], u: f64, dt: f64) -> [f64; 2] {
        let model = ActuatorModel::following(self.limits, [k; 2]);
        let mut cmd = Control::zeros();
        cmd[c] = u;
        model.step(&from, &cmd, dt).0
    }

    /// Where a healthy axis `c` with gain `k` ends, flown from `from` over `ticks` under the
    /// least (`largest` false) or the largest command of each tick.
    fn healthy_end(
        &self,
        c: usize,
        k: f64,
        from: f64,
        ticks: &[TickCommands],
        dt: f64,
        largest: bool,
    ) -> f64 {
        let mut pos = [from; 2];
        for tick in ticks {
            let u = if largest { tick[c].1 } else { tick[c].0 };
            pos = self.step_axis(c, k, pos, u, dt);
        }
        pos[c]
    }

    /// The gains `(lo, hi)` in [`GAIN_RANGE`] whose healthy actuator, flown from `from` over
    /// `ticks`, can end within [`STILL_MATCH_RAD`] of `held` (empty: `lo > hi`); the whole
    /// range when the commands change sign within the period (the end is then not monotone
    /// in the gain, and the sample cuts no gain). With commands of one sign the end is
    /// monotone in the gain, so the gains form an interval, bounded by bisection on the
    /// safe side.
    fn explaining_gains(
        &self,
        c: usize,
        from: f64,
        held: f64,
        ticks: &[TickCommands],
        dt: f64,
    ) -> (f64, f64) {
        let range = GAIN_RANGE;
        let positive = ticks.iter().all(|t| t[c].0 >= 0.0);
        let negative = ticks.iter().all(|t| t[c].1 <= 0.0);
        if positive == negative {
            // Mixed signs, or every command exactly 0 (a healthy axis then goes to 0 with any
            // gain, and so does a float: no gain is told apart).
            return range;
        }
        // Not overshooting: the lowest end (least commands) stays at most held + match.
        let low_ok =
            |k: f64| self.healthy_end(c, k, from, ticks, dt, false) <= held + STILL_MATCH_RAD;
        // Not undershooting: the highest end (largest commands) at least held - match.
        let high_ok =
            |k: f64| self.healthy_end(c, k, from, ticks, dt, true) >= held - STILL_MATCH_RAD;
        if positive {
            // Ends rise with the gain: low_ok holds up to some gain, high_ok from some gain.
            (lowest_true(range, high_ok), highest_true(range, low_ok))
        } else {
            (lowest_true(range, low_ok), highest_true(range, high_ok))
        }
    }

    /// Tracks the run of samples at which the angle stays still; whether it is a fault: still
    /// for [`STILL_S`], and no single gain explains all of the run's samples.
    fn still_run(
        &mut self,
        c: usize,
        t: f64,
        f: f64,
        f0: f64,
        ticks: &[TickCommands],
        dt: f64,
    ) -> bool {
        let still_now = (f - f0).abs() < STILL_RAD;
        let run = match (still_now, self.axes[c].still) {
            (false, _) => None,
            (true, Some(r)) if (f - r.held).abs() < STILL_RAD => Some(r),
            (true, _) => Some(StillRun {
                since_s: t,
                held: f,
                gains: GAIN_RANGE,
            }),
        };
        let Some(mut run) = run else {
            self.axes[c].still = None;
            return false;
        };
        if run.gains.0 <= run.gains.1 {
            let (lo, hi) = self.explaining_gains(c, f0, run.held, ticks, dt);
            run.gains = (run.gains.0.max(lo), run.gains.1.min(hi));
        }
        self.axes[c].still = Some(run);
        t - run.since_s >= STILL_S && run.gains.0 > run.gains.1
    }

    /// The fault model for an axis whose angle is `f` and last moved by `step = (dt, df)`;
    /// `None` while it slews toward 0 (float or hard-over through 0: not yet told apart) or
    /// slowly.
    fn classify(&self, c: usize, f: f64, step: (f64, f64)) -> Option<AxisModel> {
        let (lo, hi) = (self.limits.u_min[c], self.limits.u_max[c]);
        let (dt, df) = step;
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
        // A slew: a move of at least this fraction of the rate limit over the interval.
        let slewing = dt > 0.0 && df.abs() >= SLEW_FRACTION * self.limits.rate_max_rps * dt;
        // Slewing away from 0 (or through it): only a hard-over does that against a command.
        if slewing && f * df > 0.0 {
            return Some(AxisModel::Driven(if df > 0.0 { hi } else { lo }));
        }
        None
    }
}

/// A move of at least this fraction of the rate limit over the sample interval is a slew
/// (for telling a hard-over through 0 from a float).
const SLEW_FRACTION: f64 = 0.8;

/// The least gain of `range` at which the nondecreasing predicate `ok` holds (past the range's
/// end when it never does), bounded from below: no gain below the answer holds.
fn lowest_true(range: (f64, f64), ok: impl Fn(f64) -> bool) -> f64 {
    edge(range.0, range.1, f64::INFINITY, ok)
}

/// The largest gain of `range` at which the nonincreasing predicate `ok` holds (before the
/// range's start when it never does), bounded from above.
fn highest_true(range: (f64, f64), ok: impl Fn(f64) -> bool) -> f64 {
    edge(range.1, range.0, f64::NEG_INFINITY, ok)
}

/// The edge of a monotone predicate `ok` between `first`, the end tried first (its answer
/// when `ok` holds there already), and `last`, the end where it must hold (`never` when it
/// does not). It bisects [`GAIN_BISECTIONS`] times and answers the side where `ok` fails, so
/// the answer bounds the gains that hold from the `first` side.
fn edge(first: f64, last: f64, never: f64, ok: impl Fn(f64) -> bool) -> f64 {
    let (mut no, mut yes) = (first, last);
    if ok(no) {
        return no;
    }
    if !ok(yes) {
        return never;
    }
    for _ in 0..GAIN_BISECTIONS {
        let mid = 0.5 * (no + yes);
        if ok(mid) { yes = mid } else { no = mid }
    }
    no
}

#[cfg(test)]
mod tests {
    use super::*;

    const DEG: f64 = std::f64::consts::PI / 180.0;
    /// The guidance period.
    const T: f64 = 0.1;
    /// The plant tick.
    const TICK: f64 = 0.01;

    fn limits() -> ActuatorLimits {
        ActuatorLimits {
            u_min: [-60.0 * DEG, -46.0 * DEG],
            u_max: [60.0 * DEG, 46.0 * DEG],
            rate_max_rps: 20.0 * DEG,
        }
    }

    /// The commands of the ten ticks of the period that starts at `t` (alpha from `cmd`, beta
    /// 0), each at its tick's end, as the plant flies them.
    fn period(t: f64, cmd: &dyn Fn(f64) -> f64) -> Vec<TickCommands> {
        (0..10)
            .map(|k| {
                let u = cmd(t + TICK * (k + 1) as f64);
                [(u, u), (0.0, 0.0)]
            })
            .collect()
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

        /// Flies the ticks of `ticks` (alpha's command of each), from `t`.
        fn fly(&mut self, t: f64, ticks: &[TickCommands]) {
            let l = limits();
            for (k, tick) in ticks.iter().enumerate() {
                let tk = t + TICK * k as f64;
                let target = match self.fault {
                    Some(f) if tk >= self.t_fault => {
                        let held = *self.locked.get_or_insert(self.pos);
                        f(held, l.u_min[0], l.u_max[0])
                    }
                    _ => self.kc * tick[0].0,
                };
                let b = target.clamp(l.u_min[0], l.u_max[0]);
                let d = l.rate_max_rps * TICK;
                self.pos += (b - self.pos).clamp(-d, d);
            }
        }
    }

    /// Flies `secs` of `axis` under `cmd` on alpha (beta healthy and still), feeding the
    /// detector every `T` with the ticks flown since the previous sample; returns the first
    /// detection on alpha.
    fn run(axis: &mut Axis, cmd: &dyn Fn(f64) -> f64, secs: f64) -> Option<Detection> {
        let mut d = FaultDetector::new(limits());
        let steps = (secs / T).round() as usize;
        let mut flew: Option<Vec<TickCommands>> = None;
        for i in 0..=steps {
            let t = i as f64 * T;
            d.observe(t, [axis.pos, 0.0], flew.as_deref());
            assert_eq!(d.detections()[1], None, "a still beta with a still command");
            if let Some(det) = d.detections()[0] {
                return Some(det);
            }
            let ticks = period(t, cmd);
            axis.fly(t, &ticks);
            flew = Some(ticks);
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

    /// A command that swings past the axis and back within each period, its high side
    /// drifting a degree every half second: the axis chatters at its rate limit and ends each
    /// period where it began, so that at the samples it looks still while the command moves.
    /// A healthy actuator flown over the period ends there too: no fault.
    fn chatter(t: f64) -> f64 {
        let phase = ((t + 1e-9) / T).fract();
        let (lo, hi) = (-6.0, 8.0 + 2.0 * t);
        (if phase > 1e-6 && phase < 0.5 + 1e-6 {
            lo
        } else {
            hi
        }) * DEG
    }

    #[test]
    fn a_healthy_axis_chattering_at_the_rate_limit_is_not_still() {
        let mut a = Axis::new(1.0 * DEG, 1.0);
        let mut d = FaultDetector::new(limits());
        let mut flew: Option<Vec<TickCommands>> = None;
        let mut samples = Vec::new();
        for i in 0..=30 {
            let t = i as f64 * T;
            d.observe(t, [a.pos, 0.0], flew.as_deref());
            samples.push(a.pos);
            let ticks = period(t, &chatter);
            a.fly(t, &ticks);
            flew = Some(ticks);
        }
        // The history is the one that fooled a detector judging the samples alone: the angle
        // is the same at every sample while the command at the samples moves 6 degrees.
        assert!(
            samples.iter().all(|&p| (p - 1.0 * DEG).abs() < STILL_RAD),
            "{samples:?}"
        );
        assert!(chatter(3.0) - chatter(0.0) > 5.0 * DEG);
        assert_eq!(d.detections(), [None, None]);
    }

    /// A late command in real time: the plant flew the older profile through periods in which
    /// the newer one was due. Given both profiles for the ticks after the due one, the
    /// detector accepts either.
    #[test]
    fn a_late_command_is_not_a_fault() {
        // The old profile holds the axis at 10 deg; the new one, due from the second tick,
        // asks for more every period.
        let old = 10.0 * DEG;
        let new = |i: usize| (14.0 + i as f64) * DEG;
        let ticks = |i: usize, late: bool| -> Vec<TickCommands> {
            (0..10)
                .map(|k| {
                    let hi = if k == 0 { old } else { new(i) };
                    let lo = if k == 0 || late { old } else { hi };
                    [(lo, hi), (0.0, 0.0)]
                })
                .collect()
        };
        let held = 10.0 * DEG;
        let mut d = FaultDetector::new(limits());
        d.observe(0.0, [held, 0.0], None);
        for i in 1..=10 {
            // The plant flew the old profile, still at its angle, though the new one was due.
            d.observe(i as f64 * T, [held, 0.0], Some(&ticks(i, true)));
        }
        assert_eq!(d.detections(), [None, None]);
        // Told that only the new one flew, the still angle is unexplained: a lock.
        let mut d = FaultDetector::new(limits());
        d.observe(0.0, [held, 0.0], None);
        for i in 1..=10 {
            d.observe(i as f64 * T, [held, 0.0], Some(&ticks(i, false)));
        }
        assert_eq!(d.models()[0], AxisModel::Held(held));
        assert_eq!(
            d.detections()[0].map(|d| d.t_s),
            Some(6.0 * T),
            "still from T, for STILL_S"
        );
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
            "at {} (fault at {t_fault} s, bound {within} s)",
            d.t_s
        );
        d
    }

    #[test]
    fn a_float_is_detected_and_modelled_at_zero() {
        // From -20 deg at 0: the slew toward 0 takes ~1 s, classified when it stops there
        // (the first period only starts the history).
        let within = 20.0 / 20.0 + PERSIST_S + 2.0 * T + 1e-9;
        let d = detected_within(0.0, |_, _, _| 0.0, 10.0, within);
        assert_eq!(d.model, AxisModel::Floating);
        // From +10 deg at 30 s: detected within its slew.
        let from = steering(30.0).abs() / (20.0 * DEG);
        let within = from + PERSIST_S + STILL_S + 2.0 * T;
        let d = detected_within(30.0, |_, _, _| 0.0, 40.0, within);
        assert_eq!(d.model, AxisModel::Floating);
    }

    #[test]
    fn a_lock_in_place_is_detected_and_modelled_at_the_held_angle() {
        // Once still, the command must move 2 STILL_MATCH_RAD / k_lo away from where it was
        // when the angle stopped (the sample after the fault), then STILL_S must pass.
        for t_fault in [10.0, 20.0, 33.0] {
            let stopped = t_fault + T;
            let moved = (1..)
                .map(|i| stopped + 0.01 * i as f64)
                .find(|&t| {
                    (steering(t) - steering(stopped)).abs() > 2.0 * STILL_MATCH_RAD / GAIN_RANGE.0
                })
                .expect("the steering moves");
            let within = (moved - t_fault).max(T + STILL_S) + T + 1e-9;
            let d = detected_within(t_fault, |held, _, _| held, 46.0, within);
            let AxisModel::Held(v) = d.model else {
                panic!("{d:?}")
            };
            // Held at the angle of the fault (the axis lags its command by under a tick).
            assert!(
                (v - steering(t_fault)).abs() < 0.2 * DEG,
                "{v} vs {}",
                steering(t_fault)
            );
        }
    }

    #[test]
    fn a_hard_over_is_detected_as_driven_to_its_bound() {
        // From -20 deg toward +60: through 0 after 1 s, classified there as driven up (the
        // first period only starts the history).
        let d = detected_within(0.0, |_, _, hi| hi, 10.0, 1.0 + PERSIST_S + 3.0 * T);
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
        // Held at 10 deg while the command sits at -30 deg: inconsistent on every judged
        // sample (the first only starts the history).
        let ticks = [[(-30.0 * DEG, -30.0 * DEG), (0.0, 0.0)]; 10];
        for i in 0..5 {
            d.observe(i as f64 * T, [10.0 * DEG, 0.0], Some(&ticks));
        }
        assert_eq!(
            d.models(),
            [AxisModel::Held(10.0 * DEG), AxisModel::Follows]
        );
        assert_eq!(d.detections()[0].map(|d| d.t_s), Some(4.0 * T));
    }

    /// A sample whose period flew unknown commands restarts the history: no judgement across
    /// it.
    #[test]
    fn unknown_commands_restart_the_history() {
        let mut d = FaultDetector::new(limits());
        let ticks = [[(-30.0 * DEG, -30.0 * DEG), (0.0, 0.0)]; 10];
        for i in 0..20 {
            let flew = (i % 3 != 0).then_some(&ticks[..]);
            d.observe(i as f64 * T, [10.0 * DEG, 0.0], flew);
        }
        assert_eq!(d.detections(), [None, None]);
    }
}
