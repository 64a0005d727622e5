//! The command limits of a correction and the cap on its secondary step.

use super::*;

impl Pmpc {
    /// What the secondary step's commands must keep to. QP mode: its constraints, the
    /// commands whose deflection `kc_est u` is inside the bounds ([`Pmpc::command_bounds`]).
    /// Linear mode: also where the estimated effectiveness makes the flown
    /// angle saturate, `kc_est u_cmd` at a bound (with `kc > 1` inside the command bounds:
    /// kc 1.25 saturates at 48 deg of the 60 deg bound); pinned values sit half a degree
    /// inside (the polynomial between check points overshoots by a fraction of a degree).
    /// Measured (lockstep flights): pinned at the bound itself, the kT 1.10 linear flight
    /// left longitude at 2e-3 deg; pinned 0.25, 0.5 or 1 deg inside, it met it to 1e-7.
    pub(super) fn command_limits(&self) -> CommandLimits {
        let b = self.settings.bounds;
        let mut l = CommandLimits {
            u_min: b.u_min,
            u_max: b.u_max,
            margin: 0.0,
        };
        if self.settings.qp() {
            (l.u_min, l.u_max) = self.command_bounds();
        } else {
            for c in 0..2 {
                let k = self.kc_est[c];
                if k > 1.0 {
                    l.u_min[c] = b.u_min[c].max(b.u_min[c] / k);
                    l.u_max[c] = b.u_max[c].min(b.u_max[c] / k);
                }
            }
            l.margin = 0.5_f64.to_radians();
        }
        l
    }

    /// The degraded correction's command limits: the commands at which the estimated
    /// effectiveness flies the deflection to its bound, `u_bound / kc_est` (a command past
    /// that only saturates; with kc 0.55 a 60 deg bound allows 109 deg of command, and
    /// clipping the command at 60 deg would leave 27 deg of deflection unused), within the
    /// command range: [`Pmpc::command_bounds`].
    pub(super) fn deflection_limits(&self) -> CommandLimits {
        let (u_min, u_max) = self.command_bounds();
        CommandLimits {
            u_min,
            u_max,
            margin: 0.0,
        }
    }

    /// The fraction of the secondary part of the step (`z_full - z_primary`) that keeps its
    /// largest node change within `secondary_step_rad`.
    pub(super) fn secondary_cap(&self) -> f64 {
        let b = &self.buf;
        let dmax = (0..2 * self.grid.n)
            .map(|j| (b.z_full[j] - b.z_primary[j]).abs())
            .fold(0.0, f64::max);
        if dmax > self.settings.secondary_step_rad {
            self.settings.secondary_step_rad / dmax
        } else {
            1.0
        }
    }

    /// The full step with the current pins, into `z_full`.
    fn solve_pinned(&mut self, dpsi: &[f64; NC]) -> Result<(), GuidanceError> {
        let b = &mut self.buf;
        solve_pinned_into(
            &b.spec_full,
            &self.ws.g,
            &b.w,
            &b.z0,
            dpsi,
            &b.pins,
            &mut b.z_full,
        )
    }

    /// `sum_k w_k x_k` on axis `c` of the profile, the primary step and the full step: the
    /// command now, and the changes the two steps make to it.
    pub(super) fn step_values(&self, w: &[f64], c: usize) -> (f64, f64, f64) {
        let b = &self.buf;
        let (mut now, mut dp, mut df) = (0.0, 0.0, 0.0);
        for (k, &a) in w.iter().enumerate() {
            now += a * self.profile.u[k][c];
            dp += a * b.z_primary[2 * k + c];
            df += a * b.z_full[2 * k + c];
        }
        (now, dp, df)
    }

    /// Rate pair `pair` of [`Pmpc::pin_rates`] (0: the horizon's start and node 1; `n`: node
    /// N and the horizon's end; else nodes `pair` and `pair + 1`): its node weights into
    /// `w[..n]` (zeroed first) and its spacing, s, from `buf.node_t`.
    pub(super) fn rate_pair(&self, pair: usize, w: &mut [f64]) -> f64 {
        let n = self.grid.n;
        let (checks, node_t) = (&self.buf.checks, &self.buf.node_t);
        w[..n].fill(0.0);
        if pair == 0 {
            for (k, &a) in checks.weights(0).iter().enumerate() {
                w[k] = -a;
            }
            w[0] += 1.0;
            node_t[0] - self.profile.t0_s
        } else if pair == n {
            for (k, &a) in checks.weights(checks.len() - 1).iter().enumerate() {
                w[k] = a;
            }
            w[n - 1] -= 1.0;
            self.profile.tf_s - node_t[n - 1]
        } else {
            w[pair] = 1.0;
            w[pair - 1] = -1.0;
            node_t[pair] - node_t[pair - 1]
        }
    }

    /// Linear mode: pins the change of a command value between adjacent check points (the
    /// horizon's start and node 1, adjacent nodes, node N and the horizon's end) where the
    /// capped secondary step takes it past the rate limit further than the primary step
    /// does: at 95 % of the limit, `rate_max / max(kc_est)` times their spacing, as the QP's
    /// rate rows bound it (or where the primary step already has it). Returns whether it
    /// added a pin. Measured (lockstep, the thrust-change family): without these rows the
    /// pursuit after a kT 1.15 change at 30 s piled alpha onto its 60 deg bound at a cut-off
    /// 1.4 s early and stalled at -0.0788 deg; with the node pairs only, -0.0331 deg; with the
    /// ends too it meets every condition, as the QP does. `buf.node_t` holds the node times.
    fn pin_rates(&mut self, cap: f64) -> bool {
        let n = self.grid.n;
        let kc_max = self.kc_est[0].max(self.kc_est[1]);
        let rate = self.settings.bounds.rate_max_rps / kc_max;
        let mut added = false;
        for pair in 0..=n {
            let mut w = [0.0; NZ_MAX / 2];
            let lim = rate * self.rate_pair(pair, &mut w).max(0.0);
            for c in 0..2 {
                let (now, dp, df) = self.step_values(&w[..n], c);
                let primary_end = now + dp;
                let capped_end = primary_end + cap * (df - dp);
                // Below the solver's round-off (a value the primary step already has past
                // the rate would otherwise be pinned again, and the step go singular).
                const SLACK_RAD: f64 = 1e-12;
                if capped_end.abs() <= lim || capped_end.abs() <= primary_end.abs() + SLACK_RAD {
                    continue;
                }
                let target = if primary_end.abs() > lim {
                    primary_end
                } else {
                    0.95 * lim * capped_end.signum()
                };
                let mut coef = [0.0; NZ_MAX];
                for (k, &a) in w[..n].iter().enumerate() {
                    coef[2 * k + c] = a;
                }
                let rhs = dp + (target - primary_end) / cap;
                if self.buf.pins.push(&coef[..2 * n], rhs) {
                    added = true;
                }
            }
        }
        added
    }

    /// Linear mode: where the capped secondary step would push a command value (at a check
    /// point of `bound_checks`: a node, a horizon end or a midpoint) further past an actuator
    /// bound than the primary step does, re-solves the full step with that value pinned half
    /// a degree inside the bound, until no value crosses (at most `MAX_PINS` pins); returns
    /// the cap to use; each round also pins the rates ([`Pmpc::pin_rates`]), and where a
    /// rate pin makes the step singular the rounds are made again without them. The linear
    /// mode has no inequality constraints, so without this a secondary step that wants to
    /// go past a bound is refused whole (a command past the bound would not fly as
    /// predicted) and the secondary condition is never pursued where the flight runs along
    /// a bound (kT > 1: alpha at its 60 deg bound at cut-off). A pinned value is an
    /// equality on the step, not an inequality: an active-set step, not the QP's optimum,
    /// and every later check (nonlinear prediction, `secondary_crosses`) still applies.
    pub(super) fn pin_inside_bounds(&mut self, dpsi: &[f64; NC], cap: f64) -> f64 {
        // With the rate pins first; where they make the step singular, the bounds' alone
        // from the start, as if the rate were not pinned.
        self.pin_rounds(dpsi, cap, true)
            .unwrap_or_else(|| self.pin_rounds(dpsi, cap, false).unwrap_or(cap))
    }

    /// The rounds of [`Pmpc::pin_inside_bounds`], pinning the rates too with `rates`:
    /// `None` when a step with a rate pin was singular (nothing is then kept).
    fn pin_rounds(&mut self, dpsi: &[f64; NC], mut cap: f64, rates: bool) -> Option<f64> {
        let n = self.grid.n;
        let limits = self.command_limits();
        self.buf.pins.clear();
        let mut rate_pinned = false;
        if rates {
            self.grid
                .node_times(self.profile.t0_s, self.profile.tf_s, &mut self.buf.node_t);
        }
        for _ in 0..MAX_PINS {
            let mut added = false;
            for q in 0..self.buf.checks.len() {
                for c in 0..2 {
                    let w = self.buf.checks.weights(q);
                    let (now, dp, df) = self.step_values(w, c);
                    let (lo, hi) = (limits.u_min[c], limits.u_max[c]);
                    let primary_end = now + dp;
                    let capped_end = primary_end + cap * (df - dp);
                    if excess(capped_end, lo, hi) <= excess(primary_end, lo, hi) {
                        continue;
                    }
                    // Inside with the primary step alone: pin it inside the bound. Beyond
                    // it already (the linear primary step may go there): the secondary part
                    // adds nothing to it.
                    let (pin_lo, pin_hi) = limits.pin_range(c);
                    let target = if primary_end > hi || primary_end < lo {
                        primary_end
                    } else if capped_end > hi {
                        pin_hi
                    } else {
                        pin_lo
                    };
                    let mut coef = [0.0; NZ_MAX];
                    for (k, &a) in w.iter().enumerate() {
                        coef[2 * k + c] = a;
                    }
                    let rhs = dp + (target - primary_end) / cap;
                    if self.buf.pins.push(&coef[..2 * n], rhs) {
                        added = true;
                    }
                }
            }
            if rates && self.pin_rates(cap) {
                added = true;
                rate_pinned = true;
            }
            if !added {
                return Some(cap);
            }
            if self.solve_pinned(dpsi).is_err() {
                if rate_pinned {
                    return None;
                }
                // Too many pins for the conditions (singular): the unpinned step, which the
                // bound check will then refuse.
                let b = &mut self.buf;
                b.pins.clear();
                if solve_condensed_into(&b.spec_full, &self.ws.g, &b.w, &b.z0, dpsi, &mut b.z_full)
                    .is_err()
                {
                    b.z_full.copy_from(&b.z_primary);
                }
                return Some(cap);
            }
            // A smaller cap keeps every pinned value inside (it moves less toward its pin).
            cap = cap.min(self.secondary_cap());
            if self.buf.pins.len() == MAX_PINS {
                return Some(cap);
            }
        }
        Some(cap)
    }
}
