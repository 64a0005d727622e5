//! The reference generator (docs/math.md §6): from a constant (zero is the hard case) control
//! guess, iterate minimum-total-effort corrections offline, with free final time, until the
//! miss is inside tolerance and the steps have died out. The converged profile is the nominal
//! reference; all six position/velocity components of its end state are the nominal target.

use nalgebra::{DMatrix, DVector};
use shared_types::constants::{G0_MPS2, MU_M3PS2};
use shared_types::state::{GAMMA, LON, MASS, R, State, V};
use shared_types::vehicle::Vehicle;

use crate::correction::{
    CorrectionSpec, NC, SensitivityWorkspace, miss, sensitivity, solve_condensed,
};
use crate::error::GuidanceError;
use crate::gauss::LgGrid;
use crate::linearize::{LinearModel, linearize};
use crate::predict::{Prediction, PredictionModel, predict};
use crate::profile::ControlProfile;
use crate::scaling::Scaling;

/// What the reference must meet and how it is searched.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceProblem {
    /// Vehicle (nominal thrust).
    pub vehicle: Vehicle,
    /// Initial state at `t = 0`.
    pub initial: State,
    /// Conditions to meet (state indices); the others are free.
    pub conditions: Vec<usize>,
    /// Values of the conditions (other components ignored).
    pub values: State,
    /// Tolerances per condition, SI/rad (state order).
    pub tolerances: [f64; NC],
    /// First profile.
    pub guess: ControlProfile,
    /// Weight of a 1 s cut-off change, per s^2.
    pub dtf_weight: f64,
    /// Largest node-angle change per correction, rad.
    pub max_step_rad: f64,
    /// Largest cut-off change per correction, s.
    pub max_dtf_s: f64,
    /// Corrections allowed.
    pub max_corrections: usize,
    /// RK4 sub-steps per segment of the prediction.
    pub substeps: usize,
}

/// One row of the convergence table (paper Table 8): signed errors `achieved - target` of
/// the predicted end state of a profile, SI/rad, and its cut-off.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvergenceRow {
    /// `achieved - target` (state order; longitude against the converged reference's).
    pub error: [f64; NC],
    /// Cut-off of the profile, s.
    pub tf_s: f64,
    /// Largest node-angle change of the correction that produced the profile, rad.
    pub step_rad: f64,
    /// The profile itself (for the convergence plots, paper Figs. 9-10).
    pub profile: ControlProfile,
}

/// The converged reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// The reference profile on `[0, tf]`.
    pub profile: ControlProfile,
    /// Its predicted end state (the nominal target; mass = planned cut-off mass).
    pub end_state: State,
    /// Row 0: the guess; row k: after the k-th correction.
    pub convergence: Vec<ConvergenceRow>,
}

/// Samples the trajectory a profile flies from `x0` (nominal thrust, RK4 at `dt_s`), every
/// `every` steps and at the cut-off: `(t, state, control)`.
pub fn sample_trajectory(
    vehicle: &Vehicle,
    x0: &State,
    profile: &ControlProfile,
    dt_s: f64,
    every: usize,
) -> Result<Vec<(f64, State, [f64; 2])>, GuidanceError> {
    let grid = LgGrid::new(profile.u.len())?;
    let p = vehicle.nominal();
    let steps = ((profile.tf_s - profile.t0_s) / dt_s).ceil().max(1.0) as usize;
    let dt = (profile.tf_s - profile.t0_s) / steps as f64;
    let mut x = *x0;
    let mut out = Vec::with_capacity(steps / every.max(1) + 2);
    for k in 0..=steps {
        let t = profile.t0_s + k as f64 * dt;
        if k % every.max(1) == 0 || k == steps {
            let u = profile.eval(&grid, t);
            out.push((t, x, [u[0], u[1]]));
        }
        if k < steps {
            x = shared_types::rk4::rk4_step(
                |tt, xx| shared_types::dynamics::derivative(xx, &profile.eval(&grid, tt), &p),
                t,
                &x,
                dt,
            );
        }
    }
    Ok(out)
}

/// A first guess of the burn time: the rocket equation for the speed change plus the gravity
/// loss along the mean flight-path angle, iterated to a fixed point.
pub fn burn_time_guess(vehicle: &Vehicle, x0: &State, v_target: f64, gamma_target: f64) -> f64 {
    let ve = G0_MPS2 * vehicle.isp_s;
    let mdot = vehicle.mdot_kgps();
    let g = MU_M3PS2 / (x0[R] * x0[R]);
    let sin_gamma = (0.5 * (x0[GAMMA] + gamma_target)).sin();
    let mut t = 0.0;
    for _ in 0..20 {
        let dv = (v_target - x0[V]) + g * sin_gamma * t;
        let ratio = (-dv / ve).exp();
        t = x0[MASS] * (1.0 - ratio) / mdot;
    }
    t
}

/// Runs the reference generator.
pub fn generate_reference(p: &ReferenceProblem) -> Result<Reference, GuidanceError> {
    let grid = LgGrid::new(p.guess.u.len())?;
    let n = grid.n;
    let search = Search {
        p,
        grid,
        model: PredictionModel::unbounded(p.vehicle.nominal(), [1.0, 1.0], p.substeps),
        scaling: Scaling::at(&p.values),
    };
    let mut profile = p.guess.clone();
    let mut pred = Prediction::with_nodes(n);
    let mut trial = Prediction::with_nodes(n);
    let mut lin = LinearModel::with_nodes(n);
    let mut ws = SensitivityWorkspace::with_nodes(n);
    let spec = CorrectionSpec {
        primary: p.conditions.clone(),
        secondary: Vec::new(),
        secondary_weight: 0.0,
        effort_e: 1.0,
        free_tf: true,
        dtf_weight: p.dtf_weight,
    };
    predict(&search.grid, &search.model, &p.initial, &profile, &mut pred)?;
    let mut rows = vec![ConvergenceRow {
        error: miss(&p.values, &pred.xf).map(|v| -v),
        tf_s: profile.tf_s,
        step_rad: 0.0,
        profile: profile.clone(),
    }];
    let mut effort_steps = 0usize;
    for _ in 0..p.max_corrections {
        let d = miss(&p.values, &pred.xf);
        let in_tol = search.measure(&d) <= 1.0;
        let last = rows.last().map(|r| r.step_rad).unwrap_or(f64::INFINITY);
        if in_tol && effort_steps > 0 && last < 1e-6 {
            return Ok(finish(profile, &pred, rows, p.values[LON]));
        }
        let h = 0.5 * (profile.tf_s - profile.t0_s);
        linearize(&search.model, &pred, &search.scaling, h, &mut lin);
        sensitivity(&search.grid, &lin, &mut ws)?;
        // Outside tolerance: Newton on the conditions (minimum correction, e = 0: quadratic
        // convergence of the miss). Inside: minimum-total-effort steps (e = 1) move the profile
        // to the minimum-effort one while the miss stays inside tolerance.
        let newton = !in_tol;
        let spec = CorrectionSpec {
            effort_e: if newton { 0.0 } else { 1.0 },
            ..spec.clone()
        };
        let step = search.step(&spec, &profile, lin.t_ref_s, &ws.g, &d)?;
        let chosen = if newton {
            search.newton_candidate(&profile, &step, &d, &spec, &ws.g, &mut trial)?
        } else {
            effort_steps += 1;
            search
                .effort_candidate(&profile, &step, &mut trial)
                .map(|c| (c, 0.0))
        };
        let Some((cand, _)) = chosen else {
            if newton {
                break;
            }
            // No effort step keeps the miss: a Newton step comes next (the miss is re-measured
            // against a tighter gate by taking the smallest effort step anyway).
            let cand = stepped(&profile, &step.z, step.scale * 0.125, step.dtf);
            predict(&search.grid, &search.model, &p.initial, &cand, &mut pred)?;
            profile = cand;
            continue;
        };
        let step_rad = cand
            .u
            .iter()
            .zip(&profile.u)
            .map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()))
            .fold(0.0, f64::max);
        profile = cand;
        predict(&search.grid, &search.model, &p.initial, &profile, &mut pred)?;
        rows.push(ConvergenceRow {
            error: miss(&p.values, &pred.xf).map(|v| -v),
            tf_s: profile.tf_s,
            step_rad,
            profile: profile.clone(),
        });
    }
    let d = miss(&p.values, &pred.xf);
    if search.measure(&d) <= 1.0 {
        return Ok(finish(profile, &pred, rows, p.values[LON]));
    }
    Err(GuidanceError::NoConvergence {
        iterations: rows.len() - 1,
        miss: search.measure(&d),
    })
}

/// The fixed parts of one reference search: the problem, grid, prediction model and scaling.
struct Search<'a> {
    p: &'a ReferenceProblem,
    grid: LgGrid,
    model: PredictionModel,
    scaling: Scaling,
}

/// One linearised correction: the solve `z`, the length `scale` its caps allow, and its
/// cut-off change `dtf` (s, at full length) with the time scale `t_ref_s` of `z`'s last entry.
struct Step {
    z: DVector<f64>,
    scale: f64,
    dtf: f64,
    t_ref_s: f64,
}

impl Search<'_> {
    /// The largest miss of the conditions, in tolerances.
    fn measure(&self, d: &[f64; NC]) -> f64 {
        self.p
            .conditions
            .iter()
            .map(|&c| d[c].abs() / self.p.tolerances[c])
            .fold(0.0, f64::max)
    }

    /// The miss of the conditions as a scaled 2-norm: the Newton merit.
    fn merit(&self, d: &[f64; NC]) -> f64 {
        self.p
            .conditions
            .iter()
            .map(|&c| (d[c] / self.scaling.sx[c]).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// The miss in scaled units.
    fn scaled(&self, d: &[f64; NC]) -> [f64; NC] {
        let mut v = [0.0; NC];
        for c in 0..NC {
            v[c] = d[c] / self.scaling.sx[c];
        }
        v
    }

    /// The predicted miss of `cand` (into `trial`); `None` when the profile is invalid or the
    /// prediction fails.
    fn trial_miss(&self, cand: &ControlProfile, trial: &mut Prediction) -> Option<[f64; NC]> {
        (cand.is_valid() && predict(&self.grid, &self.model, &self.p.initial, cand, trial).is_ok())
            .then(|| miss(&self.p.values, &trial.xf))
    }

    /// The correction of miss `d` from `profile` with sensitivity `g`, and the length that
    /// keeps its largest angle change within `max_step_rad` and its cut-off change within
    /// `max_dtf_s`.
    fn step(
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
    fn newton_candidate(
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
    fn effort_candidate(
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
fn stepped(
    profile: &ControlProfile,
    z: &nalgebra::DVector<f64>,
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

fn finish(
    profile: ControlProfile,
    pred: &Prediction,
    mut rows: Vec<ConvergenceRow>,
    lon_value: f64,
) -> Reference {
    // Longitude is free: its error is measured against the converged end state.
    let shift = pred.xf[LON] - lon_value;
    for r in &mut rows {
        r.error[LON] -= shift;
    }
    Reference {
        profile,
        end_state: pred.xf,
        convergence: rows,
    }
}

impl ReferenceProblem {
    /// The reference problem of a validated scenario, from a zero control guess with a
    /// rocket-equation burn time (the paper's Table 8 setting).
    pub fn from_scenario(s: &shared_types::scenario::Scenario) -> ReferenceProblem {
        let x0 = s.initial.to_state();
        let values = s.target.reference_state.to_state();
        let tf = burn_time_guess(&s.vehicle, &x0, values[V], values[GAMMA]);
        ReferenceProblem {
            vehicle: s.vehicle,
            initial: x0,
            conditions: s
                .reference_conditions()
                .iter()
                .map(|c| c.state_index())
                .collect(),
            values,
            tolerances: shared_types::state::Condition::ALL.map(|c| s.guidance.tolerances.si(c)),
            guess: ControlProfile::constant(s.guidance.nodes, 0.0, tf, [0.0, 0.0]),
            dtf_weight: s.guidance.dtf_weight,
            max_step_rad: s.guidance.max_step_deg.to_radians(),
            max_dtf_s: s.guidance.max_dtf_s,
            max_corrections: 60,
            substeps: 32,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::scenario::Scenario;

    #[test]
    fn burn_time_guess_is_near_the_nominal_burn() {
        let s = Scenario::default();
        let x0 = s.initial.to_state();
        let tf = burn_time_guess(&s.vehicle, &x0, 6733.0, 3.3968_f64.to_radians());
        assert!(tf > 40.0 && tf < 50.0, "{tf}");
    }

    #[test]
    fn zero_guess_converges_like_table8() {
        let s = Scenario::default();
        let p = ReferenceProblem::from_scenario(&s);
        let r = generate_reference(&p).unwrap();
        for (k, row) in r.convergence.iter().enumerate() {
            eprintln!(
                "{k}: error (m, rad, m/s) {:.4?} tf {:.3} step {:.3e} deg",
                row.error.as_slice(),
                row.tf_s,
                row.step_rad.to_degrees()
            );
        }
        // The zero guess misses by kilometres; three corrections bring it below a metre.
        assert!(r.convergence[0].error[0].abs() > 1000.0);
        let k1m = r
            .convergence
            .iter()
            .position(|row| row.error[0].abs() < 1.0)
            .unwrap();
        assert!(k1m <= 3, "altitude below 1 m only after {k1m} corrections");
        let last = r.convergence.last().unwrap();
        for &c in &p.conditions {
            assert!(
                last.error[c].abs() <= p.tolerances[c],
                "condition {c}: {}",
                last.error[c]
            );
        }
        // docs/math.md §1: tf about 46.0 s, cut-off mass about 10824 kg, end longitude 2.41 deg.
        eprintln!(
            "tf {:.3} s, m_f {:.1} kg, lon_f {:.4} deg",
            r.profile.tf_s,
            r.end_state[MASS],
            r.end_state[LON].to_degrees()
        );
        assert!((r.profile.tf_s - 46.0).abs() < 0.5);
        assert!((r.end_state[MASS] - 10824.0).abs() < 60.0);
    }
}
