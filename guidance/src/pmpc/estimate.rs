//! Estimating the thrust scale and the control effectiveness from the sensed acceleration.

use super::*;

impl Pmpc {
    /// Updates the thrust and effectiveness estimates from a measurement, rescaling the
    /// remaining horizon when the thrust estimate changes so that the planned cut-off mass is
    /// kept (docs/math.md §4, "Thrust estimate").
    pub(super) fn estimate(&mut self, m: &Measurement) {
        // The fault detector judges the flown angles against the profiles that flew, before
        // the thrust estimate rescales the latest one.
        if self.detect_faults {
            let first = self.last_flown.is_none();
            let start_follows = first && self.settings.initial_deflection.is_none() && m.t_s == 0.0;
            let flew = self.flown_cmds.since(
                self.last_flown.map(|(t, _)| t),
                m.t_s,
                &self.profile,
                &self.grid,
                &self.settings,
            );
            // At a start that puts the actuator only with the start-up command, the angle of
            // tick 0 is not where the actuator starts: the history starts at the next sample.
            let new = if start_follows {
                [false; 2]
            } else {
                self.detector
                    .observe(m.t_s, [m.u_flown[0], m.u_flown[1]], flew)
            };
            // The answer to the state of tick 0 flies from tick 0; a later first answer (a
            // guidance joining a flight under way) only from its due tick.
            let from_first_tick = first && m.t_s == 0.0 && !start_follows;
            self.flown_cmds
                .answered(first, from_first_tick, &self.profile);
            self.axes = self.detector.models();
            for (c, &is_new) in new.iter().enumerate() {
                if is_new {
                    self.command_as_flown(c);
                }
            }
        }
        let s = &self.settings;
        if s.estimate_thrust {
            let a = m.accel_sensed.norm();
            let kt = a * m.x[MASS] / s.vehicle.thrust_n;
            if kt.is_finite() && kt > 0.05 && (kt / self.kt_est - 1.0).abs() > 1e-9 {
                let t_go = self.profile.tf_s - m.t_s;
                if t_go > 0.0 {
                    self.profile.tf_s = m.t_s + t_go * self.kt_est / kt;
                }
                if (kt / self.kt_est - 1.0).abs() > REPLAN_KT_CHANGE {
                    self.replanning = true;
                    self.replan_now = m.t_s > 0.0;
                }
                self.kt_est = kt;
            }
        }
        if s.estimate_effectiveness {
            // Per axis, only where the ratio flown/commanded is the effectiveness: the command
            // is large enough to observe it, and the actuator follows it freely. A flown angle
            // at a bound or still slewing says nothing about kc, and taking it anyway biases
            // the estimate toward bound/command, which then hides the saturation from the
            // prediction and lets the command run away (kc 1.25 with kT 1.10 did exactly
            // that). "Slewing": it moved more than half its rate limit since the last sample,
            // so it was rate-limited for part of the interval (at 0.9 such samples biased
            // kc_est by 2 % late in the kT 1.10 burn). Never the first measurement: the
            // actuator has flown no command yet (its flown/commanded of 0 set alpha's estimate
            // to 0.6 for good, and kc 1.1-1.3 missed longitude by 0.01-0.02 deg). Kept in a
            // sane range (a pooled estimate collapses under lock-in-place or hard-over).
            let u_cmd = self.profile.eval(&self.grid, m.t_s);
            let b = &s.bounds;
            let margin = 0.1_f64.to_radians();
            for c in 0..2 {
                let flown = m.u_flown[c];
                let at_bound = flown <= b.u_min[c] + margin || flown >= b.u_max[c] - margin;
                let rate_limited = self.last_flown.is_some_and(|(t0, u0)| {
                    let dt = m.t_s - t0;
                    dt > 0.0 && (flown - u0[c]).abs() >= 0.5 * b.rate_max_rps * dt
                });
                if self.last_flown.is_some()
                    && self.axes[c].follows()
                    && u_cmd[c].abs() > 0.5_f64.to_radians()
                    && !at_bound
                    && !rate_limited
                {
                    let k = flown / u_cmd[c];
                    if k.is_finite() {
                        let k = k.clamp(MIN_EFFECTIVENESS, MAX_EFFECTIVENESS);
                        self.kc_est[c] += 0.5 * (k - self.kc_est[c]);
                    }
                }
            }
        }
        // Only the state of tick 0 predates the plant's start-up deflection; a guidance that
        // joins a flight under way (a restarted one) sees a measured deflection at once.
        self.start_follows =
            self.last_flown.is_none() && s.initial_deflection.is_none() && m.t_s == 0.0;
        self.last_flown = Some((m.t_s, m.u_flown));
    }

    /// Latest cut-off the propellant allows from mass `m_kg` at time `t_s`.
    pub(super) fn burnout_time(&self, t_s: f64, m_kg: f64) -> f64 {
        t_s + 0.999 * self.settings.vehicle.time_to_burnout_s(m_kg, self.kt_est)
    }
}

/// A change of the thrust estimate, relative, that re-plans the burn (see
/// [`Pmpc::corrections_allowed`]).
pub(super) const REPLAN_KT_CHANGE: f64 = 1e-3;
