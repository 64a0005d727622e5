//! A candidate profile: scaled, filled, checked against the limits and the nonlinear
//! prediction.

use super::*;

impl Pmpc {
    /// Tries the step in `z_full` (`full`) or `z_primary`, capped and halved, until the
    /// nonlinear prediction confirms that the primary measure falls or stays below a ceiling,
    /// and accepts it. Returns the best primary measure seen when no length passes.
    ///
    /// The ceiling is the gate (1) for a primary step, and `secondary_drift` gate tolerances
    /// for a step that also pursues the secondary conditions (the gate again in the last
    /// `secondary_stop_s`, [`Pmpc::ceiling`]): the secondary part
    /// lies in the primary conditions' null space only in the linear model, so its curvature
    /// moves the primary misses a little (the Maratos effect of SQP methods), and the next
    /// correction, whose primary rows are equalities, takes that back. Measured (lockstep,
    /// Table 4 kT 1.15 linear): a 1 deg secondary step left the primary misses at ~2 gate
    /// tolerances through most of the burn, so with the gate as the ceiling (drift 1) every
    /// secondary step was halved or refused and longitude stopped at 0.056 deg; drift 2:
    /// 4.5e-3 deg; drift 3 to 16: met (the whole table alike, EXPERIMENTS.md). After a
    /// thrust change during the burn 4 was not enough: QP kT 1.15 from 30 s stalled at
    /// -0.018 deg, linear kT 1.15 from 20 s at -0.023 deg; at 8 both meet every condition.
    pub(super) fn try_candidate(
        &mut self,
        x0: &State,
        model: &PredictionModel,
        outcome: &mut CycleOutcome,
        before: f64,
        full: bool,
    ) -> Result<(), f64> {
        let (mut scale, dtf_s) = self.first_scale(full);
        let burnout = self.burnout_time(self.profile.t0_s, x0[MASS]);
        let merit_before = self.primary_merit(&outcome.miss_after);
        let limits = self.command_limits();
        let ceiling = self.ceiling(full);
        let mut best = f64::INFINITY;
        for _ in 0..4 {
            self.fill_candidate(full, scale, dtf_s, burnout);
            if self.flyable(full, &limits, scale) && self.buf.cand.is_valid() {
                let t = Instant::now();
                let ok = predict(&self.grid, model, x0, &self.buf.cand, &mut self.trial);
                outcome.timings.predict_ns += ns_since(t);
                if ok.is_ok() {
                    let after = miss(&self.target, &self.trial.xf);
                    let measure = self.primary_measure(&after);
                    let qp_progress = self.qp_progress(full, before, merit_before, &after);
                    if full && before <= ceiling {
                        // The primary misses are within the drift ceiling, so the step is
                        // mostly secondary: if the nonlinear prediction shows no secondary
                        // progress (an unreachable longitude: kT < 1), it would only stir
                        // the controls, and a shorter one gains no more. The primary step
                        // alone is tried. With a large primary correction to make, the
                        // secondary miss before the step is no yardstick (the primary part
                        // moves it too): measured, judging such steps too refused the
                        // benchmarked thrust-loss cycle's full step and cost it one more
                        // prediction (42.6 -> 51.3 us at N = 10).
                        self.secondary_stalled =
                            !self.secondary_gained(&outcome.miss_after, &after);
                        if self.secondary_stalled {
                            break;
                        }
                    }
                    if self.measure_accepts(full, before, measure) || qp_progress {
                        std::mem::swap(&mut self.profile, &mut self.buf.cand);
                        std::mem::swap(&mut self.pred, &mut self.trial);
                        outcome.miss_after = after;
                        return Ok(());
                    }
                    best = best.min(measure);
                }
            }
            scale *= 0.5;
        }
        Err(best)
    }

    /// The first length of the step in `z_full` (`full`) or `z_primary`, and its cut-off
    /// change `dtf_s` (s, at full length): the globalisation caps the largest angle change at
    /// `max_step_rad` and the cut-off change at `max_dtf_s`.
    pub(super) fn first_scale(&self, full: bool) -> (f64, f64) {
        let n = self.grid.n;
        let z = if full {
            &self.buf.z_full
        } else {
            &self.buf.z_primary
        };
        let mut scale = 1.0_f64;
        let du_max = (0..2 * n).map(|j| z[j].abs()).fold(0.0, f64::max);
        if du_max > self.settings.max_step_rad {
            scale = self.settings.max_step_rad / du_max;
        }
        let dtf_s = if self.settings.correction.free_tf {
            z[2 * n] * self.lin.t_ref_s
        } else {
            0.0
        };
        if dtf_s.abs() * scale > self.settings.max_dtf_s {
            scale = self.settings.max_dtf_s / dtf_s.abs();
        }
        (scale, dtf_s)
    }

    /// The candidate profile: the current one plus `scale` times the step, its cut-off no
    /// later than `burnout`.
    pub(super) fn fill_candidate(&mut self, full: bool, scale: f64, dtf_s: f64, burnout: f64) {
        let n = self.grid.n;
        let z = if full {
            &self.buf.z_full
        } else {
            &self.buf.z_primary
        };
        let cand = &mut self.buf.cand;
        cand.t0_s = self.profile.t0_s;
        cand.u.copy_from_slice(&self.profile.u);
        for k in 0..n {
            cand.u[k][0] += scale * z[2 * k];
            cand.u[k][1] += scale * z[2 * k + 1];
        }
        cand.tf_s = (self.profile.tf_s + scale * dtf_s).min(burnout);
        if self.settings.qp() {
            // The interior-point solution meets the bounds to the solver's tolerance; a
            // hair beyond is still beyond.
            let (lo, hi) = self.settings.bounds.command_bounds(self.kc_est);
            clip_nodes(&mut self.buf.cand, lo, hi);
        }
    }

    /// Whether the candidate flies as predicted. A secondary step that commands past an
    /// actuator bound (at a node, or at the horizon's extrapolated ends) would not: the plant
    /// saturates. Only the primary step may do that (linear mode ignores bounds by design),
    /// so the full step may take no command value further past a bound than the primary
    /// step of the same length does.
    fn flyable(&self, full: bool, limits: &CommandLimits, scale: f64) -> bool {
        !full
            || !secondary_crosses(
                &self.buf.checks,
                limits,
                &self.profile.u,
                self.buf.z_primary.as_slice(),
                scale,
                &self.buf.cand.u,
            )
    }

    /// QP mode: the bounds may make the conditions unreachable (the slack takes the rest):
    /// then the bounded step is the best there is, and it is accepted when it lowers the
    /// scaled miss norm (from `merit_before` to that of `after`) even if one condition's
    /// tolerance-normalised miss does not fall. Only when a bound is active in that QP: with
    /// none, the QP step is the linear one and is judged alike (so the two modes fly the same
    /// flight).
    fn qp_progress(&self, full: bool, before: f64, merit_before: f64, after: &[f64; NC]) -> bool {
        let active = if full {
            self.buf.active_full
        } else {
            self.buf.active_primary
        };
        self.settings.qp() && active > 0 && before > 1.0 && self.primary_merit(after) < merit_before
    }
}
