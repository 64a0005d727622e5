//! The degraded correction once an actuator fault is detected: damped least squares that
//! hold the conditions already met.

use super::*;

impl Pmpc {
    /// How far the held conditions lie outside their tolerances, summed in tolerances (0
    /// when every held one is met).
    pub(super) fn held_excess(&self, d: &[f64; NC]) -> f64 {
        (0..NC)
            .filter(|&c| self.held[c])
            .map(|c| self.excess(d, c))
            .sum()
    }

    /// How far condition `c` lies outside its tolerance at miss `d`, in tolerances (0 when
    /// it is met).
    pub(super) fn excess(&self, d: &[f64; NC], c: usize) -> f64 {
        (d[c].abs() / self.settings.tolerances[c] - 1.0).max(0.0)
    }

    /// The judged conditions miss `d` meets or nearly meets (within [`HOLD_NEAR`]
    /// tolerances), and those in `held`.
    pub(super) fn near_met(&self, d: &[f64; NC], held: [bool; NC]) -> [bool; NC] {
        let s = &self.settings;
        std::array::from_fn(|c| {
            let judged = s.correction.primary.contains(&c) || s.correction.secondary.contains(&c);
            held[c] || (judged && d[c].abs() <= HOLD_NEAR * s.tolerances[c])
        })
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
        if self.cutoff_alone() {
            return self.scan_cutoff(x0, model, outcome);
        }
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
        if self.keep_met {
            self.held = self.near_met(&d, self.held);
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

    /// Whether the cut-off is the only choice left: it is free and no axis follows its
    /// command.
    pub(super) fn cutoff_alone(&self) -> bool {
        self.settings.correction.free_tf && !self.axes.iter().any(AxisModel::follows)
    }

    /// With the cut-off the only choice left, the cut-off that minimises the primary miss
    /// on the nonlinear prediction: a scan over the horizon, then a golden-section search
    /// around the best point of the scan. The damped step follows the miss's local slope
    /// and, holding the conditions met so far, stops at the first cut-off where one of them
    /// would leave its tolerance: both axes locked at 21 s and a thrust loss at 37.7 s, it
    /// cut the engine at 41.1 s with the latitude held, 26,300 gate tolerances off, where
    /// cutting at 45.1 s gives 21,700. The gate ranks such a flight by its primary miss
    /// alone, and so does the scan: with nothing else left to choose, a met condition is
    /// let go where that lowers the primary miss. The cut-off found is taken when it lowers
    /// that miss.
    fn scan_cutoff(
        &mut self,
        x0: &State,
        model: &PredictionModel,
        outcome: &mut CycleOutcome,
    ) -> Result<(), GuidanceError> {
        let before = self.tolerance_norm(&outcome.miss_after);
        let lo = self.profile.t0_s + CUTOFF_SCAN_MIN_S;
        let hi = self.burnout_time(self.profile.t0_s, x0[MASS]);
        if hi <= lo {
            return Err(GuidanceError::MissGrew {
                before,
                after: f64::INFINITY,
            });
        }
        let step = (hi - lo) / (CUTOFF_SCAN_POINTS - 1) as f64;
        let (mut a, mut b, mut tf_best, mut norm_best, sections);
        if self.cutoff_scanned_for == Some(self.axes) {
            // Scanned before: the best cut-off moves little from cycle to cycle, so only
            // the bracket of two scan intervals around the current one is searched.
            let tf = self.profile.tf_s.clamp(lo, hi);
            (a, b) = ((tf - step).max(lo), (tf + step).min(hi));
            tf_best = tf;
            norm_best = self.cutoff_norm(x0, model, tf, outcome);
            sections = CUTOFF_SECTIONS_LOCAL;
        } else {
            self.cutoff_scanned_for = Some(self.axes);
            let at = |k: usize| lo + step * k as f64;
            let mut norms = [f64::INFINITY; CUTOFF_SCAN_POINTS];
            for (k, norm) in norms.iter_mut().enumerate() {
                *norm = self.cutoff_norm(x0, model, at(k), outcome);
            }
            let k_best = (0..CUTOFF_SCAN_POINTS)
                .reduce(|b, k| if norms[k] < norms[b] { k } else { b })
                .unwrap_or(0);
            // The golden-section search over the scan points either side of the best one.
            (a, b) = (
                at(k_best.saturating_sub(1)),
                at((k_best + 1).min(CUTOFF_SCAN_POINTS - 1)),
            );
            (tf_best, norm_best) = (at(k_best), norms[k_best]);
            sections = CUTOFF_SECTIONS;
        }
        let r = 0.5 * (5f64.sqrt() - 1.0);
        let mut c = b - r * (b - a);
        let mut d = a + r * (b - a);
        let mut fc = self.cutoff_norm(x0, model, c, outcome);
        let mut fd = self.cutoff_norm(x0, model, d, outcome);
        for _ in 0..sections {
            if fc < fd {
                b = d;
                (d, fd) = (c, fc);
                c = b - r * (b - a);
                fc = self.cutoff_norm(x0, model, c, outcome);
            } else {
                a = c;
                (c, fc) = (d, fd);
                d = a + r * (b - a);
                fd = self.cutoff_norm(x0, model, d, outcome);
            }
        }
        for (tf, norm) in [(c, fc), (d, fd)] {
            if norm < norm_best {
                (tf_best, norm_best) = (tf, norm);
            }
        }
        if norm_best >= before * (1.0 - CUTOFF_GAIN_MIN) {
            return Err(GuidanceError::MissGrew {
                before,
                after: norm_best,
            });
        }
        let norm = self.cutoff_norm(x0, model, tf_best, outcome);
        debug_assert_eq!(norm, norm_best);
        std::mem::swap(&mut self.profile, &mut self.buf.cand);
        std::mem::swap(&mut self.pred, &mut self.trial);
        outcome.miss_after = miss(&self.target, &self.pred.xf);
        Ok(())
    }

    /// The predicted primary miss (gate tolerances) of the current profile cut off at
    /// `tf_s`, left in the candidate and the trial prediction; infinite when it cannot be
    /// predicted.
    fn cutoff_norm(
        &mut self,
        x0: &State,
        model: &PredictionModel,
        tf_s: f64,
        outcome: &mut CycleOutcome,
    ) -> f64 {
        let cand = &mut self.buf.cand;
        cand.t0_s = self.profile.t0_s;
        cand.u.copy_from_slice(&self.profile.u);
        cand.tf_s = tf_s;
        if !cand.is_valid() {
            return f64::INFINITY;
        }
        let t = Instant::now();
        let ok = predict(&self.grid, model, x0, &self.buf.cand, &mut self.trial);
        outcome.timings.predict_ns += ns_since(t);
        if ok.is_err() {
            return f64::INFINITY;
        }
        self.tolerance_norm(&miss(&self.target, &self.trial.xf))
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

/// The cut-offs of the scan when the cut-off is the only choice left, evenly spaced from
/// [`CUTOFF_SCAN_MIN_S`] ahead to burnout (see [`Pmpc::scan_cutoff`]).
const CUTOFF_SCAN_POINTS: usize = 40;
/// The earliest cut-off the scan tries, s after the cycle's time.
const CUTOFF_SCAN_MIN_S: f64 = 0.1;
/// The golden-section steps after the scan: each shrinks the bracket (two scan intervals)
/// by 0.618, to about 1e-4 of a scan interval.
const CUTOFF_SECTIONS: usize = 20;

/// The golden-section steps around the current cut-off once the horizon was scanned for
/// the same axis models (the bracket of two scan intervals to about 3e-3 of it).
const CUTOFF_SECTIONS_LOCAL: usize = 12;
/// The relative gain in the primary miss a cut-off found by the scan must bring to be
/// taken: a gain of less comes from the search's own resolution.
const CUTOFF_GAIN_MIN: f64 = 1e-9;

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
