//! The correction step: the linear or the QP solve of the linearised miss.

use super::*;

impl Pmpc {
    /// Solves one step in the configured mode (linear solve or QP) into `z_full` (`full`) or
    /// `z_primary`.
    fn solve_step(
        &mut self,
        full: bool,
        dpsi: &[f64; NC],
        outcome: &mut CycleOutcome,
    ) -> Result<(), GuidanceError> {
        let t = Instant::now();
        let b = &mut self.buf;
        let spec = if full { &b.spec_full } else { &b.spec_primary };
        spec.weights_into(
            &self.grid,
            &self.profile.u,
            self.lin.t_ref_s,
            &mut b.w,
            &mut b.z0,
        );
        let out = if full {
            &mut b.z_full
        } else {
            &mut b.z_primary
        };
        // QP mode too: the linear step is the QP's answer when it meets every row
        // (`QpWorkspace::solve_from`), and costs ~1 % of a Clarabel solve.
        let linear = solve_condensed_into(spec, &self.ws.g, &b.w, &b.z0, dpsi, out);
        if self.settings.qp() {
            self.solve_qp_step(full, dpsi, linear.is_ok(), outcome)?;
        } else {
            linear?;
        }
        outcome.timings.solve_ns += ns_since(t);
        Ok(())
    }

    /// QP mode's step into `z_full` (`full`) or `z_primary`, whose linear step (when
    /// `linear_ok`) is already there and is kept if it meets every row of the QP.
    fn solve_qp_step(
        &mut self,
        full: bool,
        dpsi: &[f64; NC],
        linear_ok: bool,
        outcome: &mut CycleOutcome,
    ) -> Result<(), GuidanceError> {
        let s = &self.settings;
        let b = &mut self.buf;
        let spec = if full { &b.spec_full } else { &b.spec_primary };
        // The rows bound the deflection the plant will fly, `kc_est u`, not the
        // command: with kc 0.55 a command at the 60 deg bound flies only
        // 33 deg. The rate limit acts on the deflection alike; one rate for both axes
        // takes the larger effectiveness.
        let (u_min, u_max) = s.bounds.command_bounds(self.kc_est);
        let kc_max = self.kc_est[0].max(self.kc_est[1]);
        let bounds = QpBounds {
            u_min,
            u_max,
            rate_max_rps: s.bounds.rate_max_rps / kc_max,
            dtf_max_s: s.qp_dtf_max_s.min(s.max_dtf_s),
            slack_weight: s.qp_slack_weight,
            // Infinite in lockstep: no wall clock is read for a decision there.
            time_limit_s: s.qp_time_limit_s.unwrap_or(f64::INFINITY),
            max_iter: s.qp_max_iter,
        };
        self.grid
            .node_times(self.profile.t0_s, self.profile.tf_s, &mut b.node_t);
        b.qp_ends.t0_s = self.profile.t0_s;
        b.qp_ends.tf_s = self.profile.tf_s;
        let (qp, out) = if full {
            (&mut b.qp_full, &mut b.z_full)
        } else {
            (&mut b.qp_primary, &mut b.z_primary)
        };
        let tq = Instant::now();
        let step = qp.solve_from(
            &QpProblem {
                spec,
                g_all: &self.ws.g,
                w: &b.w,
                z0: &b.z0,
                dpsi,
                u: &self.profile.u,
                node_t_s: &b.node_t,
                t_ref_s: self.lin.t_ref_s,
                bounds: &bounds,
                ends: Some(&b.qp_ends),
            },
            linear_ok.then_some(&*out),
        );
        outcome.timings.qp_ns += ns_since(tq);
        let step = step?;
        outcome.qp_iterations += step.iterations;
        // The most rows any QP of the cycle had active.
        outcome.qp_active_bounds = outcome
            .qp_active_bounds
            .max(u32::try_from(step.active_bounds).unwrap_or(u32::MAX));
        out.copy_from(qp.z());
        if full {
            b.active_full = step.active_bounds;
        } else {
            b.active_primary = step.active_bounds;
        }
        Ok(())
    }

    /// Linearises at the current prediction and computes the terminal sensitivities (into
    /// `self.lin`, `self.ws`); returns the cycle's current miss scaled as the correction
    /// solves it.
    pub(super) fn linearized_miss(
        &mut self,
        model: &PredictionModel,
        outcome: &mut CycleOutcome,
    ) -> Result<[f64; NC], GuidanceError> {
        let h = 0.5 * (self.profile.tf_s - self.profile.t0_s);
        let t = Instant::now();
        linearize(model, &self.pred, &self.scaling, h, &mut self.lin);
        sensitivity(&self.grid, &self.lin, &mut self.ws)?;
        outcome.timings.linearize_ns += ns_since(t);
        let d = outcome.miss_after;
        Ok(std::array::from_fn(|c| d[c] / self.scaling.sx[c]))
    }

    /// One correction from the current profile (which `self.pred` predicts): linearise, solve,
    /// cap, check against the nonlinear prediction, accept or fall back.
    pub(super) fn correct(
        &mut self,
        x0: &State,
        model: &PredictionModel,
        outcome: &mut CycleOutcome,
    ) -> Result<(), GuidanceError> {
        let dpsi = self.linearized_miss(model, outcome)?;
        let d = outcome.miss_after;
        let before = self.primary_measure(&d);
        let pursue_secondary = self.pursues_secondary(&d);
        self.solve_step(false, &dpsi, outcome)?;
        let mut best = f64::INFINITY;
        if pursue_secondary {
            // The secondary conditions are pursued only with steps that do not spoil the
            // primary ones: their contribution (in the primary conditions' null space in the
            // linear model) is capped so the step stays near-linear, and if the nonlinear
            // check rejects it, the primary step alone is tried. In QP mode both steps meet
            // the bounds, so every point between them does too.
            self.solve_step(true, &dpsi, outcome)?;
            let mut cap = self.secondary_cap();
            if !self.settings.qp() {
                let t = Instant::now();
                cap = self.pin_inside_bounds(&dpsi, cap);
                outcome.timings.solve_ns += ns_since(t);
                outcome.secondary_pins = outcome
                    .secondary_pins
                    .max(u32::try_from(self.buf.pins.len()).unwrap_or(u32::MAX));
            }
            let b = &mut self.buf;
            // z_full <- z_primary + cap (z_full - z_primary)
            for j in 0..b.z_full.len() {
                b.z_full[j] = b.z_primary[j] + cap * (b.z_full[j] - b.z_primary[j]);
            }
            match self.try_candidate(x0, model, outcome, before, true) {
                Ok(()) => return Ok(()),
                Err(after) => best = after,
            }
        }
        match self.try_candidate(x0, model, outcome, before, false) {
            Ok(()) => Ok(()),
            Err(after) => Err(GuidanceError::MissGrew {
                before,
                after: after.min(best),
            }),
        }
    }
}
