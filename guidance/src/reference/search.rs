//! One reference search's fixed parts and its two kinds of step: the Newton step on the
//! conditions (line search plus a second-order correction) and the minimum-effort step that
//! keeps the miss inside tolerance.

use nalgebra::{DMatrix, DVector};

use crate::correction::{CorrectionSpec, NC, miss, solve_condensed};
use crate::error::GuidanceError;
use crate::gauss::LgGrid;
use crate::predict::{Prediction, PredictionModel, predict};
use crate::profile::ControlProfile;
use crate::scaling::Scaling;

use super::ReferenceProblem;

/// The fixed parts of one reference search: the problem, grid, prediction model and scaling.
pub(super) struct Search<'a> {
    pub(super) p: &'a ReferenceProblem,
    pub(super) grid: LgGrid,
    pub(super) model: PredictionModel,
    pub(super) scaling: Scaling,
}

/// One linearised correction: the solve `z`, the length `scale` its caps allow, and its
/// cut-off change `dtf` (s, at full length) with the time scale `t_ref_s` of `z`'s last entry.
pub(super) struct Step {
    pub(super) z: DVector<f64>,
    pub(super) scale: f64,
    pub(super) dtf: f64,
    pub(super) t_ref_s: f64,
}

impl<'a> Search<'a> {
    /// The search of problem `p`: its grid, the unbounded prediction model at the vehicle's
    /// nominal thrust, and the scaling at the conditions' values.
    pub(super) fn new(p: &'a ReferenceProblem) -> Result<Search<'a>, GuidanceError> {
        Ok(Search {
            p,
            grid: LgGrid::new(p.guess.u.len())?,
            model: PredictionModel::unbounded(p.vehicle.nominal(), [1.0, 1.0], p.substeps),
            scaling: Scaling::at(&p.values),
        })
    }

    /// The common spec of the search's corrections at effort `e`: the conditions met
    /// exactly, free cut-off.
    pub(super) fn spec(&self, effort_e: f64) -> CorrectionSpec {
        CorrectionSpec {
            primary: self.p.conditions.clone(),
            secondary: Vec::new(),
            secondary_weight: 0.0,
            effort_e,
            free_tf: true,
            dtf_weight: self.p.dtf_weight,
        }
    }

    /// The largest miss of the conditions, in tolerances.
    pub(super) fn measure(&self, d: &[f64; NC]) -> f64 {
        self.p
            .conditions
            .iter()
            .map(|&c| d[c].abs() / self.p.tolerances[c])
            .fold(0.0, f64::max)
    }

    /// The miss of the conditions as a scaled 2-norm: the Newton merit.
    pub(super) fn merit(&self, d: &[f64; NC]) -> f64 {
        self.p
            .conditions
            .iter()
            .map(|&c| (d[c] / self.scaling.sx[c]).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// The miss in scaled units.
    pub(super) fn scaled(&self, d: &[f64; NC]) -> [f64; NC] {
        let mut v = [0.0; NC];
        for c in 0..NC {
            v[c] = d[c] / self.scaling.sx[c];
        }
        v
    }

    /// The predicted miss of `cand` (into `trial`); `None` when the profile is invalid or the
    /// prediction fails.
    pub(super) fn trial_miss(
        &self,
        cand: &ControlProfile,
        trial: &mut Prediction,
    ) -> Option<[f64; NC]> {
        (cand.is_valid() && predict(&self.grid, &self.model, &self.p.initial, cand, trial).is_ok())
            .then(|| miss(&self.p.values, &trial.xf))
    }

    /// The correction of miss `d` from `profile` with sensitivity `g`, and the length that
    /// keeps its largest angle change within `max_step_rad` and its cut-off change within
    /// `max_dtf_s`.
    pub(super) fn step(
        &self,
        spec: &CorrectionSpec,
        profile: &ControlProfile,
        t_ref_s: f64,
        g: &DMatrix<f64>,
        d: &[f64; NC],
    ) -> Result<Step, GuidanceError> {
        let n = self.grid.n;
        let (w, z0) = spec.weights(&self.grid, &profile.u, t_ref_s);
        let z = solve_condensed(spec, g, &w, &z0, &self.scaled(d))?;
        let du_max = (0..2 * n).map(|j| z[j].abs()).fold(0.0, f64::max);
        let dtf = z[2 * n] * t_ref_s;
        let scale = 1.0_f64
            .min(self.p.max_step_rad / du_max.max(1e-300))
            .min(self.p.max_dtf_s / dtf.abs().max(1e-300));
        Ok(Step {
            z,
            scale,
            dtf,
            t_ref_s,
        })
    }

    /// A Newton step from `profile` at miss `d`: the best of a line search on the merit, then
    /// a second-order correction; `None` when no length lowers the merit.
    pub(super) fn newton_candidate(
        &self,
        profile: &ControlProfile,
        step: &Step,
        d: &[f64; NC],
        spec: &CorrectionSpec,
        g: &DMatrix<f64>,
        trial: &mut Prediction,
    ) -> Result<Option<(ControlProfile, f64)>, GuidanceError> {
        let n = self.grid.n;
        let p = self.p;
        // Line search on the scaled miss norm (the Newton merit function): the best of a
        // few step lengths, since the first steps from a poor guess are far from linear.
        let before = self.merit(d);
        let mut chosen: Option<(ControlProfile, f64)> = None;
        for frac in [1.0, 0.8, 0.6, 0.4, 0.2, 0.1] {
            let cand = stepped(profile, &step.z, step.scale * frac, step.dtf);
            if let Some(after) = self.trial_miss(&cand, trial) {
                let m = self.merit(&after);
                if m < before && chosen.as_ref().is_none_or(|(_, bm)| m < *bm) {
                    chosen = Some((cand, m));
                }
            }
        }
        // Second-order correction (as in SQP): the miss left by the nonlinear step is
        // corrected once more with the same linearisation, before the next one.
        if let Some((cand, m)) = chosen.clone() {
            predict(&self.grid, &self.model, &p.initial, &cand, trial)?;
            let soc_spec = CorrectionSpec {
                effort_e: 0.0,
                ..spec.clone()
            };
            let (w2, z02) = soc_spec.weights(&self.grid, &cand.u, step.t_ref_s);
            let z2 = solve_condensed(
                &soc_spec,
                g,
                &w2,
                &z02,
                &self.scaled(&miss(&p.values, &trial.xf)),
            )?;
            let cand2 = stepped(&cand, &z2, 1.0, z2[2 * n] * step.t_ref_s);
            if let Some(after) = self.trial_miss(&cand2, trial) {
                let m2 = self.merit(&after);
                if m2 < m {
                    chosen = Some((cand2, m2));
                }
            }
        }
        Ok(chosen)
    }

    /// A minimum-effort step from `profile`: the longest of four halvings whose miss stays
    /// inside tolerance; `None` when none does.
    pub(super) fn effort_candidate(
        &self,
        profile: &ControlProfile,
        step: &Step,
        trial: &mut Prediction,
    ) -> Option<ControlProfile> {
        for frac in [1.0, 0.5, 0.25, 0.125] {
            let cand = stepped(profile, &step.z, step.scale * frac, step.dtf);
            if self
                .trial_miss(&cand, trial)
                .is_some_and(|after| self.measure(&after) <= 1.0)
            {
                return Some(cand);
            }
        }
        None
    }
}

/// The profile after a step `scale * z` (`dtf_s` is the unscaled cut-off change of `z`).
pub(super) fn stepped(
    profile: &ControlProfile,
    z: &DVector<f64>,
    scale: f64,
    dtf_s: f64,
) -> ControlProfile {
    let mut cand = profile.clone();
    for (k, u) in cand.u.iter_mut().enumerate() {
        u[0] += scale * z[2 * k];
        u[1] += scale * z[2 * k + 1];
    }
    cand.tf_s += scale * dtf_s;
    cand
}
