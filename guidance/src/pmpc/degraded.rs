//! The degraded correction once an actuator fault is detected: damped least squares that
//! hold the conditions already met.

use super::*;

impl Pmpc {
    /// How far the held conditions lie outside their tolerances, summed in tolerances (0
    /// when every held one is met).
    pub(super) fn held_excess(&self, d: &[f64; NC]) -> f64 {
        let tol = self.settings.tolerances;
        (0..NC)
            .filter(|&c| self.held[c])
            .map(|c| (d[c].abs() / tol[c] - 1.0).max(0.0))
            .sum()
    }

    /// One damped least-squares correction (see [`crate::least_squares`]) over the axes that
    /// follow their command and the cut-off, minimising the primary miss in gate tolerances:
    /// with one axis faulty the conditions cannot all be met, and the equality step then asks
    /// for hundreds of degrees. The damping starts small and grows until the nonlinear
    /// prediction confirms that the miss falls; node values stay inside the command limits.
    pub(super) fn correct_degraded(
        &mut self,
        x0: &State,
        model: &PredictionModel,
        outcome: &mut CycleOutcome,
    ) -> Result<(), GuidanceError> {
        let n = self.grid.n;
        let dpsi = self.linearized_miss(model, outcome)?;
        let d = outcome.miss_after;
        let mut weight = [0.0; NC];
        // A condition the prediction meets, or nearly meets, is held: its row weighs
        // KEEP_MET_WEIGHT times more, and a step may not take it farther outside its
        // tolerance. Without that the 2-norm trades a met condition (a latitude the fault of
        // alpha hardly moves, inside its 1e-5 deg) for a sliver of the large misses, and ends
        // worse in it than flying on unguided would. "Nearly": a longitude predicted at 1.06
        // tolerances when the fault is detected is one the unguided flight meets.
        let tol = self.settings.tolerances;
        let judged = |c: usize| {
            self.settings.correction.primary.contains(&c)
                || self.settings.correction.secondary.contains(&c)
        };
        if self.keep_met {
            for c in 0..NC {
                if judged(c) && d[c].abs() <= HOLD_NEAR * tol[c] {
                    self.held[c] = true;
                }
            }
        }
        for &c in &self.settings.correction.primary {
            weight[c] = self.scaling.sx[c] / tol[c];
        }
        for c in 0..NC {
            if self.keep_met && self.held[c] {
                weight[c] = KEEP_MET_WEIGHT * self.scaling.sx[c] / tol[c];
            }
        }
        let nz = self.buf.z_primary.len();
        let mut free = [false; NZ_MAX];
        for (j, f) in free.iter_mut().enumerate().take(nz) {
            *f = if j < 2 * n {
                self.axes[j % 2].follows()
            } else {
                self.settings.correction.free_tf
            };
        }
        let judge = DegradedJudge {
            before: self.tolerance_norm(&d),
            excess_before: self.held_excess(&d),
            burnout: self.burnout_time(self.profile.t0_s, x0[MASS]),
            limits: self.deflection_limits(),
        };
        let mut best = f64::INFINITY;
        // Whole steps at every damping first; then shorter steps along the same directions:
        // the miss is nonlinear in a large cut-off change, and a held condition the linear
        // step keeps can leave its tolerance at full length while a fraction of the step
        // keeps it and still lowers the miss (a hard-over late in the burn, that wants a
        // cut-off seconds earlier, gets there over several cycles).
        for (i, fraction) in DEGRADED_STEP_FRACTIONS.into_iter().enumerate() {
            for (k, damping) in DEGRADED_DAMPINGS.into_iter().enumerate() {
                if i == 0 {
                    let t = Instant::now();
                    let solved = solve_ls(
                        &LsProblem {
                            g: &self.ws.g,
                            dpsi: &dpsi,
                            row_weight: &weight,
                            free: &free[..nz],
                            damping,
                        },
                        &mut self.buf.ls,
                        &mut self.buf.z_degraded[k],
                    );
                    outcome.timings.solve_ns += ns_since(t);
                    solved?;
                }
                self.buf.z_primary.copy_from(&self.buf.z_degraded[k]);
                let (scale, dtf_s) = self.first_scale(false);
                match self.try_degraded(x0, model, &judge, scale * fraction, dtf_s, outcome) {
                    Ok(()) => return Ok(()),
                    Err(norm) => best = best.min(norm),
                }
            }
        }
        Err(GuidanceError::MissGrew {
            before: judge.before,
            after: best,
        })
    }

    /// Predicts the current profile plus `scale` times the degraded step and takes it when
    /// [`DegradedJudge::accepts`] it; otherwise returns the primary miss it would have
    /// (infinite when it cannot be flown or predicted).
    fn try_degraded(
        &mut self,
        x0: &State,
        model: &PredictionModel,
        judge: &DegradedJudge,
        scale: f64,
        dtf_s: f64,
        outcome: &mut CycleOutcome,
    ) -> Result<(), f64> {
        self.fill_candidate(false, scale, dtf_s, judge.burnout);
        let l = &judge.limits;
        for u in self.buf.cand.u.iter_mut() {
            for (c, v) in u.iter_mut().enumerate() {
                *v = v.clamp(l.u_min[c], l.u_max[c]);
            }
        }
        if !self.buf.cand.is_valid() {
            return Err(f64::INFINITY);
        }
        let t = Instant::now();
        let ok = predict(&self.grid, model, x0, &self.buf.cand, &mut self.trial);
        outcome.timings.predict_ns += ns_since(t);
        if ok.is_err() {
            return Err(f64::INFINITY);
        }
        let after = miss(&self.target, &self.trial.xf);
        let norm = self.tolerance_norm(&after);
        if !judge.accepts(self.keep_met, norm, self.held_excess(&after)) {
            return Err(norm);
        }
        std::mem::swap(&mut self.profile, &mut self.buf.cand);
        std::mem::swap(&mut self.pred, &mut self.trial);
        outcome.miss_after = after;
        Ok(())
    }
}
/// How much more a condition the prediction meets weighs in the degraded correction than
/// one it misses (see [`Pmpc::correct_degraded`]).
const KEEP_MET_WEIGHT: f64 = 1e3;

/// RK4 substeps per node interval of the prediction once a fault is detected (see
/// [`Pmpc::model`]): the best-achievable solve's.
pub(super) const DEGRADED_SUBSTEPS: usize = crate::best::SUBSTEPS;

/// The fractions of a degraded step tried, longest first (see [`Pmpc::correct_degraded`]).
const DEGRADED_STEP_FRACTIONS: [f64; 3] = [1.0, 0.3, 0.1];

/// The Levenberg-Marquardt dampings of a degraded correction, tried in this order at each
/// step fraction (relative to the normal matrix's largest diagonal entry).
pub(super) const DEGRADED_DAMPINGS: [f64; 4] = [1e-9, 1e-6, 1e-3, 1e-1];

/// What a degraded step is judged against: the miss before it and where it may go.
pub(super) struct DegradedJudge {
    /// The primary miss in tolerances before the step.
    pub(super) before: f64,
    /// The held conditions' excess before the step (see [`Pmpc::held_excess`]).
    pub(super) excess_before: f64,
    /// The latest cut-off (burnout).
    pub(super) burnout: f64,
    /// The command limits of the degraded correction.
    pub(super) limits: CommandLimits,
}

impl DegradedJudge {
    /// Held conditions first: a step may not take one farther outside its tolerance; one
    /// that brings the held conditions closer to their tolerances is taken even if the
    /// primary miss grows a little (by at most [`HELD_RETURN_GROWTH`] of it), one that does
    /// not must lower it. Without holding, the miss must fall.
    pub(super) fn accepts(&self, keep_met: bool, norm: f64, excess_after: f64) -> bool {
        if keep_met {
            (excess_after < self.excess_before && norm <= self.before * (1.0 + HELD_RETURN_GROWTH))
                || (excess_after <= self.excess_before && norm < self.before)
        } else {
            norm < self.before
        }
    }
}

/// How much a degraded step that brings a held condition back inside its tolerance may let
/// the primary miss grow, as a fraction of it. Unbounded, such a step once cut the engine
/// off 19 s early: both actuators floating, a float of beta detected at 27.2 s, the step
/// moved the cut-off 10 s earlier because the heading (held at 1.1 tolerances) came back
/// in, while the primary miss went from 4,700 to 37,000 tolerances; three more such
/// cycles and the flight ended at 27.8 s with the speed 670 m/s short (68,190 against a
/// best of 4,829).
pub(super) const HELD_RETURN_GROWTH: f64 = 0.02;

/// A judged condition predicted within this many tolerances is held by the degraded
/// correction (see [`Pmpc::correct_degraded`]).
pub(super) const HOLD_NEAR: f64 = 2.0;

/// Puts every node value inside the command bounds `lo .. hi`.
pub(super) fn clip_nodes(p: &mut ControlProfile, lo: [f64; 2], hi: [f64; 2]) {
    for u in p.u.iter_mut() {
        for (c, v) in u.iter_mut().enumerate() {
            *v = v.clamp(lo[c], hi[c]);
        }
    }
}
